//! The node's parameter services (`~/get_parameters`, `~/set_parameters`, … as every ROS 2 node
//! serves them), answered here rather than by ros2-client. A set of what planning reads
//! (`hand.*`, `planner.*`, `segmentation.*`, `objects.*`, the Grasp's retreat and force) is
//! checked by the rules of the start and applied from the next pair, as an rclcpp node with a
//! parameter callback does; the rest (topics, mode, frames, sizes, `use_sim_time`, which
//! ros2-client would let any peer set before any validator) is fixed, and a set of it is refused
//! with the reason. A request
//! is bounded: more than [`MAX_NAMES`] names or parameters get an empty answer and a reason in
//! the log, where ros2-client answered 100 000 of them one by one.
//!
//! [`Parameters`] is pure (answers from requests); [`Services`] reads and writes DDS.

use crate::node::params::{declared_parameters, is_live, NodeParams};
use crate::RosError;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Name, ParameterValue, Server, ServiceMapping, ServiceTypeName};
use std::collections::BTreeMap;

/// Names (or parameters) one request may carry. The node has a few dozen parameters; tools ask
/// for all of them at once.
pub const MAX_NAMES: usize = 1024;

/// Requests read per service and poll.
pub(super) const PER_POLL: usize = 8;

/// The node's parameters as its services answer for them.
pub struct Parameters {
    values: BTreeMap<String, ParameterValue>,
    /// The node's parameters as set now, when the live ones may be set.
    current: Option<NodeParams>,
    /// A managed node before configure: every parameter but `managed` may be set, since
    /// configure makes the endpoints from them.
    unconfigured: bool,
}

/// Why a request got an empty answer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Oversized {
    pub service: &'static str,
    pub count: usize,
}

impl std::fmt::Display for Oversized {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} request of {} names refused with an empty answer: at most {MAX_NAMES}",
            self.service, self.count
        )
    }
}

fn bounded(service: &'static str, count: usize) -> Result<(), Oversized> {
    match count > MAX_NAMES {
        true => Err(Oversized { service, count }),
        false => Ok(()),
    }
}

impl Parameters {
    /// The declared parameters (`use_sim_time` among them, as every node has it).
    pub fn new(declared: Vec<(String, ParameterValue)>) -> Self {
        let values: BTreeMap<String, ParameterValue> = declared.into_iter().collect();
        Self {
            values,
            current: None,
            unconfigured: false,
        }
    }

    /// The node's parameters, the live ones settable.
    pub fn of_node(params: &NodeParams) -> Self {
        Self {
            current: Some(params.clone()),
            ..Self::new(declared_parameters(params))
        }
    }

    /// Whether the node is unconfigured, when the fixed parameters may be set too.
    pub fn set_unconfigured(&mut self, unconfigured: bool) {
        self.unconfigured = unconfigured;
    }

    /// Whether `name` may be set now: a live parameter, or any but `managed` before configure.
    fn changeable(&self, name: &str) -> bool {
        is_live(name) || (self.unconfigured && name != "managed")
    }

    /// The parameters as set now (`None` for a store made by [`Parameters::new`]).
    pub fn current(&self) -> Option<&NodeParams> {
        self.current.as_ref()
    }

    fn value(&self, name: &str) -> ParameterValue {
        self.values
            .get(name)
            .cloned()
            .unwrap_or(ParameterValue::NotSet)
    }

    pub fn get(&self, names: &[String]) -> Result<Vec<ParameterValue>, Oversized> {
        bounded("get_parameters", names.len())?;
        Ok(names.iter().map(|n| self.value(n)).collect())
    }

    pub fn types(&self, names: &[String]) -> Result<Vec<u8>, Oversized> {
        bounded("get_parameter_types", names.len())?;
        Ok(names
            .iter()
            .map(|n| ParameterValue::to_parameter_type_raw(&self.value(n)))
            .collect())
    }

    pub fn describe(&self, names: &[String]) -> Result<Vec<raw::ParameterDescriptor>, Oversized> {
        bounded("describe_parameters", names.len())?;
        Ok(names
            .iter()
            .map(|n| {
                let known = self.values.get(n);
                raw::ParameterDescriptor {
                    name: n.clone(),
                    r#type: known.map_or(0, ParameterValue::to_parameter_type_raw),
                    description: match (known, self.settable(n)) {
                        (Some(_), true) if !is_live(n) => {
                            "read at configure (config/node.yaml)".into()
                        }
                        (Some(_), true) => "applied from the next pair (config/node.yaml)".into(),
                        (Some(_), false) => "fixed while the node runs (config/node.yaml)".into(),
                        (None, _) => "not a parameter of this node".into(),
                    },
                    additional_constraints: String::new(),
                    read_only: !self.settable(n),
                    dynamic_typing: false,
                    floating_point_range: vec![],
                    integer_range: vec![],
                }
            })
            .collect())
    }

