//! The node under load: `preshape play` feeds it simulated 256 × 256 pairs at 10, 30 and 100 Hz
//! for 60 s each (`PRESHAPE_LOAD_RATES`, `PRESHAPE_LOAD_SECONDS` to change), and this counts the
//! GraspPlans that come back. Reported per rate: plans per second, pairs the node never planned
//! (replaced by a newer one while it worked), the longest gap between plans, the node's peak
//! RSS and how much its RSS moved after the first 10 s, and `play`'s peak anonymous memory (its
//! bag is memory-mapped, so file pages are left out). Not a timed test: figures for docs/PERFORMANCE.md.
//! Runs itself inside a private network namespace (`unshare -n`, as root), so no DDS packet
//! leaves the machine.

#[path = "support/netns.rs"]
mod netns;

use preshape_ros::wire::msgs::preshape_msgs::msg::GraspPlan;
use preshape_ros::wire::msgs::RosMessage;
use ros2_client::{NodeName, NodeOptions};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_preshape");
const WARM_UP: f64 = 10.0;

/// A /proc/PID/status field in KiB (0 once the process is gone).
fn status_kib(pid: u32, field: &str) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(field))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// A simulated bag of `frames` pairs, one a second of log time, made once.
fn bag(frames: usize) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join(format!("load-{frames}.mcap"));
    if !path.exists() {
        let ok = Command::new(BIN)
            .args([
                "simulate",
                "--frames",
                &frames.to_string(),
                "--noise",
                "0.0005",
                "--bag",
            ])
            .arg(&path)
            .stdout(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "preshape simulate --bag {}", path.display());
    }
    path
}

struct Run {
    rate: f64,
    sent: usize,
    plans: usize,
    seconds: f64,
    longest_gap: f64,
    node_peak_kib: u64,
    node_after_warm_up_kib: u64,
    node_end_kib: u64,
    play_peak_anon_kib: u64,
    /// The node's RSS every 10 s from the first plan, MB.
    node_by_10s: Vec<u64>,
}

fn run(rate: f64, seconds: f64) -> Run {
    let frames = (rate * seconds).round() as usize;
    let bag = bag(frames);
    let log = std::fs::File::create(Path::new(env!("CARGO_TARGET_TMPDIR")).join("load-node.log"))
        .unwrap();
    let mut node_proc = Command::new(BIN).arg("node").stderr(log).spawn().unwrap();
    let ctx = preshape_ros::wire::context().unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/", "load_bench").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let t_plan = node
        .create_topic(
            &ros2_client::Name::parse("/preshape/grasp_plan").unwrap(),
            preshape_ros::wire::type_name(GraspPlan::TYPE_NAME),
            &preshape_ros::wire::qos::reliable(10),
        )
        .unwrap();
    let sub = node
        .create_subscription::<GraspPlan>(&t_plan, None)
        .unwrap();
    let mut play = Command::new(BIN)
        .args(["play", "--delay", "3", "--rate", &rate.to_string()])
        .arg(&bag)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (node_pid, play_pid) = (node_proc.id(), play.id());
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let spinner = node.spinner().unwrap();
    let (stamps, rss, play_peak) = rt.block_on(async {
        let spin = tokio::spawn(spinner.spin());
        let start = Instant::now();
        let mut stamps: Vec<f64> = Vec::new();
        let mut rss: Vec<(f64, u64)> = Vec::new();
        let mut play_peak = 0u64;
        let mut sample = tokio::time::interval(Duration::from_millis(500));
        let mut play_done: Option<Instant> = None;
        loop {
            tokio::select! {
                got = sub.async_take() => {
                    if got.is_ok() {
                        stamps.push(start.elapsed().as_secs_f64());
                    }
                }
                _ = sample.tick() => {
                    rss.push((start.elapsed().as_secs_f64(), status_kib(node_pid, "VmRSS:")));
                    play_peak = play_peak.max(status_kib(play_pid, "RssAnon:"));
                    if play_done.is_none() && play.try_wait().ok().flatten().is_some() {
                        play_done = Some(Instant::now());
                    }
                    if play_done.is_some_and(|t| t.elapsed() > Duration::from_secs(2)) {
                        break;
                    }
                }
            }
        }
        node.stop_spinner();
        let _ = spin.await;
        (stamps, rss, play_peak)
    });
    let _ = Command::new("kill")
        .args(["-INT", &node_pid.to_string()])
        .status();
    let _ = node_proc.wait();
    // Plans from the first to the last: the rate the node kept up.
    let span = match (stamps.first(), stamps.last()) {
        (Some(a), Some(b)) if b > a => b - a,
        _ => f64::NAN,
    };
    let longest_gap = stamps.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    let first = stamps.first().copied().unwrap_or(0.0);
    let after_warm_up = rss
        .iter()
        .find(|(t, _)| *t >= first + WARM_UP)
        .map_or(0, |r| r.1);
    let end = stamps.last().copied().unwrap_or(0.0);
    let at_end = rss.iter().rev().find(|(t, _)| *t <= end).map_or(0, |r| r.1);
    Run {
        rate,
        sent: frames,
        plans: stamps.len(),
        seconds: span,
        longest_gap,
        node_peak_kib: rss.iter().map(|r| r.1).max().unwrap_or(0),
        node_after_warm_up_kib: after_warm_up,
        node_end_kib: at_end,
        play_peak_anon_kib: play_peak,
        node_by_10s: (0..)
            .map(|k| first + 10.0 * k as f64)
            .take_while(|t| *t <= end)
            .filter_map(|t| rss.iter().find(|(s, _)| *s >= t).map(|r| r.1 / 1024))
            .collect(),
    }
}

