//! `preshape echo`: a topic's messages printed as YAML, like `ros2 topic echo`.

use crate::wire::{dds, qos};
use crate::RosError;

/// YAML of a message, with any array longer than 32 elements shown by its length (as
/// `ros2 topic echo` does with --no-arr for long data).
pub fn to_yaml<T: serde::Serialize>(msg: &T) -> String {
    fn elide(v: serde_yaml_ng::Value) -> serde_yaml_ng::Value {
        use serde_yaml_ng::Value;
        match v {
            Value::Sequence(s) if s.len() > 32 => {
                Value::String(format!("<sequence of {} elements>", s.len()))
            }
            Value::Sequence(s) => Value::Sequence(s.into_iter().map(elide).collect()),
            Value::Mapping(m) => {
                Value::Mapping(m.into_iter().map(|(k, v)| (k, elide(v))).collect())
            }
            other => other,
        }
    }
    let v = serde_yaml_ng::to_value(msg).unwrap_or(serde_yaml_ng::Value::Null);
    serde_yaml_ng::to_string(&elide(v)).unwrap_or_default()
}

/// Prints a topic's messages as YAML (like `ros2 topic echo`), `count` of them (0: until
/// interrupted), or fails after `timeout` seconds without one.
pub fn echo(topic: &str, ty: &str, count: usize, timeout: f64) -> Result<(), RosError> {
    super::options::seconds("echo", "--timeout", timeout)?;
    let node = dds::tool_node(&format!("preshape_echo_{}", std::process::id()))?;
    let rt = dds::runtime(1)?;
    // The two rcl_interfaces messages every node publishes, as ros2-client defines them.
    if ty == "rcl_interfaces/msg/Log" {
        return echo_as::<ros2_client::Log>(node, ty, rt, topic, count, timeout);
    }
    if ty == "rcl_interfaces/msg/ParameterEvent" {
        type Event = ros2_client::parameters::raw::ParameterEvent;
        return echo_as::<Event>(node, ty, rt, topic, count, timeout);
    }
    with_known_type!(ty, T => echo_as::<T>(node, ty, rt, topic, count, timeout), Err(RosError::UnknownType { tool: "echo", ty: ty.into(), context: String::new() }))
}

fn echo_as<T: serde::de::DeserializeOwned + serde::Serialize + 'static>(
    mut node: dds::DdsNode,
    ty: &str,
    rt: tokio::runtime::Runtime,
    topic: &str,
    count: usize,
    timeout: f64,
) -> Result<(), RosError> {
    let t = dds::topic(
        &mut node,
        topic,
        ty,
        &qos::for_tool(topic),
        dds::End::Reader,
    )?;
    let sub = node
        .create_subscription::<T>(&t, None)
        .map_err(|e| RosError::topic(topic, e))?;
    let spinner = node.spinner().map_err(|e| RosError::dds("spinner", e))?;
    rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        let mut shutdown = dds::Shutdown::listen()?;
        let mut seen = 0usize;
        let res = loop {
            let next = tokio::time::timeout(
                std::time::Duration::from_secs_f64(timeout),
                sub.async_take(),
            );
            tokio::select! {
                _ = shutdown.recv() => break Ok(()),
                r = next => match r {
                    Err(_) => break Err(RosError::Timeout(format!("no message on {topic} within {timeout} s"))),
                    Ok(Err(e)) => eprintln!("[echo] {e:?}"),
                    Ok(Ok((m, _))) => {
                        println!("{}---", to_yaml(&m));
                        seen += 1;
                        if count > 0 && seen >= count {
                            break Ok(());
                        }
                    }
                },
            }
        };
        node.stop_spinner();
        let _ = spin.await;
        res
    })
}
