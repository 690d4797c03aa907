#!/usr/bin/env python3
"""Refresh the generated parts of docs/paper-reproduction.md from a `paper`
study folder: the rows of the case 2-4 tables (from `results.csv`) and the
table of fitted lines (from `summary.md`'s regression table). The prose, the
other tables and the plots' captions are written by hand; copy the plots
(`plots/*.svg`), `results.csv` and `summary.md` into docs/paper/ beside.

    python3 docs/paper/refresh.py docs/paper-reproduction.md /path/to/study
"""

import csv
import re
import sys

CASES = ("case2", "case3", "case4")
FITS_HEADER = "| block | σ3 | result | against | equation | R² | points |"


def number(x, digits):
    try:
        return f"{float(x):.{digits}f}"
    except ValueError:
        return ""


def size_parameter(row):
    """d (case 2), d_L (case 3) or d_S (case 4), mm, from the test's name."""
    return re.split("[-_]", row["test"])[-1]


def case_row(row):
    if row["status"] != "finished":
        status = row["status"] or "not run"
        blanks = " |" * 11
        return f"| {row['test']} | {size_parameter(row)} | 150 | *{status}* |{blanks}"
    cells = [
        row["test"],
        size_parameter(row),
        number(row["confining_pressure_kpa"], 0),
        row["n_particles"],
        number(row["porosity"], 3),
        number(row["q_peak_kpa"], 1),
        number(row["friction_angle_deg"], 2),
        number(row["sigma3_at_peak_kpa"], 1),
        number(row["q_peak_platen_kpa"], 1),
        number(row["friction_angle_platen_deg"], 2),
        number(row["dilatancy_angle_deg"], 2),
        number(row["e50_mpa"], 1),
        number(row["initial_modulus_mpa"], 1),
        row["steps"],
        number(float(row["wall_time_s"]) / 60.0, 1),
    ]
    return "| " + " | ".join(cells) + " |"


def main(doc_path, study):
    with open(f"{study}/results.csv", newline="") as f:
        rows = {r["test"]: case_row(r) for r in csv.DictReader(f) if r["group"] in CASES}
    lines = open(doc_path).read().split("\n")
    # A case table's row has 15 cells (16 bars); the 0.3 mm record has fewer.
    replaced = 0
    for k, line in enumerate(lines):
        if line.startswith("| case") and line.count("|") == 16:
            test = line.split("|")[1].strip()
            if test in rows:
                lines[k] = rows[test]
                replaced += 1
    text = "\n".join(lines)
    summary = open(f"{study}/summary.md").read().split("\n")
    fits = [l for l in summary if re.match(r"^\| \S+ \| σ3 = ", l)]
    start = text.index(FITS_HEADER)
    body = text.index("\n", text.index("\n", start) + 1) + 1
    end = text.index("\n\n", body)
    text = text[:body] + "\n".join(fits) + text[end:]
    open(doc_path, "w").write(text)
    print(f"{replaced} case rows, {len(fits)} fitted lines")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
