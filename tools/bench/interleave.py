#!/usr/bin/env python3
# Interleaved rounds of `triax bench` for several binaries (the order reversed
# every other round): per binary the median and best rate, the median and
# least user CPU seconds of the run (getrusage of the child), the median and
# least user cycles where the host exposes hardware counters (perf stat; a
# KVM guest may not: then the cycles are left out and said so), and the
# contact and gather/integrate stage seconds. The least cycles (else the
# least user seconds) is the steadiest figure on a noisy host.
#
#   tools/bench/interleave.py ROUNDS STEPS PACKING THREADS BIN [BIN ...]
import os
import re
import shutil
import statistics
import subprocess
import sys

# What each run reports: (name, pattern on triax's output).
FIGURES = [
    ("rate", r"particle_steps_per_s=(\d+)"),
    ("contact", r"contact forces\s+([0-9.]+)"),
    ("gather", r"gather and integrate\s+([0-9.]+)"),
]
CYCLES = r"^(\d+),,cycles"


def counters_available():
    """Whether `perf stat -e cycles:u` counts here (not `<not supported>`)."""
    if shutil.which("perf") is None:
        return False
    out = subprocess.run(["perf", "stat", "-e", "cycles:u", "-x,", "true"],
                         capture_output=True, text=True)
    return re.search(CYCLES, out.stderr, re.M) is not None


def run(cmd):
    """The child's output and its user CPU seconds."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    txt = p.stdout.read()
    _, status, usage = os.wait4(p.pid, 0)
    if status != 0:
        sys.exit(f"{' '.join(cmd)} failed (wait status {status}):\n{txt}")
    return txt, usage.ru_utime


rounds, steps, packing, threads = int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
bins = sys.argv[5:]
cycles = counters_available()
if not cycles:
    print("perf cycles:u not available on this host: user CPU seconds only")
runs = {b: [] for b in bins}
for r in range(rounds):
    for b in bins if r % 2 == 0 else bins[::-1]:
        cmd = [b, "bench", "--packing", packing, "--steps", steps, "--threads", threads,
               "--dt", "2e-6"]
        if cycles:
            cmd = ["perf", "stat", "-e", "cycles:u", "-x,"] + cmd
        txt, user = run(cmd)
        fig = {k: float(re.search(p, txt, re.M).group(1)) for k, p in FIGURES}
        fig["user"] = user
        if cycles:
            fig["cycles"] = float(re.search(CYCLES, txt, re.M).group(1))
        runs[b].append(fig)
for b in bins:
    col = {k: [run[k] for run in runs[b]] for k in runs[b][0]}
    med = {k: statistics.median(v) for k, v in col.items()}
    print(f"{b}: contact forces s median {med['contact']:.3f} min {min(col['contact']):.3f}; "
          f"gather+integrate median {med['gather']:.3f} min {min(col['gather']):.3f}")
    counted = (f"cycles median {med['cycles'] / 1e9:.2f} min {min(col['cycles']) / 1e9:.2f} G; "
               if cycles else "")
    print(f"{b}: rate median {med['rate'] / 1e6:.2f} best {max(col['rate']) / 1e6:.2f} M/s; "
          f"{counted}user s median {med['user']:.2f} min {min(col['user']):.2f}  "
          f"(rates {' '.join(f'{x / 1e6:.2f}' for x in col['rate'])})")
