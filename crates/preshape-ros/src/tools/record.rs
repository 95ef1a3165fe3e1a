//! `preshape record`: topics recorded into a rosbag2 directory (or one MCAP file), like
//! `ros2 bag record`.

use crate::wire::{dds, qos};
use crate::RosError;

/// Records topics (like `ros2 bag record -o out`) until SIGINT, SIGTERM or `duration` seconds:
/// into a new rosbag2 directory `out`, or an MCAP file when `out` ends in `.mcap`. `topics` pairs each topic with its type (`pkg/msg/Type`, one preshape knows).
pub fn record(
    out: &std::path::Path,
    topics: &[(String, String)],
    duration: Option<f64>,
) -> Result<(), RosError> {
    use crate::bag::{BagMessage, BagWriter};
    let duration = duration
        .map(|d| super::options::seconds("record", "--duration", d))
        .transpose()?;
    let mut node = dds::tool_node(&format!("preshape_record_{}", std::process::id()))?;
    let rt = dds::runtime(2)?;
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<BagMessage>();
    let _guard = rt.enter();
    for (topic, ty) in topics {
        let t = dds::topic(
            &mut node,
            topic,
            ty,
            &qos::for_tool(topic),
            dds::End::Reader,
        )?;
        with_known_type!(ty.as_str(), T => {
            let sub = node.create_subscription::<T>(&t, None).map_err(|e| RosError::topic(topic, e))?;
            let (tx, topic) = (tx.clone(), topic.clone());
            tokio::spawn(async move {
                while let Ok((m, _)) = sub.async_take().await {
                    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
                    let msg = BagMessage {
                        topic: topic.clone(),
                        schema_name: <T as crate::wire::msgs::RosMessage>::TYPE_NAME.into(),
                        schema_encoding: "ros2msg".into(),
                        schema_data: <T as crate::wire::msgs::RosMessage>::DEFINITION.as_bytes().to_vec(),
                        message_encoding: "cdr".into(),
                        log_time: now,
                        publish_time: now,
                        data: crate::wire::msgs::encode(&m),
                    };
                    if tx.send(msg).is_err() {
                        break;
                    }
                }
            });
        }, return Err(RosError::UnknownType { tool: "record", ty: ty.clone(), context: format!("of {topic} ") }));
    }
    drop(tx);
    let mut w = BagWriter::create(out)?;
    let spinner = node.spinner().map_err(|e| RosError::dds("spinner", e))?;
    let n = rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        let mut shutdown = dds::Shutdown::listen()?;
        // No --duration: until interrupted.
        let stop = async {
            match duration {
                Some(d) => tokio::time::sleep(d).await,
                None => std::future::pending().await,
            }
        };
        tokio::pin!(stop);
        let mut n = 0usize;
        loop {
            tokio::select! {
                _ = shutdown.recv() => break,
                _ = &mut stop => break,
                m = rx.recv() => match m {
                    Some(m) => { w.write_raw(&m)?; n += 1; }
                    None => break,
                },
            }
        }
        node.stop_spinner();
        let _ = spin.await;
        Ok::<usize, RosError>(n)
    })?;
    w.finish()?;
    eprintln!("[record] {n} messages to {}", out.display());
    Ok(())
}
