//! Depth images (issue 13, part): a pinhole camera's sensor_msgs/Image + CameraInfo, made here by
//! ray casting the cuboid (60 × 40 × 80 mm) on a table, gives the same cloud as the camera's
//! points computed from the hits themselves, and so the same patches; and the node, given depth
//! topics, plans from them as from that cloud. Both are segmented in the camera's own pixels:
//! every visible face of the box is a patch.

use nalgebra::{Isometry3, Point3, Vector3};
use preshape_ros::wire::depth;
use preshape_ros::wire::msgs::builtin_interfaces::msg::Time;
use preshape_ros::wire::msgs::sensor_msgs::msg::{CameraInfo, Image, PointCloud2};
use preshape_ros::wire::msgs::std_msgs::msg::Header;

pub const W: u32 = 320;
pub const H: u32 = 240;
pub const F: f64 = 400.0;
const BOX_LO: [f64; 3] = [-0.03, -0.02, 0.0];
const BOX_HI: [f64; 3] = [0.03, 0.02, 0.08];
const TABLE_HALF: f64 = 0.2;

/// The nearest hit of the ray o + t d (t > 0) with the box and the table.
fn cast(o: &Point3<f64>, d: &Vector3<f64>) -> Option<f64> {
    let mut best: Option<f64> = None;
    let mut keep = |t: f64| {
        if t > 1e-9 && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    };
    // The table, z = 0, within its square.
    if d.z < 0.0 {
        let t = -o.z / d.z;
        let p = o + d * t;
        if p.x.abs() <= TABLE_HALF && p.y.abs() <= TABLE_HALF {
            keep(t);
        }
    }
    // The box, by slabs.
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..3 {
        let (lo, hi) = ((BOX_LO[a] - o[a]) / d[a], (BOX_HI[a] - o[a]) / d[a]);
        t0 = t0.max(lo.min(hi));
        t1 = t1.min(lo.max(hi));
    }
    if t1 >= t0.max(0.0) {
        keep(t0);
    }
    best
}

/// The camera's view from `pose` (its optical frame in the world): per pixel the depth along
/// the optical axis (NaN: no return) and the hit in the camera frame, from the hit itself.
pub fn render(pose: &Isometry3<f64>) -> (Vec<f32>, Vec<[f32; 3]>) {
    let (cx, cy) = ((W as f64 - 1.0) / 2.0, (H as f64 - 1.0) / 2.0);
    let o = Point3::from(pose.translation.vector);
    let mut depth = Vec::new();
    let mut hits = Vec::new();
    for v in 0..H {
        for u in 0..W {
            let d = pose.rotation * Vector3::new((u as f64 - cx) / F, (v as f64 - cy) / F, 1.0);
            match cast(&o, &d) {
                Some(t) => {
                    let cam = pose.inverse() * (o + d * t);
                    depth.push(cam.z as f32);
                    hits.push([cam.x as f32, cam.y as f32, cam.z as f32]);
                }
                None => {
                    depth.push(f32::NAN);
                    hits.push([f32::NAN; 3]);
                }
            }
        }
    }
    (depth, hits)
}

