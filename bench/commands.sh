#!/usr/bin/env bash
# The commands of two generators' controllers on the same measurements: an optimisation of the
# emitted code may change no command beyond the QP tolerance.
#
#   bench/commands.sh [config.toml ...]        (default: every configs/*.toml)
#
# Environment:
#   BENCH_BEFORE     the other generator's commit (default 996931e, the code before issue 18)
#   BENCH_SCENARIOS  as bench/instructions.sh
#
# Per config and scenario the reference closed loop (mpcgen simulate --dump-qp) records the
# measurements; the generated C of this checkout and of BENCH_BEFORE (each built from its own
# commit's version of the config, gcc -std=c99 -O2), in f64 and in f32 (mpcgen build --precision),
# replays them through bench/step_driver.c printing every command. The report gives the largest
# |command now - command before| [mil], the difference at the first step whose commands differ
# (later steps carry it on: the estimator's input is the controller's own command), and the
# number of steps whose QP iteration count differs.
set -euo pipefail
source "$(dirname "$0")/lib.sh"

need gcc "apt-get install -y gcc"
need git "apt-get install -y git"
need python3 "apt-get install -y python3"

BEFORE="${BENCH_BEFORE:-996931e}"
SCENARIOS="${BENCH_SCENARIOS:-snap-accel takeoff thrust-reverse aircraft-stall}"
git -C "$ROOT" rev-parse --verify -q "$BEFORE^{commit}" >/dev/null || die "BENCH_BEFORE=$BEFORE is not a commit of $ROOT"

build_mpcgen
mapfile -t CONFIGS < <(configs_or_shipped "$@")

# the other generator: its commit's tree (git archive: no worktree left registered), its own target dir
src="$OUT/commands/before-src"
if [ "$(cat "$src/.commit" 2>/dev/null)" != "$(git -C "$ROOT" rev-parse "$BEFORE")" ]; then
    rm -rf "$src" && mkdir -p "$src"
    git -C "$ROOT" archive "$BEFORE" | tar -x -C "$src"
    git -C "$ROOT" rev-parse "$BEFORE" >"$src/.commit"
fi
echo "building mpcgen of $BEFORE (release) ..." >&2
cargo build --release -q -p mpcgen --manifest-path "$src/Cargo.toml" --target-dir "$OUT/commands/before-target" ||
    die "cargo build of $BEFORE failed"
BEFORE_MPCGEN="$OUT/commands/before-target/release/mpcgen"

report="$OUT/commands.txt"
{
    echo "# commands of the generated C (gcc -std=c99 -O2): this checkout against $BEFORE, scenarios: $SCENARIOS"
    printf '%-28s %-9s %-15s %6s %22s %22s %20s\n' config precision scenario steps max_abs_dcommand_mil \
        first_dcommand_mil steps_iterations_differ
} >"$report"
for config in "${CONFIGS[@]}"; do
    name="$(config_name "$config")"
    work="$OUT/commands/$name"
    rm -rf "$work" && mkdir -p "$work"
    before_config="$config"
    rel="${config#"$ROOT"/}"
    [ "$rel" != "$config" ] && [ -f "$src/$rel" ] && before_config="$src/$rel"
    for precision in f64 f32; do
        for side in now before; do
            gen="$work/$side-$precision"
            if [ "$side" = now ]; then
                generate "$config" "$gen" "$precision"
            else
                mkdir -p "$gen"
                "$BEFORE_MPCGEN" build "$before_config" --out "$gen" --precision "$precision" >/dev/null ||
                    die "$BEFORE: mpcgen build $before_config --precision $precision failed"
            fi
            command_driver "$gen" "$work/step_$side-$precision"
        done
    done
    for scenario in $SCENARIOS; do
        run="$work/$scenario"
        mkdir -p "$run"
        echo "$name / $scenario: closed loop with the reference, then both generators' C ..." >&2
        record_feed "$config" "$scenario" "$run"
        for precision in f64 f32; do
            for side in now before; do
                replay_commands "$work/step_$side-$precision" "$run/feed.txt" "$run/$side-$precision.txt"
            done
            python3 - "$run/now-$precision.txt" "$run/before-$precision.txt" "$name" "$precision" "$scenario" \
                >>"$report" <<'EOF'
import sys
now, before = ([l.split() for l in open(p)] for p in sys.argv[1:3])
name, precision, scenario = sys.argv[3:6]
if len(now) != len(before) or not now:
    raise SystemExit(f"error: {name} {precision} / {scenario}: {len(now)} commands now, {len(before)} before")
diff = [abs(float(a[0]) - float(b[0])) for a, b in zip(now, before)]
first = next((d for d in diff if d > 0), 0.0)
k = sum(a[1] != b[1] for a, b in zip(now, before))
print(f"{name:<28} {precision:<9} {scenario:<15} {len(now):>6} {max(diff):>22.3g} {first:>22.3g} {k:>20}")
EOF
        done
    done
done
cat "$report"
