//! The node's parameter services (`~/get_parameters`, `~/set_parameters`, … as every ROS 2 node
//! serves them), answered here rather than by ros2-client. The node's parameters are fixed
//! while it runs, so every set is refused with the reason; `use_sim_time` too, which
//! ros2-client would let any peer set (its store takes that one before any validator). A request
//! is bounded: more than [`MAX_NAMES`] names or parameters get an empty answer and a reason in
//! the log, where ros2-client answered 100 000 of them one by one.
//!
//! [`Parameters`] is pure (answers from requests); [`Services`] reads and writes DDS.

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
const PER_POLL: usize = 8;

/// The node's parameters as its services answer for them.
pub struct Parameters {
    values: BTreeMap<String, ParameterValue>,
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
        Self { values }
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
                    description: match known {
                        Some(_) => "fixed while the node runs (config/node.yaml)".into(),
                        None => "not a parameter of this node".into(),
                    },
                    additional_constraints: String::new(),
                    read_only: true,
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

    /// Why setting `name` is refused.
    pub fn refusal(&self, name: &str) -> String {
        match self.values.contains_key(name) {
            true => {
                format!("{name} is fixed while the node runs: restart it with -p {name}:=VALUE")
            }
            false => format!("{name} is not a parameter of this node"),
        }
    }

    pub fn set(
        &self,
        params: &[raw::Parameter],
    ) -> Result<Vec<raw::SetParametersResult>, Oversized> {
        bounded("set_parameters", params.len())?;
        Ok(params
            .iter()
            .map(|p| raw::SetParametersResult {
                successful: false,
                reason: self.refusal(&p.name),
            })
            .collect())
    }

    pub fn set_atomically(&self, params: &[raw::Parameter]) -> raw::SetParametersResult {
        raw::SetParametersResult {
            successful: false,
            reason: match params.first() {
                _ if params.len() > MAX_NAMES => Oversized {
                    service: "set_parameters_atomically",
                    count: params.len(),
                }
                .to_string(),
                Some(p) => self.refusal(&p.name),
                None => "no parameters given".into(),
            },
        }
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
                crate::wire::qos::limit_requests(
                    &format!("{fqn}/{}", $name),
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

    /// Answers what has come in (a few requests per service); returns the refusals to log.
    pub fn serve(&self, p: &Parameters) -> Vec<String> {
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
            Ok(results) => (SetParametersResponse { results }, Ok(())),
            Err(e) => (SetParametersResponse { results: vec![] }, Err(e)),
        });
        each!(self.set_atomically, |req| (
            SetParametersAtomicallyResponse {
                result: p.set_atomically(&req.parameter)
            },
            Ok(())
        ));
        said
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

    #[test]
    fn every_set_is_refused_with_its_reason_use_sim_time_too() {
        let p = params();
        let set = |n: &str| raw::Parameter {
            name: n.into(),
            value: ParameterValue::Boolean(true).into(),
        };
        let r = p
            .set(&[set("use_sim_time"), set("mode"), set("nope")])
            .unwrap();
        assert!(r.iter().all(|r| !r.successful));
        assert!(r[0]
            .reason
            .contains("use_sim_time is fixed while the node runs"));
        assert!(r[1].reason.contains("mode is fixed while the node runs"));
        assert!(r[2].reason.contains("not a parameter"));
        assert!(!p.set_atomically(&[set("mode")]).successful);
        // Still false after the attempt.
        assert_eq!(
            p.get(&names(&["use_sim_time"])).unwrap(),
            vec![ParameterValue::Boolean(false)]
        );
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
        assert!(p.set(&flood).is_err());
        assert!(p.set_atomically(&flood).reason.contains("at most"));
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
