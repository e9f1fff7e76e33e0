//! Errors of the readers and writers.
//!
//! Every variant names the file it concerns, says what is wrong and what to
//! do about it, in one line (design.md, "Conventions"). The underlying
//! `std::io::Error` text is part of the message, so the variants carry no
//! `source()` (it would print twice in an `anyhow` chain).

use std::path::{Path, PathBuf};

/// Error of a reader or writer in `lawine-io`.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be opened or read (missing, permissions ...).
    #[error("{}: cannot read the file: {cause} — check that it exists and is readable", path.display())]
    Read {
        /// the file concerned
        path: PathBuf,
        /// the error of the operating system
        cause: std::io::Error,
    },

    /// The file (or its temporary sibling) could not be written or renamed.
    #[error("{}: cannot write the file: {cause} — check that the directory exists and is writable and that the disk is not full", path.display())]
    Write {
        /// the file concerned
        path: PathBuf,
        /// the error of the operating system
        cause: std::io::Error,
    },

    /// A result to be written holds a value that is not a finite number (the simulation blew
    /// up, or a bug): nothing of it is written.
    #[error("{}: not written: {what} is not a finite number — the simulation blew up; see its summary", path.display())]
    NonFinite {
        /// the file that would have been written
        path: PathBuf,
        /// which value, e.g. `ppr at cell (12, 40)`
        what: String,
    },

    /// A text file has a malformed line (ESRI ASCII grid). `msg` says what
    /// is wrong and what to do.
    #[error("{}: line {line}: {msg}", path.display())]
    Parse {
        /// the file concerned
        path: PathBuf,
        /// 1-based line number
        line: usize,
        /// what is wrong and what to do
        msg: String,
    },

    /// The content of a file is malformed, truncated or of a kind that is
    /// not supported. `msg` says what is wrong and what to do.
    #[error("{}: {msg}", path.display())]
    Format {
        /// the file concerned
        path: PathBuf,
        /// what is wrong and what to do
        msg: String,
    },

    /// The georeferencing of a raster is missing or not supported.
    #[error("{}: {msg}", path.display())]
    Georef {
        /// the file concerned
        path: PathBuf,
        /// what is wrong and what to do
        msg: String,
    },

    /// A shapefile feature (0-based record number) is unusable.
    #[error("{}: feature {feature}: {msg}", path.display())]
    Feature {
        /// the file concerned
        path: PathBuf,
        /// 0-based record number of the feature
        feature: usize,
        /// what is wrong and what to do
        msg: String,
    },

    /// A raster or feature list handed to a writer is inconsistent.
    #[error("{}: cannot write: {msg}", path.display())]
    InvalidInput {
        /// the file concerned
        path: PathBuf,
        /// what is wrong and what to do
        msg: String,
    },

    /// The file extension does not name a supported format.
    #[error("{}: unknown raster format '{ext}' — use a .asc (ESRI ASCII grid) or .tif/.tiff (GeoTIFF) file", path.display())]
    UnknownExtension {
        /// the file concerned
        path: PathBuf,
        /// the extension found
        ext: String,
    },
}

impl IoError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            IoError::Read { path, .. }
            | IoError::Write { path, .. }
            | IoError::Parse { path, .. }
            | IoError::Format { path, .. }
            | IoError::Georef { path, .. }
            | IoError::Feature { path, .. }
            | IoError::InvalidInput { path, .. }
            | IoError::UnknownExtension { path, .. }
            | IoError::NonFinite { path, .. } => path,
        }
    }

    pub(crate) fn read(path: &Path, cause: std::io::Error) -> Self {
        IoError::Read {
            path: path.to_path_buf(),
            cause,
        }
    }
    pub(crate) fn write(path: &Path, cause: std::io::Error) -> Self {
        IoError::Write {
            path: path.to_path_buf(),
            cause,
        }
    }
    pub(crate) fn parse(path: &Path, line: usize, msg: impl Into<String>) -> Self {
        IoError::Parse {
            path: path.to_path_buf(),
            line,
            msg: msg.into(),
        }
    }
    pub(crate) fn format(path: &Path, msg: impl Into<String>) -> Self {
        IoError::Format {
            path: path.to_path_buf(),
            msg: msg.into(),
        }
    }
    pub(crate) fn georef(path: &Path, msg: impl Into<String>) -> Self {
        IoError::Georef {
            path: path.to_path_buf(),
            msg: msg.into(),
        }
    }
    pub(crate) fn feature(path: &Path, feature: usize, msg: impl Into<String>) -> Self {
        IoError::Feature {
            path: path.to_path_buf(),
            feature,
            msg: msg.into(),
        }
    }
    pub(crate) fn invalid(path: &Path, msg: impl Into<String>) -> Self {
        IoError::InvalidInput {
            path: path.to_path_buf(),
            msg: msg.into(),
        }
    }
}

/// Reads a whole file, mapping the error to [`IoError::Read`].
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|e| IoError::read(path, e))
}

/// Reads an optional text sidecar (e.g. `.prj`): `Ok(None)` when it does not
/// exist, an error when it exists but cannot be read.
pub(crate) fn read_sidecar(path: &Path) -> Result<Option<String>, IoError> {
    match std::fs::read(path) {
        Ok(b) => {
            let s = String::from_utf8_lossy(&b);
            let s = s.trim_start_matches('\u{feff}').trim();
            Ok(if s.is_empty() { None } else { Some(s.to_string()) })
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(IoError::read(path, e)),
    }
}

/// The `.prj` sidecar of a file: `<stem>.prj`, or `<stem>.PRJ` when only that
/// exists.
pub(crate) fn prj_path(path: &Path) -> PathBuf {
    let lower = path.with_extension("prj");
    if !lower.exists() {
        let upper = path.with_extension("PRJ");
        if upper.exists() {
            return upper;
        }
    }
    lower
}

/// Runs `f`, turning a panic inside a third-party decoder into a
/// [`IoError::Format`] (defence in depth: no input may panic the program).
pub(crate) fn no_panic<T>(path: &Path, what: &str, f: impl FnOnce() -> Result<T, IoError>) -> Result<T, IoError> {
    // the fuzz targets (crate::fuzz, fuzz/) run without the catch, so that a
    // panic of a decoder is found and fixed instead of hidden
    if cfg!(fuzzing) || !CATCH_PANICS.with(|c| c.get()) {
        return f();
    }
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(_) => Err(IoError::format(
            path,
            format!("the {what} decoder failed on this file, it is corrupt or of an unsupported variant — re-export it"),
        )),
    }
}

thread_local! {
    /// Whether [`no_panic`] catches panics on this thread (true but in the fuzz targets).
    pub(crate) static CATCH_PANICS: std::cell::Cell<bool> = const { std::cell::Cell::new(true) };
}
