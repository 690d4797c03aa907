#!/usr/bin/env python3
"""Write the generated parts of docs/paper-reproduction.md from a finished
`paper` study folder (today `docs/paper/deformability-run/`).

    python3 docs/paper/refresh.py [--check] docs/paper-reproduction.md docs/paper/deformability-run

With --check it writes nothing and fails when the page's tables are not
what the folder gives (`.ci/run` runs it so).

Every table of numbers in the page lies between a pair of markers,

    <!-- generated: KIND [ARGUMENT] -->
    ...
    <!-- end generated -->

and is written again here from the study's own files: `results.csv` (one
row per test), `results_by_configuration.csv` (replicate means and 95%
intervals), `summary.md` (the regressions with their slopes' intervals, the
Mohr-Coulomb envelopes), each test's `timeseries.csv` and `summary.json`
(the quasi-static figures) and `plots/` (the figures). The prose between
the markers is written by hand from these tables. KIND is one of:

    claims              the reference paper's claims set against the regressions
    tests GROUP         every test of a block (GROUP: the results' group, or its first word)
    replicates GROUP    the block's configurations: mean +- 95% interval of the seeds
    quasi-static        SPEC 5.3's figures per block, from every test's records
    envelopes           the Mohr-Coulomb envelopes (summary.md)
    regressions         the lines against the size parameter (summary.md)
    cost                steps per block and the run time `triax check`'s model gives
    plots GROUP         the block's figures (`plots mohr`: the Mohr circles)
    arm DIR [against RUN] [CONFIG...]
                        a case-2 arm kept in DIR (relative to the page), by size, with the
                        tests of CONFIG joined in, against the means of this study (or of
                        the run kept in RUN, relative to the page, whose tests are joined)
    compare DIR GROUP   another whole run of the preset kept in DIR (relative to the page):
                        the block's configuration means in both, and both regressions
"""

import csv
import json
import math
import os
import re
import sys

# The paper's claims (Pham, Zaman & Vu 2021, as issue 18 quotes them): the
# two ends of each case's range of the size parameter. Case I is stated at
# sigma3 = 35 kPa. q_peak in cases II-IV is stated as a relative change; its
# start is the paper's calibration point (uniform 4 mm at 150 kPa: 435 kPa)
# for II and III, and for IV uniform 12 mm (II's end, 435 kPa * 0.63).
Q_CAL = 435.0
CLAIMS = [
    # case, configuration group, size parameter, x0, x1, regression σ3, claims
    ("I", "case1 confining_pressure_kpa=35", "d_max", 8.0, 12.0, "σ3 = 35 kPa", [
        ("q_peak_platen_kpa", "q_peak", 130.0, 142.0, "130 → 142 kPa"),
        ("friction_angle_platen_deg", "φ", 38.1, 42.3, "38.1° → 42.3°"),
        ("dilatancy_angle_deg", "ψ", 9.7, 15.1, "9.7° → 15.1°"),
    ]),
    ("II", "case2", "d", 4.0, 12.0, "σ3 = 150 kPa", [
        ("q_peak_platen_kpa", "q_peak", Q_CAL, Q_CAL * 0.63, "falls almost 37%"),
        ("friction_angle_platen_deg", "φ", 36.3, 28.5, "36.3° → 28.5°"),
        ("dilatancy_angle_deg", "ψ", 5.1, 0.0, "5.1° → 0°"),
    ]),
    ("III", "case3", "d_L", 4.0, 12.0, "σ3 = 150 kPa", [
        ("q_peak_platen_kpa", "q_peak", Q_CAL, Q_CAL * 1.47, "rises 47%"),
        ("friction_angle_platen_deg", "φ", 36.3, 43.0, "36.3° → 43.0°"),
        ("dilatancy_angle_deg", "ψ", 5.1, 16.0, "5.1° → 16.0°"),
    ]),
    ("IV", "case4", "d_S", 12.0, 4.0, "σ3 = 150 kPa", [
        ("q_peak_platen_kpa", "q_peak", Q_CAL * 0.63, Q_CAL * 0.63 * 2.2, "rises more than 120%"),
        ("friction_angle_platen_deg", "φ", 28.5, 43.0, "28.5° → 43.0°"),
        ("dilatancy_angle_deg", "ψ", 0.0, 16.0, "0° → 16.0°"),
    ]),
]

