//! rosbag2 directories and sqlite3 storage: a directory written here reads back message for
//! message; damaged metadata, storage files and databases are refused with the file and the
//! reason, and a database that fails part way ends in an error after what it held. (The peers
//! check the same reader against bags written by rosbags: `tests/peers/test_rosbag2.py`.)

use preshape_ros::bag::{self, BagWriter};
use std::path::{Path, PathBuf};

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("bags")
        .join(name)
}

/// A fresh directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("rosbag2")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn err(path: &Path) -> String {
    match bag::BagReader::open(path) {
        Err(e) => e.to_string(),
        Ok(r) => match r.messages().find_map(Result::err) {
            Some(e) => e.to_string(),
            None => panic!("{} read without error", path.display()),
        },
    }
}

#[test]
fn a_written_directory_reads_back_message_for_message() {
    let src = bag::read(&shipped("prism.mcap")).unwrap();
    let dir = scratch("written").join("run");
    let mut w = BagWriter::create(&dir).unwrap();
    for m in &src {
        w.write_raw(m).unwrap();
    }
    w.finish().unwrap();
    assert!(dir.join("run_0.mcap").exists() && dir.join(bag::METADATA_FILE).exists());
    let back = bag::read(&dir).unwrap();
    assert_eq!(back.len(), src.len());
    for (a, b) in back.iter().zip(&src) {
        assert_eq!(
            (&a.topic, a.log_time, &a.data),
            (&b.topic, b.log_time, &b.data)
        );
    }
    let r = bag::BagReader::open(&dir).unwrap();
    assert_eq!(r.message_count(), Some(src.len() as u64));
    // An existing directory is not written into.
    let e = BagWriter::create(&dir).err().unwrap().to_string();
    assert!(e.contains("exists"), "{e}");
}

/// A rosbag2 directory of the shipped bag's file with `metadata` as its metadata.yaml.
fn with_metadata(name: &str, metadata: &str) -> PathBuf {
    let d = scratch(name);
    std::fs::copy(shipped("prism.mcap"), d.join("prism_0.mcap")).unwrap();
    std::fs::write(d.join("metadata.yaml"), metadata).unwrap();
    d
}

fn metadata(storage: &str, files: &str, compression: &str) -> String {
    format!(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: {storage}\n  \
         relative_file_paths: {files}\n  compression_format: {compression:?}\n"
    )
}

#[test]
fn bad_metadata_is_refused_with_the_file_and_the_reason() {
    let ok = with_metadata("ok", &metadata("mcap", "[prism_0.mcap]", ""));
    assert_eq!(bag::read(&ok).unwrap().len(), 7);
    // The same file listed twice is read twice, in the order listed.
    let twice = with_metadata(
        "twice",
        &metadata("mcap", "[prism_0.mcap, prism_0.mcap]", ""),
    );
    assert_eq!(bag::read(&twice).unwrap().len(), 14);
    for (name, text, says) in [
        (
            "zstd",
            metadata("mcap", "[prism_0.mcap]", "zstd"),
            "decompress",
        ),
        (
            "bag1",
            metadata("rosbag_v1", "[prism_0.mcap]", ""),
            "rosbag_v1",
        ),
        ("none", metadata("mcap", "[]", ""), "no storage file"),
        (
            "missing",
            metadata("mcap", "[prism_1.mcap]", ""),
            "prism_1.mcap",
        ),
        (
            "escape",
            metadata("mcap", "[../../prism.mcap]", ""),
            "prism.mcap",
        ),
        (
            "yaml",
            "rosbag2_bagfile_information: [".into(),
            "metadata.yaml",
        ),
        (
            "keys",
            "rosbag2_bagfile_information: {version: 9}\n".into(),
            "storage_identifier",
        ),
    ] {
        let e = err(&with_metadata(name, &text));
        assert!(e.contains(says), "{name}: {e}");
    }
    let lonely = scratch("lonely");
    std::fs::copy(shipped("prism.mcap"), lonely.join("prism_0.mcap")).unwrap();
    let e = err(&lonely);
    assert!(e.contains("metadata.yaml") && e.contains("recover"), "{e}");
    let many = format!("[{}]", vec!["prism_0.mcap"; bag::MAX_FILES + 1].join(", "));
    let e = err(&with_metadata("many", &metadata("mcap", &many, "")));
    assert!(e.contains("at most 512"), "{e}");
}

