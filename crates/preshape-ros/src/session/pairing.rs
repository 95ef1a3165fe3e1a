//! Pairing the striper views' clouds by stamp, shared by replay and the node: the newest cloud of
//! each view is kept; when every view has one and their stamps lie within the tolerance, they
//! form a pair. Malformed and out-of-order clouds are refused with a reason.
//!
//! Time that jumps back (a bag played again, a simulator reset) follows tf2's convention: a cloud
//! more than [`JUMP_BACK`] older than the last pair clears the pairing state, and the caller
//! logs it. A cloud stamped more than [`MAX_AHEAD`] after its arrival is refused: one such pair
//! would otherwise make every later, correct cloud look out of order.

use crate::wire::msgs::sensor_msgs::msg::PointCloud2;
use crate::wire::pointcloud;

/// A cloud this much older than the last pair is a jump back in time, not a late cloud, ns.
pub const JUMP_BACK: i64 = 1_000_000_000;
/// A cloud stamped this much after its arrival is refused, ns (60 s).
pub const MAX_AHEAD: i64 = 60_000_000_000;

/// The newest cloud of each view, paired by stamp.
pub struct Pairer {
    /// The jumps back in time seen so far: (the last pair's stamp, the new cloud's), ns.
    jumps: Vec<(i64, i64)>,
    latest: Vec<Option<(PointCloud2, u64)>>,
    last_paired: i64,
    tolerance_ns: i64,
    max_points: u64,
    /// Plan a view alone when the other views' next cloud comes too late to pair with it.
    pub single_view: bool,
}

/// What a cloud's arrival led to.
pub enum Push {
    /// Kept; waiting for the other views.
    Waiting,
    /// A pair (one cloud per view, in view order), with each cloud's receive time; with
    /// `single_view`, a lone cloud whose partner came too late.
    Pair(Vec<(PointCloud2, u64)>),
    /// Refused, with the reason.
    Rejected(String),
}

impl Pairer {
    /// A pairer for `views` views, `tolerance` s apart at most, clouds of up to `max_points`.
    pub fn new(views: usize, tolerance: f64, max_points: u64) -> Self {
        Pairer {
            jumps: Vec::new(),
            latest: vec![None; views],
            last_paired: i64::MIN,
            // Finite and in range: SessionConfig checks it.
            tolerance_ns: (tolerance * 1e9) as i64,
            max_points,
            single_view: false,
        }
    }

    /// The jumps back in time since the last call, (last pair's stamp, new cloud's stamp) ns:
    /// each cleared the pairing state.
    pub fn take_jumps(&mut self) -> Vec<(i64, i64)> {
        std::mem::take(&mut self.jumps)
    }

