#!/usr/bin/env bash
# Criterion wall-clock benchmarks of one step: generated Rust and C (f64, as
# in generated/), f32 variants of some configs, and the reference controller,
# all replaying the measurements of one closed-loop scenario.
#
#   bench/criterion.sh [config.toml ...]    (f32 variants of these; default:
#                                            configs/transient-hydraulic.toml configs/flight-hydraulic.toml)
#
# Environment: BENCH_SCENARIO (default aircraft-stall), BENCH_REFERENCE=0 to
# skip the reference. Wall-clock on a shared machine is noisy: read
# criterion's confidence intervals; bench/instructions.sh gives repeatable counts.
set -euo pipefail
source "$(dirname "$0")/lib.sh"

need cargo "https://rustup.rs"
need python3 "apt-get install -y python3"
build_mpcgen
if [ "$#" -eq 0 ]; then set -- "$ROOT/configs/transient-hydraulic.toml" "$ROOT/configs/flight-hydraulic.toml"; fi
mapfile -t CONFIGS < <(configs_or_shipped "$@")
extra=""
for config in "${CONFIGS[@]}"; do
    name="$(config_name "$config")"
    dir="$OUT/criterion/$name-f32"
    rm -rf "$dir"
    generate "$config" "$dir" f32 f32
    extra="${extra:+$extra:}$dir"
done
cd "$ROOT"
MPCGEN_EXTRA_GENERATED="$extra" cargo bench -p runtime --bench step 2>&1 | tee "$OUT/criterion.txt"
echo "criterion report: $OUT/criterion.txt (HTML off; raw data under target/criterion/)"