# What each block varies, the column's head and how to read it from a row.
SIZE = {
    "stiffness": ("kn = ks (MN/m)", lambda r: float(r["contact.kn_n_per_m"]) / 1e6),
    "friction": ("μ", lambda r: float(r["contact.friction"])),
    "steel": ("σ3 (kPa)", lambda r: float(r["test.confining_pressure_kpa"])),
    "case1": ("d_max (mm)", lambda r: float(r["specimen.gradation.max_mm"])),
    "case2": ("d (mm)", lambda r: float(r["specimen.gradation.diameter_mm"])),
    "case3": ("d_L (mm)", lambda r: json.loads(r["specimen.gradation.diameters_mm"])[1]),
    "case4": ("d_S (mm)", lambda r: json.loads(r["specimen.gradation.diameters_mm"])[0]),
}

TOLERANCE = 0.02  # SPEC 5.3: both stress deviations within 2%


def block(group):
    return group.split()[0]


def num(x, digits, signed=False):
    try:
        v = float(x)
    except (TypeError, ValueError):
        return ""
    if math.isnan(v):
        return ""
    return f"{v:+.{digits}f}" if signed else f"{v:.{digits}f}"


def size_text(v):
    return f"{v:g}"


def table(head, rows):
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return out


class Study:
    def __init__(self, folder):
        self.folder = folder
        with open(os.path.join(folder, "results.csv"), newline="") as f:
            self.tests = list(csv.DictReader(f))
        with open(os.path.join(folder, "results_by_configuration.csv"), newline="") as f:
            self.configs = list(csv.DictReader(f))
        with open(os.path.join(folder, "summary.md")) as f:
            self.summary = f.read().split("\n")
        self._qs = {}

    def in_block(self, rows, group):
        return [r for r in rows if r["group"] == group or block(r["group"]) == group]

    def regression(self, grp, sigma3, result):
        """(slope, low, high, points) of summary.md's line for one result."""
        for line in self.summary:
            cells = [c.strip() for c in line.strip("|").split("|")]
            if len(cells) == 9 and cells[0] == grp and cells[1] == sigma3 and cells[2] == result:
                m = re.match(r"(\S+) ± \S+ \[(\S+), (\S+)\]", cells[7])
                return float(m[1]), float(m[2]), float(m[3]), int(cells[8])
        raise KeyError(f"summary.md has no regression for {grp} {sigma3} {result}")

    def summary_table(self, heading):
        """The first table under `heading` in summary.md, and the paragraph after it."""
        k = self.summary.index(heading) + 1
        while not self.summary[k].startswith("|"):
            k += 1
        rows = []
        while k < len(self.summary) and self.summary[k].startswith("|"):
            rows.append(self.summary[k])
            k += 1
        return rows

    def quasi_static(self, test):
        """SPEC 5.3's figures of one test, from its shear records: the
        extremes through shear (as summary.json's `quasi_static` block), and
        the strain from which the drift terms stay within the tolerance."""
        if test in self._qs:
            return self._qs[test]
        path = os.path.join(self.folder, test)
        with open(os.path.join(path, "timeseries.csv"), newline="") as f:
            shear = [r for r in csv.DictReader(f) if r["stage"] == "shear"]
        with open(os.path.join(path, "summary.json")) as f:
            summary = json.load(f)
        applied = float(summary["confining_pressure_kpa"])

        def col(name):
            return [float(r[name]) for r in shear]

        eps, s1, s3 = col("axial_strain"), col("sigma1_kpa"), col("sigma3_kpa")
        radial = [(v - applied) / applied for v in s3]
        platen = [(p - s) / s for p, s in zip(col("platen_stress_kpa"), s1)]
        rings = [v / applied for v in col("sigma3_rings_kpa")]
        drift = [max(abs(r / applied), abs(a / s)) for r, a, s in
                 zip(col("sigma3_drift_kpa"), col("sigma1_drift_kpa"), s1)]
        extreme = lambda v: max(v, key=abs)
        # Two measurements of the same figure must agree: the run's own.
        q = summary["quasi_static"]
        for mine, theirs in ((extreme(radial), q["radial_stress_deviation"]),
                             (extreme(platen), q["platen_stress_deviation"])):
            if abs(mine - theirs) > 1e-6:
                raise ValueError(f"{test}: {mine} from timeseries.csv, {theirs} in summary.json")
        outside = [k for k, d in enumerate(drift) if d > TOLERANCE]
        settled = 0 if not outside else outside[-1] + 1
        fig = {
            "radial": extreme(radial),
            "rings": extreme(rings),
            "platen": extreme(platen),
            "drift": max(drift),
            "settled_at": eps[settled] if settled < len(eps) else math.nan,
            "drift_after": max(drift[settled:], default=math.nan),
            "peak_at": float(summary["axial_strain_at_peak_platen"]),
            "unbalanced": float(q["max_unbalanced_ratio"]),
        }
        self._qs[test] = fig
        return fig


