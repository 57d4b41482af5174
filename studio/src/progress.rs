//! Progress of long work (simulations, sweeps, tuning, certification): what the workflows
//! report, and a terminal's bars for the callers that draw them.
//!
//! The library never draws: every long call takes a `&dyn Progress` from its caller. The
//! command and the Python package pass a [`Terminal`] (feature `terminal`), or [`Silent`].

/// What long work reports as it goes. Every method has a default that ignores it.
pub trait Progress: Sync {
    /// Work of `total` units begins (milliseconds simulated, candidates, evaluations,
    /// boxes: [`Task::unit`]).
    fn start(&self, _task: Task, _total: u64) {}
    /// `units` more are done.
    fn advance(&self, _units: u64) {}
    /// `units` are done in all, since the start (a position that only grows).
    fn reach(&self, _units: u64) {}
    /// A short line on the work so far (a sweep's best objective).
    fn note(&self, _note: &str) {}
    /// The work is over, finished or not.
    fn finish(&self) {}
}

/// Which long work reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Task {
    /// A scenario's runs, in milliseconds of simulated time.
    Simulating,
    /// A sweep's candidates.
    Exploring,
    /// A tuning run's evaluations.
    Tuning,
    /// A certification's boxes.
    Certifying,
}

impl Task {
    /// The work, as its bar names it.
    pub fn verb(self) -> &'static str {
        match self {
            Task::Simulating => "simulating",
            Task::Exploring => "exploring",
            Task::Tuning => "tuning",
            Task::Certifying => "certifying",
        }
    }

    /// What it counts.
    pub fn unit(self) -> &'static str {
        match self {
            Task::Simulating => "ms simulated",
            Task::Exploring => "candidates",
            Task::Tuning => "evaluations",
            Task::Certifying => "boxes",
        }
    }
}

/// Progress nobody is shown.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {}

#[cfg(feature = "terminal")]
pub use terminal::Terminal;

#[cfg(feature = "terminal")]
mod terminal {
    use super::{Progress, Task};
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    use std::sync::Mutex;
    use std::time::{Duration, Instant};

    /// Bars on standard error, one look for every task: the rate and the ETA, a sweep's
    /// note beside them. A simulation's bar appears only once it has taken a second, so
    /// quick runs print nothing.
    pub struct Terminal {
        bar: ProgressBar,
        /// When a simulation's bar was started, until it is shown.
        waiting: Mutex<Option<Instant>>,
    }

    impl Default for Terminal {
        fn default() -> Terminal {
            Terminal::new()
        }
    }

    impl Terminal {
        pub fn new() -> Terminal {
            Terminal {
                bar: ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden()),
                waiting: Mutex::new(None),
            }
        }

        /// Shows a simulation's bar once it has run a second.
        fn show_when_slow(&self) {
            let Ok(mut waiting) = self.waiting.lock() else {
                return;
            };
            if waiting.is_some_and(|started| started.elapsed() > Duration::from_secs(1)) {
                *waiting = None;
                self.bar.set_draw_target(ProgressDrawTarget::stderr());
                self.bar.set_message("simulating");
            }
        }
    }

    impl Progress for Terminal {
        fn start(&self, task: Task, total: u64) {
            let template = match task {
                Task::Simulating => "{msg} [{bar:30}] {percent:>3}% {human_pos}/{human_len} ms simulated ({per_sec}) ETA {eta}".to_owned(),
                _ => format!(
                    "{} [{{bar:30}}] {{pos}}/{{len}} {} ({{per_sec}}) ETA {{eta}} {{msg}}",
                    task.verb(),
                    task.unit()
                ),
            };
            if let Ok(style) = ProgressStyle::with_template(&template) {
                self.bar.set_style(style.progress_chars("=> "));
            }
            self.bar.set_length(total);
            self.bar.set_position(0);
            if task == Task::Simulating {
                if let Ok(mut waiting) = self.waiting.lock() {
                    *waiting = Some(Instant::now());
                }
            } else {
                self.bar.set_draw_target(ProgressDrawTarget::stderr());
            }
        }

        fn advance(&self, units: u64) {
            self.bar.inc(units);
        }

        fn reach(&self, units: u64) {
            self.show_when_slow();
            self.bar.set_position(units);
        }

        fn note(&self, note: &str) {
            self.bar.set_message(note.to_owned());
        }

        fn finish(&self) {
            self.bar.finish_and_clear();
            self.bar.set_draw_target(ProgressDrawTarget::hidden());
        }
    }
}
