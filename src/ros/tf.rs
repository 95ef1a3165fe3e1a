//! The transforms of `/tf_static` and `/tf`, kept as tf2 keeps them: child → parent, the latest
//! wins, and transforms that are not poses refused with the reason. The buffer is bounded: at
//! most [`MAX_FRAMES`] frames, names of at most [`MAX_FRAME_NAME`] bytes; a flood of new frame
//! names is refused, not stored.

use crate::ros::msgs::tf2_msgs::msg::TFMessage;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::collections::HashMap;

/// The most frames the buffer holds (a robot has hundreds).
pub const MAX_FRAMES: usize = 10_000;
/// The longest frame name kept, bytes.
pub const MAX_FRAME_NAME: usize = 256;

/// Why a transform was left out.
#[derive(Debug, Clone, PartialEq)]
pub enum TfRefusal {
    /// A non-finite number, or a rotation quaternion that is not unit.
    NotAPose,
    /// A new frame when the buffer already holds [`MAX_FRAMES`].
    TooManyFrames,
    /// A frame name over [`MAX_FRAME_NAME`] bytes.
    NameTooLong,
}

/// A transform [`TfBuffer::add`] left out, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct RefusedTransform {
    /// Why.
    pub why: TfRefusal,
    /// The transform's parent frame.
    pub parent: String,
    /// Its child frame.
    pub child: String,
    /// As in the message, m.
    pub translation: [f64; 3],
    /// x, y, z, w as in the message.
    pub rotation: [f64; 4],
}

impl std::fmt::Display for RefusedTransform {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let ([x, y, z], [qx, qy, qz, qw]) = (self.translation, self.rotation);
        let short = |s: &str| s.chars().take(64).collect::<String>();
        let (parent, child) = (short(&self.parent), short(&self.child));
        match self.why {
            TfRefusal::NotAPose => write!(
                f,
                "transform {parent} -> {child} refused: translation ({x}, {y}, {z}), rotation \
                 (x y z w) ({qx}, {qy}, {qz}, {qw}) is not a pose"
            ),
            TfRefusal::TooManyFrames => write!(
                f,
                "transform {parent} -> {child} refused: already {MAX_FRAMES} frames"
            ),
            TfRefusal::NameTooLong => write!(
                f,
                "transform {parent}… -> {child}… refused: a frame name over {MAX_FRAME_NAME} bytes"
            ),
        }
    }
}

/// Transforms child → parent, latest wins.
#[derive(Default)]
pub struct TfBuffer {
    parent: HashMap<String, (String, Isometry3<f64>)>,
}

impl TfBuffer {
    /// Takes the message's transforms. Those that are not a pose (a non-finite number, or a
    /// rotation quaternion that is not unit) are left out, and a reason for each is returned:
    /// planning with them would give NaN patches and no grasp. tf2 ignores the same ones.
    pub fn add(&mut self, m: &TFMessage) -> Vec<RefusedTransform> {
        let mut refused = Vec::new();
        for t in &m.transforms {
            let (tr, q) = (&t.transform.translation, &t.transform.rotation);
            let strip = |s: &str| s.trim_start_matches('/').to_string();
            let (parent, child) = (strip(&t.header.frame_id), strip(&t.child_frame_id));
            let refuse = |why| RefusedTransform {
                why,
                parent: parent.clone(),
                child: child.clone(),
                translation: [tr.x, tr.y, tr.z],
                rotation: [q.x, q.y, q.z, q.w],
            };
            if parent.len() > MAX_FRAME_NAME || child.len() > MAX_FRAME_NAME {
                refused.push(refuse(TfRefusal::NameTooLong));
                continue;
            }
            if self.parent.len() >= MAX_FRAMES && !self.parent.contains_key(&child) {
                refused.push(refuse(TfRefusal::TooManyFrames));
                continue;
            }
            let quat = Quaternion::new(q.w, q.x, q.y, q.z);
            let finite = [tr.x, tr.y, tr.z, q.w, q.x, q.y, q.z]
                .iter()
                .all(|v| v.is_finite());
            // tf2's BufferCore::setTransform tolerance: |q·q − 1| < 0.01 (TF_NAN_INPUT and
            // TF_DENORMALIZED_QUATERNION there).
            if !finite || (quat.norm_squared() - 1.0).abs() >= 0.01 {
                refused.push(refuse(TfRefusal::NotAPose));
                continue;
            }
            let iso = Isometry3::from_parts(
                Translation3::new(tr.x, tr.y, tr.z),
                UnitQuaternion::from_quaternion(quat),
            );
            self.parent.insert(child, (parent, iso));
        }
        refused
    }

