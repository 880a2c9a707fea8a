#!/usr/bin/env bash
# Flash and RAM of the generated C controller, f32, on a Cortex-M4F.
#
#   bench/footprint.sh [config.toml ...]        (default: every configs/*.toml)
#
# Per config: an f32 variant is generated (codegen.precision = "f32", all
# else as in the config), its C compiled with arm-none-eabi-gcc
# -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -ffreestanding
# -fno-math-errno -O2 (and -Os), and sized with arm-none-eabi-size: text
# (code + the static const tables) and data are flash, bss is RAM the
# library itself owns (none: the state is the caller's). The state size is
# sizeof(<prefix>_state) on the target, read from the symbol size of a probe
# object (arm-none-eabi-nm -S), next to the manifest's state_bytes.
set -euo pipefail
source "$(dirname "$0")/lib.sh"

need arm-none-eabi-gcc "apt-get install -y gcc-arm-none-eabi"
need arm-none-eabi-size "apt-get install -y binutils-arm-none-eabi"
need arm-none-eabi-nm "apt-get install -y binutils-arm-none-eabi"
need python3 "apt-get install -y python3"
need cargo "https://rustup.rs"

ARMFLAGS=(-std=c99 -Wall -Wextra -Werror -pedantic -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
    -ffreestanding -fno-math-errno)

build_mpcgen
mapfile -t CONFIGS < <(configs_or_shipped "$@")

report="$OUT/footprint.txt"
mkdir -p "$OUT"
{
    echo "# f32 on Cortex-M4F (arm-none-eabi-gcc $(arm-none-eabi-gcc -dumpversion)), bytes; flash = text + data"
    printf '%-28s %4s %3s %5s %9s %8s %6s %5s %9s %9s %8s\n' config p m rows opt text data bss flash tables state
} >"$report"
for config in "${CONFIGS[@]}"; do
    name="$(config_name "$config")"
    work="$OUT/footprint/$name"
    rm -rf "$work" && mkdir -p "$work"
    generate "$config" "$work/gen" f32
    gen="$work/gen"
    prefix="$(prefix_of "$gen")"
    [ "$(manifest_field "$gen/manifest.json" 'm["precision"]')" = f32 ] || die "$name: the f32 variant is not f32"
    read -r p m rows tables manifest_state < <(manifest_field "$gen/manifest.json" \
        '" ".join(str(x) for x in (m["dimensions"]["p"], m["dimensions"]["m"], m["dimensions"]["qp_rows"], m["table_bytes"], m["state_bytes"]))')
    printf '#include "%s.h"\n%s_state footprint_state_probe;\n' "$prefix" "$prefix" >"$work/probe.c"
    arm-none-eabi-gcc "${ARMFLAGS[@]}" -O2 -I"$gen" -c "$work/probe.c" -o "$work/probe.o" || die "$name: probe does not compile"
    state_hex="$(arm-none-eabi-nm -S "$work/probe.o" | awk '$4 == "footprint_state_probe" { print $2 }')" || true
    [ -n "$state_hex" ] || die "$name: cannot read sizeof(${prefix}_state) from the probe object"
    state=$((16#$state_hex))
    [ "$state" -eq "$manifest_state" ] ||
        echo "warning: $name: sizeof on the target ($state) differs from the manifest's state_bytes ($manifest_state)" >&2
    for opt in -O2 -Os; do
        obj="$work/$prefix$opt.o"
        arm-none-eabi-gcc "${ARMFLAGS[@]}" "$opt" -I"$gen" -c "$gen/$prefix.c" -o "$obj" ||
            die "$name: arm-none-eabi-gcc $opt failed on $gen/$prefix.c"
        read -r text data bss < <(arm-none-eabi-size "$obj" | awk 'NR == 2 { print $1, $2, $3 }')
        printf '%-28s %4s %3s %5s %9s %8s %6s %5s %9s %9s %8s\n' "$name" "$p" "$m" "$rows" "$opt" "$text" "$data" "$bss" \
            "$((text + data))" "$tables" "$state" >>"$report"
    done
done
cat "$report"
