//! Progress reporting for long work. Libraries call a [`Progress`]; the CLI supplies a terminal bar
//! (quiet with `--quiet` or when stderr is not a TTY), tests and scripts pass [`NoProgress`].

/// Receives progress of long operations. Implementations must be cheap and thread-safe: workers may
/// call [`Progress::advance`] from several threads.
pub trait Progress: Sync {
    /// A new stage begins, with `total` units of work (0 when unknown).
    fn stage(&self, name: &str, total: u64);
    /// `n` more units of the current stage are done.
    fn advance(&self, n: u64);
    /// The current stage is finished.
    fn finish(&self) {}
}

/// A [`Progress`] that reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn stage(&self, _name: &str, _total: u64) {}
    fn advance(&self, _n: u64) {}
}
