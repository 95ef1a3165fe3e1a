//! The scene arguments `plan`, `plot` and `simulate` share: a built-in object or a mesh file on
//! the table, and the sensor views (the laser striper's or a depth camera's) that scan it.

use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use preshape_core::geometry::P3;
use preshape_core::segmentation::{segment_views, SegmentationParams, ViewInput};
use preshape_core::{Plan, PlannerConfig, SurfacePatch};
use preshape_sim::{camera_view_from, capture, CameraConfig};
use preshape_sim::{scan, table_patch, view_from, RangeScan, Scene, Solid, StriperConfig};
use std::path::PathBuf;
use std::time::Instant;

/// Everything the views measured, and what they saw through.
type Measured = (Vec<(P3, u32)>, preshape_core::planning::sight::Sight);
/// The range sensor the simulator scans with.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Sensor {
    /// The paper's laser striper: orthographic 256 × 256 range images on a 1 mm grid, 0.35 m
    /// away, 45° above the table.
    Striper,
    /// A RealSense-like pinhole depth camera, 0.5 m away, 50° above the table: depth noise
    /// growing as z², 1 mm depth unit, dropout, optional flying pixels.
    Camera,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Object {
    Cuboid,
    Prism,
    Polyhedron,
    Cylinder,
    Sphere,
    /// A cylinder (r 22 mm, 120 mm long) lying on the table.
    LyingCylinder,
    /// A squat bottle: cylinder body (r 30 mm, 60 mm), conical shoulder, neck (r 12 mm) to 100 mm.
    Bottle,
    /// A frustum (r 35 → 25 mm over 70 mm): its side 8° from vertical.
    Frustum,
    /// A cluttered table: the cuboid, the prism and the cylinder in a row, 42–46 mm apart
    /// (--yaw does not apply).
    Clutter,
}

impl Object {
    /// The polyhedral solid, whose exact faces the planner can take; `None` for the curved
    /// objects, which exist only as meshes to scan.
    fn solid(self) -> Option<Solid> {
        match self {
            Object::Cuboid => Some(Solid::cuboid(0.060, 0.040, 0.080)),
            Object::Prism => Some(Solid::triangular_prism(0.060, 0.050)),
            Object::Polyhedron => Some(Solid::six_plane_polyhedron()),
            _ => None,
        }
    }
}

/// A scene: a built-in object or a mesh file, on the table.
#[derive(Args, Clone)]
pub struct SceneArgs {
    /// Built-in object.
    #[arg(long, value_enum, default_value = "cuboid")]
    pub object: Object,
    /// A Wavefront OBJ mesh instead of a built-in object (metres; placed with its stored +z up).
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// Rotation about the vertical axis, degrees.
    #[arg(long, default_value_t = 0.0, value_parser = finite_angle)]
    pub yaw: f64,
    /// The simulated sensor.
    #[arg(long, value_enum, default_value = "striper")]
    pub sensor: Sensor,
    /// Gaussian depth noise of the striper, m; of the camera, its σ at 0.5 m (default 1.5 mm).
    #[arg(long)]
    pub noise: Option<f64>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Azimuths of the views, degrees from +x towards +y: one view or more (the striper's bags
    /// and two-view planning take two).
    #[arg(long, value_delimiter = ',', default_values_t = [225.0, 45.0])]
    pub azimuths: Vec<f64>,
    /// The camera's image width and height, pixels.
    #[arg(long, value_delimiter = 'x', default_values_t = [640, 480])]
    pub camera_size: Vec<usize>,
    /// The camera's focal length, pixels (fx = fy; the principal point at the image centre).
    #[arg(long, default_value_t = 600.0)]
    pub focal_length: f64,
    /// The fraction of the camera's pixels with no return at random.
    #[arg(long, default_value_t = 0.01)]
    pub dropout: f64,
    /// The probability that a camera pixel at a depth step is a flying pixel.
    #[arg(long, default_value_t = 0.0)]
    pub flying_pixels: f64,
    /// A wall (600 × 300 mm) standing on the table this far from the object's centre along
    /// +y, m, facing −y; views from the room's side see it (e.g. --azimuths 225,315).
    #[arg(long, value_parser = wall_distance)]
    pub wall: Option<f64>,
}

/// A wall's distance in metres: a number in (0, 1].
fn wall_distance(s: &str) -> Result<f64> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 && v <= 1.0 => Ok(v),
        _ => Err(anyhow::anyhow!("{s} is not a distance in (0, 1] m")),
    }
}

