//! Ready-made scenes built on the engine: the peer benchmark box.

use crate::material::{ContactProps, MaterialTable};
use crate::particles::{Family, Particles};
use crate::walls::{Wall, WallDrive};
use crate::world::{Settings, World};
use glam::DVec3;

/// The benchmark scene of `shared/peers/`: spheres in a box of six planes,
/// kn = ks = 1e6 N/m, μ = 0.3 between spheres and 0 against walls, dashpots
/// at 0.2 of critical, no local damping, no gravity, ρ = 2650 kg/m³; the top
/// wall moves down at `top_speed` (m/s).
pub fn benchmark_box(
    spheres: &[(DVec3, f64)],
    lo: DVec3,
    hi: DVec3,
    dt: f64,
    top_speed: f64,
) -> World {
    let mut p = Particles::default();
    for &(x, r) in spheres {
        p.add(x, r, 2650.0, 0, Family::Grain);
    }
    let grain = ContactProps::linear(1e6, 1e6, 0.3).with_damping(0.2, 0.2);
    let wall = ContactProps::linear(1e6, 1e6, 0.0).with_damping(0.2, 0.2);
    let materials = MaterialTable::new(1, grain);
    let r_max = spheres.iter().map(|s| s.1).fold(0.0, f64::max);
    p.sort_spatially(2.0 * r_max);
    let r_mean = spheres.iter().map(|s| s.1).sum::<f64>() / spheres.len().max(1) as f64;
    // A skin of a tenth of the radius: the scene is slow (the top moves 0.1 µm
    // per step), so rebuilds stay rare and the pair list short.
    let settings = Settings {
        skin: 0.1 * r_mean,
        ..Settings::default()
    };
    let mut w = World::new(p, materials, settings, dt);
    let props = vec![wall];
    w.walls.push(Wall::plane("x-", lo, DVec3::X, props.clone()));
    w.walls
        .push(Wall::plane("x+", hi, -DVec3::X, props.clone()));
    w.walls.push(Wall::plane("y-", lo, DVec3::Y, props.clone()));
    w.walls
        .push(Wall::plane("y+", hi, -DVec3::Y, props.clone()));
    w.walls.push(Wall::plane("z-", lo, DVec3::Z, props.clone()));
    let mut top = Wall::plane("z+", hi, -DVec3::Z, props);
    top.drive = WallDrive::Velocity(DVec3::new(0.0, 0.0, -top_speed));
    w.walls.push(top);
    w
}

/// A packing read from a peers' file: spheres (centre, radius) and the box corners.
pub type BoxPacking = (Vec<(DVec3, f64)>, DVec3, DVec3);

/// Parses the peers' packing format: first line `# box x0 y0 z0 x1 y1 z1`,
/// then `x y z r` per line (metres). Returns (spheres, lo, hi).
pub fn parse_packing(text: &str) -> Result<BoxPacking, String> {
    let mut lines = text.lines();
    let head = lines.next().ok_or("empty packing file")?;
    let f: Vec<f64> = head
        .trim_start_matches('#')
        .split_whitespace()
        .skip(1)
        .map(|t| t.parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("line 1: bad box header `{head}`: {e}"))?;
    if !head.trim_start().starts_with("# box") || f.len() != 6 {
        return Err(format!(
            "line 1: expected `# box x0 y0 z0 x1 y1 z1`, found `{head}`"
        ));
    }
    if !(f.iter().all(|v| v.is_finite()) && f[3] > f[0] && f[4] > f[1] && f[5] > f[2]) {
        return Err(format!(
            "line 1: the box `{head}` must be finite with x1 > x0, y1 > y0, z1 > z0"
        ));
    }
    let mut spheres = Vec::new();
    for (k, l) in lines.enumerate() {
        if l.trim().is_empty() || l.starts_with('#') {
            continue;
        }
        let v: Vec<f64> = l
            .split_whitespace()
            .map(|t| t.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("line {}: {e}", k + 2))?;
        if v.len() != 4 || !v.iter().all(|x| x.is_finite()) || v[3] <= 0.0 {
            return Err(format!(
                "line {}: expected `x y z r`, finite, with r > 0, found `{l}`",
                k + 2
            ));
        }
        let inside = (0..3).all(|i| v[i] >= f[i] && v[i] <= f[i + 3]);
        if !inside {
            return Err(format!(
                "line {}: the sphere's centre `{l}` is outside the box `{head}`",
                k + 2
            ));
        }
        spheres.push((DVec3::new(v[0], v[1], v[2]), v[3]));
    }
    if spheres.is_empty() {
        return Err("no spheres: expected `x y z r` lines after the box".into());
    }
    Ok((
        spheres,
        DVec3::new(f[0], f[1], f[2]),
        DVec3::new(f[3], f[4], f[5]),
    ))
}
