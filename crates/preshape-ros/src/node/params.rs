//! The node's parameters: ROS 2 parameter names (nested maps as dotted names), read from
//! `--params-file` YAML and `-p name:=value`, checked, and declared to the parameter services.

use crate::node::args::{self, RosArgs};
use crate::session::SessionConfig;
use crate::wire::moveit::GraspExport;
use crate::RosError;
use preshape_core::config::{PlannerConfig, PlannerParams};
use preshape_core::hand::HandModel;
use preshape_core::objects::ObjectParams;
use preshape_core::segmentation::SegmentationParams;
use preshape_core::ParamError;
use serde::Deserialize;

/// The node's parameters (ROS 2 parameter names; nested maps are dotted names).
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeParams {
    /// The frame plans are made in.
    pub planning_frame: String,
    /// The striper views' cloud topics (remappable like any topic).
    pub cloud_topics: Vec<String>,
    /// Depth cameras' sensor_msgs/Image topics (16UC1 mm or 32FC1 m), views after the cloud
    /// topics; each with its sensor_msgs/CameraInfo on the sibling `camera_info` topic.
    pub depth_topics: Vec<String>,
    /// Largest stamp difference within a pair, s.
    pub pair_tolerance: f64,
    /// Plan from one view when the other view's cloud comes too late to pair with it.
    pub plan_single_view: bool,
    /// Clouds with more points are refused.
    pub max_points: u64,
    /// Publish the best grasp's preshape as sensor_msgs/JointState on `~/best_grasp/joint_states`
    /// (for `robot_state_publisher` with `preshape urdf`'s hand).
    pub publish_best_grasp_joints: bool,
    /// Publish the best grasp's wrist pose on `/tf`, planning frame → `best_grasp_frame`.
    pub publish_best_grasp_tf: bool,
    /// The frame the best grasp's palm gets on `/tf` (the URDF's root link goes there).
    pub best_grasp_frame: String,
    /// When to plan: every pair as it comes, or only for a service call or an action goal.
    pub mode: Mode,
    /// `moveit_msgs/Grasp.post_grasp_retreat.desired_distance`: the lift off the support, m.
    pub retreat_distance: f64,
    /// `post_grasp_retreat.min_distance`, m.
    pub retreat_min_distance: f64,
    /// `moveit_msgs/Grasp.max_contact_force`, N (0: no limit).
    pub max_contact_force: f64,
    /// How the planning service and action put request ids on the wire: as the clients of the
    /// RMW the robot stack runs do.
    pub service_mapping: WireMapping,
    /// `hand.*`.
    pub hand: HandModel,
    /// `planner.*`.
    pub planner: PlannerParams,
    /// `segmentation.*`.
    pub segmentation: SegmentationParams,
    /// `objects.*`.
    pub objects: ObjectParams,
    /// Read time from `/clock` (rosgraph_msgs/Clock), as every ROS 2 node does when set: a
    /// replayed bag's stamps or a simulator's time, not the wall clock.
    pub use_sim_time: bool,
    /// A managed (lifecycle) node: it starts unconfigured and makes its endpoints, plans and
    /// publishes only as a lifecycle manager configures and activates it.
    pub managed: bool,
}

impl Default for NodeParams {
    fn default() -> Self {
        let s = SessionConfig::default();
        NodeParams {
            planning_frame: s.planning_frame,
            cloud_topics: s.cloud_topics,
            depth_topics: Vec::new(),
            pair_tolerance: s.pair_tolerance,
            plan_single_view: s.plan_single_view,
            max_points: s.max_points,
            publish_best_grasp_joints: false,
            publish_best_grasp_tf: false,
            best_grasp_frame: "preshape/best_grasp".into(),
            mode: Mode::Continuous,
            retreat_distance: GraspExport::default().retreat_distance,
            retreat_min_distance: GraspExport::default().retreat_min_distance,
            max_contact_force: GraspExport::default().max_contact_force,
            service_mapping: WireMapping::Enhanced,
            hand: HandModel::default(),
            planner: PlannerParams::default(),
            segmentation: SegmentationParams::default(),
            objects: ObjectParams::default(),
            use_sim_time: false,
            managed: false,
        }
    }
}

