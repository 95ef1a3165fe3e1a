//! From the planner's data to ROS 2 messages: GraspPlan (DESIGN.md §5) and a MarkerArray that
//! draws patches, the hand and fingertip trajectories for RViz and Foxglove.

use crate::wire::msgs::builtin_interfaces::msg::{Duration, Time};
use crate::wire::msgs::geometry_msgs::msg::{Point, Pose, PoseStamped, Quaternion, Vector3};
use crate::wire::msgs::preshape_msgs::msg as pm;
use crate::wire::msgs::std_msgs::msg::{ColorRGBA, Header};
use crate::wire::msgs::trajectory_msgs::msg::{JointTrajectory, JointTrajectoryPoint};
use crate::wire::msgs::visualization_msgs::msg::{Marker, MarkerArray};
use nalgebra::Isometry3;
use preshape_core::geometry::{P3, V3};
use preshape_core::hand::{Digit, HandModel, HandPosture, JOINT_NAMES};
use preshape_core::objects::SceneObject;
use preshape_core::planning::features::FeatureVerdict;
use preshape_core::planning::planner::{Plan, PlannedGrasp};
use preshape_core::planning::verification::ContactKind;
use preshape_core::surface::{QuadricClass, Surface, SurfacePatch};

/// A geometry_msgs/Point.
pub fn point(p: &P3) -> Point {
    Point {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

/// A geometry_msgs/Vector3.
pub fn vector(v: &V3) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// A geometry_msgs/Pose.
pub fn pose(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion();
    Pose {
        position: point(&P3::from(iso.translation.vector)),
        orientation: Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        },
    }
}

fn duration(secs: f64) -> Duration {
    let t = Time::from_secs(secs);
    Duration {
        sec: t.sec,
        nanosec: t.nanosec,
    }
}

fn trajectory(header: &Header, points: &[(f64, HandPosture)]) -> JointTrajectory {
    JointTrajectory {
        header: header.clone(),
        joint_names: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
        points: points
            .iter()
            .map(|(t, p)| JointTrajectoryPoint {
                positions: p.joint_values().to_vec(),
                time_from_start: duration(*t),
                ..Default::default()
            })
            .collect(),
    }
}

/// A patch as preshape_msgs/SurfacePatch, with its feature verdict.
pub fn surface_patch(p: &SurfacePatch, verdict: Option<&FeatureVerdict>) -> pm::SurfacePatch {
    let (ty, parameters, radius, convex) = match &p.surface {
        Surface::Plane(pl) => (
            pm::SurfacePatch::TYPE_PLANE,
            vec![pl.normal[0], pl.normal[1], pl.normal[2], pl.offset],
            0.0,
            false,
        ),
        Surface::Quadric {
            class,
            coefficients,
            radius,
            convex,
        } => (
            match class {
                QuadricClass::Cylinder => pm::SurfacePatch::TYPE_CYLINDER,
                QuadricClass::Sphere => pm::SurfacePatch::TYPE_SPHERE,
                QuadricClass::Other => pm::SurfacePatch::TYPE_QUADRIC,
            },
            coefficients.to_vec(),
            *radius,
            *convex,
        ),
    };
    pm::SurfacePatch {
        id: p.id,
        view: p.view,
        r#type: ty,
        parameters,
        radius,
        convex,
        normal: vector(&p.normal),
        centroid: point(&p.centroid),
        area: p.area,
        boundary: p.boundary.iter().map(point).collect(),
        point_count: p.point_count,
        fit_rms: p.fit_rms,
        support: p.support,
        inferred: p.inferred,
        wall: p.wall,
        object: 0,
        graspable: verdict.is_some_and(|v| v.is_graspable()),
        feature_verdict: verdict.map(|v| v.to_string()).unwrap_or_default(),
    }
}

/// How long the published closure takes from preshape to contact.
pub const CLOSURE_SECONDS: f64 = 1.0;

/// A grasp as preshape_msgs/PlannedGrasp, its trajectories stamped with `header`.
pub fn planned_grasp(g: &PlannedGrasp, header: &Header) -> pm::PlannedGrasp {
    pm::PlannedGrasp {
        id: g.id.clone(),
        strategy: g.strategy.code(),
        object: g.object,
        thumb_patch: g.set.thumb,
        finger_patches: g.finger_patches.to_vec(),
        wrist_pose: PoseStamped {
            header: header.clone(),
            pose: pose(&g.wrist_pose),
        },
        aperture: g.aperture,
        abduction: g.abduction,
        flexion: g.preshape.theta0,
        pre_grasp_posture: trajectory(header, &[(0.0, g.pre_grasp_posture)]),
        grasp_posture: trajectory(
            header,
            &g.grasp_posture
                .iter()
                .map(|p| (p.fraction * CLOSURE_SECONDS, p.posture))
                .collect::<Vec<_>>(),
        ),
        contacts: g
            .contacts
            .iter()
            .map(|c| pm::DigitContact {
                digit: c.digit.name().into(),
                patch: c.patch,
                point: point(&c.point),
                normal: vector(&c.normal),
                kind: match c.kind {
                    ContactKind::Tip => pm::DigitContact::CONTACT_TIP,
                    ContactKind::Lateral => pm::DigitContact::CONTACT_LATERAL,
                },
                distal_angle: c.distal_angle,
                travel: c.travel,
                closure_angle: c.closure_angle(),
                path: c.path.iter().map(point).collect(),
                boundary_distance: c.boundary_distance,
            })
            .collect(),
        distance_variance: g.distance_variance,
        min_friction_coefficient: g.min_friction_coefficient,
        epsilon: g.epsilon.unwrap_or(f64::NAN),
        preshape_deviation: g.preshape_deviation,
        height_shift: g.height_shift,
        quality: g.quality,
        approach_direction: vector(&g.approach()),
        aperture_plane: {
            let n = g.approach();
            let d = -n.dot(&g.contact_centroid().coords);
            crate::wire::msgs::shape_msgs::msg::Plane {
                coef: [n.x, n.y, n.z, d],
            }
        },
        approach_distance: g.approach_distance,
    }
}

/// The inputs a plan came from: stamps and frames of the views.
pub struct PlanInputs<'a> {
    /// The frame the plan is in.
    pub planning_frame: &'a str,
    /// The input clouds' stamps.
    pub stamps: Vec<Time>,
    /// The input clouds' frames.
    pub frames: Vec<String>,
    /// Each stage's wall time, s.
    pub timings: Vec<(&'static str, f64)>,
}

/// The whole plan as preshape_msgs/GraspPlan.
pub fn grasp_plan(plan: &Plan, patches: &[SurfacePatch], inputs: &PlanInputs) -> pm::GraspPlan {
    let newest = inputs
        .stamps
        .iter()
        .max_by_key(|t| t.as_nanos())
        .cloned()
        .unwrap_or_default();
    let header = Header {
        stamp: newest,
        frame_id: inputs.planning_frame.into(),
    };
    let verdict = |id: u32| plan.features.iter().find(|(i, _)| *i == id).map(|(_, v)| v);
    let object_of = |id: u32| {
        plan.objects
            .iter()
            .find(|o| o.patches.contains(&id))
            .map_or(0, |o| o.id)
    };
    pm::GraspPlan {
        header: header.clone(),
        input_stamps: inputs.stamps.clone(),
        input_frames: inputs.frames.clone(),
        patches: patches
            .iter()
            .map(|p| pm::SurfacePatch {
                object: object_of(p.id),
                ..surface_patch(p, verdict(p.id))
            })
            .collect(),
        objects: plan
            .objects
            .iter()
            .map(|o| scene_object(o, plan.planned_objects.contains(&o.id)))
            .collect(),
        two_feature_sets: plan.counts.two_feature as u32,
        three_feature_sets: plan.counts.three_feature as u32,
        attempts: plan
            .attempts
            .iter()
            .map(|a| pm::PlanAttempt {
                thumb_patch: a.set.thumb,
                finger_patches: a.set.fingers.clone(),
                strategy: a.strategy.code(),
                approach_direction: vector(&a.approach),
                success: a.result.is_ok(),
                grasp_id: a.result.clone().unwrap_or_default(),
                failure_reason: a
                    .result
                    .as_ref()
                    .err()
                    .map(|e| e.to_string())
                    .unwrap_or_default(),
            })
            .collect(),
        grasps: plan
            .grasps
            .iter()
            .map(|g| planned_grasp(g, &header))
            .collect(),
        timings: inputs
            .timings
            .iter()
            .map(|(s, t)| pm::StageTiming {
                stage: s.to_string(),
                seconds: *t,
            })
            .collect(),
    }
}

/// An object as preshape_msgs/SceneObject.
pub fn scene_object(o: &SceneObject, planned: bool) -> pm::SceneObject {
    pm::SceneObject {
        id: o.id,
        patches: o.patches.clone(),
        centroid: point(&o.centroid),
        bounding_box_pose: pose(&o.bounding_box.pose),
        bounding_box_size: vector(&o.bounding_box.size),
        point_count: o.point_count,
        planned,
    }
}

/// Object k's colour: well apart in hue for the first few, then round again.
fn object_color(id: u32, a: f32) -> ColorRGBA {
    const PALETTE: [(f32, f32, f32); 6] = [
        (0.12, 0.47, 0.71),
        (0.84, 0.15, 0.16),
        (0.58, 0.40, 0.74),
        (0.09, 0.75, 0.81),
        (0.89, 0.47, 0.76),
        (0.74, 0.74, 0.13),
    ];
    let (r, g, b) = PALETTE[(id.max(1) as usize - 1) % PALETTE.len()];
    color(r, g, b, a)
}

fn color(r: f32, g: f32, b: f32, a: f32) -> ColorRGBA {
    ColorRGBA { r, g, b, a }
}

/// Patch boundaries (support and walls grey, graspable green, others orange), and for the best grasp the
/// hand at contact (links as lines, joints and fingertips as spheres) and the fingertip paths.
pub fn markers(
    plan: &Plan,
    patches: &[SurfacePatch],
    hand: &HandModel,
    header: &Header,
) -> MarkerArray {
    let mut markers = vec![Marker {
        header: header.clone(),
        action: Marker::DELETEALL,
        ..Default::default()
    }];
    for p in patches {
        let graspable = plan
            .features
            .iter()
            .any(|(i, v)| *i == p.id && v.is_graspable());
        let c = if p.support || p.wall {
            color(0.6, 0.6, 0.6, 1.0)
        } else if graspable {
            color(0.1, 0.8, 0.2, 1.0)
        } else {
            color(1.0, 0.6, 0.1, 1.0)
        };
        let mut m = marker(
            header,
            "patches",
            p.id as i32,
            Marker::LINE_STRIP,
            0.001,
            c.clone(),
        );
        m.points = p
            .boundary
            .iter()
            .chain(p.boundary.first())
            .map(point)
            .collect();
        markers.push(m);
        // A curved patch's iso-lines, as line segments (one marker per patch).
        let lines = preshape_core::surface::iso_lines(p, 3);
        if !lines.is_empty() {
            let mut m = marker(
                header,
                "patch_iso_lines",
                p.id as i32,
                Marker::LINE_LIST,
                0.0005,
                c,
            );
            m.points = lines
                .iter()
                .flat_map(|l| l.windows(2).flat_map(|w| [point(&w[0]), point(&w[1])]))
                .collect();
            markers.push(m);
        }
    }
    markers.extend(object_markers(plan, header));
    if let Some(g) = plan.grasps.first() {
        markers.extend(hand_markers(g, hand, header));
    }
    MarkerArray { markers }
}

/// Each object's bounding box in its own colour (opaquer where it was planned) and its id
/// above it.
fn object_markers(plan: &Plan, header: &Header) -> Vec<Marker> {
    let mut out = Vec::new();
    for o in &plan.objects {
        let planned = plan.planned_objects.contains(&o.id);
        let alpha = if planned { 0.35 } else { 0.12 };
        let mut b = marker(
            header,
            "objects",
            o.id as i32,
            Marker::CUBE,
            0.0,
            object_color(o.id, alpha),
        );
        b.pose = pose(&o.bounding_box.pose);
        b.scale = vector(&o.bounding_box.size);
        out.push(b);
        let mut t = marker(
            header,
            "object_labels",
            o.id as i32,
            Marker::TEXT_VIEW_FACING,
            0.015,
            object_color(o.id, 1.0),
        );
        let top = o.bounding_box.pose * P3::new(0.0, 0.0, o.bounding_box.size.z / 2.0 + 0.015);
        t.pose = pose(&Isometry3::translation(top.x, top.y, top.z));
        t.text = format!("object {}", o.id);
        out.push(t);
    }
    out
}

/// The best grasp: the hand's links and joints at contact, its aperture plane and approach, and
/// each fingertip's path.
fn hand_markers(g: &PlannedGrasp, hand: &HandModel, header: &Header) -> Vec<Marker> {
    let contact = &g
        .grasp_posture
        .last()
        .expect("a closure trajectory")
        .posture;
    let blue = color(0.2, 0.4, 1.0, 1.0);
    let mut links = marker(header, "hand_links", 0, Marker::LINE_LIST, 0.003, blue);
    let dark = color(0.1, 0.1, 0.6, 1.0);
    let mut joints = marker(header, "hand_joints", 0, Marker::SPHERE_LIST, 0.008, dark);
    for d in Digit::ALL {
        let pts = hand
            .digit_points(d, contact.digit(d), g.abduction)
            .map(|p| g.wrist_pose * p);
        for w in pts.windows(2) {
            links.points.push(point(&w[0]));
            links.points.push(point(&w[1]));
        }
        joints.points.extend(pts.iter().map(point));
    }
    // The collision model, translucent: links as lines as thick as their capsules, the palm box.
    let shell = color(0.2, 0.4, 1.0, 0.25);
    let mut capsules = marker(
        header,
        "hand_collision",
        0,
        Marker::LINE_LIST,
        2.0 * hand.link_capsule_radius(),
        shell.clone(),
    );
    capsules.points = links.points.clone();
    let (lo, hi) = (hand.palm_box_min, hand.palm_box_max);
    let mut palm = marker(header, "hand_collision", 1, Marker::CUBE, 0.0, shell);
    let centre = V3::new(lo[0] + hi[0], lo[1] + hi[1], lo[2] + hi[2]) * 0.5;
    palm.pose = pose(&(g.wrist_pose * nalgebra::Translation3::from(centre)));
    palm.scale = Vector3 {
        x: hi[0] - lo[0],
        y: hi[1] - lo[1],
        z: hi[2] - lo[2],
    };
    let mut out = vec![links, joints, capsules, palm];
    out.extend(approach_markers(g, header));
    for (i, c) in g.contacts.iter().enumerate() {
        let red = color(0.9, 0.1, 0.1, 1.0);
        let mut m = marker(
            header,
            "fingertip_paths",
            i as i32,
            Marker::LINE_STRIP,
            0.001,
            red,
        );
        m.points = c.path.iter().map(point).collect();
        out.push(m);
    }
    out
}

/// The aperture plane (normal to z_palm, through the contacts) as a thin translucent square,
/// and the approach: an arrow along z_palm from where the checked approach starts to the
/// wrist.
fn approach_markers(g: &PlannedGrasp, header: &Header) -> [Marker; 2] {
    let z = g.approach();
    let centre = g.contact_centroid().coords;
    let mut plane = marker(
        header,
        "aperture_plane",
        0,
        Marker::CUBE,
        0.0,
        color(1.0, 0.9, 0.2, 0.3),
    );
    plane.pose = pose(&nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::from(centre),
        g.wrist_pose.rotation,
    ));
    plane.scale = Vector3 {
        x: 0.12,
        y: 0.12,
        z: 0.0005,
    };
    let back = g.approach_distance.max(0.05);
    let mut arrow = marker(
        header,
        "approach",
        0,
        Marker::ARROW,
        0.0,
        color(1.0, 0.5, 0.0, 1.0),
    );
    let end = g.wrist_pose.translation.vector;
    arrow.points = vec![
        point(&nalgebra::Point3::from(end - z * back)),
        point(&nalgebra::Point3::from(end)),
    ];
    // ARROW with points: shaft diameter, head diameter, head length.
    arrow.scale = Vector3 {
        x: 0.004,
        y: 0.008,
        z: 0.012,
    };
    [plane, arrow]
}

