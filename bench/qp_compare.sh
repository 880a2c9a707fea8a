#!/usr/bin/env bash
# The emitted QP routine against DAQP and Clarabel on the same dumped QPs.
#
#   bench/qp_compare.sh [config.toml ...]        (default: every configs/*.toml)
#
# Environment: BENCH_SCENARIOS (default: aircraft-stall, 1 001 QPs; DAQP's
# Python loop under callgrind takes ~1 min per 1 000 QPs) whose QPs are pooled per config; BENCH_CLARABEL_SCENARIOS
# (default: aircraft-stall), the subset also solved by Clarabel under
# callgrind (slow: ~3 M instructions per QP); BENCH_VENV (default
# target/bench/venv) where daqp and numpy are installed.
#
# Method: the reference closed loop dumps every step's QP (mpcgen simulate
# --dump-qp). The same QPs are solved by
#   emitted-cold  the generated C QP routine (gcc -O2, f64), empty working set
#   emitted-warm  the same, warm-started from the previous QP's working set
#                 (as the generated controller does)
#   daqp          DAQP's C solver via PyPI `daqp` (daqp.solve -> daqp_quadprog:
#                 setup incl. Cholesky of H, allocation, solve), cold
#   daqp-solve    the same run counted inside daqp_solve only (setup excluded)
#   daqp-tol1e-9  daqp_quadprog with primal_tol = 1e-9, the emitted routine's
#                 (DAQP's default 1e-6 lets rows be violated by up to ~1e-6)
#   clarabel      reference::solve_clarabel (Clarabel 1e-10 + polish)
# Instructions are counted by callgrind inside the solver function only
# (--toggle-collect, one dump per call): repeatable, unlike time on this
# shared machine. Solutions are compared with the reference's (Clarabel) and
# by objective against the best solver on each QP.
set -euo pipefail
source "$(dirname "$0")/lib.sh"

need valgrind "apt-get install -y valgrind"
need gcc "apt-get install -y gcc"
need cargo "https://rustup.rs"
need python3 "apt-get install -y python3 python3-venv"

SCENARIOS="${BENCH_SCENARIOS:-aircraft-stall}"
CLARABEL_SCENARIOS="${BENCH_CLARABEL_SCENARIOS:-aircraft-stall}"

PY="$(daqp_python)"
DAQP_SO="$("$PY" -c 'import daqp; print(daqp.__file__)')"

build_mpcgen
(cd "$ROOT" && cargo build --release -q -p mpcgen --example clarabel_replay) || die "cannot build the clarabel_replay example"
REPLAY="$ROOT/target/release/examples/clarabel_replay"
mapfile -t CONFIGS < <(configs_or_shipped "$@")