/// When the node plans.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Every pair as it arrives (a newer pair replaces one waiting); requests get the plan of
    /// the latest pair.
    Continuous,
    /// Only for a planning service call or action goal, on the latest pair (or the goal's
    /// cloud): the robot stack decides when CPU is spent.
    OnRequest,
}

/// The RPC-over-DDS mapping of services and actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WireMapping {
    /// The request id is the request sample's identity (rmw_fastrtps, Jazzy's default RMW;
    /// rmw_connextdds).
    Enhanced,
    /// A 16-byte request header in the payload (rmw_cyclonedds).
    Cyclone,
}

/// The node as its arguments configure it.
#[derive(Debug, Clone)]
pub struct Configured {
    /// The node's name.
    pub name: String,
    /// Its namespace.
    pub namespace: String,
    /// Its parameters.
    pub params: NodeParams,
    /// Overrides for parameters the node does not declare (dotted names), which it ignores
    /// as rclcpp does: a launch's shared `/**:` section names other nodes' parameters.
    pub ignored: Vec<String>,
}

/// Node name, namespace and parameters from `--ros-args` and parameter files.
pub fn configure(ros: &RosArgs, default_name: &str) -> Result<Configured, RosError> {
    let name = ros
        .node_name
        .clone()
        .unwrap_or_else(|| default_name.to_string());
    let ns = ros.namespace.clone().unwrap_or_else(|| "/".to_string());
    let mut map = serde_yaml_ng::Mapping::new();
    for f in &ros.params_files {
        let text =
            preshape_files::read_text(std::path::Path::new(f), preshape_files::MAX_TEXT_FILE)
                .map_err(|e| RosError::ParamsFile {
                    file: f.clone(),
                    reason: e.why,
                })?;
        let p = args::node_parameters(&text, &ns, &name).map_err(|e| RosError::ParamsFile {
            file: f.clone(),
            reason: e.to_string(),
        })?;
        for (k, v) in p {
            map.insert(k, v);
        }
    }
    for (k, v) in &ros.params {
        args::set_dotted(&mut map, k, v.clone());
    }
    let mut ignored = Vec::new();
    let map = declared_only(map, &declared_names(), "", &mut ignored);
    let params = checked(map)?;
    Ok(Configured {
        name,
        namespace: ns,
        params,
        ignored,
    })
}

/// Every parameter the node declares, dotted, with the maps that hold them.
fn declared_names() -> std::collections::HashSet<String> {
    fn walk(prefix: &str, v: &serde_yaml_ng::Value, out: &mut std::collections::HashSet<String>) {
        if !prefix.is_empty() {
            out.insert(prefix.to_string());
        }
        if let serde_yaml_ng::Value::Mapping(m) = v {
            for (k, v) in m {
                let key = k.as_str().unwrap_or_default();
                walk(&dotted(prefix, key), v, out);
            }
        }
    }
    let mut out = std::collections::HashSet::new();
    if let Ok(v) = serde_yaml_ng::to_value(NodeParams::default()) {
        walk("", &v, &mut out);
    }
    out
}

fn dotted(prefix: &str, key: &str) -> String {
    match prefix {
        "" => key.to_string(),
        _ => format!("{prefix}.{key}"),
    }
}

