//! Pairing the striper views' clouds by stamp, shared by replay and the node: the newest cloud of
//! each view is kept; when every view has one and their stamps lie within the tolerance, they
//! form a pair. Malformed and out-of-order clouds are refused with a reason.

use crate::ros::msgs::sensor_msgs::msg::PointCloud2;
use crate::ros::pointcloud;

/// The newest cloud of each view, paired by stamp.
pub struct Pairer {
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
            latest: vec![None; views],
            last_paired: i64::MIN,
            tolerance_ns: (tolerance * 1e9) as i64,
            max_points,
            single_view: false,
        }
    }

    /// Takes view `view`'s cloud, received at `received` ns.
    pub fn push(&mut self, view: usize, cloud: PointCloud2, received: u64) -> Push {
        if let Err(e) = pointcloud::validate(&cloud, self.max_points) {
            return Push::Rejected(format!("malformed PointCloud2: {e}"));
        }
        if cloud.header.stamp.as_nanos() <= self.last_paired {
            return Push::Rejected("out of order (older than the last pair)".into());
        }
        // Another view's waiting cloud that this one is too new to pair with is stale: planned
        // alone (single_view) or dropped.
        let stamp = cloud.header.stamp.as_nanos();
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
    use crate::ros::msgs::builtin_interfaces::msg::Time;

    fn cloud(t: f64) -> PointCloud2 {
        let h = crate::ros::msgs::std_msgs::msg::Header {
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
}
