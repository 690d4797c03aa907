//! The DEM system and its time step.
//!
//! [`World::step`] is a flat sequence of named stages (see
//! [`crate::timers::STAGES`]): move walls → rebuild neighbours when needed →
//! contact forces (pairs and walls) → bonds → membrane pressure → gather and
//! integrate. Every contact, wall contact and bond writes its force into its
//! own slot; each particle then sums its slots in slot order (on more than
//! one thread, each range of particles its own: [`ScatterRange`]) and is
//! integrated, so the result does not depend on the number of threads.

use crate::bonds::{BondKind, Bonds};
use crate::geometry::{
    contact_sphere_cylinder_inside, contact_sphere_plane, contact_sphere_sphere, ContactGeometry,
};
use crate::isa::InstructionSet;
use crate::law::bond::{bond_force, carry_shear, BondFailure, BondParams};
use crate::law::{ContactKinematics, Law, ShearHistory};
use crate::material::{ContactProps, MaterialTable, PairConstants, RollingConstants};
use crate::particles::{dof, Family, Particles};
use crate::pressure::FollowerPressure;
use crate::timers::StepTimers;
use crate::walls::{Wall, WallShape};
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Work items per rayon task: small loops are not split further. Also the
/// chunk of contacts, rolling pairs or bonds that one task runs through one
/// dispatch of its instruction set ([`crate::isa`]).
const MIN_LEN: usize = 512;

/// `World::attached_wall` of a body attached to no wall.
const NOT_ATTACHED: u32 = u32::MAX;

/// A pair slot between a grain and a body attached to a wall.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct AttachedSlot {
    slot: u32,
    wall: u32,
    /// The grain is the pair's first body (the slot's force acts on it).
    grain_first: bool,
}

/// Loops shorter than this run on the calling thread: a fork-join costs
/// more than the work.
const SERIAL_BELOW: usize = 2 * MIN_LEN;

/// True when a loop of `n` items should run serially (one thread, or too
/// short to be worth splitting).
#[inline]
fn serial(n: usize) -> bool {
    n < SERIAL_BELOW || rayon::current_num_threads() == 1
}

/// What one interaction writes for its two bodies: the force on body 1,
/// the contact normal and the two lever lengths. The contact point is at
/// x1 + l1·n = x2 − l2·n; body 2 receives −force; torques are l1·n×F on body
/// 1 and l2·n×F on body 2. A slot with `l1 == 0` is not touching.
/// One cache line per slot.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
#[repr(C, align(64))]
pub struct SlotOut {
    /// Force on body 1 (N); body 2 receives −force.
    pub force: DVec3,
    /// Unit contact normal from body 1 to body 2.
    pub normal: DVec3,
    /// Distance from the centre of body 1 to the contact point (m); 0 when not touching.
    pub l1: f64,
    /// Distance from the centre of body 2 to the contact point (m); 0 for a wall.
    pub l2: f64,
}

impl SlotOut {
    /// True when the interaction is touching (carries force).
    #[inline(always)]
    pub fn touching(&self) -> bool {
        self.l1 != 0.0
    }

    /// Normal force (N), positive in compression.
    #[inline(always)]
    pub fn normal_force(&self) -> f64 {
        -self.force.dot(self.normal)
    }

    /// Lever arm from body 1's centre to the contact point.
    #[inline(always)]
    pub fn arm1(&self) -> DVec3 {
        self.normal * self.l1
    }

    /// Lever arm from body 2's centre to the contact point.
    #[inline(always)]
    pub fn arm2(&self) -> DVec3 {
        self.normal * -self.l2
    }
}

/// One particle's state as the integration updates it: ((((position,
/// velocity), angular velocity), rotation), (force, torque)), the force and
/// torque already summed.
type BodyState<'a> = (
    (
        ((&'a mut DVec3, &'a mut DVec3), &'a mut DVec3),
        &'a mut DVec3,
    ),
    (&'a DVec3, &'a DVec3),
);

/// Scatter ranges per worker thread (see [`ScatterRange`]): more than one
/// lets rayon hand a range of a thread that falls behind to the other; each
/// boundary between ranges costs the slots across it, read by both ranges.
const SCATTER_RANGES_PER_THREAD: usize = 2;

/// In a [`SlotRun`]: the slots' body 1 is in the range.
const END_1: u32 = 1;
/// In a [`SlotRun`]: the slots' body 2 is in the range.
const END_2: u32 = 2;
/// In a [`SlotRun`]: both of the slots' bodies are in the range.
const BOTH_ENDS: u32 = END_1 | END_2;

/// Consecutive slots of one list (pairs, wall pairs or bonds) whose ends in
/// a [`ScatterRange`] are the same: `ends` of [`END_1`] and [`END_2`]. The
/// bodies are sorted in space, so a range's slots come in a few long runs
/// with both ends inside, broken where a slot crosses the range's
/// boundary; the scatter runs through each run as the one-thread scatter
/// runs through its lists, with `ends` a constant of the loop
/// ([`add_run`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct SlotRun {
    /// The first slot's index in its list.
    start: u32,
    /// One past the last slot's index.
    end: u32,
    /// Which of the slots' bodies are the range's.
    ends: u32,
}

impl SlotRun {
    fn slots(&self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }
}

/// Appends slot `k` with `ends` to a range's runs: it lengthens the last
/// run when it follows it with the same ends.
fn push_slot(runs: &mut Vec<SlotRun>, k: u32, ends: u32) {
    match runs.last_mut() {
        Some(last) if last.end == k && last.ends == ends => last.end = k + 1,
        _ => runs.push(SlotRun {
            start: k,
            end: k + 1,
            ends,
        }),
    }
}

/// The slots of `run` (`out` and `pairs` are its whole list, `apart` the
/// grain pairs' words of pairs apart) added onto their pairs' ends in the
/// range ([`add_slots`]). Each arm of the match is a loop with the ends a
/// constant.
#[inline(always)]
fn add_run<const GRAIN_PAIRS: bool>(
    force: &mut [DVec3],
    torque: &mut [DVec3],
    run: &SlotRun,
    out: &[SlotOut],
    pairs: &[[u32; 2]],
    apart: &[u64],
    lo: usize,
) {
    let slots = run.slots();
    match run.ends {
        BOTH_ENDS => {
            add_slots::<BOTH_ENDS, GRAIN_PAIRS>(force, torque, out, pairs, apart, slots, lo)
        }
        END_1 => add_slots::<END_1, GRAIN_PAIRS>(force, torque, out, pairs, apart, slots, lo),
        _ => add_slots::<END_2, GRAIN_PAIRS>(force, torque, out, pairs, apart, slots, lo),
    }
}

/// The slots `slots` of a list (`out` and `pairs` whole) added onto the
/// ends `ENDS` of their pairs (the one-thread scatter's whole lists, or a
/// run of a range's): with `ENDS` a constant, the tests of [`add_slot`]
/// fold away in the loop. Grain-pair slots (`GRAIN_PAIRS`) are added
/// without a test ([`add_grain_pair`]), but for those of pairs marked in
/// `apart` ([`World::pair_apart`]): their slots are all zeros, which add
/// nothing, so they are not read. Bond slots are added where they touch
/// (a broken bond's does not). Either way in slot order.
#[inline(always)]
fn add_slots<const ENDS: u32, const GRAIN_PAIRS: bool>(
    force: &mut [DVec3],
    torque: &mut [DVec3],
    out: &[SlotOut],
    pairs: &[[u32; 2]],
    apart: &[u64],
    slots: std::ops::Range<usize>,
    lo: usize,
) {
    if !GRAIN_PAIRS {
        for (o, &pair) in out[slots.clone()].iter().zip(&pairs[slots]) {
            if o.touching() {
                add_slot(force, torque, o, pair, ENDS, lo);
            }
        }
        return;
    }
    const B: usize = PREFILTER_BLOCK;
    let mut k = slots.start;
    while k < slots.end {
        let b = k / B;
        let block_end = ((b + 1) * B).min(slots.end);
        // The block's slots from k to block_end, less those apart (a word
        // not known, or the begun block's, marks none).
        let span = (u64::MAX >> (B - (block_end - b * B))) & (u64::MAX << (k - b * B));
        let mut bits = span & !apart.get(b).copied().unwrap_or(0);
        while bits != 0 {
            let s = b * B + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            add_grain_pair(force, torque, &out[s], pairs[s], ENDS, lo);
        }
        k = block_end;
    }
}

/// Wall-pair slots added onto their grains where they touch (a wall pair's
/// only body is its first).
#[inline(always)]
fn add_wall_slots(
    force: &mut [DVec3],
    torque: &mut [DVec3],
    out: &[SlotOut],
    wall_pairs: &[[u32; 2]],
    lo: usize,
) {
    for (o, &[i, _]) in out.iter().zip(wall_pairs) {
        if o.touching() {
            add_slot(force, torque, o, [i, u32::MAX], END_1, lo);
        }
    }
}

/// Wall pairs' rolling moments added onto their grains.
#[inline(always)]
fn add_wall_rolling(torque: &mut [DVec3], moments: &[DVec3], wall_pairs: &[[u32; 2]], lo: usize) {
    for (m, &[i, _]) in moments.iter().zip(wall_pairs) {
        torque[i as usize - lo] += *m;
    }
}

/// Pairs' rolling moments added onto the ends `ENDS` (the one-thread
/// scatter's pairs, or a run of a range's).
#[inline(always)]
fn add_rolling<const ENDS: u32>(
    torque: &mut [DVec3],
    moments: &[DVec3],
    pairs: &[[u32; 2]],
    lo: usize,
) {
    for (m, &[i, j]) in moments.iter().zip(pairs) {
        if ENDS & END_1 != 0 {
            torque[i as usize - lo] += *m;
        }
        if ENDS & END_2 != 0 {
            torque[j as usize - lo] -= *m;
        }
    }
}

/// A contiguous range of bodies and the slots that act on them, for the
/// scatter on more than one thread: each range adds its slots onto its own
/// bodies in slot order, as the one-thread [`World::scatter_slots`] does,
/// so every body's sum is the same, term for term, whatever the ranges (the
/// cut may follow the number of threads). The bodies are sorted in space,
/// so nearly every slot has both ends in one range and is read once; a slot
/// across a boundary is listed, and read, by both ranges.
#[derive(Debug, Clone, Default)]
struct ScatterRange {
    /// The range's bodies.
    bodies: std::ops::Range<usize>,
    /// The pair, wall-pair and bond slots with an end in the range, in slot
    /// order, as runs of consecutive slots with the same ends ([`SlotRun`]).
    pairs: Vec<SlotRun>,
    walls: Vec<SlotRun>,
    bonds: Vec<SlotRun>,
}

/// The slots and their bodies, as [`scatter_range`] reads them.
struct SlotSource<'a> {
    pairs: &'a [[u32; 2]],
    wall_pairs: &'a [[u32; 2]],
    bond_pairs: &'a [[u32; 2]],
    /// Pairs, then wall pairs, then bonds (`World::out`).
    out: &'a [SlotOut],
    /// Rolling moments of the pairs then wall pairs; empty without rolling.
    roll: &'a [DVec3],
    /// The pairs found surely apart at this step ([`World::pair_apart`]).
    apart: &'a [u64],
}

/// Adds a slot onto the ends of its pair that `ends` names (`END_1`,
/// `END_2`); `lo` is the body whose force is `force[0]`.
#[inline(always)]
fn add_slot(
    force: &mut [DVec3],
    torque: &mut [DVec3],
    o: &SlotOut,
    [i, j]: [u32; 2],
    ends: u32,
    lo: usize,
) {
    // The torques cut to the forces' length (a test LLVM takes out of the
    // caller's loop): one bounds check of a body index serves both.
    let torque = &mut torque[..force.len()];
    let m = o.normal.cross(o.force);
    if ends & END_1 != 0 {
        let i = i as usize - lo;
        force[i] += o.force;
        torque[i] += m * o.l1;
    }
    if ends & END_2 != 0 {
        let j = j as usize - lo;
        force[j] -= o.force;
        torque[j] += m * o.l2;
    }
}

/// [`add_slot`] for a grain pair, without testing whether it touches. The
/// contact stage leaves the slot of a pair that does not touch all zeros,
/// and adding zeros leaves every sum as it was, bit for bit (a sum that
/// starts at +0 never becomes −0). A quarter of the bench packing's listed
/// pairs are gaps, in no order a branch predictor can learn: the zeros
/// cost less than the mispredicted test.
#[inline(always)]
fn add_grain_pair(
    force: &mut [DVec3],
    torque: &mut [DVec3],
    o: &SlotOut,
    pair: [u32; 2],
    ends: u32,
    lo: usize,
) {
    debug_assert!(
        o.touching() || (o.force, o.normal, o.l2) == (DVec3::ZERO, DVec3::ZERO, 0.0),
        "a pair slot that does not touch holds {o:?}"
    );
    add_slot(force, torque, o, pair, ends, lo);
}

/// What the integration of one body reads besides its own state (see
/// [`World::stage_gather_integrate`]); its `body` is `#[inline(always)]` so
/// that both loops over the bodies hold it (LLVM called a closure of this
/// size once per body).
struct Integrator<'a> {
    mass: &'a [f64],
    inv_mass: &'a [f64],
    inv_inertia: &'a [f64],
    fixed: &'a [u8],
    group: &'a [u16],
    ext_force: &'a [DVec3],
    damping: &'a [f64],
    frame: Option<MeanVelocity>,
    gravity: DVec3,
    build: &'a [DVec3],
    dt: f64,
}

impl Integrator<'_> {
    /// Integrates body `i` over one step: PFC local damping, the leapfrog
    /// update of velocity, position, spin and rotation vector, fixed
    /// degrees of freedom kept. Returns its squared displacement since the
    /// last neighbour rebuild, and `i` if its state is no longer finite
    /// (`usize::MAX` if it is).
    #[inline(always)]
    fn body(&self, (i, ((((x, v), w), rot), (&fs, &ts))): (usize, BodyState<'_>)) -> (f64, usize) {
        let dt = self.dt;
        let fixed = self.fixed[i];
        let alpha = self.damping[self.group[i] as usize];
        let f = fs + self.ext_force[i] + self.gravity * self.mass[i];
        let v_damped = match &self.frame {
            None => *v,
            Some(field) => *v - field.at(*x),
        };
        let fd = damp(f, v_damped, alpha);
        let a = fd * self.inv_mass[i];
        add_on_free_axes(v, a * dt, fixed, [dof::X, dof::Y, dof::Z]);
        *x += *v * dt;
        let td = damp(ts, *w, alpha);
        let aw = td * self.inv_inertia[i];
        add_on_free_axes(w, aw * dt, fixed, [dof::RX, dof::RY, dof::RZ]);
        *rot += *w * dt;
        let finite = all_finite(*x, *v, *w);
        let d2 = match self.build.get(i) {
            Some(&at_build) => (*x - at_build).length_squared(),
            None => f64::INFINITY,
        };
        (d2, if finite { usize::MAX } else { i })
    }
}

