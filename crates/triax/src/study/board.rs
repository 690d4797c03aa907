//! One progress display for the tests a study runs at once (`triax study
//! --jobs N`): each running test reports its records to its job's slot (a
//! [`crate::run::RunObserver`]), and on a terminal the study draws one line
//! with every slot (`[3/57 done] case3-02 shear ε1 2.10% q 431 kPa | …`),
//! redrawn at most twice a second. The study's own messages (a test starts,
//! finishes, fails) are printed above it. Without a terminal there is no
//! status line, only those messages; each test's own progress is in its
//! `log.txt`. With one job the test draws its own status line, as `triax
//! run` does.

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::run::RunObserver;

/// The slots, one per job, and when the line was last drawn.
pub(super) struct Board {
    state: Mutex<(Vec<String>, Option<Instant>)>,
    terminal: bool,
    total: usize,
    done: AtomicUsize,
}

/// Shortest time between two redraws.
const REDRAW: Duration = Duration::from_millis(500);

impl Board {
    /// A board of `jobs` slots for a study of `total` tests, drawn when
    /// standard error is a terminal. With no slots (one job: the test draws
    /// its own status line) the board only prints the study's messages.
    pub(super) fn new(jobs: usize, total: usize) -> Self {
        Board {
            state: Mutex::new((vec![String::new(); jobs], None)),
            terminal: jobs > 0 && std::io::stderr().is_terminal(),
            total,
            done: AtomicUsize::new(0),
        }
    }

    /// Prints a message of the study above the status line.
    pub(super) fn say(&self, msg: &str) {
        let mut st = self.state.lock().expect("no panic holding the board");
        let mut err = std::io::stderr().lock();
        if self.terminal {
            let _ = write!(err, "\r\x1b[K");
        }
        let _ = writeln!(err, "{msg}");
        if self.terminal {
            let _ = write!(err, "{}", self.line(&st.0, term_width()));
            st.1 = Some(Instant::now());
        }
    }

    /// Whether the tests report to slots of this board (several jobs)
    /// rather than draw their own status line.
    pub(super) fn has_slots(&self) -> bool {
        !self
            .state
            .lock()
            .expect("no panic holding the board")
            .0
            .is_empty()
    }

    /// Counts a test as done (finished, failed, kept or copied).
    pub(super) fn count_done(&self) {
        self.done.fetch_add(1, Ordering::SeqCst);
    }

    /// Sets what slot `slot` shows (empty: an idle job), redrawing the line
    /// when the last draw is old enough (or `now`).
    pub(super) fn set(&self, slot: usize, text: String, now: bool) {
        let mut st = self.state.lock().expect("no panic holding the board");
        if let Some(s) = st.0.get_mut(slot) {
            *s = text;
        }
        if !self.terminal || (!now && st.1.is_some_and(|t| t.elapsed() < REDRAW)) {
            return;
        }
        let mut err = std::io::stderr().lock();
        let _ = write!(err, "\r\x1b[K{}", self.line(&st.0, term_width()));
        let _ = err.flush();
        st.1 = Some(Instant::now());
    }

    /// Clears the status line at the end of the study.
    pub(super) fn finish(&self) {
        if self.terminal {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r\x1b[K");
            let _ = err.flush();
        }
    }

    /// The status line: the count of tests done, then every busy slot, cut
    /// to `width` characters.
    fn line(&self, slots: &[String], width: usize) -> String {
        let busy: Vec<&str> = slots
            .iter()
            .filter(|s| !s.is_empty())
            .map(String::as_str)
            .collect();
        let text = format!(
            "[{}/{} done] {}",
            self.done.load(Ordering::SeqCst),
            self.total,
            busy.join(" | ")
        );
        text.chars().take(width).collect()
    }
}

/// The terminal's width less one (`COLUMNS`, else 160).
fn term_width() -> usize {
    std::env::var("COLUMNS")
        .ok()
        .and_then(|c| c.parse::<usize>().ok())
        .unwrap_or(160)
        .saturating_sub(1)
}

/// The observer of one test in one slot: its stage, axial strain and q.
pub(super) struct SlotObserver<'a> {
    pub(super) board: &'a Board,
    pub(super) slot: usize,
    pub(super) name: String,
}

impl RunObserver for SlotObserver<'_> {
    fn record(&mut self, columns: &[&str], values: &[f64], stage: &str) {
        let col = |n: &str| columns.iter().position(|c| *c == n).map(|i| values[i]);
        let text = match (col("axial_strain"), col("q_kpa")) {
            (Some(e), Some(q)) if stage == "shear" => {
                format!("{} shear ε1 {:.2}% q {q:.0} kPa", self.name, 100.0 * e)
            }
            _ => match col("step") {
                Some(step) => format!("{} {stage} step {step}", self.name),
                None => format!("{} {stage}", self.name),
            },
        };
        self.board.set(self.slot, text, false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_counts_the_done_tests_and_shows_each_busy_slot() {
        let b = Board::new(3, 57);
        b.count_done();
        b.count_done();
        let mut o = SlotObserver {
            board: &b,
            slot: 0,
            name: "case3-02".into(),
        };
        o.record(
            &["step", "axial_strain", "q_kpa"],
            &[10.0, 0.021, 431.2],
            "shear",
        );
        let mut o2 = SlotObserver {
            board: &b,
            slot: 2,
            name: "case2-01".into(),
        };
        o2.record(
            &["step", "axial_strain", "q_kpa"],
            &[12000.0, 0.0, 0.0],
            "consolidate",
        );
        let st = b.state.lock().unwrap();
        assert_eq!(
            b.line(&st.0, 200),
            "[2/57 done] case3-02 shear ε1 2.10% q 431 kPa | case2-01 consolidate step 12000"
        );
    }
}
