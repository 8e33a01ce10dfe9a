//! Writing ROS 2 messages into an MCAP file (`ros2` profile, zstd chunks, `ros2msg` schemas,
//! `cdr` message encoding): what `ros2 bag record -s mcap` writes, so `ros2 bag play`, Foxglove
//! and the MCAP tools read it.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use serde::Serialize;

use crate::msg::{schema_text, to_cdr, RosDistro};
use crate::RosError;

/// An MCAP writer of ROS 2 messages.
pub struct McapWriter<W: Write + Seek> {
    inner: mcap::Writer<W>,
    channels: HashMap<String, (u16, String)>,
    sequence: u32,
    distro: RosDistro,
    label: String,
}

fn err(label: &str, e: impl std::fmt::Display) -> RosError {
    RosError::Mcap {
        path: label.into(),
        context: Some("writing".into()),
        message: e.to_string(),
    }
}

impl McapWriter<BufWriter<File>> {
    /// Creates (truncates) `path`.
    pub fn create(path: &Path, distro: RosDistro) -> Result<Self, RosError> {
        let file = File::create(path).map_err(|source| RosError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::new(BufWriter::new(file), distro, &path.display().to_string())
    }
}

impl<W: Write + Seek> McapWriter<W> {
    /// A writer into `w`; `label` names it in errors.
    pub fn new(w: W, distro: RosDistro, label: &str) -> Result<Self, RosError> {
        let mut inner = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("gtd-ros {}", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .create(w)
            .map_err(|e| err(label, e))?;
        inner
            .write_metadata(&mcap::records::Metadata {
                name: "gtd".into(),
                metadata: BTreeMap::from([("ros_distro".to_string(), distro.name().to_string())]),
            })
            .map_err(|e| err(label, e))?;
        Ok(McapWriter {
            inner,
            channels: HashMap::new(),
            sequence: 0,
            distro,
            label: label.to_string(),
        })
    }

    /// Writes `message` of type `type_name` (one of [`crate::msg::type_name`]) on `topic` at
    /// log time `time_ns`. The first message of a topic adds its schema and channel.
    pub fn write<T: Serialize>(
        &mut self,
        topic: &str,
        type_name: &str,
        time_ns: u64,
        message: &T,
    ) -> Result<(), RosError> {
        let channel = match self.channels.get(topic) {
            Some((id, ty)) if ty == type_name => *id,
            Some((_, ty)) => {
                return Err(RosError::Invalid {
                    what: format!("topic {topic}"),
                    message: format!("already written with type {ty}, not {type_name}"),
                })
            }
            None => {
                let schema =
                    schema_text(type_name, self.distro).ok_or_else(|| RosError::Invalid {
                        what: "message type".into(),
                        message: format!("no schema for {type_name}"),
                    })?;
                let schema_id = self
                    .inner
                    .add_schema(type_name, "ros2msg", schema.as_bytes())
                    .map_err(|e| err(&self.label, e))?;
                let id = self
                    .inner
                    .add_channel(schema_id, topic, "cdr", &BTreeMap::new())
                    .map_err(|e| err(&self.label, e))?;
                self.channels
                    .insert(topic.to_string(), (id, type_name.to_string()));
                id
            }
        };
        let data = to_cdr(message, &format!("{topic} ({type_name})"))?;
        self.sequence = self.sequence.wrapping_add(1);
        self.inner
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: self.sequence,
                    log_time: time_ns,
                    publish_time: time_ns,
                },
                &data,
            )
            .map_err(|e| err(&self.label, e))
    }

    /// Writes the summary and footer and flushes; the writer is unusable afterwards.
    pub fn finish(mut self) -> Result<W, RosError> {
        self.inner.finish().map_err(|e| err(&self.label, e))?;
        let mut w = self.inner.into_inner();
        w.flush().map_err(|e| err(&self.label, e))?;
        Ok(w)
    }
}
