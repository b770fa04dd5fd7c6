//! rosbag2 bags without ROS: CDR messages in MCAP channels with `ros2msg` schemas (the Jazzy
//! default, read and written) or in the `topics` and `messages` tables of SQLite 3 files (the
//! default before Jazzy, read), and the `metadata.yaml` that `ros2 bag info` and `rosbags` read.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use std::fmt;

use byteorder::LittleEndian;
use serde::{Serialize, de::DeserializeOwned};

/// A bag that cannot be read or written: the file (or bag directory) and why.
#[derive(Debug)]
pub(crate) struct BagError {
    pub path: String,
    pub message: String,
}

impl fmt::Display for BagError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

impl std::error::Error for BagError {}

fn bag_error(path: &Path, message: impl fmt::Display) -> BagError {
    BagError {
        path: path.display().to_string(),
        message: message.to_string(),
    }
}

/// CDR little-endian encapsulation header (the only one ROS 2 writes).
const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Decodes a serialized ROS 2 message (encapsulation header, then CDR).
pub(crate) fn from_cdr<T: DeserializeOwned>(data: &[u8]) -> Result<T, String> {
    let Some((header, body)) = data.split_at_checked(4) else {
        return Err(format!(
            "{} bytes: shorter than the 4-byte CDR encapsulation header",
            data.len()
        ));
    };
    match header[..2] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, LittleEndian>(body)
            .map(|(v, _)| v)
            .map_err(|e| format!("bad CDR: {e}")),
        [0x00, 0x00] => cdr_encoding::from_bytes::<T, byteorder::BigEndian>(body)
            .map(|(v, _)| v)
            .map_err(|e| format!("bad CDR: {e}")),
        _ => Err("not a CDR-encapsulated message".into()),
    }
}

/// Largest `metadata.yaml` read (a real one is a few kB).
const MAX_METADATA: u64 = 1 << 20;
/// Largest storage file read (an MCAP file is read whole).
const MAX_STORAGE: u64 = 8 << 30;

/// `path`'s size, if it is a regular file of at most `max` bytes: a bag's own files only, never
/// a device or a pipe that would read forever.
fn regular_file(path: &Path, max: u64) -> Result<u64, BagError> {
    let meta = std::fs::metadata(path).map_err(|e| bag_error(path, e))?;
    if !meta.is_file() {
        return Err(bag_error(path, "not a regular file"));
    }
    if meta.len() > max {
        return Err(bag_error(
            path,
            format!(
                "{} bytes: larger than the {max} this tool reads",
                meta.len()
            ),
        ));
    }
    Ok(meta.len())
}

pub(crate) fn to_cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>, String> {
    let mut out = CDR_LE.to_vec();
    out.extend(cdr_encoding::to_vec::<T, LittleEndian>(msg).map_err(|e| format!("CDR: {e}"))?);
    Ok(out)
}

/// How a bag stores its messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Storage {
    Mcap,
    Sqlite3,
}

impl Storage {
    fn of_file(path: &Path) -> Option<Storage> {
        match path.extension()?.to_str()? {
            "mcap" => Some(Storage::Mcap),
            "db3" => Some(Storage::Sqlite3),
            _ => None,
        }
    }
}

