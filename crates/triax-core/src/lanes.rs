//! The linear grain-pair kernel four contacts at a time.
//!
//! The one-contact kernel (`world::GrainPairs`, the linear law of
//! [`crate::law::linear`]) is a long chain of dependent operations (a
//! square root, three divisions, dot and cross products, the Coulomb
//! test), so that a core runs it at a fraction of its width, waiting on
//! the chain. Here the contacts share each operation, one per lane of
//! `pulp`'s `f64s` (four on x86-64-v3, [`crate::isa`]: one AVX2
//! instruction for four contacts). The kernel's branches (first touch,
//! slip) are selects. The caller uses it only where the lanes are four
//! wide: on the baseline (one lane) the selects would only add work.
//!
//! Every lane does, operation for operation and in the same order, what
//! the one-contact kernel does, so the results are the same **bit for
//! bit** (`world::tests::prefiltered_blocks_match_contacts_run_alone`).

use glam::DVec3;
use pulp::Simd;

/// The widest lanes of the instruction sets dispatched ([`crate::isa`]).
pub(crate) const MAX_LANES: usize = 4;

/// Four vectors (one per lane), by component.
#[derive(Clone, Copy)]
pub(crate) struct V<S: Simd> {
    pub x: S::f64s,
    pub y: S::f64s,
    pub z: S::f64s,
}

/// The lanes of `v(0)`, `v(1)`, … (the first `S::F64_LANES` of them).
#[inline(always)]
pub(crate) fn gather<S: Simd>(v: impl Fn(usize) -> f64) -> S::f64s {
    let mut a = [0.0; MAX_LANES];
    for (l, a) in a.iter_mut().enumerate().take(S::F64_LANES) {
        *a = v(l);
    }
    pulp::cast_lossy(a)
}

/// The lanes as values.
#[inline(always)]
pub(crate) fn lanes<S: Simd>(v: &S::f64s) -> &[f64] {
    pulp::bytemuck::cast_slice(std::slice::from_ref(v))
}

impl<S: Simd> V<S> {
    /// The lanes of the vectors `v(0)`, `v(1)`, ….
    #[inline(always)]
    pub fn gather(v: impl Fn(usize) -> DVec3) -> Self {
        V {
            x: gather::<S>(|l| v(l).x),
            y: gather::<S>(|l| v(l).y),
            z: gather::<S>(|l| v(l).z),
        }
    }

    /// Lane `l`'s vector.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> DVec3 {
        DVec3::new(
            lanes::<S>(&self.x)[l],
            lanes::<S>(&self.y)[l],
            lanes::<S>(&self.z)[l],
        )
    }
}

/// The operations of `DVec3` on lanes of vectors, each as glam computes it.
#[derive(Clone, Copy)]
struct Ops<S: Simd>(S);

impl<S: Simd> Ops<S> {
    #[inline(always)]
    fn add(self, a: V<S>, b: V<S>) -> V<S> {
        let s = self.0;
        V {
            x: s.add_f64s(a.x, b.x),
            y: s.add_f64s(a.y, b.y),
            z: s.add_f64s(a.z, b.z),
        }
    }

    #[inline(always)]
    fn sub(self, a: V<S>, b: V<S>) -> V<S> {
        let s = self.0;
        V {
            x: s.sub_f64s(a.x, b.x),
            y: s.sub_f64s(a.y, b.y),
            z: s.sub_f64s(a.z, b.z),
        }
    }

    #[inline(always)]
    fn scale(self, a: V<S>, k: S::f64s) -> V<S> {
        let s = self.0;
        V {
            x: s.mul_f64s(a.x, k),
            y: s.mul_f64s(a.y, k),
            z: s.mul_f64s(a.z, k),
        }
    }

    #[inline(always)]
    fn div(self, a: V<S>, k: S::f64s) -> V<S> {
        let s = self.0;
        V {
            x: s.div_f64s(a.x, k),
            y: s.div_f64s(a.y, k),
            z: s.div_f64s(a.z, k),
        }
    }

