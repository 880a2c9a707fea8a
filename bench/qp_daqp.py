#!/usr/bin/env python3
"""Solve the QPs of bench/dump_qps.py's npz with DAQP (PyPI `daqp`, which
calls DAQP's C solver) and print, per QP, "exitflag iterations x_0 ... x_{nv-1}".

usage: qp_daqp.py <qps.npz> [primal_tol]

G x <= w is passed as A = G, bupper = w, blower = -1e30 (no lower bound),
with DAQP's default settings except primal_tol when given. Run under callgrind with
--toggle-collect=daqp_quadprog (or daqp_solve) to count only the C solver.
"""
import sys

import daqp
import numpy as np


def main() -> int:
    if len(sys.argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    settings = {"primal_tol": float(sys.argv[2])} if len(sys.argv) == 3 else {}
    data = np.load(sys.argv[1])
    H, f, G, w = data["H"], data["f"], data["G"], data["w"]
    out = []
    for k in range(len(f)):
        A = np.ascontiguousarray(G[k], dtype=np.float64)
        bupper = np.ascontiguousarray(w[k], dtype=np.float64)
        blower = np.full_like(bupper, -1e30)
        sense = np.zeros(len(bupper), dtype=np.int32)
        x, _fval, exitflag, info = daqp.solve(
            np.ascontiguousarray(H[k], dtype=np.float64), np.ascontiguousarray(f[k], dtype=np.float64),
            A, bupper, blower, sense, **settings)
        out.append(f"{exitflag} {info['iterations']} " + " ".join(repr(float(v)) for v in x))
    sys.stdout.write("\n".join(out) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
