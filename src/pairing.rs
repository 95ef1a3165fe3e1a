//! Pairing the striper views' clouds by stamp, shared by replay and the node: the newest cloud of
//! each view is kept; when every view has one and their stamps lie within the tolerance, they
//! form a pair. Malformed and out-of-order clouds are refused with a reason.

use crate::msgs::sensor_msgs::msg::PointCloud2;
use crate::pointcloud;

pub struct Pairer {
    latest: Vec<Option<(PointCloud2, u64)>>,
    last_paired: i64,
    tolerance_ns: i64,
    max_points: u64,
}

pub enum Push {
    /// Kept; waiting for the other views.
    Waiting,
    /// A pair (one cloud per view, in view order), with each cloud's receive time.
    Pair(Vec<(PointCloud2, u64)>),
    Rejected(String),
}

impl Pairer {
    pub fn new(views: usize, tolerance: f64, max_points: u64) -> Self {
        Pairer {
            latest: vec![None; views],
            last_paired: i64::MIN,
            tolerance_ns: (tolerance * 1e9) as i64,
            max_points,
        }
    }

    pub fn push(&mut self, view: usize, cloud: PointCloud2, received: u64) -> Push {
        if let Err(e) = pointcloud::validate(&cloud, self.max_points) {
            return Push::Rejected(format!("malformed PointCloud2: {e}"));
        }
        if cloud.header.stamp.as_nanos() <= self.last_paired {
            return Push::Rejected("out of order (older than the last pair)".into());
        }
        self.latest[view] = Some((cloud, received));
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
