//! `preshape play`: a bag's messages published on DDS with their recorded timing, like
//! `ros2 bag play`.

use crate::wire::{dds, qos};
use crate::RosError;

type Sender = Box<dyn Fn(&[u8]) -> Result<(), RosError>>;

/// Publishes a bag's messages on DDS with their recorded timing (like `ros2 bag play`), after
/// `delay` seconds for discovery. Topics of unknown types are skipped with a warning.
pub fn play(path: &std::path::Path, delay: f64, rate: f64) -> Result<(), RosError> {
    let delay = super::options::seconds("play", "--delay", delay)?;
    if !(rate.is_finite() && rate > 0.0 && rate <= 1000.0) {
        return Err(RosError::BadValue {
            tool: "play",
            option: "--rate",
            value: rate,
            why: "must lie in (0, 1000] (1: recorded speed)".into(),
        });
    }
    // Two passes over the bag, one message at a time: the topics first (their
    // publishers must exist before the discovery delay), then the publishing.
    let reader = crate::bag::BagReader::open(path)?;
    let (channels, t0, mut stopped) = channels(&reader);
    let mut node = dds::tool_node("preshape_play")?;
    let senders = senders(&mut node, &channels)?;
    let rt = dds::runtime(1)?;
    let spinner = node.spinner().map_err(|e| RosError::dds("spinner", e))?;
    let mut published = 0usize;
    rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        tokio::time::sleep(delay).await;
        let start = tokio::time::Instant::now();
        let t0 = t0.unwrap_or(0);
        for m in reader.messages() {
            // A read error ends the bag: the first pass's, or one that came since (the file
            // cut while it is played).
            let m = match m {
                Ok(m) => m,
                Err(e) => {
                    stopped = Some(e.to_string());
                    break;
                }
            };
            published += 1;
            let due = start
                + std::time::Duration::from_nanos(
                    ((m.log_time.saturating_sub(t0)) as f64 / rate) as u64,
                );
            tokio::time::sleep_until(due).await;
            if let Some(s) = senders.get(&m.topic) {
                if let Err(e) = s(&m.data) {
                    eprintln!("[play] {}: {e}", m.topic);
                }
            }
        }
        // Give reliable writers time to deliver before the participant goes away.
        tokio::time::sleep(std::time::Duration::from_secs(1)).await;
        node.stop_spinner();
        let _ = spin.await;
    });
    eprintln!(
        "[play] published {published} messages from {}",
        path.display()
    );
    match stopped {
        Some(why) => Err(RosError::Stopped {
            messages: published,
            why,
        }),
        None => Ok(()),
    }
}

/// The bag's topics with their types, in order of first appearance, the first message's time,
/// and why reading stopped early, if it did.
#[allow(clippy::type_complexity)]
fn channels(
    reader: &crate::bag::BagReader,
) -> (Vec<(String, String)>, Option<u64>, Option<String>) {
    let mut channels: Vec<(String, String)> = Vec::new();
    let (mut t0, mut stopped) = (None, None);
    for m in reader.messages() {
        match m {
            Ok(m) => {
                t0.get_or_insert(m.log_time);
                if !channels.iter().any(|(t, _)| *t == m.topic) {
                    channels.push((m.topic, m.schema_name));
                }
            }
            Err(e) => stopped = Some(e.to_string()),
        }
    }
    (channels, t0, stopped)
}

/// A publisher for each topic of a known type, as a function from the recorded bytes.
fn senders(
    node: &mut dds::DdsNode,
    channels: &[(String, String)],
) -> Result<std::collections::HashMap<String, Sender>, RosError> {
    let mut senders: std::collections::HashMap<String, Sender> = std::collections::HashMap::new();
    for (name, schema_name) in channels {
        let topic = dds::topic(
            node,
            name,
            schema_name,
            &qos::for_tool(name),
            dds::End::Writer,
        )?;
        let sender: Option<Sender> = with_known_type!(schema_name.as_str(), T => {
            let p = node.create_publisher::<T>(&topic, None).map_err(|e| RosError::topic(name, e))?;
            let topic_name = name.clone();
            Some(Box::new(move |data: &[u8]| {
                let msg: T = crate::wire::msgs::decode(data)?;
                p.publish(msg).map_err(|e| RosError::topic(&topic_name, e))
            }) as Sender)
        }, {
            eprintln!("[play] skipping {name} ({schema_name}): type not known to preshape");
            None
        });
        if let Some(s) = sender {
            senders.insert(name.clone(), s);
        }
    }
    Ok(senders)
}
