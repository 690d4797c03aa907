# Checks that the YADE set-up of triaxial_box.py gives triax's linear contact
# exactly: two balls of unequal radii and a ball against a wall, pressed by a known
# overlap and then sheared by a known tangential displacement, compared with
#   Fn = kn * overlap,  Fs = ks * (tangential displacement),  |Fs| <= mu * Fn,
# the forces each body receives, and the stiffness YADE's FrictMat would give
# instead (kn = 2 E r1 r2 / (r1 + r2): exact only for equal spheres).
#
# usage:  yade -n -x -j1 tools/yade/two_ball.py [KN KS MU KP_N KP_S MU_P]
# Prints one line per check and exits non-zero if any fails.
import sys, math

a = [float(v) for v in sys.argv[1:]] or [1e6, 5e5, 0.5, 1.5e6, 7e5, 0.2]
KN, KS, MU, KP_N, KP_S, MU_P = a
R1, R2, RHO = 0.004, 0.0025, 2650.0
DELTA, SHEAR = 2e-5, 1e-6           # overlap; tangential displacement per step
fails = []


def check(name, got, want, rel=1e-9):
    ok = abs(got - want) <= rel * max(abs(want), 1e-300)
    print('%-52s %14.8g  expected %14.8g  %s' % (name, got, want, 'ok' if ok else 'FAIL'))
    if not ok:
        fails.append(name)


def partner(k_pair, k_mat):
    assert k_pair < k_mat, "the wall stiffness must be below twice the grain stiffness"
    return 1.0 / (1.0 / k_pair - 1.0 / k_mat)


O.materials.append(ViscElMat(kn=2 * KN, ks=2 * KS, cn=0, cs=0, frictionAngle=math.atan(MU), density=RHO, label='g'))
O.materials.append(ViscElMat(kn=partner(KP_N, 2 * KN), ks=partner(KP_S, 2 * KS), cn=0, cs=0,
                             frictionAngle=math.atan(MU_P), density=0, label='w'))
w = O.bodies.append(aabbWalls([Vector3(-0.1, -0.1, 0.0), Vector3(0.1, 0.1, 0.2)], thickness=0, material='w'))
b1 = O.bodies.append(sphere((0, 0, 0.1), R1, material='g'))
b2 = O.bodies.append(sphere((R1 + R2 - DELTA, 0, 0.1), R2, material='g'))
b3 = O.bodies.append(sphere((0.05, 0.05, R1 - DELTA), R1, material='g'))   # on the bottom wall (z = 0)
for b in (b1, b2, b3):
    O.bodies[b].state.blockedDOFs = 'xyzXYZ'
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()]),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom()],
                             [Ip2_ViscElMat_ViscElMat_ViscElPhys()],
                             [Law2_ScGeom_FrictPhys_CundallStrack()]),
             NewtonIntegrator(damping=0.0, gravity=(0, 0, 0))]
O.dt = 1e-6
O.run(1, True)
gg = O.interactions[b1, b2]
gw = O.interactions[w[4], b3]
check('grain-grain kn (r1 = 4 mm, r2 = 2.5 mm)', gg.phys.kn, KN)
check('grain-grain ks', gg.phys.ks, KS)
check('grain-grain tan(friction angle)', gg.phys.tangensOfFrictionAngle, MU)
check('grain-grain Fn = kn * overlap', gg.phys.normalForce.norm(), KN * DELTA, 1e-6)
check('force on ball 2 along +x (pushed away)', O.forces.f(b2)[0], KN * DELTA, 1e-6)
check('wall-grain kn', gw.phys.kn, KP_N)
check('wall-grain ks', gw.phys.ks, KP_S)
check('wall-grain tan(friction angle) = min of the two', gw.phys.tangensOfFrictionAngle, min(MU, MU_P))
check('wall-grain Fn = kn * overlap', gw.phys.normalForce.norm(), KP_N * DELTA, 1e-6)

# Shear: ball 2 moves along +y by SHEAR per step for n steps (below the slip limit).
n = 5
O.bodies[b2].state.vel = Vector3(0, SHEAR / O.dt, 0)
O.run(n, True)
fs = gg.phys.shearForce.norm()
# ScGeom (avoidGranularRatcheting, the default) scales the relative translational
# velocity by (r1 + r2) / (r1 + r2 - overlap): +0.3 % here, about +0.05 % at the
# overlaps of a triaxial test. triax takes the plain relative velocity.
ratchet = (R1 + R2) / (R1 + R2 - DELTA)
check('shear force after %d steps = ks * displacement * ratchet' % n, fs, KS * n * SHEAR * ratchet, 1e-4)
print('  (ks * displacement alone: %.8g, %.2f %% below YADE)' % (KS * n * SHEAR, 100 * (1 - 1 / ratchet)))
# Slide far: the shear force is capped at mu * Fn.
O.run(400, True)
check('sliding shear force = mu * Fn', gg.phys.shearForce.norm(), MU * gg.phys.normalForce.norm(), 1e-6)

# What FrictMat (young = kn / r, poisson = ks / kn) would give for the same pair.
e = KN / R1
kn_fm = 2 * e * R1 * e * R2 / (e * R1 + e * R2)
print('FrictMat with young = kn/r1 would give kn = %.6g for this pair (%.1f %% off): '
      'exact only for equal radii, hence ViscElMat stiffnesses' % (kn_fm, 100 * (kn_fm / KN - 1)))
if fails:
    print('FAILED:', ', '.join(fails))
    sys.exit(1)
print('all checks passed')
