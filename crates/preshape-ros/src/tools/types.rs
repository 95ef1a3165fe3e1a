//! The message types the tools know: the one a topic's name suggests, and (tested here) the
//! dispatch by type name that build.rs writes for every type under msg/.

/// The type of a topic by its usual name (what `echo` and `record` assume when not told).
pub fn guess_type(topic: &str) -> &'static str {
    if topic.ends_with("grasp_plan") {
        "preshape_msgs/msg/GraspPlan"
    } else if topic.ends_with("markers") {
        "visualization_msgs/msg/MarkerArray"
    } else if topic.ends_with("joint_states") {
        "sensor_msgs/msg/JointState"
    } else if topic.starts_with("/tf") {
        "tf2_msgs/msg/TFMessage"
    } else if topic == "/parameter_events" {
        "rcl_interfaces/msg/ParameterEvent"
    } else if topic == "/rosout" {
        "rcl_interfaces/msg/Log"
    } else if topic == "/clock" {
        "rosgraph_msgs/msg/Clock"
    } else {
        "sensor_msgs/msg/PointCloud2"
    }
}

#[cfg(test)]
mod tests {
    use crate::wire::msgs::RosMessage;

    #[test]
    fn every_message_file_names_a_type_play_echo_and_record_know() {
        // Type names from the .msg files themselves, not from the generated code.
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../msg");
        let mut names = Vec::new();
        let mut add = |dir: std::path::PathBuf, pkg: &str| {
            for e in std::fs::read_dir(dir).unwrap() {
                let p = e.unwrap().path();
                if p.extension().is_some_and(|x| x == "msg") {
                    let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
                    names.push(format!("{pkg}/msg/{stem}"));
                }
            }
        };
        add(root.join("msg"), "preshape_msgs");
        for e in std::fs::read_dir(root.join("standard")).unwrap() {
            let p = e.unwrap().path();
            if !p.is_dir() {
                continue;
            }
            let pkg = p.file_name().unwrap().to_string_lossy().into_owned();
            add(p, &pkg);
        }
        assert!(names.len() >= 27, "{names:?}");
        for name in &names {
            let resolved: Option<&str> =
                with_known_type!(name.as_str(), T => Some(<T as RosMessage>::TYPE_NAME), None);
            assert_eq!(resolved, Some(name.as_str()));
        }
        let unknown: Option<&str> = with_known_type!("nav_msgs/msg/Odometry", T => Some(<T as RosMessage>::TYPE_NAME), None);
        assert_eq!(unknown, None);
    }
}
