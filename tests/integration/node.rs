//! The node over real DDS, inside a private network namespace (`unshare -n`, loopback only with
//! multicast): `preshape play` publishes a shipped bag, the node plans, `preshape echo` receives
//! the GraspPlan, and the test checks its content. No packet can leave the machine.

use std::path::Path;
use std::process::Command;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_preshape")
}

/// Runs a shell script in a fresh network namespace; returns (success, stdout + stderr).
fn in_netns(script: &str) -> (bool, String) {
    let full = format!("ip link set lo up && ip link set lo multicast on && {script}");
    let out = Command::new("unshare")
        .args(["-n", "sh", "-c", &full])
        .env(
            "RUST_LOG",
            "warn,rustdds::network::udp_sender=error,rustdds::network::udp_listener=error",
        )
        .env("ROS_DISTRO", "jazzy")
        .env_remove("ROS_DOMAIN_ID")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("unshare runs (root, util-linux)");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

fn yaml_docs(text: &str) -> Vec<serde_yaml_ng::Value> {
    text.split("\n---")
        .filter(|d| d.contains("header"))
        .filter_map(|d| serde_yaml_ng::from_str(d).ok())
        .collect()
}

/// The node (`node` and its arguments) and an echo of `count` plans, then `play BAG --delay 1
/// PLAY_ARGS`, in a private network namespace, files named after `name`: (the script ran to its
/// end, its output with `echo=R node=R`, the node's log, the plans echoed as YAML text).
fn node_plans_played(
    name: &str,
    node: &str,
    bag: &Path,
    play: &str,
    count: usize,
) -> (bool, String, String, String) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let (log, echo) = (
        dir.join(format!("{name}.log")),
        dir.join(format!("{name}.yaml")),
    );
    let script = format!(
        "B={b}; $B {node} > {log} 2>&1 & N=$!; $B echo /preshape/grasp_plan --count {count} --timeout 60 > {echo} & E=$!; sleep 2; \
         $B play {bag} --delay 1 {play} >/dev/null 2>&1; wait $E; R=$?; kill -TERM $N; wait $N; echo \"echo=$R node=$?\"",
        b = bin(),
        log = log.display(),
        echo = echo.display(),
        bag = bag.display()
    );
    let (ok, text) = in_netns(&script);
    let read = |f: &Path| std::fs::read_to_string(f).unwrap_or_default();
    (ok, text, read(&log), read(&echo))
}