/// The rolling stage's pair kernel ([`World::stage_rolling`]); `run` is
/// `#[inline(always)]` so that the serial and the parallel loop each hold
/// its body (LLVM called a closure of this size once per pair).
struct RollingPairs<'a> {
    /// The contact stage's slots of this step (pairs first).
    out: &'a [SlotOut],
    pair_law: &'a [Law],
    p: &'a Particles,
    dt: f64,
}

impl RollingPairs<'_> {
    #[inline(always)]
    fn run(&self, (s, ((((&[i, j], c), rc), h), m_out)): (usize, RollItem<'_>)) {
        let (p, dt) = (self.p, self.dt);
        let o = &self.out[s];
        if !o.touching() || rc.kr == 0.0 {
            *h = ShearHistory::default();
            *m_out = DVec3::ZERO;
            return;
        }
        let (i, j) = (i as usize, j as usize);
        let n = o.normal;
        let overlap = p.radius[i] + p.radius[j] - (p.pos[j] - p.pos[i]).length();
        let (wi, wj) = (p.omega[i], p.omega[j]);
        let rel = wj - wi;
        let bend = rel - n * rel.dot(n);
        let twist = 0.5 * (wi + wj).dot(n) * dt;
        *m_out = match self.pair_law.get(s) {
            None | Some(Law::Linear) => {
                evolve_rolling(h, rc, n, bend, twist, rc.kr * dt, c.kn * overlap)
            }
            Some(&law) => {
                let kr = rc.kr * law.stiffness_scale(overlap);
                evolve_rolling(
                    h,
                    rc,
                    n,
                    bend,
                    twist,
                    kr * dt,
                    law.elastic_normal(c, overlap),
                )
            }
        };
    }
}

/// The rolling kernel's run down the pairs from slot `start` on.
struct RollingRun<'a, 'k> {
    kernel: &'k RollingPairs<'k>,
    start: usize,
    pairs: &'a [[u32; 2]],
    consts: &'a [PairConstants],
    roll_consts: &'a [RollingConstants],
    hist: &'a mut [ShearHistory],
    out: &'a mut [DVec3],
}

impl pulp::WithSimd for RollingRun<'_, '_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let pairs = self
            .pairs
            .iter()
            .zip(self.consts.iter())
            .zip(self.roll_consts.iter())
            .zip(self.hist.iter_mut())
            .zip(self.out.iter_mut());
        for (k, item) in pairs.enumerate() {
            self.kernel.run((self.start + k, item));
        }
    }
}

/// One step of a rolling moment: the stored moment carried into the
/// contact plane of normal `n` (turned by `twist` about it), incremented
/// by `bend` times `kr_dt` (k_r dt), and limited to the rolling limit
/// times the elastic normal force `fn_elastic`; stored and returned.
#[inline(always)]
fn evolve_rolling(
    h: &mut ShearHistory,
    rc: &RollingConstants,
    n: DVec3,
    bend: DVec3,
    twist: f64,
    kr_dt: f64,
    fn_elastic: f64,
) -> DVec3 {
    h.rotate_into(n, twist);
    let mut m = h.shear + bend * kr_dt;
    let limit = rc.limit * fn_elastic.max(0.0);
    let m2 = m.length_squared();
    if m2 > limit * limit {
        m *= if m2 > 0.0 { limit / m2.sqrt() } else { 0.0 };
    }
    h.shear = m;
    m
}

/// Whether every component of `a`, `b` and `c` is finite: a finite value
/// times zero is ±0 and a sum of ±0 is ±0, which equals 0, while an
/// infinity times zero, or a NaN, is NaN and stays NaN through the sums.
/// The same answer as nine `is_finite` tests, in three products, two sums
/// and one comparison per axis.
#[inline(always)]
fn all_finite(a: DVec3, b: DVec3, c: DVec3) -> bool {
    a * 0.0 + b * 0.0 + c * 0.0 == DVec3::ZERO
}

/// `v += inc` on the axes that `fixed` leaves free, `axes` the degrees of
/// freedom of x, y and z ([`dof`]). A body free along all three (nearly
/// every one) takes the vector sum: the same three sums, one test.
#[inline(always)]
fn add_on_free_axes(v: &mut DVec3, inc: DVec3, fixed: u8, axes: [u8; 3]) {
    if fixed & (axes[0] | axes[1] | axes[2]) == 0 {
        *v += inc;
    } else {
        for (k, axis) in axes.into_iter().enumerate() {
            if fixed & axis == 0 {
                v[k] += inc[k];
            }
        }
    }
}

/// Every slot summed onto the bodies, in slot order: pairs, wall pairs,
/// bonds, then the rolling moments (the one-thread scatter).
struct ScatterAll<'a> {
    source: SlotSource<'a>,
    force: &'a mut [DVec3],
    torque: &'a mut [DVec3],
}

impl pulp::WithSimd for ScatterAll<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let Self {
            source: s,
            force,
            torque,
        } = self;
        force.fill(DVec3::ZERO);
        torque.fill(DVec3::ZERO);
        let np = s.pairs.len();
        let nw = s.wall_pairs.len();
        let (pair_out, rest) = s.out.split_at(np);
        let (wall_out, bond_out) = rest.split_at(nw);
        add_slots::<BOTH_ENDS, true>(force, torque, pair_out, s.pairs, s.apart, 0..np, 0);
        add_wall_slots(force, torque, wall_out, s.wall_pairs, 0);
        let nb = s.bond_pairs.len();
        add_slots::<BOTH_ENDS, false>(force, torque, bond_out, s.bond_pairs, &[], 0..nb, 0);
        if !s.roll.is_empty() {
            let (pair_roll, wall_roll) = s.roll.split_at(np);
            add_rolling::<BOTH_ENDS>(torque, pair_roll, s.pairs, 0);
            add_wall_rolling(torque, wall_roll, s.wall_pairs, 0);
        }
    }
}

/// What integrating bodies returns: the largest squared displacement since
/// the last rebuild, and the first body whose state is not finite
/// (`usize::MAX` if none).
type Integrated = (f64, usize);

#[inline(always)]
fn merge_integrated(a: Integrated, b: Integrated) -> Integrated {
    (a.0.max(b.0), a.1.min(b.1))
}

/// Consecutive bodies, from body `start` on, integrated over one step
/// (`force` and `torque` are mutable so that [`ScatterIntegrate`] can sum
/// them first).
struct Integrate<'a, 'i> {
    integrator: &'i Integrator<'i>,
    start: usize,
    pos: &'a mut [DVec3],
    vel: &'a mut [DVec3],
    omega: &'a mut [DVec3],
    rotation: &'a mut [DVec3],
    force: &'a mut [DVec3],
    torque: &'a mut [DVec3],
}

impl pulp::WithSimd for Integrate<'_, '_> {
    type Output = Integrated;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Integrated {
        // A `for` loop, not `fold`: the library's `Zip::fold` is a
        // function of its own, compiled for the baseline.
        let bodies = self
            .pos
            .iter_mut()
            .zip(self.vel.iter_mut())
            .zip(self.omega.iter_mut())
            .zip(self.rotation.iter_mut())
            .zip(self.force.iter().zip(self.torque.iter()));
        let mut acc = (0.0, usize::MAX);
        for (k, body) in bodies.enumerate() {
            acc = merge_integrated(acc, self.integrator.body((self.start + k, body)));
        }
        acc
    }
}

/// A scatter range's slots summed onto its bodies ([`scatter_range`]),
/// then its bodies integrated: `bodies` is the range's part of the
/// bodies' arrays.
struct ScatterIntegrate<'a, 'i> {
    range: &'a ScatterRange,
    source: &'a SlotSource<'a>,
    bodies: Integrate<'a, 'i>,
}

impl pulp::WithSimd for ScatterIntegrate<'_, '_> {
    type Output = Integrated;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Integrated {
        let b = self.bodies;
        scatter_range(self.range, self.source, &mut *b.force, &mut *b.torque);
        b.with_simd(simd)
    }
}

/// Sums the slots of `range` onto its bodies: `force` and `torque` are the
/// range's part of the bodies' arrays. The order is slot order, pairs then
/// wall pairs then bonds, then the rolling moments: term for term the sums
/// of [`World::scatter_slots`].
#[inline(always)]
fn scatter_range(
    range: &ScatterRange,
    s: &SlotSource<'_>,
    force: &mut [DVec3],
    torque: &mut [DVec3],
) {
    force.fill(DVec3::ZERO);
    torque.fill(DVec3::ZERO);
    let lo = range.bodies.start;
    let (np, nw) = (s.pairs.len(), s.wall_pairs.len());
    let (pair_out, rest) = s.out.split_at(np);
    let (wall_out, bond_out) = rest.split_at(nw);
    for run in &range.pairs {
        add_run::<true>(force, torque, run, pair_out, s.pairs, s.apart, lo);
    }
    for run in &range.walls {
        let (out, walls) = (&wall_out[run.slots()], &s.wall_pairs[run.slots()]);
        add_wall_slots(force, torque, out, walls, lo);
    }
    for run in &range.bonds {
        add_run::<false>(force, torque, run, bond_out, s.bond_pairs, &[], lo);
    }
    if !s.roll.is_empty() {
        let (pair_roll, wall_roll) = s.roll.split_at(np);
        for run in &range.pairs {
            let (moments, pairs) = (&pair_roll[run.slots()], &s.pairs[run.slots()]);
            match run.ends {
                BOTH_ENDS => add_rolling::<BOTH_ENDS>(torque, moments, pairs, lo),
                END_1 => add_rolling::<END_1>(torque, moments, pairs, lo),
                _ => add_rolling::<END_2>(torque, moments, pairs, lo),
            }
        }
        for run in &range.walls {
            let (moments, walls) = (&wall_roll[run.slots()], &s.wall_pairs[run.slots()]);
            add_wall_rolling(torque, moments, walls, lo);
        }
    }
}

/// `v` cut into consecutive parts at `bounds` (`bounds[0] == 0`, the last
/// `v.len()`).
fn split_at_bounds<'a, T>(mut v: &'a mut [T], bounds: &[usize]) -> Vec<&'a mut [T]> {
    bounds
        .windows(2)
        .map(|b| {
            let (part, rest) = std::mem::take(&mut v).split_at_mut(b[1] - b[0]);
            v = rest;
            part
        })
        .collect()
}

/// One bond as the bond stage sees it: (((((pair, kind), reference
/// overlap), history), broken), (slot, failure code)).
type BondItem<'a> = (
    (
        (((&'a [u32; 2], &'a u32), &'a f64), &'a mut ShearHistory),
        &'a mut bool,
    ),
    (&'a mut SlotOut, &'a mut u8),
);

/// One pair as the rolling stage sees it: ((((pair, constants), rolling
/// constants), rolling history), moment out).
type RollItem<'a> = (
    (
        ((&'a [u32; 2], &'a PairConstants), &'a RollingConstants),
        &'a mut ShearHistory,
    ),
    &'a mut DVec3,
);

/// What every bond of the bond stage reads: the bodies, the bond kinds,
/// the time step, and the flag raised when a bond breaks.
struct BondStage<'a> {
    p: &'a Particles,
    kinds: &'a [BondKind],
    dt: f64,
    any_failed: &'a AtomicBool,
}

impl BondStage<'_> {
    /// [`BondStage::bond`] on bond `k` of a block.
    #[inline(always)]
    fn bond_at(&self, k: usize, b: &mut BondBlockArrays<'_, '_>) {
        let item = (
            (
                (((&b.pairs[k], &b.kind[k]), &b.r0[k]), &mut b.hist[k]),
                &mut b.broken[k],
            ),
            (&mut b.out[k], &mut b.fail[k]),
        );
        self.bond(item, &b.geometry[k]);
    }

    /// Bonds `k` to `k + 3` of a block, all intact, in lanes of `S` (four
    /// wide: [`crate::lanes::intact_bonds`]). Writes their slots and
    /// histories and returns true, or, if one of them breaks now, writes
    /// nothing and returns false (the caller takes them one by one).
    #[inline(always)]
    fn intact_bonds<S: pulp::Simd>(
        &self,
        simd: S,
        k: usize,
        b: &mut BondBlockArrays<'_, '_>,
    ) -> bool {
        use crate::lanes::{gather, intact_bonds, lanes, BondInput, Ends, V};
        let (p, dt) = (self.p, self.dt);
        let i = |l: usize| b.pairs[k + l][0] as usize;
        let j = |l: usize| b.pairs[k + l][1] as usize;
        let params = |l: usize| &self.kinds[b.kind[k + l] as usize].params;
        let o = intact_bonds(
            simd,
            &BondInput::<S> {
                normal: V::gather(|l| b.geometry[k + l].0),
                dist: gather::<S>(|l| b.geometry[k + l].1),
                ends: Ends::gather((&p.radius, &p.vel, &p.omega), i, j),
                kn: gather::<S>(|l| params(l).kn),
                ks: gather::<S>(|l| params(l).ks),
                tensile_strength: gather::<S>(|l| params(l).tensile_strength),
                shear_limit2: gather::<S>(|l| {
                    let s = params(l).shear_strength;
                    if s.is_finite() {
                        s * s
                    } else {
                        f64::INFINITY
                    }
                }),
                ref_overlap: gather::<S>(|l| b.r0[k + l]),
                shear: V::gather(|l| b.hist[k + l].shear),
                dt,
            },
        );
        if simd.first_true_m64s(o.failed) < S::F64_LANES {
            return false;
        }
        let (l1, l2) = (lanes::<S>(&o.l1), lanes::<S>(&o.l2));
        for l in 0..S::F64_LANES {
            b.hist[k + l].shear = o.shear.lane(l);
            b.out[k + l] = SlotOut {
                force: o.force.lane(l),
                normal: b.geometry[k + l].0,
                l1: l1[l],
                l2: l2[l],
            };
        }
        true
    }

    /// One bond, its unit normal and length already computed: an intact
    /// bond's force, or, for a broken one (or one breaking now), the
    /// contact of its two balls if they touch.
    #[inline(always)]
    fn bond(
        &self,
        (((((&[i, j], &kind), &r0), h), broken), (o, fail)): BondItem<'_>,
        &(normal, dist): &(DVec3, f64),
    ) {
        let (p, dt) = (self.p, self.dt);
        let (i, j) = (i as usize, j as usize);
        let kind = &self.kinds[kind as usize];
        if !*broken {
            match intact_bond(p, i, j, normal, dist, &kind.params, r0, dt, h) {
                Ok(s) => {
                    *o = s;
                    return;
                }
                Err(mode) => {
                    *broken = true;
                    *fail = match mode {
                        BondFailure::Tension => 1,
                        BondFailure::Shear => 2,
                    };
                    self.any_failed.store(true, Ordering::Relaxed);
                    *h = ShearHistory::default();
                }
            }
        }
        let g = contact_sphere_sphere(p.pos[i], p.radius[i], p.pos[j], p.radius[j]);
        if g.overlap <= 0.0 {
            *h = ShearHistory::default();
            *o = SlotOut::default();
            return;
        }
        let (wi, wj) = (p.omega[i], p.omega[j]);
        let rel_vel = (p.vel[j] + wj.cross(g.arm2)) - (p.vel[i] + wi.cross(g.arm1));
        let twist = 0.5 * (wi + wj).dot(g.normal) * dt;
        *o = touching_slot(
            Law::Linear,
            &kind.broken_constants,
            &g,
            rel_vel,
            twist,
            dt,
            h,
        );
    }
}

