"""The shell commands that README.md and docs/*.md show, collected for tests/test_docs.py.

Fenced ```sh blocks give one command per line (comments dropped); inline `leidensweep ...`
spans count when they are complete commands, not synopses (no placeholder such as N, DIR or
CONFIG.toml, no [optional] parts)."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SOURCES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: The placeholders the synopses use (a bare E is the modulus: `--fit E`).
PLACEHOLDER = re.compile(r"^(N|L|X|[A-Z]{2,}(\.toml|\.nc|\.csv)?)$|\[|\.\.\.")


def _is_synopsis(argv: list[str]) -> bool:
    """A synopsis, or a bare command name: `leidensweep fit` (`make figures` and
    `python scripts/x.py` are complete with two words)."""
    short = len(argv) < (2 if argv[0] in ("make", "python") else 3)
    return short or any(PLACEHOLDER.search(a) for a in argv[1:])


def commands() -> list[tuple[str, list[str]]]:
    """(source file name, argv) of every documented command, in document order, deduplicated."""
    seen, out = set(), []
    for src in SOURCES:
        text = src.read_text()
        lines = [ln for b in re.findall(r"```(?:sh|bash)\n(.*?)```", text, re.S) for ln in b.splitlines()]
        lines += [m for m in re.findall(r"`((?:leidensweep|make|python) [^`]+)`", text)]
        for ln in lines:
            argv = shlex.split(ln, comments=True)
            if not argv or argv[0] not in ("leidensweep", "make", "python") or _is_synopsis(argv):
                continue
            key = tuple(argv)
            if key not in seen:
                seen.add(key)
                out.append((src.name, argv))
    return out


if __name__ == "__main__":
    for src, argv in commands():
        print(f"{src}: {shlex.join(argv)}")
