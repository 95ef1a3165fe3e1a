//! Odd values and hostile files (issue 14): each is refused with its reason, nothing panics
//! (exit code 101) or aborts, and nothing is read without bound. None of these reaches DDS: the
//! values are checked before a participant is made.

use std::process::{Command, Output};

fn preshape(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_preshape"))
        .args(args)
        .env("ROS_LOCALHOST_ONLY", "1")
        .output()
        .expect("the preshape binary runs")
}

/// The node or a tool that could reach DDS: in a private network namespace, under a timeout,
/// so that a value wrongly accepted can neither send a packet off the machine nor hang the test.
fn preshape_in_netns(args: &[&str]) -> Output {
    let mut full = vec!["-n", "timeout", "20", env!("CARGO_BIN_EXE_preshape")];
    full.extend_from_slice(args);
    Command::new("unshare")
        .args(&full)
        .output()
        .expect("unshare runs (root, util-linux)")
}

/// Refused cleanly: a failure exit that is not a panic's, with `why` in the message.
fn refused(args: &[&str], why: &str) {
    refused_by(preshape(args), args, why)
}

fn refused_by(out: Output, args: &[&str], why: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    let code = out.status.code();
    assert!(
        matches!(code, Some(1) | Some(2)),
        "{args:?}: exit {code:?}, stderr {err}"
    );
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert!(err.contains(why), "{args:?}: {err} (wanted {why:?})");
}

const BAG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/bags/cuboid.mcap");

#[test]
fn float_seconds_that_are_no_duration_are_refused() {
    for v in ["inf", "nan", "1e300", "-1"] {
        refused(&["play", BAG, &format!("--delay={v}")], "--delay");
        refused(&["echo", "/x", &format!("--timeout={v}")], "--timeout");
        let d = format!("--duration={v}");
        refused(
            &["record", "/tmp/never.mcap", &d, "--topics", "/x"],
            "--duration",
        );
        refused(
            &["param", "/preshape", &format!("--timeout={v}")],
            "--timeout",
        );
    }
    // A rate of 0 is not "very slow": it is refused, as are NaN and absurd ones.
    for v in ["0", "nan", "-2", "1e9"] {
        refused(&["play", BAG, &format!("--rate={v}")], "--rate");
    }
}