    /// The pose of `frame` in `target` (T_target_frame), following parents.
    pub fn lookup(&self, frame: &str, target: &str) -> Option<Isometry3<f64>> {
        let (mut f, mut acc) = (
            frame.trim_start_matches('/').to_string(),
            Isometry3::identity(),
        );
        for _ in 0..32 {
            if f == target {
                return Some(acc);
            }
            let (p, iso) = self.parent.get(&f)?;
            acc = iso * acc;
            f = p.clone();
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::geometry_msgs::msg::{
        Quaternion as Q, Transform, TransformStamped, Vector3,
    };
    use crate::ros::msgs::std_msgs::msg::Header;

    fn tf(parent: &str, child: &str, t: [f64; 3], q_xyzw: [f64; 4]) -> TransformStamped {
        TransformStamped {
            header: Header {
                frame_id: parent.into(),
                ..Default::default()
            },
            child_frame_id: child.into(),
            transform: Transform {
                translation: Vector3 {
                    x: t[0],
                    y: t[1],
                    z: t[2],
                },
                rotation: Q {
                    x: q_xyzw[0],
                    y: q_xyzw[1],
                    z: q_xyzw[2],
                    w: q_xyzw[3],
                },
            },
        }
    }

    #[test]
    fn transforms_that_are_not_poses_are_refused_with_reasons_and_chains_compose() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let mut b = TfBuffer::default();
        let refused = b.add(&TFMessage {
            transforms: vec![
                // base in world: 90° about z, then up 1 m.
                tf("world", "/base", [0.0, 0.0, 1.0], [0.0, 0.0, h, h]),
                // sensor in base: 0.5 m along base x; |q|² = 1.008, inside tf2's tolerance.
                tf("base", "sensor", [0.5, 0.0, 0.0], [0.0, 0.0, 0.0, 1.004]),
                tf("world", "zero", [0.0; 3], [0.0; 4]),
                tf("world", "nan", [f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
                tf("world", "long", [0.0; 3], [0.0, 0.0, 0.0, 1.02]),
            ],
        });
        assert_eq!(refused.len(), 3, "{refused:?}");
        for (why, frame) in refused.iter().zip(["zero", "nan", "long"]) {
            assert_eq!((why.parent.as_str(), why.child.as_str()), ("world", frame));
            assert!(
                why.to_string()
                    .starts_with(&format!("transform world -> {frame} refused")),
                "{why}"
            );
            assert!(b.lookup(frame, "world").is_none());
        }
        // The sensor origin: base x is world y, so (0, 0.5, 1) in the world, by hand.
        let p = b.lookup("sensor", "world").unwrap() * nalgebra::Point3::origin();
        assert!(
            (p - nalgebra::Point3::new(0.0, 0.5, 1.0)).norm() < 1e-12,
            "{p}"
        );
        // The near-unit quaternion was normalised: sensor x is world y.
        let x = b.lookup("sensor", "world").unwrap() * nalgebra::Vector3::x();
        assert!((x - nalgebra::Vector3::y()).norm() < 1e-12, "{x}");
    }

    #[test]
    fn the_buffer_is_bounded_in_frames_and_name_length() {
        let mut b = TfBuffer::default();
        let one = [0.0, 0.0, 0.0, 1.0];
        let flood = TFMessage {
            transforms: (0..MAX_FRAMES + 50)
                .map(|k| tf("world", &format!("f{k}"), [0.0; 3], one))
                .collect(),
        };
        let refused = b.add(&flood);
        assert_eq!(refused.len(), 50);
        assert!(refused.iter().all(|r| r.why == TfRefusal::TooManyFrames));
        assert!(refused[0].to_string().contains("already 10000 frames"));
        // Known frames still update; f0 now 1 m up.
        assert!(b
            .add(&TFMessage {
                transforms: vec![tf("world", "f0", [0.0, 0.0, 1.0], one)],
            })
            .is_empty());
        assert_eq!(b.lookup("f0", "world").unwrap().translation.z, 1.0);
        let long = "x".repeat(MAX_FRAME_NAME + 1);
        let r = b.add(&TFMessage {
            transforms: vec![tf("world", &long, [0.0; 3], one)],
        });
        assert_eq!(r[0].why, TfRefusal::NameTooLong);
        assert!(r[0].to_string().len() < 200);
    }
}
