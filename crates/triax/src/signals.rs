//! SIGINT (Ctrl-C): a running test stops cleanly at the end of its current
//! batch of steps, writes a checkpoint and exits with status 130, the shell's
//! code for "killed by SIGINT"; `triax resume DIR` continues it. A second
//! Ctrl-C exits at once (the last checkpoint written stays valid).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;

/// Exit status of an interrupted run (128 + SIGINT).
pub const EXIT_INTERRUPTED: u8 = 130;

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// The run was stopped by SIGINT after a checkpoint at `step`.
#[derive(Debug)]
pub struct Interrupted {
    /// Step of the checkpoint.
    pub step: u64,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted (SIGINT) at step {}, checkpoint written",
            self.step
        )
    }
}

impl std::error::Error for Interrupted {}

/// Installs the SIGINT handler (once per process).
pub fn install() -> anyhow::Result<()> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        result = ctrlc::set_handler(|| {
            if INTERRUPTED.swap(true, Ordering::SeqCst) {
                std::process::exit(i32::from(EXIT_INTERRUPTED));
            }
        });
    });
    result.map_err(|e| anyhow::anyhow!("cannot install the SIGINT handler: {e}"))
}

/// Whether SIGINT arrived.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Whether `e` (or its cause) is an [`Interrupted`].
pub fn is_interruption(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.is::<Interrupted>())
}
