//! `preshape play`: a bag's messages published on DDS with their recorded timing, like
//! `ros2 bag play`.

use crate::wire::{dds, qos};
use crate::RosError;

type Sender = Box<dyn Fn(&[u8]) -> Result<(), RosError>>;

/// Publishes a bag's messages on DDS with their recorded timing (like `ros2 bag play`), after
/// `delay` seconds for discovery. Topics of unknown types are skipped with a warning. With
/// `clock` (Hz), the bag's time goes out on `/clock` that often and before each message, as
/// `ros2 bag play --clock` does, for nodes with `use_sim_time`.
pub fn play(
    path: &std::path::Path,
    delay: f64,
    rate: f64,
    clock: Option<f64>,
) -> Result<(), RosError> {
    let delay = super::options::seconds("play", "--delay", delay)?;
    let in_range = |v: f64| v.is_finite() && v > 0.0 && v <= 1000.0;
    if !in_range(rate) {
        return Err(RosError::BadValue {
            tool: "play",
            option: "--rate",
            value: rate,
            why: "must lie in (0, 1000] (1: recorded speed)".into(),
        });
    }
    if let Some(hz) = clock.filter(|hz| !in_range(*hz)) {
        return Err(RosError::BadValue {
            tool: "play",
            option: "--clock",
            value: hz,
            why: "must lie in (0, 1000] Hz".into(),
        });
    }
    // Two passes over the bag, one message at a time: the topics first (their
    // publishers must exist before the discovery delay), then the publishing.
    let reader = crate::bag::BagReader::open(path)?;
    let (channels, t0, mut stopped) = channels(&reader);
    let mut node = dds::tool_node("preshape_play")?;
    let senders = senders(&mut node, &channels)?;
    let clock = match clock {
        Some(hz) => Some((clock_publisher(&mut node)?, hz)),
        None => None,
    };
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
            let timeline = Timeline { start, t0, rate };
            timeline.wait_for(m.log_time, clock.as_ref()).await;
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

/// The bag's time against the wall's: the bag's `t0` played at `start`, at `rate`.
struct Timeline {
    start: tokio::time::Instant,
    t0: u64,
    rate: f64,
}

type ClockPublisher = ros2_client::Publisher<crate::wire::msgs::rosgraph_msgs::msg::Clock>;

impl Timeline {
    /// Waits until the bag's `log_time` comes; with a clock (publisher, Hz), publishes the
    /// bag's time that often meanwhile and `log_time` at the end.
    async fn wait_for(&self, log_time: u64, clock: Option<&(ClockPublisher, f64)>) {
        let due = self.start
            + std::time::Duration::from_nanos(
                (log_time.saturating_sub(self.t0) as f64 / self.rate) as u64,
            );
        let Some((p, hz)) = clock else {
            return tokio::time::sleep_until(due).await;
        };
        let tick = std::time::Duration::from_secs_f64(1.0 / hz);
        while tokio::time::Instant::now() + tick < due {
            tokio::time::sleep(tick).await;
            let played = (tokio::time::Instant::now() - self.start).as_nanos() as f64;
            publish_clock(p, (self.t0 + (played * self.rate) as u64).min(log_time));
        }
        tokio::time::sleep_until(due).await;
        publish_clock(p, log_time);
    }
}

fn clock_publisher(node: &mut dds::DdsNode) -> Result<ClockPublisher, RosError> {
    let topic = dds::topic(
        node,
        "/clock",
        "rosgraph_msgs/msg/Clock",
        &qos::for_tool("/clock"),
        dds::End::Writer,
    )?;
    node.create_publisher(&topic, None)
        .map_err(|e| RosError::topic("/clock", e))
}

fn publish_clock(p: &ClockPublisher, ns: u64) {
    use crate::wire::msgs::builtin_interfaces::msg::Time;
    let clock = Time {
        sec: (ns / 1_000_000_000).min(i32::MAX as u64) as i32,
        nanosec: (ns % 1_000_000_000) as u32,
    };
    if let Err(e) = p.publish(crate::wire::msgs::rosgraph_msgs::msg::Clock { clock }) {
        eprintln!("[play] /clock: {e}");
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