def finished(rows):
    return [r for r in rows if r["status"] == "finished"]


def gen_claims(study, _):
    head = ["case", "", "the paper", "its slope", "triax, first → last (mean ± 95%)",
            "triax's slope [95% interval]", "points", "agree?"]
    rows = []
    for case, grp, x_name, x0, x1, sigma3, claims in CLAIMS:
        configs = study.in_block(study.configs, grp)
        for result, label, p0, p1, said in claims:
            paper = (p1 - p0) / (x1 - x0)
            slope, low, high, points = study.regression(block(grp), sigma3, result)
            ends = []
            for x in (x0, x1):
                c = next(c for c in configs if SIZE[block(grp)][1](c) == x)
                mean = float(c[f"{result}_mean"])
                lo, hi = c[f"{result}_ci95_low"], c[f"{result}_ci95_high"]
                digits = 1
                ends.append(num(mean, digits) + (f" ± {num((float(hi) - float(lo)) / 2, digits)}"
                                                 if lo else ""))
            if low <= paper <= high and low <= 0 <= high:
                verdict = "cannot tell: the interval holds both 0 and the paper's slope"
            elif low <= paper <= high:
                verdict = "yes: the paper's slope is inside the interval"
            elif (paper > 0 and low > 0) or (paper < 0 and high < 0):
                verdict = "same direction, " + ("smaller" if abs(slope) < abs(paper) else "larger")
            elif low <= 0 <= high:
                verdict = "**no**: no trend (the interval holds 0 and not the paper's slope)"
            else:
                verdict = "**no**: the opposite direction"
            unit = "kPa" if result.startswith("q_") else "°"
            rows.append([
                f"{case} ({x_name} {size_text(x0)} → {size_text(x1)} mm, {sigma3})",
                label, said, f"{paper:+.2f} {unit}/mm",
                " → ".join(ends), f"{slope:+.2f} [{low:+.2f}, {high:+.2f}] {unit}/mm",
                points, verdict,
            ])
    return table(head, rows)


