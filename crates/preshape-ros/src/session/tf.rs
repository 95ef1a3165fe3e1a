//! The transforms of `/tf_static` and `/tf`, kept as tf2 keeps them: child → parent, the latest
//! wins, and transforms that are not poses refused with the reason. The buffer is bounded: at
//! most [`MAX_FRAMES`] frames, names of at most [`MAX_FRAME_NAME`] bytes. When it is full, a
//! new frame takes the place of the `/tf` frame longest without an update if that one has had
//! none for [`STALE_NS`] (tf2's cache time: its transform could no longer be looked up there
//! either), and is refused otherwise. So a flood of new frame names is never stored beyond the
//! bound, and keeps new frames out for at most 10 s after it stops; `/tf_static` frames are
//! never displaced.

use crate::wire::msgs::tf2_msgs::msg::TFMessage;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::collections::{BTreeSet, HashMap};

/// The most frames the buffer holds (a robot has hundreds).
pub const MAX_FRAMES: usize = 10_000;
/// The longest frame name kept, bytes.
pub const MAX_FRAME_NAME: usize = 256;
/// How long a `/tf` frame may go without an update before a new frame may take its place in a
/// full buffer, ns: tf2's default cache time.
pub const STALE_NS: u64 = 10_000_000_000;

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
                "transform {parent} -> {child} refused: already {MAX_FRAMES} frames, \
                 each updated within 10 s or static"
            ),
            TfRefusal::NameTooLong => write!(
                f,
                "transform {parent}… -> {child}… refused: a frame name over {MAX_FRAME_NAME} bytes"
            ),
        }
    }
}

/// A frame's latest transform to its parent.
struct Link {
    parent: String,
    pose: Isometry3<f64>,
    /// When it arrived, ns (the caller's clock).
    received: u64,
}

/// Transforms child → parent, latest wins.
#[derive(Default)]
pub struct TfBuffer {
    links: HashMap<String, Link>,
    /// The `/tf` frames by arrival of their latest transform, oldest first; the frames not in
    /// it came from `/tf_static`.
    by_arrival: BTreeSet<(u64, String)>,
}