    /// rclcpp's listing: with no prefixes, the names with fewer than `depth` dots (0: all);
    /// otherwise the names equal to a prefix, or under `prefix.` with fewer than `depth` dots
    /// counted from that one on;
    /// `prefixes` the distinct namespaces of the names listed.
    pub fn list(&self, prefixes: &[String], depth: u64) -> Result<ListParametersResult, Oversized> {
        bounded("list_parameters", prefixes.len())?;
        let dots = |s: &str| s.matches('.').count() as u64;
        let within = |s: &str| depth == 0 || dots(s) < depth;
        let mut out = ListParametersResult {
            names: vec![],
            prefixes: vec![],
        };
        for name in self.values.keys() {
            let listed = (prefixes.is_empty() && within(name))
                || prefixes.iter().any(|p| {
                    name == p
                        || name
                            .strip_prefix(p.as_str())
                            .and_then(|rest| rest.strip_prefix('.'))
                            .is_some_and(|rest| depth == 0 || dots(rest) + 1 < depth)
                });
            if listed {
                out.names.push(name.clone());
                if let Some((ns, _)) = name.rsplit_once('.') {
                    if !out.prefixes.iter().any(|p| p == ns) {
                        out.prefixes.push(ns.to_string());
                    }
                }
            }
        }
        Ok(out)
    }

    fn settable(&self, name: &str) -> bool {
        self.current.is_some() && self.values.contains_key(name) && self.changeable(name)
    }

    /// The parameters with `name` set to `value`, or why not: an unknown or fixed name, a
    /// value of another type (rclcpp's static typing), or one the start's rules refuse.
    fn check(&self, name: &str, value: &ParameterValue) -> Result<NodeParams, Refused> {
        let name_ = || name.to_string();
        let Some(declared) = self.values.get(name) else {
            return Err(Refused::Unknown(name_()));
        };
        let (Some(current), true) = (&self.current, self.changeable(name)) else {
            return Err(Refused::Fixed(name_()));
        };
        let (want, got) = (type_name(declared), type_name(value));
        if want != got {
            return Err(Refused::Type(name_(), want, got));
        }
        let change = [(name.to_string(), value.clone())];
        current.with_changes(&change).map_err(Refused::Rule)
    }

    fn apply(&mut self, name: &str, value: ParameterValue, params: NodeParams) {
        self.values.insert(name.to_string(), value);
        self.current = Some(params);
    }

    /// Sets each parameter on its own, as rclcpp's set_parameters does; the results, and the
    /// changes made, in order.
    pub fn set(&mut self, params: &[raw::Parameter]) -> Result<SetOutcome, Oversized> {
        bounded("set_parameters", params.len())?;
        let mut out = SetOutcome::default();
        for p in params {
            let value = ParameterValue::from(p.value.clone());
            let r = self.check(&p.name, &value);
            out.results.push(result(&r));
            if let Ok(next) = r {
                self.apply(&p.name, value.clone(), next);
                out.changed.push((p.name.clone(), value));
            }
        }
        Ok(out)
    }

    /// Sets all the parameters or none.
    pub fn set_atomically(&mut self, params: &[raw::Parameter]) -> SetOutcome {
        let refused = |why: Refused| SetOutcome {
            results: vec![result::<()>(&Err(why))],
            changed: Vec::new(),
        };
        if params.len() > MAX_NAMES {
            let service = "set_parameters_atomically";
            let count = params.len();
            return refused(Refused::Request(Oversized { service, count }.to_string()));
        }
        if params.is_empty() {
            return refused(Refused::Request("no parameters given".into()));
        }
        let before = (self.values.clone(), self.current.clone());
        let mut changed = Vec::new();
        for p in params {
            let value = ParameterValue::from(p.value.clone());
            match self.check(&p.name, &value) {
                Ok(next) => self.apply(&p.name, value.clone(), next),
                Err(why) => {
                    (self.values, self.current) = before;
                    return refused(why);
                }
            }
            changed.push((p.name.clone(), value));
        }
        SetOutcome {
            results: vec![result(&Ok(()))],
            changed,
        }
    }
}