/// The bond kernel's run down a list of bonds (or a part of one), in
/// blocks of [`BOND_BLOCK`] and two passes each: first every bond's unit
/// normal and length (a square root and a division each, independent of
/// one another, so they overlap), then the rest of each bond with them.
struct BondRun<'a, 's> {
    stage: &'s BondStage<'s>,
    pairs: &'a [[u32; 2]],
    kind: &'a [u32],
    r0: &'a [f64],
    hist: &'a mut [ShearHistory],
    broken: &'a mut [bool],
    out: &'a mut [SlotOut],
    fail: &'a mut [u8],
}

impl pulp::WithSimd for BondRun<'_, '_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let pos = &self.stage.p.pos;
        let blocks = self
            .pairs
            .chunks(BOND_BLOCK)
            .zip(self.kind.chunks(BOND_BLOCK))
            .zip(self.r0.chunks(BOND_BLOCK))
            .zip(self.hist.chunks_mut(BOND_BLOCK))
            .zip(self.broken.chunks_mut(BOND_BLOCK))
            .zip(
                self.out
                    .chunks_mut(BOND_BLOCK)
                    .zip(self.fail.chunks_mut(BOND_BLOCK)),
            );
        for (((((pairs, kind), r0), hist), broken), (out, fail)) in blocks {
            let mut geometry = [(DVec3::ZERO, 0.0); BOND_BLOCK];
            for (g, &[i, j]) in geometry.iter_mut().zip(pairs) {
                *g = unit_and_length(pos[j as usize] - pos[i as usize]);
            }
            let mut block = BondBlockArrays {
                pairs,
                kind,
                r0,
                hist,
                broken,
                out,
                fail,
                geometry: &geometry,
            };
            let n = pairs.len();
            let mut k = 0;
            // Where the lanes are four wide, four bonds at a time: a group
            // with a broken bond, or with one that breaks now, goes one by
            // one, as do the last few of the block.
            const L: usize = crate::lanes::MAX_LANES;
            if S::F64_LANES == L {
                while k + L <= n {
                    let intact = !block.broken[k..k + L].iter().any(|&b| b);
                    if !(intact && self.stage.intact_bonds(simd, k, &mut block)) {
                        for m in k..k + L {
                            self.stage.bond_at(m, &mut block);
                        }
                    }
                    k += L;
                }
            }
            for m in k..n {
                self.stage.bond_at(m, &mut block);
            }
        }
    }
}

/// A block of bonds as [`BondRun`] runs it, with each bond's unit normal
/// and length.
struct BondBlockArrays<'a, 'g> {
    pairs: &'a [[u32; 2]],
    kind: &'a [u32],
    r0: &'a [f64],
    hist: &'a mut [ShearHistory],
    broken: &'a mut [bool],
    out: &'a mut [SlotOut],
    fail: &'a mut [u8],
    geometry: &'g [(DVec3, f64)],
}

/// Bonds per block of the bond stage (see `World::stage_bonds`).
const BOND_BLOCK: usize = 64;

/// A block of bonds: the slices of [`BondItem`].
type BondBlock<'a> = (
    (
        (
            ((&'a [[u32; 2]], &'a [u32]), &'a [f64]),
            &'a mut [ShearHistory],
        ),
        &'a mut [bool],
    ),
    (&'a mut [SlotOut], &'a mut [u8]),
);

/// Something that happened during a step that a run should report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Event {
    /// A bond broke.
    BondBroken {
        /// Step at which it broke.
        step: u64,
        /// Bond index.
        bond: usize,
        /// Ids of the two balls.
        ids: [u32; 2],
        /// Tension or shear.
        mode: BondFailure,
    },
}

/// A failure of a step, with the body and the step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// A position or velocity became NaN or infinite.
    #[error("non-finite state of particle id {id} at step {step} (position {pos:?}, velocity {vel:?}): the time step is probably too large for the stiffness, or a stiffness absurd")]
    NonFinite {
        /// Stable id of the first offending particle.
        id: u32,
        /// Step number.
        step: u64,
        /// Its position.
        pos: [f64; 3],
        /// Its velocity.
        vel: [f64; 3],
    },
}

/// Settings of the engine. The skin and gravity are constant over a run; the
/// damping may be changed between steps (a test damps its shear stage
/// differently from its preparation).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Settings {
    /// Verlet skin (m): pairs closer than this gap are listed.
    pub skin: f64,
    /// Gravity (m/s²).
    pub gravity: DVec3,
    /// Local non-viscous damping α of each damping group (PFC).
    pub local_damping: Vec<f64>,
    /// The velocity field the local damping is measured from: `None`, the
    /// absolute velocity (PFC); `Some(field)`, the velocity relative to it
    /// (the fluctuating velocity about a mean deformation field). Rotations
    /// are always damped on their absolute spin (the field has none).
    pub damping_frame: Option<MeanVelocity>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            skin: 1e-4,
            gravity: DVec3::ZERO,
            local_damping: vec![0.0],
            damping_frame: None,
        }
    }
}

/// An affine velocity field with a diagonal velocity gradient:
/// v(x) = velocity + gradient ∘ (x − origin) (component by component), the
/// mean deformation field of a specimen strained along its axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanVelocity {
    /// The point where the field's velocity is `velocity` (m).
    pub origin: DVec3,
    /// The velocity at `origin` (m/s).
    pub velocity: DVec3,
    /// The diagonal of the velocity gradient ∂v_k/∂x_k (1/s).
    pub gradient: DVec3,
}

impl MeanVelocity {
    /// The field's velocity at `x` (m/s).
    #[inline(always)]
    pub fn at(&self, x: DVec3) -> DVec3 {
        self.velocity + self.gradient * (x - self.origin)
    }
}

/// The whole DEM system. A clone is the same state (and the same thread
/// pool), to step on from there independently.
#[derive(Clone, Serialize, Deserialize)]
pub struct World {
    /// The bodies.
    pub particles: Particles,
    /// Contact properties between materials.
    pub materials: MaterialTable,
    /// Rigid walls.
    pub walls: Vec<Wall>,
    /// Bonded pairs.
    pub bonds: Bonds,
    /// Follower pressure on a membrane, if any.
    pub pressure: Option<FollowerPressure>,
    /// Engine settings.
    pub settings: Settings,
    /// Time step (s).
    pub dt: f64,
    /// Steps done.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Stage timers.
    #[serde(skip)]
    pub timers: StepTimers,
    /// Events not yet collected by the caller.
    pub events: Vec<Event>,

    /// Per particle, the plane wall it is attached to (see
    /// [`World::attach_to_wall`]), or `u32::MAX`; empty = none is.
    attached_wall: Vec<u32>,
    /// The pair slots between a grain and an attached body, in slot order,
    /// listed at each neighbour rebuild.
    attached_slots: Vec<AttachedSlot>,
    /// Verlet pairs (i < j), sorted.
    pairs: Vec<[u32; 2]>,
    pair_consts: Vec<PairConstants>,
    /// Per pair, the stored elastic shear force on body 1 (N). The contact
    /// normal at the last step, the other half of its history
    /// ([`ShearHistory`]), is its slot's (zero when the slot does not touch).
    pair_shear: Vec<DVec3>,
    /// Wall candidates (particle, wall), sorted.
    wall_pairs: Vec<[u32; 2]>,
    wall_consts: Vec<PairConstants>,
    /// Per wall pair, as `pair_shear`.
    wall_shear: Vec<DVec3>,
    /// Output slots: pairs, then wall pairs, then bonds.
    out: Vec<SlotOut>,
    pos_at_build: Vec<DVec3>,
    max_disp: f64,
    needs_rebuild: bool,
    bond_failure: Vec<u8>,
    /// Rolling resistance (PFC `rrlinear`), listed only when some pair of
    /// materials or some wall has it (all empty otherwise, and the step is
    /// the one without): per pair and per wall pair its constants and its
    /// stored rolling moment on body 1 (`ShearHistory::shear`, carried with
    /// the contact plane like a shear force); per pair then wall-pair slot,
    /// this step's moment on body 1 (body 2 receives its opposite).
    pair_roll_consts: Vec<RollingConstants>,
    pair_roll: Vec<ShearHistory>,
    wall_roll_consts: Vec<RollingConstants>,
    wall_roll: Vec<ShearHistory>,
    roll_out: Vec<DVec3>,
    /// The law of each pair and wall pair, listed only when some pair of
    /// materials or some wall has a law other than the linear one (empty
    /// otherwise: every contact is linear).
    pair_law: Vec<Law>,
    wall_law: Vec<Law>,
    /// How the slots are summed onto the bodies on more than one thread
    /// (see [`ScatterRange`]); built on demand after each neighbour rebuild
    /// and for each number of threads, so not saved.
    #[serde(skip)]
    scatter_plan: Vec<ScatterRange>,
    /// Per block of [`PREFILTER_BLOCK`] pairs, the pairs the last contact
    /// stage found surely apart, one bit each: their slots and shears are
    /// all zeros, so neither the next contact stage nor the scatter reads
    /// them ([`prefiltered_block`], [`add_slots`]). The last block, if
    /// begun only, marks none (its pairs go one by one). Empty after a
    /// neighbour rebuild or a resume: nothing known. Only the contact
    /// stage writes the pairs' slots, so a mark stays true until then.
    /// On the bench packing a quarter of the listed pairs are gaps: their
    /// slot lines were read twice a step, by the prefilter's `clear` and
    /// by the scatter.
    #[serde(skip)]
    pair_apart: Vec<u64>,
    #[serde(skip)]
    pool: Option<Arc<rayon::ThreadPool>>,
    /// The compiled version of the hot loops this world runs (see
    /// [`crate::isa`]); the results are the same bit for bit either way.
    #[serde(skip)]
    pub isa: InstructionSet,
}

impl World {
    /// A world of the given particles and materials, no walls, time step `dt`.
    pub fn new(
        particles: Particles,
        materials: MaterialTable,
        settings: Settings,
        dt: f64,
    ) -> Self {
        World {
            particles,
            materials,
            walls: Vec::new(),
            bonds: Bonds::default(),
            pressure: None,
            settings,
            dt,
            step: 0,
            time: 0.0,
            timers: StepTimers::default(),
            events: Vec::new(),
            attached_wall: Vec::new(),
            attached_slots: Vec::new(),
            pairs: Vec::new(),
            pair_consts: Vec::new(),
            pair_shear: Vec::new(),
            wall_pairs: Vec::new(),
            wall_consts: Vec::new(),
            wall_shear: Vec::new(),
            out: Vec::new(),
            pos_at_build: Vec::new(),
            max_disp: 0.0,
            needs_rebuild: true,
            bond_failure: Vec::new(),
            pair_roll_consts: Vec::new(),
            pair_roll: Vec::new(),
            wall_roll_consts: Vec::new(),
            wall_roll: Vec::new(),
            roll_out: Vec::new(),
            pair_law: Vec::new(),
            wall_law: Vec::new(),
            scatter_plan: Vec::new(),
            pair_apart: Vec::new(),
            pool: None,
            isa: InstructionSet::default(),
        }
    }

