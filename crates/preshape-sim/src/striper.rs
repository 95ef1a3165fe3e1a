//! The laser-striper simulator: a range image on a regular grid in the sensor frame, taken along
//! the sensor's optical axis, with depth quantised to 256 levels over the configured depth range,
//! self-occlusion, optional Gaussian noise and dropout at grazing angles.
//!
//! The sensor frame is an optical frame (REP 103 `_optical`): z forward along the stripe plane's
//! sweep direction of view, x right, y down. The striper's grid is orthographic: pixel (col, row)
//! sees along +z from (x, y) = ((col − (W−1)/2)·res, (row − (H−1)/2)·res).

use crate::Scene;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};
use preshape_core::geometry::{P3, V3};
use rand::{rngs::StdRng, SeedableRng};
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// The simulated laser striper: image size, grid, depth range and levels, noise, dropout.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StriperConfig {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Grid spacing, m (the paper's 1 mm).
    pub resolution: f64,
    /// Depth range along the optical axis, m, from the sensor.
    pub near: f64,
    /// Far end of the depth range, m.
    pub far: f64,
    /// Depth levels over [near, far].
    pub levels: u32,
    /// Standard deviation of Gaussian depth noise before quantisation, m.
    pub noise: f64,
    /// No return where the surface is seen more obliquely than this, rad.
    pub grazing_limit: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for StriperConfig {
    fn default() -> Self {
        StriperConfig {
            width: 256,
            height: 256,
            resolution: 0.001,
            near: 0.25,
            far: 0.45,
            levels: 256,
            noise: 0.0,
            grazing_limit: 80f64.to_radians(),
            seed: 1,
        }
    }
}

impl StriperConfig {
    /// The depth quantum, (far − near) / (levels − 1), m.
    pub fn depth_step(&self) -> f64 {
        (self.far - self.near) / (self.levels - 1) as f64
    }
}

/// One organized range scan in its sensor frame.
#[derive(Debug, Clone)]
pub struct RangeScan {
    /// The view's index.
    pub view: u32,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Grid spacing, m (a camera's: its pixel's footprint at 1 m, 1/fx).
    pub resolution: f64,
    /// Row-major points (x, y, z) in the sensor frame, NaN where there is no return.
    pub points: Vec<[f32; 3]>,
    /// Ground-truth face label per point (0 where there is no return).
    pub labels: Vec<u32>,
    /// The sensor frame's pose in the planning frame.
    pub sensor_pose: Isometry3<f64>,
    /// Quantisation step of the depth, m (0: none).
    pub depth_step: f64,
}

impl RangeScan {
    /// The scan as segmentation input.
    pub fn view_input(&self) -> preshape_core::segmentation::ViewInput<'_> {
        preshape_core::segmentation::ViewInput {
            view: self.view,
            width: self.width,
            height: self.height,
            points: &self.points,
            sensor_pose: self.sensor_pose,
        }
    }

    /// Points with a return.
    pub fn valid_count(&self) -> usize {
        self.points.iter().filter(|p| p[2].is_finite()).count()
    }
}

/// A sensor looking from `eye` at `target`, image y pointing down in the world.
pub fn look_at(eye: P3, target: P3) -> Isometry3<f64> {
    let z = (target - eye).normalize();
    let x = {
        let c = z.cross(&V3::z());
        if c.norm() > 1e-9 {
            c.normalize()
        } else {
            V3::x()
        }
    };
    let y = z.cross(&x);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(
        Translation3::from(eye.coords),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

/// The two default viewpoints: 0.35 m from a point 40 mm above the table centre, 45° above the
/// table, from the (−x, −y) and (+x, +y) diagonals, so that together they see every vertical face
/// of a box and its top.
pub fn default_views() -> [Isometry3<f64>; 2] {
    [
        view_from(225f64.to_radians()),
        view_from(45f64.to_radians()),
    ]
}

/// A viewpoint 0.35 m from a point 40 mm above the table centre, 45° above the table, at
/// azimuth `az` (rad, from +x towards +y).
pub fn view_from(az: f64) -> Isometry3<f64> {
    let target = P3::new(0.0, 0.0, 0.04);
    let (d, e) = (0.35, 45f64.to_radians());
    look_at(
        target + V3::new(az.cos() * e.cos(), az.sin() * e.cos(), e.sin()) * d,
        target,
    )
}

/// The nearest surface along each pixel's ray: its depth, face label and the cosine of its
/// incidence (INFINITY, 0 and 0 where there is none).
struct ZBuffer {
    depth: Vec<f64>,
    label: Vec<u32>,
    cosine: Vec<f64>,
}

/// Every triangle rasterised into the sensor's orthographic grid, nearest first.
fn z_buffer(scene: &Scene, sensor_pose: &Isometry3<f64>, cfg: &StriperConfig) -> ZBuffer {
    let (w, h, res) = (cfg.width, cfg.height, cfg.resolution);
    let inv = sensor_pose.inverse();
    let verts: Vec<P3> = scene.mesh.vertices.iter().map(|p| inv * p).collect();
    let mut depth = vec![f64::INFINITY; w * h];
    let mut label = vec![0u32; w * h];
    let mut cosine = vec![0.0f64; w * h];
    let cx = (w as f64 - 1.0) / 2.0;
    let cy = (h as f64 - 1.0) / 2.0;
    for (t, tri) in scene.mesh.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|i| verts[i as usize]);
        let n = (b - a).cross(&(c - a));
        if n.norm() < 1e-18 {
            continue;
        }
        let cos_inc = (n.z / n.norm()).abs();
        // Pixel coordinates of the vertices.
        let px = |p: &P3| (p.x / res + cx, p.y / res + cy);
        rasterize([px(&a), px(&b), px(&c)], w, h, |col, row, [l1, l2, l3]| {
            let z = l1 * a.z + l2 * b.z + l3 * c.z;
            let k = row * w + col;
            if z > 0.0 && z < depth[k] {
                depth[k] = z;
                label[k] = scene.mesh.labels[t];
                cosine[k] = cos_inc;
            }
        });
    }
    ZBuffer {
        depth,
        label,
        cosine,
    }
}

