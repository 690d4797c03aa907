//! Fault injection for the CLI's own tests. **Test-only**: these environment
//! variables exist so that `crates/triax/tests/` can provoke faults that a
//! healthy run never meets; they are not a user interface and may change.
//!
//! - `TRIAX_TEST_KICK_GRAIN=STEP[:SPEED]`: when the test reaches step STEP,
//!   the first grain (storage order) gets the velocity (SPEED, 0, 0) m/s
//!   (default 1e5): a numerical blow-up that the run's fault checks must
//!   catch, report and survive with its outputs intact.
//! - `TRIAX_TEST_CHECKPOINT_SLEEP_MS=MS`: every checkpoint write sleeps MS
//!   milliseconds between writing its temporary file and renaming it into
//!   place, so that a test can kill the process in the middle of a write.

use std::time::Duration;

use anyhow::Result;
use triax_core::particles::Family;
use triax_core::triaxial::Triaxial;
use triax_core::DVec3;

use crate::progress::Reporter;

const KICK: &str = "TRIAX_TEST_KICK_GRAIN";
const SLEEP: &str = "TRIAX_TEST_CHECKPOINT_SLEEP_MS";

fn kick() -> Option<(u64, f64)> {
    let v = std::env::var(KICK).ok()?;
    let mut parts = v.splitn(2, ':');
    let step = parts.next()?.trim().parse().ok()?;
    let speed = parts.next().map_or(Some(1e5), |s| s.trim().parse().ok())?;
    Some((step, speed))
}

/// Steps for the next `advance`: `chunk`, shortened to stop exactly at the
/// kick step.
pub fn chunk(step: u64, chunk: u64) -> u64 {
    match kick() {
        Some((at, _)) if step < at => chunk.min(at - step),
        _ => chunk,
    }
}

/// Applies the kick when the test stands at its step.
pub fn apply(t: &mut Triaxial, rep: &mut Reporter) -> Result<()> {
    let Some((at, speed)) = kick() else {
        return Ok(());
    };
    if t.world.step != at {
        return Ok(());
    }
    let p = &mut t.world.particles;
    if let Some(i) = (0..p.len()).find(|&i| p.family[i] == Family::Grain) {
        p.vel[i] = DVec3::new(speed, 0.0, 0.0);
        rep.info(&format!(
            "test hook {KICK}: grain id {} given {speed:e} m/s at step {at}",
            p.id[i]
        ))?;
    }
    Ok(())
}

/// The checkpoint write's pause, when asked for.
pub fn sleep_in_checkpoint_write() {
    if let Some(ms) = std::env::var(SLEEP)
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        std::thread::sleep(Duration::from_millis(ms));
    }
}
