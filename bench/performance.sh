#!/usr/bin/env bash
# Regenerate the measured tables of docs/performance.md from the bench scripts.
#
#   bench/performance.sh           run the benches below, then rewrite the page (~15 min on 2 cores)
#   bench/performance.sh --page    rewrite the page from the reports of the last run
#
# Runs, each into $OUT/performance/ (reports copied to bench/results/now/):
#   shipped.txt      bench/instructions.sh on configs/*.toml (four scenarios, reference on aircraft-stall)
#   variants.txt     bench/instructions.sh on the paper case and bench/configs/*.toml (four scenarios,
#                    no reference): growth in p, m and the scheduled prediction, one change at a time
#   qp-*.txt         bench/qp_compare.sh on the transient (with Clarabel) and flight-hydraulic QPs
#   footprint.txt    bench/footprint.sh on configs/*.toml
#   commands.txt     bench/commands.sh on configs/*.toml: the commands against the code before
#   warm-path.txt    bench/warm_path.sh on the m = 5 and m = 10 variants: the warm QP's most
#                    active-set changes, the emitted routine against DAQP
#   step-split.txt   bench/step_split.sh on the m = 5 and m = 10 variants and flight-thermal-slow:
#                    the median and the costliest steps by part (table products, the QP's parts)
#   build-times.txt  user + system CPU seconds of `mpcgen build` of each scheduled variant
# and bench/performance_page.py fills the <!-- perf:NAME --> spans of the page from them and from
# bench/results/before/ (the same scripts on the code before issue 18, commit 996931e).
set -euo pipefail
source "$(dirname "$0")/lib.sh"

PERF="$OUT/performance"
NOW="$BENCH/results/now"
if [ "${1:-}" != "--page" ]; then
    [ "$#" -eq 0 ] || die "usage: bench/performance.sh [--page]"
    need python3 "apt-get install -y python3"
    rm -rf "$PERF" && mkdir -p "$PERF"
    BENCH_OUT="$PERF/shipped" "$BENCH/instructions.sh" >/dev/null
    BENCH_OUT="$PERF/variants" BENCH_REFERENCE_SCENARIOS=none \
        "$BENCH/instructions.sh" "$ROOT/configs/transient-hydraulic.toml" "$BENCH"/configs/*.toml >/dev/null
    BENCH_OUT="$PERF/qp-transient" "$BENCH/qp_compare.sh" "$ROOT/configs/transient-hydraulic.toml" >/dev/null
    BENCH_OUT="$PERF/qp-flight" BENCH_CLARABEL_SCENARIOS=none "$BENCH/qp_compare.sh" "$ROOT/configs/flight-hydraulic.toml" >/dev/null
    BENCH_OUT="$PERF/footprint" "$BENCH/footprint.sh" >/dev/null
    BENCH_OUT="$PERF/commands" "$BENCH/commands.sh" >/dev/null
    BENCH_OUT="$PERF/warm-path" "$BENCH/warm_path.sh" >/dev/null
    BENCH_OUT="$PERF/step-split" "$BENCH/step_split.sh" >/dev/null
    for config in "$BENCH"/configs/paper-scheduled-*.toml; do
        /usr/bin/time -f "$(config_name "$config") %U %S" -o "$PERF/time.txt" \
            "$MPCGEN" build "$config" --out "$PERF/build/$(config_name "$config")" >/dev/null
        awk '{ printf "%s %.2f\n", $1, $2 + $3 }' "$PERF/time.txt" >>"$PERF/build-times.txt"
    done
    rm -rf "$NOW" && mkdir -p "$NOW"
    cp "$PERF/shipped/instructions.txt" "$NOW/shipped.txt"
    cp "$PERF/variants/instructions.txt" "$NOW/variants.txt"
    cp "$PERF/qp-transient/qp_compare.txt" "$NOW/qp-transient.txt"
    cp "$PERF/qp-flight/qp_compare.txt" "$NOW/qp-flight.txt"
    cp "$PERF/footprint/footprint.txt" "$NOW/footprint.txt"
    cp "$PERF/commands/commands.txt" "$NOW/commands.txt"
    cp "$PERF/warm-path/warm_path.txt" "$NOW/warm-path.txt"
    cp "$PERF/step-split/step_split.txt" "$NOW/step-split.txt"
    cp "$PERF/build-times.txt" "$NOW/build-times.txt"
fi
[ -f "$NOW/shipped.txt" ] || die "no reports in $NOW: run bench/performance.sh without --page first"
python3 "$BENCH/performance_page.py" "$NOW" "$BENCH/results/before" "$ROOT/docs/performance.md"
echo "wrote docs/performance.md from $NOW and $BENCH/results/before"