report="$OUT/qp_compare.txt"
mkdir -p "$OUT"
echo "# QP solvers on the dumped QPs; scenarios: $SCENARIOS; clarabel on: $CLARABEL_SCENARIOS" >"$report"
for config in "${CONFIGS[@]}"; do
    name="$(config_name "$config")"
    work="$OUT/qp_compare/$name"
    rm -rf "$work" && mkdir -p "$work"
    generate "$config" "$work/gen"
    gen="$work/gen"
    prefix="$(prefix_of "$gen")"
    [ "$(manifest_field "$gen/manifest.json" 'm["precision"]')" = f64 ] || die "$name: the dumps are f64; use an f64 config"
    max_iter="$(manifest_field "$gen/manifest.json" 'm["max_iterations"]')"
    upper="$(echo "$prefix" | tr a-z A-Z)"
    gcc -std=c99 -O2 -Wall -Wextra -Werror -pedantic -DCTL_PREFIX="$prefix" -DCTL_PREFIX_UPPER="$upper" -I"$gen" \
        -I"$BENCH" -c "$BENCH/qp_solve_unit.c" -o "$work/qp_solve_unit.o" || die "$name: qp_solve_unit.c does not compile"
    # -z now: bound at load (see instructions.sh)
    gcc -std=c99 -O2 -Wall -Wextra -Werror -pedantic -Wl,-z,now -I"$BENCH" "$BENCH/qp_driver.c" "$work/qp_solve_unit.o" \
        -o "$work/qp_driver" || die "$name: qp_driver.c does not compile"
    dumps=() clarabel_dumps=()
    for scenario in $SCENARIOS; do
        echo "$name / $scenario: closed loop with the reference, dumping its QPs ..." >&2
        "$MPCGEN" simulate "$config" --scenario "$scenario" --controller rlpv --out "$work/$scenario" \
            --dump-qp "$work/$scenario.jsonl" >/dev/null || die "mpcgen simulate $config --scenario $scenario failed"
        dumps+=("$work/$scenario.jsonl")
        if [[ " $CLARABEL_SCENARIOS " == *" $scenario "* ]]; then clarabel_dumps+=("$work/$scenario.jsonl"); fi
    done
    # Clarabel's QPs first, so that every solver covers them as a prefix
    ordered=("${clarabel_dumps[@]}")
    for d in "${dumps[@]}"; do [[ " ${clarabel_dumps[*]} " == *" $d "* ]] || ordered+=("$d"); done
    python3 "$BENCH/dump_qps.py" text "$work/qps.txt" "${ordered[@]}"
    "$PY" "$BENCH/dump_qps.py" npz "$work/qps.npz" "${ordered[@]}"
    echo "$name: $(head -1 "$work/qps.txt") QPs through the emitted routine and DAQP under callgrind ..." >&2
    callgrind_per_call qp_bench_solve "$work/emitted-cold" /dev/null "$work/qp_driver" "$work/qps.txt" "$max_iter" cold
    callgrind_per_call qp_bench_solve "$work/emitted-warm" /dev/null "$work/qp_driver" "$work/qps.txt" "$max_iter" warm
    callgrind_per_call daqp_quadprog "$work/daqp" /dev/null "$PY" "$BENCH/qp_daqp.py" "$work/qps.npz"
    callgrind_per_call daqp_solve "$work/daqp-solve" /dev/null "$PY" "$BENCH/qp_daqp.py" "$work/qps.npz"
    callgrind_per_call daqp_quadprog "$work/daqp-tol1e-9" /dev/null "$PY" "$BENCH/qp_daqp.py" "$work/qps.npz" 1e-9
    rm -rf "$work/clarabel" && mkdir -p "$work/clarabel"
    : >"$work/clarabel/stdout.txt"
    : >"$work/clarabel/counts.txt"
    for d in "${clarabel_dumps[@]}"; do
        echo "$name: Clarabel on $(basename "$d") under callgrind (slow) ..." >&2
        callgrind_per_call clarabel_replay::replay_solve "$work/clarabel/one" /dev/null "$REPLAY" "$d"
        cat "$work/clarabel/one/stdout.txt" >>"$work/clarabel/stdout.txt"
        cat "$work/clarabel/one/counts.txt" >>"$work/clarabel/counts.txt"
    done
    {
        echo
        echo "## $name (p m rows: $(manifest_field "$gen/manifest.json" '" ".join(str(m["dimensions"][k]) for k in ("p", "m", "qp_rows"))'))"
        "$PY" "$BENCH/qp_compare.py" "$work/qps.npz" \
            "emitted-cold:0=$work/emitted-cold/stdout.txt:$work/emitted-cold/counts.txt" \
            "emitted-warm:0=$work/emitted-warm/stdout.txt:$work/emitted-warm/counts.txt" \
            "daqp:1=$work/daqp/stdout.txt:$work/daqp/counts.txt" \
            "daqp-solve:1=$work/daqp-solve/stdout.txt:$work/daqp-solve/counts.txt" \
            "daqp-tol1e-9:1=$work/daqp-tol1e-9/stdout.txt:$work/daqp-tol1e-9/counts.txt" \
            "clarabel:Solved=$work/clarabel/stdout.txt:$work/clarabel/counts.txt"
    } >>"$report" || die "$name: comparison failed"
done
echo "# DAQP: $DAQP_SO ($("$PY" -m pip show daqp 2>/dev/null | awk '/^Version/ {print $2}'))" >>"$report"
cat "$report"
