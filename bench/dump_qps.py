#!/usr/bin/env python3
"""Convert the QPs of a dump (mpcgen simulate --dump-qp) for the benchmarks:

  dump_qps.py text <qps.txt> <dump.jsonl>...  plain text for bench/qp_driver.c
                                              (count; per QP "nv nc", H, f, G, w)
  dump_qps.py npz <qps.npz> <dump.jsonl>...   numpy arrays for bench/qp_daqp.py and
                                              bench/qp_compare.py (needs numpy; H, f, G, w
                                              stacked, x = the reference's solution)

The dumps' QPs are concatenated in order; steps without a QP (bad
measurements) are skipped. All QPs must have the same sizes.
"""
import json
import sys


def qps(path):
    with open(path, encoding="utf-8") as f:
        header = json.loads(f.readline())
        if header.get("kind") != "mpcgen-qp-dump":
            raise SystemExit(f"error: {path}: not an mpcgen QP dump")
        for line in f:
            qp = json.loads(line)["qp"]
            if qp is not None:
                yield qp


def main() -> int:
    if len(sys.argv) < 4 or sys.argv[1] not in ("text", "npz"):
        print(__doc__, file=sys.stderr)
        return 2
    kind, dst = sys.argv[1:3]
    problems = [qp for src in sys.argv[3:] for qp in qps(src)]
    if kind == "text":
        with open(dst, "w", encoding="utf-8") as out:
            out.write(f"{len(problems)}\n")
            for qp in problems:
                out.write(f"{len(qp['gradient'])} {len(qp['w'])}\n")
                for block in (sum(qp["hessian"], []), qp["gradient"], sum(qp["g"], []), qp["w"]):
                    out.write(" ".join(repr(float(v)) for v in block) + "\n")
    else:
        import numpy as np

        np.savez(
            dst,
            H=np.array([qp["hessian"] for qp in problems]),
            f=np.array([qp["gradient"] for qp in problems]),
            G=np.array([qp["g"] for qp in problems]),
            w=np.array([qp["w"] for qp in problems]),
            x=np.array([qp["solution"] for qp in problems]),
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
