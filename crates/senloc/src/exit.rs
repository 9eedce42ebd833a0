//! Failure classes of the CLI and their exit codes, one meaning each: 0 every sensor (or
//! fix) solved; 3 results written, but some sensors failed or are unreliable; 2 bad input or
//! usage, nothing written; 1 an internal or environment failure.

use std::fmt::Display;

/// The exit code of a run whose results were written with some sensors failed or
/// unreliable.
pub(crate) const PARTIAL: i32 = 3;

/// A failure, with the exit code it maps to.
#[derive(Debug)]
pub(crate) enum Failure {
    /// The user's data or arguments are wrong, and nothing was written: exit 2.
    Data(anyhow::Error),
    /// The results were written, but some sensors (or fixes) failed or are unreliable:
    /// exit 3.
    Partial(anyhow::Error),
    /// Anything else (a file that cannot be written, ...): exit 1.
    Other(anyhow::Error),
}

impl Failure {
    pub(crate) fn code(&self) -> i32 {
        match self {
            Failure::Data(_) => 2,
            Failure::Partial(_) => PARTIAL,
            Failure::Other(_) => 1,
        }
    }
    pub(crate) fn message(&self) -> String {
        let e = match self {
            Failure::Data(e) | Failure::Partial(e) | Failure::Other(e) => e,
        };
        // anyhow's alternate form joins the context chain with ": ".
        format!("{e:#}")
    }
}

/// Marks an error as the user's data or arguments being wrong.
pub(crate) trait DataContext<T> {
    fn data_err(self) -> Result<T, Failure>;
    fn data_ctx<C: Display + Send + Sync + 'static>(self, c: C) -> Result<T, Failure>;
}

impl<T, E: Into<anyhow::Error>> DataContext<T> for Result<T, E> {
    fn data_err(self) -> Result<T, Failure> {
        self.map_err(|e| Failure::Data(e.into()))
    }
    fn data_ctx<C: Display + Send + Sync + 'static>(self, c: C) -> Result<T, Failure> {
        self.map_err(|e| Failure::Data(e.into().context(c)))
    }
}

/// Marks an error as an environment failure (exit 1).
pub(crate) trait OtherContext<T> {
    fn other_ctx<C: Display + Send + Sync + 'static>(self, c: C) -> Result<T, Failure>;
}

impl<T, E: Into<anyhow::Error>> OtherContext<T> for Result<T, E> {
    fn other_ctx<C: Display + Send + Sync + 'static>(self, c: C) -> Result<T, Failure> {
        self.map_err(|e| Failure::Other(e.into().context(c)))
    }
}
