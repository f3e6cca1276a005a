//! The crate's error type: every failure that reaches a user names what was wrong (file,
//! field, value, allowed range) so that it can be fixed without reading the code.

use std::path::PathBuf;

/// One error type for the whole crate. Variants separate who has to act: the user
/// (`Input`), the numerics (`Numerics`), or the machine (`Io`).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input: a value out of range, an unknown name, a malformed file. The message names
    /// the file or option, the field and the allowed range.
    #[error("{0}")]
    Input(String),
    /// A computation that became unstable or non-finite; the message says where.
    #[error("{0}")]
    Numerics(String),
    /// A vehicle pass that diverged at `x_m` (m along the geometry): a step too large, or a
    /// geometry beyond what the vehicle can run over.
    #[error("{message}")]
    Divergence {
        /// Where the pass diverged (m along the geometry).
        x_m: f64,
        /// What diverged, with the vehicle, speed and value.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A data-frame or file-format operation failed while writing or reading outputs.
    #[error("{0}")]
    Format(String),
}

/// Crate-wide result alias.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for an input error built from a formatted message.
    pub fn input(message: impl Into<String>) -> Self {
        Error::Input(message.into())
    }

    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}
