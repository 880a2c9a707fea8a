#!/usr/bin/env python3
"""Distribution of per-call instruction counts (one integer a line).

usage: count_stats.py <counts.txt>...   (the files are pooled)
prints: n median p99 worst mean   (median = lower median, p99 = nearest rank)
"""
import math
import sys


def lower_median(ranked):
    """The lower median of counts sorted ascending (the median every report uses)."""
    return ranked[(len(ranked) - 1) // 2]


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    counts = []
    for path in sys.argv[1:]:
        with open(path, encoding="utf-8") as f:
            counts += [int(line) for line in f if line.strip()]
    if not counts:
        print("error: no counts", file=sys.stderr)
        return 1
    counts.sort()
    n = len(counts)
    median = lower_median(counts)
    p99 = counts[math.ceil(0.99 * n) - 1]
    print(n, median, p99, counts[-1], round(sum(counts) / n))
    return 0


if __name__ == "__main__":
    sys.exit(main())
