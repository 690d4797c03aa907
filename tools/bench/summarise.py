#!/usr/bin/env python3
"""Medians and ratios from the RUN lines of tools/bench/compare.sh.

usage: summarise.py RAW_FILE [STAGES_FILE]   (prints Markdown tables)

STAGES_FILE: triax's stage seconds kept by compare.sh (default: the
triax-stages.txt beside RAW_FILE, if there is one).
"""
import os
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

# Load on a shared host only slows a run down, so the fastest of many rounds
# estimates what each configuration does on a quiet host. A two-thread run is
# fast only when both cores are free at once, which is rarer than one free
# core, so the ratio of the bests leans against the two-thread scaling.
print("\nBest of rounds (the fastest run of each), million particle-steps per second:\n")
for n in sizes:
    for c in codes:
        b1 = max(rates.get((n, c, 1), [float("nan")]))
        b2 = max(rates.get((n, c, 2), [float("nan")]))
        print("- %dk, %s: 1: %.2f, 2: %.2f, 2 / 1: %.2f" % (n // 1000, label[c], b1 / 1e6, b2 / 1e6, b2 / b1))
    if rates.get((n, "triax-x2", 2)) and rates.get((n, "triax", 1)):
        b = max(rates[(n, "triax-x2", 2)])
        print("- %dk, two one-thread triax runs at once (sum): %.2f, / triax's one-thread best: %.2f"
              % (n // 1000, b / 1e6, b / max(rates[(n, "triax", 1)])))
    for p in (1, 2):
        peers = [c for c in codes if c != "triax" and rates.get((n, c, p))]
        if "triax" in codes and peers and rates.get((n, "triax", p)):
            best = max(peers, key=lambda c: max(rates[(n, c, p)]))
            print("- %dk, %d: best triax / best %s = %.2f"
                  % (n // 1000, p, label[best], max(rates[(n, "triax", p)]) / max(rates[(n, best, p)])))

# The rounds whose one-thread triax run is among the fastest quarter of all
# of them: moments when the host gave triax a core. Chosen on the one-thread
# run, the denominator of the scaling, so the choice can only lower it.
for n in sizes:
    one = by_rep.get((n, "triax", 1), {})
    if len(one) < 4:
        continue
    cut = sorted(one.values())[(3 * len(one)) // 4]
    quiet = {r for r, v in one.items() if v >= cut}
    print("\nPer-round 2-thread / 1-thread scaling, %dk, in the %d rounds whose one-thread triax run is"
          " in the fastest quarter (≥ %.2f M/s):\n" % (n // 1000, len(quiet), cut / 1e6))
    for c in codes + (["triax-x2"] if rates.get((n, "triax-x2", 2)) else []):
        num = by_rep.get((n, c, 2), {})
        den = one if c == "triax-x2" else by_rep.get((n, c, 1), {})
        r = [num[k] / den[k] for k in sorted(quiet) if k in num and k in den]
        if r:
            name = label.get(c, "two one-thread triax runs at once, sum / triax one-thread")
            print("- %s: %.2f (rounds: %s)" % (name, statistics.median(r), ", ".join("%.2f" % x for x in r)))

# triax's stage seconds, kept by compare.sh beside the raw file: per stage the
# median seconds on one and on two threads and the per-round speed-up, so that
# the stage that holds the two-thread scaling back can be read off.
stages_file = sys.argv[2] if len(sys.argv) > 2 else os.path.join(
    os.path.dirname(os.path.abspath(sys.argv[1])), "triax-stages.txt")
if os.path.exists(stages_file):
    secs = defaultdict(dict)  # (n, threads, stage) -> {round: seconds}
    head_re = re.compile(r"^== packing_(\d+)\.txt threads=(\d+) rep=(\d+)")
    stage_re = re.compile(r"^(\S.*?)\s+([0-9.]+)\s+([0-9.]+)%$")
    cur = None
    for line in open(stages_file):
        m = head_re.match(line)
        if m:
            cur = tuple(int(x) for x in m.groups())
            continue
        m = re.match(r"^wall time ([0-9.]+) s", line)
        if cur and m:
            secs[(cur[0], cur[1], "whole timed run")][cur[2]] = float(m.group(1))
            continue
        m = stage_re.match(line.strip())
        if cur and m:
            secs[(cur[0], cur[1], m.group(1))][cur[2]] = float(m.group(2))
    for n in sizes:
        # The stages in the order the runs print them.
        names = list(dict.fromkeys(s for (size, t, s) in secs if size == n and t == 1))
        whole = statistics.median(secs[(n, 1, "whole timed run")].values()) if secs.get((n, 1, "whole timed run")) else 0.0
        # Stages under 0.5% of the run on one thread (the bench scene has no
        # membrane) are left out.
        names = [s for s in names if statistics.median(secs[(n, 1, s)].values()) >= 0.005 * whole]
        if not names:
            continue
        print("\ntriax's stages, %dk: median seconds over the timed steps, and the per-round"
              " one-thread / two-thread time (median, quartiles):\n" % (n // 1000))
        print("| stage | 1 thread (s) | 2 threads (s) | 1T / 2T per round | quartiles |")
        print("|---|---|---|---|---|")
        for s in names:
            one, two = secs[(n, 1, s)], secs.get((n, 2, s), {})
            r = sorted(one[k] / two[k] for k in one if k in two and two[k] > 0)
            q = statistics.quantiles(r, n=4) if len(r) >= 4 else [float("nan")] * 3
            print("| %s | %.4f | %.4f | %.2f | %.2f–%.2f |" % (
                s, statistics.median(one.values()), statistics.median(two.values()) if two else float("nan"),
                statistics.median(r) if r else float("nan"), q[0], q[2]))
        # Within one run both stages see the same host, so their ratio
        # compares the stages' scaling with the host's state divided out.
        for t in (1, 2):
            c, g = secs.get((n, t, "contact forces"), {}), secs.get((n, t, "gather and integrate"), {})
            r = sorted(g[k] / c[k] for k in g if k in c and c[k] > 0)
            if r:
                print("%s- gather and integrate / contact forces within each %d-thread run: median %.3f (%d runs)"
                      % ("\n" if t == 1 else "", t, statistics.median(r), len(r)))
