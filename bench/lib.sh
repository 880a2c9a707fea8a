# Shared helpers of the bench/ scripts (sourced, not run).
# Everything is written under target/bench/ of the workspace (BENCH_OUT to change it).

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BENCH="$ROOT/bench"
OUT="${BENCH_OUT:-$ROOT/target/bench}"
MPCGEN="$ROOT/target/release/mpcgen"

die() {
    echo "error: $*" >&2
    exit 1
}

# need <tool> <how to get it>: stop with a clear message if a tool is missing
need() {
    command -v "$1" >/dev/null 2>&1 || die "'$1' is not installed ($2)"
}

# build the release mpcgen binary once per script run
build_mpcgen() {
    echo "building mpcgen (release) ..." >&2
    (cd "$ROOT" && cargo build --release -q -p mpcgen) || die "cargo build --release -p mpcgen failed"
}

# configs from the arguments, or every shipped config
configs_or_shipped() {
    if [ "$#" -gt 0 ]; then
        for c in "$@"; do
            [ -f "$c" ] || die "config '$c' does not exist"
            echo "$c"
        done
    else
        ls "$ROOT"/configs/*.toml
    fi
}

# configs_or_default <default config ...> -- [config ...]: the configs after --, or the defaults
configs_or_default() {
    local defaults=()
    while [ "$1" != "--" ]; do
        defaults+=("$1")
        shift
    done
    shift
    if [ "$#" -gt 0 ]; then
        configs_or_shipped "$@"
    else
        printf '%s\n' "${defaults[@]}"
    fi
}

# config_name <config.toml>: the file stem
config_name() {
    basename "$1" .toml
}

# manifest_field <manifest.json> <python expression on m>: read a value from a manifest
manifest_field() {
    python3 -c "import json,sys; m=json.load(open(sys.argv[1])); print($2)" "$1"
}

# generate <config> <out dir> [precision]: run mpcgen build into a scratch folder,
# optionally in the other precision (mpcgen build --precision: prefix <prefix>_f32)
generate() {
    local config="$1" dir="$2" precision="${3:-}"
    mkdir -p "$dir"
    "$MPCGEN" build "$config" --out "$dir" ${precision:+--precision "$precision"} >/dev/null ||
        die "mpcgen build $config ${precision:+--precision $precision} failed"
}

# prefix_of <generated dir>: the symbol prefix its manifest names
prefix_of() {
    manifest_field "$1/manifest.json" 'm["prefix"]'
}

# callgrind_per_call <fn> <dir> <stdin file> <command...>: run the command under
# callgrind with collection on only inside <fn> and one dump after each call;
# its stdout goes to <dir>/stdout.txt, the instructions of each call, one a
# line in call order, to <dir>/counts.txt; BENCH_KEEP_DUMPS=1 keeps the dumps
# (<dir>/cg/cg.<pid>.<n>, call n) for bench/step_split.py
callgrind_per_call() {
    local fn="$1" dir="$2" input="$3"
    shift 3
    rm -rf "$dir" && mkdir -p "$dir/cg"
    valgrind --tool=callgrind --collect-atstart=no "--toggle-collect=$fn" "--dump-after=$fn" \
        --callgrind-out-file="$dir/cg/cg.%p" "$@" <"$input" >"$dir/stdout.txt" 2>"$dir/valgrind.txt" ||
        die "callgrind run failed: $* (see $dir/valgrind.txt)"
    python3 "$BENCH/callgrind_calls.py" "$dir/cg" >"$dir/counts.txt" || die "cannot read the dumps in $dir/cg"
    [ "${BENCH_KEEP_DUMPS:-}" = 1 ] || rm -rf "$dir/cg"
}

# record_feed <config> <scenario> <run dir>: the reference closed loop's QPs (<run dir>/qp.jsonl)
# and its measurements, one step a line (<run dir>/feed.txt), for the drivers to replay
record_feed() {
    "$MPCGEN" simulate "$1" --scenario "$2" --controller rlpv --out "$3/sim" --dump-qp "$3/qp.jsonl" >/dev/null ||
        die "mpcgen simulate $1 --scenario $2 failed"
    python3 "$BENCH/dump_feed.py" "$3/qp.jsonl" >"$3/feed.txt"
}

# step_driver <generated dir> <binary> [gcc flags ...]: bench/step_driver.c with the generated C,
# gcc -std=c99 -O2 as the validated code. -z now: symbols bound at load, as rustc links by default;
# lazily bound, the first call of memcpy (which gcc makes of a copy loop) in a process would count
# the dynamic linker's work
step_driver() {
    local gen="$1" binary="$2" prefix
    shift 2
    prefix="$(prefix_of "$gen")"
    gcc -std=c99 -O2 -Wall -Wextra -Werror -pedantic -Wl,-z,now "$@" -DCTL_PREFIX="$prefix" -I"$gen" \
        "$BENCH/step_driver.c" "$gen/$prefix.c" -o "$binary" || die "gcc failed on $gen/$prefix.c"
}

# command_driver <generated dir> <binary>: the step driver built to print every step's command
# [mil] and QP iterations; replay a feed with replay_commands
command_driver() {
    step_driver "$1" "$2" -DBENCH_PRINT_COMMANDS
}

# replay_commands <binary> <feed> <out>: one "command_mil iterations" line per step of the feed
replay_commands() {
    "$1" <"$2" | grep -v checksum >"$3" || die "$1 failed on $2"
}

# daqp_python: the python of a venv under target/ with DAQP (PyPI `daqp`) and numpy, installed
# there on first use (never into the repository); prints its path
daqp_python() {
    local venv="${BENCH_VENV:-$ROOT/target/bench/venv}"
    if ! "$venv/bin/python" -c "import daqp, numpy" 2>/dev/null; then
        echo "installing daqp and numpy into $venv ..." >&2
        python3 -m venv "$venv" >&2 || die "python3 -m venv failed (apt-get install -y python3-venv)"
        "$venv/bin/pip" install -q daqp numpy >&2 || die "pip install daqp numpy failed"
    fi
    echo "$venv/bin/python"
}
