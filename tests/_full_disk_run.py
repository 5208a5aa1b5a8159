"""`leidensweep run` whose disk is full at its Nth checkpoint (a test helper, not part of the
product).

Usage: python tests/_full_disk_run.py N leidensweep-args...

The Nth chunk's checkpoint write fails with ENOSPC while later chunks are still queued in the
pool: the run must say so in one line and the process must exit (status 1), not hang on the
pool whose workers it killed.  It leaves through the CLI's own entry point (cli._entry).
"""

import errno
import sys

from leidensweep import checkpoints, cli

after = int(sys.argv[1])
real = checkpoints.encode_chunk
count = [0]


def full(*args, **kwargs):   # the checkpoint's write finds the disk full (checkpoints.write_chunk)
    count[0] += 1
    if count[0] == after:
        raise OSError(errno.ENOSPC, "No space left on device")
    return real(*args, **kwargs)


checkpoints.encode_chunk = full
sys.argv = ["leidensweep", *sys.argv[2:]]
cli._entry()