#[test]
fn sizes_and_files_are_bounded() {
    refused(
        &["plot", "--object", "cuboid", "--width", "100000"],
        "100000",
    );
    refused(
        &["plan", "--simulate", "--mesh", "/dev/zero"],
        "not a regular file",
    );
    refused(&["plan", "--config", "/dev/zero"], "not a regular file");
    let dir = std::env::temp_dir().join(format!("preshape-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let big = dir.join("big.yaml");
    std::fs::write(&big, vec![b'#'; (1 << 20) + 1]).unwrap();
    refused(&["plan", "--config", big.to_str().unwrap()], "bytes");
    // A bag of 2³² pairs would fill any disk: refused before the file is made.
    let bag = dir.join("huge.mcap");
    let b = bag.to_str().unwrap();
    refused(&["simulate", "--frames", "4294967295", "--bag", b], "3600");
    refused(&["simulate", "--frames", "0", "--bag", b], "--frames");
    assert!(!bag.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn replay_onto_its_own_bag_is_refused_and_the_bag_kept() {
    let dir = std::env::temp_dir().join(format!("preshape-same-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bag = dir.join("cuboid.mcap");
    std::fs::copy(BAG, &bag).unwrap();
    let before = std::fs::read(&bag).unwrap();
    let b = bag.to_str().unwrap();
    refused(&["replay", b, "--out", b], "is the bag being replayed");
    // The same file by another name too.
    let other = dir.join(".").join("cuboid.mcap");
    refused(
        &["replay", b, "--out", other.to_str().unwrap()],
        "is the bag being replayed",
    );
    assert_eq!(std::fs::read(&bag).unwrap(), before);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn node_parameters_are_checked_when_it_starts() {
    for (p, why) in [
        ("pair_tolerance:=.nan", "pair_tolerance = NaN"),
        ("pair_tolerance:=0.0", "pair_tolerance = 0"),
        (
            "segmentation.window:=4",
            "segmentation.window = 4: must be odd",
        ),
        ("segmentation.grid_resolution:=0.0", "grid_resolution"),
        ("max_points:=0", "max_points = 0"),
    ] {
        let args = ["node", "--ros-args", "-p", p];
        let out = preshape_in_netns(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("fixed while the node runs"), "{p}: {err}");
        refused_by(out, &args, why);
    }
    refused(
        &["replay", BAG, "--pair-tolerance", "nan"],
        "--pair-tolerance",
    );
}

#[test]
fn a_few_points_spread_wide_are_refused_by_the_grid_bound() {
    // 49 points on a 7 × 7 lattice over 4 × 4 m, unorganized: a 1 mm grid would be 16 M cells
    // (a gigabyte and seconds). Refused by the grid bound relative to the point count.
    let pts: Vec<[f32; 3]> = (0..49)
        .map(|k| [(k % 7) as f32 * 0.66, (k / 7) as f32 * 0.66, 0.5])
        .collect();
    let view = preshape_core::ViewInput {
        view: 0,
        width: pts.len(),
        height: 1,
        points: &pts,
        sensor_pose: nalgebra::Isometry3::identity(),
    };
    let err = preshape_core::segment_view(&view, 1, &preshape_core::SegmentationParams::default())
        .unwrap_err();
    assert!(
        matches!(err, preshape_core::Error::TooLarge { points: 49, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("for its 49 points"), "{err}");
}

#[test]
fn planning_request_parameters_are_checked_at_start() {
    for (p, why) in [
        ("mode:=sometimes", "unknown variant `sometimes`"),
        ("retreat_distance:=.nan", "retreat_distance"),
        ("retreat_distance:=-0.1", "retreat_distance"),
        ("retreat_min_distance:=0.5", "retreat_min_distance"),
        ("max_contact_force:=-1.0", "max_contact_force"),
        ("max_contact_force:=.inf", "max_contact_force"),
    ] {
        let args = ["node", "--ros-args", "-p", p];
        refused_by(preshape_in_netns(&args), &args, why);
    }
}

/// SROS2 with `ROS_SECURITY_STRATEGY=Enforce`: the node and the tools refuse to start without
/// their enclave's files, saying which are missing, rather than join the domain unauthenticated.
#[test]
fn enforced_security_without_an_enclave_is_refused() {
    let dir = std::env::temp_dir().join(format!("preshape-sros2-{}", std::process::id()));
    // A keystore with the enclave's directory but only its certificate.
    std::fs::create_dir_all(dir.join("enclaves/preshape")).unwrap();
    std::fs::write(dir.join("enclaves/preshape/cert.pem"), "not a certificate").unwrap();
    let run = |args: &[&str], keystore: &std::path::Path| {
        Command::new("unshare")
            .args(["-n", "timeout", "20", env!("CARGO_BIN_EXE_preshape")])
            .args(args)
            .env("ROS_SECURITY_ENABLE", "true")
            .env("ROS_SECURITY_STRATEGY", "Enforce")
            .env("ROS_SECURITY_KEYSTORE", keystore)
            .output()
            .expect("unshare runs (root, util-linux)")
    };
    let node = ["node", "--ros-args", "--enclave", "/preshape"];
    refused_by(
        run(&node, &dir),
        &node,
        "lacks identity_ca.cert.pem, key.pem",
    );
    let echo = [
        "echo",
        "/preshape/grasp_plan",
        "--count",
        "1",
        "--timeout",
        "1",
    ];
    refused_by(run(&echo, &dir), &echo, "enclave / (");
    let away = dir.join("nowhere");
    refused_by(
        run(&node, &away),
        &node,
        "SROS2 (ROS_SECURITY_STRATEGY=Enforce)",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
