//! The error kinds of the command line and the one table from an error to its exit code.

use crate::store::sweep_set::SweepSetError;

/// Invalid input from the user (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// A signal stopped a sweep before its end: what is on disk and the command that finishes it
/// (printed as it is, not as an error), and the exit code, 128 + the signal.
#[derive(Debug, thiserror::Error)]
#[error("{hint}")]
pub struct Interrupted {
    pub hint: String,
    pub code: i32,
}

/// What kind of failure an error is: the one table from errors to exit codes (see [`Cli`]'s
/// documentation for the codes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ErrorKind {
    /// A run-time failure: I/O, corrupt output (1).
    Failure,
    /// Invalid input: a flag, an experiment file, an output directory in use (2).
    Usage,
    /// `check` found the sweep incomplete (3).
    Incomplete,
    /// Stopped by a signal (128 + the signal).
    Interrupted(i32),
}

impl ErrorKind {
    /// The kind of `e`, from the first cause in its chain that has one.
    pub(crate) fn of(e: &anyhow::Error) -> ErrorKind {
        for c in e.chain() {
            if let Some(i) = c.downcast_ref::<Interrupted>() {
                return ErrorKind::Interrupted(i.code);
            }
            if c.is::<Incomplete>() {
                return ErrorKind::Incomplete;
            }
            if c.is::<UsageError>() {
                return ErrorKind::Usage;
            }
            // Library errors that are the user's input (a directory in use, sweeps that do
            // not belong together), wherever in the chain they are.
            let set_error = c.downcast_ref::<SweepSetError>().or_else(|| {
                match c.downcast_ref::<crate::ops::check::CheckError>() {
                    Some(crate::ops::check::CheckError::Set(e)) => Some(e),
                    _ => None,
                }
            });
            if let Some(e) = set_error {
                if matches!(
                    e,
                    SweepSetError::Different(_)
                        | SweepSetError::ShardCounts(_)
                        | SweepSetError::NotASweep(..)
                ) {
                    return ErrorKind::Usage;
                }
            }
            if c.downcast_ref::<crate::ops::OpError>()
                .is_some_and(|e| e.is_usage())
            {
                return ErrorKind::Usage;
            }
            if c.downcast_ref::<crate::exec::search::SearchError>()
                .is_some_and(|e| e.is_usage())
                || c.downcast_ref::<crate::store::search_dir::SearchDirError>()
                    .is_some_and(|e| e.is_usage())
            {
                return ErrorKind::Usage;
            }
            if c.downcast_ref::<crate::exec::RunnerError>()
                .is_some_and(|e| e.is_usage())
                || c.downcast_ref::<crate::exec::adaptive::AdaptiveError>()
                    .is_some_and(|e| e.is_usage())
            {
                return ErrorKind::Usage;
            }
        }
        ErrorKind::Failure
    }

    /// The process's exit code.
    pub(crate) fn exit_code(self) -> u8 {
        match self {
            ErrorKind::Failure => 1,
            ErrorKind::Usage => 2,
            ErrorKind::Incomplete => 3,
            ErrorKind::Interrupted(code) => u8::try_from(code).unwrap_or(1),
        }
    }
}

/// `check` found the sweep incomplete (exit code 3).
#[derive(Debug, thiserror::Error)]
#[error("the sweep is incomplete")]
pub struct Incomplete;
