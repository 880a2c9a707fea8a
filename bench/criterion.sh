#!/usr/bin/env bash
# Criterion wall-clock benchmarks of one step: generated Rust and C in f64 and
# f32 (both are in generated/), and the reference controller, all replaying
# the measurements of one closed-loop scenario.
#
#   bench/criterion.sh [config.toml ...]    (default:
#                                            configs/transient-hydraulic.toml configs/flight-hydraulic.toml)
#
# Environment: BENCH_SCENARIO (default aircraft-stall), BENCH_REFERENCE=0 to
# skip the reference. Wall-clock on a shared machine is noisy: read
# criterion's confidence intervals; bench/instructions.sh gives repeatable counts.
set -euo pipefail
source "$(dirname "$0")/lib.sh"

need cargo "https://rustup.rs"
if [ "$#" -eq 0 ]; then set -- "$ROOT/configs/transient-hydraulic.toml" "$ROOT/configs/flight-hydraulic.toml"; fi
mapfile -t CONFIGS < <(configs_or_shipped "$@")
names=""
for config in "${CONFIGS[@]}"; do names="${names:+$names,}$(config_name "$config")"; done
cd "$ROOT"
BENCH_CONFIGS="$names" CARGO_TARGET_DIR="$ROOT/target" cargo bench --manifest-path bench/criterion/Cargo.toml 2>&1 | tee "$OUT/criterion.txt"
echo "criterion report: $OUT/criterion.txt (HTML off; raw data under target/criterion/)"
