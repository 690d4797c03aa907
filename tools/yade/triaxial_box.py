# The rigid-box drained triaxial test of a triax run, rebuilt in YADE.
#
# usage:  yade -n -x -j1 tools/yade/triaxial_box.py RUN_DIR OUT_DIR
#
# RUN_DIR is the output folder of a `triax run` with test.boundary = "rigid-box":
# it holds the packing the test started from (packing.csv: id,x,y,z,r in metres),
# the resolved config.toml and summary.json. Everything the YADE test needs is read
# from there, nothing is retyped:
#   grains      sphere(), density specimen.density_kg_m3, no gravity;
#   contacts    Law2_ScGeom_FrictPhys_CundallStrack (linear normal spring without
#               tension, incremental shear spring rotated with the contact plane,
#               Coulomb slip at tan(phi) = mu, no dashpot) on ViscElPhys stiffnesses:
#               Ip2_ViscElMat_ViscElMat_ViscElPhys puts two materials' kn (ks) in
#               series, kn = kn1 kn2 / (kn1 + kn2), whatever the radii, so every
#               grain gets kn_mat = 2 kn (2 ks) and every wall the kn_w that makes the
#               series equal triax's platen kn (ks): the contact stiffnesses are
#               triax's direct kn, ks exactly (two_ball.py checks it);
#   walls       six Box bodies of zero thickness (aabbWalls) where triax puts its
#               six planes: x, y from min(packing, -W/2) to max(packing, W/2),
#               z from min(packing, 0) to max(packing, H);
#   damping     NewtonIntegrator(damping = test.local_damping), YADE's Cundall
#               local non-viscous damping, the same alpha as triax;
#   time step   O.dt = triax's time step (summary.json), set explicitly;
#   stages      as triax's stage machine: settle (walls fixed, until the unbalanced
#               ratio is below run.unbalanced_ratio), confine (TriaxialStressController
#               stress goals ramped over 3000 steps from the settled stresses to
#               sigma3), consolidate (until the unbalanced ratio is below threshold and
#               the contact-tensor lateral stress and the platen stress are within 1 %
#               of sigma3: the strain reference H0, V0), shear (lateral walls held at
#               sigma3 by the controller, both platens moving at triax's constant
#               platen speed, until ln(H0/H) = test.final_axial_strain).
# YADE's TriaxialStressController takes y as the vertical axis: triax's (x, y, z)
# becomes YADE's (z, x, y), a rotation, and results are turned back.
#
# Writes OUT_DIR/yade_timeseries.csv (one row per record: step, time_s, stage,
# axial_strain, volumetric_strain, sigma1_kpa, sigma3_kpa, q_kpa, p_kpa,
# platen_stress_kpa, lateral_wall_stress_kpa, porosity, coordination,
# unbalanced_ratio; strains ln(H0/H), ln(V0/V) and stresses compression positive,
# sigma1/sigma3 from the Love-Weber tensor of the grains as triax measures them)
# and OUT_DIR/yade_summary.json. compare.py puts it beside triax's.
import sys, os, math, json, time, tomllib

if len(sys.argv) != 3:
    raise SystemExit('usage: yade -n -x -j1 triaxial_box.py RUN_DIR OUT_DIR')
run_dir, out_dir = sys.argv[1], sys.argv[2]
os.makedirs(out_dir, exist_ok=True)

with open(os.path.join(run_dir, 'config.toml'), 'rb') as f:
    cfg = tomllib.load(f)
with open(os.path.join(run_dir, 'summary.json')) as f:
    summ = json.load(f)


def need(cond, msg):
    if not cond:
        raise SystemExit('triaxial_box.py: ' + msg)


test, contact, platen, spec, runc = cfg['test'], cfg['contact'], cfg['platen'], cfg['specimen'], cfg['run']
need(test.get('boundary') == 'rigid-box', 'the run must be a rigid-box test (test.boundary = "rigid-box")')
need('kn_n_per_m' in contact and 'ks_n_per_m' in contact and contact.get('effective_modulus_pa') is None,
     'contact stiffness must be direct (contact.kn_n_per_m, contact.ks_n_per_m)')
