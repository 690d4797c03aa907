//! What a running test tells its user (SPEC §6): `log.txt` gets every line;
//! the console gets one updating status line `stage | ε1 | q | ETA` on a
//! terminal, or plain lines (one per record and per stage end) otherwise.

use std::fs::File;
use std::io::{self, IsTerminal, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

/// Minimum interval between two redraws of the status line.
const REDRAW: Duration = Duration::from_millis(250);

/// The log file and the console.
pub struct Reporter {
    log: Option<File>,
    log_path: String,
    terminal: bool,
    /// Lines go to the console (stderr) as well as the log.
    console: bool,
    start: Instant,
    last_draw: Option<Instant>,
    status_shown: bool,
}

impl Reporter {
    /// Logs to `log_path` (created) when given; console mode from whether
    /// stderr is a terminal.
    pub fn new(log_path: Option<&Path>) -> Result<Self> {
        let log = match log_path {
            Some(p) => {
                Some(File::create(p).with_context(|| format!("cannot create {}", p.display()))?)
            }
            None => None,
        };
        Ok(Self {
            log,
            log_path: log_path
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            terminal: io::stderr().is_terminal(),
            console: true,
            start: Instant::now(),
            last_draw: None,
            status_shown: false,
        })
    }

    /// Appends to an existing log (a resumed test).
    pub fn append(log_path: &Path) -> Result<Self> {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(log_path)
            .with_context(|| format!("cannot open {}", log_path.display()))?;
        let mut r = Self::new(None)?;
        r.log = Some(log);
        r.log_path = log_path.display().to_string();
        Ok(r)
    }

    /// Whether lines also go to the console (stderr); the log gets them
    /// either way.
    pub fn set_console(&mut self, on: bool) {
        self.console = on;
    }

    /// Wall-clock seconds since the reporter started.
    pub fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    fn clear_status(&mut self) {
        if self.status_shown {
            eprint!("\r\x1b[2K");
            self.status_shown = false;
        }
    }

    fn append_log(&mut self, line: &str) -> Result<()> {
        let t = self.elapsed();
        if let Some(f) = &mut self.log {
            writeln!(f, "[{t:9.2} s] {line}")
                .and_then(|_| f.flush())
                .with_context(|| format!("cannot write {}", self.log_path))?;
        }
        Ok(())
    }

    /// A line for the log and the console.
    pub fn info(&mut self, line: &str) -> Result<()> {
        if self.console {
            self.clear_status();
            eprintln!("{line}");
        }
        self.append_log(line)
    }

    /// A warning, for the log and the console.
    pub fn warn(&mut self, line: &str) -> Result<()> {
        self.info(&format!("warning: {line}"))
    }

    /// A line for the log only (details too long for the console).
    pub fn detail(&mut self, line: &str) -> Result<()> {
        self.append_log(line)
    }

    /// A progress line: on a terminal, redraws the status line (rate-limited);
    /// otherwise printed as a plain line when `plain` is set (records), and
    /// dropped when not (intermediate ticks).
    pub fn status(&mut self, line: &str, plain: bool) {
        if !self.console {
            return;
        }
        if self.terminal {
            let due = self.last_draw.is_none_or(|t| t.elapsed() >= REDRAW);
            if due {
                eprint!("\r\x1b[2K{line}");
                let _ = io::stderr().flush();
                self.status_shown = true;
                self.last_draw = Some(Instant::now());
            }
        } else if plain {
            eprintln!("{line}");
        }
    }

    /// Ends the status line (before the final messages).
    pub fn finish(&mut self) {
        self.clear_status();
    }
}

/// Estimates the remaining wall time of a test from the measured step rate.
pub struct Eta {
    started: Option<(Instant, u64)>,
}

impl Eta {
    /// An estimator that starts measuring at the first call.
    pub fn new() -> Self {
        Self { started: None }
    }

    /// Remaining wall seconds when `remaining_steps` steps are left and `step`
    /// is the current step (the rate is measured since the first call).
    pub fn remaining(&mut self, step: u64, remaining_steps: u64) -> Option<f64> {
        let (t0, s0) = *self.started.get_or_insert((Instant::now(), step));
        let dt = t0.elapsed().as_secs_f64();
        let ds = step.saturating_sub(s0);
        (ds > 0 && dt > 0.0).then(|| remaining_steps as f64 * dt / ds as f64)
    }
}

/// `1h02m`, `3m05s`, `12s`.
pub fn format_duration(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "?".into();
    }
    let s = seconds.max(0.0).round() as u64;
    if s >= 3600 {
        format!("{}h{:02}m", s / 3600, s % 3600 / 60)
    } else if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}
