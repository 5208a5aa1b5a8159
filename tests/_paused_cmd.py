"""A leidensweep command paused where it would compute (a test helper, not part of the product).

Usage: python tests/_paused_cmd.py READY NAME leidensweep-args...

The command's own computation, the name NAME that leidensweep.cli calls (solve, drop, infer),
is replaced by one that writes READY and then waits until a signal ends it: a test waits for
READY, a state, then signals, so it signals a command that has parsed its input and begun.
It leaves as the console script does (cli._entry).
"""

import sys
import time
from pathlib import Path

from leidensweep import cli

ready, name = Path(sys.argv[1]), sys.argv[2]


def paused(*args, **kwargs):
    ready.write_text("paused\n")
    while True:
        time.sleep(3600)  # a signal's handler (KeyboardInterrupt, SIGTERM's) ends it


setattr(cli, name, paused)
sys.argv = ["leidensweep", *sys.argv[3:]]
cli._entry()