/// Every pixel (col, row) of a `w` × `h` image inside the triangle whose vertices have image
/// coordinates `p`, with its barycentric weights; none for a triangle seen edge-on.
pub(super) fn rasterize(
    p: [(f64, f64); 3],
    w: usize,
    h: usize,
    mut visit: impl FnMut(usize, usize, [f64; 3]),
) {
    let [pa, pb, pc] = p;
    let det = (pb.0 - pa.0) * (pc.1 - pa.1) - (pc.0 - pa.0) * (pb.1 - pa.1);
    if det.abs() < 1e-12 {
        return; // seen edge-on
    }
    let x0 = pa.0.min(pb.0).min(pc.0).ceil().max(0.0) as usize;
    let x1 = pa.0.max(pb.0).max(pc.0).floor().min(w as f64 - 1.0);
    let y0 = pa.1.min(pb.1).min(pc.1).ceil().max(0.0) as usize;
    let y1 = pa.1.max(pb.1).max(pc.1).floor().min(h as f64 - 1.0);
    if x1 < 0.0 || y1 < 0.0 {
        return;
    }
    for row in y0..=y1 as usize {
        for col in x0..=x1 as usize {
            let (x, y) = (col as f64, row as f64);
            let l1 = ((pb.0 - x) * (pc.1 - y) - (pc.0 - x) * (pb.1 - y)) / det;
            let l2 = ((pc.0 - x) * (pa.1 - y) - (pa.0 - x) * (pc.1 - y)) / det;
            let l3 = 1.0 - l1 - l2;
            if l1 < -1e-12 || l2 < -1e-12 || l3 < -1e-12 {
                continue;
            }
            visit(col, row, [l1, l2, l3]);
        }
    }
}

/// One scan of `scene` from each of `poses` (view 0, 1, …).
pub fn scan_views(scene: &Scene, poses: &[Isometry3<f64>], cfg: &StriperConfig) -> Vec<RangeScan> {
    poses
        .iter()
        .enumerate()
        .map(|(v, pose)| scan(scene, pose, v as u32, cfg))
        .collect()
}

/// Scans `scene` from `sensor_pose` with a z-buffer over the orthographic grid.
pub fn scan(
    scene: &Scene,
    sensor_pose: &Isometry3<f64>,
    view: u32,
    cfg: &StriperConfig,
) -> RangeScan {
    let (w, h, res) = (cfg.width, cfg.height, cfg.resolution);
    let (cx, cy) = ((w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0);
    let ZBuffer {
        depth,
        label,
        cosine,
    } = z_buffer(scene, sensor_pose, cfg);
    let mut rng =
        StdRng::seed_from_u64(cfg.seed ^ (view as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let noise = Normal::new(0.0, cfg.noise.max(0.0)).expect("finite noise");
    let step = cfg.depth_step();
    let cos_limit = cfg.grazing_limit.cos();
    let mut points = vec![[f32::NAN; 3]; w * h];
    let mut labels = vec![0u32; w * h];
    for k in 0..w * h {
        if !depth[k].is_finite() || cosine[k] < cos_limit {
            continue;
        }
        let mut d = depth[k];
        if cfg.noise > 0.0 {
            d += noise.sample(&mut rng);
        }
        let level = ((d - cfg.near) / step).round();
        if !(0.0..cfg.levels as f64).contains(&level) {
            continue;
        }
        let d = cfg.near + level * step;
        let (col, row) = ((k % w) as f64, (k / w) as f64);
        points[k] = [
            ((col - cx) * res) as f32,
            ((row - cy) * res) as f32,
            d as f32,
        ];
        labels[k] = label[k];
    }
    RangeScan {
        view,
        width: w,
        height: h,
        resolution: res,
        points,
        labels,
        sensor_pose: *sensor_pose,
        depth_step: step,
    }
}
