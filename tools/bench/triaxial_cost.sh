#!/bin/bash
# What a triaxial test costs (issue 19), on this machine: the default test,
# the `paper` preset's heaviest specimen (uniform 4 mm in 0.5 mm of latex,
# its case2-01-4 configuration) to the end, and short runs (to ε1 = 0.5%)
# of the 4 mm specimen inside a rigid cylinder and of the 6 mm and 8 mm ones
# in the membrane, which separate the cost of a grain from that of a
# membrane ball. Prints per test the grains, membrane balls, steps, the
# engine's seconds per step (summary.json's step_timers) and the wall time,
# then the least-squares fit seconds/step = a * grains + b * balls that
# `triax check`'s estimate uses (NOMINAL_SECONDS_PER_*_STEP in check.rs).
#
#   tools/bench/triaxial_cost.sh TRIAX_BIN [OUTDIR] [THREADS=2]
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$1
out=${2:-$root/target/triaxial-cost}
threads=${3:-2}
mkdir -p "$out"
cp "$bin" "$out/triax-bin"
bin=$out/triax-bin
"$bin" study paper --out "$out/paper-def" --emit slurm > /dev/null 2>&1
u4=$out/paper-def/configs/case2-01-4.toml
short="--set test.final_axial_strain=0.005 --set run.record_every_axial_strain=0.0005 --set run.snapshots=0"
run() { # name args...
  local name=$1; shift
  /usr/bin/time -f "%e" -o "$out/$name.wall" "$bin" run "$@" --out "$out/$name" --force \
      --threads "$threads" > "$out/$name.log" 2>&1
}
run default
run u4-full "$u4"
run u4-rigid-short "$u4" --set test.boundary=rigid-cylinder $short
run u6-short "$u4" --set specimen.gradation.diameter_mm=6 $short
run u8-short "$u4" --set specimen.gradation.diameter_mm=8 $short
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
rows = []
print("| test | grains | membrane balls | steps | engine ms/step | wall |")
print("|---|---|---|---|---|---|")
for name in ["default", "u4-full", "u4-rigid-short", "u6-short", "u8-short"]:
    s = json.load(open(f"{out}/{name}/summary.json"))
    t = s["step_timers"]
    per = t["total_s"] / t["steps"]
    wall = float(open(f"{out}/{name}.wall").read().split()[-1])
    rows.append((s["n_particles"], s["n_membrane_balls"], per))
    print(f"| {name} | {s['n_particles']} | {s['n_membrane_balls']} | {t['steps']} | {1e3*per:.2f} | {wall:.0f} s |")
# Least squares per = a * grains + b * balls (no intercept).
sgg = sum(g * g for g, b, p in rows); sbb = sum(b * b for g, b, p in rows)
sgb = sum(g * b for g, b, p in rows); sgp = sum(g * p for g, b, p in rows)
sbp = sum(b * p for g, b, p in rows)
det = sgg * sbb - sgb * sgb
a = (sgp * sbb - sbp * sgb) / det; b = (sbp * sgg - sgp * sgb) / det
print(f"fit: {a*1e6:.3f} µs per grain-step, {b*1e6:.3f} µs per membrane-ball-step")
for (g, bb, p), name in zip(rows, ["default", "u4-full", "u4-rigid-short", "u6-short", "u8-short"]):
    print(f"  {name}: fit {1e3*(a*g+b*bb):.2f} ms/step against {1e3*p:.2f} ({(a*g+b*bb)/p-1:+.0%})")
PY