def gen_tests(study, grp):
    name, size = SIZE[grp]
    rows = []
    for r in study.in_block(study.tests, grp):
        if r["status"] != "finished":
            rows.append([r["test"], "", f"*{r['status'] or 'not run'}*"] + [""] * 14)
            continue
        extra = [num(r["test.confining_pressure_kpa"], 0)] if grp == "case1" else []
        rows.append([
            r["test"], size_text(size(r)), *extra, r["seed"], r["n_particles"],
            num(r["porosity"], 3), num(r["interior_porosity"], 3),
            num(r["porosity_minus_jamming"], 3, signed=True),
            num(r["q_peak_platen_kpa"], 1), num(r["friction_angle_platen_deg"], 2),
            num(r["q_peak_kpa"], 1), num(r["friction_angle_deg"], 2),
            num(r["sigma3_at_peak_kpa"], 1), num(r["dilatancy_angle_deg"], 1),
            num(r["dilatancy_angle_secant_deg"], 1), num(r["e50_mpa"], 1),
            num(100 * float(r["axial_strain_at_peak_platen"]), 1), r["steps"],
        ])
    head = ["test", name] + (["σ3 (kPa)"] if grp == "case1" else []) + [
        "seed", "grains", "n after consolidation", "n interior", "n − n_jam",
        "q_peak, platens (kPa)", "φ, platens", "q_peak, tensor (kPa)", "φ, tensor",
        "σ3 tensor at peak (kPa)", "ψ", "ψ secant", "E50 (MPa)", "ε1 at peak (%)", "steps"]
    return table(head, rows)


def gen_replicates(study, grp):
    name, size = SIZE[grp]
    keys = [("q_peak_platen_kpa", 1), ("friction_angle_platen_deg", 2), ("q_peak_kpa", 1),
            ("friction_angle_deg", 2), ("dilatancy_angle_deg", 1),
            ("dilatancy_angle_secant_deg", 1), ("e50_mpa", 1), ("porosity", 3)]
    rows = [[c["configuration"], size_text(size(c)), c["n"], c["seeds"]]
            + [mean_cell(c, key, digits) for key, digits in keys]
            for c in study.in_block(study.configs, grp)]
    head = ["configuration", name, "n", "seeds", "q_peak, platens (kPa)", "φ, platens",
            "q_peak, tensor (kPa)", "φ, tensor", "ψ", "ψ secant", "E50 (MPa)",
            "n after consolidation"]
    return table(head, rows)


def gen_quasi_static(study, _):
    pct = lambda v: f"{100 * v:+.1f}%"
    rows = []
    for grp in SIZE:
        tests = [r["test"] for r in finished(study.in_block(study.tests, grp))
                 if not r.get("same_configuration_as")]
        figs = [study.quasi_static(t) for t in tests]
        spread = lambda key, f=pct: f"{f(min(x[key] for x in figs))} to {f(max(x[key] for x in figs))}"
        late = [x for x in figs if x["settled_at"] >= x["peak_at"]]
        rows.append([
            grp, len(tests), spread("radial"), spread("rings"), spread("platen"),
            f"{100 * max(x['drift'] for x in figs):.1f}%",
            f"{100 * max(x['settled_at'] for x in figs):.1f}%",
            f"{100 * max(x['drift_after'] for x in figs):.2f}%",
            f"{len(late)} of {len(figs)}",
            f"{max(x['unbalanced'] for x in figs):.3f}",
        ])
    head = ["block", "tests", "tensor σ3 − applied", "of it: end rings", "platens − tensor σ1",
            "drift, largest", "drift within 2% from ε1 =", "drift after that, largest",
            "tests whose drift settles after the peak", "largest unbalanced ratio"]
    return table(head, rows)


def gen_envelopes(study, _):
    return study.summary_table("## Mohr–Coulomb envelopes at peak (through the origin)")


def gen_regressions(study, _):
    return study.summary_table("## Regressions on the size parameter")


def check_constants(doc_path):
    """`triax check`'s cost model, from the source it lives in."""
    src = os.path.join(os.path.dirname(os.path.abspath(doc_path)), "..", "crates", "triax",
                       "src", "check.rs")
    text = open(src).read()
    get = lambda name: float(re.search(rf"const {name}: f64 = ([0-9.e+-]+);", text)[1])
    return get("NOMINAL_SECONDS_PER_GRAIN_STEP"), get("NOMINAL_SECONDS_PER_BALL_STEP")


