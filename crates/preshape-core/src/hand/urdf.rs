//! The configured hand as a URDF, so that `robot_state_publisher` and RViz show it: the palm
//! frame as the root link (the frame a grasp's wrist pose places), each digit a chain of
//! revolute joints named and limited as they are published, and the collision model's shapes
//! (the palm box; each link a capsule, written as a cylinder with a sphere at each end, since URDF
//! has no capsule).
//!
//! Kinematics as DESIGN.md §2: a digit's links lie in the plane through its base spanned by its
//! outward direction `o` and palm z; joint β rotates a link from `o` towards +z. In URDF terms
//! each link's frame has x along the link and flexes about its −y axis; the fingers' abduction
//! joints turn about ±z, so that both read positive when the fingers spread (as published).

use super::model::{Digit, HandModel};
use std::fmt::Write;

/// The robot's name in the URDF.
pub const ROBOT_NAME: &str = "preshape_hand";
/// The root link: the palm frame.
pub const PALM_LINK: &str = "palm";

fn capsule(out: &mut String, length: f64, radius: f64) {
    let half = length / 2.0;
    for tag in ["visual", "collision"] {
        let _ = write!(
            out,
            r#"    <{tag}><origin xyz="{half} 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="{radius}" length="{length}"/></geometry></{tag}>
    <{tag}><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="{radius}"/></geometry></{tag}>
    <{tag}><origin xyz="{length} 0 0" rpy="0 0 0"/><geometry><sphere radius="{radius}"/></geometry></{tag}>
"#
        );
    }
}

/// The hand's URDF, its root link (the palm frame) named `root`: [`PALM_LINK`], or the TF frame
/// the node publishes the best grasp's wrist as, so that `robot_state_publisher` hangs the hand
/// there.
pub fn urdf(hand: &HandModel, root: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(out, r#"<?xml version="1.0"?>"#);
    let _ = writeln!(
        out,
        "<!-- The preshape planner's hand model (preshape urdf): joints as published in GraspPlan. -->"
    );
    let _ = writeln!(out, r#"<robot name="{ROBOT_NAME}">"#);
    let (lo, hi) = (hand.palm_box_min, hand.palm_box_max);
    let size = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let centre = [
        (hi[0] + lo[0]) / 2.0,
        (hi[1] + lo[1]) / 2.0,
        (hi[2] + lo[2]) / 2.0,
    ];
    let _ = writeln!(out, r#"  <link name="{root}">"#);
    for tag in ["visual", "collision"] {
        let _ = writeln!(
            out,
            r#"    <{tag}><origin xyz="{} {} {}" rpy="0 0 0"/><geometry><box size="{} {} {}"/></geometry></{tag}>"#,
            centre[0], centre[1], centre[2], size[0], size[1], size[2]
        );
    }
    let _ = writeln!(out, "  </link>");
    for d in Digit::ALL {
        digit_links(&mut out, hand, d, root);
    }
    let _ = writeln!(out, "</robot>");
    out
}

/// One digit's links and joints: its mount (the thumb's fixed, a finger's abduction), the
/// proximal, middle and distal links as capsules, and its fingertip frame.
fn digit_links(out: &mut String, hand: &HandModel, d: Digit, root: &str) {
    let lim = &hand.joint_limits;
    let limits = [lim.proximal, lim.middle, lim.distal];
    let names = ["proximal", "middle", "distal"];
    let link_r = [
        hand.link_capsule_radius(),
        hand.link_capsule_radius(),
        hand.fingertip_radius,
    ];
    let digit = d.name();
    let b = hand.base(d);
    // The digit's base frame: x along o at zero abduction (thumb −x: yaw π).
    let yaw = if d == Digit::Thumb {
        std::f64::consts::PI
    } else {
        0.0
    };
    let base_link = format!("{digit}_base");
    let _ = writeln!(out, r#"  <link name="{base_link}"/>"#);
    match d {
        Digit::Thumb => {
            let _ = writeln!(
                out,
                r#"  <joint name="{digit}_mount" type="fixed"><parent link="{root}"/><child link="{base_link}"/><origin xyz="{} {} {}" rpy="0 0 {yaw}"/></joint>"#,
                b.x, b.y, b.z
            );
        }
        _ => {
            let sense = if d == Digit::Finger1 { 1.0 } else { -1.0 };
            let _ = writeln!(
                out,
                r#"  <joint name="{digit}_abduction" type="revolute"><parent link="{root}"/><child link="{base_link}"/><origin xyz="{} {} {}" rpy="0 0 0"/><axis xyz="0 0 {sense}"/><limit lower="{}" upper="{}" effort="10" velocity="2"/></joint>"#,
                b.x, b.y, b.z, lim.abduction[0], lim.abduction[1]
            );
        }
    }
    let mut parent = base_link;
    for k in 0..3 {
        let link = format!("{digit}_{}_link", names[k]);
        let along = if k == 0 {
            0.0
        } else {
            hand.link_lengths[k - 1]
        };
        let _ = writeln!(
            out,
            r#"  <joint name="{digit}_{}" type="revolute"><parent link="{parent}"/><child link="{link}"/><origin xyz="{along} 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="{}" upper="{}" effort="10" velocity="2"/></joint>"#,
            names[k], limits[k][0], limits[k][1]
        );
        let _ = writeln!(out, r#"  <link name="{link}">"#);
        capsule(out, hand.link_lengths[k], link_r[k]);
        let _ = writeln!(out, "  </link>");
        parent = link;
    }
    // The fingertip centre, a frame to show contacts from.
    let _ = writeln!(out, r#"  <link name="{digit}_tip"/>"#);
    let _ = writeln!(
        out,
        r#"  <joint name="{digit}_tip_fixed" type="fixed"><parent link="{parent}"/><child link="{digit}_tip"/><origin xyz="{} 0 0" rpy="0 0 0"/></joint>"#,
        hand.link_lengths[2]
    );
}
