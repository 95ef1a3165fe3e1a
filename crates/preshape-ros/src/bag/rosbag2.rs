//! rosbag2 directories: the `metadata.yaml` that `ros2 bag record` writes beside its storage
//! files, read (which files, in which order, in which storage) and written (version 9, as Jazzy
//! writes it, so that `ros2 bag info` and rosbags read what `preshape record` makes).

use super::BagError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The metadata file's name inside a rosbag2 directory.
pub const METADATA_FILE: &str = "metadata.yaml";

/// The most storage files one bag may list: each is held open while the bag is read.
pub const MAX_FILES: usize = 512;

/// The largest `metadata.yaml` read, bytes (a recording of thousands of topics is well under).
const MAX_METADATA: u64 = 16 << 20;

/// What the reader needs of a rosbag2 directory's metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct Rosbag2Dir {
    /// `storage_identifier`: `mcap` or `sqlite3`.
    pub storage: String,
    /// The storage files, in the order they were written (a split bag's first file first).
    pub files: Vec<PathBuf>,
}

#[derive(Deserialize)]
struct MetadataDoc {
    rosbag2_bagfile_information: Information,
}

#[derive(Deserialize)]
struct Information {
    version: u32,
    storage_identifier: String,
    #[serde(default)]
    relative_file_paths: Vec<String>,
    #[serde(default)]
    compression_format: Option<String>,
}

impl Rosbag2Dir {
    /// Reads `dir/metadata.yaml`. Each listed file is taken by its name inside `dir` (older
    /// rosbag2 versions prefixed the directory's name; no path leaves the directory).
    pub fn read(dir: &Path) -> Result<Self, BagError> {
        let file = dir.join(METADATA_FILE);
        let bad = |why: String| BagError::Metadata {
            path: file.display().to_string(),
            why,
        };
        if !file.exists() {
            return Err(bad(format!(
                "a rosbag2 directory holds one; a recording killed before it closed has \
                 none: `preshape bag recover` its storage file (in {})",
                dir.display()
            )));
        }
        let text = preshape_files::read_text(&file, MAX_METADATA).map_err(|e| bad(e.why))?;
        let doc: MetadataDoc = serde_yaml_ng::from_str(&text).map_err(|e| bad(e.to_string()))?;
        let info = doc.rosbag2_bagfile_information;
        if let Some(c) = info.compression_format.filter(|c| !c.is_empty()) {
            return Err(bad(format!(
                "compressed with {c}: decompress it first (`ros2 bag decompress`, or rosbags' \
                 `rosbags-convert`)"
            )));
        }
        if !matches!(info.storage_identifier.as_str(), "mcap" | "sqlite3") {
            return Err(bad(format!(
                "storage {:?} (version {}): preshape reads mcap and sqlite3",
                info.storage_identifier, info.version
            )));
        }
        Ok(Rosbag2Dir {
            storage: info.storage_identifier,
            files: storage_files(dir, &info.relative_file_paths).map_err(bad)?,
        })
    }
}

/// The listed files as paths inside `dir`.
fn storage_files(dir: &Path, listed: &[String]) -> Result<Vec<PathBuf>, String> {
    if listed.is_empty() {
        return Err("relative_file_paths lists no storage file".into());
    }
    if listed.len() > MAX_FILES {
        return Err(format!(
            "{} storage files: at most {MAX_FILES} are read",
            listed.len()
        ));
    }
    listed
        .iter()
        .map(|f| match Path::new(f).file_name() {
            Some(name) => Ok(dir.join(name)),
            None => Err(format!("relative_file_paths entry {f:?} names no file")),
        })
        .collect()
}

/// What a writer counts for the metadata of the bag it writes: each topic's type and count,
/// the first and last log times.
#[derive(Debug, Default)]
pub struct Tally {
    topics: Vec<TopicCount>,
    count: u64,
    first: Option<u64>,
    last: u64,
}

#[derive(Debug)]
struct TopicCount {
    name: String,
    ty: String,
    format: String,
    count: u64,
    /// REP 2011's hash of the type, when preshape knows the type.
    hash: String,
}

impl Tally {
    /// One message on topic number `topic` (as [`Tally::topic`] numbered it) at `log_time`, ns.
    pub fn message(&mut self, topic: usize, log_time: u64) {
        if let Some(t) = self.topics.get_mut(topic) {
            t.count += 1;
        }
        self.count += 1;
        self.first = Some(self.first.map_or(log_time, |f| f.min(log_time)));
        self.last = self.last.max(log_time);
    }

    /// A new topic with its type and serialization format; its number.
    pub fn topic(&mut self, name: &str, ty: &str, format: &str) -> usize {
        self.topics.push(TopicCount {
            name: name.into(),
            ty: ty.into(),
            format: format.into(),
            count: 0,
            hash: crate::wire::msgs::type_hash_of(ty).unwrap_or_default(),
        });
        self.topics.len() - 1
    }

