//! Accessibility-aware abduction (issue 16): where the abduction the finger features' normals
//! ask for leaves a finger off its small patch or out of reach, the planner tries others, nearest
//! first. Checked on the six-plane polyhedron independently of the planner: contacts on their true
//! faces and inside the edge margin of the true polygons (measured here), the fingertips touching
//! by forward kinematics written from DESIGN.md §2 (`common::digit_points`), μ from the true
//! normals by an LP; on range data also no collision with the true mesh (`validity`).

use crate::common::{digit_points, lp_min_friction, planar};
use crate::validity::{plan_on, violations};
use nalgebra::Isometry3;
use preshape_core::geometry::{P3, V3};
use preshape_core::planning::planner::{plan, PlannedGrasp};
use preshape_core::{HandModel, PlannerParams};
use preshape_sim::{table_patch, Face, Scene, Solid};
use std::collections::BTreeSet;

/// Signed distance from `p`, projected into the face's plane, to the face polygon's nearest edge
/// (positive inside), and from `p` to the plane.
fn inside_by(face: &Face, p: &P3) -> (f64, f64) {
    let n = face.normal;
    let c = face.polygon.iter().fold(V3::zeros(), |s, q| s + q.coords) / face.polygon.len() as f64;
    let off = (p.coords - c).dot(&n);
    let q = p - n * off;
    let k = face.polygon.len();
    let inside = (0..k)
        .map(|i| {
            let (a, b) = (face.polygon[i], face.polygon[(i + 1) % k]);
            let mut inward = n.cross(&(b - a)).normalize();
            if inward.dot(&(c - a.coords)) < 0.0 {
                inward = -inward;
            }
            (q - a).dot(&inward)
        })
        .fold(f64::INFINITY, f64::min);
    (inside, off.abs())
}

/// What is wrong with a grasp on the exact faces, by the checks above.
fn problems(g: &PlannedGrasp, faces: &[Face], margin: f64, hand: &HandModel) -> Vec<String> {
    let mut out = Vec::new();
    let last = &g.grasp_posture.last().unwrap().posture;
    let mut contacts = Vec::new();
    for (d, c) in g.contacts.iter().enumerate() {
        let face = faces
            .iter()
            .filter(|f| f.normal.dot(&c.normal) > 0.999)
            .min_by(|a, b| {
                inside_by(a, &c.point)
                    .1
                    .total_cmp(&inside_by(b, &c.point).1)
            })
            .unwrap();
        let (inside, off) = inside_by(face, &c.point);
        if off > 0.5e-3 {
            out.push(format!(
                "{}: {:?} contact {off} m off its face",
                g.id, c.digit
            ));
        }
        if inside < margin - 1e-6 {
            out.push(format!(
                "{}: {:?} contact {inside} m inside its face (margin {margin})",
                g.id, c.digit
            ));
        }
        // The contact posture by DESIGN.md §2: the distal capsule touches the face.
        let j = last.digit(c.digit);
        let pts = digit_points(d, [j.theta, j.phi, j.psi], g.abduction);
        let dist = |p: &P3| (g.wrist_pose * p - face.polygon[0]).dot(&face.normal);
        let gap = dist(&pts[2]).min(dist(&pts[3])) - hand.fingertip_radius;
        if gap.abs() > 0.5e-3 {
            out.push(format!(
                "{}: {:?} capsule {gap} m from touching",
                g.id, c.digit
            ));
        }
        contacts.push(planar(&c.point, &face.normal));
    }
    match lp_min_friction(&contacts, 2.0) {
        Some(mu) if mu <= 1.0 && (mu - g.min_friction_coefficient).abs() < 0.02 => {}
        other => out.push(format!(
            "{}: μ {} reported, {other:?} by the LP",
            g.id, g.min_friction_coefficient
        )),
    }
    out
}

fn sets(grasps: &[PlannedGrasp], fingers: usize) -> BTreeSet<(u32, Vec<u32>)> {
    grasps
        .iter()
        .filter(|g| g.set.fingers.len() == fingers)
        .map(|g| (g.set.thumb, g.set.fingers.clone()))
        .collect()
}

