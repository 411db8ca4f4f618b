//! Progress reporting: a bar with ETA on a terminal, plain log lines otherwise.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// A progress reporter over `total` steps.
pub struct Progress {
    bar: Option<ProgressBar>,
    label: String,
    total: u64,
    done: u64,
    start: Instant,
    last_log: Instant,
}

impl Progress {
    /// Starts reporting `total` steps of `label` (e.g. "frames").
    pub fn new(label: &str, total: u64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template(
                    "{prefix:>10} [{bar:40.cyan/blue}] {pos}/{len} {msg} ({elapsed}, ETA {eta})",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            b.set_prefix(label.to_owned());
            b
        });
        let now = Instant::now();
        Self {
            bar,
            label: label.to_owned(),
            total,
            done: 0,
            start: now,
            last_log: now,
        }
    }

    /// Marks one more step done, with an optional message.
    pub fn inc(&mut self, msg: &str) {
        self.done += 1;
        match &self.bar {
            Some(b) => {
                b.set_message(msg.to_owned());
                b.inc(1);
            }
            None => {
                let now = Instant::now();
                if self.done == self.total
                    || now - self.last_log >= Duration::from_secs(2)
                    || self.done == 1
                {
                    self.last_log = now;
                    let el = (now - self.start).as_secs_f64();
                    let eta = el / self.done as f64 * (self.total - self.done) as f64;
                    eprintln!(
                        "{}: {}/{} {} ({:.1} s elapsed, ETA {:.1} s)",
                        self.label, self.done, self.total, msg, el, eta
                    );
                }
            }
        }
    }

    /// Finishes the bar.
    pub fn finish(self) {
        if let Some(b) = self.bar {
            b.finish();
        }
    }
}
