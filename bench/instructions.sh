#!/usr/bin/env bash
# Instructions per controller step, counted by callgrind (repeatable, unlike
# wall-clock time on a shared machine).
#
#   bench/instructions.sh [config.toml ...]        (default: every configs/*.toml)
#
# Environment:
#   BENCH_SCENARIOS            scenarios run per config
#                              (default: snap-accel takeoff thrust-reverse aircraft-stall)
#   BENCH_REFERENCE_SCENARIOS  scenarios on which the reference controller is counted
#                              too (default: aircraft-stall; it costs ~1 min per 1000 steps)
#
# Method: per config and scenario, the reference controller (mpcgen simulate
# --controller rlpv --dump-qp) runs the closed loop and records every step's
# measurements; the generated C (gcc -O2) and Rust (rustc -C opt-level=3) are
# replayed over exactly those measurements by bench/step_driver.{c,rs}
# under valgrind --tool=callgrind with collection on only inside the step
# function and one dump after each call, so every step call gets its own
# count. The reference is counted the same way on ReferenceController::step_applying
# (Clarabel + polish + estimator, f64). Sizes (p, m, rows) come from each
# manifest, never from this script.
set -euo pipefail
source "$(dirname "$0")/lib.sh"

need valgrind "apt-get install -y valgrind"
need gcc "apt-get install -y gcc"
need rustc "https://rustup.rs"
need cargo "https://rustup.rs"
need python3 "apt-get install -y python3"

SCENARIOS="${BENCH_SCENARIOS:-snap-accel takeoff thrust-reverse aircraft-stall}"
REF_SCENARIOS="${BENCH_REFERENCE_SCENARIOS:-aircraft-stall}"
REF_FN="mpcgen::reference::controller::ReferenceController::step_applying"

build_mpcgen
mapfile -t CONFIGS < <(configs_or_shipped "$@")

report="$OUT/instructions.txt"
mkdir -p "$OUT"
{
    echo "# instructions per step (callgrind Ir), scenarios: $SCENARIOS; reference on: $REF_SCENARIOS"
    printf '%-28s %-10s %4s %3s %5s %6s %9s %9s %9s %9s\n' config impl p m rows steps median p99 worst mean
} >"$report"
ratios=""
for config in "${CONFIGS[@]}"; do
    name="$(config_name "$config")"
    work="$OUT/instructions/$name"
    gen="$work/gen"
    rm -rf "$work" && mkdir -p "$work"
    generate "$config" "$gen"
    prefix="$(prefix_of "$gen")"
    dims="$(manifest_field "$gen/manifest.json" '" ".join(str(m["dimensions"][k]) for k in ("p", "m", "qp_rows"))')"
    echo "$name: p m rows = $dims, compiling drivers ..." >&2
    step_driver "$gen" "$work/step_c"
    mkdir -p "$work/rust"
    cp "$BENCH/step_driver.rs" "$work/rust/main.rs"
    cp "$gen/$prefix.rs" "$work/rust/ctl.rs"
    rustc --edition 2024 -C opt-level=3 -o "$work/step_rust" "$work/rust/main.rs" || die "rustc failed on $gen/$prefix.rs"
    for scenario in $SCENARIOS; do
        run="$work/$scenario"
        mkdir -p "$run"
        echo "$name / $scenario: closed loop with the reference, dumping its QPs ..." >&2
        record_feed "$config" "$scenario" "$run"
        steps="$(wc -l <"$run/feed.txt")"
        echo "$name / $scenario: $steps steps through generated C and Rust under callgrind ..." >&2
        callgrind_per_call "${prefix}_step" "$run/c" "$run/feed.txt" "$work/step_c"
        callgrind_per_call bench_step "$run/rust" "$run/feed.txt" "$work/step_rust"
        for impl in c rust; do
            [ "$(wc -l <"$run/$impl/counts.txt")" -eq "$steps" ] ||
                die "$name / $scenario / $impl: callgrind saw $(wc -l <"$run/$impl/counts.txt") step calls, feed has $steps"
        done
        cmp -s "$run/c/stdout.txt" "$run/rust/stdout.txt" ||
            echo "warning: $name / $scenario: C and Rust command checksums differ" >&2
        if [[ " $REF_SCENARIOS " == *" $scenario "* ]]; then
            echo "$name / $scenario: reference controller under callgrind (slow) ..." >&2
            callgrind_per_call "$REF_FN" "$run/reference" /dev/null "$MPCGEN" simulate "$config" --scenario "$scenario" \
                --controller rlpv --out "$run/reference/sim"
            [ "$(wc -l <"$run/reference/counts.txt")" -eq "$steps" ] ||
                die "$name / $scenario / reference: $(wc -l <"$run/reference/counts.txt") calls, dump has $steps steps"
        fi
    done
    read -r p m rows <<<"$dims"
    for impl in c rust; do
        read -r n med p99 worst mean < <(python3 "$BENCH/count_stats.py" "$work"/*/"$impl"/counts.txt)
        printf '%-28s %-10s %4s %3s %5s %6s %9s %9s %9s %9s\n' "$name" "$impl" "$p" "$m" "$rows" "$n" "$med" "$p99" "$worst" "$mean" >>"$report"
    done
    ref_files=("$work"/*/reference/counts.txt)
    if [ -f "${ref_files[0]}" ]; then
        read -r n med p99 worst mean < <(python3 "$BENCH/count_stats.py" "${ref_files[@]}")
        printf '%-28s %-10s %4s %3s %5s %6s %9s %9s %9s %9s\n' "$name" reference "$p" "$m" "$rows" "$n" "$med" "$p99" "$worst" "$mean" >>"$report"
        # generated C on the same steps as the reference
        c_same=("${ref_files[@]/\/reference\//\/c\/}")
        read -r cn cmed _ _ cmean < <(python3 "$BENCH/count_stats.py" "${c_same[@]}")
        ratios+="$(printf '%-28s reference / generated C on the same %s steps: mean %s, median %s' "$name" "$n" \
            "$(python3 -c "print(f'{$mean/$cmean:.0f}x')")" "$(python3 -c "print(f'{$med/$cmed:.0f}x')")")"$'\n'
    fi
done
{
    echo
    echo "# instruction ratio (reference controller / generated C, f64)"
    printf '%s' "${ratios:-(the reference was not counted: BENCH_REFERENCE_SCENARIOS names none of the scenarios run)
}"
} >>"$report"
cat "$report"
