//! Progress on the terminal: a bar when stderr is a terminal, otherwise one plain line per
//! tenth of the work (readable in CI logs).

use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

/// The command line's [`crackle::progress::Progress`].
pub enum Reporter {
    /// A bar on a terminal.
    Bar(Option<ProgressBar>),
    /// Lines: what they start with, stage, total, last tenth printed, start time.
    Lines {
        prefix: String,
        stage: String,
        total: u64,
        last_tenth: u64,
        started: Instant,
    },
    /// Nothing at all.
    Quiet,
}

impl Reporter {
    /// A bar on a terminal, lines elsewhere, nothing with `quiet`.
    pub fn new(quiet: bool) -> Self {
        if quiet {
            Reporter::Quiet
        } else if std::io::stderr().is_terminal() {
            Reporter::Bar(None)
        } else {
            Self::lines(String::new())
        }
    }

    /// Lines even on a terminal, each starting with `prefix`: for work that runs beside
    /// other work (an ensemble's samples), whose bars would overwrite each other.
    pub fn lines(prefix: String) -> Self {
        Reporter::Lines {
            prefix,
            stage: String::new(),
            total: 1,
            last_tenth: 0,
            started: Instant::now(),
        }
    }
}

impl crackle::progress::Progress for Reporter {
    fn start(&mut self, stage: &str, total: u64) {
        match self {
            Reporter::Bar(bar) => {
                let b = ProgressBar::new(total);
                b.set_style(
                    ProgressStyle::with_template(
                        "{prefix:>14} [{bar:40}] {percent:>3}% {elapsed_precise} {msg}",
                    )
                    .expect("valid template")
                    .progress_chars("=> "),
                );
                b.set_prefix(stage.to_string());
                *bar = Some(b);
            }
            Reporter::Lines {
                prefix,
                stage: s,
                total: t,
                last_tenth,
                started,
            } => {
                *s = format!("{prefix}{stage}");
                *t = total.max(1);
                *last_tenth = 0;
                *started = Instant::now();
                eprintln!("{s}: started");
            }
            Reporter::Quiet => {}
        }
    }

    fn set(&mut self, done: u64, message: &str) {
        match self {
            Reporter::Bar(Some(b)) => {
                b.set_position(done);
                b.set_message(message.to_string());
            }
            Reporter::Lines {
                stage,
                total,
                last_tenth,
                started,
                ..
            } => {
                let tenth = done * 10 / *total;
                if tenth > *last_tenth && tenth < 10 {
                    *last_tenth = tenth;
                    eprintln!(
                        "{stage}: {}% ({message}, {:.1} s)",
                        tenth * 10,
                        started.elapsed().as_secs_f64()
                    );
                }
            }
            _ => {}
        }
    }

    fn finish(&mut self) {
        match self {
            Reporter::Bar(bar) => {
                if let Some(b) = bar.take() {
                    b.finish_and_clear();
                }
            }
            Reporter::Lines { stage, started, .. } => {
                eprintln!("{stage}: done in {:.1} s", started.elapsed().as_secs_f64());
            }
            Reporter::Quiet => {}
        }
    }
}
