//! Forward kinematics and strategy preshapes against fingertip positions computed by hand.

use preshape_core::hand::{aperture, Strategy};
use preshape_core::hand::{Digit, DigitJoints, HandModel};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

fn close(a: [f64; 3], b: [f64; 3], tol: f64) {
    for k in 0..3 {
        assert!((a[k] - b[k]).abs() < tol, "{a:?} vs {b:?}");
    }
}

#[test]
fn p1_preshape_fingertips_by_hand() {
    let hand = HandModel::default();
    // P1, θ0 = π/4: β = 45°, 90°, 120°.
    // r = 45 cos45 + 28 cos90 + 20 cos120 = 31.8198 + 0 − 10 = 21.8198 mm
    // h = 45 sin45 + 28 sin90 + 20 sin120 = 31.8198 + 28 + 17.3205 = 77.1403 mm
    let j = Strategy::P1.preshape_joints(FRAC_PI_4);
    let (r, h) = (0.021_819_8, 0.077_140_3);
    let t = hand.fingertip(Digit::Thumb, &j, 0.0);
    close(t.coords.into(), [-0.030 - r, 0.0, h], 1e-6);
    for alpha_deg in [0.0f64, 20.0, 45.0] {
        let a = alpha_deg.to_radians();
        let f1 = hand.fingertip(Digit::Finger1, &j, a);
        let f2 = hand.fingertip(Digit::Finger2, &j, a);
        close(
            f1.coords.into(),
            [0.030 + r * a.cos(), 0.012 + r * a.sin(), h],
            1e-6,
        );
        close(
            f2.coords.into(),
            [0.030 + r * a.cos(), -0.012 - r * a.sin(), h],
            1e-6,
        );
    }
}

#[test]
fn p2_preshape_fingertips_by_hand() {
    let hand = HandModel::default();
    // P2, θ0 = 0.5: φ0 = 0.3π − 0.3 = 0.642478, ψ0 = 2φ0/3; β = 0.5, 1.142478, π/2.
    // r = 45 cos0.5 + 28 cos1.142478 + 20·0 = 39.4912 + 11.6295 = 51.1208 mm
    // h = 45 sin0.5 + 28 sin1.142478 + 20 = 21.5739 + 25.4709 + 20 = 67.0448 mm
    let j = Strategy::P2.preshape_joints(0.5);
    assert!((j.phi - 0.642_477_8).abs() < 1e-6);
    let (r, h) = (0.051_120_8, 0.067_044_8);
    let a = 30f64.to_radians();
    let f1 = hand.fingertip(Digit::Finger1, &j, a);
    close(
        f1.coords.into(),
        [0.030 + r * 0.866_025_4, 0.012 + r * 0.5, h],
        2e-7,
    );
    let f2 = hand.fingertip(Digit::Finger2, &j, 60f64.to_radians());
    close(
        f2.coords.into(),
        [0.030 + r * 0.5, -0.012 - r * 0.866_025_4, h],
        2e-7,
    );
}

#[test]
fn closure_moves_fingertips_inward_and_distal_links_start_vertical() {
    let hand = HandModel::default();
    // The distal link (tip − distal joint) points straight out of the palm, +z palm, for P1 at
    // θ0 = π/12 and for P2 at every θ0.
    for (s, t0) in [
        (Strategy::P1, PI / 12.0),
        (Strategy::P2, 0.2),
        (Strategy::P2, 1.3),
    ] {
        let j = s.preshape_joints(t0);
        for d in Digit::ALL {
            let p = hand.digit_points(d, &j, 0.4);
            let link = (p[3] - p[2]).normalize();
            assert!((link.z - 1.0).abs() < 1e-12, "{s} θ0={t0} {d}: {link:?}");
        }
    }
    // P1 closure at θ = π/2 (end): r = 45·0 + 28 cos135° + 20 cos165° = −19.799 − 19.319 = −39.118 mm
    let end = Strategy::P1.joints_at(0.5, FRAC_PI_2);
    let (r, _) = hand.reach(&end);
    assert!((r + 0.039_118).abs() < 1e-6, "{r}");
    // The P1 aperture range at α = 0 is 60 mm + 2r over θ0 ∈ (π/12, π/2):
    // r(π/12) = 45 cos15° + 28 cos60° + 20 cos90° = 43.467 + 14 + 0 = 57.467 mm → 174.93 mm.
    let a = aperture(&hand, Strategy::P1, PI / 12.0, 0.0);
    assert!((a - 0.174_935).abs() < 1e-5, "{a}");
    let _ = DigitJoints {
        theta: 0.0,
        phi: 0.0,
        psi: 0.0,
    };
}

