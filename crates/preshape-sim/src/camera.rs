//! A pinhole depth camera (RealSense-like): perspective z-buffer of the scene, depth noise
//! growing as z², depth quantised to the driver's unit, no return at grazing incidence or at
//! random (dropout), and optional flying pixels at depth steps. Its scans are organized clouds
//! in the camera's optical frame (REP 103: x right, y down, z forward), as a driver publishes.

use crate::striper::{rasterize, RangeScan};
use crate::Scene;
use crate::SimError;
use nalgebra::{Isometry3, Vector3};
use preshape_core::geometry::P3;
use preshape_core::ParamError;
use rand::{rngs::StdRng, Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// The simulated depth camera: intrinsics, range, noise, dropout, flying pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point's column, pixels.
    pub cx: f64,
    /// Principal point's row, pixels.
    pub cy: f64,
    /// Nearest depth with a return, along the optical axis, m.
    pub near: f64,
    /// Farthest depth with a return, m.
    pub far: f64,
    /// σ of the depth noise at 0.5 m, m; it grows as z² (stereo: σ_z = z² σ_d / (f b)).
    pub noise_at_half_metre: f64,
    /// Depth quantum, m (a 16UC1 image's 1 mm); 0 for none.
    pub depth_unit: f64,
    /// No return where the surface is seen more obliquely than this, rad.
    pub grazing_limit: f64,
    /// Fraction of pixels with no return at random.
    pub dropout: f64,
    /// Probability that a pixel on the near side of a depth step (over 20 mm) reports a depth
    /// between the two surfaces (a mixed, "flying" pixel, labelled 0).
    pub flying_pixels: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for CameraConfig {
    /// A RealSense D415-like 640 × 480 depth stream: f = 600 px (57° × 44°), 1.5 mm σ at
    /// 0.5 m, 1 mm depth unit, 1% dropout.
    fn default() -> Self {
        CameraConfig {
            width: 640,
            height: 480,
            fx: 600.0,
            fy: 600.0,
            cx: 319.5,
            cy: 239.5,
            near: 0.15,
            far: 3.0,
            noise_at_half_metre: 0.0015,
            depth_unit: 0.001,
            grazing_limit: 80f64.to_radians(),
            dropout: 0.01,
            flying_pixels: 0.0,
            seed: 1,
        }
    }
}

impl CameraConfig {
    /// Why the configuration cannot be a camera, if it cannot.
    pub fn validate(&self) -> Result<(), SimError> {
        let check = |name, value, ok, why| {
            ParamError::check("camera", name, value, ok, why).map_err(SimError::Param)
        };
        let pixels = |n: usize| (1..=4096).contains(&n);
        check(
            "width",
            self.width as f64,
            pixels(self.width),
            "must be 1..=4096 pixels",
        )?;
        check(
            "height",
            self.height as f64,
            pixels(self.height),
            "must be 1..=4096 pixels",
        )?;
        check("fx", self.fx, self.fx > 0.0, "must be positive")?;
        check("fy", self.fy, self.fy > 0.0, "must be positive")?;
        check("cx", self.cx, true, "must be finite")?;
        check("cy", self.cy, true, "must be finite")?;
        check("near", self.near, self.near > 0.0, "must be positive")?;
        check("far", self.far, self.far > self.near, "must be beyond near")?;
        let n = self.noise_at_half_metre;
        check("noise_at_half_metre", n, n >= 0.0, "must be non-negative")?;
        check(
            "depth_unit",
            self.depth_unit,
            self.depth_unit >= 0.0,
            "must be non-negative",
        )?;
        let g = self.grazing_limit;
        check("grazing_limit", g, g > 0.0, "must be positive")?;
        let unit = |v: f64| (0.0..=1.0).contains(&v);
        check("dropout", self.dropout, unit(self.dropout), "must be 0..=1")?;
        let f = self.flying_pixels;
        check("flying_pixels", f, unit(f), "must be 0..=1")
    }
}

/// A camera 0.5 m from a point 40 mm above the table centre, 50° above the table, at azimuth
/// `az` (rad, from +x towards +y): a depth camera on a tabletop rig.
pub fn camera_view_from(az: f64) -> Isometry3<f64> {
    let target = P3::new(0.0, 0.0, 0.04);
    let (d, e) = (0.5, 50f64.to_radians());
    crate::look_at(
        target + Vector3::new(az.cos() * e.cos(), az.sin() * e.cos(), e.sin()) * d,
        target,
    )
}

/// The two cameras of a two-camera rig ([`camera_view_from`] the (−x, −y) and (+x, +y)
/// diagonals): together they see every vertical face of a box and its top.
pub fn default_camera_views() -> [Isometry3<f64>; 2] {
    [
        camera_view_from(225f64.to_radians()),
        camera_view_from(45f64.to_radians()),
    ]
}

/// One depth image of `scene` from a camera whose optical frame is at `pose` (see
/// [`crate::look_at`]): an organized cloud, labelled with each pixel's ground-truth face.
pub fn capture(scene: &Scene, pose: &Isometry3<f64>, view: u32, cfg: &CameraConfig) -> RangeScan {
    let (w, h) = (cfg.width, cfg.height);
    let (depth, label, cosine) = render(scene, pose, cfg);
    let ray = |u: f64, v: f64| Vector3::new((u - cfg.cx) / cfg.fx, (v - cfg.cy) / cfg.fy, 1.0);
    let mut rng =
        StdRng::seed_from_u64(cfg.seed ^ (view as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let mixed = flying_pixels(&depth, cfg, &mut rng);
    let unit = Normal::new(0.0, 1.0).expect("unit normal");
    let cos_limit = cfg.grazing_limit.cos();
    let mut points = vec![[f32::NAN; 3]; w * h];
    let mut labels = vec![0u32; w * h];
    for k in 0..w * h {
        if !depth[k].is_finite() || cosine[k] < cos_limit {
            continue;
        }
        if cfg.dropout > 0.0 && rng.random::<f64>() < cfg.dropout {
            continue;
        }
        let (mut z, l) = match mixed[k] {
            m if m.is_finite() => (m, 0),
            _ => (depth[k], label[k]),
        };
        let sigma = cfg.noise_at_half_metre * (z / 0.5).powi(2);
        z += sigma * unit.sample(&mut rng);
        if cfg.depth_unit > 0.0 {
            z = (z / cfg.depth_unit).round() * cfg.depth_unit;
        }
        if !(cfg.near..=cfg.far).contains(&z) {
            continue;
        }
        let r = ray((k % w) as f64, (k / w) as f64) * z;
        points[k] = [r.x as f32, r.y as f32, r.z as f32];
        labels[k] = l;
    }
    RangeScan {
        view,
        width: w,
        height: h,
        resolution: 1.0 / cfg.fx,
        points,
        labels,
        sensor_pose: *pose,
        depth_step: cfg.depth_unit,
    }
}

/// The scene's depth, label and incidence cosine at each pixel: its triangles rasterised,
/// nearest first.
fn render(
    scene: &Scene,
    pose: &Isometry3<f64>,
    cfg: &CameraConfig,
) -> (Vec<f64>, Vec<u32>, Vec<f64>) {
    let (w, h) = (cfg.width, cfg.height);
    let inv = pose.inverse();
    let verts: Vec<P3> = scene.mesh.vertices.iter().map(|p| inv * p).collect();
    let mut depth = vec![f64::INFINITY; w * h];
    let mut label = vec![0u32; w * h];
    let mut cosine = vec![0.0f64; w * h];
    let ray = |u: f64, v: f64| Vector3::new((u - cfg.cx) / cfg.fx, (v - cfg.cy) / cfg.fy, 1.0);
    for (t, tri) in scene.mesh.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|i| verts[i as usize]);
        // Triangles reaching behind the near plane are not in view (scenes sit well in front).
        if a.z < cfg.near || b.z < cfg.near || c.z < cfg.near {
            continue;
        }
        let n = (b - a).cross(&(c - a));
        if n.norm() < 1e-18 {
            continue;
        }
        let n = n.normalize();
        let px = |p: &P3| (cfg.fx * p.x / p.z + cfg.cx, cfg.fy * p.y / p.z + cfg.cy);
        rasterize([px(&a), px(&b), px(&c)], w, h, |col, row, [l1, l2, l3]| {
            // 1/z is linear in the image (perspective-correct depth).
            let z = 1.0 / (l1 / a.z + l2 / b.z + l3 / c.z);
            let k = row * w + col;
            if z < depth[k] {
                let r = ray(col as f64, row as f64);
                depth[k] = z;
                label[k] = scene.mesh.labels[t];
                cosine[k] = n.dot(&r).abs() / r.norm();
            }
        });
    }
    (depth, label, cosine)
}

/// Flying pixels, decided on the clean depths: the near pixel of a step takes a depth
/// between its surface and the far one (NaN where a pixel keeps its own).
fn flying_pixels(depth: &[f64], cfg: &CameraConfig, rng: &mut StdRng) -> Vec<f64> {
    let (w, h) = (cfg.width, cfg.height);
    let mut mixed = vec![f64::NAN; w * h];
    if cfg.flying_pixels > 0.0 {
        for k in 0..w * h {
            if !depth[k].is_finite() {
                continue;
            }
            let (x, y) = (k % w, k / w);
            let far = [
                (x > 0).then(|| k - 1),
                (x + 1 < w).then(|| k + 1),
                (y > 0).then(|| k - w),
                (y + 1 < h).then(|| k + w),
            ]
            .into_iter()
            .flatten()
            .map(|q| depth[q])
            .filter(|zq| zq.is_finite() && *zq - depth[k] > 0.02)
            .fold(f64::NAN, f64::max);
            if far.is_finite() && rng.random::<f64>() < cfg.flying_pixels {
                mixed[k] = depth[k] + rng.random_range(0.2..0.8) * (far - depth[k]);
            }
        }
    }
    mixed
}