/// A database in rosbag2's sqlite3 schema (version 3: topics and messages, no definitions) with
/// the shipped bag's messages, made here from the schema rosbag2 documents.
fn db3(name: &str) -> PathBuf {
    let path = scratch(name).join(format!("{name}.db3"));
    let db = rusqlite::Connection::open(&path).unwrap();
    db.execute_batch(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
         serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
         CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, \
         timestamp INTEGER NOT NULL, data BLOB NOT NULL);",
    )
    .unwrap();
    let mut topics: Vec<String> = Vec::new();
    for m in bag::read(&shipped("prism.mcap")).unwrap() {
        let id = match topics.iter().position(|t| *t == m.topic) {
            Some(i) => i + 1,
            None => {
                topics.push(m.topic.clone());
                db.execute(
                    "INSERT INTO topics VALUES(?1, ?2, ?3, 'cdr', '')",
                    (topics.len(), &m.topic, &m.schema_name),
                )
                .unwrap();
                topics.len()
            }
        };
        db.execute(
            "INSERT INTO messages(topic_id, timestamp, data) VALUES(?1, ?2, ?3)",
            (id, m.log_time as i64, &m.data),
        )
        .unwrap();
    }
    path
}

#[test]
fn an_sqlite3_bag_without_definitions_reads_with_the_known_ones() {
    let path = db3("plain");
    let (a, b) = (
        bag::read(&path).unwrap(),
        bag::read(&shipped("prism.mcap")).unwrap(),
    );
    assert_eq!(a.len(), b.len());
    for (a, b) in a.iter().zip(&b) {
        assert_eq!(
            (&a.topic, a.log_time, &a.data),
            (&b.topic, b.log_time, &b.data)
        );
        // The bag has no definitions; the known type's is the shipped bag's.
        assert_eq!(
            (&a.schema_name, &a.schema_data),
            (&b.schema_name, &b.schema_data)
        );
    }
    let r = bag::BagReader::open(&path).unwrap();
    assert_eq!(r.message_count(), Some(7));
    assert_eq!(
        r.cloud_topics().unwrap(),
        vec!["/striper/view_a/points", "/striper/view_b/points"]
    );
}

#[test]
fn damaged_sqlite3_bags_end_in_errors_that_name_the_file() {
    // A row whose topic is not in topics, then one whose data is text: the messages before are
    // read, then the error says which row.
    let path = db3("rows");
    let db = rusqlite::Connection::open(&path).unwrap();
    db.execute("UPDATE messages SET topic_id = 99 WHERE id = 5", ())
        .unwrap();
    drop(db);
    let msgs: Vec<_> = bag::BagReader::open(&path).unwrap().messages().collect();
    assert_eq!(msgs.len(), 5);
    assert!(msgs[..4].iter().all(Result::is_ok));
    let e = msgs[4].as_ref().unwrap_err().to_string();
    assert!(
        e.contains("rows.db3") && e.contains("after message 4") && e.contains("topic id 99"),
        "{e}"
    );
    let path = db3("text");
    let db = rusqlite::Connection::open(&path).unwrap();
    db.execute("UPDATE messages SET data = 'oops' WHERE id = 2", ())
        .unwrap();
    drop(db);
    assert!(err(&path).contains("after message 1"), "{}", err(&path));
    // Not a bag's tables; a header and nothing else; a database cut in half.
    let other = scratch("other").join("other.db3");
    let db = rusqlite::Connection::open(&other).unwrap();
    db.execute_batch("CREATE TABLE t(x)").unwrap();
    drop(db);
    assert!(err(&other).contains("no messages table"), "{}", err(&other));
    let header = scratch("header").join("header.db3");
    std::fs::write(
        &header,
        b"SQLite format 3\0 and then nothing a database holds",
    )
    .unwrap();
    assert!(err(&header).contains("header.db3"), "{}", err(&header));
    let bytes = std::fs::read(db3("cut")).unwrap();
    let cut = scratch("cut2").join("cut.db3");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert!(err(&cut).contains("cut.db3"), "{}", err(&cut));
}
