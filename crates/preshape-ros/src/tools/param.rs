//! `preshape param`: a node's parameters listed or read through its parameter services, like
//! `ros2 param list/get`.

use crate::wire::{dds, qos};
use crate::RosError;
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
};
use ros2_client::{Name, ServiceMapping, ServiceTypeName};

/// Lists a node's parameters, or prints the values of `names` (like `ros2 param list/get`),
/// through its parameter services.
pub fn param(target: &str, names: &[String], timeout: f64) -> Result<Vec<String>, RosError> {
    let deadline = super::options::seconds("param", "--timeout", timeout)?;
    let mut node = dds::tool_node(&format!("preshape_param_{}", std::process::id()))?;
    let qos = qos::reliable(10);
    let (ns, base) = target
        .rsplit_once('/')
        .map(|(a, b)| (if a.is_empty() { "/" } else { a }, b))
        .unwrap_or(("/", target));
    let svc = |s: &str| {
        Name::new(&format!("{}/{base}", ns.trim_end_matches('/')), s)
            .map_err(|e| RosError::dds(format!("service name {s} of {target}"), e))
    };
    let rt = dds::runtime(1)?;
    let spinner = node.spinner().map_err(|e| RosError::dds("spinner", e))?;
    let client = |service: &str, ty: &str| {
        let name = svc(service)?;
        let ty = ServiceTypeName::new("rcl_interfaces", ty);
        Ok::<_, RosError>((name, ty))
    };
    let (name, ty) = client("list_parameters", "ListParameters")?;
    let list = node
        .create_client::<ListParametersRequest, ListParametersResponse>(
            ServiceMapping::Enhanced,
            &name,
            &ty,
            qos.clone(),
            qos.clone(),
        )
        .map_err(|e| RosError::dds(format!("{name:?} client"), e))?;
    let (name, ty) = client("get_parameters", "GetParameters")?;
    let get = node
        .create_client::<GetParametersRequest, GetParametersResponse>(
            ServiceMapping::Enhanced,
            &name,
            &ty,
            qos.clone(),
            qos,
        )
        .map_err(|e| RosError::dds(format!("{name:?} client"), e))?;
    rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        let res = tokio::time::timeout(deadline, ask(&list, &get, names))
            .await
            .map_err(|_| {
                RosError::Timeout(format!(
                    "no answer from {target}'s parameter services within {timeout} s"
                ))
            });
        node.stop_spinner();
        let _ = spin.await;
        res
    })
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
