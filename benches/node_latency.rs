//! End-to-end latency of the node over DDS: a set of clouds published → its GraspPlan received,
//! p50 and p99; and the node's own share (latency less the pipeline's stage timings it reports).
//! By default the striper's cuboid bag (2 × 256 × 256) at 10 Hz; `PRESHAPE_BENCH_BAG` names
//! another shipped bag (its cloud topics are found in it, e.g. `camera_clutter.mcap`: 2 ×
//! 640 × 480) and `PRESHAPE_BENCH_HZ` the rate. Runs itself inside a private network namespace
//! (`unshare -n`, as root), so no DDS packet leaves the machine.

#[path = "support/netns.rs"]
mod netns;

use preshape_ros::wire::msgs::builtin_interfaces::msg::Time;
use preshape_ros::wire::msgs::preshape_msgs::msg::GraspPlan;
use preshape_ros::wire::msgs::sensor_msgs::msg::PointCloud2;
use preshape_ros::wire::msgs::tf2_msgs::msg::TFMessage;
use preshape_ros::wire::msgs::{decode, RosMessage};
use ros2_client::{NodeName, NodeOptions};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

const PAIRS: usize = 60;

fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

fn main() {
    netns::run_inside_private_namespace();
    let name = std::env::var("PRESHAPE_BENCH_BAG").unwrap_or_else(|_| "cuboid.mcap".into());
    let hz: f64 = std::env::var("PRESHAPE_BENCH_HZ")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|v: &f64| v.is_finite() && *v > 0.0 && *v <= 100.0)
        .unwrap_or(10.0);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("bags")
        .join(&name);
    let topics = preshape_ros::bag::BagReader::open(&path)
        .unwrap()
        .cloud_topics()
        .unwrap();
    let bag = preshape_ros::bag::read(&path).unwrap();
    let tf: TFMessage =
        decode(&bag.iter().find(|m| m.topic == "/tf_static").unwrap().data).unwrap();
    let clouds: Vec<PointCloud2> = topics
        .iter()
        .map(|t| decode(&bag.iter().find(|m| &m.topic == t).unwrap().data).unwrap())
        .collect();
    let list = topics
        .iter()
        .map(|t| format!("'{t}'"))
        .collect::<Vec<_>>()
        .join(",");
    let mut node_proc = std::process::Command::new(env!("CARGO_BIN_EXE_preshape"))
        .args(["node", "--ros-args", "-p"])
        .arg(format!("cloud_topics:=[{list}]"))
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let ctx = preshape_ros::wire::context().unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/", "latency_bench").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let topic =
        |node: &mut ros2_client::Node, name: &str, ty: &str, q: &ros2_client::QosProfile| {
            node.create_topic(
                &ros2_client::Name::parse(name).unwrap(),
                preshape_ros::wire::type_name(ty),
                q,
            )
            .unwrap()
        };
    let qos = preshape_ros::wire::qos::reliable(10);
    let latched = preshape_ros::wire::qos::latched();
    let t_tf = topic(&mut node, "/tf_static", TFMessage::TYPE_NAME, &latched);
    let tf_pub = node.create_publisher::<TFMessage>(&t_tf, None).unwrap();
    let pubs: Vec<_> = topics
        .iter()
        .map(|t| {
            let t = topic(&mut node, t, PointCloud2::TYPE_NAME, &qos);
            node.create_publisher::<PointCloud2>(&t, None).unwrap()
        })
        .collect();
    let t_plan = topic(
        &mut node,
        "/preshape/grasp_plan",
        GraspPlan::TYPE_NAME,
        &qos,
    );
    let sub = node
        .create_subscription::<GraspPlan>(&t_plan, None)
        .unwrap();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let spinner = node.spinner().unwrap();
    let (lat, own) = rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        tokio::time::sleep(Duration::from_secs(3)).await; // discovery
        tf_pub.publish(tf).unwrap();
        let receiver = async {
            let (mut lat, mut own) = (Vec::new(), Vec::new());
            while lat.len() < PAIRS {
                match tokio::time::timeout(Duration::from_secs(10), sub.async_take()).await {
                    Ok(Ok((p, _))) => {
                        let l = now() - p.header.stamp.as_secs();
                        // The whole stages only: "planning" already holds features … quality.
                        let whole = ["decode", "segmentation", "objects", "planning"];
                        let stages: f64 = p
                            .timings
                            .iter()
                            .filter(|t| whole.contains(&t.stage.as_str()))
                            .map(|t| t.seconds)
                            .sum();
                        if lat.is_empty() && l > 1.0 {
                            continue; // a plan from before the measurement
                        }
                        lat.push(l);
                        own.push(l - stages);
                    }
                    _ => break,
                }
            }
            (lat, own)
        };
        let sender = async {
            let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / hz));
            // At a rate above the node's own, newer pairs replace waiting ones: send enough
            // that PAIRS plans come back.
            for _ in 0..(PAIRS as f64 * (hz / 5.0).max(1.0)) as usize + 5 {
                tick.tick().await;
                let stamp = Time::from_secs(now());
                for (p, c) in pubs.iter().zip(&clouds) {
                    let mut c = c.clone();
                    c.header.stamp = stamp.clone();
                    p.publish(c).unwrap();
                }
            }
        };
        let (r, _) = tokio::join!(receiver, sender);
        node.stop_spinner();
        let _ = spin.await;
        r
    });
    let _ = node_proc.kill();
    let _ = node_proc.wait();
    let pct = |v: &[f64], p: f64| {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s[((s.len() - 1) as f64 * p).round() as usize]
    };
    if lat.is_empty() {
        eprintln!("no GraspPlan received");
        std::process::exit(1);
    }
    let (w, h) = (clouds[0].width, clouds[0].height);
    println!(
        "node end-to-end latency at {hz} Hz over {} plans ({name}: {} × {w} × {h} clouds, loopback, private namespace):",
        lat.len(),
        clouds.len()
    );
    println!(
        "  pair published -> GraspPlan received: p50 {:.1} ms, p99 {:.1} ms",
        pct(&lat, 0.5) * 1e3,
        pct(&lat, 0.99) * 1e3
    );
    println!("  of which outside the pipeline's stages (DDS, pairing, queueing): p50 {:.1} ms, p99 {:.1} ms", pct(&own, 0.5) * 1e3, pct(&own, 0.99) * 1e3);
}
