//! Context the front end adds to a run-time fault. The core's errors name
//! the step, the body and the physical cause; this adds the configuration
//! keys that change it ([`config_advice`]), and, since an energy explosion
//! names no body, the fastest body at the failure (where the blow-up most
//! likely started).

use triax_core::particles::Family;
use triax_core::triaxial::{Triaxial, TriaxialError};
use triax_core::world::StepError;

/// Which configuration keys change what caused `e`, as a sentence; `None`
/// where no key does.
pub fn config_advice(e: &TriaxialError) -> Option<&'static str> {
    Some(match e {
        TriaxialError::Step(StepError::NonFinite { .. })
        | TriaxialError::EnergyExplosion { .. } => {
            "lower run.time_step_safety (or give a smaller run.time_step_s)"
        }
        TriaxialError::GrainEscaped { .. } => {
            "lower run.time_step_safety or raise membrane.kn_n_per_m"
        }
        TriaxialError::MembraneTorn { .. } => {
            "raise membrane.bond_normal_strength_n / membrane.bond_shear_strength_n or lower \
             test.confining_pressure_kpa"
        }
        TriaxialError::MembraneOverstretched { .. } => {
            "raise membrane.thickness_mm or membrane.young_modulus_mpa, use larger grains \
             (specimen.gradation), or lower test.confining_pressure_kpa"
        }
        TriaxialError::TimeStep { .. } => {
            "lower run.time_step_s, or leave it out for the automatic step"
        }
        _ => return None,
    })
}

/// The error's text, with the keys that change its cause
/// ([`config_advice`]), and the fastest body when the kinetic energy
/// exploded.
pub fn describe(t: &Triaxial, e: &anyhow::Error) -> String {
    let advice = e
        .chain()
        .find_map(|c| c.downcast_ref::<TriaxialError>().and_then(config_advice));
    let text = match advice {
        Some(a) => format!("{e:#}; {a}"),
        None => format!("{e:#}"),
    };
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