/// The storage files of a bag: a directory (those its `metadata.yaml` names, else every
/// `*.mcap`, else every `*.db3`), or one file.
fn storage_files(bag: &Path) -> Result<(Storage, Vec<PathBuf>), BagError> {
    if bag.is_file() {
        let storage = Storage::of_file(bag).unwrap_or(Storage::Mcap);
        return Ok((storage, vec![bag.to_path_buf()]));
    }
    let meta = bag.join("metadata.yaml");
    if meta.exists() {
        regular_file(&meta, MAX_METADATA)?;
        let text = std::fs::read_to_string(&meta).map_err(|e| bag_error(&meta, e))?;
        let v: yaml_serde::Value = yaml_serde::from_str(&text).map_err(|e| bag_error(&meta, e))?;
        let info = &v["rosbag2_bagfile_information"];
        let storage = match info["storage_identifier"].as_str() {
            None | Some("mcap") => Storage::Mcap,
            Some("sqlite3") => Storage::Sqlite3,
            Some(id) => {
                return Err(bag_error(
                    bag,
                    format!("storage '{id}' is not supported (mcap or sqlite3)"),
                ));
            }
        };
        if let Some(files) = info["relative_file_paths"].as_sequence() {
            let mut out = Vec::new();
            for f in files.iter().filter_map(|f| f.as_str()) {
                // The bag's own files: a plain name inside its directory.
                let own = Path::new(f)
                    .components()
                    .all(|c| matches!(c, std::path::Component::Normal(_)));
                if !own {
                    return Err(bag_error(
                        &meta,
                        format!("relative_file_paths names '{f}', which is not a file of the bag"),
                    ));
                }
                out.push(bag.join(f));
            }
            return Ok((storage, out));
        }
    }
    let listed: Vec<PathBuf> = std::fs::read_dir(bag)
        .map_err(|e| bag_error(bag, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    for storage in [Storage::Mcap, Storage::Sqlite3] {
        let mut files: Vec<PathBuf> = listed
            .iter()
            .filter(|p| Storage::of_file(p) == Some(storage))
            .cloned()
            .collect();
        if !files.is_empty() {
            files.sort();
            return Ok((storage, files));
        }
    }
    Err(bag_error(bag, "no .mcap or .db3 file (not a rosbag2 bag)"))
}

/// Every message on `topic`, decoded as `T`, with its log time (ns), in file order (by time
/// within a SQLite file, as rosbag2 plays it).
pub(crate) fn read_topic<T: DeserializeOwned>(
    bag: &Path,
    topic: &str,
) -> Result<Vec<(u64, T)>, BagError> {
    let mut out = Vec::new();
    let (storage, files) = storage_files(bag)?;
    for file in files {
        regular_file(&file, MAX_STORAGE)?;
        let records = match storage {
            Storage::Mcap => mcap_topic(&file, topic)?,
            Storage::Sqlite3 => sqlite_topic(&file, topic)?,
        };
        for (k, (log_time, data)) in records.into_iter().enumerate() {
            out.push((
                log_time,
                from_cdr(&data)
                    .map_err(|e| bag_error(&file, format!("message {k} on {topic}: {e}")))?,
            ));
        }
    }
    Ok(out)
}

/// The raw messages of `topic` in one MCAP file.
fn mcap_topic(file: &Path, topic: &str) -> Result<Vec<(u64, Vec<u8>)>, BagError> {
    let bytes = std::fs::read(file).map_err(|e| bag_error(file, e))?;
    let mut out = Vec::new();
    for (_, m) in mcap_records(&bytes).map_err(|e| bag_error(file, e))? {
        if m.channel.topic != topic {
            continue;
        }
        if m.channel.message_encoding != "cdr" {
            return Err(bag_error(
                file,
                format!(
                    "{topic} is encoded as '{}', not cdr",
                    m.channel.message_encoding
                ),
            ));
        }
        out.push((m.log_time, m.data.into_owned()));
    }
    Ok(out)
}

/// The raw messages of `topic` in one rosbag2 SQLite file (tables `topics` and `messages`),
/// opened read-only: a corrupt file is SQLite's error, named with the file.
fn sqlite_topic(file: &Path, topic: &str) -> Result<Vec<(u64, Vec<u8>)>, BagError> {
    use rusqlite::{Connection, OpenFlags, OptionalExtension};
    let err = |e: rusqlite::Error| bag_error(file, format!("SQLite: {e}"));
    let db = Connection::open_with_flags(
        file,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(err)?;
    let found: Option<(i64, String)> = db
        .query_row(
            "SELECT id, serialization_format FROM topics WHERE name = ?1",
            [topic],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .optional()
        .map_err(err)?;
    let Some((id, format)) = found else {
        return Ok(Vec::new());
    };
    if format != "cdr" {
        return Err(bag_error(
            file,
            format!("{topic} is encoded as '{format}', not cdr"),
        ));
    }
    let mut query = db
        .prepare("SELECT timestamp, data FROM messages WHERE topic_id = ?1 ORDER BY timestamp, id")
        .map_err(err)?;
    let rows = query
        .query_map([id], |r| Ok((r.get::<_, i64>(0)?, r.get::<_, Vec<u8>>(1)?)))
        .map_err(err)?;
    let mut out = Vec::new();
    for row in rows {
        let (t, data) = row.map_err(err)?;
        let t = u64::try_from(t)
            .map_err(|_| bag_error(file, format!("a message of {topic} at time {t} ns")))?;
        out.push((t, data));
    }
    Ok(out)
}

/// Every message of an MCAP file's bytes, with its index. Read through the mcap crate's
/// sans-IO `MessageReader` with a bound on record lengths: its `MessageStream` sets none, so a
/// corrupt length (in a record or a zstd frame) makes it allocate exabytes and abort. A panic of
/// the reader on a corrupt file is caught and reported as the file's error, so that no input
/// file ends the tool.
fn mcap_records(bytes: &[u8]) -> Result<Vec<(usize, mcap::Message<'static>)>, String> {
    let read = || -> Result<Vec<(usize, mcap::Message<'static>)>, String> {
        let limit = bytes.len().saturating_mul(100).clamp(16 << 20, 1 << 30);
        let options = mcap::sans_io::LinearReaderOptions::default().with_record_length_limit(limit);
        let mut reader = mcap::sans_io::MessageReader::new_with_options(options);
        let mut rest = bytes;
        let mut out = Vec::new();
        while let Some(event) = reader.next_event() {
            match event.map_err(|e| format!("record {}: {e}", out.len()))? {
                mcap::sans_io::MessageReadEvent::ReadRequest(n) => {
                    let n = n.min(rest.len());
                    reader.insert(n).copy_from_slice(&rest[..n]);
                    reader.notify_read(n);
                    rest = &rest[n..];
                }
                mcap::sans_io::MessageReadEvent::Message(m) => out.push((out.len(), m)),
            }
        }
        Ok(out)
    };
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(read));
    std::panic::set_hook(hook);
    match result {
        Ok(r) => r,
        Err(panic) => {
            let why = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(format!("corrupt MCAP data (the reader failed: {why})"))
        }
    }
}

/// Message definitions (rosbag2's `ros2msg` schema text: the type, then each dependency).
pub(crate) fn schema(msgtype: &str) -> Result<String, String> {
    let def = |t: &str| -> &'static str {
        match t {
            "sensor_msgs/msg/JointState" => include_str!("../../msg_config/JointState.msg"),
            "std_msgs/msg/Header" => include_str!("../../msg_config/Header.msg"),
            "builtin_interfaces/msg/Time" => include_str!("../../msg_config/Time.msg"),
            "std_msgs/msg/String" => include_str!("../../msg_config/String.msg"),
            "diagnostic_msgs/msg/DiagnosticArray" => {
                include_str!("../../msg_config/DiagnosticArray.msg")
            }
            "diagnostic_msgs/msg/DiagnosticStatus" => {
                include_str!("../../msg_config/DiagnosticStatus.msg")
            }
            "diagnostic_msgs/msg/KeyValue" => include_str!("../../msg_config/KeyValue.msg"),
            _ => "",
        }
    };
    let deps: &[&str] = match msgtype {
        "sensor_msgs/msg/JointState" => &["std_msgs/msg/Header", "builtin_interfaces/msg/Time"],
        "diagnostic_msgs/msg/DiagnosticArray" => &[
            "std_msgs/msg/Header",
            "builtin_interfaces/msg/Time",
            "diagnostic_msgs/msg/DiagnosticStatus",
            "diagnostic_msgs/msg/KeyValue",
        ],
        "std_msgs/msg/String" => &[],
        other => return Err(format!("no message definition for {other}")),
    };
    let mut s = def(msgtype).to_string();
    for d in deps {
        s += &format!(
            "\n{}\nMSG: {}\n{}",
            "=".repeat(80),
            d.replace("/msg/", "/"),
            def(d)
        );
    }
    Ok(s)
}

struct Topic {
    channel: u16,
    msgtype: String,
    count: u64,
}

/// Writes a rosbag2 bag directory: `<name>_0.mcap` and `metadata.yaml`.
pub(crate) struct BagWriter {
    dir: PathBuf,
    file: String,
    writer: mcap::Writer<BufWriter<File>>,
    topics: BTreeMap<String, Topic>,
    first: Option<u64>,
    last: u64,
    count: u64,
    sequence: u32,
}

impl BagWriter {
    /// Creates the bag directory `dir`, which must not exist (as `ros2 bag record` does).
    pub(crate) fn create(dir: &Path) -> Result<BagWriter, BagError> {
        if dir.exists() {
            return Err(bag_error(dir, "already exists"));
        }
        std::fs::create_dir_all(dir).map_err(|e| bag_error(dir, e))?;
        let name = dir
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("bag")
            .to_string();
        let file = format!("{name}_0.mcap");
        let f = File::create(dir.join(&file)).map_err(|e| bag_error(&dir.join(&file), e))?;
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library("loopdyn")
            .create(BufWriter::new(f))
            .map_err(|e| bag_error(dir, e))?;
        Ok(BagWriter {
            dir: dir.to_path_buf(),
            file,
            writer,
            topics: BTreeMap::new(),
            first: None,
            last: 0,
            count: 0,
            sequence: 0,
        })
    }

    pub(crate) fn write<T: Serialize>(
        &mut self,
        topic: &str,
        msgtype: &str,
        log_time: u64,
        msg: &T,
    ) -> Result<(), BagError> {
        let err = |e: String| bag_error(&self.dir, e);
        let channel = match self.topics.get(topic) {
            Some(t) => t.channel,
            None => {
                let schema = self
                    .writer
                    .add_schema(msgtype, "ros2msg", schema(msgtype).map_err(err)?.as_bytes())
                    .map_err(|e| err(e.to_string()))?;
                let mut meta = BTreeMap::new();
                meta.insert("offered_qos_profiles".to_string(), String::new());
                let channel = self
                    .writer
                    .add_channel(schema, topic, "cdr", &meta)
                    .map_err(|e| err(e.to_string()))?;
                self.topics.insert(
                    topic.to_string(),
                    Topic {
                        channel,
                        msgtype: msgtype.to_string(),
                        count: 0,
                    },
                );
                channel
            }
        };
        let data = to_cdr(msg).map_err(err)?;
        self.sequence += 1;
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.writer
            .write_to_known_channel(&header, &data)
            .map_err(|e| err(e.to_string()))?;
        if let Some(t) = self.topics.get_mut(topic) {
            t.count += 1;
        }
        self.first = Some(self.first.map_or(log_time, |f| f.min(log_time)));
        self.last = self.last.max(log_time);
        self.count += 1;
        Ok(())
    }

    /// Closes the MCAP file and writes `metadata.yaml` (rosbag2 version 9).
    pub(crate) fn finish(mut self) -> Result<(), BagError> {
        self.writer.finish().map_err(|e| bag_error(&self.dir, e))?;
        let start = self.first.unwrap_or(0);
        let duration = self.last.saturating_sub(start);
        let topics: Vec<yaml_serde::Value> = self
            .topics
            .iter()
            .map(|(name, t)| {
                yaml_serde::to_value(serde_json::json!({
                    "topic_metadata": {"name": name, "type": t.msgtype, "serialization_format": "cdr", "offered_qos_profiles": [], "type_description_hash": ""},
                    "message_count": t.count,
                }))
                .expect("plain values")
            })
            .collect();
        let meta = serde_json::json!({"rosbag2_bagfile_information": {
            "version": 9,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.count,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file],
            "files": [{"path": self.file, "starting_time": {"nanoseconds_since_epoch": start}, "duration": {"nanoseconds": duration}, "message_count": self.count}],
            "custom_data": {},
            "ros_distro": "jazzy",
        }});
        let text = yaml_serde::to_string(&meta).map_err(|e| bag_error(&self.dir, e))?;
        std::fs::write(self.dir.join("metadata.yaml"), text).map_err(|e| bag_error(&self.dir, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::messages::{Header, JointState, Time};

    #[test]
    fn cdr_round_trip_and_bag_round_trip() {
        let m = JointState {
            header: Header {
                stamp: Time { sec: 5, nanosec: 7 },
                frame_id: "arm".into(),
            },
            name: vec!["a".into(), "bc".into()],
            position: vec![1.0, -2.5],
            velocity: vec![],
            effort: vec![0.5, 3.0],
        };
        let bytes = to_cdr(&m).unwrap();
        assert_eq!(from_cdr::<JointState>(&bytes).unwrap(), m);
        let dir = std::env::temp_dir().join(format!("loopdyn-bag-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut w = BagWriter::create(&dir).unwrap();
        w.write("/js", "sensor_msgs/msg/JointState", 10, &m)
            .unwrap();
        w.write("/js", "sensor_msgs/msg/JointState", 20, &m)
            .unwrap();
        w.finish().unwrap();
        let back: Vec<(u64, JointState)> = read_topic(&dir, "/js").unwrap();
        assert_eq!(back, vec![(10, m.clone()), (20, m)]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A message shorter than its encapsulation header, and every single overwritten byte of
    /// a bag: an error or the messages, never a panic.
    #[test]
    fn corrupt_messages_and_files_are_errors() {
        for short in [&[][..], &[0x00], &[0x00, 0x01], &[0x00, 0x01, 0x00]] {
            assert!(from_cdr::<JointState>(short).is_err());
        }
        let m = JointState {
            name: vec!["joint1".into()],
            position: vec![0.5],
            ..Default::default()
        };
        let dir = std::env::temp_dir().join(format!("loopdyn-corrupt-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut w = BagWriter::create(&dir).unwrap();
        for k in 0..3 {
            w.write("/js", "sensor_msgs/msg/JointState", k, &m).unwrap();
        }
        w.finish().unwrap();
        let file = dir.join(format!(
            "{}_0.mcap",
            dir.file_name().unwrap().to_str().unwrap()
        ));
        let good = std::fs::read(&file).unwrap();
        let corrupt = dir.join("corrupt.mcap");
        for k in 0..good.len() {
            for v in [0x00, 0xff, good[k] ^ 0x40] {
                let mut bytes = good.clone();
                bytes[k] = v;
                std::fs::write(&corrupt, &bytes).unwrap();
                let _ = read_topic::<JointState>(&corrupt, "/js");
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A rosbag2 SQLite file as Humble writes it (its schema, messages out of time order in
    /// the table): read in time order; every overwritten byte an error or the messages.
    #[test]
    fn sqlite_bags_are_read_in_time_order() {
        let dir = std::env::temp_dir().join(format!("loopdyn-db3-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("bag_0.db3");
        let db = rusqlite::Connection::open(&file).unwrap();
        db.execute_batch(
            "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
             CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
               serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
               timestamp INTEGER NOT NULL, data BLOB NOT NULL);
             INSERT INTO topics VALUES (1, '/other', 'std_msgs/msg/String', 'cdr', ''),
               (2, '/js', 'sensor_msgs/msg/JointState', 'cdr', '');",
        )
        .unwrap();
        let msg = |k: u32| JointState {
            header: Header {
                stamp: Time {
                    sec: k as i32,
                    nanosec: 0,
                },
                frame_id: String::new(),
            },
            name: vec!["joint1".into()],
            position: vec![k as f64],
            ..Default::default()
        };
        for (id, k) in [(1, 3u32), (2, 1), (3, 2)] {
            db.execute(
                "INSERT INTO messages VALUES (?1, 2, ?2, ?3)",
                rusqlite::params![id, k as i64 * 10, to_cdr(&msg(k)).unwrap()],
            )
            .unwrap();
        }
        db.execute("INSERT INTO messages VALUES (4, 1, 5, x'00010000')", [])
            .unwrap();
        drop(db);
        let back: Vec<(u64, JointState)> = read_topic(&dir, "/js").unwrap();
        assert_eq!(back, vec![(10, msg(1)), (20, msg(2)), (30, msg(3))]);
        assert!(read_topic::<JointState>(&dir, "/none").unwrap().is_empty());
        let good = std::fs::read(&file).unwrap();
        for k in (0..good.len()).step_by(7) {
            let mut bytes = good.clone();
            bytes[k] ^= 0x5a;
            std::fs::write(&file, &bytes).unwrap();
            let _ = read_topic::<JointState>(&file, "/js");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn metadata_names_only_the_bags_own_files() {
        let dir = std::env::temp_dir().join(format!("loopdyn-meta-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for path in ["/dev/zero", "../elsewhere.mcap"] {
            let meta = format!(
                "rosbag2_bagfile_information:\n  storage_identifier: mcap\n  relative_file_paths: [{path}]\n"
            );
            std::fs::write(dir.join("metadata.yaml"), meta).unwrap();
            let e = read_topic::<JointState>(&dir, "/js").unwrap_err();
            assert!(e.message.contains("not a file of the bag"), "{e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