impl TfBuffer {
    /// Takes the message's transforms, received at `received` (ns, any clock that does not go
    /// back; the bag's log time in replay), from `/tf_static` when `fixed`. Those that are not a
    /// pose (a non-finite number, or a rotation quaternion that is not unit) are left out, and a
    /// reason for each is returned: planning with them would give NaN patches and no grasp.
    /// tf2 ignores the same ones.
    pub fn add(&mut self, m: &TFMessage, received: u64, fixed: bool) -> Vec<RefusedTransform> {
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
            if self.links.len() >= MAX_FRAMES && !self.links.contains_key(&child) {
                match self.by_arrival.first() {
                    Some((t, _)) if received.saturating_sub(*t) > STALE_NS => {
                        if let Some((_, stale)) = self.by_arrival.pop_first() {
                            self.links.remove(&stale);
                        }
                    }
                    _ => {
                        refused.push(refuse(TfRefusal::TooManyFrames));
                        continue;
                    }
                }
            }
            if let Some(old) = self.links.get(&child) {
                self.by_arrival.remove(&(old.received, child.clone()));
            }
            if !fixed {
                self.by_arrival.insert((received, child.clone()));
            }
            let link = Link {
                parent,
                pose: iso,
                received,
            };
            self.links.insert(child, link);
        }
        refused
    }

    /// Forgets every `/tf` transform and keeps the `/tf_static` ones: what tf2 does when time
    /// jumps back (its static caches keep theirs).
    pub fn clear_dynamic(&mut self) {
        for (_, frame) in std::mem::take(&mut self.by_arrival) {
            self.links.remove(&frame);
        }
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
            let link = self.links.get(&f)?;
            acc = link.pose * acc;
            f = link.parent.clone();
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::msgs::geometry_msgs::msg::{
        Quaternion as Q, Transform, TransformStamped, Vector3,
    };
    use crate::wire::msgs::std_msgs::msg::Header;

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
    fn clearing_the_dynamic_transforms_keeps_the_static_ones() {
        let mut b = TfBuffer::default();
        let one = |p, c| TFMessage {
            transforms: vec![tf(p, c, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0])],
        };
        b.add(&one("world", "base"), 0, true);
        b.add(&one("base", "sensor"), 5, false);
        assert!(b.lookup("sensor", "world").is_some());
        b.clear_dynamic();
        assert!(b.lookup("sensor", "world").is_none());
        assert!(b.lookup("base", "world").is_some());
        // The cleared frame comes back with a transform from the new time.
        b.add(&one("base", "sensor"), 1, false);
        assert!(b.lookup("sensor", "world").is_some());
    }

    #[test]
    fn transforms_that_are_not_poses_are_refused_with_reasons_and_chains_compose() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let mut b = TfBuffer::default();
        let refused = b.add(
            &TFMessage {
                transforms: vec![
                    // base in world: 90° about z, then up 1 m.
                    tf("world", "/base", [0.0, 0.0, 1.0], [0.0, 0.0, h, h]),
                    // sensor in base: 0.5 m along base x; |q|² = 1.008, inside tf2's tolerance.
                    tf("base", "sensor", [0.5, 0.0, 0.0], [0.0, 0.0, 0.0, 1.004]),
                    tf("world", "zero", [0.0; 3], [0.0; 4]),
                    tf("world", "nan", [f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
                    tf("world", "long", [0.0; 3], [0.0, 0.0, 0.0, 1.02]),
                ],
            },
            0,
            false,
        );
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
        let refused = b.add(&flood, 0, false);
        assert_eq!(refused.len(), 50);
        assert!(refused.iter().all(|r| r.why == TfRefusal::TooManyFrames));
        assert!(refused[0].to_string().contains("already 10000 frames"));
        // Known frames still update; f0 now 1 m up.
        let up = |t| TFMessage {
            transforms: vec![tf("world", "f0", [0.0, 0.0, t], one)],
        };
        assert!(b.add(&up(1.0), 0, false).is_empty());
        assert_eq!(b.lookup("f0", "world").unwrap().translation.z, 1.0);
        let long = "x".repeat(MAX_FRAME_NAME + 1);
        let r = b.add(
            &TFMessage {
                transforms: vec![tf("world", &long, [0.0; 3], one)],
            },
            0,
            false,
        );
        assert_eq!(r[0].why, TfRefusal::NameTooLong);
        assert!(r[0].to_string().len() < 200);
    }

    /// Frames held, and how many of them came from `/tf_static`.
    fn held(b: &TfBuffer) -> (usize, usize) {
        (b.links.len(), b.links.len() - b.by_arrival.len())
    }

    #[test]
    fn a_full_buffer_makes_room_from_tf_frames_gone_stale_never_from_static_ones() {
        let one = [0.0, 0.0, 0.0, 1.0];
        let frames = |from: usize, n: usize| TFMessage {
            transforms: (from..from + n)
                .map(|k| tf("world", &format!("f{k}"), [0.0; 3], one))
                .collect(),
        };
        let camera = TFMessage {
            transforms: vec![tf("world", "camera", [0.0, 0.0, 2.0], one)],
        };
        let s = 1_000_000_000u64;
        // A flood of /tf names at t = 0 fills the buffer; the static camera frame is still
        // kept, since it came first.
        let mut b = TfBuffer::default();
        assert!(b.add(&camera, 0, true).is_empty());
        assert_eq!(b.add(&frames(0, MAX_FRAMES), 0, false).len(), 1);
        assert_eq!(held(&b), (MAX_FRAMES, 1));
        // 5 s later a new frame is refused (the flood's are fresh), 11 s later it displaces the
        // oldest flood frame, and a flood frame updated at 8 s is kept.
        assert!(b.add(&frames(1, 1), 8 * s, false).is_empty());
        let robot = TFMessage {
            transforms: vec![tf("world", "robot", [1.0, 0.0, 0.0], one)],
        };
        assert_eq!(b.add(&robot, 5 * s, false)[0].why, TfRefusal::TooManyFrames);
        assert!(b.add(&robot, 11 * s, false).is_empty());
        assert_eq!(b.lookup("robot", "world").unwrap().translation.x, 1.0);
        assert!(b.lookup("f0", "world").is_none());
        assert!(b.lookup("f1", "world").is_some());
        assert_eq!(b.lookup("camera", "world").unwrap().translation.z, 2.0);
        assert_eq!(held(&b).0, MAX_FRAMES);
        // A buffer full of static frames displaces none of them, however late.
        let mut b = TfBuffer::default();
        assert!(b.add(&frames(0, MAX_FRAMES), 0, true).is_empty());
        assert_eq!(
            b.add(&robot, 1000 * s, false)[0].why,
            TfRefusal::TooManyFrames
        );
        assert_eq!(held(&b), (MAX_FRAMES, MAX_FRAMES));
    }
}
