#!/usr/bin/env python3
"""Where one step's instructions go: the median step and the costliest steps, by part.

usage: step_split.py <config name> <generated .c> <prefix> <worst steps> <run dir>...

Each run dir (<scenario>/c) holds one scenario's replay of the generated C under callgrind (bench/lib.sh's
callgrind_per_call with BENCH_KEEP_DUMPS=1): counts.txt (instructions per step), stdout.txt
(per step "command_mil iterations", -DBENCH_PRINT_COMMANDS) and cg/ (one dump per step, the
code built with -g so that each instruction has its source line). Every instruction of a
chosen step is attributed to the function of the generated C whose body holds its line, and
the functions to the parts below (a QP function this file does not know is an error, so that
a new one is placed on purpose).

Prints, per chosen step (the pooled lower-median step first, then the <worst steps> costliest):
  <config> <scenario:step> <median|worst> <instructions> <QP changes> <tables> <rest>
  <qp scan> <qp working set> <qp primal> <qp checks> <qp rest>
"""
import pathlib
import re
import sys

from callgrind_calls import dump_cost, dumps
from count_stats import lower_median

# the table products (block and matrix products over the grid points' stored values)
TABLES = {"block_product", "chunk_blend", "chunk_pair", "chunk_one", "chunk_store", "product",
          "at_weight", "add_entries", "lerp", "set_move_response"}
# the QP routine's functions (<prefix>_qp_<name>) by part
QP_PARTS = {
    "qp_scan": {"rows8", "residuals", "most_violated", "row_kjj"},
    "qp_working_set": {"candidate", "append", "remove", "forward_g", "back_h", "back_k",
                       "solve_k_in_place", "solve_lam_star", "set_distance", "holds"},
    "qp_primal": {"direction", "compute_primal", "refine", "step_primal"},
    "qp_checks": {"all_finite", "isfinite", "tol_ok"},
    "qp_rest": {"solve", "finish", "fail", "solve_unconstrained", "factor_h", "default_settings"},
}
PARTS = ["tables", "rest", *QP_PARTS]

DEF = re.compile(r"^(?:static\s+)?(?:inline\s+)?[A-Za-z_][\w\s*]*?\b([A-Za-z_]\w*)\s*\(")


def functions(c_file):
    """{line: function name} over the bodies of the C file's function definitions."""
    owner, name = {}, None
    for number, line in enumerate(pathlib.Path(c_file).read_text().splitlines(), 1):
        if name is None:
            m = DEF.match(line)
            if m and not line.rstrip().endswith(";") and not line.startswith(("typedef", "#")):
                name = m.group(1)
        if name is not None:
            owner[number] = name
            if line == "}":
                name = None
    return owner


def part_of(name, prefix):
    qp = prefix + "_qp_"
    if name.startswith(qp):
        short = name[len(qp):]
        for part, names in QP_PARTS.items():
            if short in names:
                return part
        raise SystemExit(f"error: QP function {name} is in none of step_split.py's parts")
    return "tables" if name in TABLES else "rest"


def line_costs(dump, c_name):
    """{line: Ir} of the source file c_name in one callgrind dump (positions: line); call lines'
    inclusive costs are skipped (their callees are listed too)."""
    files, costs, current, last, skip = {}, {}, None, 0, False
    for raw in open(dump, encoding="utf-8", errors="replace"):
        line = raw.rstrip("\n")
        if not line:
            continue
        if line.startswith(("fl=", "fi=", "fe=")):
            m = re.match(r"\((\d+)\)(?: (.*))?", line[3:])
            if m and m.group(2):
                files[m.group(1)] = m.group(2)
            current = files.get(m.group(1)) if m else line[3:]
        elif line.startswith(("cfi=", "cfl=")):
            m = re.match(r"\((\d+)\) (.*)", line[4:])
            if m:
                files[m.group(1)] = m.group(2)
        elif line.startswith("calls="):
            skip = True
        elif line[0] in "+-*0123456789":
            fields = line.split()
            pos = fields[0]
            last = last if pos == "*" else (last + int(pos) if pos[0] in "+-" else int(pos))
            if skip:
                skip = False
            elif current and pathlib.Path(current).name == c_name and len(fields) > 1:
                costs[last] = costs.get(last, 0) + int(fields[1])
    return costs


def main():
    if len(sys.argv) < 6:
        print(__doc__, file=sys.stderr)
        return 2
    config, c_file, prefix, worst = sys.argv[1], pathlib.Path(sys.argv[2]), sys.argv[3], int(sys.argv[4])
    runs = [pathlib.Path(r) for r in sys.argv[5:]]
    steps = []  # (instructions, scenario, step, changes, dump)
    for run in runs:
        counts = [int(x) for x in (run / "counts.txt").read_text().split()]
        changes = [int(line.split()[1]) for line in (run / "stdout.txt").read_text().splitlines()
                   if len(line.split()) == 2 and not line.endswith("steps")]
        files = dumps(str(run / "cg"))
        if not (len(counts) == len(changes) and len(files) >= len(counts)):
            raise SystemExit(f"error: {run}: {len(counts)} counts, {len(changes)} printed steps, {len(files)} dumps")
        steps += [(n, run.parent.name, k, changes[k], files[k]) for k, n in enumerate(counts)]
    ranked = sorted(steps, key=lambda s: s[0])
    chosen = [("median", lower_median(ranked))] + [("worst", s) for s in ranked[::-1][:worst]]
    owner = functions(c_file)
    for role, (n, scenario, k, changes, dump) in chosen:
        costs, (_, total) = line_costs(dump, c_file.name), dump_cost(dump)
        if total != n or sum(costs.values()) != n:
            raise SystemExit(f"error: {dump}: {sum(costs.values())} instructions on {c_file.name}'s lines, "
                             f"total {total}, counted {n}: the step ran code outside the generated file")
        split = dict.fromkeys(PARTS, 0)
        for line, ir in costs.items():
            if line not in owner:
                raise SystemExit(f"error: {dump}: {ir} instructions on line {line}, outside every function")
            split[part_of(owner[line], prefix)] += ir
        print(config, f"{scenario}:{k}", role, n, changes, *(split[p] for p in PARTS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