/// A marker to add, of one width and colour, at the identity pose.
fn marker(header: &Header, ns: &str, id: i32, ty: i32, width: f64, c: ColorRGBA) -> Marker {
    Marker {
        header: header.clone(),
        ns: ns.into(),
        id,
        r#type: ty,
        action: Marker::ADD,
        pose: Pose::default(),
        scale: Vector3 {
            x: width,
            y: width,
            z: width,
        },
        color: c,
        ..Default::default()
    }
}

/// A grasp's preshape as sensor_msgs/JointState (positions only, [`JOINT_NAMES`] order), for
/// `robot_state_publisher` with `preshape urdf`'s hand.
pub fn preshape_joint_state(
    g: &PlannedGrasp,
    header: &Header,
) -> crate::wire::msgs::sensor_msgs::msg::JointState {
    crate::wire::msgs::sensor_msgs::msg::JointState {
        header: header.clone(),
        name: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
        position: g.pre_grasp_posture.joint_values().to_vec(),
        velocity: Vec::new(),
        effort: Vec::new(),
    }
}

/// A grasp's wrist pose as the transform from `header.frame_id` (the planning frame) to
/// `child` (the palm frame, the URDF's root).
pub fn wrist_transform(
    g: &PlannedGrasp,
    header: &Header,
    child: &str,
) -> crate::wire::msgs::tf2_msgs::msg::TFMessage {
    use crate::wire::msgs::geometry_msgs::msg::{Transform, TransformStamped};
    let p = pose(&g.wrist_pose);
    crate::wire::msgs::tf2_msgs::msg::TFMessage {
        transforms: vec![TransformStamped {
            header: header.clone(),
            child_frame_id: child.to_string(),
            transform: Transform {
                translation: Vector3 {
                    x: p.position.x,
                    y: p.position.y,
                    z: p.position.z,
                },
                rotation: p.orientation,
            },
        }],
    }
}
