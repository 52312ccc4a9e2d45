//! Progress on stderr: one indicatif bar at a time and plain lines between, or nothing with
//! `--quiet`. `PRESELECT_PAUSE_AT=STAGE` (a [`Stage`]'s name) holds the process where that
//! stage begins, so tests can interrupt a run at a known point.

use super::interrupt;
use indicatif::{ProgressBar, ProgressStyle};
use preselect::progress::{Progress, Stage};
use std::sync::Mutex;

pub struct Bars {
    quiet: bool,
    bar: Mutex<Option<ProgressBar>>,
}

impl Bars {
    pub fn new(quiet: bool) -> Self {
        Self {
            quiet,
            bar: Mutex::new(None),
        }
    }

    fn with_bar(&self, f: impl FnOnce(&ProgressBar)) {
        if let Some(b) = self.bar.lock().expect("no panic while drawing").as_ref() {
            f(b)
        }
    }
}

impl Progress for Bars {
    fn start(&self, what: &str, unit: &str, len: u64) {
        if self.quiet {
            return;
        }
        let template = format!(
            "{{prefix:>10}} [{{elapsed_precise}}] {{bar:30}} {{human_pos}}/{{human_len}} {unit} ({{per_sec}}) {{msg}}"
        );
        let bar = ProgressBar::new(len);
        bar.set_style(ProgressStyle::with_template(&template).expect("a valid template"));
        bar.set_prefix(what.to_string());
        if let Some(old) = self
            .bar
            .lock()
            .expect("no panic while drawing")
            .replace(bar)
        {
            old.finish_and_clear();
        }
    }

    fn advance(&self, done: u64, message: &str) {
        self.with_bar(|b| {
            b.set_position(done);
            b.set_message(message.to_string());
        });
    }

    fn finish(&self) {
        if let Some(b) = self.bar.lock().expect("no panic while drawing").take() {
            b.finish_and_clear();
        }
    }

    fn stage(&self, stage: Stage, what: &str) {
        interrupt::pause_at(stage.name());
        self.note(&stage.heading(what));
    }

    fn note(&self, line: &str) {
        if !self.quiet {
            eprintln!("{line}");
        }
    }
}
