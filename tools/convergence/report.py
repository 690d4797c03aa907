#!/usr/bin/env python3
"""The quasi-static convergence study's table and plot (docs/validation.md,
"Quasi-static convergence") from the test folders of one or more study
folders: each test's protocol (shear damping, dashpots, inertial number) is
read from its config.toml, its results from summary.json and timeseries.csv.

    python3 tools/convergence/report.py --plot docs/img/convergence.png STUDY_DIR...

prints one markdown table per specimen (grouped by d50) and, with --plot,
draws q_peak and the plateau mean q (3-6% axial strain) against the inertial
number, one line per protocol (needs matplotlib).
"""

import argparse
import csv
import json
import math
import os
import sys
import tomllib


def protocol(cfg):
    t, c = cfg["test"], cfg["contact"]
    alpha = t.get("shear_local_damping", t["local_damping"])
    velocity = t.get("shear_damping_velocity", "absolute")
    beta = (c.get("damping_normal", 0.0), c.get("damping_shear", 0.0))
    if alpha == 0.0:
        local = "no local damping"
    else:
        local = f"local {alpha:g} {'fluct.' if velocity == 'fluctuating' else 'abs.'}"
    dash = f", dashpots {beta[0]:g}/{beta[1]:g}" if any(beta) else ""
    return local + dash


def shear_rows(folder):
    with open(os.path.join(folder, "timeseries.csv"), newline="") as f:
        return [r for r in csv.DictReader(f) if r["stage"] == "shear"]


def plateau(rows, lo=0.03, hi=0.06):
    q = [float(r["q_kpa"]) for r in rows if lo <= float(r["axial_strain"]) <= hi + 1e-9]
    return sum(q) / len(q) if q else math.nan


def collect(dirs):
    tests = []
    for d in dirs:
        for name in sorted(os.listdir(d)):
            folder = os.path.join(d, name)
            summary = os.path.join(folder, "summary.json")
            if not os.path.isfile(summary):
                continue
            with open(summary) as f:
                s = json.load(f)
            if s.get("status") != "finished":
                continue
            with open(os.path.join(folder, "config.toml"), "rb") as f:
                cfg = tomllib.load(f)
            rows = shear_rows(folder)
            shear = [st for st in s["stages"] if st["stage"] == "shear"]
            tests.append(
                {
                    "test": f"{os.path.basename(d)}/{name}",
                    "d50": round(s["d50_mm"], 2),
                    "protocol": protocol(cfg),
                    "inertial": s["derived"]["inertial_number"],
                    "s": s,
                    "plateau": plateau(rows),
                    "final": float(rows[-1]["axial_strain"]) if rows else math.nan,
                    "shear_steps": shear[0]["steps"] if shear else 0,
                }
            )
    return tests


def fmt(v, digits=1, scale=1.0, sign=False):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    return f"{v * scale:+.{digits}f}" if sign else f"{v * scale:.{digits}f}"


def table(tests):
    head = (
        "| protocol (shear stage) | I | q_peak kPa at ε1 | plateau q (3–6%) | φ tensor | "
        "φ platens | ψ / ψ secant | E50 MPa | σ3 dev. | platen dev. | max unbal. | "
        "shear steps | wall |"
    )
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    for t in sorted(tests, key=lambda t: (t["protocol"], -t["inertial"])):
        s, qs = t["s"], t["s"].get("quasi_static", {})
        plateau = fmt(t["plateau"]) if t["final"] >= 0.06 - 1e-6 else "—"
        out.append(
            "| {} | {:.0e} | {} at {}% | {} | {}° | {}° | {}° / {}° | {} | {}% | {}% | {} | {} | {} |".format(
                t["protocol"],
                t["inertial"],
                fmt(s.get("q_peak_kpa")),
                fmt(s.get("axial_strain_at_peak"), 1, 100),
                plateau,
                fmt(s.get("friction_angle_deg"), 2),
                fmt(s.get("friction_angle_platen_deg"), 2),
                fmt(s.get("dilatancy_angle_deg")),
                fmt(s.get("dilatancy_angle_secant_deg")),
                fmt(s.get("e50_mpa")),
                fmt(qs.get("radial_stress_deviation"), 1, 100, True),
                fmt(qs.get("platen_stress_deviation"), 1, 100, True),
                fmt(qs.get("max_unbalanced_ratio"), 3),
                t["shear_steps"],
                f"{s['wall_time_s'] / 60:.1f} min",
            )
        )
    return "\n".join(out)


def plot(tests, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = sorted({t["d50"] for t in tests}, reverse=True)
    fig, axes = plt.subplots(1, len(sizes), figsize=(6.2 * len(sizes), 4.4), squeeze=False)
    for ax, d in zip(axes[0], sizes):
        mine = [t for t in tests if t["d50"] == d]
        for k, p in enumerate(sorted({t["protocol"] for t in mine})):
            pts = sorted((t for t in mine if t["protocol"] == p), key=lambda t: t["inertial"])
            i = [t["inertial"] for t in pts]
            colour = f"C{k}"
            ax.plot(i, [t["s"]["q_peak_kpa"] for t in pts], "o-", color=colour, label=f"{p}: q_peak")
            full = [t for t in pts if t["final"] >= 0.06 - 1e-6]
            if full:
                ax.plot(
                    [t["inertial"] for t in full],
                    [t["plateau"] for t in full],
                    "s--",
                    color=colour,
                    mfc="none",
                    label=f"{p}: plateau q (3–6%)",
                )
        ax.set_xscale("log")
        ax.set_xlabel("inertial number I")
        ax.set_ylabel("q (kPa), contact tensor")
        ax.set_title(f"uniform {d:g} mm, σ3 = 150 kPa")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6.5)
    fig.tight_layout()
    fig.savefig(path, dpi=130)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--plot")
    a = ap.parse_args()
    tests = collect(a.dirs)
    if not tests:
        sys.exit("no finished test in " + ", ".join(a.dirs))
    for d in sorted({t["d50"] for t in tests}, reverse=True):
        print(f"\nuniform {d:g} mm\n")
        print(table([t for t in tests if t["d50"] == d]))
    if a.plot:
        plot(tests, a.plot)


if __name__ == "__main__":
    main()