def span(values):
    """`low–high` of sorted values, or the one value."""
    return f"{values[0]}" if values[0] == values[-1] else f"{values[0]}–{values[-1]}"


def gen_cost(study, _, doc_path):
    a, b = check_constants(doc_path)
    rows, total_steps, total_s, total_runs = [], 0, 0.0, 0
    for grp in SIZE:
        tests = finished(study.in_block(study.tests, grp))
        runs = [r for r in tests if not r.get("same_configuration_as")]
        steps = sum(int(r["steps"]) for r in runs)
        seconds = sum(int(r["steps"]) * (a * int(r["n_particles"]) + b * int(r["n_membrane_balls"]))
                      for r in runs)
        grains = sorted(int(r["n_particles"]) for r in runs)
        total_steps, total_s, total_runs = total_steps + steps, total_s + seconds, total_runs + len(runs)
        steps_each = sorted(int(r["steps"]) for r in runs)
        rows.append([grp, len(tests), len(runs), span(grains), span(steps_each),
                     f"{steps / 1e6:.2f} M", f"{seconds / 3600:.2f} h"])
    rows.append(["**all**", len(study.tests), total_runs, "", "", f"{total_steps / 1e6:.2f} M",
                 f"**{total_s / 3600:.1f} h**"])
    head = ["block", "tests", "runs (a repeated configuration is copied)", "grains", "steps per run",
            "steps", "model run time, 2 threads"]
    return table(head, rows) + ["", f"Model: seconds per step = {a * 1e6:.2f} µs × grains + "
                                f"{b * 1e6:.2f} µs × membrane balls (`triax check`'s "
                                "`NOMINAL_SECONDS_PER_*_STEP`, crates/triax/src/check.rs)."]


# Student's t(0.975, df), df = 1..40: the 95% intervals of the arms below.
T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
        2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
        2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
        2.040, 2.037, 2.035, 2.032, 2.030, 2.028, 2.026, 2.024, 2.023, 2.021]


def t975(df):
    if not 1 <= df <= len(T975):
        raise ValueError(f"t(0.975, {df}): the table holds 1 to {len(T975)} degrees of freedom")
    return T975[df - 1]


def mean_half_width(values):
    """Mean and the half-width of its 95% interval (t), or None for one value."""
    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, None
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    return mean, t975(n - 1) * sd / math.sqrt(n)