/// `preshape replay` over a bag of `frames` pairs, writing its output bag: peak anonymous
/// memory (the bags are memory-mapped or streamed, so file pages are left out) and pairs a
/// second.
fn replay(frames: usize) -> (u64, f64) {
    let bag = bag(frames);
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("load-replay-out.mcap");
    let start = Instant::now();
    let mut child = Command::new(BIN)
        .arg("replay")
        .arg(&bag)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut peak = 0u64;
    while child.try_wait().ok().flatten().is_none() {
        peak = peak.max(status_kib(child.id(), "RssAnon:"));
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = std::fs::remove_file(&out);
    (peak, frames as f64 / start.elapsed().as_secs_f64())
}

fn main() {
    netns::run_inside_private_namespace();
    let rates: Vec<f64> = std::env::var("PRESHAPE_LOAD_RATES")
        .unwrap_or_else(|_| "10,30,100".into())
        .split(',')
        .filter_map(|r| r.trim().parse().ok())
        .collect();
    let seconds: f64 = std::env::var("PRESHAPE_LOAD_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    println!("the node under load: play → node → plans, {seconds} s per rate, 256 × 256 pairs, loopback, private namespace");
    println!("  rate    pairs  plans  plans/s  not planned  longest gap  node peak RSS  node RSS after 10 s → end  play peak anon");
    let mut sizes = Vec::new();
    for rate in rates {
        sizes.push((rate * seconds).round() as usize);
        let r = run(rate, seconds);
        println!(
            "  {:>4} Hz {:>6} {:>6} {:>8.1} {:>12} {:>10.0} ms {:>11.0} MB {:>11.0} → {:.0} MB ({:+.1}%) {:>11.0} MB",
            r.rate,
            r.sent,
            r.plans,
            r.plans as f64 / r.seconds,
            r.sent.saturating_sub(r.plans),
            r.longest_gap * 1e3,
            r.node_peak_kib as f64 / 1024.0,
            r.node_after_warm_up_kib as f64 / 1024.0,
            r.node_end_kib as f64 / 1024.0,
            (r.node_end_kib as f64 / r.node_after_warm_up_kib.max(1) as f64 - 1.0) * 100.0,
            r.play_peak_anon_kib as f64 / 1024.0,
        );
        println!(
            "          node RSS every 10 s from the first plan: {:?} MB",
            r.node_by_10s
        );
    }
    println!("replay (no DDS), writing its output bag: peak anonymous memory by bag length");
    for frames in sizes {
        let (peak, rate) = replay(frames);
        println!(
            "  {frames:>6} pairs: {:>6.1} MB, {rate:.0} pairs/s",
            peak as f64 / 1024.0
        );
    }
}