/// Why a set of one parameter is refused.
#[derive(Debug, thiserror::Error)]
enum Refused {
    #[error("{0} is not a parameter of this node")]
    Unknown(String),
    #[error("{0} is fixed while the node runs: restart it with -p {0}:=VALUE")]
    Fixed(String),
    #[error("{0} is a {1}: a {2} cannot set it")]
    Type(String, &'static str, &'static str),
    #[error("{0}")]
    Rule(RosError),
    #[error("{0}")]
    Request(String),
}

/// What a set request did: one result per parameter (one for an atomic set), and the changes.
#[derive(Debug, Default)]
pub struct SetOutcome {
    pub results: Vec<raw::SetParametersResult>,
    pub changed: Vec<(String, ParameterValue)>,
}

fn result<T>(r: &Result<T, Refused>) -> raw::SetParametersResult {
    raw::SetParametersResult {
        successful: r.is_ok(),
        reason: r.as_ref().err().map(Refused::to_string).unwrap_or_default(),
    }
}

/// A value's ROS 2 type, as rclcpp names it in its refusal.
fn type_name(v: &ParameterValue) -> &'static str {
    use ParameterValue as P;
    match v {
        P::NotSet => "not set",
        P::Boolean(_) => "bool",
        P::Integer(_) => "integer",
        P::Double(_) => "double",
        P::String(_) => "string",
        P::ByteArray(_) => "byte array",
        P::BooleanArray(_) => "bool array",
        P::IntegerArray(_) => "integer array",
        P::DoubleArray(_) => "double array",
        P::StringArray(_) => "string array",
    }
}

/// The six parameter services on DDS.
pub struct Services {
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
}

