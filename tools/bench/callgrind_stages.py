#!/usr/bin/env python3
# Per-step instructions and branch mispredicts by stage from two
# `callgrind_annotate --inclusive=no` listings of runs S1 and S2 steps long
# (tools/bench/callgrind_stages.sh): a stage is the `pulp` dispatch of one
# loop type (`ContactRun<GrainPairs>`, `ScatterAll`, `Integrate`, ...), which
# every function inlined into it is counted with; the rest is "other".
#
#   tools/bench/callgrind_stages.py ANNOTATE_S1 ANNOTATE_S2 STEPS
import collections
import re
import sys

STAGE = re.compile(r"Impl<triax_core::world::([A-Za-z]+(?:<triax_core::world::[A-Za-z]+>)?)")


def load(path):
    """Per stage: (instructions, mispredicted conditional branches)."""
    ir, bcm = collections.Counter(), collections.Counter()
    for line in open(path):
        if "PROGRAM TOTALS" in line:
            continue
        # Ir Bc Bcm Bi Bim, each a count (with its share) or ".", then the function.
        cols = re.sub(r"\(\s*[\d.]+%\)", " ", line).split()
        if len(cols) < 6 or not re.fullmatch(r"[\d,]+", cols[0]):
            continue
        count = [0 if c == "." else int(c.replace(",", "")) for c in cols[:5]]
        s = STAGE.search(line)
        key = s.group(1).replace("triax_core::world::", "") if s else "other"
        ir[key] += count[0]
        bcm[key] += count[2]
    return ir, bcm


def main():
    (ia, ma), (ib, mb) = load(sys.argv[1]), load(sys.argv[2])
    steps = float(sys.argv[3])
    keys = set(ia) | set(ib)
    per = {k: ((ib[k] - ia[k]) / steps, (mb[k] - ma[k]) / steps) for k in keys}
    total = sum(v[0] for v in per.values())
    print(f"{'stage':<24} {'instructions/step':>18} {'share':>6} {'mispredicts/step':>17}")
    for k, (i, m) in sorted(per.items(), key=lambda kv: -kv[1][0]):
        if i > 0.001 * total:
            print(f"{k:<24} {i / 1e6:16.3f} M {100 * i / total:5.1f}% {m / 1e3:15.2f} k")
    print(f"{'total':<24} {total / 1e6:16.3f} M")


if __name__ == "__main__":
    main()
