//! A flat strip of the membrane lattice in uniaxial tension recovers the
//! rubber sheet it stands for: E·t and ν (SPEC §4.3).
//!
//! The strip is the hexagonal lattice of the membrane unrolled into the x–z
//! plane: rows of balls along x (the rings), `ROWS` + 1 rows √3 r_m apart
//! along z, each row `COLUMNS` balls 2 r_m apart, alternate rows shifted by
//! r_m, bonded to their six neighbours with the stiffness of
//! [`bond_stiffness`]. The bottom row is held and the top row pulled along z
//! (the axial direction of the membrane); both end rows are fixed along z
//! only and slide freely along x (one bottom ball is held along x against
//! rigid motion), and the lateral edges are free. The continuum answer is
//! then a homogeneous uniaxial stress, with no end effects to wait out:
//!
//! ```text
//! F = E t W ε,    ε_x = −ν ε
//! ```
//!
//! with ε the imposed end strain, F the total end force and W the width of
//! sheet the strip stands for. The load between two rows is carried by
//! their diagonal bonds, one per r_m of width in the unbounded lattice (on
//! the membrane cylinder, 2n of them around a ring of n balls 2 r_m apart);
//! two rows of `COLUMNS` balls share 2·`COLUMNS` − 1 of them, so
//! W = (2·`COLUMNS` − 1) r_m. (Taking W = 2 r_m·`COLUMNS`, the span of the
//! balls, would read E t low by 1/(2·`COLUMNS`), 2%, a property of the
//! strip's edges that the closed membrane does not have.) The strip is four times longer than wide, and the
//! lateral contraction is read in its middle rows on the interior columns,
//! far from the ends and the free edges where the lattice's own boundary
//! perturbation lives (a few spacings).
//!
//! Loading: quasi-static, the top row moved at constant speed with the
//! lattice started on the matching affine velocity field, then held while
//! local damping (α = 0.7) brings the strip to rest. Small strain, 1e-3.
//!
//! Rotations are free, as in the membrane. Under a homogeneous pure strain
//! a ball of the hexagonal lattice carries no net torque (the shear forces
//! of its bonds at 0°, 60°, 120° and their opposites cancel in moment, as
//! Σ sin 2θ = Σ cos 2θ = 0), so the interior balls do not turn, which is
//! the state the stiffness formulas assume; only the edge balls may.
//! The out-of-plane translation (y) is fixed: a flat lattice has no
//! stiffness across its plane, and the in-plane problem needs none.
//!
//! Both ends of the allowed ball sizes for a 35 mm specimen radius are
//! run, r_m = 1.0 mm and 0.35 mm (R/r_m = 35 and 100): Kn and Ks do not
//! depend on r_m, so the two strips must agree.

use triax_core::bonds::Bonds;
use triax_core::law::bond::BondParams;
use triax_core::material::{ContactProps, MaterialTable};
use triax_core::membrane::{bond_stiffness, rubber_ball_mass};
use triax_core::particles::{dof, Family, Particles};
use triax_core::world::{Settings, World};
use triax_core::DVec3;

const E: f64 = 1.4e6;
const T: f64 = 0.3e-3;
const RHO: f64 = 1000.0;
const COLUMNS: usize = 24;
const ROWS: usize = 56;
const STRAIN: f64 = 1e-3;

/// Storage index of ball j of row k.
fn index(k: usize, j: usize) -> usize {
    k * COLUMNS + j
}

fn build(r_m: f64, nu: f64) -> World {
    let mut p = Particles::default();
    let row_spacing = 3f64.sqrt() * r_m;
    for k in 0..=ROWS {
        for j in 0..COLUMNS {
            let x = (2 * j + k % 2) as f64 * r_m;
            let i = p.add(
                DVec3::new(x, 0.0, k as f64 * row_spacing),
                r_m,
                RHO,
                0,
                Family::Membrane,
            );
            p.set_mass(i, rubber_ball_mass(RHO, T, r_m));
            p.fixed[i] = dof::Y;
            if k == 0 || k == ROWS {
                p.fixed[i] |= dof::Z;
            }
        }
    }
    p.fixed[index(0, COLUMNS / 2)] |= dof::X;
    let s = bond_stiffness(E, T, nu).unwrap();
    let params = BondParams {
        kn: s.kn,
        ks: s.ks,
        tensile_strength: f64::INFINITY,
        shear_strength: f64::INFINITY,
    };
    let mut bonds = Bonds::default();
    let mut add = |a: usize, b: usize| {
        let overlap = 2.0 * r_m - p.pos[a].distance(p.pos[b]);
        bonds.add(a as u32, b as u32, params, overlap, Default::default());
    };
    for k in 0..=ROWS {
        for j in 0..COLUMNS {
            if j + 1 < COLUMNS {
                add(index(k, j), index(k, j + 1));
            }
            if k < ROWS {
                // Neighbours above, at x ± r_m: a shifted row sits r_m right.
                let (left, right) = if k % 2 == 1 {
                    (Some(j), Some(j + 1))
                } else {
                    (j.checked_sub(1), Some(j))
                };
                for a in [left, right].into_iter().flatten().filter(|&a| a < COLUMNS) {
                    add(index(k, j), index(k + 1, a));
                }
            }
        }
    }
    let settings = Settings {
        skin: 1e-2 * r_m,
        local_damping: vec![0.7],
        ..Settings::default()
    };
    let mut world = World::new(
        p,
        MaterialTable::new(1, ContactProps::linear(1.0, 1.0, 0.0)),
        settings,
        1.0,
    );
    world.bonds = bonds;
    world.set_threads(1);
    world.dt = 0.4 * world.critical_time_step().unwrap();
    world
}

