//! ROS 2 command-line conventions: `--ros-args -r from:=to -r __node:=name -r __ns:=/ns
//! -p name:=value --params-file FILE`, and ROS 2 parameter-file YAML. Pure: text in, data out.

use crate::RosError;
use serde_yaml_ng::{Mapping, Value};

/// What `--ros-args` said.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `-r __node:=NAME`.
    pub node_name: Option<String>,
    /// `-r __ns:=NS`.
    pub namespace: Option<String>,
    /// (from, to) topic remappings, in order.
    pub remaps: Vec<(String, String)>,
    /// `-p` parameters, dotted names, YAML values.
    pub params: Vec<(String, Value)>,
    /// `--params-file FILE`s, in order.
    pub params_files: Vec<String>,
    /// `--enclave NAME`: the SROS2 enclave (ROS_SECURITY_ENCLAVE_OVERRIDE wins).
    pub enclave: Option<String>,
    /// `--log-level` and the `--enable-*`/`--disable-*-logs` switches.
    pub logging: Logging,
}

/// Where the node's log lines go and from which level, as rcl's logging arguments say.
#[derive(Debug, Clone, PartialEq)]
pub struct Logging {
    /// `--log-level LEVEL` (every logger) or `--log-level NAME:=LEVEL` (one logger: the node's
    /// own name, dots for slashes, counts; others are recorded and left alone).
    pub level: LogLevel,
    /// `--log-level NAME:=LEVEL` for loggers that are not the node's, in order.
    pub other_levels: Vec<(String, LogLevel)>,
    /// `--disable-rosout-logs`: nothing on `/rosout`.
    pub rosout: bool,
    /// `--disable-stdout-logs`: nothing on the terminal (rcl's console output, on stderr).
    pub stdout: bool,
}

impl Default for Logging {
    fn default() -> Self {
        Logging {
            level: LogLevel::Info,
            other_levels: Vec::new(),
            rosout: true,
            stdout: true,
        }
    }
}

pub use ros2_client::ros2::LogLevel;

/// A severity as rcl spells it, any case.
fn log_level(text: &str) -> Result<LogLevel, RosError> {
    match text.to_ascii_lowercase().as_str() {
        "debug" => Ok(LogLevel::Debug),
        "info" => Ok(LogLevel::Info),
        "warn" | "warning" => Ok(LogLevel::Warn),
        "error" => Ok(LogLevel::Error),
        "fatal" => Ok(LogLevel::Fatal),
        _ => Err(bad(format!(
            "log level {text:?}: one of debug, info, warn, error, fatal"
        ))),
    }
}

/// ROS arguments or a parameter file that do not say what they must, with the reason.
fn bad(why: impl Into<String>) -> RosError {
    RosError::Args(why.into())
}

/// Parses the arguments after `--ros-args` (up to a lone `--`).
pub fn parse(args: &[String]) -> Result<RosArgs, RosError> {
    let mut r = RosArgs::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--ros-args" => {}
            "--" => break,
            "-r" | "--remap" => {
                let v = it.next().ok_or_else(|| bad("-r needs from:=to"))?;
                let (from, to) = v
                    .split_once(":=")
                    .ok_or_else(|| bad(format!("remapping {v:?} is not from:=to")))?;
                match from {
                    "__node" | "__name" => r.node_name = Some(to.to_string()),
                    "__ns" => r.namespace = Some(to.to_string()),
                    _ => r.remaps.push((from.to_string(), to.to_string())),
                }
            }
            "-p" | "--param" => {
                let v = it.next().ok_or_else(|| bad("-p needs name:=value"))?;
                let (name, value) = v
                    .split_once(":=")
                    .ok_or_else(|| bad(format!("parameter {v:?} is not name:=value")))?;
                let value: Value = serde_yaml_ng::from_str(value)
                    .map_err(|e| bad(format!("parameter {name}: {e}")))?;
                r.params.push((name.to_string(), value));
            }
            "--params-file" => r.params_files.push(
                it.next()
                    .ok_or_else(|| bad("--params-file needs a file"))?
                    .clone(),
            ),
            "--enclave" | "-e" => {
                r.enclave = Some(
                    it.next()
                        .ok_or_else(|| bad("--enclave needs a name"))?
                        .clone(),
                );
            }
            "--log-level" => {
                let v = it.next().ok_or_else(|| bad("--log-level needs a level"))?;
                match v.split_once(":=") {
                    Some((name, level)) => r
                        .logging
                        .other_levels
                        .push((name.into(), log_level(level)?)),
                    None => r.logging.level = log_level(v)?,
                }
            }
            "--enable-rosout-logs" | "--disable-rosout-logs" => {
                r.logging.rosout = a.starts_with("--enable")
            }
            "--enable-stdout-logs" | "--disable-stdout-logs" => {
                r.logging.stdout = a.starts_with("--enable")
            }
            // rcl's log files through log4cxx or spdlog: preshape writes none, so there is
            // nothing to switch.
            "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
            other => return Err(bad(format!("unknown ROS argument {other:?}"))),
        }
    }
    Ok(r)
}

/// The `ros__parameters` of a parameter file that apply to the node `/ns/name` (wildcard `/**`
/// first, then the node's own entries, later overriding earlier).
pub fn node_parameters(text: &str, namespace: &str, name: &str) -> Result<Mapping, RosError> {
    let doc: Value =
        serde_yaml_ng::from_str(text).map_err(|e| bad(format!("parameter file: {e}")))?;
    let Value::Mapping(top) = doc else {
        return Err(bad(
            "parameter file: the top level must be a mapping of node names",
        ));
    };
    let full = format!("{}/{}", namespace.trim_end_matches('/'), name);
    let mut out = Mapping::new();
    for key in ["/**", name, full.as_str(), full.trim_start_matches('/')] {
        if let Some(Value::Mapping(node)) = top.get(key) {
            if let Some(Value::Mapping(p)) = node.get("ros__parameters") {
                merge(&mut out, p);
            }
        }
    }
    Ok(out)
}

