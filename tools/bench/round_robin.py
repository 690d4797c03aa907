#!/usr/bin/env python3
# Round-robin of short `triax bench` runs for several binaries (the order
# rotated every round, reversed every other cycle): per round, the ratio of
# each binary's contact-stage time and rate to the first's; medians and
# quartiles of those ratios. On a host whose speed swings from minute to
# minute, runs adjacent in time are the comparable ones.
#
#   tools/bench/round_robin.py ROUNDS STEPS PACKING BIN [BIN ...]   (env: THREADS [1])
import os, re, statistics, subprocess, sys
n, steps, pack, bins = int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4:]
def run(b):
    out = subprocess.run([b, "bench", "--packing", pack, "--dt", "2e-6", "--steps", steps, "--warmup", "100",
                          "--threads", os.environ.get("THREADS", "1")],
                         capture_output=True, text=True).stdout
    return (float(re.search(r"contact forces\s+([0-9.]+)", out).group(1)),
            float(re.search(r"particle_steps_per_s=(\d+)", out).group(1)))
res = {b: [] for b in bins}
for k in range(n):
    order = bins[k % len(bins):] + bins[:k % len(bins)]
    if (k // len(bins)) % 2: order = order[::-1]
    for b in order: res[b].append(run(b))
def q(v):
    v = sorted(v); m = len(v)
    return f"{statistics.median(v):.3f} ({v[m//4]:.3f}-{v[(3*m)//4]:.3f})"
print(f"{n} rounds of {steps} steps on {pack}, {os.environ.get('THREADS', '1')} thread(s); ratios to {bins[0]}")
for b in bins:
    c = [x[0] / y[0] for x, y in zip(res[b], res[bins[0]])]
    r = [x[1] / y[1] for x, y in zip(res[b], res[bins[0]])]
    print(f"  {b}: contact time {q(c)}, rate {q(r)}; rate median {statistics.median(x[1] for x in res[b])/1e6:.2f} M/s")