    #[inline(always)]
    fn neg(self, a: V<S>) -> V<S> {
        let s = self.0;
        V {
            x: s.neg_f64s(a.x),
            y: s.neg_f64s(a.y),
            z: s.neg_f64s(a.z),
        }
    }

    /// As `DVec3::dot`: (x·x') + (y·y') + (z·z'), left to right.
    #[inline(always)]
    fn dot(self, a: V<S>, b: V<S>) -> S::f64s {
        let s = self.0;
        s.add_f64s(
            s.add_f64s(s.mul_f64s(a.x, b.x), s.mul_f64s(a.y, b.y)),
            s.mul_f64s(a.z, b.z),
        )
    }

    /// As `DVec3::cross`, term for term.
    #[inline(always)]
    fn cross(self, a: V<S>, b: V<S>) -> V<S> {
        let s = self.0;
        V {
            x: s.sub_f64s(s.mul_f64s(a.y, b.z), s.mul_f64s(b.y, a.z)),
            y: s.sub_f64s(s.mul_f64s(a.z, b.x), s.mul_f64s(b.z, a.x)),
            z: s.sub_f64s(s.mul_f64s(a.x, b.y), s.mul_f64s(b.x, a.y)),
        }
    }

    #[inline(always)]
    fn select(self, m: S::m64s, a: V<S>, b: V<S>) -> V<S> {
        let s = self.0;
        V {
            x: s.select_f64s(m, a.x, b.x),
            y: s.select_f64s(m, a.y, b.y),
            z: s.select_f64s(m, a.z, b.z),
        }
    }

    /// `x.max(f64::MIN_POSITIVE)` lane by lane, as `f64::max` (a NaN gives
    /// `MIN_POSITIVE`): a touching slot's first lever is never 0.
    #[inline(always)]
    fn at_least_min_positive(self, x: S::f64s) -> S::f64s {
        let s = self.0;
        let floor = s.splat_f64s(f64::MIN_POSITIVE);
        s.select_f64s(s.greater_than_f64s(x, floor), x, floor)
    }

    /// Lanes where the vector is zero (`DVec3 == DVec3::ZERO`).
    #[inline(always)]
    fn is_zero(self, a: V<S>) -> S::m64s {
        let s = self.0;
        let zero = s.splat_f64s(0.0);
        s.and_m64s(
            s.equal_f64s(a.x, zero),
            s.and_m64s(s.equal_f64s(a.y, zero), s.equal_f64s(a.z, zero)),
        )
    }
}

/// The radii, velocities and spins of a lane of pairs' two bodies.
pub(crate) struct Ends<S: Simd> {
    pub r1: S::f64s,
    pub r2: S::f64s,
    pub v1: V<S>,
    pub v2: V<S>,
    pub w1: V<S>,
    pub w2: V<S>,
}

impl<S: Simd> Ends<S> {
    /// Lane `l`'s bodies `i(l)` and `j(l)`.
    #[inline(always)]
    pub fn gather(
        (radius, vel, omega): (&[f64], &[DVec3], &[DVec3]),
        i: impl Fn(usize) -> usize,
        j: impl Fn(usize) -> usize,
    ) -> Self {
        Ends {
            r1: gather::<S>(|l| radius[i(l)]),
            r2: gather::<S>(|l| radius[j(l)]),
            v1: V::gather(|l| vel[i(l)]),
            v2: V::gather(|l| vel[j(l)]),
            w1: V::gather(|l| omega[i(l)]),
            w2: V::gather(|l| omega[j(l)]),
        }
    }
}

/// What the kernel reads of a lane's contact.
pub(crate) struct Input<S: Simd> {
    pub x1: V<S>,
    pub x2: V<S>,
    pub ends: Ends<S>,
    pub kn: S::f64s,
    pub ks: S::f64s,
    pub friction: S::f64s,
    pub cn: S::f64s,
    pub cs: S::f64s,
    /// The shear history: stored shear force and previous normal.
    pub shear: V<S>,
    pub last_normal: V<S>,
    pub dt: f64,
}

