#!/usr/bin/env bash
# How many active-set changes the warm-started QP makes where it makes the most, the emitted
# routine against DAQP on the same QPs: whether the worst steps' path is this routine's or the
# dual active-set method's.
#
#   bench/warm_path.sh [config.toml ...]   (default: bench/configs/paper-p50-m5.toml and -m10.toml)
#
# Environment: BENCH_SCENARIOS (as bench/instructions.sh), BENCH_VENV (as bench/qp_compare.sh).
#
# Per config and scenario the reference closed loop records its QPs and measurements; the
# generated C (gcc -std=c99 -O2) replays the measurements through bench/step_driver.c printing
# every step's QP iterations (its changes: one add or remove each); DAQP solves each dumped QP
# warm-started with the previous step's optimal active set (its `sense` flags) and cold.
# bench/warm_path.py reports, at the steps where the emitted routine makes the most changes,
# DAQP's changes and how many rows the optimal active set really changes by.
set -euo pipefail
source "$(dirname "$0")/lib.sh"

need gcc "apt-get install -y gcc"
need python3 "apt-get install -y python3 python3-venv"

SCENARIOS="${BENCH_SCENARIOS:-snap-accel takeoff thrust-reverse aircraft-stall}"
PY="$(daqp_python)"
build_mpcgen
mapfile -t CONFIGS < <(configs_or_default "$BENCH/configs/paper-p50-m5.toml" "$BENCH/configs/paper-p50-m10.toml" -- "$@")

report="$OUT/warm_path.txt"
mkdir -p "$OUT"
echo "# warm-started active-set changes, emitted QP vs DAQP; scenarios: $SCENARIOS" >"$report"
for config in "${CONFIGS[@]}"; do
    name="$(config_name "$config")"
    work="$OUT/warm_path/$name"
    rm -rf "$work" && mkdir -p "$work"
    generate "$config" "$work/gen"
    command_driver "$work/gen" "$work/step_c"
    runs=()
    for scenario in $SCENARIOS; do
        echo "$name / $scenario: closed loop with the reference, then the emitted C and DAQP ..." >&2
        record_feed "$config" "$scenario" "$work/$scenario"
        replay_commands "$work/step_c" "$work/$scenario/feed.txt" "$work/$scenario/commands.txt"
        runs+=("$work/$scenario")
    done
    "$PY" "$BENCH/warm_path.py" "$name" "${runs[@]}" >>"$report" || die "$name: warm_path.py failed"
done
echo "# DAQP $("$PY" -m pip show daqp 2>/dev/null | awk '/^Version/ {print $2}')" >>"$report"
cat "$report"
