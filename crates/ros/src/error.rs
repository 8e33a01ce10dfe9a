//! The error type of the crate.

use std::path::PathBuf;

/// Everything that can go wrong reading or writing ROS 2 data. Each variant names the file,
/// topic, message index and field at fault, as far as they are known.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RosError {
    /// The operating system refused a read or write.
    #[error("`{}`: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A CDR payload does not decode as the expected message, or a message does not encode.
    #[error("{what}: bad CDR payload: {message}")]
    Cdr {
        /// The message (topic and index) or type.
        what: String,
        /// What is wrong.
        message: String,
    },
    /// A PointCloud2 is inconsistent or lacks a field gtd needs.
    #[error("{what}: PointCloud2 field `{field}`: {message}")]
    PointCloud {
        /// The message (topic and index).
        what: String,
        /// The field (`x`, `data`, `point_step`, …).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A PointCloud2 declares more points than the caller's budget.
    #[error("{what}: PointCloud2 width × height is {declared} points, more than the point budget of {limit}")]
    OverBudget {
        /// The message (topic and index).
        what: String,
        /// `width × height`.
        declared: u64,
        /// The budget.
        limit: u64,
    },
    /// A path that must be a regular file is a FIFO, a device, a directory or a socket (reading
    /// it could block forever or never end).
    #[error("`{}`: not a regular file ({kind})", path.display())]
    NotRegularFile {
        /// The path.
        path: PathBuf,
        /// What it is instead.
        kind: String,
    },
    /// An MCAP file is malformed or truncated.
    #[error("`{}`: MCAP{}: {message}", path.display(), context.as_deref().map(|c| format!(" ({c})")).unwrap_or_default())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// Where: topic and message index, when known.
        context: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// A SQLite (`.db3`) bag is malformed.
    #[error("`{}`: SQLite bag: {message}", path.display())]
    Sqlite {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A bag folder or its `metadata.yaml` is unusable.
    #[error("`{}`: {message}", path.display())]
    Bag {
        /// The folder, metadata file or bag file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The requested topic is not in the bag (or has another type).
    #[error("`{}`: {message}", path.display())]
    Topic {
        /// The bag.
        path: PathBuf,
        /// What is wrong, with the topics the bag has.
        message: String,
    },
    /// An argument is invalid.
    #[error("invalid {what}: {message}")]
    Invalid {
        /// The parameter.
        what: String,
        /// What is wrong.
        message: String,
    },
}