/// What it writes: the slot's force, normal and levers, the new shear
/// force of the history (whose normal is the slot's), and the overlap. A
/// lane whose overlap is not positive does not touch: its results are to
/// be thrown away and the contact cleared, as the one-contact kernel does.
pub(crate) struct Output<S: Simd> {
    pub force: V<S>,
    pub normal: V<S>,
    pub l1: S::f64s,
    pub l2: S::f64s,
    pub shear: V<S>,
    pub overlap: S::f64s,
}

/// Which of a lane of pairs' spheres are surely apart, bit `l` for lane
/// `l`: `world::surely_apart` operation for operation, so the same bits as
/// the one-pair test (a NaN distance is not apart).
#[inline(always)]
pub(crate) fn surely_apart<S: Simd>(s: S, x1: V<S>, r1: S::f64s, x2: V<S>, r2: S::f64s) -> u64 {
    let o = Ops(s);
    let d = o.sub(x2, x1);
    let reach = s.add_f64s(r1, r2);
    let limit = s.mul_f64s(s.mul_f64s(reach, reach), s.splat_f64s(1.0 + 1e-10));
    let apart = s.greater_than_f64s(o.dot(d, d), limit);
    let lanes = pulp::bytemuck::cast_slice::<S::m64s, u64>(std::slice::from_ref(&apart));
    lanes
        .iter()
        .enumerate()
        .fold(0, |bits, (l, &m)| bits | (m & 1) << l)
}

/// The linear grain-pair kernel on a lane of contacts:
/// `contact_sphere_sphere`, the relative velocity and twist,
/// `ShearHistory::rotate_into`, `linear_force` with `coulomb`, and `slot`,
/// each operation as there.
#[inline(always)]
pub(crate) fn linear_grain_pairs<S: Simd>(s: S, c: &Input<S>) -> Output<S> {
    let o = Ops(s);
    let k = |x: f64| s.splat_f64s(x);
    // contact_sphere_sphere
    let d = o.sub(c.x2, c.x1);
    let dist2 = o.dot(d, d);
    let apart = s.greater_than_f64s(dist2, k(0.0));
    let root = s.sqrt_f64s(dist2);
    let dist = s.select_f64s(apart, root, k(0.0));
    // A lane at zero distance divides by 1, and takes +z instead.
    let unit = o.div(d, s.select_f64s(apart, root, k(1.0)));
    let z = V {
        x: k(0.0),
        y: k(0.0),
        z: k(1.0),
    };
    let normal = o.select(apart, unit, z);
    let overlap = s.sub_f64s(s.add_f64s(c.ends.r1, c.ends.r2), dist);
    let a1 = s.sub_f64s(c.ends.r1, s.mul_f64s(k(0.5), overlap));
    let arm1 = o.scale(normal, a1);
    let point = o.add(c.x1, arm1);
    let arm2 = o.sub(point, c.x2);
    // The relative velocity at the contact point, and the twist.
    let rel_vel = o.sub(
        o.add(c.ends.v2, o.cross(c.ends.w2, arm2)),
        o.add(c.ends.v1, o.cross(c.ends.w1, arm1)),
    );
    let spin = o.dot(o.add(c.ends.w1, c.ends.w2), normal);
    let twist = s.mul_f64s(s.mul_f64s(k(0.5), spin), k(c.dt));
    // ShearHistory::rotate_into: a zero history stays as it is.
    let fs = c.shear;
    let tilt = o.cross(c.last_normal, normal);
    let turned = o.sub(fs, o.cross(fs, tilt));
    let turned = o.sub(turned, o.cross(turned, o.scale(normal, twist)));
    let turned = o.sub(turned, o.scale(normal, o.dot(turned, normal)));
    let history = o.select(o.is_zero(fs), fs, turned);
    // linear_force
    let vn = o.dot(rel_vel, normal);
    let vt = o.sub(rel_vel, o.scale(normal, vn));
    let fn_spring = s.mul_f64s(c.kn, overlap);
    let fn_total = s.sub_f64s(fn_spring, s.mul_f64s(c.cn, vn));
    let trial = o.add(history, o.scale(vt, s.mul_f64s(c.ks, k(c.dt))));
    // coulomb: a sliding lane has fs2 > limit² ≥ 0, so a positive root.
    let limit = s.mul_f64s(c.friction, fn_spring);
    let fs2 = o.dot(trial, trial);
    let sliding = s.greater_than_f64s(fs2, s.mul_f64s(limit, limit));
    let slipped = o.scale(trial, s.div_f64s(limit, s.sqrt_f64s(fs2)));
    let shear = o.select(sliding, slipped, trial);
    let shear_total = o.select(sliding, slipped, o.add(trial, o.scale(vt, c.cs)));
    let force = o.add(o.scale(o.neg(normal), fn_total), shear_total);
    // slot: l1 = (arm1·n).max(MIN_POSITIVE), l2 = −(arm2·n).
    let l1 = o.at_least_min_positive(o.dot(arm1, normal));
    let l2 = s.neg_f64s(o.dot(arm2, normal));
    Output {
        force,
        normal,
        l1,
        l2,
        shear,
        overlap,
    }
}

