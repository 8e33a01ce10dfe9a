//! The error type of every reader and writer of this crate.

use std::path::{Path, PathBuf};

/// Everything that can go wrong while reading or writing a file.
///
/// Each variant names where the problem is (file, header line, field, data offset) so that
/// the message alone tells the user what to fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The operating system refused a read or write.
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),
    /// Another error, with the file it happened in.
    #[error("`{}`: {source}", path.display())]
    WithPath {
        /// The file being read or written.
        path: PathBuf,
        /// What went wrong.
        source: Box<IoError>,
    },
    /// A PCD header line is malformed or holds an invalid value.
    #[error("PCD header line {line} ({keyword}): {message}")]
    PcdHeader {
        /// 1-based line number in the file.
        line: usize,
        /// The keyword of the line (`SIZE`, `POINTS`, …) or `?` when it could not be read.
        keyword: String,
        /// What is wrong.
        message: String,
    },
    /// A PCD header is incomplete or inconsistent as a whole.
    #[error("PCD header ({keyword}): {message}")]
    PcdHeaderIncomplete {
        /// The keyword concerned (`DATA`, `FIELDS`, …).
        keyword: String,
        /// What is wrong.
        message: String,
    },
    /// A PCD field declaration is unusable (unsupported type, missing `x`/`y`/`z`, …).
    #[error("PCD field `{field}`: {message}")]
    PcdField {
        /// The field name as declared in `FIELDS`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The PCD data section is truncated, corrupt or malformed.
    #[error("PCD data ({data_kind}): {message}")]
    PcdData {
        /// `ascii`, `binary` or `binary_compressed`.
        data_kind: String,
        /// What is wrong, with the data line or byte offset when known.
        message: String,
    },
    /// A PLY header line is malformed.
    #[error("PLY header line {line}: {message}")]
    PlyHeader {
        /// 1-based line number in the file.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The PLY header is incomplete or inconsistent as a whole.
    #[error("PLY header: {message}")]
    PlyHeaderIncomplete {
        /// What is wrong.
        message: String,
    },
    /// The PLY data section is truncated or malformed.
    #[error("PLY data (element `{element}`): {message}")]
    PlyData {
        /// The element being read (`vertex`, `face`, …).
        element: String,
        /// What is wrong.
        message: String,
    },
    /// A required PLY vertex property is missing or unusable.
    #[error("PLY vertex property `{property}`: {message}")]
    PlyProperty {
        /// The property name.
        property: String,
        /// What is wrong.
        message: String,
    },
    /// A LAS or LAZ file could not be read.
    #[error("LAS/LAZ: {message}")]
    Las {
        /// What is wrong, with the point index when known.
        message: String,
    },
    /// A PNG could not be decoded or encoded, or is not a depth image.
    #[error("PNG: {message}")]
    Png {
        /// What is wrong.
        message: String,
    },
    /// A writer was given inconsistent arguments.
    #[error("invalid argument `{parameter}`: {message}")]
    InvalidArgument {
        /// The parameter (or column name) at fault.
        parameter: String,
        /// What is wrong.
        message: String,
    },
    /// The path is not a regular file (a FIFO, device, socket or directory): refused before
    /// opening, since reading one may block forever or never end.
    #[error("not a regular file ({kind}): a file is needed here")]
    NotRegularFile {
        /// What the path is (`FIFO`, `character device`, `directory`, …).
        kind: String,
    },
    /// A header declares more points (or pixels) than the budget allows; refused from the
    /// header, before decoding or allocating.
    #[error("{what}: {declared} exceeds the budget of {limit} ({parameter}; raise it if the machine has the memory)")]
    OverBudget {
        /// What was counted (`PCD POINTS`, `PLY element vertex`, `depth pixels`, …).
        what: String,
        /// The count the header declares.
        declared: u64,
        /// The budget in force.
        limit: u64,
        /// The parameter that sets the budget (`max_points`).
        parameter: String,
    },
    /// A COPC file's info VLR, hierarchy page or octree node is malformed or points outside
    /// the file (the LAS header itself is checked as [`IoError::Las`]).
    #[error("COPC {field} at byte {offset}: {message}")]
    Copc {
        /// The structure or field at fault (`info VLR`, `hierarchy entry (level x y z)`, …).
        field: String,
        /// Byte offset in the file of that structure.
        offset: u64,
        /// What is wrong.
        message: String,
    },
    /// The content is neither PCD nor PLY.
    #[error("unrecognised point cloud format: {message}")]
    UnknownFormat {
        /// Why the content was not recognised.
        message: String,
    },
}

impl IoError {
    /// Attaches the file `path` to this error (kept as is when it already names a file).
    pub fn with_path(self, path: impl Into<PathBuf>) -> Self {
        match self {
            already @ IoError::WithPath { .. } => already,
            other => IoError::WithPath {
                path: path.into(),
                source: Box::new(other),
            },
        }
    }

    /// The file this error happened in, when known.
    pub fn path(&self) -> Option<&Path> {
        match self {
            IoError::WithPath { path, .. } => Some(path),
            _ => None,
        }
    }

    /// The error without its file context.
    pub fn root(&self) -> &IoError {
        match self {
            IoError::WithPath { source, .. } => source.root(),
            other => other,
        }
    }

    pub(crate) fn invalid(parameter: impl Into<String>, message: impl Into<String>) -> Self {
        IoError::InvalidArgument {
            parameter: parameter.into(),
            message: message.into(),
        }
    }
}

/// Adds [`IoError::with_path`] to results.
pub trait WithPath<T> {
    /// Attaches `path` to the error, if any.
    fn with_path(self, path: &Path) -> Result<T, IoError>;
}

impl<T, E: Into<IoError>> WithPath<T> for Result<T, E> {
    fn with_path(self, path: &Path) -> Result<T, IoError> {
        self.map_err(|e| e.into().with_path(path))
    }
}
