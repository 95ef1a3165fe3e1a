//! Bags: the shipped recordings replay, bad input is reported with reasons, and topics the
//! planner does not use pass through untouched.

use preshape_core::segmentation::SegmentationParams;
use preshape_core::PlannerConfig;
use preshape_ros::bag::BagMessage;
use preshape_ros::bag::{self, BagWriter};
use preshape_ros::session::ReplayOptions;
use preshape_ros::wire::msgs::builtin_interfaces::msg::Time;
use preshape_ros::wire::msgs::std_msgs::msg::{ColorRGBA, Header};
use std::path::{Path, PathBuf};

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("bags")
        .join(name)
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"));
    d.join(name)
}

type FileBag = BagWriter<std::io::BufWriter<std::fs::File>>;

/// A replay with the default options, planner and segmentation: all these tests vary is the bag.
fn replay_defaults<M: std::borrow::Borrow<BagMessage>>(
    msgs: impl IntoIterator<Item = Result<M, bag::BagError>>,
    out: Option<&mut FileBag>,
    on_pair: impl FnMut(&preshape_ros::session::PairOutput, u64),
) -> Result<preshape_ros::session::ReplayStats, bag::BagError> {
    preshape_ros::session::replay_stream(
        msgs,
        &ReplayOptions::default(),
        &PlannerConfig::default(),
        &SegmentationParams::default(),
        out,
        on_pair,
        |_| {},
    )
}

#[test]
fn shipped_bag_replays_and_carries_everything_through() {
    let msgs = bag::read(&shipped("cuboid.mcap")).unwrap();
    assert_eq!(msgs.len(), 7);
    let out_path = tmp("cuboid-out.mcap");
    let mut w = BagWriter::create(&out_path).unwrap();
    let mut grasps = Vec::new();
    let stats = replay_defaults(msgs.iter().map(Ok), Some(&mut w), |r, _| {
        grasps.push(r.plan.grasps.len())
    })
    .unwrap();
    w.finish().unwrap();
    assert_eq!(stats.pairs, 3, "{:?}", stats.rejected);
    // The cuboid's four opposed face pairs (one face of each from each view), both strategies,
    // from above (8) and from the four side approaches (16).
    assert_eq!(grasps, vec![24, 24, 24]);
    let out = bag::read(&out_path).unwrap();
    // Inputs, then per pair: plan, grasp list, markers and one labelled cloud per view.
    assert_eq!(out.len(), 7 + 3 * 5);
    for m in &msgs {
        assert!(out
            .iter()
            .any(|o| o.topic == m.topic && o.data == m.data && o.log_time == m.log_time));
    }
}

/// A pair recorded before the transforms that place it (a camera driver whose `/tf_static`
/// comes after its first images) waits for them and is planned when they come, at their log
/// time: the cuboid's three pairs as in order, nothing refused.
#[test]
fn a_pair_that_comes_before_its_transforms_is_planned_when_they_come() {
    let msgs = bag::read(&shipped("cuboid.mcap")).unwrap();
    let (tf, clouds): (Vec<_>, Vec<_>) = msgs.into_iter().partition(|m| m.topic == "/tf_static");
    assert!(!tf.is_empty() && clouds.len() == 6);
    let late = clouds[1].log_time + 1;
    let mut reordered: Vec<BagMessage> = clouds[..2].to_vec();
    reordered.extend(tf.into_iter().map(|mut m| {
        m.log_time = late;
        m
    }));
    reordered.extend(clouds[2..].iter().cloned());
    let mut times = Vec::new();
    let stats = replay_defaults(reordered.iter().map(Ok), None, |r, t| {
        times.push((t, r.plan.grasps.len()))
    })
    .unwrap();
    assert!(stats.rejected.is_empty(), "{:?}", stats.rejected);
    assert_eq!(stats.pairs, 3);
    assert_eq!(
        times[0],
        (clouds[1].log_time, 24),
        "the first pair keeps its stamp"
    );
    // Without any transform, the waiting pair is given up at the end with the reason.
    let stats = replay_defaults(clouds[..2].iter().map(Ok), None, |_, _| {}).unwrap();
    assert_eq!(stats.pairs, 0);
    assert!(
        stats
            .rejected
            .keys()
            .any(|w| w.starts_with("no transform from")),
        "{:?}",
        stats.rejected
    );
}