need(contact.get('damping_normal', 0.0) == 0.0 and contact.get('damping_shear', 0.0) == 0.0,
     'the Cundall-Strack law has no dashpots: contact.damping_normal and damping_shear must be 0')
KN, KS, MU = contact['kn_n_per_m'], contact['ks_n_per_m'], contact['friction']
KP_N, KP_S, MU_P = platen['kn_n_per_m'], platen['ks_n_per_m'], platen['friction']
RHO = spec['density_kg_m3']
S3 = test['confining_pressure_kpa'] * 1e3
EPS_F = test['final_axial_strain']
ALPHA = test['local_damping']
UB = runc['unbalanced_ratio']
REC_EVERY = runc['record_every_axial_strain']
WIDTH = test.get('box_width_mm', spec['diameter_mm']) * 1e-3
HEIGHT = spec['height_mm'] * 1e-3
DT = summ['derived']['time_step_s']
V_PLATEN = summ['derived']['platen_speed_mm_s'] * 1e-3
RAMP_STEPS = 3000            # triax's confining ramp
TOL = 0.01                   # triax's consolidation tolerance
MAX_STEPS_PER_STAGE = runc.get('max_steps_per_stage', 2_000_000)


def series_partner(k_pair, k_grain_mat):
    """Wall material stiffness k_w with k_grain_mat k_w / (k_grain_mat + k_w) = k_pair."""
    need(k_pair < k_grain_mat, 'platen stiffness must be below twice the grain stiffness')
    return 1.0 / (1.0 / k_pair - 1.0 / k_grain_mat)


# --- the packing, in YADE axes: (X, Y, Z)_yade = (y, z, x)_triax ------------------
def to_yade(x, y, z):
    return Vector3(y, z, x)


grains = []
with open(os.path.join(run_dir, 'packing.csv')) as f:
    head = f.readline().strip().split(',')
    need(head == ['id', 'x', 'y', 'z', 'r'], 'packing.csv must have the header id,x,y,z,r')
    for line in f:
        if line.strip():
            _, x, y, z, r = (float(v) for v in line.split(','))
            grains.append((x, y, z, r))
need(grains, 'packing.csv has no grain')
lo = [min(g[k] - g[3] for g in grains) for k in range(3)]
hi = [max(g[k] + g[3] for g in grains) for k in range(3)]
half = 0.5 * WIDTH
box_lo = (min(lo[0], -half), min(lo[1], -half), min(lo[2], 0.0))
box_hi = (max(hi[0], half), max(hi[1], half), max(hi[2], HEIGHT))

kg_n, kg_s = 2.0 * KN, 2.0 * KS
O.materials.append(ViscElMat(kn=kg_n, ks=kg_s, cn=0.0, cs=0.0, frictionAngle=math.atan(MU),
                             density=RHO, label='grains'))
O.materials.append(ViscElMat(kn=series_partner(KP_N, kg_n), ks=series_partner(KP_S, kg_s),
                             cn=0.0, cs=0.0, frictionAngle=math.atan(MU_P), density=0.0,
                             label='walls'))
walls = O.bodies.append(aabbWalls([to_yade(*box_lo), to_yade(*box_hi)], thickness=0.0,
                                  oversizeFactor=2.0, material='walls'))
# aabbWalls order: X-, X+, Y-, Y+, Z-, Z+ (ids 0..5) = the controller's defaults
# left, right, bottom, top, back, front.
LEFT, RIGHT, BOTTOM, TOP, BACK, FRONT = walls
sph = O.bodies.append([sphere(to_yade(x, y, z), r, material='grains') for (x, y, z, r) in grains])
N = len(sph)
V_SOLID = sum(4.0 / 3.0 * math.pi * g[3] ** 3 for g in grains)

O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()], label='collider'),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom()],
                    [Ip2_ViscElMat_ViscElMat_ViscElPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    PyRunner(iterPeriod=10, command='drive()', label='driver'),
    TriaxialStressController(wall_left_id=LEFT, wall_right_id=RIGHT, wall_bottom_id=BOTTOM,
                             wall_top_id=TOP, wall_back_id=BACK, wall_front_id=FRONT,
                             thickness=0.0, internalCompaction=False, stressMask=7,
                             goal1=-S3, goal2=-S3, goal3=-S3, strainDamping=0.0,
                             max_vel=10.0 * max(V_PLATEN, 1e-4), dead=True, label='tsc'),
    NewtonIntegrator(damping=ALPHA, gravity=(0, 0, 0)),
    PyRunner(iterPeriod=10, command='check()', label='checker'),
]
O.dt = DT


