//! The planner on exactly known geometry: expected values are worked out by hand from the shapes
//! and the hand's dimensions (DESIGN.md §2), not read back from the code.

use preshape_core::geometry::{Plane, P3, V3};
use preshape_core::planning::candidates::{candidate_sets, opposes};
use preshape_core::planning::failure::Failure;
use preshape_core::planning::planner::{plan, Plan, PlannedGrasp};
use preshape_core::planning::verification::ContactKind;
use preshape_core::surface::SurfacePatch;
use preshape_core::Error;
use preshape_core::{Digit, HandModel, PlannerParams, Strategy};
use preshape_sim::{table_patch, Solid};

const MM: f64 = 1e-3;

fn scene(solid: &Solid) -> Vec<SurfacePatch> {
    let mut p = solid.patches(1).unwrap();
    p.push(table_patch(100, 0.3));
    p
}

fn plan_default(patches: &[SurfacePatch]) -> Plan {
    plan(
        patches,
        &HandModel::default(),
        &crate::common::top_down().planner,
    )
    .unwrap()
}

fn grasp<'a>(plan: &'a Plan, s: Strategy, thumb: u32, fingers: &[u32]) -> &'a PlannedGrasp {
    plan.grasps
        .iter()
        .find(|g| g.strategy == s && g.set.thumb == thumb && g.set.fingers == fingers)
        .unwrap_or_else(|| {
            let why: Vec<String> = plan
                .attempts
                .iter()
                .filter(|a| a.set.thumb == thumb && a.set.fingers == fingers)
                .map(|a| format!("{}: {:?}", a.strategy, a.result))
                .collect();
            panic!("no {s} grasp for thumb {thumb} fingers {fingers:?}: {why:?}")
        })
}

fn plane_of(p: &SurfacePatch) -> Plane {
    p.plane().unwrap()
}

/// Checks every contact against the hand model independently of the planner's own contact
/// search: forward kinematics of the published contact posture through the published wrist pose
/// must put the distal capsule (radius r) touching the target plane.
fn assert_contacts_touch(g: &PlannedGrasp, patches: &[SurfacePatch], hand: &HandModel) {
    let last = &g.grasp_posture.last().unwrap().posture;
    for c in &g.contacts {
        let patch = patches.iter().find(|p| p.id == c.patch).unwrap();
        let plane = plane_of(patch);
        assert!(
            plane.signed_distance(&c.point).abs() < 0.5 * MM,
            "{} contact off its face",
            c.digit
        );
        let pts = hand.digit_points(c.digit, last.digit(c.digit), g.abduction);
        let joint = g.wrist_pose * pts[2];
        let tip = g.wrist_pose * pts[3];
        let gap = plane
            .signed_distance(&joint)
            .min(plane.signed_distance(&tip))
            - hand.fingertip_radius;
        assert!(
            gap.abs() < 0.5 * MM,
            "{}: capsule is {gap} m from touching",
            c.digit
        );
        // The published path ends at the fingertip centre of the contact posture.
        assert!((c.path.last().unwrap() - tip).norm() < 1e-9);
    }
}

