#!/usr/bin/env bash
# Where a step's instructions go: the median step and the costliest steps of each config, split
# into the table products, the rest of the step and the QP routine's parts.
#
#   bench/step_split.sh [config.toml ...]   (default: bench/configs/paper-p50-m5.toml and -m10.toml,
#                                            configs/flight-thermal-slow.toml)
#
# Environment: BENCH_SCENARIOS (as bench/instructions.sh), BENCH_WORST (costliest steps listed per
# config, default 3).
#
# Per config and scenario the reference closed loop records the measurements; the generated C,
# built as bench/instructions.sh builds it plus -g (line tables, the same code) and
# -DBENCH_PRINT_COMMANDS (the driver prints each step's QP iterations, outside the step), replays
# them under callgrind with one dump per step; bench/step_split.py attributes each instruction of
# the chosen steps to the function of the generated C that holds its line.
set -euo pipefail
source "$(dirname "$0")/lib.sh"

need gcc "apt-get install -y gcc"
need valgrind "apt-get install -y valgrind"
need python3 "apt-get install -y python3"

SCENARIOS="${BENCH_SCENARIOS:-snap-accel takeoff thrust-reverse aircraft-stall}"
WORST="${BENCH_WORST:-3}"
build_mpcgen
mapfile -t CONFIGS < <(configs_or_default "$BENCH/configs/paper-p50-m5.toml" "$BENCH/configs/paper-p50-m10.toml" "$ROOT/configs/flight-thermal-slow.toml" -- "$@")

report="$OUT/step_split.txt"
mkdir -p "$OUT"
{
    echo "# instructions of a step by part (callgrind Ir, generated C, gcc -O2, f64), scenarios: $SCENARIOS"
    echo "# config step role instructions qp_changes tables rest qp_scan qp_working_set qp_primal qp_checks qp_rest"
} >"$report"
for config in "${CONFIGS[@]}"; do
    name="$(config_name "$config")"
    work="$OUT/step_split/$name"
    rm -rf "$work" && mkdir -p "$work"
    generate "$config" "$work/gen"
    prefix="$(prefix_of "$work/gen")"
    step_driver "$work/gen" "$work/step_c" -g -DBENCH_PRINT_COMMANDS
    runs=()
    for scenario in $SCENARIOS; do
        echo "$name / $scenario: closed loop with the reference, then the generated C under callgrind ..." >&2
        record_feed "$config" "$scenario" "$work/$scenario"
        BENCH_KEEP_DUMPS=1 callgrind_per_call "${prefix}_step" "$work/$scenario/c" "$work/$scenario/feed.txt" "$work/step_c"
        runs+=("$work/$scenario/c")
    done
    python3 "$BENCH/step_split.py" "$name" "$work/gen/$prefix.c" "$prefix" "$WORST" "${runs[@]}" >>"$report" ||
        die "$name: step_split.py failed"
    for run in "${runs[@]}"; do rm -rf "$run/cg"; done
done
cat "$report"
