//! Per-stage timers of a step (wall-clock seconds accumulated over steps).

use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The stages of [`crate::world::World::step`], in order, and the
/// membrane's volume, which a triaxial test computes between steps when it
/// needs it ([`MEMBRANE_VOLUME`]).
pub const STAGES: [&str; 7] = [
    "walls",
    "neighbours",
    "contact forces",
    "bonds",
    "membrane pressure",
    "gather and integrate",
    "membrane volume",
];

/// Index in [`STAGES`] of the membrane volume (SPEC §4.5), timed by
/// [`crate::triaxial::Triaxial::volume`].
pub const MEMBRANE_VOLUME: usize = 6;

/// Accumulated time per stage.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct StepTimers {
    /// Seconds spent in each stage of [`STAGES`].
    pub seconds: [f64; STAGES.len()],
    /// Number of steps timed.
    pub steps: u64,
    /// Number of neighbour-list rebuilds.
    pub rebuilds: u64,
}

impl StepTimers {
    /// Adds the time since `t` to stage `k` and restarts `t`.
    #[inline]
    pub fn lap(&mut self, k: usize, t: &mut Instant) {
        let now = Instant::now();
        self.seconds[k] += (now - *t).as_secs_f64();
        *t = now;
    }

    /// Total time (s).
    pub fn total(&self) -> f64 {
        self.seconds.iter().sum()
    }

    /// (stage, seconds, share of total) for reports.
    pub fn table(&self) -> Vec<(&'static str, f64, f64)> {
        let tot = self.total().max(1e-300);
        STAGES
            .iter()
            .zip(self.seconds.iter())
            .map(|(n, s)| (*n, *s, s / tot))
            .collect()
    }

    /// Adds another set of timers to this one.
    pub fn merge(&mut self, other: &StepTimers) {
        for k in 0..self.seconds.len() {
            self.seconds[k] += other.seconds[k];
        }
        self.steps += other.steps;
        self.rebuilds += other.rebuilds;
    }
}
