//! What the bag reader and its storage backends (`mcap_read`, `sqlite`) share: a bag's topics
//! and messages, the time window and the visitor's flow, and the check that a path is a
//! regular file. Kept apart from `bag` so that the backends do not depend on the reader that
//! dispatches to them.

use std::path::Path;

use crate::RosError;

/// A topic of a bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name (`/points`).
    pub name: String,
    /// Message type (`sensor_msgs/msg/PointCloud2`).
    pub type_name: String,
    /// Messages on the topic over all files.
    pub message_count: u64,
}

/// One serialized message of a bag.
#[derive(Debug, Clone, Copy)]
pub struct BagMessage<'a> {
    /// Its topic.
    pub topic: &'a str,
    /// 0-based index among the messages of the topic, in bag order (counting every message,
    /// also those a time range or `every` skips).
    pub index: u64,
    /// Receive (log) time, nanoseconds since the epoch.
    pub log_time_ns: u64,
    /// The CDR payload.
    pub data: &'a [u8],
}

/// A time window on the log times, nanoseconds since the epoch, both ends inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TimeRange {
    /// Messages before this are skipped.
    pub start_ns: Option<u64>,
    /// Messages after this are skipped.
    pub end_ns: Option<u64>,
}

impl TimeRange {
    fn contains(&self, t: u64) -> bool {
        !matches!(self.start_ns, Some(s) if t < s) && !matches!(self.end_ns, Some(e) if t > e)
    }
}

/// What a visitor wants after a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on with the next message.
    Continue,
    /// Stop reading.
    Stop,
}

pub(crate) fn io_err(path: &Path) -> impl Fn(std::io::Error) -> RosError + '_ {
    move |source| RosError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Refuses a path that is not a regular file (a FIFO would block the reader forever, a device
/// such as `/dev/zero` would never end), before it is opened.
pub(crate) fn check_regular_file(path: &Path) -> Result<(), RosError> {
    let meta = std::fs::metadata(path).map_err(io_err(path))?;
    if meta.is_file() {
        return Ok(());
    }
    let t = meta.file_type();
    let kind = if t.is_dir() {
        "directory"
    } else {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            if t.is_fifo() {
                "FIFO"
            } else if t.is_char_device() {
                "character device"
            } else if t.is_block_device() {
                "block device"
            } else if t.is_socket() {
                "socket"
            } else {
                "not a file"
            }
        }
        #[cfg(not(unix))]
        {
            "not a file"
        }
    };
    Err(RosError::NotRegularFile {
        path: path.to_path_buf(),
        kind: kind.into(),
    })
}

pub(crate) fn in_range(range: &TimeRange, t: u64) -> bool {
    range.contains(t)
}
