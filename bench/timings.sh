#!/usr/bin/env bash
# Wall-clock time of `mpcgen build` (per config) and `mpcgen report` (all
# configs), release binary. Wall-clock on a shared machine is noisy: the
# spread (hyperfine's σ, or min/max of the runs) is printed with the mean.
#
#   bench/timings.sh [config.toml ...]        (default: every configs/*.toml)
#
# Environment: BENCH_RUNS (default 5) runs of each build, BENCH_REPORT_RUNS
# (default 1) of the report. Uses hyperfine if installed, else /usr/bin/time.
set -euo pipefail
source "$(dirname "$0")/lib.sh"

need cargo "https://rustup.rs"
need python3 "apt-get install -y python3"
RUNS="${BENCH_RUNS:-5}"
REPORT_RUNS="${BENCH_REPORT_RUNS:-1}"
build_mpcgen
mapfile -t CONFIGS < <(configs_or_shipped "$@")
work="$OUT/timings"
rm -rf "$work" && mkdir -p "$work"
report="$OUT/timings.txt"
cores="$(nproc)"
echo "# wall-clock [s], release mpcgen, $cores cores, load average at start $(cut -d' ' -f1-3 /proc/loadavg)" >"$report"
printf '%-44s %5s %8s %8s %8s %8s\n' command runs mean sigma min max >>"$report"

# time_it <label> <runs> <command...>: one line of the table
time_it() {
    local label="$1" runs="$2"
    shift 2
    local json="$work/$(echo "$label" | tr -c 'a-zA-Z0-9.-' _).json"
    if command -v hyperfine >/dev/null 2>&1; then
        hyperfine --style none --runs "$runs" --export-json "$json" "$(printf '%q ' "$@")" >/dev/null ||
            die "hyperfine: $label failed"
        python3 - "$json" "$label" "$runs" >>"$report" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))["results"][0]
print(f"{sys.argv[2]:<44} {sys.argv[3]:>5} {r['mean']:8.2f} {r['stddev'] or 0:8.2f} {r['min']:8.2f} {r['max']:8.2f}")
PY
    else
        need /usr/bin/time "apt-get install -y time (or hyperfine)"
        local times=()
        for _ in $(seq "$runs"); do
            /usr/bin/time -f %e -o "$work/t" "$@" >/dev/null 2>&1 || die "$label failed"
            times+=("$(cat "$work/t")")
        done
        python3 -c 'import statistics as s, sys
t = [float(x) for x in sys.argv[3:]]
print(f"{sys.argv[1]:<44} {sys.argv[2]:>5} {s.mean(t):8.2f} {(s.stdev(t) if len(t) > 1 else 0):8.2f} {min(t):8.2f} {max(t):8.2f}")' \
            "$label" "$runs" "${times[@]}" >>"$report"
    fi
}

for config in "${CONFIGS[@]}"; do
    name="$(config_name "$config")"
    time_it "mpcgen build $name" "$RUNS" "$MPCGEN" build "$config" --out "$work/gen-$name"
done
time_it "mpcgen report (${#CONFIGS[@]} configs)" "$REPORT_RUNS" "$MPCGEN" report "${CONFIGS[@]}" --out "$work/report"
cat "$report"