def slope_interval(xs, ys):
    """Least-squares slope and its 95% interval (t with n - 2 degrees of freedom)."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
    res = sum((y - my - slope * (x - mx)) ** 2 for x, y in zip(xs, ys))
    se = math.sqrt(res / (n - 2) / sxx)
    return slope, t975(n - 2) * se


# The results `arm` and `compare` regress on the size parameter: (result in
# summary.md, label, unit).
COMPARED = [("q_peak_platen_kpa", "q_peak (platens)", "kPa"),
            ("friction_angle_platen_deg", "φ (platens)", "°"),
            ("dilatancy_angle_deg", "ψ", "°")]


# The arm's columns per size: (summary.json key, digits).
ARM_COLUMNS = [("q_peak_platen_kpa", 1), ("friction_angle_platen_deg", 2),
               ("dilatancy_angle_deg", 1), ("e50_mpa", 1), ("porosity", 3),
               ("interior_porosity", 3)]


def values_cell(values, digits):
    """`mean ± half the 95% interval` of raw values (the value alone for one)."""
    mean, half = mean_half_width(values)
    return num(mean, digits) + (f" ± {num(half, digits)}" if half is not None else "")


def gen_arm(study, arg, doc_path):
    """An arm of case 2 run beside a run of the preset (another stiffness
    method or state): its tests' summaries by grain size, with the tests of
    that run's configurations named after the folder joined in (the sizes
    the arm's setting leaves as they are), against that run's own means.
    The run is this study, or the one kept in RUN with `against RUN`."""
    parts = arg.split()
    here = os.path.dirname(os.path.abspath(doc_path))
    folder = os.path.join(here, parts[0])
    base, label = study, "this run"
    if len(parts) > 2 and parts[1] == "against":
        base = Study(os.path.join(here, parts[2]))
        label = os.path.basename(os.path.normpath(parts[2]))
        parts = parts[2:]
    joined = parts[1:]
    points = []  # (summary, joined in from the base run)
    for t in sorted(os.listdir(folder)):
        path = os.path.join(folder, t, "summary.json")
        if os.path.isfile(path):
            points.append((json.load(open(path)), False))
    for r in base.tests:
        if re.sub(r"-s\d+$", "", r["test"]) in joined:
            with open(os.path.join(base.folder, r["test"], "summary.json")) as f:
                points.append((json.load(f), True))
    by_size = {}
    for s, joined_in in points:
        by_size.setdefault(round(s["d50_mm"], 1), []).append((s, joined_in))
    rows = []
    for d in sorted(by_size):
        group = by_size[d]
        get = lambda key: [s[key] for s, _ in group]
        main = next(c for c in base.in_block(base.configs, "case2") if SIZE["case2"][1](c) == d)
        n_joined = sum(j for _, j in group)
        source = (label if n_joined == len(group) else f"arm's and {label}" if n_joined
                  else "arm's")
        rows.append([size_text(d), len(group), source]
                    + [values_cell(get(key), digits) for key, digits in ARM_COLUMNS]
                    + [mean_cell(main, "q_peak_platen_kpa", 1)])
    xs = [round(s["d50_mm"], 1) for s, _ in points]
    out = table(["d (mm)", "specimens", "tests", "q_peak, platens (kPa)", "φ, platens", "ψ",
                 "E50 (MPa)", "n after consolidation", "n interior",
                 f"q_peak, platens (kPa), {label}"], rows)
    for key, what, unit in COMPARED:
        slope, hw = slope_interval(xs, [s[key] for s, _ in points])
        out.append("")
        out.append(f"{what} against d, every specimen ({len(xs)}): slope {slope:+.2f} ± "
                   f"{hw:.2f} {unit}/mm, 95% interval [{slope - hw:+.2f}, {slope + hw:+.2f}].")
    return out


def mean_cell(c, key, digits):
    """`mean ± half the 95% interval` of a configuration row (the mean alone for one seed)."""
    mean, lo, hi = c.get(f"{key}_mean", ""), c.get(f"{key}_ci95_low", ""), c.get(f"{key}_ci95_high", "")
    if not mean:
        return ""
    if not lo:
        return num(mean, digits)
    return f"{num(mean, digits)} ± {num((float(hi) - float(lo)) / 2, digits)}"


def gen_compare(study, arg, doc_path):
    """Another run of the preset (its own results and summary.md, kept in a
    folder beside this one) set against this study, configuration by
    configuration, for one block: the means with their 95% intervals, and
    each run's regression on the size parameter."""
    rel, grp = arg.split(maxsplit=1)
    other = Study(os.path.join(os.path.dirname(os.path.abspath(doc_path)), rel))
    name, size = SIZE[block(grp)]
    mine = {c["configuration"]: c for c in study.in_block(study.configs, grp)}
    theirs = {c["configuration"]: c for c in other.in_block(other.configs, grp)}
    if set(mine) != set(theirs):
        raise ValueError(f"{rel} and {study.folder} hold different configurations of {grp}")
    rows = []
    for conf, c in mine.items():
        o = theirs[conf]
        rows.append([conf, size_text(size(c)), c["n"],
                     mean_cell(c, "q_peak_platen_kpa", 1), mean_cell(o, "q_peak_platen_kpa", 1),
                     mean_cell(c, "friction_angle_platen_deg", 2),
                     mean_cell(o, "friction_angle_platen_deg", 2),
                     mean_cell(c, "dilatancy_angle_deg", 1), mean_cell(o, "dilatancy_angle_deg", 1),
                     mean_cell(c, "e50_mpa", 1), mean_cell(o, "e50_mpa", 1)])
    out = table(["configuration", name, "n", "q_peak, platens (kPa): this run", "other run",
                 "φ, platens: this run", "other run", "ψ: this run", "other run",
                 "E50 (MPa): this run", "other run"], rows)
    m = re.search(r"confining_pressure_kpa=(\S+)", grp)
    sigma3 = (f"σ3 = {m[1]} kPa" if m else
              next(s for _, g, _, _, _, s, _ in CLAIMS if block(g) == block(grp)))
    for result, label, unit in COMPARED:
        lines = []
        for who, st in (("this run", study), ("the other", other)):
            slope, low, high, points = st.regression(block(grp), sigma3, result)
            lines.append(f"{who} {slope:+.2f} [{low:+.2f}, {high:+.2f}] {unit}/mm ({points} points)")
        out += ["", f"{label} against {name.split(' ')[0]}, {sigma3}: " + "; ".join(lines) + "."]
    return out


