//! Progress reporting, as a trait the physics calls and the command line implements (a bar
//! on a terminal, plain lines in CI logs), so the library never draws anything itself.

/// Receives progress of a long stage. `Send`, so that a long stage can run on a worker of
/// the thread pool.
pub trait Progress: Send {
    /// A stage starts; `total` units of work are expected.
    fn start(&mut self, stage: &str, total: u64);
    /// `done` of `total` units are finished; `message` says what is being done.
    fn set(&mut self, done: u64, message: &str);
    /// The stage is over.
    fn finish(&mut self);
}

/// Reports nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Progress for Silent {
    fn start(&mut self, _stage: &str, _total: u64) {}
    fn set(&mut self, _done: u64, _message: &str) {}
    fn finish(&mut self) {}
}
