#!/usr/bin/python3
# Puts YADE's rigid-box triaxial test (triaxial_box.py) beside triax's for the same
# packing: one CSV on a common axial-strain grid, one PNG with both codes' q-eps1
# and epsv-eps1, and a Markdown table of the differences on stdout.
#
# usage:  /usr/bin/python3 tools/yade/compare.py TRIAX_RUN_DIR YADE_OUT_DIR OUT_PREFIX
# writes OUT_PREFIX.csv, OUT_PREFIX.png (Debian's python3-matplotlib, python3-numpy).
#
# Both curves are measured the same way: eps1 = ln(H0/H), epsv = ln(V0/V) from the
# wall positions since the end of consolidation, q = sigma_zz - (sigma_xx +
# sigma_yy)/2 of the grains' Love-Weber tensor; q from the platen stress (platen
# force / box section, minus the lateral wall stress) is compared too.
import csv, json, math, os, sys
import numpy as np
import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt

if len(sys.argv) != 4:
    raise SystemExit('usage: compare.py TRIAX_RUN_DIR YADE_OUT_DIR OUT_PREFIX')
triax_dir, yade_dir, prefix = sys.argv[1:]


def shear_rows(path):
    with open(path) as f:
        rows = [r for r in csv.DictReader(f) if r['stage'] == 'shear']
    if not rows:
        raise SystemExit('%s: no shear records' % path)
    col = lambda k: np.array([float(r[k]) for r in rows])
    return dict(e1=col('axial_strain'), ev=col('volumetric_strain'), q=col('q_kpa'),
                s1=col('sigma1_kpa'), s3=col('sigma3_kpa'), platen=col('platen_stress_kpa'),
                lateral_wall=col('boundary_stress_kpa') if 'boundary_stress_kpa' in rows[0]
                else col('lateral_wall_stress_kpa'))


T = shear_rows(os.path.join(triax_dir, 'timeseries.csv'))
Y = shear_rows(os.path.join(yade_dir, 'yade_timeseries.csv'))
with open(os.path.join(triax_dir, 'summary.json')) as f:
    tsum = json.load(f)
with open(os.path.join(yade_dir, 'yade_summary.json')) as f:
    ysum = json.load(f)


def results(d):
    k = int(np.argmax(d['q']))
    q_wall = d['platen'] - d['lateral_wall']
    kw = int(np.argmax(q_wall))
    s1, s3 = d['s1'][k], d['s3'][k]
    # Dilatancy: the largest dilation rate -d(epsv)/d(eps1), a least-squares slope
    # over a window of 0.5 % axial strain (SPEC: sin psi = -r / (2 - r)).
    w = 0.005
    rates = []
    for i in range(len(d['e1'])):
        m = np.abs(d['e1'] - d['e1'][i]) <= w / 2
        if m.sum() >= 3 and d['e1'][m].max() - d['e1'][m].min() > 0.8 * w:
            rates.append(np.polyfit(d['e1'][m], d['ev'][m], 1)[0])
    r = min(rates)
    psi = math.degrees(math.asin(-r / (2 - r))) if r < 0 else 0.0
    end = d['e1'] >= d['e1'][-1] - 0.01
    return dict(q_peak=d['q'][k], e_peak=d['e1'][k], phi=math.degrees(math.asin((s1 - s3) / (s1 + s3))),
                q_wall_peak=q_wall[kw], e_wall_peak=d['e1'][kw], q_end=d['q'][end].mean(),
                ev_min=d['ev'].max(), ev_end=d['ev'][-1], psi=psi, rate_end=np.polyfit(d['e1'][end], d['ev'][end], 1)[0],
                lat_dev=np.max(np.abs(d['lateral_wall'] / d['lateral_wall'][0] - 1)))


rt, ry = results(T), results(Y)
grid = np.arange(0.0, min(T['e1'][-1], Y['e1'][-1]) + 1e-12, 5e-4)
with open(prefix + '.csv', 'w', newline='') as f:
    w = csv.writer(f)
    w.writerow(['axial_strain', 'q_triax_kpa', 'q_yade_kpa', 'volumetric_strain_triax',
                'volumetric_strain_yade', 'q_platen_triax_kpa', 'q_platen_yade_kpa'])
    cols = [np.interp(grid, d['e1'], v) for d in (T, Y) for v in (d['q'],)] + \
           [np.interp(grid, d['e1'], d['ev']) for d in (T, Y)] + \
           [np.interp(grid, d['e1'], d['platen'] - d['lateral_wall']) for d in (T, Y)]
    for i, e in enumerate(grid):
        w.writerow(['%.5f' % e] + ['%.6g' % c[i] for c in cols])

fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
for d, name, c in ((T, 'triax', 'C0'), (Y, 'YADE 2023.02a', 'C3')):
    ax[0].plot(100 * d['e1'], d['q'], color=c, label=name + ' (contact tensor)')
    ax[0].plot(100 * d['e1'], d['platen'] - d['lateral_wall'], color=c, ls=':', lw=1,
               label=name + ' (platen − wall stress)')
    ax[1].plot(100 * d['e1'], 100 * d['ev'], color=c, label=name)
ax[0].set_xlabel('axial strain ε1 (%)'); ax[0].set_ylabel('deviator stress q (kPa)')
ax[1].set_xlabel('axial strain ε1 (%)'); ax[1].set_ylabel('volumetric strain εv (%) (compression +)')
ax[0].legend(fontsize=8); ax[1].legend(fontsize=8)
n = tsum.get('n_particles', ysum['n_grains'])
fig.suptitle('Rigid-box drained triaxial test of one packing (%d grains, σ3 = %g kPa): triax vs YADE'
             % (n, tsum.get('confining_pressure_kpa', float('nan'))), fontsize=10)
for a in ax:
    a.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(prefix + '.png', dpi=110)


def pct(a, b):
    return '%+.1f %%' % (100 * (b - a) / a)


yc = ysum['consolidation']
tc = tsum.get('consolidation', {})
lines = [
    '| quantity | triax | YADE | YADE − triax |',
    '|---|---|---|---|',
    '| q_peak, contact tensor (kPa) | %.1f | %.1f | %s |' % (rt['q_peak'], ry['q_peak'], pct(rt['q_peak'], ry['q_peak'])),
    '| ε1 at peak (%%) | %.2f | %.2f | %s |' % (100 * rt['e_peak'], 100 * ry['e_peak'], pct(rt['e_peak'], ry['e_peak'])),
    '| q_peak, platen − wall stress (kPa) | %.1f | %.1f | %s |' % (rt['q_wall_peak'], ry['q_wall_peak'], pct(rt['q_wall_peak'], ry['q_wall_peak'])),
    '| φ_peak (°) | %.2f | %.2f | %+.2f° |' % (rt['phi'], ry['phi'], ry['phi'] - rt['phi']),
    '| q over the last 1 %% of strain (kPa) | %.1f | %.1f | %s |' % (rt['q_end'], ry['q_end'], pct(rt['q_end'], ry['q_end'])),
    '| largest contraction εv (%%) | %.3f | %.3f | %+.3f |' % (100 * rt['ev_min'], 100 * ry['ev_min'], 100 * (ry['ev_min'] - rt['ev_min'])),
    '| εv at the end (%%) | %.3f | %.3f | %+.3f |' % (100 * rt['ev_end'], 100 * ry['ev_end'], 100 * (ry['ev_end'] - rt['ev_end'])),
    '| dεv/dε1 over the last 1 %% | %.3f | %.3f | same sign: %s |' % (rt['rate_end'], ry['rate_end'], 'yes' if rt['rate_end'] * ry['rate_end'] > 0 else 'NO'),
    '| ψ at the largest dilation rate (°) | %.2f | %.2f | %+.2f° |' % (rt['psi'], ry['psi'], ry['psi'] - rt['psi']),
    '| lateral wall stress, largest deviation from its start in shear | %.2f %% | %.2f %% | |' % (100 * rt['lat_dev'], 100 * ry['lat_dev']),
    '| porosity at the end of consolidation | %s | %.4f | |' % ('%.4f' % tc['porosity'] if 'porosity' in tc else 'n/a', yc['porosity']),
    '| coordination at the end of consolidation | %s | %.3f | |' % ('%.3f' % tc['coordination'] if 'coordination' in tc else 'n/a', yc['coordination']),
    '| steps (all stages) | %s | %d | |' % (tsum.get('steps', 'n/a'), ysum['steps']),
    '| wall time (s) | %.0f | %.0f | |' % (tsum.get('wall_time_s', float('nan')), ysum['wall_time_s']),
]
print('\n'.join(lines))
print('\ntargets: q_peak within 5 %%: %s; strain at peak within 20 %%: %s; same sign of dilation: %s'
      % (abs(ry['q_peak'] / rt['q_peak'] - 1) <= 0.05, abs(ry['e_peak'] / rt['e_peak'] - 1) <= 0.20,
         rt['rate_end'] * ry['rate_end'] > 0))
