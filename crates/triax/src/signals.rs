//! Stop signals. SIGINT (Ctrl-C), SIGTERM (what `timeout`, `kill`, Slurm at a
//! time limit or a preemption, and systemd send) and SIGHUP (the terminal
//! closed) all stop a running test cleanly at the end of its current batch
//! of steps: it writes a checkpoint, marks its folder "interrupted" and the
//! process exits with 128 + the signal's number (130, 143, 129: the shell's
//! convention); `triax resume DIR` continues it. A second stop signal exits
//! at once (the last checkpoint written stays valid).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Once;

use signal_hook::consts::{SIGINT, SIGTERM};

/// The stop signals, with their names.
#[cfg(unix)]
const STOP_SIGNALS: [(i32, &str); 3] = [
    (SIGINT, "SIGINT"),
    (SIGTERM, "SIGTERM"),
    (signal_hook::consts::SIGHUP, "SIGHUP"),
];
#[cfg(not(unix))]
const STOP_SIGNALS: [(i32, &str); 2] = [(SIGINT, "SIGINT"), (SIGTERM, "SIGTERM")];

/// Exit status of a run stopped by SIGINT (128 + 2).
pub const EXIT_INTERRUPTED: u8 = 130;

static STOP: AtomicBool = AtomicBool::new(false);
static SIGNAL: AtomicUsize = AtomicUsize::new(0);

/// The run was stopped by a stop signal after a checkpoint at `step`.
#[derive(Debug)]
pub struct Interrupted {
    /// Step of the checkpoint.
    pub step: u64,
    /// The signal's number.
    pub signal: i32,
}

impl Interrupted {
    /// The run stopped now, by the signal that arrived.
    pub fn at(step: u64) -> Self {
        Self {
            step,
            signal: received().unwrap_or(SIGINT),
        }
    }

    /// The process's exit status: 128 + the signal's number.
    pub fn exit_code(&self) -> u8 {
        u8::try_from(128 + self.signal).unwrap_or(EXIT_INTERRUPTED)
    }
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted ({}) at step {}, checkpoint written",
            name(self.signal),
            self.step
        )
    }
}

impl std::error::Error for Interrupted {}

/// The name of a stop signal.
pub fn name(signal: i32) -> &'static str {
    STOP_SIGNALS
        .iter()
        .find(|(s, _)| *s == signal)
        .map_or("a signal", |(_, n)| n)
}

/// Installs the handlers of the stop signals (once per process): the first
/// signal sets the stop flag, a second one exits at once with 128 + its
/// number.
pub fn install() -> anyhow::Result<()> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        for (signal, signal_name) in STOP_SIGNALS {
            // The shutdown is registered first, so that it sees the flag the
            // previous signal set, not this one's.
            let registered =
                signal_hook::flag::register_conditional_shutdown(signal, 128 + signal, &STOP)
                    .and_then(|_| {
                        signal_hook::flag::register_usize(signal, &SIGNAL, signal as usize)
                    })
                    .and_then(|_| signal_hook::flag::register(signal, &STOP));
            if let Err(e) = registered {
                result = Err(anyhow::anyhow!(
                    "cannot install the {signal_name} handler: {e}"
                ));
                return;
            }
        }
    });
    result
}

/// Whether a stop signal arrived.
pub fn interrupted() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// The flag the stop signals set (after [`install`]): what a command of the
/// CLI hands to a study or a calibration as its stop flag, as another
/// program hands its own.
pub fn flag() -> &'static AtomicBool {
    &STOP
}

/// The stop signal that arrived, if any.
pub fn received() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => i32::try_from(s).ok(),
    }
}

/// The [`Interrupted`] in `e` (or its causes), if any.
pub fn interruption(e: &anyhow::Error) -> Option<&Interrupted> {
    e.chain().find_map(|c| c.downcast_ref::<Interrupted>())
}

/// Whether `e` (or its cause) is an [`Interrupted`].
pub fn is_interruption(e: &anyhow::Error) -> bool {
    interruption(e).is_some()
}