    /// Uses `n` worker threads (0 = rayon's global pool, i.e. all cores).
    /// Results are bit-identical whatever `n`.
    pub fn set_threads(&mut self, n: usize) {
        self.pool = if n == 0 {
            None
        } else {
            Some(Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .expect("thread pool"),
            ))
        };
    }

    /// Runs `f` inside this world's thread pool.
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.pool {
            Some(p) => p.install(f),
            None => f(),
        }
    }

    /// Runs `f(self)` inside this world's thread pool, entering it once: a
    /// loop of steps inside pays the hand-over to the pool's threads once,
    /// not at every step (on a loaded machine each hand-over can cost a
    /// scheduler time slice).
    pub fn with_pool<R: Send>(&mut self, f: impl FnOnce(&mut World) -> R + Send) -> R {
        match self.pool.clone() {
            Some(p) if p.current_thread_index().is_none() => p.install(|| f(self)),
            _ => f(self),
        }
    }

    /// The world's own thread pool, if it has one.
    pub fn pool(&self) -> Option<Arc<rayon::ThreadPool>> {
        self.pool.clone()
    }

    /// Forces a neighbour rebuild (and a refresh of per-contact constants) at
    /// the next step: call it after changing radii, masses, materials,
    /// particles or walls by hand.
    pub fn invalidate(&mut self) {
        self.needs_rebuild = true;
    }

    /// Attaches `bodies` to the plane wall `wall`: bodies that move with it
    /// (a membrane end ring clamped to a platen is part of the platen). The
    /// grains' push on an attached body, projected on the wall's normal,
    /// counts in that wall's `normal_force` and `contact_stiffness`, so that
    /// the servo and the wall's stress see what the attached body carries.
    pub fn attach_to_wall(&mut self, bodies: impl IntoIterator<Item = usize>, wall: usize) {
        self.attached_wall
            .resize(self.particles.len(), NOT_ATTACHED);
        for b in bodies {
            self.attached_wall[b] = wall as u32;
        }
        // On the current pairs; every neighbour rebuild lists them again.
        self.attached_slots = self.list_attached_slots();
    }

    /// Number of Verlet pairs currently listed.
    pub fn n_pairs(&self) -> usize {
        self.pairs.len()
    }

    /// Advances the system by one time step.
    pub fn step(&mut self) -> Result<(), StepError> {
        self.with_pool(|w| w.step_inner())
    }

    /// Advances by `n` steps, stopping at the first error.
    pub fn run(&mut self, n: u64) -> Result<(), StepError> {
        self.with_pool(|w| {
            for _ in 0..n {
                w.step_inner()?;
            }
            Ok(())
        })
    }

    fn step_inner(&mut self) -> Result<(), StepError> {
        let mut t = Instant::now();
        let dt = self.dt;
        self.stage_walls(dt);
        self.timers.lap(0, &mut t);
        self.stage_neighbours();
        self.timers.lap(1, &mut t);
        self.stage_contact_forces(dt);
        self.stage_rolling(dt);
        self.timers.lap(2, &mut t);
        self.stage_bonds(dt);
        self.timers.lap(3, &mut t);
        self.stage_membrane_pressure();
        self.timers.lap(4, &mut t);
        let res = self.stage_gather_integrate(dt);
        self.timers.lap(5, &mut t);
        self.timers.steps += 1;
        self.step += 1;
        self.time += dt;
        res
    }

    fn stage_walls(&mut self, dt: f64) {
        for w in &mut self.walls {
            w.advance(dt);
        }
    }

    fn stage_neighbours(&mut self) {
        let wall_moved = self
            .walls
            .iter()
            .map(|w| w.moved_since_build)
            .fold(0.0, f64::max);
        let skin = self.settings.skin;
        if self.needs_rebuild
            || self.pos_at_build.len() != self.particles.len()
            || self.max_disp > 0.5 * skin
            || self.max_disp + wall_moved > skin
        {
            self.rebuild();
        }
    }

    /// Rebuilds the Verlet lists now, carrying every contact's history over.
    pub fn rebuild(&mut self) {
        self.with_pool(|w| w.rebuild_inner())
    }

    fn rebuild_inner(&mut self) {
        let p = &self.particles;
        let skin = self.settings.skin;
        let new_pairs = crate::grid::build_pairs(p, skin);
        self.pair_shear = carry_history(&self.pairs, &self.pair_shear, &new_pairs);
        let rolling = self.any_props(|c| c.rolling_friction > 0.0);
        if rolling {
            self.pair_roll = carry_history(&self.pairs, &self.pair_roll, &new_pairs);
        }
        self.pair_consts = new_pairs
            .par_iter()
            .with_min_len(MIN_LEN)
            .map(|&[i, j]| {
                let (i, j) = (i as usize, j as usize);
                self.materials.get(p.material[i], p.material[j]).constants(
                    p.radius[i],
                    p.radius[j],
                    p.mass[i],
                    p.mass[j],
                )
            })
            .collect();
        let old_pairs = std::mem::replace(&mut self.pairs, new_pairs);

        let mut new_wall_pairs = Vec::new();
        let mut new_wall_consts = Vec::new();
        for i in 0..p.len() {
            if !p.wall_contact[i] {
                continue;
            }
            for (w, wall) in self.walls.iter().enumerate() {
                let g = wall_geometry(wall, p.pos[i], p.radius[i]);
                if g.overlap > -skin {
                    new_wall_pairs.push([i as u32, w as u32]);
                    let props = &wall.props[p.material[i] as usize];
                    new_wall_consts.push(props.constants(
                        p.radius[i],
                        f64::INFINITY,
                        p.mass[i],
                        f64::INFINITY,
                    ));
                }
            }
        }
        if rolling {
            self.pair_roll_consts =
                self.per_pair(|c, r1, r2| c.rolling(r1, r2).unwrap_or_default());
            self.wall_roll = carry_history(&self.wall_pairs, &self.wall_roll, &new_wall_pairs);
            self.wall_roll_consts = self.per_wall_pair(&new_wall_pairs, |c, r| {
                c.rolling(r, f64::INFINITY).unwrap_or_default()
            });
            self.roll_out = vec![DVec3::ZERO; self.pairs.len() + new_wall_pairs.len()];
        } else {
            self.pair_roll.clear();
            self.pair_roll_consts.clear();
            self.wall_roll.clear();
            self.wall_roll_consts.clear();
            self.roll_out.clear();
        }
        if self.any_props(|c| c.stiffness.law() != Law::Linear) {
            self.pair_law = self.per_pair(|c, _, _| c.stiffness.law());
            self.wall_law = self.per_wall_pair(&new_wall_pairs, |c, _| c.stiffness.law());
        } else {
            self.pair_law.clear();
            self.wall_law.clear();
        }
        self.wall_shear = carry_history(&self.wall_pairs, &self.wall_shear, &new_wall_pairs);
        let old_wall_pairs = std::mem::replace(&mut self.wall_pairs, new_wall_pairs);
        self.wall_consts = new_wall_consts;

        let (np, nw) = (self.pairs.len(), self.wall_pairs.len());
        // The slots changed: the scatter ranges are listed again at need,
        // and which pairs are apart is found again.
        self.scatter_plan.clear();
        self.pair_apart.clear();
        self.attached_slots = self.list_attached_slots();
        // The slots are carried with the histories: a slot says whether its
        // contact touched at the last step, so that one that ends now has
        // its shear cleared (`clear`), and holds its last normal.
        let (np_old, nw_old) = (old_pairs.len(), old_wall_pairs.len());
        let mut out = Vec::with_capacity(np + nw + self.bonds.len());
        if self.out.len() >= np_old + nw_old {
            carry_into(&old_pairs, &self.out[..np_old], &self.pairs, &mut out);
            let old_wall_out = &self.out[np_old..np_old + nw_old];
            carry_into(&old_wall_pairs, old_wall_out, &self.wall_pairs, &mut out);
        }
        out.resize(np + nw + self.bonds.len(), SlotOut::default());
        self.out = out;
        self.bond_failure = vec![0; self.bonds.len()];
        self.pos_at_build = p.pos.clone();
        self.max_disp = 0.0;
        for w in &mut self.walls {
            w.moved_since_build = 0.0;
        }
        self.needs_rebuild = false;
        self.timers.rebuilds += 1;
    }

    fn stage_contact_forces(&mut self, dt: f64) {
        let np = self.pairs.len();
        let words = np.div_ceil(PREFILTER_BLOCK);
        if self.pair_apart.len() != words {
            // Nothing known (after a rebuild or a resume): each pair's
            // slot is read.
            self.pair_apart = vec![0; words];
        }
        let p = &self.particles;
        let (pair_out, rest) = self.out.split_at_mut(np);
        let wall_out = &mut rest[..self.wall_pairs.len()];
        // One kernel per kind of contact, the law a parameter: every
        // contact linear (the law a constant, folded away), or each its own.
        let bodies = Bodies {
            pos: &p.pos,
            radius: &p.radius,
            vel: &p.vel,
            omega: &p.omega,
            dt,
        };
        for_each_contact(
            ContactRun {
                pairs: &self.pairs,
                consts: &self.pair_consts,
                shear: &mut self.pair_shear,
                out: pair_out,
                laws: &self.pair_law,
                apart: &mut self.pair_apart,
                kernel: &GrainPairs(bodies),
            },
            self.isa,
        );
        for_each_contact(
            ContactRun {
                pairs: &self.wall_pairs,
                consts: &self.wall_consts,
                shear: &mut self.wall_shear,
                out: wall_out,
                laws: &self.wall_law,
                apart: &mut [],
                kernel: &WallPairs(bodies, &self.walls),
            },
            self.isa,
        );
        // Wall loads, summed in slot order.
        for w in &mut self.walls {
            w.force = DVec3::ZERO;
            w.moment = DVec3::ZERO;
            w.normal_force = 0.0;
            w.contact_stiffness = 0.0;
            w.n_contacts = 0;
        }
        for (s, &[_, w]) in self.wall_pairs.iter().enumerate() {
            let o = &self.out[np + s];
            if !o.touching() {
                continue;
            }
            let wall = &mut self.walls[w as usize];
            let body = self.wall_pairs[s][0] as usize;
            let point = self.particles.pos[body] + o.arm1();
            wall.force -= o.force;
            wall.moment += (point - wall.reference_point()).cross(-o.force);
            // The compressive load (servo, stress) is the grains' push: a
            // membrane ball bearing on a platen stands where the laboratory
            // membrane bears on the side of the end cap.
            if self.particles.family[body] == Family::Grain {
                wall.normal_force += o.normal_force();
                wall.contact_stiffness += match self.wall_law.get(s) {
                    None | Some(Law::Linear) => self.wall_consts[s].kn,
                    Some(&law) => {
                        let g = wall_geometry(
                            wall,
                            self.particles.pos[body],
                            self.particles.radius[body],
                        );
                        law.tangent_kn(&self.wall_consts[s], g.overlap)
                    }
                };
                wall.n_contacts += 1;
            }
        }
        for a in &self.attached_slots {
            let o = &self.out[a.slot as usize];
            if !o.touching() {
                continue;
            }
            let wall = &mut self.walls[a.wall as usize];
            if let WallShape::Plane { normal, .. } = wall.shape {
                // The force on the grain: the wall pushes the grains along
                // its normal (towards them).
                let on_grain = if a.grain_first { o.force } else { -o.force };
                wall.normal_force += on_grain.dot(normal);
                let s = a.slot as usize;
                wall.contact_stiffness += match self.pair_law.get(s) {
                    None | Some(Law::Linear) => self.pair_consts[s].kn,
                    Some(&law) => {
                        let [i, j] = self.pairs[s];
                        let p = &self.particles;
                        let (i, j) = (i as usize, j as usize);
                        let overlap = p.radius[i] + p.radius[j] - (p.pos[j] - p.pos[i]).length();
                        law.tangent_kn(&self.pair_consts[s], overlap)
                    }
                };
            }
        }
    }

    /// Whether some pair of materials or some wall's contact has `pred`.
    fn any_props(&self, pred: impl Fn(&ContactProps) -> bool) -> bool {
        self.materials.any(&pred) || self.walls.iter().any(|w| w.props.iter().any(&pred))
    }

    /// `f(props, r1, r2)` for each listed pair, in pair order.
    fn per_pair<T>(&self, f: impl Fn(&ContactProps, f64, f64) -> T) -> Vec<T> {
        let p = &self.particles;
        self.pairs
            .iter()
            .map(|&[i, j]| {
                let (i, j) = (i as usize, j as usize);
                f(
                    self.materials.get(p.material[i], p.material[j]),
                    p.radius[i],
                    p.radius[j],
                )
            })
            .collect()
    }

    /// `f(props, r)` for each (particle, wall) pair of `wall_pairs`.
    fn per_wall_pair<T>(
        &self,
        wall_pairs: &[[u32; 2]],
        f: impl Fn(&ContactProps, f64) -> T,
    ) -> Vec<T> {
        let p = &self.particles;
        wall_pairs
            .iter()
            .map(|&[i, w]| {
                let i = i as usize;
                f(
                    &self.walls[w as usize].props[p.material[i] as usize],
                    p.radius[i],
                )
            })
            .collect()
    }

    /// The pair slots between a grain and a body attached to a wall
    /// ([`World::attach_to_wall`]), in slot order.
    fn list_attached_slots(&self) -> Vec<AttachedSlot> {
        if self.attached_wall.is_empty() {
            return Vec::new();
        }
        let attached = |k: u32| {
            self.attached_wall
                .get(k as usize)
                .copied()
                .unwrap_or(NOT_ATTACHED)
        };
        let grain = |k: u32| self.particles.family[k as usize] == Family::Grain;
        let mut slots = Vec::new();
        for (s, &[i, j]) in self.pairs.iter().enumerate() {
            let (ai, aj) = (attached(i), attached(j));
            let (wall, grain_first) = if aj != NOT_ATTACHED && grain(i) {
                (aj, true)
            } else if ai != NOT_ATTACHED && grain(j) {
                (ai, false)
            } else {
                continue;
            };
            slots.push(AttachedSlot {
                slot: s as u32,
                wall,
                grain_first,
            });
        }
        slots
    }

    fn stage_bonds(&mut self, dt: f64) {
        if self.bonds.is_empty() {
            return;
        }
        let p = &self.particles;
        let base = self.pairs.len() + self.wall_pairs.len();
        let out = &mut self.out[base..];
        let b = &mut self.bonds;
        let kinds: &[BondKind] = &b.kinds;
        let any_failed = AtomicBool::new(false);
        let bonds = BondStage {
            p,
            kinds,
            dt,
            any_failed: &any_failed,
        };
        let isa = self.isa;
        let run = |(((((pairs, kind), r0), hist), broken), (out, fail)): BondBlock<'_>| {
            isa.run(BondRun {
                stage: &bonds,
                pairs,
                kind,
                r0,
                hist,
                broken,
                out,
                fail,
            })
        };
        if serial(b.pairs.len()) {
            run((
                (
                    (((&b.pairs, &b.kind), &b.ref_overlap), &mut b.hist),
                    &mut b.broken,
                ),
                (out, &mut self.bond_failure),
            ));
        } else {
            b.pairs
                .par_chunks(MIN_LEN)
                .zip(b.kind.par_chunks(MIN_LEN))
                .zip(b.ref_overlap.par_chunks(MIN_LEN))
                .zip(b.hist.par_chunks_mut(MIN_LEN))
                .zip(b.broken.par_chunks_mut(MIN_LEN))
                .zip(
                    out.par_chunks_mut(MIN_LEN)
                        .zip(self.bond_failure.par_chunks_mut(MIN_LEN)),
                )
                .for_each(run);
        }
        if !any_failed.into_inner() {
            return;
        }
        for (k, f) in self.bond_failure.iter_mut().enumerate() {
            if *f != 0 {
                let [i, j] = self.bonds.pairs[k];
                let mode = if *f == 1 {
                    BondFailure::Tension
                } else {
                    BondFailure::Shear
                };
                self.events.push(Event::BondBroken {
                    step: self.step,
                    bond: k,
                    ids: [self.particles.id[i as usize], self.particles.id[j as usize]],
                    mode,
                });
                *f = 0;
            }
        }
    }

    /// Rolling resistance of the touching pair and wall-pair contacts
    /// (PFC `rrlinear`): the stored moment on body 1 is carried into the
    /// current contact plane, incremented by k_r times the bend of the
    /// relative rotation this step, (ω2 − ω1) dt less its twist about the
    /// normal, and limited to μ_r·R̄·Fn, Fn = kn·δ the elastic normal
    /// force (elastic–perfectly plastic). A contact that opens forgets it.
    /// Runs only when rolling resistance is listed.
    fn stage_rolling(&mut self, dt: f64) {
        if self.roll_out.is_empty() {
            return;
        }
        let p = &self.particles;
        let np = self.pairs.len();
        let (pair_ro, wall_ro) = self.roll_out.split_at_mut(np);
        let out = &self.out;
        let wall_law = &self.wall_law;
        let kernel = RollingPairs {
            out,
            pair_law: &self.pair_law,
            p,
            dt,
        };
        let isa = self.isa;
        if serial(np) {
            isa.run(RollingRun {
                kernel: &kernel,
                start: 0,
                pairs: &self.pairs,
                consts: &self.pair_consts,
                roll_consts: &self.pair_roll_consts,
                hist: &mut self.pair_roll,
                out: pair_ro,
            });
        } else {
            self.pairs
                .par_chunks(MIN_LEN)
                .zip(self.pair_consts.par_chunks(MIN_LEN))
                .zip(self.pair_roll_consts.par_chunks(MIN_LEN))
                .zip(self.pair_roll.par_chunks_mut(MIN_LEN))
                .zip(pair_ro.par_chunks_mut(MIN_LEN))
                .enumerate()
                .for_each(|(k, ((((pairs, consts), roll_consts), hist), out))| {
                    isa.run(RollingRun {
                        kernel: &kernel,
                        start: k * MIN_LEN,
                        pairs,
                        consts,
                        roll_consts,
                        hist,
                        out,
                    })
                });
        }
        let walls = &mut self.walls;
        for (s, ((((&[i, w], c), rc), h), m_out)) in self
            .wall_pairs
            .iter()
            .zip(self.wall_consts.iter())
            .zip(self.wall_roll_consts.iter())
            .zip(self.wall_roll.iter_mut())
            .zip(wall_ro.iter_mut())
            .enumerate()
        {
            let o = &out[np + s];
            if !o.touching() || rc.kr == 0.0 {
                *h = ShearHistory::default();
                *m_out = DVec3::ZERO;
                continue;
            }
            let i = i as usize;
            let wall = &mut walls[w as usize];
            let g = wall_geometry(wall, p.pos[i], p.radius[i]);
            let wi = p.omega[i];
            let bend = -(wi - o.normal * wi.dot(o.normal));
            let twist = 0.5 * wi.dot(o.normal) * dt;
            let law = wall_law.get(s).copied().unwrap_or_default();
            let kr = rc.kr * law.stiffness_scale(g.overlap);
            let fn_elastic = law.elastic_normal(c, g.overlap);
            let m = evolve_rolling(h, rc, o.normal, bend, twist, kr * dt, fn_elastic);
            *m_out = m;
            wall.moment -= m;
        }
    }

    fn stage_membrane_pressure(&mut self) {
        if let Some(load) = &mut self.pressure {
            load.apply_in(self.isa, &self.particles.pos, &mut self.particles.ext_force);
        }
    }

    /// Sum and integrate: each particle's slots are summed into its `force`
    /// and `torque` in slot order, then it is integrated: PFC local
    /// damping, leapfrog update of velocity and position, fixed degrees of
    /// freedom kept. On one thread (or too few bodies to split) the slots
    /// are scattered, then the bodies integrated; on more, the bodies are cut
    /// into ranges ([`ScatterRange`]) and one task per range scatters its
    /// slots and integrates its bodies: the same sums, bit for bit, with
    /// each slot read once (twice across a range boundary) and one
    /// fork-join for the stage.
    fn stage_gather_integrate(&mut self, dt: f64) -> Result<(), StepError> {
        let n = self.particles.len();
        let ranges = if serial(n) {
            1
        } else {
            rayon::current_num_threads() * SCATTER_RANGES_PER_THREAD
        };
        if ranges == 1 {
            self.scatter_slots();
        } else if self.scatter_plan.len() != ranges {
            self.scatter_plan = self.plan_scatter(ranges);
        }
        let p = &mut self.particles;
        // The bodies' arrays cut to one length: one bounds check of a body
        // index serves them all.
        let n = p.pos.len();
        let integrator = Integrator {
            mass: &p.mass[..n],
            inv_mass: &p.inv_mass[..n],
            inv_inertia: &p.inv_inertia[..n],
            fixed: &p.fixed[..n],
            group: &p.group[..n],
            ext_force: &p.ext_force[..n],
            damping: &self.settings.local_damping,
            frame: self.settings.damping_frame,
            gravity: self.settings.gravity,
            build: &self.pos_at_build,
            dt,
        };
        let isa = self.isa;
        let (max_d2, bad) = if ranges == 1 {
            isa.run(Integrate {
                integrator: &integrator,
                start: 0,
                pos: &mut p.pos,
                vel: &mut p.vel,
                omega: &mut p.omega,
                rotation: &mut p.rotation,
                force: &mut p.force,
                torque: &mut p.torque,
            })
        } else {
            let plan = &self.scatter_plan;
            let source = SlotSource {
                pairs: &self.pairs,
                wall_pairs: &self.wall_pairs,
                bond_pairs: &self.bonds.pairs,
                out: &self.out,
                roll: &self.roll_out,
                apart: &self.pair_apart,
            };
            let mut bounds: Vec<usize> = plan.iter().map(|r| r.bodies.start).collect();
            bounds.push(n);
            let b = &bounds;
            let (pos, vel) = (
                split_at_bounds(&mut p.pos, b),
                split_at_bounds(&mut p.vel, b),
            );
            let omega = split_at_bounds(&mut p.omega, b);
            let rot = split_at_bounds(&mut p.rotation, b);
            let force = split_at_bounds(&mut p.force, b);
            let torque = split_at_bounds(&mut p.torque, b);
            plan.par_iter()
                .zip(pos)
                .zip(vel)
                .zip(omega)
                .zip(rot)
                .zip(force.into_par_iter().zip(torque))
                .map(
                    |(((((range, pos), vel), omega), rotation), (force, torque))| {
                        isa.run(ScatterIntegrate {
                            range,
                            source: &source,
                            bodies: Integrate {
                                integrator: &integrator,
                                start: range.bodies.start,
                                pos,
                                vel,
                                omega,
                                rotation,
                                force,
                                torque,
                            },
                        })
                    },
                )
                .reduce(|| (0.0, usize::MAX), merge_integrated)
        };
        self.max_disp = max_d2.sqrt();
        if bad != usize::MAX {
            let p = &self.particles;
            return Err(StepError::NonFinite {
                id: p.id[bad],
                step: self.step,
                pos: p.pos[bad].to_array(),
                vel: p.vel[bad].to_array(),
            });
        }
        Ok(())
    }

    /// The bodies cut into `ranges` contiguous ranges of about equal work
    /// (a body's slot ends, plus one for its integration), each with its
    /// slots listed in slot order ([`ScatterRange`]).
    fn plan_scatter(&self, ranges: usize) -> Vec<ScatterRange> {
        let n = self.particles.len();
        let (pairs, wall_pairs, bond_pairs) = (&self.pairs, &self.wall_pairs, &self.bonds.pairs);
        assert!(
            u32::try_from(self.out.len()).is_ok(),
            "{} slots: more than a scatter run can index",
            self.out.len()
        );
        let mut work = vec![1u64; n];
        for &[i, j] in pairs.iter().chain(bond_pairs) {
            work[i as usize] += 1;
            work[j as usize] += 1;
        }
        for &[i, _] in wall_pairs {
            work[i as usize] += 1;
        }
        let total = work.iter().sum::<u64>().max(1);
        // A body's range: the work before it, in `ranges`ths of the total
        // (non-decreasing, so each range is contiguous).
        let mut before = 0;
        let range_of: Vec<u32> = work
            .iter()
            .map(|&w| {
                let r = (before * ranges as u64 / total) as u32;
                before += w;
                r
            })
            .collect();
        let start = |r: usize| range_of.partition_point(|&k| (k as usize) < r);
        let mut plan: Vec<ScatterRange> = (0..ranges)
            .map(|r| ScatterRange {
                bodies: start(r)..start(r + 1),
                ..Default::default()
            })
            .collect();
        fn list_two(
            plan: &mut [ScatterRange],
            range_of: &[u32],
            pairs: &[[u32; 2]],
            list: fn(&mut ScatterRange) -> &mut Vec<SlotRun>,
        ) {
            for (k, &[i, j]) in pairs.iter().enumerate() {
                let k = k as u32;
                let (ri, rj) = (range_of[i as usize] as usize, range_of[j as usize] as usize);
                if ri == rj {
                    push_slot(list(&mut plan[ri]), k, BOTH_ENDS);
                } else {
                    push_slot(list(&mut plan[ri]), k, END_1);
                    push_slot(list(&mut plan[rj]), k, END_2);
                }
            }
        }
        list_two(&mut plan, &range_of, pairs, |r| &mut r.pairs);
        list_two(&mut plan, &range_of, bond_pairs, |r| &mut r.bonds);
        for (k, &[i, _]) in wall_pairs.iter().enumerate() {
            push_slot(
                &mut plan[range_of[i as usize] as usize].walls,
                k as u32,
                END_1,
            );
        }
        plan
    }

    /// The one-thread scatter: every slot's force and moments added onto its
    /// bodies' `force` and `torque`, in slot order (pairs, wall pairs,
    /// bonds), then the rolling moments in slot order; a wall or bond slot
    /// that does not touch is skipped, a grain pair's is added as the zeros
    /// it holds ([`add_grain_pair`]). [`scatter_range`] makes the
    /// same sums on more threads, one range of bodies per task.
    fn scatter_slots(&mut self) {
        let p = &mut self.particles;
        let n = p.force.len();
        self.isa.run(ScatterAll {
            source: SlotSource {
                pairs: &self.pairs,
                wall_pairs: &self.wall_pairs,
                bond_pairs: &self.bonds.pairs,
                out: &self.out,
                roll: &self.roll_out,
                apart: &self.pair_apart,
            },
            force: &mut p.force[..n],
            torque: &mut p.torque[..n],
        });
    }

    /// Critical time step (SPEC §2): min over bodies of sqrt(m / k_total),
    /// k_total = Σ max(kn, ks) over the body's listed neighbours, wall
    /// candidates and bonds — every potential contact, so the estimate stays
    /// safe while contacts form. A law whose stiffness grows with the
    /// overlap (Hertz–Mindlin) counts its tangent stiffness at the current
    /// overlap: the estimate holds for the state it is taken in. Fully
    /// fixed bodies and bodies with no neighbour are skipped; `None` if no
    /// body has any.
    pub fn critical_time_step(&mut self) -> Option<f64> {
        if self.needs_rebuild || self.pos_at_build.len() != self.particles.len() {
            self.rebuild();
        }
        let p = &self.particles;
        // A pair's stiffness: the linear model's constants; another law's
        // tangent stiffness at the current overlap (none while apart).
        let pair_overlap = |k: usize| {
            let [i, j] = self.pairs[k];
            let (i, j) = (i as usize, j as usize);
            p.radius[i] + p.radius[j] - (p.pos[j] - p.pos[i]).length()
        };
        let wall_overlap = |k: usize| {
            let [i, w] = self.wall_pairs[k];
            wall_geometry(
                &self.walls[w as usize],
                p.pos[i as usize],
                p.radius[i as usize],
            )
            .overlap
        };
        let pair_scale = |k: usize| match self.pair_law.get(k) {
            None | Some(Law::Linear) => 1.0,
            Some(&law) => law.stiffness_scale(pair_overlap(k)),
        };
        let wall_scale = |k: usize| match self.wall_law.get(k) {
            None | Some(Law::Linear) => 1.0,
            Some(&law) => law.stiffness_scale(wall_overlap(k)),
        };
        let mut kt = vec![0.0; p.len()];
        for (k, &[i, j]) in self.pairs.iter().enumerate() {
            let c = &self.pair_consts[k];
            let s = pair_scale(k);
            kt[i as usize] += c.kn.max(c.ks) * s;
            kt[j as usize] += c.kn.max(c.ks) * s;
        }
        for (k, &[i, _]) in self.wall_pairs.iter().enumerate() {
            let c = &self.wall_consts[k];
            kt[i as usize] += c.kn.max(c.ks) * wall_scale(k);
        }
        for (k, &[i, j]) in self.bonds.pairs.iter().enumerate() {
            let c = &self.bonds.kind_of(k).params;
            kt[i as usize] += c.kn.max(c.ks);
            kt[j as usize] += c.kn.max(c.ks);
        }
        let mut dt = f64::INFINITY;
        for b in 0..p.len() {
            if p.fixed[b] & dof::TRANSLATION != dof::TRANSLATION && kt[b] > 0.0 {
                dt = dt.min((p.mass[b] / kt[b]).sqrt());
            }
        }
        // With rolling resistance, the rotations too: I / Σ (ks r² + k_r).
        if !self.roll_out.is_empty() {
            let mut kr = vec![0.0; p.len()];
            for (k, &[i, j]) in self.pairs.iter().enumerate() {
                let (c, r) = (&self.pair_consts[k], &self.pair_roll_consts[k]);
                let s = pair_scale(k);
                for b in [i as usize, j as usize] {
                    kr[b] += (c.ks * p.radius[b] * p.radius[b] + r.kr) * s;
                }
            }
            for (k, &[i, _]) in self.wall_pairs.iter().enumerate() {
                let (c, r) = (&self.wall_consts[k], &self.wall_roll_consts[k]);
                let b = i as usize;
                kr[b] += (c.ks * p.radius[b] * p.radius[b] + r.kr) * wall_scale(k);
            }
            for b in 0..p.len() {
                if p.inv_inertia[b] > 0.0 && kr[b] > 0.0 {
                    dt = dt.min((1.0 / (p.inv_inertia[b] * kr[b])).sqrt());
                }
            }
        }
        dt.is_finite().then_some(dt)
    }

    /// Iterates over the touching interactions: (body 1, body 2 or None for
    /// a wall, wall index for a wall, slot). Bonds are included (body 2 Some).
    pub fn touching(&self) -> impl Iterator<Item = Interaction<'_>> + '_ {
        let np = self.pairs.len();
        let nw = self.wall_pairs.len();
        let pairs = self
            .pairs
            .iter()
            .enumerate()
            .map(|(s, &[i, j])| (i, Other::Particle(j), &self.out[s]));
        let walls = self
            .wall_pairs
            .iter()
            .enumerate()
            .map(move |(s, &[i, w])| (i, Other::Wall(w), &self.out[np + s]));
        let bonds = self
            .bonds
            .pairs
            .iter()
            .enumerate()
            .map(move |(s, &[i, j])| (i, Other::Particle(j), &self.out[np + nw + s]));
        pairs
            .chain(walls)
            .chain(bonds)
            .filter(|(_, _, o)| o.touching())
            .map(|(i, other, slot)| Interaction {
                body: i,
                other,
                slot,
            })
    }

    /// Unbalanced-force ratio over grains: mean |net force| on the grains /
    /// mean |contact force| of the grain–grain and grain–wall contacts (the
    /// specimen's own force scale: the many light contacts with membrane
    /// balls would otherwise halve the denominator). Zero without contacts.
    pub fn unbalanced_ratio(&self) -> f64 {
        let p = &self.particles;
        let mut net = 0.0;
        let mut n = 0usize;
        for i in 0..p.len() {
            if p.family[i] == Family::Grain {
                net += (p.force[i] + p.ext_force[i] + self.settings.gravity * p.mass[i]).length();
                n += 1;
            }
        }
        let mut cf = 0.0;
        let mut nc = 0usize;
        for c in self.touching() {
            let g1 = p.family[c.body as usize] == Family::Grain;
            let g2 = match c.other {
                Other::Particle(j) => p.family[j as usize] == Family::Grain,
                Other::Wall(_) => true,
            };
            if g1 && g2 {
                cf += c.slot.force.length();
                nc += 1;
            }
        }
        if nc == 0 || n == 0 || cf == 0.0 {
            return 0.0;
        }
        (net / n as f64) / (cf / nc as f64)
    }
}