/// `map` without the overrides whose dotted names are not declared; those names go to
/// `ignored`. A declared map given as a value is kept for serde to refuse with the reason.
fn declared_only(
    map: serde_yaml_ng::Mapping,
    declared: &std::collections::HashSet<String>,
    prefix: &str,
    ignored: &mut Vec<String>,
) -> serde_yaml_ng::Mapping {
    use serde_yaml_ng::Value;
    let mut out = serde_yaml_ng::Mapping::new();
    for (k, v) in map {
        let key = match &k {
            Value::String(s) => s.clone(),
            other => format!("{other:?}"),
        };
        let name = dotted(prefix, &key);
        let within = format!("{name}.");
        let holds = declared.iter().any(|d| d.starts_with(&within));
        match v {
            Value::Mapping(inner) if holds => {
                let inner = declared_only(inner, declared, &name, ignored);
                out.insert(k, Value::Mapping(inner));
            }
            v if declared.contains(&name) => {
                out.insert(k, v);
            }
            _ => ignored.push(name),
        }
    }
    out
}

/// The parameters a mapping gives, checked by every rule the node starts with.
fn checked(map: serde_yaml_ng::Mapping) -> Result<NodeParams, RosError> {
    let params: NodeParams = serde_yaml_ng::from_value(serde_yaml_ng::Value::Mapping(map))
        .map_err(|e| RosError::Params(e.to_string()))?;
    params.hand.validate()?;
    params.planner.validate()?;
    params.segmentation.validate()?;
    params.objects.validate()?;
    if params.cloud_topics.is_empty() && params.depth_topics.is_empty() {
        return Err(RosError::NoCloudTopics);
    }
    check_node_params(&params)?;
    Ok(params)
}

/// Whether a parameter may change while the node runs: what planning reads (the hand, the
/// planner, segmentation, objects, and what each moveit_msgs/Grasp says), applied from the
/// next pair. Topics, the mode, the frames, pairing, sizes (which bound the DDS readers) and
/// `use_sim_time` are fixed from the start.
pub fn is_live(name: &str) -> bool {
    ["hand.", "planner.", "segmentation.", "objects."]
        .iter()
        .any(|p| name.starts_with(p))
        || matches!(
            name,
            "retreat_distance" | "retreat_min_distance" | "max_contact_force"
        )
}

impl NodeParams {
    /// These parameters with `changes` (dotted names, ROS 2 values) made, checked as at start;
    /// the reason when a change is refused.
    pub fn with_changes(
        &self,
        changes: &[(String, ros2_client::ParameterValue)],
    ) -> Result<NodeParams, RosError> {
        let serde_yaml_ng::Value::Mapping(mut map) =
            serde_yaml_ng::to_value(self).map_err(|e| RosError::Params(e.to_string()))?
        else {
            return Err(RosError::Params("the parameters are not a map".into()));
        };
        for (name, value) in changes {
            args::set_dotted(&mut map, name, yaml_value(value));
        }
        checked(map)
    }
}

/// A ROS 2 parameter value as the YAML a parameter file would give.
fn yaml_value(v: &ros2_client::ParameterValue) -> serde_yaml_ng::Value {
    use ros2_client::ParameterValue as P;
    use serde_yaml_ng::Value;
    let seq = |items: Vec<Value>| Value::Sequence(items);
    match v {
        P::NotSet => Value::Null,
        P::Boolean(b) => Value::Bool(*b),
        P::Integer(i) => Value::from(*i),
        P::Double(d) => Value::from(*d),
        P::String(s) => Value::String(s.clone()),
        P::ByteArray(b) => seq(b.iter().map(|x| Value::from(*x)).collect()),
        P::BooleanArray(b) => seq(b.iter().map(|x| Value::Bool(*x)).collect()),
        P::IntegerArray(i) => seq(i.iter().map(|x| Value::from(*x)).collect()),
        P::DoubleArray(d) => seq(d.iter().map(|x| Value::from(*x)).collect()),
        P::StringArray(s) => seq(s.iter().map(|x| Value::String(x.clone())).collect()),
    }
}