#[test]
fn node_plans_a_played_bag_and_publishes_the_grasp_plan() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let echo_out = dir.join("node-echo.yaml");
    let node_log = dir.join("node.log");
    // Remapped input topic, renamed node in a namespace, a parameter on the command line.
    let script = format!(
        "B={b}; \
         $B node --ros-args -r __node:=planner -r __ns:=/arm -r /striper/view_a/points:=/cam_a/points -p pair_tolerance:=0.05 > {log} 2>&1 & N=$!; \
         $B echo /arm/planner/grasp_plan --count 2 --timeout 60 > {echo} & E=$!; \
         $B echo /rosout --type rcl_interfaces/msg/Log --count 3 --timeout 60 > {rosout} & L=$!; \
         sleep 2; \
         $B play {bag} --delay 1 >/dev/null 2>&1; \
         wait $E; R=$?; wait $L; kill -INT $N; wait $N; NR=$?; echo \"echo=$R node=$NR\"",
        b = bin(),
        log = node_log.display(),
        echo = echo_out.display(),
        rosout = dir.join("rosout.yaml").display(),
        bag = dir.join("remapped.mcap").display(),
    );
    // The shipped cuboid bag with view a on the remapped topic.
    let msgs =
        preshape_ros::bag::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/cuboid.mcap"))
            .unwrap();
    let msgs_count = msgs.len();
    let mut w = preshape_ros::bag::BagWriter::create(&dir.join("remapped.mcap")).unwrap();
    for mut m in msgs {
        if m.topic == "/striper/view_a/points" {
            m.topic = "/cam_a/points".into();
        }
        w.write_raw(&m).unwrap();
    }
    w.finish().unwrap();
    let (ok, text) = in_netns(&script);
    let log = std::fs::read_to_string(&node_log).unwrap_or_default();
    assert!(
        ok && text.contains("echo=0 node=0"),
        "{text}\nnode log:\n{log}"
    );
    assert!(log.contains("node /arm/planner"), "{log}");
    // The last line tallies every plan, whatever the once-a-second limit kept back.
    // Every pair of the bag arrived; the echo saw two plans, the last may still have been
    // planning when the node was stopped.
    let pairs = (msgs_count - 1) / 2;
    let last = log
        .lines()
        .find_map(|l| l.strip_prefix("[preshape] shutting down: "))
        .unwrap_or_else(|| panic!("no farewell line: {log}"));
    let tally = format!(" plans published, {pairs} pairs, 0 rejected");
    let published: u64 = last
        .strip_suffix(&tally)
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{last} (wanted …{tally})"));
    assert!((2..=pairs as u64).contains(&published), "{last}");
    let docs = yaml_docs(&std::fs::read_to_string(&echo_out).unwrap());
    assert_eq!(docs.len(), 2, "{log}");
    // The node's log lines reach /rosout too, under its name.
    let rosout = std::fs::read_to_string(dir.join("rosout.yaml")).unwrap();
    assert!(
        rosout.contains("name: planner") && rosout.contains("plan 1 of 1 pairs"),
        "{rosout}"
    );
    for d in docs {
        assert_eq!(d["header"]["frame_id"], "world");
        // The cuboid: its four side faces, seen two per view, give 4 opposed pairs and no
        // 3-feature set; each pair grasps with P1 and P2, from above and from the four sides.
        assert_eq!(d["two_feature_sets"], 4);
        assert_eq!(d["three_feature_sets"], 0);
        let grasps = d["grasps"].as_sequence().unwrap();
        assert_eq!(grasps.len(), 24);
        for g in grasps {
            assert!(g["min_friction_coefficient"].as_f64().unwrap() < 1e-3);
            let a = g["aperture"].as_f64().unwrap();
            assert!(
                (a - 0.066).abs() < 0.002 || (a - 0.086).abs() < 0.002,
                "aperture {a}"
            );
            assert_eq!(
                g["grasp_posture"]["joint_names"]
                    .as_sequence()
                    .unwrap()
                    .len(),
                11
            );
        }
    }
}

#[test]
fn node_refuses_bad_clouds_and_bad_arguments_and_keeps_serving() {
    // A declared parameter with a bad value and an unknown ROS argument: a clear error, exit
    // code 1. (A misspelt name is an override the node does not declare: a warning, below.)
    for (args, says) in [
        (["-p", "pair_tolerance:=0.0"], "pair_tolerance"),
        (["--log-level", "loud"], "log level"),
    ] {
        let out = Command::new(bin())
            .args(["node", "--ros-args"])
            .args(args)
            .env("ROS_LOCALHOST_ONLY", "1")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(says), "{err}");
    }
    let out = Command::new(bin())
        .args(["node"])
        .env("ROS_DOMAIN_ID", "999")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("ROS_DOMAIN_ID=999"));

    // A malformed cloud first, then the good bag: the node logs the reason and still plans.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let bad_bag = dir.join("bad-first.mcap");
    let good =
        preshape_ros::bag::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/prism.mcap"))
            .unwrap();
    let mut w = preshape_ros::bag::BagWriter::create(&bad_bag).unwrap();
    let first_cloud = good
        .iter()
        .find(|m| m.topic == "/striper/view_a/points")
        .unwrap();
    let mut c: preshape_ros::wire::msgs::sensor_msgs::msg::PointCloud2 =
        preshape_ros::wire::msgs::decode(&first_cloud.data).unwrap();
    c.is_bigendian = true;
    c.header.stamp.sec -= 1;
    w.write(
        "/striper/view_a/points",
        first_cloud.log_time - 300_000_000,
        &c,
    )
    .unwrap();
    // The same bad transform twice on /tf (a zero quaternion): refused, and logged once.
    let bogus = crate::common::zero_rotation_tf("world", "bogus", c.header.stamp.clone());
    for k in 0..2 {
        w.write("/tf", first_cloud.log_time - 200_000_000 + k, &bogus)
            .unwrap();
    }
    for m in &good {
        w.write_raw(m).unwrap();
    }
    w.finish().unwrap();
    let (ok, text, log, echo) = node_plans_played(
        "node-bad",
        "node --ros-args -p pair_tolerence:=1",
        &bad_bag,
        "",
        1,
    );
    assert!(ok && text.contains("echo=0 node=0"), "{text}\n{log}");
    assert!(
        log.contains("ignoring overrides of parameters the node does not declare: pair_tolerence"),
        "{log}"
    );
    assert!(log.contains("big-endian clouds are not supported"), "{log}");
    assert_eq!(
        log.matches("/tf: transform world -> bogus refused").count(),
        1,
        "{log}"
    );
    assert_eq!(yaml_docs(&echo).len(), 1);
}

