#!/usr/bin/env python3
# Interleaved rounds of `triax bench` for several binaries (the order reversed
# every other round): per binary the median and best rate, the median and
# least user cycles (perf stat), and the contact and gather/integrate stage
# seconds. The least cycles is the steadiest figure on a noisy host.
#
#   tools/bench/interleave.py ROUNDS STEPS PACKING THREADS BIN [BIN ...]
import re
import statistics
import subprocess
import sys

# What each run reports: (name, pattern on perf's and triax's output).
FIGURES = [
    ("rate", r"particle_steps_per_s=(\d+)"),
    ("cycles", r"^(\d+),,cycles"),
    ("contact", r"contact forces\s+([0-9.]+)"),
    ("gather", r"gather and integrate\s+([0-9.]+)"),
]

rounds, steps, packing, threads = int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
bins = sys.argv[5:]
runs = {b: [] for b in bins}
for r in range(rounds):
    for b in bins if r % 2 == 0 else bins[::-1]:
        cmd = ["perf", "stat", "-e", "cycles:u", "-x,", b, "bench", "--packing", packing,
               "--steps", steps, "--threads", threads, "--dt", "2e-6"]
        out = subprocess.run(cmd, capture_output=True, text=True)
        txt = out.stdout + out.stderr
        runs[b].append({k: float(re.search(p, txt, re.M).group(1)) for k, p in FIGURES})
for b in bins:
    col = {k: [run[k] for run in runs[b]] for k, _ in FIGURES}
    med = {k: statistics.median(v) for k, v in col.items()}
    print(f"{b}: contact forces s median {med['contact']:.3f} min {min(col['contact']):.3f}; "
          f"gather+integrate median {med['gather']:.3f} min {min(col['gather']):.3f}")
    print(f"{b}: rate median {med['rate'] / 1e6:.2f} best {max(col['rate']) / 1e6:.2f} M/s; "
          f"cycles median {med['cycles'] / 1e9:.2f} min {min(col['cycles']) / 1e9:.2f} G  "
          f"(rates {' '.join(f'{x / 1e6:.2f}' for x in col['rate'])})")