# --- measurement -----------------------------------------------------------------
def dims():
    """Box widths along YADE X, Z and the height along Y (m)."""
    p = lambda i: O.bodies[i].state.pos
    return p(RIGHT)[0] - p(LEFT)[0], p(FRONT)[2] - p(BACK)[2], p(TOP)[1] - p(BOTTOM)[1]


def wall_push(i):
    """Compressive push of the grains on wall i (N): minus the force on it along its inward normal."""
    axis, inward = {LEFT: (0, 1), RIGHT: (0, -1), BOTTOM: (1, 1), TOP: (1, -1),
                    BACK: (2, 1), FRONT: (2, -1)}[i]
    return -inward * O.forces.f(i)[axis]


def love_weber(volume):
    """sigma = -(1/V) sum_p sum_c (x_c - x_p) (x) f_c over grains p (compression positive)."""
    s = Matrix3.Zero
    nss = 0
    first = sph[0]
    for i in O.interactions:
        if not i.isReal:
            continue
        f2 = i.phys.normalForce + i.phys.shearForce       # force on id2; -f2 on id1
        cp = i.geom.contactPoint
        if i.id1 >= first:
            s -= (cp - O.bodies[i.id1].state.pos).outer(-f2)
        if i.id2 >= first:
            s -= (cp - O.bodies[i.id2].state.pos).outer(f2)
        if i.id1 >= first and i.id2 >= first:
            nss += 1
    return s / volume, 2.0 * nss / N


def measure(stage):
    wx, wz, h = dims()
    vol = wx * wz * h
    s, coord = love_weber(vol)
    axial, lateral = s[1, 1], 0.5 * (s[0, 0] + s[2, 2])
    platen = 0.5 * (wall_push(BOTTOM) + wall_push(TOP)) / (wx * wz)
    wall_lat = 0.25 * ((wall_push(LEFT) + wall_push(RIGHT)) / (wz * h)
                       + (wall_push(BACK) + wall_push(FRONT)) / (wx * h))
    e1 = math.log(state['H0'] / h) if state['H0'] else 0.0
    ev = math.log(state['V0'] / vol) if state['V0'] else 0.0
    return dict(step=O.iter, time_s=O.time, stage=stage, axial_strain=e1, volumetric_strain=ev,
                sigma1_kpa=axial * 1e-3, sigma3_kpa=lateral * 1e-3, q_kpa=(axial - lateral) * 1e-3,
                p_kpa=(axial + 2 * lateral) / 3 * 1e-3, platen_stress_kpa=platen * 1e-3,
                lateral_wall_stress_kpa=wall_lat * 1e-3, porosity=1.0 - V_SOLID / vol,
                coordination=coord, unbalanced_ratio=unbalancedForce(), height_m=h, volume_m3=vol)


COLS = ['step', 'time_s', 'stage', 'axial_strain', 'volumetric_strain', 'sigma1_kpa', 'sigma3_kpa',
        'q_kpa', 'p_kpa', 'platen_stress_kpa', 'lateral_wall_stress_kpa', 'porosity',
        'coordination', 'unbalanced_ratio']
csv = open(os.path.join(out_dir, 'yade_timeseries.csv'), 'w')
csv.write(','.join(COLS) + '\n')


def write(rec):
    csv.write(','.join(str(rec[c]) for c in COLS) + '\n')
    csv.flush()


state = dict(stage='settle', start=0, H0=None, V0=None, ramp=(0.0, 0.0), next_rec=0.0,
             log=[], consolidated=None, t0=time.time())


def end_stage(converged, reason, nxt):
    rec = dict(stage=state['stage'], start_step=state['start'], end_step=O.iter,
               converged=converged, reason=reason)
    state['log'].append(rec)
    print('stage %(stage)s: steps %(start_step)d-%(end_step)d, %(reason)s' % rec, flush=True)
    state['stage'], state['start'] = nxt, O.iter


