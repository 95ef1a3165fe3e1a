//! The striper simulator against projections worked out by hand, and its files.

use nalgebra::Isometry3;
use preshape_ros::wire::pointcloud;
use preshape_sim::Scene;
use preshape_sim::Solid;
use preshape_sim::{default_views, scan, StriperConfig};

#[test]
fn face_pixel_counts_match_projected_areas() {
    // View 0 looks from azimuth 225°, 45° up: the reversed ray is (−½, −½, √½). A face of area A
    // with normal n covers A·(n·r)/(1 mm²) pixels of the orthographic 1 mm grid:
    //   −y face 60 × 80 mm, n·r = ½  → 2400 px;  −x face 40 × 80 mm, ½ → 1600 px;
    //   top 60 × 40 mm, √½ → 1697 px. Faces turned away are hidden.
    let scene = Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity());
    let s = scan(&scene, &default_views()[0], 0, &StriperConfig::default());
    let count = |l: u32| s.labels.iter().filter(|&&x| x == l).count() as f64;
    // Labels: 2 bottom, 3 top, 4 (−y), 5 (+x), 6 (+y), 7 (−x).
    for (label, want) in [(4, 2400.0), (7, 1600.0), (3, 1697.1)] {
        let got = count(label);
        assert!(
            (got - want).abs() < 0.02 * want,
            "face {label}: {got} px, want {want}"
        );
    }
    assert_eq!(count(5) + count(6) + count(2), 0.0);
    // Depths are quantised to 256 levels over [near, far]: every table point is within half a
    // level of z = 0 once taken to the planning frame.
    let cfg = StriperConfig::default();
    let step = (cfg.far - cfg.near) / 255.0;
    for (p, l) in s.points.iter().zip(&s.labels) {
        if *l == 1 {
            let w = s.sensor_pose * nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            // A depth error e along a ray 45° from the table's normal moves z by e·cos 45°.
            assert!(
                w.z.abs() <= 0.5 * step * 0.7072 + 1e-6,
                "table point at z = {}",
                w.z
            );
        }
    }
}

#[test]
fn scans_survive_pcd_and_pointcloud2_round_trips() {
    let scene = Scene::cylinder(0.035, 0.08, 64, nalgebra::Vector3::zeros());
    let s = scan(
        &scene,
        &default_views()[1],
        1,
        &StriperConfig {
            noise: 0.0003,
            ..Default::default()
        },
    );
    let mut buf = Vec::new();
    preshape_sim::pcd::write(&s, &mut buf).unwrap();
    let back = preshape_sim::pcd::read(&mut std::io::Cursor::new(&buf)).unwrap();
    assert_eq!((back.width, back.height), (256, 256));
    assert_eq!(back.labels, s.labels);
    for (a, b) in back.points.iter().zip(&s.points) {
        assert!(a == b || (a[2].is_nan() && b[2].is_nan()));
    }
    assert!(
        (back.sensor_pose.translation.vector - s.sensor_pose.translation.vector).norm() < 1e-12
    );
    assert!(back.sensor_pose.rotation.angle_to(&s.sensor_pose.rotation) < 1e-9);
    // Truncated data is an error, not a panic.
    assert!(preshape_sim::pcd::read(&mut std::io::Cursor::new(&buf[..buf.len() - 5])).is_err());
    // A VIEWPOINT that is no pose is refused, not read as a NaN sensor pose.
    let header_end = buf.windows(12).position(|w| w == b"DATA binary\n").unwrap();
    let text = String::from_utf8(buf[..header_end].to_vec()).unwrap();
    let vp = text.lines().find(|l| l.starts_with("VIEWPOINT")).unwrap();
    for bad in ["VIEWPOINT 0 0 0.5 0 0 0 0", "VIEWPOINT 0 0 nan 1 0 0 0"] {
        let edited = [
            &buf[..text.find(vp).unwrap()],
            bad.as_bytes(),
            &buf[text.find(vp).unwrap() + vp.len()..],
        ]
        .concat();
        let Err(e) = preshape_sim::pcd::read(&mut std::io::Cursor::new(&edited)) else {
            panic!("{bad} was read as a pose");
        };
        assert!(e.to_string().contains("VIEWPOINT"), "{e}");
    }
    let cloud = pointcloud::build(Default::default(), s.width, s.height, &s.points, &s.labels);
    let read = pointcloud::read(&cloud, 1 << 20).unwrap();
    assert_eq!(read.labels.unwrap(), s.labels);
    assert_eq!(read.points.len(), 65536);
}