/// The other side of an interaction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Other {
    /// Another particle (storage index).
    Particle(u32),
    /// A wall (index into `World::walls`).
    Wall(u32),
}

/// One touching interaction, as exposed to measurements.
#[derive(Debug, Clone, Copy)]
pub struct Interaction<'a> {
    /// Body 1 (storage index); it receives `slot.force`.
    pub body: u32,
    /// Body 2.
    pub other: Other,
    /// Force, torques, contact point.
    pub slot: &'a SlotOut,
}

/// An intact bond between bodies `i` and `j`: the geometry of
/// [`contact_sphere_sphere`] and the force of [`bond_force`], with only what
/// a bond needs: one division for the normal, the lever lengths
/// l1 = r1 − δ/2 and l2 = r2 − δ/2 straight from the overlap δ (no contact
/// point), and the spin part of the relative velocity as one cross product,
/// −(l1 ω1 + l2 ω2) × n (equal to ω2 × arm2 − ω1 × arm1 with
/// arm1 = l1 n, arm2 = −l2 n); the stored shear force is carried into the
/// current plane by [`carry_shear`] (no previous normal).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn intact_bond(
    p: &Particles,
    i: usize,
    j: usize,
    normal: DVec3,
    dist: f64,
    params: &BondParams,
    ref_overlap: f64,
    dt: f64,
    h: &mut ShearHistory,
) -> Result<SlotOut, BondFailure> {
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let overlap = ri + rj - dist;
    let l1 = ri - 0.5 * overlap;
    let l2 = rj - 0.5 * overlap;
    let (wi, wj) = (p.omega[i], p.omega[j]);
    let rel_vel = (p.vel[j] - p.vel[i]) - (wi * l1 + wj * l2).cross(normal);
    h.shear = carry_shear(h.shear, normal, 0.5 * (wi + wj).dot(normal) * dt);
    let kin = ContactKinematics {
        normal,
        overlap,
        rel_vel,
    };
    let f = bond_force(params, &kin, ref_overlap, dt, h)?;
    Ok(SlotOut {
        force: f.force,
        normal,
        l1: l1.max(f64::MIN_POSITIVE),
        l2,
    })
}

