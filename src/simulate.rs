//! `preshape simulate`: a scene scanned by the striper or depth-camera simulator, written as PCD
//! files with a scene description, or as a bag the way the sensor would record it.

use crate::scene::{SceneArgs, Sensor};
use anyhow::{bail, Context, Result};
use nalgebra::Isometry3;
use preshape_ros::wire::msgs::builtin_interfaces::msg::Time;
use preshape_ros::wire::msgs::geometry_msgs::msg::{Transform, TransformStamped, Vector3};
use preshape_ros::wire::msgs::std_msgs::msg::Header;
use preshape_ros::wire::msgs::tf2_msgs::msg::TFMessage;
use preshape_sim::FaceTruth;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// `scene.yaml`: the sensor frames and the ground-truth faces of a scan.
#[derive(Serialize)]
struct SceneFile {
    object: String,
    views: Vec<ViewFile>,
    faces: BTreeMap<usize, FaceFile>,
}

#[derive(Serialize)]
struct ViewFile {
    file: String,
    frame_id: String,
    translation: [f64; 3],
    rotation_xyzw: [f64; 4],
    points_with_return: usize,
}

#[derive(Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
enum FaceFile {
    Plane { normal: [f64; 3] },
    Cylinder { radius: f64 },
    Sphere { radius: f64 },
    Curved,
}

impl From<&FaceTruth> for FaceFile {
    fn from(t: &FaceTruth) -> Self {
        match t {
            FaceTruth::Plane { normal } => FaceFile::Plane {
                normal: [normal.x, normal.y, normal.z],
            },
            FaceTruth::Cylinder { radius, .. } => FaceFile::Cylinder { radius: *radius },
            FaceTruth::Sphere { radius } => FaceFile::Sphere { radius: *radius },
            FaceTruth::Curved => FaceFile::Curved,
        }
    }
}

/// `view_<n>.pcd` for each view and `scene.yaml` in `out`.
pub fn to_pcd(scene: &SceneArgs, out: &Path) -> Result<()> {
    let (sc, scans) = scene.scans()?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut views = Vec::new();
    for s in &scans {
        let file = format!("view_{}.pcd", s.view);
        let path = out.join(&file);
        let f =
            std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
        preshape_sim::pcd::write(s, &mut std::io::BufWriter::new(f))?;
        let (t, q) = (
            s.sensor_pose.translation.vector,
            s.sensor_pose.rotation.quaternion(),
        );
        views.push(ViewFile {
            file,
            frame_id: scene.frame(&view_name(s.view as usize)),
            translation: [t.x, t.y, t.z],
            rotation_xyzw: [q.i, q.j, q.k, q.w],
            points_with_return: s.valid_count(),
        });
        println!(
            "{}: {} × {} points, {} with a return",
            path.display(),
            s.width,
            s.height,
            s.valid_count()
        );
    }
    let faces = sc
        .truth
        .iter()
        .enumerate()
        .filter_map(|(label, t)| t.as_ref().map(|t| (label, FaceFile::from(t))))
        .collect();
    let file = SceneFile {
        object: sc.name.clone(),
        views,
        faces,
    };
    let path = out.join("scene.yaml");
    std::fs::write(&path, serde_yaml_ng::to_string(&file)?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// View v's name: a, b, …
fn view_name(v: usize) -> String {
    char::from(b'a' + (v % 26) as u8).to_string()
}

/// A bag as the sensors would record it: /tf_static with the sensor frames, then `frames` sets
/// of organized clouds (x y z label), one a second: the striper's two views on
/// /striper/view_{a,b}/points, or each camera's on /camera_{a,b,…}/depth/points (one camera or
/// more).
pub fn to_bag(scene: &SceneArgs, path: &Path, frames: u32) -> Result<()> {
    let sc = scene.scene()?;
    let striper = scene.sensor == Sensor::Striper;
    if striper && scene.azimuths.len() != 2 {
        bail!("a striper bag has two views: give two --azimuths");
    }
    if scene.azimuths.len() > 8 {
        bail!("a bag has at most 8 cameras");
    }
    let names: Vec<String> = (0..scene.azimuths.len()).map(view_name).collect();
    // Checked before the file is made.
    scene.scan_all(&sc, scene.seed).map(drop)?;
    let mut w = preshape_ros::bag::BagWriter::create(path)?;
    let t0 = 1_700_000_000.0;
    let ns = |t: f64| (t * 1e9) as u64;
    let poses: Vec<Isometry3<f64>> = scene.azimuths.iter().map(|a| scene.view_pose(*a)).collect();
    let tf = TFMessage {
        transforms: poses
            .iter()
            .zip(&names)
            .map(|(p, n)| sensor_frame(p, &scene.frame(n), t0))
            .collect(),
    };
    w.write("/tf_static", ns(t0), &tf)?;
    for k in 0..frames {
        let scans = scene.scan_all(&sc, scene.seed + k as u64 * 7)?;
        for (v, (s, n)) in scans.iter().zip(&names).enumerate() {
            // The second view's stripe sweep (or exposure) ends 10 ms after the first's.
            let t = t0 + 0.5 + k as f64 + 0.01 * v as f64;
            let header = Header {
                stamp: Time::from_secs(t),
                frame_id: scene.frame(n),
            };
            let cloud = preshape_ros::wire::pointcloud::build(
                header, s.width, s.height, &s.points, &s.labels,
            );
            w.write(&scene.topic(n), ns(t), &cloud)?;
        }
    }
    w.finish()?;
    println!(
        "wrote {}: {} ({frames} pairs of views, azimuths {:?}°)",
        path.display(),
        sc.name,
        scene.azimuths
    );
    Ok(())
}

/// The static transform world → `frame`.
fn sensor_frame(p: &Isometry3<f64>, frame: &str, t0: f64) -> TransformStamped {
    let pose = preshape_ros::wire::convert::pose(p);
    TransformStamped {
        header: Header {
            stamp: Time::from_secs(t0),
            frame_id: "world".into(),
        },
        child_frame_id: frame.into(),
        transform: Transform {
            translation: Vector3 {
                x: pose.position.x,
                y: pose.position.y,
                z: pose.position.z,
            },
            rotation: pose.orientation,
        },
    }
}
