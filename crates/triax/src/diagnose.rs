//! Context the CLI adds to a run-time fault: the core's errors name the step,
//! the cause and the knob; an energy explosion names no body, so the fastest
//! body at the failure is added (where the blow-up most likely started).

use triax_core::particles::Family;
use triax_core::triaxial::{Triaxial, TriaxialError};

/// The error's text, with the fastest body when the kinetic energy exploded.
pub fn describe(t: &Triaxial, e: &anyhow::Error) -> String {
    let text = format!("{e:#}");
    let exploded = e.chain().any(|c| {
        matches!(
            c.downcast_ref::<TriaxialError>(),
            Some(TriaxialError::EnergyExplosion { .. })
        )
    });
    if !exploded {
        return text;
    }
    let p = &t.world.particles;
    let fastest = (0..p.len())
        .filter(|&i| p.vel[i].is_finite())
        .max_by(|&a, &b| {
            p.vel[a]
                .length_squared()
                .total_cmp(&p.vel[b].length_squared())
        });
    match fastest {
        Some(i) => format!(
            "{text} (fastest body: {} id {}, {:.3e} m/s at {:?} m)",
            if p.family[i] == Family::Grain {
                "grain"
            } else {
                "membrane ball"
            },
            p.id[i],
            p.vel[i].length(),
            p.pos[i].to_array()
        ),
        None => text,
    }
}