/// The unit vector along `d` and the length of `d` (+z and 0 for `d` = 0),
/// with one division.
#[inline(always)]
fn unit_and_length(d: DVec3) -> (DVec3, f64) {
    let dist2 = d.length_squared();
    if dist2 > 0.0 {
        let dist = dist2.sqrt();
        (d * dist.recip(), dist)
    } else {
        (DVec3::Z, 0.0)
    }
}

/// One contact as a contact kernel sees it: ((pair, constants), history), slot.
type ContactItem<'a> = (
    ((&'a [u32; 2], &'a PairConstants), &'a mut DVec3),
    &'a mut SlotOut,
);

/// The bodies' state that a contact kernel reads, and the time step.
#[derive(Clone, Copy)]
struct Bodies<'a> {
    pos: &'a [DVec3],
    radius: &'a [f64],
    vel: &'a [DVec3],
    omega: &'a [DVec3],
    dt: f64,
}

impl Bodies<'_> {
    /// The arrays cut to the positions' length, so that one bounds check
    /// of a body index serves all four. The cut is made where a kernel
    /// indexes them: one made where the struct is built does not reach
    /// through its fields, and LLVM takes this one out of the kernel's loop
    /// (callgrind, bench 10k: the prefilter and the lanes had one check
    /// per array and index).
    #[inline(always)]
    fn cut(self) -> Self {
        let n = self.pos.len();
        Bodies {
            radius: &self.radius[..n],
            vel: &self.vel[..n],
            omega: &self.omega[..n],
            ..self
        }
    }
}

/// One kind of contact's force: `run(law, contact)` writes the contact's
/// slot and history. A trait, its implementations `#[inline(always)]`, so
/// that each loop of [`for_each_contact`] holds the kernel's body: LLVM
/// called a closure of this size once per contact instead (callgrind, bench
/// 10k: 4% more instructions and 27% more branches per step).
trait ContactKernel: Sync {
    /// Whether the kernel has a cheap test for contacts surely apart
    /// ([`ContactKernel::surely_apart`]): then [`ContactRun`] sorts them
    /// out first, clears them, and runs the kernel only on the others.
    const PREFILTER: bool = false;
    /// True when the contact surely does not touch (called only when
    /// `PREFILTER`).
    fn surely_apart(&self, _pair: [u32; 2]) -> bool {
        false
    }
    /// The word of a block's contacts surely apart, bit `k` for contact
    /// `k`, as [`ContactKernel::surely_apart`] gives them one by one
    /// (called only when `PREFILTER`). A kernel with lanes may take them
    /// four at a time where `S` has four lanes.
    #[inline(always)]
    fn apart_word<S: pulp::Simd>(&self, _: S, pairs: &[[u32; 2]; PREFILTER_BLOCK]) -> u64 {
        apart_one_by_one(self, pairs)
    }
    /// Writes the contact's slot and history. A kernel with `PREFILTER` is
    /// called only on contacts not surely apart.
    fn run(&self, law: Law, contact: ContactItem<'_>);
    /// Whether the kernel has a form in lanes for the linear law
    /// ([`ContactKernel::run_linear_lanes`]).
    const LANES: bool = false;
    /// [`ContactKernel::run`] under the linear law on the block's contacts
    /// `k`, one per lane of `S` (called only when `LANES`, on contacts not
    /// surely apart).
    fn run_linear_lanes<S: pulp::Simd>(&self, _: S, k: &[usize], b: &mut Block<'_>) {
        for &k in k {
            self.run(Law::Linear, b.item(k));
        }
    }
}

/// [`ContactKernel::apart_word`] one contact at a time.
#[inline(always)]
fn apart_one_by_one<K: ContactKernel + ?Sized>(
    kernel: &K,
    pairs: &[[u32; 2]; PREFILTER_BLOCK],
) -> u64 {
    let mut apart = 0u64;
    for (k, &pair) in pairs.iter().enumerate() {
        apart |= u64::from(kernel.surely_apart(pair)) << k;
    }
    apart
}

/// The sphere pairs' kernel: grain–grain and grain–membrane-ball pairs.
struct GrainPairs<'a>(Bodies<'a>);

impl ContactKernel for GrainPairs<'_> {
    const PREFILTER: bool = true;
    #[inline(always)]
    fn surely_apart(&self, [i, j]: [u32; 2]) -> bool {
        let b = self.0.cut();
        let (i, j) = (i as usize, j as usize);
        surely_apart(b.pos[i], b.radius[i], b.pos[j], b.radius[j])
    }
    #[inline(always)]
    fn run(&self, law: Law, (((&[i, j], c), s), o): ContactItem<'_>) {
        let Bodies {
            pos,
            radius,
            vel,
            omega,
            dt,
        } = self.0.cut();
        let (i, j) = (i as usize, j as usize);
        let g = contact_sphere_sphere(pos[i], radius[i], pos[j], radius[j]);
        if g.overlap <= 0.0 {
            clear(s, o);
            return;
        }
        let (wi, wj) = (omega[i], omega[j]);
        let rel_vel = (vel[j] + wj.cross(g.arm2)) - (vel[i] + wi.cross(g.arm1));
        let twist = 0.5 * (wi + wj).dot(g.normal) * dt;
        with_history(s, o, |h| touching_slot(law, c, &g, rel_vel, twist, dt, h));
    }

    #[inline(always)]
    fn apart_word<S: pulp::Simd>(&self, simd: S, pairs: &[[u32; 2]; PREFILTER_BLOCK]) -> u64 {
        use crate::lanes::{gather, surely_apart, MAX_LANES, V};
        if S::F64_LANES != MAX_LANES {
            return apart_one_by_one(self, pairs);
        }
        let Bodies { pos, radius, .. } = self.0.cut();
        let n = pos.len();
        let mut apart = 0u64;
        for (g, four) in pairs.chunks_exact(MAX_LANES).enumerate() {
            // The bodies bounded once each, as in `run_linear_lanes`.
            let ii: [usize; MAX_LANES] = std::array::from_fn(|l| four[l][0] as usize);
            let jj: [usize; MAX_LANES] = std::array::from_fn(|l| four[l][1] as usize);
            assert!(
                ii.iter().chain(&jj).all(|&b| b < n),
                "a pair of bodies beyond {n}"
            );
            let bits = surely_apart(
                simd,
                V::gather(|l| pos[ii[l]]),
                gather::<S>(|l| radius[ii[l]]),
                V::gather(|l| pos[jj[l]]),
                gather::<S>(|l| radius[jj[l]]),
            );
            apart |= bits << (g * MAX_LANES);
        }
        apart
    }

    const LANES: bool = true;
    #[inline(always)]
    fn run_linear_lanes<S: pulp::Simd>(&self, simd: S, k: &[usize], b: &mut Block<'_>) {
        use crate::lanes::{gather, lanes, linear_grain_pairs, Ends, Input, V};
        let Bodies {
            pos,
            radius,
            vel,
            omega,
            dt,
        } = self.0.cut();
        // The lanes' indices bounded once each, up front: the block's by a
        // mask, the bodies' by one test against the body arrays' length.
        // The gathers below then need no bounds check of their own (there
        // was one per lane and array: callgrind counted ten per contact).
        const LANES: usize = crate::lanes::MAX_LANES;
        let n = pos.len();
        let k: &[usize; LANES] = k.try_into().expect("as many contacts as lanes");
        let kk: [usize; LANES] = k.map(|k| k % PREFILTER_BLOCK);
        let ii: [usize; LANES] = std::array::from_fn(|l| b.pairs[kk[l]][0] as usize);
        let jj: [usize; LANES] = std::array::from_fn(|l| b.pairs[kk[l]][1] as usize);
        for l in 0..LANES {
            assert!(ii[l] < n && jj[l] < n, "a pair of bodies beyond {n}");
        }
        let (i, j) = (|l: usize| ii[l], |l: usize| jj[l]);
        let c = |l: usize| &b.consts[kk[l]];
        let o = linear_grain_pairs(
            simd,
            &Input::<S> {
                x1: V::gather(|l| pos[i(l)]),
                x2: V::gather(|l| pos[j(l)]),
                ends: Ends::gather((radius, vel, omega), i, j),
                kn: gather::<S>(|l| c(l).kn),
                ks: gather::<S>(|l| c(l).ks),
                friction: gather::<S>(|l| c(l).friction),
                cn: gather::<S>(|l| c(l).cn),
                cs: gather::<S>(|l| c(l).cs),
                shear: V::gather(|l| b.shear[kk[l]]),
                last_normal: V::gather(|l| b.out[kk[l]].normal),
                dt,
            },
        );
        let (overlap, l1, l2) = (lanes::<S>(&o.overlap), lanes::<S>(&o.l1), lanes::<S>(&o.l2));
        for (l, &k) in kk.iter().enumerate() {
            // As the one-contact kernel: `overlap <= 0` clears (a NaN
            // overlap does not).
            if overlap[l] <= 0.0 {
                clear(&mut b.shear[k], &mut b.out[k]);
                continue;
            }
            b.shear[k] = o.shear.lane(l);
            b.out[k] = SlotOut {
                force: o.force.lane(l),
                normal: o.normal.lane(l),
                l1: l1[l],
                l2: l2[l],
            };
        }
    }
}

/// The wall pairs' kernel: a pair is (body, wall).
struct WallPairs<'a>(Bodies<'a>, &'a [Wall]);

impl ContactKernel for WallPairs<'_> {
    #[inline(always)]
    fn run(&self, law: Law, (((&[i, w], c), s), o): ContactItem<'_>) {
        let (b, dt) = (&self.0, self.0.dt);
        let i = i as usize;
        let wall = &self.1[w as usize];
        let g = wall_geometry(wall, b.pos[i], b.radius[i]);
        if g.overlap <= 0.0 {
            clear(s, o);
            return;
        }
        let wi = b.omega[i];
        let rel_vel = wall.surface_velocity(g.normal) - (b.vel[i] + wi.cross(g.arm1));
        let twist = 0.5 * wi.dot(g.normal) * dt;
        with_history(s, o, |h| touching_slot(law, c, &g, rel_vel, twist, dt, h));
    }
}

/// Clears a contact's shear and slot where the slot touches (writes only
/// when there is something to clear: a slot that does not touch has zero
/// shear, the slots being carried with the shear at each rebuild).
#[inline(always)]
fn clear(s: &mut DVec3, o: &mut SlotOut) {
    if o.touching() {
        *s = DVec3::ZERO;
        *o = SlotOut::default();
    }
}

/// Contacts a [`ContactRun`] sorts at a time into surely apart and the
/// others: the bits of a `u64`.
const PREFILTER_BLOCK: usize = 64;

/// The slot of a contact in touch (`g.overlap > 0`), `rel_vel` the
/// velocity of body 2 relative to body 1 at the contact point: the shear
/// history carried into the current contact plane, turned by `twist` (rad)
/// about its normal ([`ShearHistory::rotate_into`]), then the law's force.
/// Grain pairs, wall pairs and broken bonds alike.
#[inline(always)]
fn touching_slot(
    law: Law,
    c: &PairConstants,
    g: &ContactGeometry,
    rel_vel: DVec3,
    twist: f64,
    dt: f64,
    h: &mut ShearHistory,
) -> SlotOut {
    h.rotate_into(g.normal, twist);
    let kin = ContactKinematics {
        normal: g.normal,
        overlap: g.overlap,
        rel_vel,
    };
    slot(g, law.force(c, &kin, dt, h).force)
}

/// A grain or wall pair's slot and shear written by `slot` from the pair's
/// shear history: its stored shear `s` and its slot's normal (the last
/// step's; zero when it did not touch, as a history's normal before its
/// first step).
#[inline(always)]
fn with_history(s: &mut DVec3, o: &mut SlotOut, slot: impl FnOnce(&mut ShearHistory) -> SlotOut) {
    let mut h = ShearHistory {
        shear: *s,
        normal: o.normal,
    };
    *o = slot(&mut h);
    *s = h.shear;
}

/// A contact kernel's run down a list of contacts (or a part of one): the
/// contacts, their constants, histories and slots, and the law of each
/// (empty: all linear).
struct ContactRun<'a, 'k, K> {
    pairs: &'a [[u32; 2]],
    consts: &'a [PairConstants],
    shear: &'a mut [DVec3],
    out: &'a mut [SlotOut],
    laws: &'a [Law],
    /// A prefiltering kernel's words of pairs apart, one per block of
    /// [`PREFILTER_BLOCK`] pairs begun ([`World::pair_apart`]); empty for
    /// a kernel without a prefilter.
    apart: &'a mut [u64],
    kernel: &'k K,
}

