//! An object on the support as the planner and the messages see it: its patches, centroid,
//! upright box and point count.

use crate::geometry::{P3, V3};
use nalgebra::Isometry3;

/// A box: its centre frame (z along the support's normal) and its edge lengths along that
/// frame's axes, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedBox {
    /// The box's centre and axes, planning frame.
    pub pose: Isometry3<f64>,
    /// Edge lengths along the box's x, y, z, m.
    pub size: V3,
}

/// One object on the support.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    /// 1, 2, … by measured points, most first.
    pub id: u32,
    /// Its patches' ids, ascending.
    pub patches: Vec<u32>,
    /// The mean of its measured points, planning frame.
    pub centroid: P3,
    /// Its measured points' bounding box, upright on the support and reaching down to it (the
    /// side the sensors cannot see is assumed to stand on the support), its horizontal axes
    /// those of the least-area rectangle around the points seen from above.
    pub bounding_box: OrientedBox,
    /// How many measured points it has above the support.
    pub point_count: u32,
}