/// The node's own parameters in their ranges.
fn check_node_params(params: &NodeParams) -> Result<(), RosError> {
    let check = |name, value, ok, why| ParamError::check("", name, value, ok, why);
    let t = params.pair_tolerance;
    let why = "must be a number of seconds in (0, 10]";
    check("pair_tolerance", t, t > 0.0 && t <= MAX_PAIR_TOLERANCE, why)?;
    let f = &params.best_grasp_frame;
    if f.is_empty() || f.len() > crate::session::MAX_FRAME_NAME || f == &params.planning_frame {
        return Err(RosError::Params(format!(
            "best_grasp_frame = {f:?}: must be a frame name of 1 to {} bytes other than planning_frame",
            crate::session::MAX_FRAME_NAME
        )));
    }
    let (r, rmin) = (params.retreat_distance, params.retreat_min_distance);
    check(
        "retreat_distance",
        r,
        r > 0.0 && r <= 1.0,
        "must be in (0, 1] m",
    )?;
    let why = "must be in [0, retreat_distance] m";
    check("retreat_min_distance", rmin, rmin >= 0.0 && rmin <= r, why)?;
    let f = params.max_contact_force;
    let why = "must be a force in [0, 10000] N (0: no limit)";
    check("max_contact_force", f, (0.0..=1e4).contains(&f), why)?;
    let n = params.max_points;
    check("max_points", n as f64, n > 0, "must be at least 1")?;
    Ok(())
}

/// The widest `pair_tolerance`, s: views further apart than this are not one scene.
pub const MAX_PAIR_TOLERANCE: f64 = 10.0;

/// The parameters as ROS 2 parameters: nested maps become dotted names.
pub fn declared_parameters(params: &NodeParams) -> Vec<(String, ros2_client::ParameterValue)> {
    use ros2_client::ParameterValue as P;
    use serde_yaml_ng::Value;
    fn walk(prefix: &str, v: &Value, out: &mut Vec<(String, P)>) {
        let value = match v {
            Value::Mapping(m) => {
                for (k, v) in m {
                    let key = k.as_str().unwrap_or_default();
                    let name = if prefix.is_empty() {
                        key.to_string()
                    } else {
                        format!("{prefix}.{key}")
                    };
                    walk(&name, v, out);
                }
                return;
            }
            Value::Bool(b) => P::Boolean(*b),
            Value::Number(n) if n.is_i64() || n.is_u64() => {
                P::Integer(n.as_i64().unwrap_or(i64::MAX))
            }
            Value::Number(n) => P::Double(n.as_f64().unwrap_or(f64::NAN)),
            Value::String(s) => P::String(s.clone()),
            Value::Sequence(items) if items.iter().all(|i| i.is_string()) => P::StringArray(
                items
                    .iter()
                    .filter_map(|i| i.as_str().map(str::to_string))
                    .collect(),
            ),
            Value::Sequence(items) => {
                P::DoubleArray(items.iter().filter_map(|i| i.as_f64()).collect())
            }
            _ => return,
        };
        out.push((prefix.to_string(), value));
    }
    let mut out = Vec::new();
    if let Ok(v) = serde_yaml_ng::to_value(params) {
        walk("", &v, &mut out);
    }
    out
}

impl NodeParams {
    /// Every view's topic: the cloud topics, then the depth image topics.
    pub fn view_topics(&self) -> Vec<String> {
        self.cloud_topics
            .iter()
            .chain(&self.depth_topics)
            .cloned()
            .collect()
    }

    /// The session part: topics, frame, pairing and size limit.
    pub fn session(&self) -> SessionConfig {
        SessionConfig {
            cloud_topics: self.view_topics(),
            planning_frame: self.planning_frame.clone(),
            pair_tolerance: self.pair_tolerance,
            max_points: self.max_points,
            plan_single_view: self.plan_single_view,
        }
    }

    /// What each moveit_msgs/Grasp says beyond the plan.
    pub fn grasp_export(&self) -> GraspExport {
        GraspExport {
            retreat_distance: self.retreat_distance,
            retreat_min_distance: self.retreat_min_distance,
            max_contact_force: self.max_contact_force,
            ..GraspExport::default()
        }
    }