/// A 32FC1 image and its camera info for `depth`, stamped `sec`, in `frame`.
pub fn image_and_info(depth: &[f32], frame: &str, sec: i32) -> (Image, CameraInfo) {
    let header = Header {
        stamp: Time { sec, nanosec: 0 },
        frame_id: frame.into(),
    };
    let (cx, cy) = ((W as f64 - 1.0) / 2.0, (H as f64 - 1.0) / 2.0);
    let image = Image {
        header: header.clone(),
        height: H,
        width: W,
        encoding: "32FC1".into(),
        is_bigendian: 0,
        step: 4 * W,
        data: depth.iter().flat_map(|z| z.to_le_bytes()).collect(),
    };
    let info = CameraInfo {
        header,
        height: H,
        width: W,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [F, 0.0, cx, 0.0, F, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [F, 0.0, cx, 0.0, 0.0, F, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        ..Default::default()
    };
    (image, info)
}

fn xyz(c: &PointCloud2, i: usize) -> [f32; 3] {
    let at = |k: usize| {
        let o = i * c.point_step as usize + 4 * k;
        f32::from_le_bytes(c.data[o..o + 4].try_into().unwrap())
    };
    [at(0), at(1), at(2)]
}

#[test]
fn a_depth_image_gives_the_cameras_points_and_the_same_patches() {
    let poses = [
        preshape_sim::view_from(225f64.to_radians()),
        preshape_sim::view_from(45f64.to_radians()),
    ];
    let mut from_depth = Vec::new();
    let mut from_hits = Vec::new();
    for (v, pose) in poses.iter().enumerate() {
        let (z, hits) = render(pose);
        let (image, info) = image_and_info(&z, &format!("camera_{v}_optical"), 1);
        let c = depth::cloud(&image, &info, 1 << 22).unwrap();
        // Every pixel back-projects to its hit, to float precision.
        let mut valid = 0;
        for (i, h) in hits.iter().enumerate() {
            let p = xyz(&c, i);
            if h[2].is_nan() {
                assert!(p[2].is_nan(), "pixel {i}: no return, but {p:?}");
                continue;
            }
            valid += 1;
            for k in 0..3 {
                assert!((p[k] - h[k]).abs() < 2e-6, "pixel {i}: {p:?} vs {h:?}");
            }
        }
        assert!(valid > 40_000, "{valid} returns");
        from_depth.push((c, *pose));
        let hit_cloud = preshape_ros::wire::pointcloud::build(
            image.header.clone(),
            W as usize,
            H as usize,
            &hits,
            &vec![0; hits.len()],
        );
        from_hits.push((hit_cloud, *pose));
    }
    let plan = |clouds: &[(PointCloud2, Isometry3<f64>)]| {
        let pair: Vec<_> = clouds.iter().map(|(c, p)| (c, *p)).collect();
        preshape_ros::session::plan_pair(
            &pair,
            "world",
            &Default::default(),
            &Default::default(),
            1 << 22,
        )
        .unwrap()
    };
    let (a, b) = (plan(&from_depth), plan(&from_hits));
    let normals = |o: &preshape_ros::session::PairOutput| -> Vec<(Vector3<f64>, f64)> {
        o.grasp_plan
            .patches
            .iter()
            .map(|p| {
                (
                    Vector3::new(p.normal.x, p.normal.y, p.normal.z),
                    p.centroid.z,
                )
            })
            .collect()
    };
    let (na, nb) = (normals(&a), normals(&b));
    // The box's top and its four sides (two from each camera) and the table, each a patch
    // (hand-worked normals: the box is axis-aligned).
    for (want, z) in [
        (Vector3::z(), Some(0.08)),
        (Vector3::x(), None),
        (-Vector3::x(), None),
        (Vector3::y(), None),
        (-Vector3::y(), None),
        (Vector3::z(), Some(0.0)),
    ] {
        let found = na.iter().any(|(n, c)| {
            n.angle(&want).to_degrees() < 2.0 && z.is_none_or(|z| (c - z).abs() < 0.002)
        });
        assert!(found, "no patch with normal {want:?} at {z:?}: {na:?}");
    }
    assert_eq!(na.len(), nb.len(), "{na:?}\n{nb:?}");
    for ((n1, z1), (n2, z2)) in na.iter().zip(&nb) {
        assert!(n1.angle(n2).to_degrees() < 0.5 && (z1 - z2).abs() < 1e-3);
    }
}

/// The node with `depth_topics` (and no cloud topics): `play` publishes the two cameras' depth
/// images, their camera infos and `/tf_static`; the GraspPlan it publishes has the patches
/// the same clouds give in-process, from the cameras' frames.
#[test]
fn the_node_plans_from_depth_images_and_camera_infos() {
    use preshape_ros::wire::msgs::geometry_msgs::msg::{
        Quaternion, Transform, TransformStamped, Vector3 as V3,
    };
    use preshape_ros::wire::msgs::tf2_msgs::msg::TFMessage;
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let bag = dir.join("depth-cameras.mcap");
    let poses = [
        preshape_sim::view_from(225f64.to_radians()),
        preshape_sim::view_from(45f64.to_radians()),
    ];
    let sec = 1_700_000_000;
    let stamp = Time { sec, nanosec: 0 };
    let ns = sec as u64 * 1_000_000_000;
    let mut w = preshape_ros::bag::BagWriter::create(&bag).unwrap();
    let tf = TFMessage {
        transforms: poses
            .iter()
            .enumerate()
            .map(|(v, p)| {
                let q = p.rotation.quaternion();
                TransformStamped {
                    header: Header {
                        stamp: stamp.clone(),
                        frame_id: "world".into(),
                    },
                    child_frame_id: format!("cam_{v}_optical"),
                    transform: Transform {
                        translation: V3 {
                            x: p.translation.x,
                            y: p.translation.y,
                            z: p.translation.z,
                        },
                        rotation: Quaternion {
                            x: q.i,
                            y: q.j,
                            z: q.k,
                            w: q.w,
                        },
                    },
                }
            })
            .collect(),
    };
    w.write("/tf_static", ns, &tf).unwrap();
    let mut clouds = Vec::new();
    for (v, pose) in poses.iter().enumerate() {
        let (z, _) = render(pose);
        let (image, info) = image_and_info(&z, &format!("cam_{v}_optical"), sec);
        w.write(&format!("/cam_{v}/depth/camera_info"), ns + 1, &info)
            .unwrap();
        w.write(&format!("/cam_{v}/depth/image_rect_raw"), ns + 2, &image)
            .unwrap();
        clouds.push((depth::cloud(&image, &info, 1 << 22).unwrap(), *pose));
    }
    w.finish().unwrap();
    let pair: Vec<_> = clouds.iter().map(|(c, p)| (c, *p)).collect();
    let expected = preshape_ros::session::plan_pair(
        &pair,
        "world",
        &Default::default(),
        &Default::default(),
        1 << 22,
    )
    .unwrap();
    let (echo, log) = (dir.join("depth-echo.yaml"), dir.join("depth-node.log"));
    let script = format!(
        "B={b}; \
         $B node --ros-args -p 'cloud_topics:=[]' -p 'depth_topics:=[/cam_0/depth/image_rect_raw, /cam_1/depth/image_rect_raw]' > {log} 2>&1 & N=$!; \
         $B echo /preshape/grasp_plan --count 1 --timeout 60 > {echo} & E=$!; \
         sleep 2; $B play {bag} --delay 1 >/dev/null 2>&1; \
         wait $E; R=$?; kill -INT $N; wait $N; NR=$?; echo \"echo=$R node=$NR\"",
        b = env!("CARGO_BIN_EXE_preshape"),
        log = log.display(),
        echo = echo.display(),
        bag = bag.display(),
    );
    let out = std::process::Command::new("unshare")
        .args([
            "-n",
            "sh",
            "-c",
            &format!("ip link set lo up && ip link set lo multicast on && {script}"),
        ])
        .env_remove("RUST_LOG")
        .env_remove("ROS_DOMAIN_ID")
        .output()
        .expect("unshare runs (root, util-linux)");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let node_log = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(text.contains("echo=0 node=0"), "{text}\n{node_log}");
    let echoed = std::fs::read_to_string(&echo).unwrap();
    let doc = echoed
        .split("\n---")
        .find(|d| d.contains("input_frames"))
        .expect("a GraspPlan");
    let plan: serde_yaml_ng::Value = serde_yaml_ng::from_str(doc).unwrap();
    assert_eq!(
        plan["input_frames"],
        serde_yaml_ng::to_value(["cam_0_optical", "cam_1_optical"]).unwrap(),
        "{node_log}"
    );
    // echo elides long sequences as "<sequence of N elements>".
    let count = |v: &serde_yaml_ng::Value| -> usize {
        v.as_sequence().map(|s| s.len()).unwrap_or_else(|| {
            let t = v.as_str().unwrap_or_default();
            t.trim_start_matches("<sequence of ")
                .split(' ')
                .next()
                .and_then(|n| n.parse().ok())
                .unwrap_or(usize::MAX)
        })
    };
    assert_eq!(
        count(&plan["patches"]),
        expected.grasp_plan.patches.len(),
        "{node_log}"
    );
    assert_eq!(count(&plan["grasps"]), expected.grasp_plan.grasps.len());
}