def set_goals(axial, lateral):
    tsc.goal1, tsc.goal3, tsc.goal2 = -lateral, -lateral, -axial


def drive():
    st = state['stage']
    if st == 'confine':
        f = min(1.0, (O.iter - state['start']) / RAMP_STEPS)
        r0, a0 = state['ramp']
        set_goals(a0 + f * (S3 - a0), r0 + f * (S3 - r0))
    elif st == 'shear':
        # Strain-controlled axis: each platen's speed is 0.5 * |goal2| * H; keep it
        # at triax's constant platen speed.
        tsc.goal2 = -2.0 * V_PLATEN / dims()[2]


def check():
    st = state['stage']
    since = O.iter - state['start']
    if st == 'settle':
        if since % 100 == 0 and since > 0:
            ub = unbalancedForce()
            if ub < UB or since >= MAX_STEPS_PER_STAGE:
                r = measure('settle')
                write(r)
                state['ramp'] = (min(max(r['sigma3_kpa'] * 1e3, 0.0), S3),
                                 min(max(r['sigma1_kpa'] * 1e3, 0.0), S3))
                end_stage(ub < UB, 'unbalanced ratio %.2e' % ub, 'confine')
                tsc.dead = False
                tsc.stressMask = 7
                drive()
    elif st == 'confine':
        if since >= RAMP_STEPS:
            write(measure('confine'))
            end_stage(True, 'ramped to sigma3 over %d steps' % RAMP_STEPS, 'consolidate')
            set_goals(S3, S3)
    elif st == 'consolidate':
        if since % 100 == 0:
            ub = unbalancedForce()
            if ub < UB or since % 1000 == 0:
                r = measure('consolidate')
                er = abs(r['sigma3_kpa'] * 1e3 - S3) / S3
                ea = abs(r['platen_stress_kpa'] * 1e3 - S3) / S3
                if ub < UB and er < TOL and ea < TOL:
                    write(r)
                    state['consolidated'] = r
                    end_stage(True, 'sigma_r %.2f kPa (tensor), platens %.2f kPa, unbalanced %.2e'
                              % (r['sigma3_kpa'], r['platen_stress_kpa'], ub), 'shear')
                    wx, wz, h = dims()
                    state['H0'], state['V0'] = h, wx * wz * h
                    tsc.stressMask = 1 | 4           # X, Z stress-controlled; Y strain-controlled
                    drive()
                    write(measure('shear'))
                    state['next_rec'] = REC_EVERY
                elif since >= MAX_STEPS_PER_STAGE:
                    end_stage(False, 'step cap', 'done')
                    O.pause()
                elif since % 1000 == 0:
                    write(r)
    elif st == 'shear':
        e1 = math.log(state['H0'] / dims()[2])
        if e1 + 1e-12 >= state['next_rec'] or e1 >= EPS_F:
            r = measure('shear')
            write(r)
            while state['next_rec'] <= e1 + 1e-12:
                state['next_rec'] += REC_EVERY
            if len(state['log']) and O.iter % 5000 < 10:
                print('shear: eps1 %.4f q %.1f kPa ev %.4f' % (e1, r['q_kpa'], r['volumetric_strain']),
                      flush=True)
        if e1 >= EPS_F:
            end_stage(True, 'axial strain %.4f >= %g' % (e1, EPS_F), 'done')
            O.pause()


print('YADE %s: %d grains, box %s .. %s m (triax axes), dt %.3e s, platen speed %.4g m/s, '
      'kn %.3g ks %.3g mu %g, walls kn %.3g ks %.3g mu %g, alpha %g, sigma3 %.0f Pa'
      % (version, N, box_lo, box_hi, DT, V_PLATEN, KN, KS, MU, KP_N, KP_S, MU_P, ALPHA, S3), flush=True)
O.run()
O.wait()
csv.close()
wall = time.time() - state['t0']
out = dict(n_grains=N, dt_s=DT, platen_speed_m_s=V_PLATEN, steps=O.iter, wall_time_s=wall,
           threads=O.numThreads, yade_version=version, stages=state['log'],
           consolidation=state['consolidated'])
with open(os.path.join(out_dir, 'yade_summary.json'), 'w') as f:
    json.dump(out, f, indent=1)
print('done: %d steps in %.0f s' % (O.iter, wall))
