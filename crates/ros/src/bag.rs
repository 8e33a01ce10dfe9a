//! Reading rosbag2 bags: a folder with `metadata.yaml` and MCAP or SQLite (`.db3`) storage
//! files, or a bare `.mcap` / `.db3` file.

use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

use serde::Deserialize;

use crate::bag_message::{check_regular_file, io_err, BagMessage, Flow, TimeRange, TopicInfo};
use crate::RosError;

/// How a bag file stores its messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// MCAP (`rosbag2_storage_mcap`, the default since Iron).
    Mcap,
    /// SQLite 3 (`rosbag2_storage_default_plugins`, the default up to Humble).
    Sqlite,
}

/// An opened bag: its files, topics and time span. Messages are read with
/// [`Bag::for_each_message`].
#[derive(Debug, Clone)]
pub struct Bag {
    path: PathBuf,
    files: Vec<(PathBuf, Storage)>,
    topics: Vec<TopicInfo>,
    start_ns: Option<u64>,
}

#[derive(Debug, Deserialize)]
struct Metadata {
    rosbag2_bagfile_information: BagInfo,
}

#[derive(Debug, Deserialize)]
struct BagInfo {
    #[serde(default)]
    storage_identifier: String,
    #[serde(default)]
    relative_file_paths: Vec<String>,
    #[serde(default)]
    compression_format: String,
}

/// Largest `metadata.yaml` read (a real one is a few KB).
pub const MAX_METADATA_BYTES: u64 = 16 << 20;

fn storage_of(path: &Path) -> Option<Storage> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("mcap") => Some(Storage::Mcap),
        Some("db3") => Some(Storage::Sqlite),
        _ => None,
    }
}

/// Whether `path` looks like a bag: a folder holding `metadata.yaml`, or a `.mcap` / `.db3`
/// file.
pub fn is_bag(path: &Path) -> bool {
    if path.is_dir() {
        path.join("metadata.yaml").is_file()
    } else {
        storage_of(path).is_some()
    }
}

fn folder_files(dir: &Path) -> Result<Vec<(PathBuf, Storage)>, RosError> {
    let meta_path = dir.join("metadata.yaml");
    let bag_err = |message: String| RosError::Bag {
        path: meta_path.clone(),
        message,
    };
    check_regular_file(&meta_path)?;
    let len = std::fs::metadata(&meta_path)
        .map_err(io_err(&meta_path))?
        .len();
    if len > MAX_METADATA_BYTES {
        return Err(bag_err(format!(
            "{len} bytes, more than the {MAX_METADATA_BYTES} a metadata file may have"
        )));
    }
    let text = std::fs::read_to_string(&meta_path).map_err(io_err(&meta_path))?;
    let meta: Metadata = serde_yaml_ng::from_str(&text).map_err(|e| bag_err(e.to_string()))?;
    let info = meta.rosbag2_bagfile_information;
    if !info.compression_format.is_empty() {
        return Err(bag_err(format!(
            "compression_format `{}`: compressed bags are not supported; decompress with `ros2 bag convert`",
            info.compression_format
        )));
    }
    let declared = match info.storage_identifier.as_str() {
        "mcap" => Some(Storage::Mcap),
        "sqlite3" => Some(Storage::Sqlite),
        "" => None,
        other => {
            return Err(bag_err(format!(
                "storage_identifier `{other}` is not mcap or sqlite3"
            )))
        }
    };
    if info.relative_file_paths.is_empty() {
        return Err(bag_err("relative_file_paths is empty".into()));
    }
    let mut files = Vec::new();
    for rel in &info.relative_file_paths {
        let rel_path = Path::new(rel);
        if !rel_path
            .components()
            .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
        {
            return Err(bag_err(format!(
                "relative_file_paths entry `{rel}` leaves the bag folder"
            )));
        }
        let storage = declared.or_else(|| storage_of(rel_path)).ok_or_else(|| {
            bag_err(format!(
                "relative_file_paths entry `{rel}`: storage unknown (not .mcap or .db3)"
            ))
        })?;
        files.push((dir.join(rel_path), storage));
    }
    Ok(files)
}