fn merge(into: &mut Mapping, from: &Mapping) {
    for (k, v) in from {
        match (into.get_mut(k), v) {
            (Some(Value::Mapping(a)), Value::Mapping(b)) => merge(a, b),
            _ => {
                into.insert(k.clone(), v.clone());
            }
        }
    }
}

/// Sets a dotted parameter (`hand.fingertip_radius`) in a nested mapping.
pub fn set_dotted(params: &mut Mapping, name: &str, value: Value) {
    let mut parts: Vec<&str> = name.split('.').collect();
    let last = parts.pop().expect("split gives one part");
    let mut m = params;
    for p in parts {
        let key = Value::String(p.into());
        if !matches!(m.get(&key), Some(Value::Mapping(_))) {
            m.insert(key.clone(), Value::Mapping(Mapping::new()));
        }
        m = match m.get_mut(&key) {
            Some(Value::Mapping(inner)) => inner,
            _ => unreachable!("just inserted a mapping"),
        };
    }
    m.insert(Value::String(last.into()), value);
}

/// Resolves a topic name for node `/ns/name`: `~/x` is private, a relative name joins the
/// namespace; remappings apply to the resolved name (their `from` resolved the same way).
pub fn resolve(topic: &str, namespace: &str, name: &str, remaps: &[(String, String)]) -> String {
    let ns = if namespace.starts_with('/') {
        namespace.to_string()
    } else {
        format!("/{namespace}")
    };
    let ns = ns.trim_end_matches('/');
    let base = |t: &str| -> String {
        if let Some(rest) = t.strip_prefix("~/") {
            format!("{ns}/{name}/{rest}")
        } else if t.starts_with('/') {
            t.to_string()
        } else {
            format!("{ns}/{t}")
        }
    };
    let resolved = base(topic);
    for (from, to) in remaps {
        if base(from) == resolved {
            return base(to);
        }
    }
    resolved
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn parses_ros_args_and_resolves_names() {
        let r = parse(&s(&[
            "--ros-args",
            "-r",
            "__node:=planner",
            "-r",
            "__ns:=/arm",
            "-r",
            "/striper/view_a/points:=/cam_a/points",
            "-p",
            "pair_tolerance:=0.1",
            "-p",
            "hand.leeway:=0.004",
            "--params-file",
            "f.yaml",
        ]))
        .unwrap();
        assert_eq!(r.node_name.as_deref(), Some("planner"));
        assert_eq!(r.namespace.as_deref(), Some("/arm"));
        assert_eq!(r.params[0], ("pair_tolerance".into(), Value::from(0.1)));
        assert_eq!(r.params_files, vec!["f.yaml".to_string()]);
        assert_eq!(
            resolve("~/grasp_plan", "/arm", "planner", &r.remaps),
            "/arm/planner/grasp_plan"
        );
        assert_eq!(
            resolve("/striper/view_a/points", "/arm", "planner", &r.remaps),
            "/cam_a/points"
        );
        assert_eq!(resolve("points", "/", "planner", &[]), "/points");
        assert!(parse(&s(&["--ros-args", "-r", "nonsense"])).is_err());
        assert!(parse(&s(&["--ros-args", "--bogus"])).is_err());
    }

    #[test]
    fn logging_arguments_are_read_as_rcl_reads_them() {
        assert_eq!(
            parse(&s(&["--ros-args"])).unwrap().logging,
            Logging::default()
        );
        let r = parse(&s(&[
            "--ros-args",
            "--log-level",
            "WARN",
            "--log-level",
            "rcl:=debug",
            "--disable-rosout-logs",
            "--disable-stdout-logs",
            "--disable-external-lib-logs",
        ]))
        .unwrap();
        assert_eq!(r.logging.level, LogLevel::Warn);
        assert_eq!(
            r.logging.other_levels,
            vec![("rcl".into(), LogLevel::Debug)]
        );
        assert!(!r.logging.rosout && !r.logging.stdout);
        let e = parse(&s(&["--ros-args", "--log-level", "loud"])).unwrap_err();
        assert!(e.to_string().contains("one of debug"), "{e}");
        assert!(parse(&s(&["--ros-args", "--log-level"])).is_err());
    }

    #[test]
    fn parameter_files_merge_wildcard_and_node_entries() {
        let text = "/**:\n  ros__parameters:\n    planning_frame: base\n    hand: {leeway: 0.004}\nplanner:\n  ros__parameters:\n    hand: {fingertip_radius: 0.009}\n";
        let mut p = node_parameters(text, "/", "planner").unwrap();
        assert_eq!(p.get("planning_frame"), Some(&Value::from("base")));
        set_dotted(
            &mut p,
            "hand.link_lengths",
            serde_yaml_ng::from_str("[0.05, 0.03, 0.02]").unwrap(),
        );
        let hand = p.get("hand").unwrap();
        assert_eq!(hand.get("leeway"), Some(&Value::from(0.004)));
        assert_eq!(hand.get("fingertip_radius"), Some(&Value::from(0.009)));
        assert!(hand.get("link_lengths").is_some());
        assert!(node_parameters("- a list", "/", "x").is_err());
    }
}
