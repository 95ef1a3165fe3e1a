//! The command-line tools that speak DDS as the ROS 2 CLI does: `play`, `echo`, `record`,
//! `param`. Each makes its own node on its own participant.

pub use echo::{echo, to_yaml};
pub use param::param;
pub use play::play;
pub use record::record;

// `with_known_type!(name, T => body, otherwise)`: the message types `play`, `echo` and `record`
// know, by ROS 2 type name; build.rs writes one arm per type under msg/.
include!(concat!(env!("OUT_DIR"), "/known_types.rs"));

use crate::RosError;

mod echo;
mod param;
mod play;
mod record;

/// The longest wait or run a tool takes: 30 days.
pub const MAX_SECONDS: f64 = 30.0 * 86400.0;

/// A tool option's seconds as a Duration: finite and in [0, MAX_SECONDS], or the reason.
fn seconds(
    tool: &'static str,
    option: &'static str,
    value: f64,
) -> Result<std::time::Duration, RosError> {
    if value.is_finite() && (0.0..=MAX_SECONDS).contains(&value) {
        Ok(std::time::Duration::from_secs_f64(value))
    } else {
        Err(RosError::BadValue {
            tool,
            option,
            value,
            why: format!("must be a finite number of seconds in [0, {MAX_SECONDS}]"),
        })
    }
}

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