/// `preshape urdf`, read by urdf-rs: its joints are the published ones with the hand's limits,
/// and forward kinematics through its chain (composed here from the URDF's origins and axes)
/// puts every joint and fingertip where DESIGN.md §2 does (`common::digit_points`).
#[test]
fn the_urdf_is_the_hand_model() {
    use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
    use preshape_core::hand::JOINT_NAMES;
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_preshape"))
        .arg("urdf")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let robot = urdf_rs::read_from_string(&String::from_utf8(out.stdout).unwrap()).unwrap();
    let hand = HandModel::default();
    let mut revolute: Vec<&str> = robot
        .joints
        .iter()
        .filter(|j| matches!(j.joint_type, urdf_rs::JointType::Revolute))
        .map(|j| j.name.as_str())
        .collect();
    revolute.sort();
    let mut want = JOINT_NAMES.to_vec();
    want.sort();
    assert_eq!(revolute, want);
    for j in robot
        .joints
        .iter()
        .filter(|j| j.name.ends_with("_abduction"))
    {
        assert_eq!([j.limit.lower, j.limit.upper], hand.joint_limits.abduction);
    }
    // The chain from the palm to a link, each joint at `value(name)`.
    let pose_of = |link: &str, value: &dyn Fn(&str) -> f64| -> Isometry3<f64> {
        let mut chain = Vec::new();
        let mut at = link.to_string();
        while at != "palm" {
            let j = robot.joints.iter().find(|j| j.child.link == at).unwrap();
            chain.push(j);
            at = j.parent.link.clone();
        }
        chain.iter().rev().fold(Isometry3::identity(), |pose, j| {
            let [x, y, z] = j.origin.xyz.0;
            let [r, p, yw] = j.origin.rpy.0;
            let origin = Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_euler_angles(r, p, yw),
            );
            let turn = match j.joint_type {
                urdf_rs::JointType::Revolute => UnitQuaternion::from_axis_angle(
                    &Unit::new_normalize(Vector3::from(j.axis.xyz.0)),
                    value(&j.name),
                ),
                _ => UnitQuaternion::identity(),
            };
            pose * origin * Isometry3::from_parts(Translation3::identity(), turn)
        })
    };
    for (k, posture) in [
        [0.3, 0.5, 0.7, 0.2],
        [1.2, 0.1, 1.5, 0.9],
        [0.0, 0.0, 0.0, 0.0],
    ]
    .iter()
    .enumerate()
    {
        let [theta, phi, psi, alpha] = *posture;
        let value = |name: &str| {
            if name.ends_with("_abduction") {
                alpha
            } else if name.ends_with("_proximal") {
                theta
            } else if name.ends_with("_middle") {
                phi
            } else {
                psi
            }
        };
        for (d, digit) in ["thumb", "finger_1", "finger_2"].iter().enumerate() {
            let want = crate::common::digit_points(d, [theta, phi, psi], alpha);
            let links = [
                format!("{digit}_proximal_link"),
                format!("{digit}_middle_link"),
                format!("{digit}_distal_link"),
                format!("{digit}_tip"),
            ];
            for (i, l) in links.iter().enumerate() {
                let got = pose_of(l, &value) * nalgebra::Point3::origin();
                assert!(
                    (got - want[i]).norm() < 1e-9,
                    "posture {k}, {l}: {got:?} vs {:?}",
                    want[i]
                );
            }
        }
    }
    // At the published joint angles: replay the cuboid bag, and for every moveit_msgs/Grasp the
    // URDF's chain at its grasp_posture's last point, placed at its grasp_pose, puts each
    // fingertip on the end of the GraspPlan's path for that digit, a fingertip radius from a
    // tip contact; at its pre_grasp_posture, on the path's start.
    let msgs = preshape_ros::bag::read(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/bags/cuboid.mcap"
    )))
    .unwrap();
    let mut checked = 0;
    preshape_ros::session::replay::<std::io::Cursor<Vec<u8>>>(
        &msgs,
        &Default::default(),
        &Default::default(),
        &Default::default(),
        None,
        |out, _| {
            let list = preshape_ros::wire::moveit::grasp_list(&out.grasp_plan, &Default::default());
            for (g, pg) in list.grasps.iter().zip(&out.grasp_plan.grasps) {
                assert_eq!(g.id, pg.id);
                let p = &g.grasp_pose.pose;
                let wrist = Isometry3::from_parts(
                    Translation3::new(p.position.x, p.position.y, p.position.z),
                    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                        p.orientation.w,
                        p.orientation.x,
                        p.orientation.y,
                        p.orientation.z,
                    )),
                );
                for (traj, end) in [(&g.grasp_posture, true), (&g.pre_grasp_posture, false)] {
                    let point = if end {
                        traj.points.last()
                    } else {
                        traj.points.first()
                    };
                    let q = &point.unwrap().positions;
                    let value = |name: &str| {
                        let i = traj.joint_names.iter().position(|n| n == name).unwrap();
                        q[i]
                    };
                    for c in &pg.contacts {
                        let tip = wrist
                            * pose_of(&format!("{}_tip", c.digit), &value)
                            * nalgebra::Point3::origin();
                        let on_path = if end { c.path.last() } else { c.path.first() }.unwrap();
                        let want = nalgebra::Point3::new(on_path.x, on_path.y, on_path.z);
                        assert!((tip - want).norm() < 1e-6, "{} {}", g.id, c.digit);
                        if end && c.kind == 1 {
                            let contact = nalgebra::Point3::new(c.point.x, c.point.y, c.point.z);
                            let gap = (tip - contact).norm();
                            assert!((gap - hand.fingertip_radius).abs() < 5e-4, "{gap}");
                        }
                    }
                }
                checked += 1;
            }
        },
        |_| {},
    )
    .unwrap();
    // Per pair 8 top-down grasps and 16 from the side approaches.
    assert_eq!(checked, 3 * 24);
}
