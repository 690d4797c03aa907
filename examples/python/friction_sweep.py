"""A three-test friction sweep on a small specimen, plotted with matplotlib.

    pip install ./crates/triax-py matplotlib
    python examples/python/friction_sweep.py [OUTDIR]

Each test is a real triaxial test (membrane, σ3 = 100 kPa) on a 30 × 60 mm
specimen of 6 mm grains (about 230 grains), sheared to 3% axial strain at a
fast rate (I = 2e-3), so the three run in a few minutes on a laptop. The
grains are the same in all three (one seed); only the interparticle
friction coefficient changes. The figure shows q against ε1 and the volume
change, one curve per friction coefficient; the script prints each test's
peak and friction angle.
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # write a file; no display needed
import matplotlib.pyplot as plt

import triax

out = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/friction-sweep")
small = {
    "specimen.diameter_mm": 30,
    "specimen.height_mm": 60,
    "specimen.gradation.diameter_mm": 6,
    "test.confining_pressure_kpa": 100,
    "test.final_axial_strain": 0.03,
    "test.inertial_number": 2e-3,
    "run.snapshots": 0,
}

fig, (ax_q, ax_v) = plt.subplots(2, 1, sharex=True, figsize=(6, 7))
for mu in (0.2, 0.5, 0.8):
    r = triax.run(small, set={"contact.friction": mu}, out=out / f"mu_{mu}", force=True)
    ts = r.timeseries
    shear = ts["stage"] == "shear"
    eps1 = 100 * ts["axial_strain"][shear]
    ax_q.plot(eps1, ts["q_kpa"][shear], label=f"μ = {mu}")
    ax_v.plot(eps1, 100 * ts["volumetric_strain"][shear])
    s = r.summary
    print(
        f"μ = {mu}: q_peak {s['q_peak_kpa']:.1f} kPa, φ {s['friction_angle_deg']:.1f}°, "
        f"ψ {s['dilatancy_angle_deg']:.1f}°  ({r.out})"
    )

ax_q.set_ylabel("q = σ1 − σ3 (kPa)")
ax_q.legend()
ax_v.set_xlabel("axial strain ε1 (%)")
ax_v.set_ylabel("volumetric strain εv (%, + = contraction)")
fig.tight_layout()
fig.savefig(out / "friction_sweep.png", dpi=120)
print(f"figure: {out / 'friction_sweep.png'}")