#[test]
fn shipped_node_parameter_file_is_valid_and_applies() {
    let ros = preshape_ros::node::args::parse(&[
        "--ros-args".into(),
        "--params-file".into(),
        concat!(env!("CARGO_MANIFEST_DIR"), "/config/node.yaml").into(),
        "-p".into(),
        "hand.leeway:=0.004".into(),
    ])
    .unwrap();
    let c = preshape_ros::node::configure(&ros, "preshape").unwrap();
    let (name, ns, p) = (c.name, c.namespace, c.params);
    assert_eq!((name.as_str(), ns.as_str()), ("preshape", "/"));
    assert!(
        c.ignored.is_empty(),
        "config/node.yaml names undeclared {:?}",
        c.ignored
    );
    assert_eq!(p.planning_frame, "world");
    assert_eq!(p.hand.leeway, 0.004);
    assert_eq!(p.hand.fingertip_radius, 0.008);
    assert_eq!(p.segmentation.window, 7);
    let mut d = preshape_ros::node::NodeParams::default();
    d.hand.leeway = 0.004;
    assert_eq!(
        serde_json::to_value(&p).unwrap(),
        serde_json::to_value(&d).unwrap(),
        "config/node.yaml lists the defaults"
    );
}

#[test]
fn record_captures_what_play_publishes() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let rec = dir.join("recorded.mcap");
    // The shipped cuboid bag plus a message of a type the node itself never uses: play and
    // record know every type under msg/.
    let src = dir.join("cuboid-and-pose.mcap");
    {
        use preshape_ros::wire::msgs::geometry_msgs::msg::{Point, Pose, PoseStamped, Quaternion};
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/cuboid.mcap");
        let mut w = preshape_ros::bag::BagWriter::create(&src).unwrap();
        let msgs = preshape_ros::bag::read(&shipped).unwrap();
        for m in &msgs {
            w.write_raw(m).unwrap();
        }
        let mut pose = PoseStamped::default();
        pose.header.frame_id = "world".into();
        pose.pose = Pose {
            position: Point {
                x: 0.1,
                y: -0.2,
                z: 0.3,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        };
        let t = msgs.last().unwrap().log_time + 1;
        w.write("/target_pose", t, &pose).unwrap();
        w.finish().unwrap();
    }
    let script = format!(
        "B={b}; $B record {rec} --topics /tf_static /striper/view_a/points /striper/view_b/points \
         /target_pose:=geometry_msgs/msg/PoseStamped --duration 12 & R=$!; \
         sleep 2; $B play {src} --delay 1 >/dev/null 2>&1; kill -INT $R; wait $R; echo \"record=$?\"",
        b = bin(),
        rec = rec.display(),
        src = src.display()
    );
    let (ok, text) = in_netns(&script);
    assert!(ok && text.contains("record=0"), "{text}");
    let original = preshape_ros::bag::read(&src).unwrap();
    let recorded = preshape_ros::bag::read(&rec).unwrap();
    assert_eq!(recorded.len(), original.len(), "{text}");
    // Every message arrives with the same content, and the schemas are the ones rosbag2 writes.
    for m in &original {
        let r = recorded
            .iter()
            .find(|r| r.topic == m.topic && r.data == m.data);
        let r = r.unwrap_or_else(|| panic!("{} message not recorded identically", m.topic));
        assert_eq!(r.schema_name, m.schema_name);
        assert_eq!(r.schema_encoding, "ros2msg");
    }
}

#[test]
fn parameters_are_visible_through_the_parameter_services() {
    let script = format!(
        "B={b}; $B node --ros-args -r __ns:=/arm -p hand.leeway:=0.004 >/dev/null 2>&1 & N=$!; sleep 1; \
         $B param /arm/preshape --timeout 20; $B param /arm/preshape hand.leeway planning_frame segmentation.window --timeout 20; \
         kill -INT $N; wait $N",
        b = bin()
    );
    let (ok, text) = in_netns(&script);
    assert!(ok, "{text}");
    for name in [
        "planning_frame",
        "pair_tolerance",
        "hand.link_lengths",
        "planner.max_friction_coefficient",
        "segmentation.window",
    ] {
        assert!(
            text.lines().any(|l| l == name),
            "{name} not listed:\n{text}"
        );
    }
    assert!(text.contains("hand.leeway: Double(0.004)"), "{text}");
    assert!(text.contains("planning_frame: String(\"world\")"), "{text}");
    assert!(text.contains("segmentation.window: Integer(7)"), "{text}");
}