impl Services {
    /// The node's services, with rclcpp's names.
    pub fn new(
        node: &mut ros2_client::Node,
        mapping: ServiceMapping,
        qos: ros2_client::QosProfile,
    ) -> Result<Self, RosError> {
        let fqn = node.fully_qualified_name();
        macro_rules! server {
            ($name:literal, $ty:literal) => {{
                let name = Name::new(&fqn, $name).map_err(|e| RosError::dds($name, e))?;
                crate::wire::dds::prepare_server(
                    &format!("{fqn}/{}", $name),
                    concat!("rcl_interfaces/srv/", $ty),
                    crate::wire::qos::PARAMETER_REQUEST_BYTES,
                );
                node.create_server(
                    mapping,
                    &name,
                    &ServiceTypeName::new("rcl_interfaces", $ty),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(|e| RosError::dds(concat!("service ~/", $name), e))?
            }};
        }
        Ok(Self {
            get: server!("get_parameters", "GetParameters"),
            types: server!("get_parameter_types", "GetParameterTypes"),
            describe: server!("describe_parameters", "DescribeParameters"),
            list: server!("list_parameters", "ListParameters"),
            set: server!("set_parameters", "SetParameters"),
            set_atomically: server!("set_parameters_atomically", "SetParametersAtomically"),
        })
    }

    /// Answers what has come in (a few requests per service); returns the refusals to log and
    /// the parameters set.
    pub fn serve(&self, p: &mut Parameters) -> (Vec<String>, Vec<(String, ParameterValue)>) {
        let mut changed = Vec::new();
        let mut said = Vec::new();
        let mut note = |r: Result<(), Oversized>| {
            if let Err(e) = r {
                said.push(e.to_string());
            }
        };
        macro_rules! each {
            ($srv:expr, |$req:ident| $answer:expr) => {
                for _ in 0..PER_POLL {
                    let Ok(Some((id, $req))) = $srv.receive_request() else {
                        break;
                    };
                    let (resp, r) = $answer;
                    note(r);
                    // A client that went away is no reason to stop serving the others.
                    let _ = $srv.send_response(id, resp);
                }
            };
        }
        each!(self.get, |req| match p.get(&req.names) {
            Ok(v) => (
                GetParametersResponse {
                    values: v.into_iter().map(Into::into).collect()
                },
                Ok(())
            ),
            Err(e) => (GetParametersResponse { values: vec![] }, Err(e)),
        });
        each!(self.types, |req| match p.types(&req.names) {
            Ok(values) => (GetParameterTypesResponse { values }, Ok(())),
            Err(e) => (GetParameterTypesResponse { values: vec![] }, Err(e)),
        });
        each!(self.describe, |req| match p.describe(&req.names) {
            Ok(values) => (DescribeParametersResponse { values }, Ok(())),
            Err(e) => (DescribeParametersResponse { values: vec![] }, Err(e)),
        });
        each!(self.list, |req| match p.list(&req.prefixes, req.depth) {
            Ok(result) => (ListParametersResponse { result }, Ok(())),
            Err(e) => (
                ListParametersResponse {
                    result: ListParametersResult {
                        names: vec![],
                        prefixes: vec![]
                    }
                },
                Err(e)
            ),
        });
        each!(self.set, |req| match p.set(&req.parameter) {
            Ok(o) => {
                changed.extend(o.changed);
                (SetParametersResponse { results: o.results }, Ok(()))
            }
            Err(e) => (SetParametersResponse { results: vec![] }, Err(e)),
        });
        each!(self.set_atomically, |req| {
            let o = p.set_atomically(&req.parameter);
            changed.extend(o.changed);
            let result = o
                .results
                .into_iter()
                .next()
                .unwrap_or(raw::SetParametersResult {
                    successful: false,
                    reason: "no result".into(),
                });
            (SetParametersAtomicallyResponse { result }, Ok(()))
        });
        (said, changed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> Parameters {
        Parameters::new(vec![
            ("mode".into(), ParameterValue::String("continuous".into())),
            ("planner.mu".into(), ParameterValue::Double(0.5)),
            ("planner.fit.steps".into(), ParameterValue::Integer(3)),
            ("use_sim_time".into(), ParameterValue::Boolean(false)),
        ])
    }

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn gets_answer_name_by_name_and_unknown_names_are_not_set() {
        let p = params();
        let v = p.get(&names(&["mode", "nope", "use_sim_time"])).unwrap();
        assert_eq!(
            v,
            vec![
                ParameterValue::String("continuous".into()),
                ParameterValue::NotSet,
                ParameterValue::Boolean(false)
            ]
        );
        assert_eq!(
            p.types(&names(&["planner.mu", "nope"])).unwrap(),
            vec![3, 0]
        );
        let d = p.describe(&names(&["mode"])).unwrap();
        assert!(d[0].read_only && d[0].r#type == 4);
    }

    fn set(n: &str, v: ParameterValue) -> raw::Parameter {
        raw::Parameter {
            name: n.into(),
            value: v.into(),
        }
    }

    #[test]
    fn fixed_parameters_are_refused_with_their_reason_use_sim_time_too() {
        let mut p = Parameters::of_node(&NodeParams::default());
        let t = ParameterValue::Boolean(true);
        let r = p
            .set(&[
                set("use_sim_time", t.clone()),
                set("mode", t.clone()),
                set("nope", t.clone()),
            ])
            .unwrap();
        assert!(r.results.iter().all(|r| !r.successful) && r.changed.is_empty());
        let reasons: Vec<&str> = r.results.iter().map(|r| r.reason.as_str()).collect();
        assert!(reasons[0].contains("use_sim_time is fixed while the node runs"));
        assert!(reasons[1].contains("mode is fixed while the node runs"));
        assert!(reasons[2].contains("not a parameter"));
        assert!(!p.set_atomically(&[set("mode", t)]).results[0].successful);
        assert_eq!(
            p.get(&names(&["use_sim_time"])).unwrap(),
            vec![ParameterValue::Boolean(false)]
        );
        // A store without the node's parameters sets nothing.
        let mut bare = params();
        let r = bare
            .set(&[set("planner.mu", ParameterValue::Double(0.4))])
            .unwrap();
        assert!(!r.results[0].successful && r.results[0].reason.contains("fixed"));
    }

    #[test]
    fn an_unconfigured_managed_node_takes_its_fixed_parameters_but_managed() {
        let mut p = Parameters::of_node(&NodeParams {
            managed: true,
            ..Default::default()
        });
        p.set_unconfigured(true);
        let topics = ParameterValue::StringArray(vec!["/cam/points".into()]);
        let r = p
            .set(&[
                set("cloud_topics", topics.clone()),
                set("managed", ParameterValue::Boolean(false)),
                set("max_points", ParameterValue::Integer(-5)),
            ])
            .unwrap();
        let ok: Vec<bool> = r.results.iter().map(|r| r.successful).collect();
        assert_eq!(ok, vec![true, false, false], "{:?}", r.results);
        assert!(r.results[1].reason.contains("managed is fixed"));
        assert_eq!(p.current().unwrap().cloud_topics, vec!["/cam/points"]);
        let d = p.describe(&names(&["cloud_topics", "managed"])).unwrap();
        assert!(!d[0].read_only && d[0].description.contains("read at configure"));
        assert!(d[1].read_only);
        // Configured: fixed again.
        p.set_unconfigured(false);
        let r = p.set(&[set("cloud_topics", topics)]).unwrap();
        assert!(!r.results[0].successful);
    }

    #[test]
    fn live_parameters_are_set_when_the_start_rules_allow_and_atomic_sets_are_all_or_none() {
        let mut p = Parameters::of_node(&NodeParams::default());
        let d = p
            .describe(&names(&["planner.edge_margin", "mode"]))
            .unwrap();
        assert!(!d[0].read_only && d[1].read_only);
        let r = p
            .set(&[
                set("planner.edge_margin", ParameterValue::Double(0.003)),
                set("planner.edge_margin", ParameterValue::Integer(1)),
                set("segmentation.decimation", ParameterValue::Integer(9)),
            ])
            .unwrap();
        let ok: Vec<bool> = r.results.iter().map(|r| r.successful).collect();
        assert_eq!(ok, [true, false, false]);
        assert!(r.results[1]
            .reason
            .contains("is a double: a integer cannot set it"));
        assert!(r.results[2].reason.contains("segmentation.decimation = 9"));
        assert_eq!(
            r.changed,
            vec![(
                "planner.edge_margin".to_string(),
                ParameterValue::Double(0.003)
            )]
        );
        assert_eq!(p.current().unwrap().planner.edge_margin, 0.003);
        assert_eq!(
            p.get(&names(&["planner.edge_margin"])).unwrap(),
            vec![ParameterValue::Double(0.003)]
        );
        // One bad change refuses the atomic set, and nothing of it is applied.
        let o = p.set_atomically(&[
            set("hand.leeway", ParameterValue::Double(0.004)),
            set("planner.side_approaches", ParameterValue::Integer(99)),
        ]);
        assert!(!o.results[0].successful && o.changed.is_empty());
        assert!(
            o.results[0].reason.contains("side_approaches"),
            "{}",
            o.results[0].reason
        );
        assert_eq!(
            p.current().unwrap().hand.leeway,
            NodeParams::default().hand.leeway
        );
        let o = p.set_atomically(&[set("hand.leeway", ParameterValue::Double(0.004))]);
        assert!(o.results[0].successful && o.changed.len() == 1);
        assert_eq!(p.current().unwrap().hand.leeway, 0.004);
    }

    #[test]
    fn oversized_requests_get_an_empty_answer_and_a_reason() {
        let p = params();
        let many: Vec<String> = (0..MAX_NAMES + 1).map(|i| format!("p{i}")).collect();
        let e = p.get(&many).unwrap_err();
        assert_eq!(e.count, MAX_NAMES + 1);
        assert!(e.to_string().contains("at most 1024"));
        assert!(p.get(&many[..MAX_NAMES]).is_ok());
        let flood: Vec<raw::Parameter> = many
            .iter()
            .map(|n| raw::Parameter {
                name: n.clone(),
                value: ParameterValue::Double(1.0).into(),
            })
            .collect();
        let mut p = p;
        assert!(p.set(&flood).is_err());
        assert!(p.set_atomically(&flood).results[0]
            .reason
            .contains("at most"));
    }

    #[test]
    fn listing_follows_rclcpp() {
        let p = params();
        // No prefixes, depth 0: all, with their namespaces.
        let all = p.list(&[], 0).unwrap();
        assert_eq!(
            all.names,
            names(&["mode", "planner.fit.steps", "planner.mu", "use_sim_time"])
        );
        assert_eq!(all.prefixes, names(&["planner.fit", "planner"]));
        // Depth 1: names with no dot.
        assert_eq!(
            p.list(&[], 1).unwrap().names,
            names(&["mode", "use_sim_time"])
        );
        // Under "planner": rclcpp counts the dot after the prefix, so depth 2 is one level.
        assert_eq!(
            p.list(&names(&["planner"]), 2).unwrap().names,
            names(&["planner.mu"])
        );
        assert!(p.list(&names(&["planner"]), 1).unwrap().names.is_empty());
        // Under "planner", any depth.
        assert_eq!(
            p.list(&names(&["planner"]), 0).unwrap().names,
            names(&["planner.fit.steps", "planner.mu"])
        );
    }
}
