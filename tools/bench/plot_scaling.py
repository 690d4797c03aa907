#!/usr/bin/env python3
"""The cost-against-size figure of docs/benchmarks.md from the raw.txt that
tools/bench/scaling.sh writes: on the left the median particle-steps per
second against the number of spheres (one line per thread count, every run
as a dot), on the right the peak resident memory per sphere.

    python3 tools/bench/plot_scaling.py RAW.txt OUT.png [TITLE]

Needs matplotlib (not a dependency of triax: `pip install matplotlib`).
"""
import re
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    """{(spheres, threads): [(rate, rss_kb), ...]} from scaling.sh's lines."""
    runs = {}
    for line in open(path):
        fields = dict(re.findall(r"(\w+)=([0-9.eE+-]+)", line))
        if "particle_steps_per_s" not in fields:
            continue
        key = (int(fields["n"]), int(fields["threads"]))
        runs.setdefault(key, []).append(
            (float(fields["particle_steps_per_s"]), int(fields["maxrss_kb"])))
    if not runs:
        sys.exit(f"{path}: no runs of scaling.sh in it")
    return runs


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    runs = read(sys.argv[1])
    title = sys.argv[3] if len(sys.argv) == 4 else ""
    fig, (rate_ax, mem_ax) = plt.subplots(1, 2, figsize=(10, 4))
    for threads in sorted({t for _, t in runs}):
        sizes = sorted(n for n, t in runs if t == threads)
        medians = [statistics.median(r for r, _ in runs[(n, threads)]) / 1e6 for n in sizes]
        line, = rate_ax.plot(sizes, medians, "o-", label=f"{threads} thread{'s' * (threads > 1)}")
        for n in sizes:
            rate_ax.plot([n] * len(runs[(n, threads)]), [r / 1e6 for r, _ in runs[(n, threads)]],
                         ".", color=line.get_color(), alpha=0.4)
        rss = [max(m for _, m in runs[(n, threads)]) * 1024 / n for n in sizes]
        mem_ax.plot(sizes, rss, "o-", color=line.get_color(), label=line.get_label())
    rate_ax.set(xscale="log", xlabel="spheres", ylabel="million particle-steps per second",
                ylim=(0, None), title="throughput (median of the rounds; dots: each run)")
    mem_ax.set(xscale="log", xlabel="spheres", ylabel="peak RSS per sphere (bytes)",
               ylim=(0, None), title="memory")
    for ax in (rate_ax, mem_ax):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)


if __name__ == "__main__":
    main()