/// What the intact-bond kernel reads of a lane's bond: the unit normal
/// and the distance of its centres, computed before.
pub(crate) struct BondInput<S: Simd> {
    pub normal: V<S>,
    pub dist: S::f64s,
    pub ends: Ends<S>,
    pub kn: S::f64s,
    pub ks: S::f64s,
    pub tensile_strength: S::f64s,
    /// The squared shear strength, +∞ for a bond without one.
    pub shear_limit2: S::f64s,
    pub ref_overlap: S::f64s,
    pub shear: V<S>,
    pub dt: f64,
}

/// What it writes: the slot's force and levers, the new stored shear
/// force, and whether a strength is exceeded (then nothing is to be
/// written, and the bond is to be taken one by one).
pub(crate) struct BondOutput<S: Simd> {
    pub force: V<S>,
    pub l1: S::f64s,
    pub l2: S::f64s,
    pub shear: V<S>,
    pub failed: S::m64s,
}

/// The intact-bond kernel (`world::intact_bond`: `carry_shear`, then
/// `bond_force`) on a lane of bonds, each operation as there.
#[inline(always)]
pub(crate) fn intact_bonds<S: Simd>(s: S, c: &BondInput<S>) -> BondOutput<S> {
    let o = Ops(s);
    let k = |x: f64| s.splat_f64s(x);
    let n = c.normal;
    let overlap = s.sub_f64s(s.add_f64s(c.ends.r1, c.ends.r2), c.dist);
    let half = s.mul_f64s(k(0.5), overlap);
    let l1 = s.sub_f64s(c.ends.r1, half);
    let l2 = s.sub_f64s(c.ends.r2, half);
    let lever = o.add(o.scale(c.ends.w1, l1), o.scale(c.ends.w2, l2));
    let rel_vel = o.sub(o.sub(c.ends.v2, c.ends.v1), o.cross(lever, n));
    let spin = o.dot(o.add(c.ends.w1, c.ends.w2), n);
    let twist = s.mul_f64s(s.mul_f64s(k(0.5), spin), k(c.dt));
    // carry_shear
    let fs = o.sub(c.shear, o.cross(c.shear, o.scale(n, twist)));
    let carried = o.sub(fs, o.scale(n, o.dot(fs, n)));
    // bond_force
    let vn = o.dot(rel_vel, n);
    let vt = o.sub(rel_vel, o.scale(n, vn));
    let fnorm = s.mul_f64s(c.kn, s.sub_f64s(overlap, c.ref_overlap));
    let shear = o.add(carried, o.scale(vt, s.mul_f64s(c.ks, k(c.dt))));
    let failed = s.or_m64s(
        s.greater_than_f64s(s.neg_f64s(fnorm), c.tensile_strength),
        s.greater_than_f64s(o.dot(shear, shear), c.shear_limit2),
    );
    let force = o.add(o.scale(o.neg(n), fnorm), shear);
    let l1 = o.at_least_min_positive(l1);
    BondOutput {
        force,
        l1,
        l2,
        shear,
        failed,
    }
}
