#!/usr/bin/env python3
"""Active-set changes of the warm-started QP, the emitted routine against DAQP.

usage: warm_path.py <config name> <run dir>...

Each run dir holds a scenario's reference dump (qp.jsonl, mpcgen simulate --dump-qp) and the
generated C's replay of its measurements (commands.txt: per step "command_mil iterations", the
emitted routine's adds plus removes). Per step, DAQP (PyPI `daqp`) solves the dumped QP warm,
its `sense` flags marking the previous step's optimal active set, and cold; DAQP counts the
pass that finds the set optimal as an iteration too, so its changes are its iterations - 1.
The set change is |A_prev symmetric difference A|, the rows the optimal active set really
changes by: what any active-set path from the previous set must at least make.

Prints one line:
  <config> <steps> <most changes, emitted> <at> <DAQP warm changes there> <set change there>
  <most changes, DAQP warm> <most changes, DAQP cold>
where <at> lists the steps (scenario:step) with the emitted routine's most changes and the
"there" figures are the largest over those steps.
"""
import json
import pathlib
import sys

import daqp
import numpy as np

ACTIVE = 1  # DAQP's sense flag of a row in the working set


def steps(run):
    """(scenario, step, qp, emitted changes) of a run dir, in order."""
    lines = (run / "qp.jsonl").read_text().splitlines()
    if not lines or json.loads(lines[0]).get("kind") != "mpcgen-qp-dump":
        raise SystemExit(f"error: {run}/qp.jsonl: not an mpcgen QP dump")
    emitted = [int(line.split()[1]) for line in (run / "commands.txt").read_text().splitlines()]
    dumped = [json.loads(line)["qp"] for line in lines[1:]]
    if len(emitted) != len(dumped):
        raise SystemExit(f"error: {run}: {len(dumped)} dumped steps, {len(emitted)} replayed")
    return [(run.name, k, qp, n) for k, (qp, n) in enumerate(zip(dumped, emitted))]


def daqp_changes(qp, warm):
    """DAQP's active-set changes on one QP, warm-started with the rows `warm`."""
    h = np.array(qp["hessian"], dtype=np.float64)
    f = np.array(qp["gradient"], dtype=np.float64)
    g = np.ascontiguousarray(np.array(qp["g"], dtype=np.float64))
    w = np.array(qp["w"], dtype=np.float64)
    sense = np.zeros(len(w), dtype=np.int32)
    for j in warm:
        sense[j] = ACTIVE
    _x, _fval, exitflag, info = daqp.solve(h, f, g, w, np.full_like(w, -1e30), sense)
    if exitflag < 1:
        raise SystemExit(f"error: DAQP exit flag {exitflag}")
    return info["iterations"] - 1


def main() -> int:
    if len(sys.argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    name = sys.argv[1]
    rows = []
    for run in map(pathlib.Path, sys.argv[2:]):
        prev = None
        for scenario, k, qp, emitted in steps(run):
            if qp is None:
                prev = None
                continue
            now = set(qp["active_set"])
            warm = sorted(prev) if prev is not None else []
            change = len(now ^ prev) if prev is not None else len(now)
            rows.append((scenario, k, emitted, daqp_changes(qp, warm), daqp_changes(qp, []), change))
            prev = now
    most = max(r[2] for r in rows)
    at = [r for r in rows if r[2] == most]
    print(f"{name} {len(rows)} {most} {','.join(f'{r[0]}:{r[1]}' for r in at)} {max(r[3] for r in at)} "
          f"{max(r[5] for r in at)} {max(r[3] for r in rows)} {max(r[4] for r in rows)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