impl<K: ContactKernel> pulp::WithSimd for ContactRun<'_, '_, K> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let Self {
            pairs,
            consts,
            shear,
            out,
            laws,
            apart,
            kernel,
        } = self;
        const B: usize = PREFILTER_BLOCK;
        // With a prefilter, whole blocks of `B` contacts go through
        // `prefiltered_block`; what is left (fewer than `B`), one by one.
        let done = if K::PREFILTER { pairs.len() / B * B } else { 0 };
        if K::PREFILTER {
            assert_eq!(apart.len(), pairs.len().div_ceil(B), "words of pairs apart");
            let blocks = pairs
                .chunks_exact(B)
                .zip(consts.chunks_exact(B))
                .zip(shear.chunks_exact_mut(B))
                .zip(out.chunks_exact_mut(B))
                .zip(apart.iter_mut());
            for (b, ((((pairs, consts), shear), out), apart)) in blocks.enumerate() {
                let block = Block {
                    pairs: pairs.try_into().unwrap(),
                    consts: consts.try_into().unwrap(),
                    shear: shear.try_into().unwrap(),
                    out: out.try_into().unwrap(),
                };
                *apart = if laws.is_empty() {
                    // Every contact linear: the law a constant, folded
                    // away, and the contacts four at a time.
                    prefiltered_block(kernel, block, *apart, simd, |_| Law::Linear, true)
                } else {
                    let laws: &[Law; B] = laws[b * B..(b + 1) * B].try_into().unwrap();
                    prefiltered_block(kernel, block, *apart, simd, |k| laws[k], false)
                };
            }
        }
        let contacts = pairs[done..]
            .iter()
            .zip(consts[done..].iter())
            .zip(shear[done..].iter_mut())
            .zip(out[done..].iter_mut());
        if laws.is_empty() {
            // Every contact linear: the law a constant, folded away.
            for item in contacts {
                one_contact(kernel, Law::Linear, item);
            }
        } else {
            for (item, &law) in contacts.zip(laws[done..].iter()) {
                one_contact(kernel, law, item);
            }
        }
    }
}

/// Runs the kernel on one contact, cleared instead where the kernel's
/// prefilter finds it surely apart. A function, `#[inline(always)]`: a
/// closure here stays out of line, compiled for the baseline.
#[inline(always)]
fn one_contact<K: ContactKernel>(kernel: &K, law: Law, (((&pair, c), s), o): ContactItem<'_>) {
    if K::PREFILTER && kernel.surely_apart(pair) {
        clear(s, o);
    } else {
        kernel.run(law, (((&pair, c), s), o));
    }
}

/// [`PREFILTER_BLOCK`] consecutive contacts of a [`ContactRun`]: arrays of
/// that length, so that an index below it needs no bounds check.
struct Block<'a> {
    pairs: &'a [[u32; 2]; PREFILTER_BLOCK],
    consts: &'a [PairConstants; PREFILTER_BLOCK],
    shear: &'a mut [DVec3; PREFILTER_BLOCK],
    out: &'a mut [SlotOut; PREFILTER_BLOCK],
}

impl Block<'_> {
    /// Contact `k` of the block, as a kernel takes it.
    #[inline(always)]
    fn item(&mut self, k: usize) -> ContactItem<'_> {
        (
            ((&self.pairs[k], &self.consts[k]), &mut self.shear[k]),
            &mut self.out[k],
        )
    }
}

/// Runs a prefiltering kernel over a block, contact `k`'s law `law(k)`
/// (`lanes`: every law linear, so the kernel's lanes may take them), and
/// returns the word of its contacts surely apart. First every contact's
/// `surely_apart` test is taken as one bit of a word, without a branch on
/// it: in the bench packing a quarter of the listed pairs are gaps, in no
/// order a branch predictor can learn, and the mispredicted branch cost
/// more than the test (cachegrind, bench 10k: 11 000 of the step's 15 000
/// mispredicts). Then the contacts apart whose slot may still touch (not
/// in `was_apart`, the word of the last step) are cleared, and the kernel
/// runs on the others, each loop over the word's set bits. A contact apart
/// now and at the last step has its slot and shear clear already: they
/// are not read. Each contact writes only its own slot and history, so
/// the order changes no result.
#[inline(always)]
fn prefiltered_block<K: ContactKernel, S: pulp::Simd>(
    kernel: &K,
    mut b: Block<'_>,
    was_apart: u64,
    simd: S,
    law: impl Fn(usize) -> Law,
    lanes: bool,
) -> u64 {
    let apart = kernel.apart_word(simd, b.pairs);
    let mut bits = apart & !was_apart;
    while bits != 0 {
        let k = bits.trailing_zeros() as usize % PREFILTER_BLOCK;
        bits &= bits - 1;
        clear(&mut b.shear[k], &mut b.out[k]);
    }
    let mut bits = !apart;
    if lanes && K::LANES && S::F64_LANES == crate::lanes::MAX_LANES {
        // The contacts not apart listed, then run four at a time; the
        // last few (fewer than four) one by one.
        let mut near = [0usize; PREFILTER_BLOCK];
        let mut n = 0;
        while bits != 0 {
            near[n % PREFILTER_BLOCK] = bits.trailing_zeros() as usize % PREFILTER_BLOCK;
            bits &= bits - 1;
            n += 1;
        }
        let fours = near[..n].chunks_exact(S::F64_LANES);
        let rest = fours.remainder();
        for four in fours {
            kernel.run_linear_lanes(simd, four, &mut b);
        }
        for &k in rest {
            kernel.run(law(k), b.item(k));
        }
        return apart;
    }
    while bits != 0 {
        let k = bits.trailing_zeros() as usize % PREFILTER_BLOCK;
        bits &= bits - 1;
        kernel.run(law(k), b.item(k));
    }
    apart
}

/// Runs the kernel over every contact of `run` compiled for `isa`:
/// serially for a short list or one thread, else in parallel by chunks of
/// [`MIN_LEN`] contacts. The result does not depend on the split: each
/// contact writes only its own history and slot.
fn for_each_contact<K: ContactKernel>(run: ContactRun<'_, '_, K>, isa: InstructionSet) {
    if serial(run.pairs.len()) {
        return isa.run(run);
    }
    let ContactRun {
        pairs,
        consts,
        shear,
        out,
        laws,
        apart,
        kernel,
    } = run;
    // A chunk's words of pairs apart: its blocks (MIN_LEN is a whole
    // number of them), the last chunk's begun block included; none for a
    // kernel without a prefilter.
    const WORDS: usize = MIN_LEN / PREFILTER_BLOCK;
    const _: () = assert!(MIN_LEN.is_multiple_of(PREFILTER_BLOCK));
    assert!(
        !K::PREFILTER || apart.len() == pairs.len().div_ceil(PREFILTER_BLOCK),
        "words of pairs apart"
    );
    let apart = if K::PREFILTER {
        rayon::iter::Either::Left(apart.par_chunks_mut(WORDS))
    } else {
        let n_chunks = pairs.len().div_ceil(MIN_LEN);
        rayon::iter::Either::Right(
            (0..n_chunks)
                .into_par_iter()
                .map(|_| <&mut [u64]>::default()),
        )
    };
    let chunks = pairs
        .par_chunks(MIN_LEN)
        .zip(consts.par_chunks(MIN_LEN))
        .zip(shear.par_chunks_mut(MIN_LEN))
        .zip(out.par_chunks_mut(MIN_LEN))
        .zip(apart);
    let chunk = |((((pairs, consts), shear), out), apart), laws| {
        isa.run(ContactRun {
            pairs,
            consts,
            shear,
            out,
            laws,
            apart,
            kernel,
        })
    };
    if laws.is_empty() {
        chunks.for_each(|c| chunk(c, &[]));
    } else {
        chunks
            .zip(laws.par_chunks(MIN_LEN))
            .for_each(|(c, laws)| chunk(c, laws));
    }
}

/// True when two spheres are apart by more than rounding can hide: their
/// squared distance exceeds the squared sum of radii by a relative 1e-10
/// (a few ulps would do). Then `contact_sphere_sphere` would give
/// `overlap <= 0` as well, so the test only skips its square root and
/// division for the listed pairs that are gaps, and changes no result. A
/// NaN distance is not "surely apart": it goes on to the full test.
#[inline(always)]
fn surely_apart(x1: DVec3, r1: f64, x2: DVec3, r2: f64) -> bool {
    let reach = r1 + r2;
    (x2 - x1).length_squared() > reach * reach * (1.0 + 1e-10)
}

#[inline(always)]
fn slot(g: &ContactGeometry, force: DVec3) -> SlotOut {
    // Lever lengths along the normal; l1 is kept strictly positive so that a
    // touching slot is never mistaken for an empty one.
    SlotOut {
        force,
        normal: g.normal,
        l1: g.arm1.dot(g.normal).max(f64::MIN_POSITIVE),
        l2: -g.arm2.dot(g.normal),
    }
}

/// PFC local non-viscous damping: each component reduced by α|F|sign(v).
#[inline(always)]
fn damp(f: DVec3, v: DVec3, alpha: f64) -> DVec3 {
    if alpha == 0.0 {
        return f;
    }
    DVec3::new(
        f.x - alpha * f.x.abs() * sign(v.x),
        f.y - alpha * f.y.abs() * sign(v.y),
        f.z - alpha * f.z.abs() * sign(v.z),
    )
}

#[inline(always)]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Contact geometry between a particle (body 1) and a wall (body 2).
#[inline(always)]
pub fn wall_geometry(wall: &Wall, x: DVec3, r: f64) -> ContactGeometry {
    match wall.shape {
        WallShape::Plane { point, normal } => contact_sphere_plane(x, r, point, normal),
        WallShape::Cylinder {
            centre,
            axis,
            radius,
        } => contact_sphere_cylinder_inside(x, r, centre, axis, radius),
    }
}

/// Per key of the new sorted key list, the value of the old sorted list
/// where the key survives, the default otherwise (a history, a slot).
fn carry_history<T: Copy + Default>(old: &[[u32; 2]], old_hist: &[T], new: &[[u32; 2]]) -> Vec<T> {
    let mut out = Vec::with_capacity(new.len());
    carry_into(old, old_hist, new, &mut out);
    out
}

