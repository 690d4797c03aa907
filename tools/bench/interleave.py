#!/usr/bin/env python3
# Interleaved rounds of `triax bench` for several binaries (the order reversed
# every other round): per binary the median and best rate, the median and
# least user cycles (perf stat), and the contact and gather/integrate stage
# seconds. The least cycles is the steadiest figure on a noisy host.
#
#   tools/bench/interleave.py ROUNDS STEPS PACKING THREADS BIN [BIN ...]
import subprocess, sys, statistics, re
rounds, steps, packing, threads = int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
bins = sys.argv[5:]
res = {b: [] for b in bins}
for r in range(rounds):
    for b in (bins if r % 2 == 0 else bins[::-1]):
        out = subprocess.run(["perf", "stat", "-e", "cycles:u", "-x,", b, "bench", "--packing", packing,
                              "--steps", steps, "--threads", threads, "--dt", "2e-6"], capture_output=True, text=True)
        txt = out.stdout + out.stderr
        rate = float(re.search(r"particle_steps_per_s=(\d+)", txt).group(1))
        cyc = float(re.search(r"^(\d+),,cycles", txt, re.M).group(1))
        cf = float(re.search(r"contact forces\s+([0-9.]+)", txt).group(1)); gi = float(re.search(r"gather and integrate\s+([0-9.]+)", txt).group(1))
        res[b].append((rate, cyc, cf, gi))
for b in bins:
    rates = [x[0] for x in res[b]]; cyc = [x[1] for x in res[b]]
    cf = [x[2] for x in res[b]]; gi = [x[3] for x in res[b]]
    print(f"{b}: contact forces s median {statistics.median(cf):.3f} min {min(cf):.3f}; gather+integrate median {statistics.median(gi):.3f} min {min(gi):.3f}")
    print(f"{b}: rate median {statistics.median(rates)/1e6:.2f} best {max(rates)/1e6:.2f} M/s; cycles median {statistics.median(cyc)/1e9:.2f} min {min(cyc)/1e9:.2f} G  (rates {' '.join(f'{x/1e6:.2f}' for x in rates)})")
