//! SIGINT and SIGTERM, from the first instruction of every command (docs/reliability.md).
//!
//! While a compression run can stop at the end of a step and write its checkpoint (the
//! stretch of `crackle run` that holds a [`Graceful`] guard), a signal asks it to; everywhere
//! else — sedimentation, bonding, the implicit check, analysis, an ensemble — there is nothing
//! to save, and the command ends at once with exit code 130 and one line saying so (instead
//! of being killed by the signal's default action). A second signal during a graceful stop
//! ends the command at once. Installing the handlers also undoes an ignored SIGINT inherited
//! from a shell that started crackle in the background.

use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

/// Set by a signal while a run is stopping gracefully.
fn stop() -> &'static Arc<AtomicBool> {
    static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    STOP.get_or_init(|| Arc::new(AtomicBool::new(false)))
}

/// Whether a run that can stop gracefully is going on.
static GRACEFUL: AtomicBool = AtomicBool::new(false);

fn name(sig: i32) -> &'static str {
    if sig == SIGINT { "SIGINT" } else { "SIGTERM" }
}

/// Installs the handlers (once, at start-up).
pub fn install() -> std::io::Result<()> {
    let mut signals = Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            for sig in signals.forever() {
                if GRACEFUL.load(Ordering::SeqCst) && !stop().swap(true, Ordering::SeqCst) {
                    // The run sees the flag at the end of its step.
                    continue;
                }
                let what = if stop().load(Ordering::SeqCst) {
                    "a second signal: stopped at once, without waiting for the checkpoint"
                } else {
                    "nothing of the current stage is kept (only a compression run can be \
                     resumed)"
                };
                eprintln!("crackle: interrupted by {}: {what}", name(sig));
                std::process::exit(130);
            }
        })?;
    Ok(())
}

/// Held while a run stops gracefully on a signal: the flag it polls.
pub struct Graceful(Arc<AtomicBool>);

impl Graceful {
    /// Starts the graceful stretch.
    pub fn begin() -> Self {
        GRACEFUL.store(true, Ordering::SeqCst);
        Graceful(Arc::clone(stop()))
    }

    /// Whether a signal has asked the run to stop.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// The observer through which SIGINT and SIGTERM stop a session's run at the end of a step,
/// with its checkpoint: armed at the run's first step (a signal before it, during the set-up
/// or the implicit check, ends the command at once), disarmed when dropped.
#[derive(Default)]
pub struct OnSignal(Option<Graceful>);

impl crackle::compression::Observer for OnSignal {
    fn stop_requested(&mut self) -> bool {
        self.0.get_or_insert_with(Graceful::begin).requested()
    }
}
