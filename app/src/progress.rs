//! Progress of long commands: a bar on a terminal, plain lines otherwise.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// Reports `done of total` items.
pub struct Progress {
    bar: Option<ProgressBar>,
    what: &'static str,
    total: u64,
}

impl Progress {
    /// A progress report for `total` items called `what` (plural).
    pub fn new(what: &'static str, total: u64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(total);
            if let Ok(style) =
                ProgressStyle::with_template("{bar:40} {pos}/{len} {msg} [{elapsed} elapsed, {eta} left]")
            {
                bar.set_style(style);
            }
            bar.set_message(what);
            bar
        });
        Self { bar, what, total }
    }

    /// One more item is done; `done` counts them.
    pub fn tick(&self, done: u64, detail: &str) {
        match &self.bar {
            Some(bar) => bar.set_position(done),
            None => eprintln!("{done} of {} {} done{detail}", self.total, self.what),
        }
    }

    /// All done.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