#[test]
fn bad_bags_and_bad_clouds_are_reported_and_replay_goes_on() {
    // Corrupt and truncated files: errors that say what and where.
    let bytes = std::fs::read(shipped("prism.mcap")).unwrap();
    let cut = tmp("truncated.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = bag::read(&cut).unwrap_err().to_string();
    assert!(e.contains("truncated.mcap"), "{e}");
    let junk = tmp("junk.mcap");
    std::fs::write(&junk, b"this is not an mcap file").unwrap();
    let e = bag::read(&junk).unwrap_err().to_string();
    assert!(
        e.contains("junk.mcap") && e.contains("not a readable bag"),
        "{e}"
    );
    assert!(bag::read(&tmp("does-not-exist.mcap")).is_err());

    // A bag with: an unrelated topic, a cloud in a frame with no transform, a malformed cloud,
    // then the shipped good data and an out-of-order cloud at the end.
    let good = bag::read(&shipped("prism.mcap")).unwrap();
    let path = tmp("mixed.mcap");
    let mut w = BagWriter::create(&path).unwrap();
    let chatter = ColorRGBA {
        r: 0.5,
        g: 0.25,
        b: 1.0,
        a: 1.0,
    };
    w.write("/unrelated/color", 1, &chatter).unwrap();
    // A transform for "nowhere" that is not a pose (a zero quaternion): refused with the reason,
    // so the clouds in that frame still have none.
    let zero = crate::common::zero_rotation_tf("world", "nowhere", Time::from_secs(0.5));
    w.write("/tf", 1, &zero).unwrap();
    let pts = vec![[0.0f32, 0.0, 0.3]; 16];
    let stray = preshape_ros::wire::pointcloud::build(
        Header {
            stamp: Time::from_secs(1.0),
            frame_id: "nowhere".into(),
        },
        4,
        4,
        &pts,
        &[0; 16],
    );
    w.write("/striper/view_a/points", 2, &stray).unwrap();
    let mut stray_b = stray.clone();
    stray_b.header.stamp = Time::from_secs(1.001);
    w.write("/striper/view_b/points", 3, &stray_b).unwrap();
    let mut broken = stray.clone();
    broken.header.stamp = Time::from_secs(1.5);
    broken.data.truncate(10);
    w.write("/striper/view_a/points", 4, &broken).unwrap();
    for m in &good {
        w.write_raw(m).unwrap();
    }
    let last_cloud = good
        .iter()
        .rev()
        .find(|m| m.topic == "/striper/view_a/points")
        .unwrap()
        .clone();
    let mut old = last_cloud.clone();
    old.log_time += 10;
    w.write_raw(&old).unwrap();
    w.finish().unwrap();

    let msgs = bag::read(&path).unwrap();
    let out_path = tmp("mixed-out.mcap");
    let mut out = BagWriter::create(&out_path).unwrap();
    let stats = replay_defaults(msgs.iter().map(Ok), Some(&mut out), |_, _| {}).unwrap();
    out.finish().unwrap();
    let why: Vec<&String> = stats.rejected.keys().collect();
    assert!(
        why.iter()
            .any(|w| w.contains("no transform from nowhere to world")),
        "{why:?}"
    );
    assert!(
        why.iter()
            .any(|w| w.starts_with("/tf: transform world -> nowhere refused")),
        "{why:?}"
    );
    assert!(
        why.iter().any(|w| w.contains("data holds 10 bytes")),
        "{why:?}"
    );
    assert!(why.iter().any(|w| w.contains("out of order")), "{why:?}");
    // The malformed cloud is refused on arrival; the three good pairs still plan.
    assert_eq!(stats.pairs, 3, "{:?}", stats.rejected);
    let written = bag::read(&out_path).unwrap();
    let carried = written
        .iter()
        .find(|m| m.topic == "/unrelated/color")
        .unwrap();
    assert_eq!(
        preshape_ros::wire::msgs::decode::<ColorRGBA>(&carried.data).unwrap(),
        chatter
    );
    assert_eq!(carried.schema_name, "std_msgs/msg/ColorRGBA");
}

#[test]
fn a_truncated_bag_replays_up_to_the_break() {
    // The shipped prism bag: /tf_static, then views a and b of three pairs.
    let full = bag::BagReader::open(&shipped("prism.mcap")).unwrap();
    assert_eq!(full.message_count(), Some(7));
    let bytes = std::fs::read(shipped("prism.mcap")).unwrap();
    let cut = tmp("prism-cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let reader = bag::BagReader::open(&cut).unwrap();
    // A cut file has no summary to count from.
    assert_eq!(reader.message_count(), None);
    let out_path = tmp("prism-cut-out.mcap");
    let mut out = BagWriter::create(&out_path).unwrap();
    let mut grasps = Vec::new();
    let stats = replay_defaults(reader.messages(), Some(&mut out), |r, _| {
        grasps.push(r.plan.grasps.len())
    })
    .unwrap();
    out.finish().unwrap();
    let why = stats.stopped.as_deref().expect("reading stops at the cut");
    assert!(
        why.contains("prism-cut.mcap") && why.contains("truncated"),
        "{why}"
    );
    assert!((1..7).contains(&stats.messages), "{stats:?}");
    // Every complete pair before the cut is planned, as in the whole bag.
    assert_eq!(stats.pairs, (stats.messages - 1) / 2, "{stats:?}");
    assert!(stats.pairs >= 1, "{stats:?}");
    let mut whole = Vec::new();
    let all = bag::read(&shipped("prism.mcap")).unwrap();
    replay_defaults(all.iter().map(Ok), None, |r, _| {
        whole.push(r.plan.grasps.len())
    })
    .unwrap();
    assert_eq!(grasps[..], whole[..grasps.len()]);
    // The output is a whole bag: the inputs read, then plan, grasp list, markers and two
    // labelled clouds per pair.
    let written = bag::read(&out_path).unwrap();
    assert_eq!(written.len(), stats.messages + 5 * stats.pairs);
}

/// The file offsets of a bag's chunk records, by walking the records (opcode, u64 length).
fn chunk_offsets(bytes: &[u8]) -> Vec<usize> {
    let (mut pos, mut chunks) = (8, Vec::new());
    while pos + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        match bytes[pos] {
            0x06 => chunks.push(pos),
            0x0f => break, // data end
            _ => {}
        }
        pos += 9 + len;
    }
    chunks
}

#[test]
fn a_damaged_chunk_ends_the_replay_with_an_error_not_an_abort() {
    // The cuboid bag's six chunks: /tf_static with view a of pair 1, then one cloud each.
    let bytes = std::fs::read(shipped("cuboid.mcap")).unwrap();
    let chunks = chunk_offsets(&bytes);
    assert_eq!(chunks.len(), 6);
    // Byte 275, inside the first chunk's zstd data, set to 0x1f: the decompressed records then
    // claim a length of 7.8e18 bytes, which the reader used to allocate as given (the process
    // aborted). One found by flipping random bytes; the fourth chunk is damaged the same way.
    for (chunk, at, messages) in [(0, 275, 0), (3, chunks[3] + 240, 4)] {
        let mut b = bytes.clone();
        assert!(at > chunks[chunk] + 60 && at < chunks[chunk + 1], "{at}");
        b[at] = if b[at] == 0x1f { 0x20 } else { 0x1f };
        let path = tmp(&format!("cuboid-damaged-{chunk}.mcap"));
        std::fs::write(&path, &b).unwrap();
        let reader = bag::BagReader::open(&path).unwrap();
        let stats = replay_defaults(reader.messages(), None, |_, _| {}).unwrap();
        let why = stats
            .stopped
            .as_deref()
            .expect("reading stops at the damage");
        assert!(why.contains("corrupt"), "{why}");
        // Nothing of the damaged chunk is replayed; everything before it is.
        assert_eq!(stats.messages, messages, "{why}");
        assert_eq!(stats.pairs, messages.saturating_sub(1) / 2);
    }
    // Random damage anywhere (fixed seed): every replay ends, with or without an error, and
    // whatever it plans came from undamaged chunks.
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let (mut stopped, mut whole) = (0, 0);
    for case in 0..40 {
        let mut b = bytes.clone();
        for _ in 0..1 + next() % 3 {
            let at = (next() % b.len() as u64) as usize;
            b[at] ^= 1 << (next() % 8);
        }
        let path = tmp("cuboid-flipped.mcap");
        std::fs::write(&path, &b).unwrap();
        let Ok(reader) = bag::BagReader::open(&path) else {
            continue; // the magic itself was hit
        };
        let _ = reader.message_count();
        let stats = replay_defaults(reader.messages(), None, |_, _| {})
            .unwrap_or_else(|e| panic!("case {case}: {e}"));
        assert!(stats.pairs <= 3, "case {case}: {stats:?}");
        if stats.stopped.is_some() {
            stopped += 1;
        } else {
            whole += 1;
        }
    }
    println!("40 bags with flipped bits: {stopped} stopped with an error, {whole} read to the end");
    assert!(stopped > 0);
}

#[test]
fn a_bag_cut_off_mid_run_is_recovered_with_a_summary() {
    // What a recorder killed mid-run leaves: the bag cut at 60%, no summary, no footer.
    let dir = std::env::temp_dir().join(format!("preshape-recover-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/cuboid.mcap");
    let bytes = std::fs::read(&shipped).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    assert_eq!(
        preshape_ros::bag::BagReader::open(&cut)
            .unwrap()
            .message_count(),
        None
    );
    let out = dir.join("recovered.mcap");
    let r = preshape_ros::bag::recover(&cut, &out).unwrap();
    assert!(r.stopped.is_some() && r.messages > 0, "{r:?}");
    // The new bag has a summary (what seeking readers need) counting exactly the whole
    // messages, and they are the original's first ones, byte for byte.
    let rec = preshape_ros::bag::BagReader::open(&out).unwrap();
    assert_eq!(rec.message_count(), Some(r.messages as u64));
    let original = preshape_ros::bag::read(&shipped).unwrap();
    let got: Vec<_> = rec.messages().map(Result::unwrap).collect();
    assert_eq!(got.len(), r.messages);
    assert!(r.messages < original.len());
    for (a, b) in got.iter().zip(&original) {
        assert_eq!(
            (&a.topic, a.log_time, &a.data),
            (&b.topic, b.log_time, &b.data)
        );
    }
    // Onto itself: refused, the input kept.
    assert!(matches!(
        preshape_ros::bag::recover(&cut, &cut),
        Err(preshape_ros::bag::BagError::SameFile { .. })
    ));
    assert_eq!(std::fs::read(&cut).unwrap().len(), bytes.len() * 6 / 10);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bag_truncated_while_it_is_read_ends_in_an_error_not_a_signal() {
    // Another process cuts the bag to 1 MB after its first message was read (a recorder that
    // rotates, a copy over it). A memory-mapped reader dies here with SIGBUS when it touches
    // a page past the new end; this one ends with the error naming the last message read.
    // replay, play and bag recover all read through BagReader::messages.
    let path = tmp("clutter-cut-underfoot.mcap");
    std::fs::copy(shipped("camera_clutter.mcap"), &path).unwrap();
    let whole = bag::BagReader::open(&shipped("camera_clutter.mcap"))
        .unwrap()
        .message_count()
        .unwrap() as usize;
    let reader = bag::BagReader::open(&path).unwrap();
    let mut messages = reader.messages();
    let first = messages.next().unwrap().unwrap();
    let status = std::process::Command::new("truncate")
        .args(["-s", "1000000"])
        .arg(&path)
        .status()
        .unwrap();
    assert!(status.success());
    let rest: Vec<_> = messages.collect();
    let (last, good) = rest.split_last().unwrap();
    assert!(good.iter().all(|m| m.is_ok()));
    let e = last
        .as_ref()
        .expect_err("reading ends in an error")
        .to_string();
    assert!(
        e.contains("clutter-cut-underfoot.mcap") && e.contains("truncated"),
        "{e}"
    );
    assert!(1 + good.len() < whole, "{} of {whole}", 1 + good.len());
    assert!(!first.topic.is_empty());
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn replay_and_bag_recover_end_with_an_error_when_their_bag_is_cut_underfoot() {
    // 60 pairs take replay about 2 s to plan; the bag is cut to a third 0.3 s in, while it
    // is being read. Before the reader read through a bounded buffer, this was exit 135
    // (SIGBUS). bag recover reads faster than a cut can land: it gets the bag as the cut left
    // it (the reader both share is cut mid-read in the test above).
    let bin = env!("CARGO_BIN_EXE_preshape");
    let dir = std::env::temp_dir().join(format!("preshape-underfoot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bag_path = dir.join("b60.mcap");
    let made = std::process::Command::new(bin)
        .args(["simulate", "--frames", "60", "--bag"])
        .arg(&bag_path)
        .output()
        .unwrap();
    assert!(made.status.success(), "{made:?}");
    let size = std::fs::metadata(&bag_path).unwrap().len();
    let child = std::process::Command::new(bin)
        .arg("replay")
        .arg(&bag_path)
        .arg("--out")
        .arg(dir.join("out.mcap"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(300));
    std::fs::OpenOptions::new()
        .write(true)
        .open(&bag_path)
        .unwrap()
        .set_len(size / 3)
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{:?} {err}", out.status);
    assert!(err.contains("truncated after message"), "{err}");
    let replayed = bag::read(&dir.join("out.mcap")).unwrap();
    assert!(!replayed.is_empty());
    let rec = std::process::Command::new(bin)
        .args(["bag", "recover"])
        .arg(&bag_path)
        .arg(dir.join("recovered.mcap"))
        .output()
        .unwrap();
    let r =
        String::from_utf8_lossy(&rec.stderr).to_string() + &String::from_utf8_lossy(&rec.stdout);
    assert!(rec.status.code().is_some(), "{:?}", rec.status);
    assert!(r.contains("truncated"), "{r}");
    std::fs::remove_dir_all(&dir).unwrap();
}