#[test]
fn a_far_future_pair_and_time_going_back_do_not_blind_the_node() {
    // A pair stamped 2^31 − 1 s first (refused: far ahead of the node's clock), then the prism
    // bag's three pairs, then the same three again, stamps unchanged (the bag looped: time goes
    // back 2 s, which clears the pairing state). Every one of the six good pairs is planned.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let bag = dir.join("time-jumps.mcap");
    let good =
        preshape_ros::bag::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/prism.mcap"))
            .unwrap();
    let clouds: Vec<&preshape_ros::bag::BagMessage> = good
        .iter()
        .filter(|m| m.topic.ends_with("/points"))
        .collect();
    let t0 = clouds[0].log_time;
    let span = clouds.last().unwrap().log_time - t0;
    let mut w = preshape_ros::bag::BagWriter::create(&bag).unwrap();
    for m in good.iter().filter(|m| m.topic == "/tf_static") {
        w.write_raw(m).unwrap();
    }
    for m in &clouds[..2] {
        let mut c: preshape_ros::wire::msgs::sensor_msgs::msg::PointCloud2 =
            preshape_ros::wire::msgs::decode(&m.data).unwrap();
        c.header.stamp.sec = i32::MAX;
        w.write(&m.topic, t0 - 500_000_000, &c).unwrap();
    }
    for m in &clouds {
        w.write_raw(m).unwrap();
    }
    for m in &clouds {
        let mut again = (*m).clone();
        again.log_time += span + 1_000_000_000;
        again.publish_time = again.log_time;
        w.write_raw(&again).unwrap();
    }
    w.finish().unwrap();
    let (ok, text, log, echo) = node_plans_played("node-time", "node", &bag, "", 6);
    assert!(ok && text.contains("echo=0 node=0"), "{text}\n{log}");
    assert!(log.contains("after its arrival"), "{log}");
    assert!(log.contains("time jumped back"), "{log}");
    assert!(!log.contains("out of order"), "{log}");
    assert_eq!(yaml_docs(&echo).len(), 6);
}