#[test]
fn polyhedron_two_feature_sets_beyond_the_papers_one_each_grasp_valid() {
    let solid = Solid::six_plane_polyhedron();
    let mut patches = solid.patches(1).unwrap();
    patches.push(table_patch(100, 0.3));
    let hand = HandModel::default();
    let accessible = crate::common::top_down().planner;
    assert!(accessible.accessible_abduction, "the default");
    let paper = PlannerParams {
        accessible_abduction: false,
        ..crate::common::top_down().planner
    };
    let with = plan(&patches, &hand, &accessible).unwrap();
    let without = plan(&patches, &hand, &paper).unwrap();
    let (two, two_paper) = (sets(&with.grasps, 1), sets(&without.grasps, 1));
    println!(
        "two-feature sets graspable: {two:?} (paper's abduction: {two_paper:?}); three-feature: {} ({})",
        sets(&with.grasps, 2).len(),
        sets(&without.grasps, 2).len()
    );
    // The paper grasps one of the eight; the normals' abduction (0 for one face) grasps none
    // with the edge margin.
    assert!(two.len() > 1, "{two:?}");
    assert!(two_paper.len() <= 1 && two_paper.is_subset(&two));
    assert!(sets(&without.grasps, 2).is_subset(&sets(&with.grasps, 2)));
    let margin = accessible.contact_margin();
    let mut bad = Vec::new();
    for g in &with.grasps {
        bad.extend(problems(g, &solid.faces, margin, &hand));
    }
    assert!(bad.is_empty(), "{bad:#?}");
    // The new two-feature grasps abduct: both fingers on one face, spread to stay on it.
    for g in with.grasps.iter().filter(|g| g.set.fingers.len() == 1) {
        assert!(g.abduction > 0.05, "{}: α {}", g.id, g.abduction);
    }
    // A set no abduction places says so, with the normals' own reason first.
    let failed = with
        .attempts
        .iter()
        .find(|a| {
            a.set.thumb == 5 && a.set.fingers == [2] && a.strategy == preshape_core::Strategy::P1
        })
        .unwrap();
    match &failed.result {
        Err(preshape_core::planning::failure::Failure::AtNoAbduction { normal, tried }) => {
            assert!(*tried >= 5, "{tried}");
            assert!(matches!(
                **normal,
                preshape_core::planning::failure::Failure::NoFeasibleFit { .. }
            ));
            let text = failed.result.as_ref().unwrap_err().to_string();
            assert!(
                text.contains("no other abduction places it either"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
    // The same checker finds the paper's own edge-hugging grasps (no margin): it is not vacuous.
    let edge = PlannerParams {
        edge_margin: 0.0,
        boundary_overshoot: 0.0,
        accessible_abduction: false,
        ..crate::common::top_down().planner
    };
    let hugging = plan(&patches, &hand, &edge).unwrap();
    let flagged: usize = hugging
        .grasps
        .iter()
        .filter(|g| !problems(g, &solid.faces, margin, &hand).is_empty())
        .count();
    assert!(flagged > 0);
}

#[test]
fn on_range_data_accessible_abduction_grasps_more_and_nothing_collides() {
    let scene = Scene::from_solid(&Solid::six_plane_polyhedron(), &Isometry3::identity());
    let cfg = crate::common::top_down();
    let mut paper = crate::common::top_down();
    paper.planner.accessible_abduction = false;
    let with = plan_on(&scene, &cfg, true);
    let without = plan_on(&scene, &paper, true);
    println!(
        "range data: {} grasps ({} two-feature sets), paper's abduction {} ({})",
        with.grasps.len(),
        sets(&with.grasps, 1).len(),
        without.grasps.len(),
        sets(&without.grasps, 1).len()
    );
    assert!(sets(&with.grasps, 1).len() > sets(&without.grasps, 1).len());
    let mut bad = Vec::new();
    for g in &with.grasps {
        bad.extend(violations(
            g,
            &with.tris,
            &with.surface,
            cfg.planner.edge_margin,
        ));
    }
    assert!(bad.is_empty(), "{bad:#?}");
}
