//! Errors split by who is at fault: bad input (exit 2) or a bug/system failure (exit 1).

use std::path::Path;

/// An error that the CLI turns into an exit code: [`Error::Input`] → 2, [`Error::Internal`] → 1.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input or arguments; the message names the file (if any) and what is wrong.
    #[error("{0}")]
    Input(String),
    /// Something that is not the user's fault.
    #[error("internal error: {0}")]
    Internal(String),
}

impl Error {
    /// An input error about `path`: "PATH: what".
    pub fn file(path: &Path, what: impl std::fmt::Display) -> Self {
        Error::Input(format!("{}: {}", path.display(), what))
    }
    /// An input error with no file attached.
    pub fn input(what: impl std::fmt::Display) -> Self {
        Error::Input(what.to_string())
    }
    /// An internal error.
    pub fn internal(what: impl std::fmt::Display) -> Self {
        Error::Internal(what.to_string())
    }
    /// The process exit code SPEC section 6 assigns: 2 for input errors, 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) => 2,
            Error::Internal(_) => 1,
        }
    }
}

/// Result with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