#[test]
fn the_best_grasp_is_published_as_joint_states_and_a_tf_frame_when_asked() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let out = |n: &str| dir.join(format!("best-{n}.yaml"));
    let script = format!(
        "B={b}; \
         $B node --ros-args -p publish_best_grasp_joints:=true -p publish_best_grasp_tf:=true > {log} 2>&1 & N=$!; \
         $B echo /preshape/grasp_plan --count 1 --timeout 60 > {plan} & P=$!; \
         $B echo /preshape/best_grasp/joint_states --count 1 --timeout 60 > {joints} & J=$!; \
         $B echo /tf --count 1 --timeout 60 > {tf} & T=$!; \
         sleep 2; \
         $B play bags/cuboid.mcap --delay 1 >/dev/null 2>&1; \
         wait $P; RP=$?; wait $J; RJ=$?; wait $T; RT=$?; kill -INT $N; wait $N; NR=$?; \
         echo \"plan=$RP joints=$RJ tf=$RT node=$NR\"",
        b = bin(),
        log = out("node").display(),
        plan = out("plan").display(),
        joints = out("joints").display(),
        tf = out("tf").display(),
    );
    let (ok, text) = in_netns(&script);
    let log = std::fs::read_to_string(out("node")).unwrap_or_default();
    assert!(
        ok && text.contains("plan=0 joints=0 tf=0 node=0"),
        "{text}\nnode log:\n{log}"
    );
    let plan = &yaml_docs(&std::fs::read_to_string(out("plan")).unwrap())[0];
    let joints = &yaml_docs(&std::fs::read_to_string(out("joints")).unwrap())[0];
    let tf = &yaml_docs(&std::fs::read_to_string(out("tf")).unwrap())[0];
    // The first pair's best grasp: its preshape joint by joint, its wrist as the frame. (Every
    // pair of the shipped bag plans the same grasps, so the first of each stream agree.)
    let best = &plan["grasps"][0];
    let names: Vec<&str> = joints["name"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(names, preshape_core::hand::JOINT_NAMES.to_vec());
    let want = best["pre_grasp_posture"]["points"][0]["positions"]
        .as_sequence()
        .unwrap();
    let got = joints["position"].as_sequence().unwrap();
    for (a, b) in want.iter().zip(got) {
        assert!(
            (a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-4,
            "{want:?} vs {got:?}"
        );
    }
    let t = &tf["transforms"][0];
    assert_eq!(t["child_frame_id"], "preshape/best_grasp");
    assert_eq!(t["header"]["frame_id"], "world");
    for k in ["x", "y", "z"] {
        let a = t["transform"]["translation"][k].as_f64().unwrap();
        let b = best["wrist_pose"]["pose"]["position"][k].as_f64().unwrap();
        assert!((a - b).abs() < 1e-4, "{k}: {a} vs {b}");
    }
}

#[test]
fn play_ends_with_an_error_when_its_bag_is_cut_underfoot() {
    // Issue 33: another process cuts the bag to a third while play publishes it in real time
    // (60 frames, 6 s). play reads through BagReader's bounded buffer, as replay and bag
    // recover do (tests/integration/bags.rs): it ends with exit 1 and the error naming the
    // last message it read, not with SIGBUS (exit 135) as a memory-mapped reader did.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("play-underfoot");
    std::fs::create_dir_all(&dir).unwrap();
    let bag = dir.join("b60.mcap");
    let made = Command::new(bin())
        .args(["simulate", "--frames", "60", "--bag"])
        .arg(&bag)
        .output()
        .unwrap();
    assert!(made.status.success(), "{made:?}");
    let size = std::fs::metadata(&bag).unwrap().len();
    let script = format!(
        "{b} play {bag} > {log} 2>&1 & P=$!; sleep 1.5; truncate -s {cut} {bag}; \
         wait $P; echo \"play=$?\"; cat {log}",
        b = bin(),
        bag = bag.display(),
        log = dir.join("play.log").display(),
        cut = size / 3,
    );
    let (_, text) = in_netns(&script);
    assert!(text.contains("play=1"), "{text}");
    assert!(text.contains("truncated after message"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn with_use_sim_time_a_bag_from_another_time_plans_by_its_clock() {
    // The prism bag moved ten years ahead (stamps and log times): on the wall clock every pair
    // would be refused as far ahead; with use_sim_time and `play --clock` each plans, stamped
    // as recorded. A params file also names a key the node does not declare, as launch files
    // shared between nodes do.
    const SHIFT: u64 = 10 * 365 * 86_400 * 1_000_000_000;
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let bag = dir.join("ten-years-ahead.mcap");
    let good =
        preshape_ros::bag::read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/prism.mcap"))
            .unwrap();
    let mut w = preshape_ros::bag::BagWriter::create(&bag).unwrap();
    let mut stamps = Vec::new();
    for m in &good {
        if !m.topic.ends_with("/points") {
            let mut moved = m.clone();
            moved.log_time += SHIFT;
            moved.publish_time = moved.log_time;
            w.write_raw(&moved).unwrap();
            continue;
        }
        let mut c: preshape_ros::wire::msgs::sensor_msgs::msg::PointCloud2 =
            preshape_ros::wire::msgs::decode(&m.data).unwrap();
        let ns = c.header.stamp.as_nanos() as u64 + SHIFT;
        c.header.stamp.sec = (ns / 1_000_000_000) as i32;
        stamps.push(c.header.stamp.sec);
        w.write(&m.topic, m.log_time + SHIFT, &c).unwrap();
    }
    w.finish().unwrap();
    let params = dir.join("sim-time.yaml");
    std::fs::write(
        &params,
        "/**:\n  ros__parameters:\n    use_sim_time: true\n    controller_frequency: 20.0\n",
    )
    .unwrap();
    let node = format!("node --ros-args --params-file {}", params.display());
    let (ok, text, log, echo) = node_plans_played("node-sim-time", &node, &bag, "--clock 100", 3);
    assert!(ok && text.contains("echo=0 node=0"), "{text}\n{log}");
    assert!(
        log.contains(
            "ignoring overrides of parameters the node does not declare: controller_frequency"
        ),
        "{log}"
    );
    assert!(log.contains("/clock: simulated time starts at"), "{log}");
    assert!(!log.contains("after its arrival"), "{log}");
    let plans = yaml_docs(&echo);
    assert_eq!(plans.len(), 3);
    for p in &plans {
        let sec = p["header"]["stamp"]["sec"].as_i64().unwrap();
        assert!(
            stamps.contains(&(sec as i32)),
            "plan stamped {sec}, recorded {stamps:?}"
        );
        assert!(!p["grasps"].as_sequence().unwrap().is_empty());
    }
}

#[test]
fn a_live_parameter_set_changes_the_next_plans_and_is_announced() {
    // The polyhedron's plans hold side approaches (ids ending in -sideN) by default. After
    // `param planner.side_approaches:=0` none may: the hand then comes from above only. A set
    // of a fixed parameter, a wrong type and a bad value are refused with their reasons.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let (log, before, after, events, answers) = (
        dir.join("node-live.log"),
        dir.join("node-live-before.yaml"),
        dir.join("node-live-after.yaml"),
        dir.join("node-live-events.yaml"),
        dir.join("node-live-param.txt"),
    );
    let script = format!(
        "B={b}; $B node > {log} 2>&1 & N=$!; sleep 2; \
         $B echo /preshape/grasp_plan --count 3 --timeout 60 > {before} & E=$!; sleep 1; \
         $B play {bag} --delay 1 >/dev/null 2>&1; wait $E; R1=$?; \
         $B echo /parameter_events --count 20 --timeout 15 > {events} 2>/dev/null & P=$!; sleep 1; \
         $B param /preshape planner.side_approaches:=0 > {answers} 2>&1; S1=$?; \
         $B param /preshape planner.side_approaches >> {answers} 2>&1; \
         $B param /preshape mode:=on_request >> {answers} 2>&1; S2=$?; \
         $B param /preshape planner.edge_margin:=1 >> {answers} 2>&1; S3=$?; \
         $B param /preshape segmentation.decimation:=9 >> {answers} 2>&1; S4=$?; \
         $B echo /preshape/grasp_plan --count 3 --timeout 60 > {after} & E=$!; sleep 1; \
         $B play {bag} --delay 1 >/dev/null 2>&1; wait $E; R2=$?; wait $P; \
         kill -TERM $N; wait $N; echo \"plans=$R1,$R2 sets=$S1,$S2,$S3,$S4 node=$?\"",
        b = bin(),
        log = log.display(),
        before = before.display(),
        after = after.display(),
        events = events.display(),
        answers = answers.display(),
        bag = concat!(env!("CARGO_MANIFEST_DIR"), "/bags/polyhedron.mcap"),
    );
    let (ok, text) = in_netns(&script);
    let log = std::fs::read_to_string(&log).unwrap_or_default();
    let answers = std::fs::read_to_string(&answers).unwrap_or_default();
    assert!(
        ok && text.contains("plans=0,0 sets=0,1,1,1 node=0"),
        "{text}\n{answers}\n{log}"
    );
    assert!(
        answers.contains("planner.side_approaches: set"),
        "{answers}"
    );
    assert!(
        answers.contains("planner.side_approaches: Integer(0)"),
        "{answers}"
    );
    assert!(
        answers.contains("mode is fixed while the node runs"),
        "{answers}"
    );
    assert!(
        answers.contains("is a double: a integer cannot set it"),
        "{answers}"
    );
    assert!(answers.contains("segmentation.decimation = 9"), "{answers}");
    let ids = |file: &Path| -> Vec<Vec<String>> {
        yaml_docs(&std::fs::read_to_string(file).unwrap())
            .iter()
            .map(|p| {
                p["grasps"]
                    .as_sequence()
                    .unwrap()
                    .iter()
                    .map(|g| g["id"].as_str().unwrap().to_string())
                    .collect()
            })
            .collect()
    };
    let (b, a) = (ids(&before), ids(&after));
    assert_eq!((b.len(), a.len()), (3, 3));
    assert!(
        b.iter().all(|p| p.iter().any(|id| id.contains("-side"))),
        "{b:?}"
    );
    assert!(
        a.iter()
            .all(|p| !p.is_empty() && p.iter().all(|id| !id.contains("-side"))),
        "{a:?}"
    );
    let events = std::fs::read_to_string(&events).unwrap_or_default();
    assert!(
        events.contains("planner.side_approaches") && events.contains("/preshape"),
        "{events}"
    );
    assert!(
        log.contains("parameters set, applied from the next pair: planner.side_approaches"),
        "{log}"
    );
}