/// Total z force (N) the machine applies on the pulled (top) row: minus
/// the bond forces on it.
fn end_force(w: &World) -> f64 {
    (index(ROWS, 0)..index(ROWS, COLUMNS))
        .map(|i| -w.particles.force[i].z)
        .sum()
}

/// Least-squares slope of `v` against `u`.
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mu, mv) = points
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let num: f64 = points.iter().map(|p| (p.0 - mu) * (p.1 - mv)).sum();
    let den: f64 = points.iter().map(|p| (p.0 - mu).powi(2)).sum();
    num / den
}

/// Pulls the strip to STRAIN and returns (E t recovered, ν recovered).
fn pull(r_m: f64, nu: f64) -> (f64, f64) {
    let mut world = build(r_m, nu);
    let w = &mut world;
    let x0 = w.particles.pos.clone();
    let length = ROWS as f64 * 3f64.sqrt() * r_m;
    let ramp_steps = 1500u64;
    let speed = STRAIN * length / (ramp_steps as f64 * w.dt);
    for (i, x) in x0.iter().enumerate() {
        w.particles.vel[i] = DVec3::new(0.0, 0.0, speed * x.z / length);
    }
    w.run(ramp_steps).unwrap();
    for i in 0..w.particles.len() {
        w.particles.vel[i] = DVec3::ZERO;
        w.particles.omega[i] = DVec3::ZERO;
    }
    // Exact end displacement.
    let top = w.particles.pos[index(ROWS, 0)].z;
    let strain = (top - x0[index(ROWS, 0)].z) / length;
    let mut last = f64::NAN;
    for _ in 0..60 {
        w.run(1000).unwrap();
        let f = end_force(w);
        if ((f - last) / f).abs() < 1e-6 {
            break;
        }
        last = f;
    }
    let force = end_force(w);
    let width = (2 * COLUMNS - 1) as f64 * r_m;
    let et = force / (width * strain);
    // Lateral and axial strains in the middle rows, interior columns.
    let mid = ROWS / 2;
    let mut lateral = Vec::new();
    let mut axial = Vec::new();
    for k in mid - 3..=mid + 3 {
        for j in 3..COLUMNS - 3 {
            let i = index(k, j);
            let u = w.particles.pos[i] - x0[i];
            lateral.push((x0[i].x, u.x));
            axial.push((x0[i].z, u.z));
        }
    }
    let eps_x = slope(&lateral);
    let eps_z = slope(&axial);
    assert!(
        (eps_z / strain - 1.0).abs() < 0.02,
        "homogeneous axial strain: {eps_z} vs {strain}"
    );
    (et, -eps_x / eps_z)
}

fn check(nu: f64) {
    for r_m in [1.0e-3, 0.35e-3] {
        let (et, nu_got) = pull(r_m, nu);
        eprintln!(
            "nu = {nu}, r_m = {} mm: E t = {et:.3} N/m (exact {:.3}, {:+.2}%), nu = {nu_got:.4}",
            r_m * 1e3,
            E * T,
            100.0 * (et / (E * T) - 1.0)
        );
        assert!(
            (et / (E * T) - 1.0).abs() < 0.05,
            "nu = {nu}, r_m = {r_m}: E t = {et} vs {}",
            E * T
        );
        assert!(
            (nu_got - nu).abs() < 0.03,
            "r_m = {r_m}: nu = {nu_got} vs {nu}"
        );
    }
}

#[test]
fn strip_recovers_the_sheet_for_nu_0() {
    check(0.0);
}

#[test]
fn strip_recovers_the_sheet_for_nu_0_2() {
    check(0.2);
}

#[test]
fn strip_recovers_the_sheet_for_nu_0_3() {
    check(0.3);
}
