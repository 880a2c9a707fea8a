#!/usr/bin/env python3
"""Instructions per call from callgrind's per-call dumps.

Run the program under
    valgrind --tool=callgrind --collect-atstart=no --toggle-collect=<fn> \
             --dump-after=<fn> --callgrind-out-file=<dir>/cg.%p
so that collection is on only inside <fn> and one profile is dumped after
each call; this prints the instruction count (Ir) of each call, one a line,
in call order (the final program-termination dump, which holds no call, is
skipped).

usage: callgrind_calls.py <dir> > counts.txt
"""
import os
import re
import sys


def dump_cost(path: str):
    """(trigger, Ir total) of one callgrind dump file."""
    trigger, total = "", None
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("desc: Trigger:"):
                trigger = line
            elif line.startswith("totals:") or (total is None and line.startswith("summary:")):
                total = int(line.split()[1])
    return trigger, total


def dumps(d: str):
    """The per-call dumps cg.<pid>.<n> in dir d, in call order (n = 1 for the first call)."""
    files = []
    for name in os.listdir(d):
        m = re.fullmatch(r"cg\.\d+\.(\d+)", name)
        if m:
            files.append((int(m.group(1)), os.path.join(d, name)))
    return [path for _, path in sorted(files)]


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    d = sys.argv[1]
    files = dumps(d)
    if not files:
        print(f"error: no per-call dumps (cg.<pid>.<n>) in {d}", file=sys.stderr)
        return 1
    for path in files:
        trigger, total = dump_cost(path)
        name = os.path.basename(path)
        if "termination" in trigger.lower():
            continue
        if total is None:
            print(f"error: {name}: no totals line", file=sys.stderr)
            return 1
        print(total)
    return 0


if __name__ == "__main__":
    sys.exit(main())
