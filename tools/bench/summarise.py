#!/usr/bin/env python3
"""Medians and ratios from the RUN lines of tools/bench/compare.sh.

usage: summarise.py RAW_FILE   (prints a Markdown table)
"""
import re
import statistics
import sys
from collections import defaultdict

rates = defaultdict(list)   # (n, code, np) -> [psteps/s]
by_rep = defaultdict(dict)  # (n, code, np) -> {round: psteps/s}
zs = defaultdict(list)
for line in open(sys.argv[1]):
    if not line.startswith("RUN "):
        continue
    f = dict(kv.split("=", 1) for kv in line.split()[1:])
    key = (int(f["n"]), f["code"], int(f["np"]))
    p = float(f["psteps"])
    if p == p:  # not NaN
        rates[key].append(p)
        by_rep[key][int(f["rep"])] = p
    z = float(f["z"])
    if z == z:
        zs[key].append(z)

sizes = sorted({k[0] for k in rates})
codes = [c for c in ("triax", "lammps", "liggghts", "yade") if any(k[1] == c for k in rates)]
label = {"triax": "triax", "lammps": "LAMMPS", "liggghts": "LIGGGHTS", "yade": "YADE (frictmat)"}


def med(key):
    v = rates.get(key)
    return statistics.median(v) if v else float("nan")


def per_round(num, den):
    """num / den in each round that has both (a failed run leaves its round out)."""
    a, b = by_rep.get(num, {}), by_rep.get(den, {})
    return [a[r] / b[r] for r in sorted(a) if r in b]


def cell(key):
    v = rates.get(key)
    if not v:
        return "–"
    return "%.2f (%d)" % (statistics.median(v) / 1e6, len(v))


head = "| code | " + " | ".join("%dk, %s" % (n // 1000, "1 proc" if p == 1 else "2 procs") for n in sizes for p in (1, 2)) + " | Z (contacts/particle) |"
print("Medians, million particle-steps per second (runs):\n")
print(head)
print("|" + "---|" * (2 * len(sizes) + 2))
for c in codes:
    zcol = ", ".join("%dk %.2f" % (n // 1000, statistics.median(zs[(n, c, 1)])) for n in sizes if zs.get((n, c, 1)))
    print("| %s | %s | %s |" % (label[c], " | ".join(cell((n, c, p)) for n in sizes for p in (1, 2)), zcol or "–"))

if "triax" in codes:
    print("\nRatios of medians, triax / peer (same number of threads / processes):\n")
    print("| peer | " + " | ".join("%dk, %s" % (n // 1000, "1" if p == 1 else "2") for n in sizes for p in (1, 2)) + " |")
    print("|" + "---|" * (2 * len(sizes) + 1))
    for c in codes:
        if c == "triax":
            continue
        print("| %s | %s |" % (label[c], " | ".join("%.2f" % (med((n, "triax", p)) / med((n, c, p))) for n in sizes for p in (1, 2))))
    print("\n2-thread / 1-thread scaling:\n")
    print("| code | " + " | ".join("%dk" % (n // 1000) for n in sizes) + " |")
    print("|" + "---|" * (len(sizes) + 1))
    for c in codes:
        print("| %s | %s |" % (label[c], " | ".join("%.2f" % (med((n, c, 2)) / med((n, c, 1))) for n in sizes)))
    # Two-thread scaling within each round, for every code; and, where the
    # rounds ran two one-thread triax runs at once (code triax-x2), what the
    # host gave two independent processes in that round.
    print("\nPer-round 2-thread / 1-thread scaling (median of rounds):\n")
    for n in sizes:
        for c in codes:
            r = per_round((n, c, 2), (n, c, 1))
            if not r:
                continue
            print("- %dk, %s: %.2f (rounds: %s)" % (n // 1000, label[c], statistics.median(r), ", ".join("%.2f" % x for x in r)))
        r = per_round((n, "triax-x2", 2), (n, "triax", 1))
        if r:
            print("- %dk, two one-thread triax runs at once, their sum / the round's one-thread run: %.2f (rounds: %s)"
                  % (n // 1000, statistics.median(r), ", ".join("%.2f" % x for x in r)))
    # Ratios within each round (same moment of machine load), then their median.
    print("\nPer-round ratio triax / fastest peer (median of rounds):\n")
    for n in sizes:
        for p in (1, 2):
            peers = [c for c in codes if c != "triax" and rates.get((n, c, p))]
            if not peers:
                continue
            best = max(peers, key=lambda c: med((n, c, p)))
            r = per_round((n, "triax", p), (n, best, p))
            if not r:
                continue
            print("- %dk, %d: triax / %s = %.2f (rounds: %s)" % (n // 1000, p, label[best], statistics.median(r), ", ".join("%.2f" % x for x in r)))
