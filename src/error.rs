//! Typed errors of the library, by category (image-rs `src/error.rs` shape). The CLI
//! maps each category to one exit code and the plugin to one OFX status, only at
//! those boundaries.

use std::path::{Path, PathBuf};

/// What went wrong, by category.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be opened, read, created or renamed.
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    /// A file was read but its contents are damaged or not what they claim to be.
    #[error("{}: {message}", path.display())]
    Decoding { path: PathBuf, message: String },
    /// An image could not be encoded or written.
    #[error("{}: {message}", path.display())]
    Encoding { path: PathBuf, message: String },
    /// A file holds something we do not handle (a layout, a depth, a format).
    #[error("{}: {message}", path.display())]
    Unsupported { path: PathBuf, message: String },
    /// Landmarks that are missing, out of the image, or make a folded mesh.
    #[error("{}: {message}", path.display())]
    Landmarks { path: PathBuf, message: String },
    /// Pixel data that cannot be processed (NaN/Inf, size mismatch between inputs).
    #[error("{}: {message}", path.display())]
    Pixels { path: PathBuf, message: String },
    /// A parameter outside its range, or an unknown name.
    #[error("{message}")]
    Parameter { message: String },
    /// A resource limit would be exceeded.
    #[error("{message}")]
    Limits { message: String },
    /// A colour space that is unknown or a conversion that failed.
    #[error("{message}")]
    Colour { message: String },
    /// The run was stopped by a signal (SIGINT, SIGTERM) before it finished.
    #[error("{message}")]
    Interrupted { message: String },
}

/// Result with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io { path: path.as_ref().to_path_buf(), source }
    }
    pub fn decoding(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        Error::Decoding { path: path.as_ref().to_path_buf(), message: message.into() }
    }
    pub fn encoding(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        Error::Encoding { path: path.as_ref().to_path_buf(), message: message.into() }
    }
    pub fn unsupported(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        Error::Unsupported { path: path.as_ref().to_path_buf(), message: message.into() }
    }
    pub fn landmarks(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        Error::Landmarks { path: path.as_ref().to_path_buf(), message: message.into() }
    }
    pub fn pixels(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        Error::Pixels { path: path.as_ref().to_path_buf(), message: message.into() }
    }
    pub fn parameter(message: impl Into<String>) -> Self {
        Error::Parameter { message: message.into() }
    }
    pub fn limits(message: impl Into<String>) -> Self {
        Error::Limits { message: message.into() }
    }
    pub fn colour(message: impl Into<String>) -> Self {
        Error::Colour { message: message.into() }
    }

    /// The process exit code the CLI uses for this category.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Io { .. } => 3,
            Error::Decoding { .. } | Error::Unsupported { .. } | Error::Pixels { .. } => 4,
            Error::Landmarks { .. } => 5,
            Error::Parameter { .. } | Error::Colour { .. } => 2,
            Error::Limits { .. } => 6,
            Error::Encoding { .. } => 7,
            // 128 + SIGINT, as shells report a process stopped by Ctrl-C.
            Error::Interrupted { .. } => 130,
        }
    }
}
