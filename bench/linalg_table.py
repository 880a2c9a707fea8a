#!/usr/bin/env python3
"""docs/linalg.md from criterion's estimates of bench/criterion/linalg.rs.

    cargo bench --manifest-path bench/criterion/Cargo.toml --bench linalg
    python3 bench/linalg_table.py [target/criterion] > docs/linalg.md
"""
import json
import pathlib
import sys

root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "target/criterion")


def median_us(group, lib, param):
    f = root / group / lib / param / "new" / "estimates.json"
    return json.loads(f.read_text())["median"]["point_estimate"] / 1e3


rows = []
for group, params in [
    ("matmul", ["20", "50", "100", "200"]),
    ("lu_solve", ["20", "50", "100", "200"]),
    ("condense", [f"n{n}_p{p}" for n in (20, 50, 100) for p in (50, 200)]),
]:
    for param in params:
        na, fa = median_us(group, "nalgebra", param), median_us(group, "faer", param)
        rows.append(f"| {group} | {param} | {na:,.1f} | {fa:,.1f} | {na / fa:.2f} |")

print("""# nalgebra or faer for the offline design

Median wall-clock time of one operation, single-threaded (faer with
`Par::Seq`: the design runs one grid point per core), measured by
`cargo bench --manifest-path bench/criterion/Cargo.toml --bench linalg` and
tabulated by `python3 bench/linalg_table.py > docs/linalg.md`. Before timing,
the bench checks that both libraries give the same product and solution
(1e-12 relative). Sizes: n plant states; condensing over p steps is the
prediction's C A^k and C A^k B for k = 1..p. Ratio above 1: faer is faster.
Wall-clock on a shared 2-core machine: read ratios, not absolute values.

| operation | size | nalgebra [µs] | faer [µs] | nalgebra / faer |
|---|---|---|---|---|""")
print("\n".join(rows))
print("""
## Decision: nalgebra stays

faer is faster on every kernel above 20 states (LU solves 2–4×), but the offline
design of the largest plant the tests carry, the 100-state turbojet FMU at
p = 50, m = 5 and 9 grid points, takes 1.2–1.5 s in all
(`/usr/bin/time mpcgen build turbojet.toml`, docs/bring-your-own-engine.md),
against the 30 s bound. A second matrix type through the design (and its
conversions at the hand-off to the emitters, the reference controller and
Clarabel) would buy at most a fraction of that second. faer stays declared
for the benchmark only; the switch is worth revisiting for plants of several
hundred states or horizons of several hundred steps.""")
