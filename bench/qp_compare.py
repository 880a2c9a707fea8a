#!/usr/bin/env python3
"""Compare solvers' solutions of the same QPs and their instruction counts.

usage: qp_compare.py <qps.npz> <name>:<optimal status>=<solutions.txt>[:<counts.txt>] ...

qps.npz comes from bench/dump_qps.py (x = the reference's Clarabel+polish
solution); each solutions file has one line per QP, "status iterations x...",
in the same order (a file may cover a prefix of the QPs: it is compared on
those); <optimal status> is the status token that solver prints when optimal. Prints, per solver: QPs, max |x - x_ref|, max relative objective
excess over the best of all solvers on that QP, max constraint violation,
(relative to 1 + |objective|; the best is taken among solutions feasible to
1e-9 relative, so a solver cannot gain by violating rows), and the per-QP instruction median / p99 / worst / mean; then instruction
ratios of the first solver to each other one on the QPs both cover.
"""
import math
import sys

import numpy as np


def read_solutions(path):
    status, x = [], []
    with open(path, encoding="utf-8") as f:
        for line in f:
            t = line.split()
            status.append(t[0])
            x.append([float(v) for v in t[2:]])
    return status, np.array(x)


def read_counts(path):
    with open(path, encoding="utf-8") as f:
        return np.array([int(line) for line in f if line.strip()], dtype=np.int64)


def stats(c):
    s = np.sort(c)
    n = len(s)
    return n, int(s[(n - 1) // 2]), int(s[math.ceil(0.99 * n) - 1]), int(s[-1]), float(s.mean())


def main() -> int:
    if len(sys.argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    d = np.load(sys.argv[1])
    H, f, G, w, xref = d["H"], d["f"], d["G"], d["w"], d["x"]
    solvers = []
    for arg in sys.argv[2:]:
        label, rest = arg.split("=", 1)
        name, _, optimal = label.partition(":")
        sol, _, counts = rest.partition(":")
        status, x = read_solutions(sol)
        if len(x) == 0:
            print(f"({name}: not run)")
            continue
        solvers.append((name, status, x, read_counts(counts) if counts else None, optimal))

    def objective(k, x):
        return 0.5 * x @ H[k] @ x + f[k] @ x

    def violation(k, x):
        return max(0.0, float((G[k] @ x - w[k]).max()))

    n_all = min(len(s[2]) for s in solvers)
    # the best objective among the solutions that are feasible (to 1e-9 relative) on each QP
    best = []
    for k in range(n_all):
        tol = 1e-9 * (1.0 + float(np.abs(w[k]).max()))
        feasible = [objective(k, s[2][k]) for s in solvers if violation(k, s[2][k]) <= tol]
        best.append(min(feasible) if feasible else min(objective(k, s[2][k]) for s in solvers))
    print(f"{'solver':<22} {'QPs':>6} {'max|x-x_ref|':>13} {'obj excess':>11} {'max viol':>9} "
          f"{'median':>8} {'p99':>8} {'worst':>8} {'mean':>9}")
    for name, status, x, counts, optimal in solvers:
        n = len(x)
        dx = np.abs(x - xref[:n]).max()
        excess = max((objective(k, x[k]) - best[k]) / (1.0 + abs(best[k])) for k in range(n_all))
        viol = max(violation(k, x[k]) for k in range(n))
        line = f"{name:<22} {n:>6} {dx:13.2e} {excess:11.1e} {viol:9.1e}"
        if counts is not None:
            if len(counts) != n:
                print(f"error: {name}: {len(counts)} counts for {n} QPs", file=sys.stderr)
                return 1
            cn, med, p99, worst, mean = stats(counts)
            line += f" {med:8d} {p99:8d} {worst:8d} {mean:9.0f}"
        print(line)
        bad = sum(1 for s in status if s != optimal)
        if bad:
            print(f"  ({bad} QPs not reported optimal by {name})")
    first = solvers[0]
    if first[3] is not None:
        print()
        for name, _, _, counts, _ in solvers[1:]:
            if counts is None:
                continue
            n = min(len(counts), len(first[3]))
            a, b = first[3][:n], counts[:n]
            per_qp = np.median(a / b)
            print(f"instructions {first[0]} / {name} on the same {n} QPs: total {a.sum() / b.sum():.3f}, "
                  f"median per QP {per_qp:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