PLOT_ORDER = ["q_axial_strain", "volumetric_strain", "q_peak_platen_kpa_vs_size",
              "friction_angle_platen_deg_vs_size", "dilatancy_angle_deg_vs_size", "mohr"]


def gen_plots(study, grp, doc_path):
    folder = os.path.join(study.folder, "plots")
    rel = os.path.relpath(folder, os.path.dirname(os.path.abspath(doc_path)))
    names = sorted(os.listdir(folder))
    out = []
    # `mohr`: the Mohr circles of every specimen with an envelope.
    kinds = ["mohr"] if grp == "mohr" else PLOT_ORDER[:-1]
    for kind in kinds:
        for n in names:
            stem = n[:-4]
            if n.endswith(".svg") and (stem.startswith("mohr_") if grp == "mohr" else (
                    stem == f"{kind}_{grp}" or stem.startswith(f"{kind}_{grp}_"))):
                out.append(f"![{stem.replace('_', ' ')}]({rel}/{n})")
    if not out:
        raise ValueError(f"no plots for {grp} in {folder}")
    return out


GENERATORS = {
    "claims": gen_claims, "tests": gen_tests, "replicates": gen_replicates,
    "quasi-static": gen_quasi_static, "envelopes": gen_envelopes,
    "regressions": gen_regressions,
    "cost": gen_cost, "plots": gen_plots, "arm": gen_arm, "compare": gen_compare,
}
NEEDS_DOC = {"cost", "plots", "arm", "compare"}
BEGIN = re.compile(r"^<!-- generated: (\S+)(?: (.+?))? -->$")
END = "<!-- end generated -->"


def main(doc_path, folder, check=False):
    study = Study(folder)
    text = open(doc_path).read()
    lines = text.split("\n")
    out, k, count = [], 0, 0
    while k < len(lines):
        out.append(lines[k])
        m = BEGIN.match(lines[k])
        k += 1
        if not m:
            continue
        kind, arg = m[1], m[2]
        end = lines.index(END, k)
        gen = GENERATORS[kind]
        body = gen(study, arg, doc_path) if kind in NEEDS_DOC else gen(study, arg)
        out += body
        out.append(END)
        k = end + 1
        count += 1
    new = "\n".join(out)
    if check:
        if new != text:
            sys.exit(f"{doc_path}: its generated tables differ from what {folder} gives; "
                     f"run python3 docs/paper/refresh.py {doc_path} {folder}")
        print(f"{doc_path}: {count} generated parts agree with {folder}")
        return
    open(doc_path, "w").write(new)
    print(f"{doc_path}: {count} generated parts written from {folder}")


if __name__ == "__main__":
    args = sys.argv[1:]
    check = "--check" in args
    args = [a for a in args if a != "--check"]
    if len(args) != 2:
        sys.exit(__doc__)
    main(args[0], args[1], check)