    /// Takes view `view`'s cloud, received at `received` ns since the epoch (0: unknown; the
    /// stamp is then not checked against it).
    pub fn push(&mut self, view: usize, cloud: PointCloud2, received: u64) -> Push {
        if let Err(e) = pointcloud::validate(&cloud, self.max_points) {
            return Push::Rejected(format!("malformed PointCloud2: {e}"));
        }
        let stamp = cloud.header.stamp.as_nanos();
        let arrival = i64::try_from(received).unwrap_or(i64::MAX);
        if received > 0 && stamp.saturating_sub(arrival) > MAX_AHEAD {
            return Push::Rejected(format!(
                "stamped {:.0} s after its arrival (at most {} s ahead): a clock far ahead",
                (stamp - arrival) as f64 * 1e-9,
                MAX_AHEAD / 1_000_000_000
            ));
        }
        if stamp <= self.last_paired {
            if self.last_paired.saturating_sub(stamp) <= JUMP_BACK {
                return Push::Rejected("out of order (older than the last pair)".into());
            }
            // Time went back: start again from this cloud.
            if self.jumps.len() < 64 {
                self.jumps.push((self.last_paired, stamp));
            }
            self.last_paired = i64::MIN;
            self.latest.iter_mut().for_each(|c| *c = None);
        }
        // Another view's waiting cloud that this one is too new to pair with is stale: planned
        // alone (single_view) or dropped.
        let stale: Vec<usize> = (0..self.latest.len())
            .filter(|&u| {
                u != view
                    && self.latest[u]
                        .as_ref()
                        .is_some_and(|(c, _)| stamp - c.header.stamp.as_nanos() > self.tolerance_ns)
            })
            .collect();
        let mut lone = None;
        for u in stale {
            let old = self.latest[u].take().expect("stale cloud present");
            if self.single_view && lone.is_none() {
                lone = Some(old);
            }
        }
        self.latest[view] = Some((cloud, received));
        if let Some(old) = lone {
            self.last_paired = old.0.header.stamp.as_nanos();
            return Push::Pair(vec![old]);
        }
        let stamps: Vec<i64> = self
            .latest
            .iter()
            .flatten()
            .map(|(c, _)| c.header.stamp.as_nanos())
            .collect();
        if stamps.len() < self.latest.len() {
            return Push::Waiting;
        }
        let (lo, hi) = (*stamps.iter().min().unwrap(), *stamps.iter().max().unwrap());
        if hi - lo > self.tolerance_ns {
            return Push::Waiting; // the lagging view's next cloud may match
        }
        self.last_paired = hi;
        Push::Pair(
            self.latest
                .iter_mut()
                .map(|c| c.take().expect("every view present"))
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::msgs::builtin_interfaces::msg::Time;

    fn cloud(t: f64) -> PointCloud2 {
        let h = crate::wire::msgs::std_msgs::msg::Header {
            stamp: Time::from_secs(t),
            frame_id: "f".into(),
        };
        pointcloud::build(h, 1, 1, &[[0.0, 0.0, 0.3]], &[0])
    }

    #[test]
    fn pairs_by_stamp_and_handles_late_views() {
        let mut p = Pairer::new(2, 0.05, 100);
        assert!(matches!(p.push(0, cloud(1.0), 0), Push::Waiting));
        assert!(matches!(p.push(1, cloud(1.02), 0), Push::Pair(v) if v.len() == 2));
        // Out of order.
        assert!(matches!(p.push(0, cloud(0.5), 0), Push::Rejected(_)));
        // View 1 comes 0.5 s late: without single_view the old view-0 cloud is dropped.
        assert!(matches!(p.push(0, cloud(2.0), 0), Push::Waiting));
        assert!(matches!(p.push(1, cloud(2.5), 0), Push::Waiting));
        assert!(matches!(p.push(0, cloud(2.51), 0), Push::Pair(v) if v.len() == 2));
        // With single_view the late partner's cloud is planned alone.
        p.single_view = true;
        assert!(matches!(p.push(0, cloud(3.0), 0), Push::Waiting));
        match p.push(1, cloud(3.5), 0) {
            Push::Pair(v) => assert_eq!((v.len(), v[0].0.header.stamp.sec), (1, 3)),
            _ => panic!("expected a lone view"),
        }
    }

    #[test]
    fn a_far_future_pair_is_refused_and_time_going_back_starts_again() {
        let mut p = Pairer::new(2, 0.05, 100);
        let at = |t: f64| (t * 1e9) as u64;
        // Stamped 2^31 - 1 s, arriving at 1000 s: refused, so it cannot blind the pairer.
        let far = 2147483647.0;
        assert!(
            matches!(p.push(0, cloud(far), at(1000.0)), Push::Rejected(w) if w.contains("ahead"))
        );
        assert!(matches!(
            p.push(0, cloud(1000.0), at(1000.0)),
            Push::Waiting
        ));
        assert!(matches!(
            p.push(1, cloud(1000.01), at(1000.0)),
            Push::Pair(_)
        ));
        assert!(p.take_jumps().is_empty());
        // A cloud 0.5 s older than the last pair is a late one: refused.
        assert!(
            matches!(p.push(0, cloud(999.5), at(1000.1)), Push::Rejected(w) if w.contains("out of order"))
        );
        // The bag played again from its start, 900 s back: a jump, noted, and pairs resume.
        assert!(matches!(p.push(0, cloud(100.0), at(1001.0)), Push::Waiting));
        let ns = |t: f64| cloud(t).header.stamp.as_nanos();
        assert_eq!(p.take_jumps(), vec![(ns(1000.01), ns(100.0))]);
        assert!(matches!(p.push(1, cloud(100.02), at(1001.0)), Push::Pair(v) if v.len() == 2));
        assert!(p.take_jumps().is_empty());
        // Without an arrival time (0) the stamp is not checked against it.
        assert!(matches!(p.push(0, cloud(far), 0), Push::Waiting));
    }
}