impl Bag {
    /// Opens a bag folder (with `metadata.yaml`) or a bare `.mcap` / `.db3` file and reads its
    /// topics (from the MCAP summary when present, else by a scan).
    pub fn open(path: &Path) -> Result<Bag, RosError> {
        let files = if path.is_dir() {
            folder_files(path)?
        } else {
            let storage = storage_of(path).ok_or_else(|| RosError::Bag {
                path: path.to_path_buf(),
                message: "not a bag: neither a folder with metadata.yaml nor a .mcap or .db3 file"
                    .into(),
            })?;
            vec![(path.to_path_buf(), storage)]
        };
        let mut topics: BTreeMap<String, TopicInfo> = BTreeMap::new();
        let mut start_ns: Option<u64> = None;
        for (file, storage) in &files {
            let (file_topics, file_start) = match storage {
                Storage::Mcap => crate::mcap_read::topics(file)?,
                Storage::Sqlite => crate::sqlite::topics(file)?,
            };
            start_ns = match (start_ns, file_start) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            for t in file_topics {
                topics
                    .entry(t.name.clone())
                    .and_modify(|e| e.message_count += t.message_count)
                    .or_insert(t);
            }
        }
        Ok(Bag {
            path: path.to_path_buf(),
            files,
            topics: topics.into_values().collect(),
            start_ns,
        })
    }

    /// The path given to [`Bag::open`].
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The storage files in order, with their storage.
    pub fn files(&self) -> &[(PathBuf, Storage)] {
        &self.files
    }

    /// Every topic, sorted by name.
    pub fn topics(&self) -> &[TopicInfo] {
        &self.topics
    }

    /// Log time of the first message, nanoseconds since the epoch (`None` for an empty bag).
    pub fn start_ns(&self) -> Option<u64> {
        self.start_ns
    }

    /// The topic named `name`.
    pub fn topic(&self, name: &str) -> Option<&TopicInfo> {
        self.topics.iter().find(|t| t.name == name)
    }

    /// The topic of type `type_name` to read: `wanted` if given (it must exist and have that
    /// type), else the only topic of that type. The errors list the topics of that type.
    pub fn pick_topic(
        &self,
        wanted: Option<&str>,
        type_name: &str,
    ) -> Result<&TopicInfo, RosError> {
        let of_type: Vec<&TopicInfo> = self
            .topics
            .iter()
            .filter(|t| t.type_name == type_name)
            .collect();
        let list = || {
            if of_type.is_empty() {
                format!("the bag has no {type_name} topic")
            } else {
                let names: Vec<String> = of_type
                    .iter()
                    .map(|t| format!("{} ({} messages)", t.name, t.message_count))
                    .collect();
                format!("{type_name} topics: {}", names.join(", "))
            }
        };
        let err = |message: String| RosError::Topic {
            path: self.path.clone(),
            message,
        };
        match wanted {
            Some(name) => match self.topic(name) {
                Some(t) if t.type_name == type_name => Ok(t),
                Some(t) => Err(err(format!(
                    "topic {name} has type {}, not {type_name}; {}",
                    t.type_name,
                    list()
                ))),
                None => Err(err(format!("no topic {name}; {}", list()))),
            },
            None => match of_type.as_slice() {
                [only] => Ok(only),
                [] => Err(err(list())),
                _ => Err(err(format!(
                    "several topics, choose one with --topic: {}",
                    list()
                ))),
            },
        }
    }

    /// Calls `visit` with every message of `topic` whose log time is in `range`, in bag order.
    /// Stops at the first error (of the bag or of `visit`) or when `visit` returns
    /// [`Flow::Stop`].
    pub fn for_each_message<E: From<RosError>>(
        &self,
        topic: &str,
        range: TimeRange,
        mut visit: impl FnMut(BagMessage<'_>) -> Result<Flow, E>,
    ) -> Result<(), E> {
        let mut index = 0u64;
        for (file, storage) in &self.files {
            let flow = match storage {
                Storage::Mcap => {
                    crate::mcap_read::messages(file, topic, range, &mut index, &mut visit)?
                }
                Storage::Sqlite => {
                    crate::sqlite::messages(file, topic, range, &mut index, &mut visit)?
                }
            };
            if flow == Flow::Stop {
                break;
            }
        }
        Ok(())
    }
}
