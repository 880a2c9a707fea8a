#!/usr/bin/env python3
"""Print a config with `codegen.precision` set (f32 or f64) and, optionally,
`_<suffix>` appended to `codegen.prefix` (so that the variant can be compiled
next to the original); the rest of the file is copied as it is.

usage: with_precision.py <config.toml> <f32|f64> [prefix suffix]
"""
import re
import sys
import tomllib


def set_codegen(text: str, key: str, value: str) -> str:
    """Set `key = "value"` in [codegen], adding the table if needed."""
    text = re.sub(rf'(?m)^\s*{key}\s*=.*\n?', "", text)
    line = f'{key} = "{value}"'
    if re.search(r"(?m)^\[codegen\]\s*$", text):
        return re.sub(r"(?m)^\[codegen\]\s*$", "[codegen]\n" + line, text, count=1)
    return text + "\n[codegen]\n" + line + "\n"


def main() -> int:
    if len(sys.argv) not in (3, 4) or sys.argv[2] not in ("f32", "f64"):
        print(__doc__, file=sys.stderr)
        return 2
    text = open(sys.argv[1], encoding="utf-8").read()
    prefix = tomllib.loads(text).get("codegen", {}).get("prefix", "tcc")
    text = set_codegen(text, "precision", sys.argv[2])
    if len(sys.argv) == 4:
        text = set_codegen(text, "prefix", f"{prefix}_{sys.argv[3]}")
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
