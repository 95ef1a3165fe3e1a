//! `preshape param`: a node's parameters listed, read or set through its parameter services,
//! like `ros2 param list/get/set`.

use crate::wire::{dds, qos};
use crate::RosError;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::ParameterValue;
use ros2_client::{Name, ServiceMapping, ServiceTypeName};

/// Lists a node's parameters, prints the values of `names`, or sets each `name:=value` (YAML,
/// as `ros2 param set` reads it: `3` is an integer, `3.0` a double), through its parameter
/// services (like `ros2 param list/get/set`). A refused set is an error with the node's reason.
pub fn param(target: &str, names: &[String], timeout: f64) -> Result<Vec<String>, RosError> {
    let deadline = super::options::seconds("param", "--timeout", timeout)?;
    let sets = names
        .iter()
        .filter_map(|n| n.split_once(":="))
        .map(|(n, v)| Ok((n.to_string(), parameter_value(n, v)?)))
        .collect::<Result<Vec<_>, RosError>>()?;
    if !sets.is_empty() && sets.len() != names.len() {
        return Err(RosError::Args(
            "param: give names to read, or name:=value to set, not both".into(),
        ));
    }
    let mut node = dds::tool_node(&format!("preshape_param_{}", std::process::id()))?;
    let rt = dds::runtime(1)?;
    let list = client(&mut node, target, "list_parameters", "ListParameters")?;
    let get = client(&mut node, target, "get_parameters", "GetParameters")?;
    let set = client(&mut node, target, "set_parameters", "SetParameters")?;
    let spinner = node.spinner().map_err(|e| RosError::dds("spinner", e))?;
    let lines = rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        let asked = async {
            match sets.is_empty() {
                true => ask(&list, &get, names).await,
                false => ask_set(&set, &sets).await,
            }
        };
        let res = tokio::time::timeout(deadline, asked).await.map_err(|_| {
            RosError::Timeout(format!(
                "no answer from {target}'s parameter services within {timeout} s"
            ))
        });
        node.stop_spinner();
        let _ = spin.await;
        res
    })?;
    match lines.iter().any(|l| l.contains(": refused: ")) {
        true => Err(RosError::Args(lines.join("\n"))),
        false => Ok(lines),
    }
}

/// A client of `target`'s rcl_interfaces service `service` (its type `ty`).
fn client<Q, P>(
    node: &mut dds::DdsNode,
    target: &str,
    service: &str,
    ty: &str,
) -> Result<ros2_client::Client<Q, P>, RosError>
where
    Q: ros2_client::Message + Clone + 'static,
    P: ros2_client::Message + 'static,
{
    let (ns, base) = target
        .rsplit_once('/')
        .map(|(a, b)| (if a.is_empty() { "/" } else { a }, b))
        .unwrap_or(("/", target));
    let node_fqn = format!("{}/{base}", ns.trim_end_matches('/'));
    let name = Name::new(&node_fqn, service)
        .map_err(|e| RosError::dds(format!("service name {service} of {target}"), e))?;
    let srv = format!("rcl_interfaces/srv/{ty}");
    dds::announce_service_hashes(&format!("{node_fqn}/{service}"), &srv);
    let qos = qos::reliable(10);
    node.create_client::<Q, P>(
        ServiceMapping::Enhanced,
        &name,
        &ServiceTypeName::new("rcl_interfaces", ty),
        qos.clone(),
        qos,
    )
    .map_err(|e| RosError::dds(format!("{name:?} client"), e))
}

/// A value given on the command line as the ROS 2 parameter YAML makes it.
fn parameter_value(name: &str, text: &str) -> Result<ParameterValue, RosError> {
    use serde_yaml_ng::Value as Y;
    let bad = || RosError::Args(format!("param: {name}:={text} is not a parameter value"));
    let v: Y = serde_yaml_ng::from_str(text).map_err(|_| bad())?;
    let all = |items: &[Y], f: fn(&Y) -> bool| items.iter().all(f);
    Ok(match v {
        Y::Bool(b) => ParameterValue::Boolean(b),
        Y::Number(n) if n.is_i64() => ParameterValue::Integer(n.as_i64().ok_or_else(bad)?),
        Y::Number(n) => ParameterValue::Double(n.as_f64().ok_or_else(bad)?),
        Y::String(s) => ParameterValue::String(s),
        Y::Sequence(items) if all(&items, Y::is_bool) => {
            ParameterValue::BooleanArray(items.iter().filter_map(Y::as_bool).collect())
        }
        Y::Sequence(items) if all(&items, Y::is_i64) => {
            ParameterValue::IntegerArray(items.iter().filter_map(Y::as_i64).collect())
        }
        Y::Sequence(items) if all(&items, Y::is_number) => {
            ParameterValue::DoubleArray(items.iter().filter_map(Y::as_f64).collect())
        }
        Y::Sequence(items) if all(&items, Y::is_string) => ParameterValue::StringArray(
            items
                .iter()
                .filter_map(|i| i.as_str().map(String::from))
                .collect(),
        ),
        _ => return Err(bad()),
    })
}

type SetClient = ros2_client::Client<SetParametersRequest, SetParametersResponse>;

/// `name: set` or `name: refused: reason` for each, asked again every 200 ms until the service
/// answers.
async fn ask_set(set: &SetClient, sets: &[(String, ParameterValue)]) -> Vec<String> {
    let patience = std::time::Duration::from_secs(2);
    let parameter: Vec<raw::Parameter> = sets
        .iter()
        .map(|(name, v)| raw::Parameter {
            name: name.clone(),
            value: v.clone().into(),
        })
        .collect();
    loop {
        let req = SetParametersRequest {
            parameter: parameter.clone(),
        };
        if let Ok(id) = set.async_send_request(req).await {
            let answer = tokio::time::timeout(patience, set.async_receive_response(id));
            if let Ok(Ok(r)) = answer.await {
                return sets
                    .iter()
                    .zip(r.results)
                    .map(|((n, _), r)| match r.successful {
                        true => format!("{n}: set"),
                        false => format!("{n}: refused: {}", r.reason),
                    })
                    .collect();
            }
        }
        tokio::time::sleep(std::time::Duration::from_millis(200)).await;
    }
}

type ListClient = ros2_client::Client<ListParametersRequest, ListParametersResponse>;
type GetClient = ros2_client::Client<GetParametersRequest, GetParametersResponse>;

/// The parameter names (no `names`) or `name: value` lines, asked again every 200 ms until the
/// services are discovered and answer.
async fn ask(list: &ListClient, get: &GetClient, names: &[String]) -> Vec<String> {
    let patience = std::time::Duration::from_secs(2);
    loop {
        if names.is_empty() {
            let req = ListParametersRequest {
                prefixes: vec![],
                depth: 0,
            };
            if let Ok(id) = list.async_send_request(req).await {
                let answer = tokio::time::timeout(patience, list.async_receive_response(id));
                if let Ok(Ok(r)) = answer.await {
                    return r.result.names;
                }
            }
        } else {
            let req = GetParametersRequest {
                names: names.to_vec(),
            };
            if let Ok(id) = get.async_send_request(req).await {
                let answer = tokio::time::timeout(patience, get.async_receive_response(id));
                if let Ok(Ok(r)) = answer.await {
                    return names
                        .iter()
                        .zip(r.values)
                        .map(|(n, v)| format!("{n}: {:?}", ros2_client::ParameterValue::from(v)))
                        .collect();
                }
            }
        }
        tokio::time::sleep(std::time::Duration::from_millis(200)).await;
    }
}