/// [`carry_history`] appended to `out`.
fn carry_into<T: Copy + Default>(
    old: &[[u32; 2]],
    old_hist: &[T],
    new: &[[u32; 2]],
    out: &mut Vec<T>,
) {
    let mut k = 0;
    for key in new {
        while k < old.len() && old[k] < *key {
            k += 1;
        }
        out.push(if k < old.len() && old[k] == *key {
            old_hist[k]
        } else {
            T::default()
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `all_finite` answers as the nine `is_finite` tests do, for every
    /// kind of value (zeros of both signs, the extremes, subnormals,
    /// infinities, NaN) in every two of the nine places, the others finite:
    /// an infinity of each sign at once included, whose sum is NaN.
    #[test]
    fn all_finite_is_nine_is_finite_tests() {
        let finite = [
            0.0,
            -0.0,
            1.5,
            -2.0,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 8.0,
        ];
        let odd = [f64::INFINITY, f64::NEG_INFINITY, f64::NAN];
        let values: Vec<f64> = finite.iter().chain(&odd).copied().collect();
        let mut not_finite = 0;
        for (p, q) in (0..9).flat_map(|p| (0..9).map(move |q| (p, q))) {
            if p == q {
                continue;
            }
            for (&x, &y) in values
                .iter()
                .flat_map(|x| values.iter().map(move |y| (x, y)))
            {
                // The other places hold finite values that change with them.
                let mut c: [f64; 9] = std::array::from_fn(|m| finite[(p + q + m) % finite.len()]);
                (c[p], c[q]) = (x, y);
                let v = |o: usize| DVec3::new(c[o], c[o + 1], c[o + 2]);
                let (a, b, d) = (v(0), v(3), v(6));
                let expected = a.is_finite() && b.is_finite() && d.is_finite();
                assert_eq!(all_finite(a, b, d), expected, "{c:?}");
                not_finite += usize::from(!expected);
            }
        }
        // 72 ordered pairs of places, each with 11² − 8² value pairs that
        // hold a non-finite value.
        assert_eq!(not_finite, 72 * (11 * 11 - 8 * 8));
    }

    /// The scatter by ranges gives the one-thread scatter's sums bit for
    /// bit, whatever the cut: pair, wall-pair and bond slots and rolling
    /// moments, ranges with one body or none, slots across boundaries.
    /// `side`³ spheres of radius 1 mm on a jittered cubic lattice, close
    /// enough to touch, on a floor, under gravity, contacts of `props`,
    /// bonds along x rows and up the layers (slots across any cut): every
    /// kind of slot.
    fn bonded_lattice(props: ContactProps, side: usize) -> World {
        let r = 1e-3;
        let n = side * side * side;
        let layer = side * side;
        let mut p = Particles::default();
        for k in 0..n {
            let (i, j, l) = (k % side, (k / side) % side, k / layer);
            let jitter = 1e-5 * ((k * 7919) % 13) as f64;
            let x = DVec3::new(i as f64, j as f64, l as f64) * 1.95 * r + DVec3::splat(jitter);
            p.add(x + DVec3::splat(r), r, 2650.0, 0, Family::Grain);
        }
        let settings = Settings {
            skin: 2e-4,
            gravity: DVec3::new(0.0, 0.0, -9.81),
            ..Settings::default()
        };
        let mut w = World::new(p, MaterialTable::new(1, props), settings, 1e-6);
        w.walls
            .push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, vec![props]));
        let params = BondParams {
            kn: 1e5,
            ks: 5e4,
            tensile_strength: f64::INFINITY,
            shear_strength: f64::INFINITY,
        };
        let after_break = props.constants(r, r, 1e-5, 1e-5);
        // Along x rows, and up the layers (slots across the boundaries).
        let (side, layer) = (side as u32, layer as u32);
        for k in (0..n as u32).step_by(5) {
            if k % side != side - 1 {
                w.bonds.add(k, k + 1, params, 0.0, after_break);
            }
            if k + layer < n as u32 {
                w.bonds.add(k, k + layer, params, 0.0, after_break);
            }
        }
        w
    }

    /// A range's slots are kept as runs: a slot that follows the last run
    /// with the same ends lengthens it; a change of ends or a skipped slot
    /// starts a new one.
    #[test]
    fn consecutive_slots_with_the_same_ends_make_one_run() {
        let mut runs = Vec::new();
        for (k, ends) in [(0, BOTH_ENDS), (1, BOTH_ENDS), (2, END_1), (3, BOTH_ENDS)] {
            push_slot(&mut runs, k, ends);
        }
        for (k, ends) in [(4, BOTH_ENDS), (6, BOTH_ENDS), (7, END_2), (8, END_2)] {
            push_slot(&mut runs, k, ends);
        }
        let run = |start, end, ends| SlotRun { start, end, ends };
        assert_eq!(
            runs,
            [
                run(0, 2, BOTH_ENDS),
                run(2, 3, END_1),
                run(3, 5, BOTH_ENDS),
                run(6, 7, BOTH_ENDS),
                run(7, 9, END_2)
            ]
        );
    }

    #[test]
    fn scatter_by_ranges_matches_the_one_thread_scatter() {
        let props = ContactProps::linear(1e5, 1e5, 0.5)
            .with_damping(0.2, 0.2)
            .with_rolling(0.2);
        let mut w = bonded_lattice(props, 6);
        w.run(50).unwrap();
        w.scatter_slots();
        let (force, torque) = (w.particles.force.clone(), w.particles.torque.clone());
        let bits = |v: &[DVec3]| -> Vec<[u64; 3]> {
            v.iter().map(|x| x.to_array().map(f64::to_bits)).collect()
        };
        assert!(
            w.roll_out.iter().any(|m| *m != DVec3::ZERO),
            "rolling moments"
        );
        assert!(
            w.out[w.pairs.len()..].iter().any(|o| o.touching()),
            "wall or bond forces"
        );
        // Pairs marked apart, whose slots are not read: the sums are those
        // of every slot read.
        assert!(w.pair_apart.iter().any(|&a| a != 0), "pairs marked apart");
        let apart = std::mem::take(&mut w.pair_apart);
        w.scatter_slots();
        assert_eq!(
            bits(&w.particles.force),
            bits(&force),
            "forces, apart unknown"
        );
        assert_eq!(
            bits(&w.particles.torque),
            bits(&torque),
            "torques, apart unknown"
        );
        w.pair_apart = apart;
        for ranges in [1, 2, 3, 7, 300] {
            let plan = w.plan_scatter(ranges);
            let source = SlotSource {
                pairs: &w.pairs,
                wall_pairs: &w.wall_pairs,
                bond_pairs: &w.bonds.pairs,
                out: &w.out,
                roll: &w.roll_out,
                apart: &w.pair_apart,
            };
            let mut f = vec![DVec3::NAN; force.len()];
            let mut t = vec![DVec3::NAN; force.len()];
            for range in &plan {
                let b = range.bodies.clone();
                scatter_range(range, &source, &mut f[b.clone()], &mut t[b]);
            }
            assert_eq!(bits(&f), bits(&force), "forces, {ranges} ranges");
            assert_eq!(bits(&t), bits(&torque), "torques, {ranges} ranges");
        }
    }

    /// The grain-pair kernel run by prefiltered blocks (and, where the CPU
    /// has AVX2, the linear law's four-contact lanes) gives each contact
    /// the slot and history it gets run alone (a list of one, which takes
    /// the one-by-one path), bit for bit: contacts in touch, gaps, gaps
    /// whose slot still touches from the step before (to be cleared), and
    /// new contacts, sliding and sticking; the linear law alone and mixed
    /// with Hertz–Mindlin; full blocks and a remainder. Its words of pairs
    /// apart mark exactly the full blocks' pairs surely apart, and at a
    /// second step (the spheres moved: pairs part and meet) the words kept
    /// give what unknown words give.
    /// A contact that ends in the step of a neighbour rebuild loses its
    /// shear history like any other (its pair still listed, within the
    /// skin), so that when the two grains touch again their shear force
    /// starts from zero: with no tangential motion it is zero.
    #[test]
    fn a_contact_ended_at_a_rebuild_forgets_its_shear() {
        let r = 1e-3;
        let mut p = Particles::default();
        p.add(DVec3::ZERO, r, 2650.0, 0, Family::Grain);
        p.add(
            DVec3::new(2.0 * r - 1e-5, 0.0, 0.0),
            r,
            2650.0,
            0,
            Family::Grain,
        );
        let settings = Settings {
            skin: 2e-4,
            ..Settings::default()
        };
        let props = ContactProps::linear(1e5, 1e5, 0.5);
        let mut w = World::new(p, MaterialTable::new(1, props), settings, 1e-6);
        w.particles.vel[1] = DVec3::new(0.0, 0.1, 0.0);
        w.run(10).unwrap();
        assert!(w.pair_shear[0].length() > 1e-3, "{:?}", w.pair_shear[0]);
        // Apart by half the skin (still listed), and a rebuild in the step.
        let (x0, x1) = (
            w.particles.pos[0],
            w.particles.pos[0] + DVec3::X * (2.0 * r + 1e-4),
        );
        w.particles.pos[1] = x1;
        w.invalidate();
        w.step().unwrap();
        assert_eq!(w.n_pairs(), 1);
        assert!(!w.out[0].touching());
        assert_eq!(w.pair_shear[0], DVec3::ZERO);
        // Touching again, at rest: a normal force only.
        w.particles.pos[1] = x0 + DVec3::X * (2.0 * r - 1e-5);
        for b in 0..2 {
            w.particles.vel[b] = DVec3::ZERO;
            w.particles.omega[b] = DVec3::ZERO;
        }
        w.step().unwrap();
        let o = w.out[0];
        assert!(o.touching());
        let tangential = o.force - o.normal * o.force.dot(o.normal);
        assert_eq!(tangential, DVec3::ZERO, "{o:?}");
    }

    #[test]
    fn prefiltered_blocks_match_contacts_run_alone() {
        // A fixed xorshift sequence in [0, 1).
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut vec3 = |scale: f64| DVec3::new(next(), next(), next()) * scale;
        // Spheres of radius 1-1.5 mm in a 12 mm box.
        let n = 300;
        let radius: Vec<f64> = (0..n).map(|_| 1e-3 * (1.0 + 0.5 * vec3(1.0).x)).collect();
        let pos: Vec<DVec3> = (0..n).map(|_| vec3(12e-3)).collect();
        let vel: Vec<DVec3> = (0..n).map(|_| vec3(0.1) - DVec3::splat(0.05)).collect();
        let omega: Vec<DVec3> = (0..n).map(|_| vec3(20.0) - DVec3::splat(10.0)).collect();
        let bodies = Bodies {
            pos: &pos,
            radius: &radius,
            vel: &vel,
            omega: &omega,
            dt: 1e-6,
        };
        let props = ContactProps::linear(1e5, 5e4, 0.3).with_damping(0.1, 0.1);
        let mut pairs = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let reach = radius[i] + radius[j] + 3e-4;
                if (pos[j] - pos[i]).length_squared() < reach * reach {
                    pairs.push([i as u32, j as u32]);
                }
            }
        }
        let consts: Vec<PairConstants> = pairs
            .iter()
            .map(|&[i, j]| {
                let (i, j) = (i as usize, j as usize);
                props.constants(radius[i], radius[j], 1e-5, 2e-5)
            })
            .collect();
        // Every other pair carries a shear force and a touching slot (its
        // normal the last step's) from the step before.
        let hist0: Vec<DVec3> = (0..pairs.len())
            .map(|k| match k % 2 {
                0 => vec3(10.0) - DVec3::splat(5.0),
                _ => DVec3::ZERO,
            })
            .collect();
        let out0: Vec<SlotOut> = hist0
            .iter()
            .map(|&h| match h == DVec3::ZERO {
                true => SlotOut::default(),
                false => SlotOut {
                    force: h,
                    normal: vec3(1.0).normalize(),
                    l1: 1e-3,
                    l2: 1e-3,
                },
            })
            .collect();
        let mixed: Vec<Law> = (0..pairs.len())
            .map(|k| [Law::Linear, Law::HertzMindlin][k % 3 / 2])
            .collect();
        let kernel = GrainPairs(bodies);
        let bits = |h: &[DVec3], o: &[SlotOut]| -> Vec<[u64; 11]> {
            h.iter()
                .zip(o)
                .map(|(&h, o)| {
                    let v = [h, o.force, o.normal];
                    std::array::from_fn(|m| match m {
                        9 => o.l1.to_bits(),
                        10 => o.l2.to_bits(),
                        _ => v[m / 3][m % 3].to_bits(),
                    })
                })
                .collect()
        };
        let sets = [
            InstructionSet::Widest,
            InstructionSet::X86V3,
            InstructionSet::Baseline,
        ];
        for (laws, isa) in [&[][..], &mixed[..]]
            .into_iter()
            .flat_map(|l| sets.map(|i| (l, i)))
        {
            let (mut hist, mut out) = (hist0.clone(), out0.clone());
            let mut apart = vec![0u64; pairs.len().div_ceil(PREFILTER_BLOCK)];
            isa.run(ContactRun {
                pairs: &pairs,
                consts: &consts,
                shear: &mut hist,
                out: &mut out,
                laws,
                apart: &mut apart,
                kernel: &kernel,
            });
            let (mut hist1, mut out1) = (hist0.clone(), out0.clone());
            for k in 0..pairs.len() {
                InstructionSet::Baseline.run(ContactRun {
                    pairs: &pairs[k..=k],
                    consts: &consts[k..=k],
                    shear: &mut hist1[k..=k],
                    out: &mut out1[k..=k],
                    laws: laws.get(k..=k).unwrap_or(&[]),
                    apart: &mut [0],
                    kernel: &kernel,
                });
            }
            assert!(
                bits(&hist, &out) == bits(&hist1, &out1),
                "{} laws, {isa:?}",
                laws.len()
            );
            // The words mark the pairs of whole blocks surely apart, each
            // with its slot and shear clear.
            let full = pairs.len() / PREFILTER_BLOCK * PREFILTER_BLOCK;
            let marked =
                |a: &[u64], k: usize| a[k / PREFILTER_BLOCK] >> (k % PREFILTER_BLOCK) & 1 == 1;
            for k in 0..full {
                let [i, j] = pairs[k].map(|i| i as usize);
                let m = marked(&apart, k);
                assert_eq!(m, surely_apart(pos[i], radius[i], pos[j], radius[j]));
                assert!(!m || (!out[k].touching() && hist[k] == DVec3::ZERO));
            }
            assert_eq!(
                apart[full / PREFILTER_BLOCK],
                0,
                "the begun block is not marked"
            );
            // A second step, the spheres moved so that pairs part and
            // meet: with the first step's words (the slots of pairs apart
            // at both steps not read) as without them.
            let pos2: Vec<DVec3> = pos
                .iter()
                .enumerate()
                .map(|(k, &x)| x + DVec3::new(1.0, -0.5, 0.25) * (4e-4 * ((k % 5) as f64 - 2.0)))
                .collect();
            let kernel2 = GrainPairs(Bodies {
                pos: &pos2,
                ..bodies
            });
            let (mut hist2, mut out2) = (hist.clone(), out.clone());
            let mut unknown = vec![0u64; apart.len()];
            for (h, o, a) in [
                (&mut hist, &mut out, &mut apart),
                (&mut hist2, &mut out2, &mut unknown),
            ] {
                isa.run(ContactRun {
                    pairs: &pairs,
                    consts: &consts,
                    shear: h,
                    out: o,
                    laws,
                    apart: a,
                    kernel: &kernel2,
                });
            }
            assert!(bits(&hist, &out) == bits(&hist2, &out2), "{isa:?}");
            assert_eq!(apart, unknown);
            let parted = (0..full)
                .filter(|&k| marked(&apart, k) && out1[k].touching())
                .count();
            let met = (0..full)
                .filter(|&k| out[k].touching() && !out1[k].touching())
                .count();
            assert!(parted.min(met) > 10, "{parted} parted, {met} met");
            // The cases the test is for, each present.
            let was = |k: usize| out0[k].touching();
            let count = |f: &dyn Fn(usize) -> bool| (0..pairs.len()).filter(|&k| f(k)).count();
            let touching = count(&|k| out[k].touching());
            let cleared = count(&|k| was(k) && !out[k].touching());
            let new = count(&|k| !was(k) && out[k].touching());
            let gaps = count(&|k| !was(k) && !out[k].touching());
            // Sliding: the shear force at the Coulomb limit μ·kn·δ.
            let sliding = count(&|k| {
                let [i, j] = pairs[k].map(|i| i as usize);
                let overlap = radius[i] + radius[j] - (pos[j] - pos[i]).length();
                let limit = consts[k].friction * consts[k].kn * overlap;
                out[k].touching() && hist[k].length() >= limit * (1.0 - 1e-9)
            });
            assert!(
                sliding > 10 && touching - sliding > 10,
                "{sliding} of {touching} sliding"
            );
            assert!(
                pairs.len() % PREFILTER_BLOCK > 0 && pairs.len() > 4 * PREFILTER_BLOCK,
                "{} pairs: full blocks and a remainder",
                pairs.len()
            );
            assert!(
                touching.min(cleared).min(new).min(gaps) > 10,
                "{touching} touching, {cleared} cleared, {new} new, {gaps} gaps"
            );
        }
    }

    /// The step's loops compiled for the widest instruction set this CPU
    /// has (x86-64-v4 where it has AVX-512), for x86-64-v3 and for the
    /// baseline give the same state bit for bit, for the linear law with
    /// rolling resistance and for Hertz–Mindlin, with pair, wall and bond
    /// slots, bonds that hold and bonds that break, on one thread and on
    /// two (on a CPU without AVX-512, or without AVX2, some of the runs
    /// take the same set and the test says less).
    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let linear = ContactProps::linear(1e5, 1e5, 0.5)
            .with_damping(0.2, 0.2)
            .with_rolling(0.2);
        let hertz = ContactProps {
            stiffness: crate::material::Stiffness::HertzMindlin {
                shear_modulus: 1e8,
                poisson_ratio: 0.25,
            },
            ..linear
        };
        let strong = f64::INFINITY;
        for (props, strength) in [(linear, strong), (hertz, strong), (linear, 2.4)] {
            for threads in [1, 2] {
                let state = |isa: InstructionSet| {
                    // Long enough lists that two threads split them.
                    let mut w = bonded_lattice(props, 16);
                    for kind in &mut w.bonds.kinds {
                        kind.params.tensile_strength = strength;
                        kind.params.shear_strength = strength;
                    }
                    w.isa = isa;
                    w.set_threads(threads);
                    w.run(300).unwrap();
                    assert!(
                        w.pairs.len().min(w.bonds.pairs.len()) > SERIAL_BELOW,
                        "pairs and bonds split"
                    );
                    let p = &w.particles;
                    let bits = |v: &[DVec3]| -> Vec<[u64; 3]> {
                        v.iter().map(|x| x.to_array().map(f64::to_bits)).collect()
                    };
                    // (Bonds that break let the lattice open up.)
                    assert!(w.touching().count() > 1000, "contacts");
                    let broken = w.bonds.broken.iter().filter(|&&b| b).count();
                    assert!(
                        (broken > 0) == strength.is_finite() && broken < w.bonds.len() / 2,
                        "{broken} of {} bonds broken",
                        w.bonds.len()
                    );
                    [&p.pos, &p.vel, &p.omega, &p.force, &p.torque].map(|v| bits(v))
                };
                let baseline = state(InstructionSet::Baseline);
                for isa in [InstructionSet::Widest, InstructionSet::X86V3] {
                    assert!(
                        state(isa) == baseline,
                        "{isa:?}: {props:?}, bond strength {strength}, {threads} threads"
                    );
                }
            }
        }
    }
}
