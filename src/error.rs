//! The library's errors. Each says in one line what was wrong and where; the command line
//! maps them to exit code 2 (bad input) or 1 (anything else).

use std::path::PathBuf;

/// A configuration that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// A parameter is outside its allowed range (or NaN).
    #[error("invalid value for `{param}`: {value} (allowed: {allowed})")]
    Invalid {
        /// Full key of the parameter, e.g. `sample.sigma_r`.
        param: String,
        /// The value given.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// A key that no parameter has.
    #[error("{file}: unknown key `{key}` (known here: {known})")]
    UnknownKey {
        /// The config file.
        file: String,
        /// Full key.
        key: String,
        /// The keys allowed at that level.
        known: String,
    },
    /// A parameter given in a config file is outside its allowed range.
    #[error("{file}: invalid value for `{param}`: {value} (allowed: {allowed})")]
    InvalidIn {
        /// The config file.
        file: String,
        /// Full key of the parameter.
        param: String,
        /// The value given.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// A value of the wrong type.
    #[error("{file}: `{key}` must be {expected}, found {found}")]
    WrongType {
        /// The config file.
        file: String,
        /// Full key.
        key: String,
        /// TOML type expected, with its article ("an integer").
        expected: String,
        /// What was found.
        found: String,
    },
    /// A config file that is not valid TOML or does not fit the parameters.
    #[error("{file}: {message}")]
    Parse {
        /// The config file.
        file: String,
        /// What the parser said.
        message: String,
    },
}

/// Everything that can go wrong in crackle's library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A file that could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A file whose contents are not what crackle expects.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// Where and what, e.g. `line 12: column radius_m: expected a number`.
        message: String,
    },
    /// A packing that cannot be bonded (too few grains, duplicate centres).
    #[error("cannot bond the packing: {0}")]
    Bonds(crate::bonds::delaunay::DelaunayError),
    /// A sample that cannot be compressed as asked (e.g. no grain in a clamped layer).
    #[error("{0}")]
    Setup(String),
    /// The numerics of a run blew up (everything up to that point was written).
    #[error("{0}")]
    Diverged(String),
    /// A run stopped by SIGINT or SIGTERM (everything up to that point was written, with a
    /// checkpoint).
    #[error("{0}")]
    Interrupted(String),
    /// The recording could not take what was logged.
    #[error("the recording: {0}")]
    Recording(String),
    /// A run stopped because what watched it failed (its recording, its checkpoint);
    /// everything up to that point was written.
    #[error("{0}")]
    Stopped(String),
}

// Not `#[from]`: that would make the Delaunay error the source as well, and a report of the
// chain (`{:#}`) would print its message twice.
impl From<crate::bonds::delaunay::DelaunayError> for Error {
    fn from(e: crate::bonds::delaunay::DelaunayError) -> Self {
        Error::Bonds(e)
    }
}

impl Error {
    /// Whether the error is the user's input (exit code 2) rather than a failure of crackle.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            Error::Config(_)
                | Error::Io { .. }
                | Error::Format { .. }
                | Error::Bonds(_)
                | Error::Setup(_)
        )
    }
}

/// Result with crackle's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
