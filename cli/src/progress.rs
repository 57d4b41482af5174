//! The progress bar of long work (sweeps, tuning, certification): one look for all of them.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar over `count` evaluations on stderr (hidden when `quiet`): `verb` and `unit` name
/// the work, and its message (a sweep's best objective so far) is the caller's.
pub fn progress_bar(count: usize, quiet: bool, verb: &str, unit: &str) -> ProgressBar {
    let target = if quiet {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    };
    let bar = ProgressBar::with_draw_target(Some(count as u64), target);
    let template =
        format!("{verb} [{{bar:30}}] {{pos}}/{{len}} {unit} ({{per_sec}}) ETA {{eta}} {{msg}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}