    /// The planning part: the hand and the planner's parameters.
    pub fn planner_config(&self) -> PlannerConfig {
        PlannerConfig {
            hand: self.hand,
            planner: self.planner,
            objects: self.objects,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_is_declared_with_a_dotted_name() {
        let d = declared_parameters(&NodeParams::default());
        let names: Vec<&str> = d.iter().map(|(n, _)| n.as_str()).collect();
        for want in [
            "planning_frame",
            "pair_tolerance",
            "hand.leeway",
            "hand.link_lengths",
            "hand.joint_limits.abduction",
            "planner.sampling_resolution",
            "segmentation.window",
            "objects.selection",
            "objects.point",
        ] {
            assert!(names.contains(&want), "{want} missing from {names:?}");
        }
        let leeway = d.iter().find(|(n, _)| n == "hand.leeway").unwrap();
        assert_eq!(leeway.1, ros2_client::ParameterValue::Double(0.005));
    }

    fn configured(params: &[&str]) -> Result<NodeParams, RosError> {
        let mut argv = vec!["--ros-args".to_string()];
        for p in params {
            argv.push("-p".into());
            argv.push(p.to_string());
        }
        let ros = args::parse(&argv).unwrap();
        configure(&ros, "preshape").map(|c| c.params)
    }

    #[test]
    fn live_changes_are_checked_by_the_rules_of_the_start() {
        use ros2_client::ParameterValue as P;
        let p = NodeParams::default();
        let q = p
            .with_changes(&[
                ("planner.edge_margin".into(), P::Double(0.003)),
                ("segmentation.decimation".into(), P::Integer(1)),
            ])
            .unwrap();
        assert_eq!(
            (q.planner.edge_margin, q.segmentation.decimation),
            (0.003, 1)
        );
        assert_eq!(q.hand.leeway, p.hand.leeway);
        for (name, v, says) in [
            ("segmentation.decimation", P::Integer(8), "must be 1..=4"),
            ("planner.side_approaches", P::Integer(17), "side_approaches"),
            (
                "planner.edge_margin",
                P::String("wide".into()),
                "expected f64",
            ),
        ] {
            let e = p.with_changes(&[(name.into(), v)]).unwrap_err().to_string();
            assert!(e.contains(says), "{name}: {e}");
        }
        assert!(is_live("planner.edge_margin") && is_live("hand.leeway"));
        assert!(!is_live("mode") && !is_live("cloud_topics") && !is_live("use_sim_time"));
        assert!(!is_live("max_points") && !is_live("planning_frame"));
    }

    #[test]
    fn overrides_the_node_does_not_declare_are_ignored_by_name_and_bad_ones_still_refused() {
        let dir = std::env::temp_dir().join(format!("preshape-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("launch.yaml");
        // nav2-style: a shared section, another node's section, and this node's.
        std::fs::write(
            &file,
            "/**:\n  ros__parameters:\n    use_sim_time: false\n    robot_base_frame: base\n\
             controller_server:\n  ros__parameters:\n    planner.edge_margin: 9.0\n\
             preshape:\n  ros__parameters:\n    planner: {edge_margin: 0.002, colour: red}\n    hand: {leeway: 0.004}\n",
        )
        .unwrap();
        let argv: Vec<String> = [
            "--ros-args",
            "--params-file",
            file.to_str().unwrap(),
            "-p",
            "bond_timeout:=4.0",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let c = configure(&args::parse(&argv).unwrap(), "preshape").unwrap();
        assert_eq!(c.params.planner.edge_margin, 0.002);
        assert_eq!(c.params.hand.leeway, 0.004);
        assert!(!c.params.use_sim_time);
        let mut ignored = c.ignored.clone();
        ignored.sort();
        assert_eq!(
            ignored,
            vec!["bond_timeout", "planner.colour", "robot_base_frame"]
        );
        // Declared ones with bad values, or a declared value given as a map, are refused.
        for bad in [
            "use_sim_time:=maybe",
            "planner.edge_margin:=-1.0",
            "planning_frame:={a: 1}",
        ] {
            assert!(configured(&[bad]).is_err(), "{bad} accepted");
        }
        assert!(configured(&["use_sim_time:=true"]).unwrap().use_sim_time);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_object_parameters_reach_the_planner_and_bad_ones_are_named() {
        use preshape_core::objects::Selection;
        let p = configured(&[
            "objects.selection:=nearest",
            "objects.point:=[0.1, -0.2, 0.05]",
            "objects.hidden_faces:=false",
        ])
        .unwrap();
        let cfg = p.planner_config();
        assert_eq!(cfg.objects.selection, Selection::Nearest);
        assert_eq!(cfg.objects.point, [0.1, -0.2, 0.05]);
        assert!(!cfg.objects.hidden_faces);
        assert!(NodeParams::default().planner_config().objects.hidden_faces);
        for (bad, name) in [
            ("objects.separation:=.nan", "objects.separation"),
            ("objects.min_height:=-1.0", "objects.min_height"),
            // serde names the value and the choices, not the parameter.
            (
                "objects.selection:=biggest",
                "`biggest`, expected one of `all`, `largest`, `nearest`",
            ),
        ] {
            let e = configured(&[bad]).unwrap_err().to_string();
            assert!(e.contains(name), "{bad}: {e}");
        }
    }

    #[test]
    fn side_approach_parameters_reach_the_planner_and_bad_ones_are_named() {
        let p = configured(&[
            "planner.side_approaches:=4",
            "planner.approach_axis:=[1.0, 0.0, 0.0]",
            "planner.approach_cone:=0.5",
            "planner.side_weight:=0.5",
        ])
        .unwrap();
        let cfg = p.planner_config();
        assert_eq!(cfg.planner.side_approaches, 4);
        assert_eq!(cfg.planner.approach_axis, [1.0, 0.0, 0.0]);
        assert_eq!(
            (cfg.planner.approach_cone, cfg.planner.side_weight),
            (0.5, 0.5)
        );
        assert_eq!(
            NodeParams::default()
                .planner_config()
                .planner
                .side_approaches,
            4
        );
        for (bad, name) in [
            ("planner.side_approaches:=17", "side_approaches"),
            ("planner.approach_axis:=[0.0, 0.0, 0.0]", "approach_axis"),
            ("planner.approach_cone:=4.0", "approach_cone"),
            ("planner.side_weight:=0.0", "side_weight"),
        ] {
            let e = configured(&[bad]).unwrap_err().to_string();
            assert!(e.contains(name), "{bad}: {e}");
        }
    }

    #[test]
    fn decimation_reaches_the_segmentation_and_bad_values_are_refused_at_start() {
        assert_eq!(NodeParams::default().segmentation.decimation, 2);
        let p = configured(&["segmentation.decimation:=1"]).unwrap();
        assert_eq!(p.segmentation.decimation, 1);
        for bad in ["0", "5", "-1", "2.5"] {
            let e = configured(&[&format!("segmentation.decimation:={bad}")]);
            assert!(e.is_err(), "decimation {bad} accepted");
        }
        let e = configured(&["segmentation.decimation:=8"]).unwrap_err();
        assert!(
            e.to_string()
                .contains("segmentation.decimation = 8: must be 1..=4"),
            "{e}"
        );
    }

    #[test]
    fn wall_sizes_reach_the_segmentation_and_bad_values_are_refused_by_name() {
        let p = configured(&[
            "segmentation.wall_min_width:=0.5",
            "segmentation.wall_min_height:=0.25",
        ])
        .unwrap();
        assert_eq!(p.segmentation.wall_min_width, 0.5);
        assert_eq!(p.segmentation.wall_min_height, 0.25);
        for (bad, name) in [
            ("segmentation.wall_min_width:=0.0", "wall_min_width"),
            ("segmentation.wall_min_height:=.nan", "wall_min_height"),
        ] {
            let e = configured(&[bad]).unwrap_err().to_string();
            assert!(e.contains(name), "{bad}: {e}");
        }
    }
}