#[test]
fn cuboid_both_strategies_grasp_opposite_faces() {
    // 60 × 40 × 80 mm: patches 1 top, 2 (−y face), 3 (+x), 4 (+y), 5 (−x).
    let solid = Solid::cuboid(0.060, 0.040, 0.080);
    let patches = scene(&solid);
    let hand = HandModel::default();
    let plan = plan_default(&patches);
    let res = PlannerParams::default().sampling_resolution;
    for s in Strategy::ALL {
        for (thumb, finger, across) in [(5, 3, 0.060), (3, 5, 0.060), (2, 4, 0.040), (4, 2, 0.040)]
        {
            let g = grasp(&plan, s, thumb, &[finger]);
            // Aperture = distance across + 2 (8 mm fingertip + 5 mm leeway).
            assert!(
                (g.aperture - (across + 0.026)).abs() < 1e-12,
                "{}",
                g.aperture
            );
            assert!(g.abduction.abs() < 1e-12);
            assert_contacts_touch(g, &patches, &hand);
            // The thumb's closing path, seen from above, runs along its face's inward normal.
            let tp = &g.contacts[0].path;
            let d = tp.last().unwrap() - tp[0];
            let n = patches[thumb as usize - 1].normal.into_inner();
            let horizontal = V3::new(d.x, d.y, 0.0).normalize();
            assert!(
                (horizontal + n).norm() < 1e-6,
                "thumb path {horizontal:?} vs normal {n:?}"
            );
            // Centred contacts: no friction needed.
            assert!(
                g.min_friction_coefficient < 1e-6,
                "μ = {}",
                g.min_friction_coefficient
            );
            // Equal travel (the shape is symmetric about the palm's x-z plane and the digits are
            // identical), and it equals the leeway: the preshape stops 5 mm short of each face.
            let t: Vec<f64> = g.contacts.iter().map(|c| c.travel).collect();
            for v in &t {
                assert!((v - t[0]).abs() <= res, "travels {t:?}");
                assert!((v - 0.005).abs() < 0.5 * MM, "travels {t:?}");
            }
            // Contacts centred on the thumb face and at the finger bases' ±12 mm on the other.
            let c = &g.contacts;
            let lateral = |p: &P3| if across == 0.060 { p.y } else { p.x };
            assert!(
                lateral(&c[0].point).abs() < res,
                "thumb off centre: {:?}",
                c[0].point
            );
            assert!((lateral(&c[1].point).abs() - 0.012).abs() < res);
            assert!((lateral(&c[2].point).abs() - 0.012).abs() < res);
            assert!(
                (c[0].point.z - 0.040).abs() < 2.0 * MM,
                "thumb height {:?}",
                c[0].point
            );
            // Paper Fig. 2: P1 makes fingertip contacts, P2 lateral ones on the distal pad.
            let want = if s == Strategy::P1 {
                ContactKind::Tip
            } else {
                ContactKind::Lateral
            };
            assert!(
                c.iter().all(|k| k.kind == want),
                "{s}: {:?}",
                c.iter().map(|k| k.kind).collect::<Vec<_>>()
            );
            // The closure trajectory starts at the preshape and ends at the contact posture.
            assert_eq!(g.grasp_posture[0].posture, g.pre_grasp_posture);
            for (d, k) in Digit::ALL.iter().zip(c) {
                let q = g.grasp_posture.last().unwrap().posture.digit(*d);
                let var = if s == Strategy::P1 { q.theta } else { q.phi };
                assert!((var - k.closure_contact).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn triangular_prism_fingers_abduct_to_meet_their_faces_normally() {
    // Equilateral, 60 mm sides: patches 1 top, 2 and 3 the faces meeting at the +x edge, 4 the −x
    // face. Face normals are 120° apart, so with the thumb's closing direction along one face's
    // inward normal the other two faces' normals are at ±60° from the palm's x axis: α = 60°.
    let patches = scene(&Solid::triangular_prism(0.060, 0.050));
    let hand = HandModel::default();
    let plan = plan_default(&patches);
    for (thumb, fingers) in [(4, [2, 3]), (2, [3, 4]), (3, [2, 4])] {
        for s in Strategy::ALL {
            let g = grasp(&plan, s, thumb, &fingers);
            assert!(
                (g.abduction - 60f64.to_radians()).abs() < 1e-9,
                "α = {}",
                g.abduction.to_degrees()
            );
            assert_contacts_touch(g, &patches, &hand);
            for c in &g.contacts[1..] {
                let d = c.path.last().unwrap() - c.path[0];
                let h = V3::new(d.x, d.y, 0.0).normalize();
                assert!(
                    (h + c.normal).norm() < 1e-6,
                    "{} closes along {h:?}, face normal {:?}",
                    c.digit,
                    c.normal
                );
            }
            // Symmetric contacts about the thumb face's midline: the three normal lines of
            // action meet, so no friction is needed.
            assert!(
                g.min_friction_coefficient < 1e-6,
                "μ = {}",
                g.min_friction_coefficient
            );
        }
    }
}

#[test]
fn unreachable_and_unopposed_sets_fail_for_the_right_reason() {
    // A 200 mm cube: aperture 0.226 m, beyond P1's 0.1749 m (60 + 2·57.47 mm at θ0 = π/12) and
    // P2's 0.1829 m (60 + 2·61.46 mm at θ0 → 0).
    let plan = plan_default(&scene(&Solid::cuboid(0.2, 0.2, 0.1)));
    assert!(plan.grasps.is_empty());
    for a in &plan.attempts {
        // Too wide at the normals' abduction (0) and, abducting only shortening the reach, at
        // every other the search tries.
        let at_normals = match &a.result {
            Err(Failure::AtNoAbduction { normal, .. }) => Err(normal.as_ref().clone()),
            other => other.clone(),
        };
        match &at_normals {
            Err(Failure::Aperture(e)) => {
                let max = if a.strategy == Strategy::P1 {
                    0.174_935
                } else {
                    0.182_916
                };
                assert!((e.max - max).abs() < 1e-5, "{e}");
                assert!((e.aperture - 0.226).abs() < 1e-9);
            }
            other => panic!("{}: {other:?}", a.set),
        }
    }
    // Adjacent cuboid faces (normals 90° apart) do not oppose: no candidate set.
    let c = Solid::cuboid(0.06, 0.04, 0.08).patches(1).unwrap();
    let max = PlannerParams::default().max_opposition_angle;
    assert!(!opposes(&c[1], &c[2], max));
    assert!(opposes(&c[1], &c[3], max));
    assert!(candidate_sets(&[&c[1], &c[2]], max).is_empty());
    // The top face is not a feature, so the cuboid gives exactly the 4 opposed face pairs.
    let plan = plan_default(&scene(&Solid::cuboid(0.06, 0.04, 0.08)));
    assert_eq!((plan.counts.two_feature, plan.counts.three_feature), (4, 0));
}

#[test]
fn six_plane_polyhedron_sets_and_strategies() {
    // Patches: 1 top (not a feature), 2 (normal 30°, 24.0 mm wide), 3 (90°, a 13.1 mm strip: too
    // narrow for a 16 mm fingertip), 4 (155°, 25.5 mm), 5 (195°, 19.9 mm), 6 (305°, 37.5 mm).
    // Opposition (≤ 75° between a finger normal and the reversed thumb normal): 2–5 are 15° off
    // antipodal, 4–6 30°, 2–4 55°, 5–6 70°; 2–6 (95° off) and 4–5 (140°) do not oppose. So each
    // of the four features opposes two others: 8 two-feature sets and 4 three-feature sets (one
    // per thumb feature), the paper's counts.
    // The paper's verdicts assume exact positioning (edge_margin = boundary_overshoot = 0); the
    // default's are at the end.
    let solid = Solid::six_plane_polyhedron();
    let patches = scene(&solid);
    let paper = PlannerParams {
        edge_margin: 0.0,
        boundary_overshoot: 0.0,
        accessible_abduction: false,
        ..crate::common::top_down().planner
    };
    let plan = plan(&patches, &HandModel::default(), &paper).unwrap();
    println!(
        "candidate sets: {} two-feature, {} three-feature",
        plan.counts.two_feature, plan.counts.three_feature
    );
    for a in &plan.attempts {
        println!(
            "  {:<24} {}: {}",
            a.set.to_string(),
            a.strategy,
            match &a.result {
                Ok(id) => format!("ok {id}"),
                Err(e) => format!("fails: {e}"),
            }
        );
    }
    assert_eq!(plan.counts.two_feature, 8);
    assert_eq!(plan.counts.three_feature, 4);
    let attempt = |t: u32, f: &[u32], s: Strategy| {
        plan.attempts
            .iter()
            .find(|a| a.set.thumb == t && a.set.fingers == f && a.strategy == s)
            .unwrap()
            .result
            .clone()
    };
    // Two-feature sets put both fingers on one face at α = 0, their contacts 24 mm apart across
    // the palm axis, i.e. 24 / cos δ along a face δ off antipodal. Only 4 → 6 fits: face 6 is
    // 37.5 mm wide (24 / cos 30° = 27.7 mm needed). 6 → 4 (25.5 mm), 5 → 2 (24.0 mm, needs 24.8)
    // and 2 → 5 (19.9 mm) are too narrow; across the 55° and 70° pairs the two fingers' distances
    // differ by 24·tan 55° ≈ 34 mm or more, beyond any travel. So one two-feature set is
    // graspable, as in the paper, and only by P1: its aperture, 31.5 mm across + 26 mm =
    // 57.5 mm, is under P2's minimum of 60 mm (at θ0 → π/2).
    assert!(attempt(4, &[6], Strategy::P1).is_ok());
    assert!(
        matches!(attempt(4, &[6], Strategy::P2), Err(Failure::Aperture(ref e)) if e.aperture < 0.060 && (e.min - 0.060).abs() < 1e-5)
    );
    for (t, f) in [(6, 4), (5, 2), (2, 5), (2, 4), (4, 2), (5, 6), (6, 5)] {
        assert!(
            matches!(
                attempt(t, &[f], Strategy::P1),
                Err(Failure::NoFeasibleFit { .. })
            ),
            "{t}/{f}"
        );
        assert!(attempt(t, &[f], Strategy::P2).is_err(), "{t}/{f}");
    }
    // Three-feature sets: three of four graspable, as in the paper. The fingers abduct
    // symmetrically by half the angle between their two faces' normals: 40°/2 for faces 4 and 5
    // (155°, 195°), 85°/2 for faces 2 and 6 (30°, 305°).
    for (t, f, alpha) in [(2, [4, 5], 20.0), (4, [2, 6], 42.5), (5, [2, 6], 42.5)] {
        assert!(attempt(t, &f, Strategy::P1).is_ok(), "{t}/{f:?}");
        let g = grasp(&plan, Strategy::P1, t, &f);
        assert!(
            (g.abduction - f64::to_radians(alpha)).abs() < 1e-9,
            "{t}/{f:?}"
        );
    }
    // Thumb on face 6 pushes against fingers on faces 4 and 5, both 30° and 70° off its reverse
    // on the same side: equilibrium needs μ > 1 (the limit).
    assert!(matches!(
        attempt(6, &[4, 5], Strategy::P1),
        Err(Failure::InsufficientFriction { needed, .. }) if needed > 1.2
    ));
    let graspable = |k: usize| {
        let mut sets: Vec<String> = plan
            .attempts
            .iter()
            .filter(|a| a.set.fingers.len() == k && a.result.is_ok())
            .map(|a| a.set.to_string())
            .collect();
        sets.dedup();
        sets.len()
    };
    assert_eq!((graspable(1), graspable(2)), (1, 3));
    // Ranked best first.
    assert!(plan.grasps.windows(2).all(|w| w[0].quality >= w[1].quality));

    // Figure 4(d): P1-t4-f6's preshape closed along P2's trajectories (middle and distal joints)
    // from the same wrist pose. Finger 1 must travel 19 mm to face 6; P2's closure from φ = π/4
    // ends at β3 = π after moving the fingertip inward by about l2(cos β2 − cos β2') +
    // l3(cos β3 − cos π) ≈ 15 mm, so it never reaches.
    let g = grasp(&plan, Strategy::P1, 4, &[6]);
    assert!(g.contacts[1].travel > 0.018);
    let r = preshape_core::planning::planner::reclose(
        g,
        Strategy::P2,
        &patches,
        preshape_core::Checked::new(&HandModel::default(), &paper).unwrap(),
    );
    assert!(
        matches!(
            r,
            Err(Failure::Miss {
                digit: Digit::Finger1,
                patch: 6,
                kind: preshape_core::planning::failure::MissKind::NeverReaches,
                ..
            })
        ),
        "{r:?}"
    );
    // Its own trajectories from its own preshape reach, of course.
    let own = preshape_core::planning::planner::reclose(
        g,
        Strategy::P1,
        &patches,
        preshape_core::Checked::new(&HandModel::default(), &paper).unwrap(),
    );
    assert!(own.is_ok());

    // The default keeps every contact 3 mm inside its segmented boundary (edge_margin plus
    // boundary_overshoot; here the boundary is the exact face's). Each grasp above that the default
    // loses has a contact nearer than that to its face's true edge, measured here on the exact
    // polygon (the planner searched every thumb position, so no farther one fits).
    let margin = PlannerParams::default().contact_margin();
    // (With the paper's abduction: the gains of accessible abduction are tests/abduction.rs's.)
    let margins_only = PlannerParams {
        accessible_abduction: false,
        ..crate::common::top_down().planner
    };
    let valid = preshape_core::plan(&patches, &HandModel::default(), &margins_only).unwrap();
    assert_eq!((valid.graspable_sets(1), valid.graspable_sets(2)), (0, 1));
    let faces = solid.faces.clone();
    for g in &plan.grasps {
        if valid.grasps.iter().any(|v| v.id == g.id) {
            continue;
        }
        let nearest_edge = g
            .contacts
            .iter()
            .map(|c| {
                // The face the contact is on: the one whose plane holds it.
                let f = faces
                    .iter()
                    .find(|f| (c.point - f.polygon[0]).dot(&f.normal).abs() < 1e-9)
                    .unwrap();
                let n = f.polygon.len();
                (0..n)
                    .map(|i| {
                        crate::common::segment_distance(
                            &c.point,
                            &f.polygon[i],
                            &f.polygon[(i + 1) % n],
                        )
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(nearest_edge < margin, "{}: {nearest_edge}", g.id);
    }
}

#[test]
fn bad_input_gives_errors_not_panics() {
    let hand = HandModel::default();
    let params = PlannerParams::default();
    assert!(matches!(plan(&[], &hand, &params), Err(Error::NoPatches)));
    let mut patches = scene(&Solid::cuboid(0.06, 0.04, 0.08));
    let dup = patches[0].clone();
    patches.push(dup);
    assert!(matches!(
        plan(&patches, &hand, &params),
        Err(Error::DuplicateId(1))
    ));
    patches.pop();
    // A patch whose fields were corrupted after construction is reported, not used.
    let mut bad = patches[1].clone();
    bad.id = 50;
    bad.boundary[2].x = f64::NAN;
    let mut bad2 = patches[2].clone();
    bad2.id = 51;
    bad2.area = 0.0;
    patches.push(bad);
    patches.push(bad2);
    let plan = plan(&patches, &hand, &params).unwrap();
    let verdict = |id| {
        plan.features
            .iter()
            .find(|(i, _)| *i == id)
            .unwrap()
            .1
            .to_string()
    };
    assert!(verdict(50).contains("not finite"), "{}", verdict(50));
    assert!(verdict(51).contains("area"), "{}", verdict(51));
    assert_eq!(plan.counts.two_feature, 4);
    // Degenerate polygons are refused at construction.
    let flat = vec![
        P3::new(0., 0., 0.),
        P3::new(0.1, 0., 0.),
        P3::new(0.2, 0., 0.),
    ];
    assert!(SurfacePatch::planar(1, 0, flat, V3::x()).is_err());
    let bent = vec![
        P3::new(0., 0., 0.),
        P3::new(0.1, 0., 0.),
        P3::new(0.1, 0.1, 0.01),
        P3::new(0., 0.1, 0.),
    ];
    assert!(SurfacePatch::planar(1, 0, bent, V3::z())
        .unwrap_err()
        .to_string()
        .contains("not planar"));
    // An impossible hand is refused before planning.
    let tiny = HandModel {
        fingertip_radius: -0.01,
        ..hand
    };
    assert!(matches!(
        preshape_core::plan(&patches, &tiny, &params),
        Err(Error::Hand(_))
    ));
    let p = PlannerParams {
        sampling_resolution: 0.0,
        ..params
    };
    assert!(matches!(
        preshape_core::plan(&patches, &hand, &p),
        Err(Error::Param(_))
    ));
}