    /// The `metadata.yaml` of a bag of one storage file `file` in mcap storage.
    pub fn metadata_yaml(&self, file: &str) -> String {
        let start = self.first.unwrap_or(0);
        let duration = self.last.saturating_sub(start);
        let span = |count| FileInfo {
            path: file.into(),
            starting_time: Since {
                nanoseconds_since_epoch: start,
            },
            duration: Nanos {
                nanoseconds: duration,
            },
            message_count: count,
        };
        let info = WrittenInformation {
            version: 9,
            storage_identifier: "mcap".into(),
            duration: Nanos {
                nanoseconds: duration,
            },
            starting_time: Since {
                nanoseconds_since_epoch: start,
            },
            message_count: self.count,
            topics_with_message_count: self.topics.iter().map(TopicEntry::of).collect(),
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: vec![file.into()],
            files: vec![span(self.count)],
            custom_data: None,
            ros_distro: "jazzy".into(),
        };
        serde_yaml_ng::to_string(&WrittenDoc {
            rosbag2_bagfile_information: info,
        })
        .unwrap_or_default()
    }
}

#[derive(Serialize)]
struct WrittenDoc {
    rosbag2_bagfile_information: WrittenInformation,
}

#[derive(Serialize)]
struct WrittenInformation {
    version: u32,
    storage_identifier: String,
    duration: Nanos,
    starting_time: Since,
    message_count: u64,
    topics_with_message_count: Vec<TopicEntry>,
    compression_format: String,
    compression_mode: String,
    relative_file_paths: Vec<String>,
    files: Vec<FileInfo>,
    custom_data: Option<std::collections::BTreeMap<String, String>>,
    ros_distro: String,
}

#[derive(Serialize)]
struct Nanos {
    nanoseconds: u64,
}

#[derive(Serialize)]
struct Since {
    nanoseconds_since_epoch: u64,
}

#[derive(Serialize)]
struct FileInfo {
    path: String,
    starting_time: Since,
    duration: Nanos,
    message_count: u64,
}

#[derive(Serialize)]
struct TopicEntry {
    topic_metadata: TopicMetadata,
    message_count: u64,
}

#[derive(Serialize)]
struct TopicMetadata {
    name: String,
    #[serde(rename = "type")]
    ty: String,
    serialization_format: String,
    /// Version 9 lists the profiles; the recorder's are not known, so none.
    offered_qos_profiles: Vec<()>,
    type_description_hash: String,
}

impl TopicEntry {
    fn of(t: &TopicCount) -> Self {
        TopicEntry {
            topic_metadata: TopicMetadata {
                name: t.name.clone(),
                ty: t.ty.clone(),
                serialization_format: t.format.clone(),
                offered_qos_profiles: Vec::new(),
                type_description_hash: t.hash.clone(),
            },
            message_count: t.count,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listed_files_stay_inside_the_directory() {
        let d = Path::new("/bags/run");
        let f = storage_files(d, &["run_0.mcap".into(), "run/run_1.mcap".into()]).unwrap();
        assert_eq!(f, vec![d.join("run_0.mcap"), d.join("run_1.mcap")]);
        let f = storage_files(d, &["../../etc/passwd".into()]).unwrap();
        assert_eq!(f, vec![d.join("passwd")]);
        assert!(storage_files(d, &[]).is_err());
        assert!(storage_files(d, &["..".into()]).is_err());
    }

    #[test]
    fn the_written_metadata_reads_back_with_its_counts() {
        let mut t = Tally::default();
        let a = t.topic("/a", "sensor_msgs/msg/PointCloud2", "cdr");
        let b = t.topic("/b: x", "tf2_msgs/msg/TFMessage", "cdr");
        t.message(a, 30);
        t.message(b, 10);
        t.message(a, 50);
        let text = t.metadata_yaml("run_0.mcap");
        let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(&text).unwrap();
        let info = &v["rosbag2_bagfile_information"];
        let n = |v: &serde_yaml_ng::Value| v.as_u64().unwrap();
        assert_eq!(n(&info["version"]), 9);
        assert_eq!(n(&info["message_count"]), 3);
        assert_eq!(n(&info["starting_time"]["nanoseconds_since_epoch"]), 10);
        assert_eq!(n(&info["duration"]["nanoseconds"]), 40);
        let topics = info["topics_with_message_count"].as_sequence().unwrap();
        assert_eq!(topics[1]["topic_metadata"]["name"].as_str(), Some("/b: x"));
        assert_eq!(n(&topics[0]["message_count"]), 2);
        assert_eq!(info["relative_file_paths"][0].as_str(), Some("run_0.mcap"));
    }
}