/// An angle in degrees that is a number (clap would take NaN and infinities as f64).
fn finite_angle(s: &str) -> Result<f64> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(anyhow::anyhow!("{s} is not a finite angle in degrees")),
    }
}

impl SceneArgs {
    fn yaw_pose(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw.to_radians()),
        )
    }

    pub fn scene(&self) -> Result<Scene> {
        let scene = self.object_scene()?;
        Ok(match self.wall {
            Some(d) => scene.with_wall(P3::new(0.0, d, 0.0), -Vector3::y(), 0.6, 0.3),
            None => scene,
        })
    }

    /// The object (built in or a mesh) on the table.
    fn object_scene(&self) -> Result<Scene> {
        if let Some(path) = &self.mesh {
            let raw = preshape_sim::load_obj(path)?;
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "mesh".into());
            let up = UnitQuaternion::identity();
            return Ok(Scene::from_mesh(&name, &raw, &up, self.yaw.to_radians()));
        }
        Ok(match (self.object, self.object.solid()) {
            (_, Some(solid)) => Scene::from_solid(&solid, &self.yaw_pose()),
            (Object::Sphere, None) => Scene::sphere(0.040, 64, Vector3::zeros()),
            (Object::LyingCylinder, None) => {
                Scene::lying_cylinder(0.022, 0.120, 128, self.yaw.to_radians())
            }
            (Object::Bottle, None) => {
                Scene::revolution("bottle", &preshape_sim::BOTTLE, 128, Vector3::zeros())
            }
            (Object::Frustum, None) => {
                Scene::revolution("frustum", &preshape_sim::FRUSTUM, 128, Vector3::zeros())
            }
            (Object::Clutter, None) => Scene::cluttered_table(),
            (_, None) => Scene::cylinder(0.035, 0.080, 128, Vector3::zeros()),
        })
    }

    /// The camera the arguments describe, checked.
    pub fn camera(&self, seed: u64) -> Result<CameraConfig> {
        let [w, h] = self.camera_size[..] else {
            bail!("--camera-size takes WIDTHxHEIGHT, e.g. 640x480");
        };
        let cam = CameraConfig {
            width: w,
            height: h,
            fx: self.focal_length,
            fy: self.focal_length,
            cx: (w as f64 - 1.0) / 2.0,
            cy: (h as f64 - 1.0) / 2.0,
            noise_at_half_metre: self.noise.unwrap_or(0.0015),
            dropout: self.dropout,
            flying_pixels: self.flying_pixels,
            seed,
            ..Default::default()
        };
        cam.validate()?;
        Ok(cam)
    }

    /// The pose of the view at azimuth `az` (degrees) for the chosen sensor.
    pub fn view_pose(&self, az: f64) -> Isometry3<f64> {
        match self.sensor {
            Sensor::Striper => view_from(az.to_radians()),
            Sensor::Camera => camera_view_from(az.to_radians()),
        }
    }

    /// One scan per azimuth; `seed` varies the noise (a bag's frames differ).
    pub fn scan_all(&self, scene: &Scene, seed: u64) -> Result<Vec<RangeScan>> {
        let noise = self.noise.unwrap_or(0.0);
        if !(noise.is_finite() && noise >= 0.0) {
            bail!("--noise must be a non-negative depth in metres");
        }
        if self.azimuths.is_empty() || self.azimuths.iter().any(|a| !a.is_finite()) {
            bail!("--azimuths takes one or more finite angles in degrees, e.g. 225,45");
        }
        let views = self.azimuths.iter().enumerate();
        Ok(match self.sensor {
            Sensor::Striper => {
                let cfg = StriperConfig {
                    noise,
                    seed,
                    ..Default::default()
                };
                views
                    .map(|(v, az)| scan(scene, &self.view_pose(*az), v as u32, &cfg))
                    .collect()
            }
            Sensor::Camera => {
                let cam = self.camera(seed)?;
                views
                    .map(|(v, az)| capture(scene, &self.view_pose(*az), v as u32, &cam))
                    .collect()
            }
        })
    }

    pub fn scans(&self) -> Result<(Scene, Vec<RangeScan>)> {
        let scene = self.scene()?;
        let scans = self.scan_all(&scene, self.seed)?;
        Ok((scene, scans))
    }

    /// The sensor frame of view `n` (a, b, …) as a driver would name it.
    pub fn frame(&self, n: &str) -> String {
        match self.sensor {
            Sensor::Striper => format!("striper_view_{n}_optical"),
            Sensor::Camera => format!("camera_{n}_depth_optical_frame"),
        }
    }

    /// The cloud topic of view `n`.
    pub fn topic(&self, n: &str) -> String {
        match self.sensor {
            Sensor::Striper => format!("/striper/view_{n}/points"),
            Sensor::Camera => format!("/camera_{n}/depth/points"),
        }
    }

    /// The scene's name, its patches and their plan: on the exact faces (no collision checks,
    /// nothing measured), or (with `simulate`) on the segmentation of the simulated views, split
    /// into objects and checked against everything measured.
    pub fn plan(
        &self,
        simulate: bool,
        cfg: &PlannerConfig,
    ) -> Result<(String, Vec<SurfacePatch>, Plan)> {
        let (name, mut patches, measured) = self.patches(simulate)?;
        let plan = match measured {
            Some((points, sight)) => {
                preshape_core::plan_measured(&mut patches, &points, &sight, cfg)?
            }
            None => preshape_core::plan(&patches, &cfg.hand, &cfg.planner)?,
        };
        Ok((name, patches, plan))
    }

    /// The patches to plan on: the object's exact faces plus the table, or (with `simulate`)
    /// the segmentation of the simulated views with every point they measured.
    #[allow(clippy::type_complexity)]
    fn patches(&self, simulate: bool) -> Result<(String, Vec<SurfacePatch>, Option<Measured>)> {
        if simulate {
            return self.segmented();
        }
        if self.wall.is_some() {
            bail!("--wall is seen by the simulated sensors only: add --simulate");
        }
        let solid = match (&self.mesh, self.object.solid()) {
            (None, Some(s)) => s,
            _ => bail!(
                "exact faces exist for the planar objects only; use --simulate for curved objects and meshes"
            ),
        };
        let s = solid.transformed(&self.yaw_pose());
        let mut p = s.patches(1)?;
        p.push(table_patch(100, 0.3));
        Ok((s.name.clone(), p, None))
    }

    #[allow(clippy::type_complexity)]
    fn segmented(&self) -> Result<(String, Vec<SurfacePatch>, Option<Measured>)> {
        let (sc, scans) = self.scans()?;
        let t = Instant::now();
        let inputs: Vec<ViewInput> = scans.iter().map(RangeScan::view_input).collect();
        let segs = segment_views(&inputs, &SegmentationParams::default())?;
        println!(
            "segmented {} views in {:.1} ms",
            segs.len(),
            t.elapsed().as_secs_f64() * 1e3
        );
        for s in &segs {
            println!(
                "  view {}: {} patches, noise σ ≈ {:.2} mm",
                s.view,
                s.patches.len(),
                s.noise * 1e3
            );
        }
        let measured = preshape_core::obstacle_points(&inputs, &segs);
        let sight = preshape_core::sight_of(&inputs, &segs);
        Ok((
            format!("{} (simulated range data)", sc.name),
            segs.into_iter().flat_map(|s| s.patches).collect(),
            Some((measured, sight)),
        ))
    }
}
