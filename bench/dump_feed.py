#!/usr/bin/env python3
"""Write the measurement feed of a QP dump (mpcgen simulate --dump-qp): one
line per step, `XN2_rpm WF_kg_s T5_K CLR_mil XACT_mil UACT_mil PLA_pct`, the
inputs the reference controller saw, for bench/step_driver.{c,rs}.

usage: dump_feed.py <dump.jsonl> > feed.txt
"""
import json
import sys


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    with open(sys.argv[1], encoding="utf-8") as f:
        header = json.loads(f.readline())
        if header.get("kind") != "mpcgen-qp-dump":
            print(f"error: {sys.argv[1]}: not an mpcgen QP dump", file=sys.stderr)
            return 2
        for line in f:
            step = json.loads(line)
            values = step["measured"] + [step["pla_pct"]]
            print(" ".join(repr(float(v)) for v in values))
    return 0


if __name__ == "__main__":
    sys.exit(main())
