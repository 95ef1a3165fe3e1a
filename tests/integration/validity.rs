//! Every published grasp physically valid, on objects the paper never had, checked by an
//! independent collision and contact check written here: capsule and box distances to the
//! object's true mesh (the simulator's ground truth, which the planner never sees), forward
//! kinematics from DESIGN.md §2 (`common::digit_points`), and the collision model's defaults
//! as the issue states them.

use crate::common::{digit_points, triangle_distance};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use preshape_core::geometry::{PlaneBasis, Polygon2, P2, P3, V3};
use preshape_core::hand::{DigitJoints, HandPosture};
use preshape_core::surface::Surface;
use preshape_core::{obstacles_of, plan_among, PlannedGrasp, PlannerConfig, SegmentationParams};
use preshape_core::{segment_views, ViewInput};
use preshape_sim::{default_views, scan_views, Scene, Solid, StriperConfig};

const FINGERTIP: f64 = 0.008;
const LINK: f64 = 0.008;
const PALM: ([f64; 3], [f64; 3]) = ([-0.038, -0.024, -0.025], [0.038, 0.024, 0.0]);
const APPROACH: f64 = 0.10;

fn at(x: f64, y: f64, yaw_deg: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians()),
    )
}

fn regular_prism(name: &str, sides: usize, radius: f64, height: f64, yaw_deg: f64) -> Solid {
    let base: Vec<P2> = (0..sides)
        .map(|k| {
            let a = yaw_deg.to_radians() + k as f64 * std::f64::consts::TAU / sides as f64;
            P2::new(radius * a.cos(), radius * a.sin())
        })
        .collect();
    Solid::vertical_prism(name, &base, height)
}

/// The objects: polyhedral prisms seen at a yaw, and unions of boxes that are not convex.
fn objects() -> Vec<Scene> {
    let b = Solid::cuboid;
    vec![
        Scene::from_solids(
            "hexagonal prism",
            &[(
                regular_prism("hex", 6, 0.032, 0.07, 10.0),
                at(0.0, 0.0, 0.0),
            )],
        ),
        Scene::from_solids(
            "pentagonal prism",
            &[(
                regular_prism("pent", 5, 0.034, 0.07, 20.0),
                at(0.0, 0.0, 0.0),
            )],
        ),
        Scene::from_solids(
            "L-shaped block",
            &[
                (b(0.080, 0.030, 0.040), at(0.0, -0.015, 0.0)),
                (b(0.030, 0.070, 0.040), at(0.025, 0.005, 0.0)),
            ],
        ),
        Scene::from_solids(
            "cross",
            &[
                (b(0.090, 0.026, 0.045), at(0.0, 0.0, 0.0)),
                (b(0.026, 0.090, 0.045), at(0.0, 0.0, 0.0)),
            ],
        ),
        Scene::from_solids(
            "box with a slot",
            &[
                (b(0.070, 0.070, 0.015), at(0.0, 0.0, 0.0)),
                (b(0.070, 0.025, 0.055), at(0.0, 0.0225, 0.0)),
                (b(0.070, 0.025, 0.055), at(0.0, -0.0225, 0.0)),
            ],
        ),
        Scene::from_solids(
            "open box",
            &[
                (b(0.080, 0.080, 0.006), at(0.0, 0.0, 0.0)),
                (b(0.080, 0.006, 0.050), at(0.0, 0.037, 0.0)),
                (b(0.080, 0.006, 0.050), at(0.0, -0.037, 0.0)),
                (b(0.006, 0.080, 0.050), at(0.037, 0.0, 0.0)),
                (b(0.006, 0.080, 0.050), at(-0.037, 0.0, 0.0)),
            ],
        ),
        Scene::from_solids(
            "two boxes close together",
            &[
                (b(0.040, 0.050, 0.070), at(-0.033, 0.0, 0.0)),
                (b(0.040, 0.050, 0.070), at(0.033, 0.0, 0.0)),
            ],
        ),
    ]
}

/// Triangles of the scene's true mesh, with each one's face normal.
pub(crate) fn triangles(scene: &Scene) -> Vec<([P3; 3], V3)> {
    scene
        .mesh
        .triangles
        .iter()
        .filter_map(|t| {
            let [a, b, c] = t.map(|i| scene.mesh.vertices[i as usize]);
            let n = (b - a).cross(&(c - a));
            (n.norm() > 1e-12).then(|| ([a, b, c], n.normalize()))
        })
        .collect()
}

/// Least distance from a capsule's axis a–b to the true mesh (the axis sampled every 0.25 mm).
fn capsule_mesh_distance(a: &P3, b: &P3, tris: &[([P3; 3], V3)]) -> f64 {
    let n = ((b - a).norm() / 0.00025).ceil().max(1.0) as usize;
    let (lo, hi) = (a.inf(b), a.sup(b));
    let mut best = f64::INFINITY;
    for ([p, q, r], _) in tris {
        // Triangles whose box is farther than the best distance so far cannot be nearer.
        let tlo = p.inf(q).inf(r);
        let thi = p.sup(q).sup(r);
        let gap = (0..3)
            .map(|i| (tlo[i] - hi[i]).max(lo[i] - thi[i]).max(0.0))
            .fold(0.0f64, |s, g| s + g * g)
            .sqrt();
        if gap >= best.min(0.02) {
            continue;
        }
        for k in 0..=n {
            let x = a + (b - a) * (k as f64 / n as f64);
            best = best.min(triangle_distance(&x, p, q, r));
        }
    }
    best
}

/// The true surface sampled about every millimetre (for the palm box).
pub(crate) fn surface_samples(tris: &[([P3; 3], V3)]) -> Vec<P3> {
    let mut out = Vec::new();
    for ([a, b, c], _) in tris {
        // The table only near the object.
        let n = (((b - a).norm().max((c - a).norm())) / 0.001).ceil() as usize;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let p = a + (b - a) * (i as f64 / n as f64) + (c - a) * (j as f64 / n as f64);
                if p.x.abs() < 0.2 && p.y.abs() < 0.2 {
                    out.push(p);
                }
            }
        }
    }
    out
}

fn joints(p: &HandPosture, digit: usize) -> (DigitJoints, f64) {
    let j = [p.thumb, p.finger_1, p.finger_2][digit];
    (j, p.abduction)
}

/// The hand's capsules (axis ends, radius) at a posture and wrist pose, by FK from DESIGN.md §2.
fn capsules(p: &HandPosture, wrist: &Isometry3<f64>) -> Vec<(usize, usize, P3, P3, f64)> {
    let mut out = Vec::new();
    for digit in 0..3 {
        let (j, alpha) = joints(p, digit);
        let pts = digit_points(digit, [j.theta, j.phi, j.psi], alpha).map(|q| wrist * q);
        for link in 0..3 {
            let r = if link == 2 { FINGERTIP } else { LINK };
            out.push((digit, link, pts[link], pts[link + 1], r));
        }
    }
    out
}

/// Every link that reaches more than 1 mm into the true mesh at a posture (the fingertips
/// excepted at contact).
fn penetrations(
    g: &PlannedGrasp,
    posture: &HandPosture,
    wrist: &Isometry3<f64>,
    at_contact: bool,
    at: &str,
    tris: &[([P3; 3], V3)],
) -> Vec<String> {
    capsules(posture, wrist)
        .into_iter()
        .filter(|&(_, l, ..)| !(at_contact && l == 2))
        .filter_map(|(d, l, a, b, r)| {
            let dist = capsule_mesh_distance(&a, &b, tris);
            (dist < r - 0.001).then(|| {
                format!(
                    "{}: {at}: digit {d} link {l} {:.1} mm into the mesh",
                    g.id,
                    (r - dist) * 1e3
                )
            })
        })
        .collect()
}

/// Why a grasp is not physically valid, by the checks here; empty when it is.
pub(crate) fn violations(
    g: &PlannedGrasp,
    tris: &[([P3; 3], V3)],
    surface: &[P3],
    margin: f64,
) -> Vec<String> {
    let mut out = collision_violations(g, tris, surface);
    out.extend(contact_violations(g, tris, margin));
    out
}

/// Where the hand runs into the true mesh: at the approach (links and palm box) and along the
/// published closure.
pub(crate) fn collision_violations(
    g: &PlannedGrasp,
    tris: &[([P3; 3], V3)],
    surface: &[P3],
) -> Vec<String> {
    let mut out = Vec::new();
    let z = g.wrist_pose.rotation * V3::z();
    // Approach: the preshape moving along +z_palm from 0.10 m back, every 2.5 mm.
    for k in 0..=40 {
        let back = APPROACH * (1.0 - k as f64 / 40.0);
        let w = Translation3::from(-z * back) * g.wrist_pose;
        let at = format!("approach {back:.3} m back");
        out.extend(penetrations(g, &g.pre_grasp_posture, &w, false, &at, tris));
        let inv = w.inverse();
        let inside = surface.iter().find(|p| {
            let q = inv * *p;
            (0..3).all(|i| q[i] > PALM.0[i] + 0.001 && q[i] < PALM.1[i] - 0.001)
        });
        if let Some(p) = inside {
            out.push(format!(
                "{}: approach {back:.3} m back: palm around {p:?}",
                g.id
            ));
        }
    }
    // Closure: every published trajectory point; the contacting fingertips at the end excepted.
    let last = g.grasp_posture.len() - 1;
    for (k, tp) in g.grasp_posture.iter().enumerate() {
        let at = format!("closure point {k}");
        out.extend(penetrations(
            g,
            &tp.posture,
            &g.wrist_pose,
            k == last,
            &at,
            tris,
        ));
    }
    out
}

/// Contacts on a true planar face, normal right, away from that face's true edges.
fn contact_violations(g: &PlannedGrasp, tris: &[([P3; 3], V3)], margin: f64) -> Vec<String> {
    let mut out = Vec::new();
    for c in &g.contacts {
        let (dist, n, on) = tris
            .iter()
            .map(|([a, b, cc], n)| (triangle_distance(&c.point, a, b, cc), *n, *a))
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .unwrap();
        if dist > 0.001 {
            out.push(format!(
                "{}: {:?} contact {:.1} mm off the true surface",
                g.id,
                c.digit,
                dist * 1e3
            ));
            continue;
        }
        let angle = c
            .normal
            .normalize()
            .dot(&n)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        if angle > 5.0 {
            out.push(format!(
                "{}: {:?} contact normal {angle:.1}° off the true face's",
                g.id, c.digit
            ));
        }
        // Every point of the disc of radius `margin` around the contact, in the true face's plane,
        // lies on a true face with the same normal: no edge nearer than the margin. The disc is
        // centred on the contact's foot on that plane (the contact itself may be up to the
        // 1 mm allowed above off it).
        let unit = n.normalize();
        let foot = c.point - unit * (c.point - on).dot(&unit);
        let basis = PlaneBasis::new(foot, &nalgebra::Unit::new_normalize(n));
        for ring in 1..=4 {
            let rr = margin * ring as f64 / 4.0;
            for s in 0..24 {
                let a = s as f64 * std::f64::consts::TAU / 24.0;
                let q = basis.to_3d(&P2::new(rr * a.cos(), rr * a.sin()));
                let on_face = tris.iter().any(|([a, b, cc], m)| {
                    m.dot(&n) > 0.999 && triangle_distance(&q, a, b, cc) < 2e-4
                });
                if !on_face {
                    out.push(format!(
                        "{}: {:?} contact within {:.1} mm of its face's edge",
                        g.id,
                        c.digit,
                        rr * 1e3
                    ));
                    break;
                }
            }
        }
    }
    out
}

pub(crate) struct Planned {
    name: String,
    pub(crate) grasps: Vec<PlannedGrasp>,
    pub(crate) tris: Vec<([P3; 3], V3)>,
    pub(crate) surface: Vec<P3>,
}

pub(crate) fn plan_on(scene: &Scene, cfg: &PlannerConfig, with_obstacles: bool) -> Planned {
    let striper = StriperConfig {
        noise: 0.0003,
        ..Default::default()
    };
    let scans = scan_views(scene, &default_views(), &striper);
    let views: Vec<ViewInput> = scans.iter().map(|s| s.view_input()).collect();
    let segs = segment_views(&views, &SegmentationParams::default()).unwrap();
    let obstacles = obstacles_of(&views, &segs);
    let patches: Vec<_> = segs.into_iter().flat_map(|s| s.patches).collect();
    let obs = with_obstacles.then_some(&obstacles);
    let plan = plan_among(&patches, obs, &cfg.hand, &cfg.planner).unwrap();
    let tris = triangles(scene);
    Planned {
        name: scene.name.clone(),
        surface: surface_samples(&tris),
        tris,
        grasps: plan.grasps,
    }
}

#[test]
fn every_published_grasp_is_valid_by_an_independent_check() {
    let cfg = PlannerConfig::default();
    let margin = cfg.planner.edge_margin;
    let (mut total, mut bad) = (0, Vec::new());
    let mut per_object = Vec::new();
    for scene in objects() {
        let p = plan_on(&scene, &cfg, true);
        total += p.grasps.len();
        per_object.push(format!("{}: {}", p.name, p.grasps.len()));
        for g in &p.grasps {
            // The full edge margin from the true edges: the planner keeps the boundary's
            // overshoot on top of it.
            bad.extend(violations(g, &p.tris, &p.surface, margin));
        }
    }
    println!("grasps: {}", per_object.join(", "));
    assert!(bad.is_empty(), "{} invalid of {total}: {bad:#?}", bad.len());
    // Not vacuous: most of these objects are graspable.
    assert!(total >= 20, "only {total} grasps: {per_object:?}");
}

#[test]
fn the_check_finds_what_the_planner_without_its_checks_publishes() {
    // The same objects planned as before the validity work (no collision checks, no edge
    // margin): the independent check must find invalid grasps, or it checks nothing.
    let mut cfg = PlannerConfig::default();
    let default_margin = cfg.planner.edge_margin;
    cfg.planner.edge_margin = 0.0;
    cfg.planner.boundary_overshoot = 0.0;
    let (mut found, mut total) = (0, 0);
    for scene in objects() {
        let p = plan_on(&scene, &cfg, false);
        total += p.grasps.len();
        found += p
            .grasps
            .iter()
            .filter(|g| !violations(g, &p.tris, &p.surface, default_margin).is_empty())
            .count();
    }
    println!("without the checks: {found} of {total} grasps invalid");
    assert!(found > 0);
}

/// How far segmented planar boundaries reach past the true face they lie on, in the face's
/// plane, where contacts can be (side faces, a fingertip radius above the table): what the
/// edge margin must cover. Measured on the prisms and boxes from both views at the striper's
/// noise, three seeds each.
#[test]
fn edge_margin_covers_how_far_segmented_boundaries_overshoot_true_edges() {
    let b = Solid::cuboid;
    let solids = [
        ("cuboid", b(0.060, 0.040, 0.080), 0.0),
        ("cuboid", b(0.080, 0.050, 0.050), 30.0),
        ("prism", Solid::triangular_prism(0.060, 0.050), 10.0),
        ("polyhedron", Solid::six_plane_polyhedron(), -20.0),
        ("hex", regular_prism("hex", 6, 0.032, 0.07, 10.0), 0.0),
        ("pent", regular_prism("pent", 5, 0.034, 0.07, 20.0), 0.0),
    ];
    let mut overshoots = Vec::new();
    for (_, solid, yaw) in &solids {
        let pose = at(0.0, 0.0, *yaw);
        let s = solid.transformed(&pose);
        let scene = Scene::from_solid(solid, &pose);
        for seed in 1..=3 {
            let striper = StriperConfig {
                noise: 0.0003,
                seed,
                ..Default::default()
            };
            let scans = scan_views(&scene, &default_views(), &striper);
            let views: Vec<ViewInput> = scans.iter().map(|s| s.view_input()).collect();
            let segs = segment_views(&views, &SegmentationParams::default()).unwrap();
            for patch in segs.iter().flat_map(|s| &s.patches) {
                let Surface::Plane(_) = patch.surface else {
                    continue;
                };
                if patch.support {
                    continue;
                }
                // The true face it lies on: normal within 5°, centroid on its plane.
                let Some(face) = s.faces.iter().find(|f| {
                    f.normal.dot(&patch.normal) > 5f64.to_radians().cos()
                        && (patch.centroid - f.polygon[0]).dot(&f.normal).abs() < 0.002
                }) else {
                    continue;
                };
                let basis =
                    PlaneBasis::new(face.polygon[0], &nalgebra::Unit::new_normalize(face.normal));
                let poly = Polygon2::new(face.polygon.iter().map(|p| basis.to_2d(p)).collect());
                // Only where a contact can be: faces steep enough to be features, and heights a
                // fingertip reaches without touching the table (its centre a radius above it).
                if face.normal.z.abs() > 0.5 {
                    continue;
                }
                for v in patch.boundary.iter().filter(|v| v.z >= FINGERTIP) {
                    let o = -poly.boundary_distance(&basis.to_2d(v));
                    if o > 0.0015 && std::env::var("SHOW_OVERSHOOT").is_ok() {
                        println!(
                            "{} seed {seed} patch {} vertex {v:?}: {:.2} mm",
                            s.name,
                            patch.id,
                            o * 1e3
                        );
                    }
                    overshoots.push(o);
                }
            }
        }
    }
    overshoots.sort_by(f64::total_cmp);
    let q = |f: f64| overshoots[((overshoots.len() - 1) as f64 * f) as usize];
    let (p99, max) = (q(0.99), *overshoots.last().unwrap());
    println!(
        "boundary vertices: {}, overshoot past the true edge: median {:.2} mm, p99 {:.2} mm, max {:.2} mm",
        overshoots.len(),
        q(0.5) * 1e3,
        p99 * 1e3,
        max * 1e3
    );
    // The default allowance covers every overshoot measured, and the margin left for the hand's
    // positioning error is at least 1.5 mm.
    let p = PlannerConfig::default().planner;
    assert!(max < p.boundary_overshoot, "{max}");
    assert!(p.edge_margin >= 0.0015, "edge_margin {} m", p.edge_margin);
}

/// The least height over the table of any link of a closing digit (capsules of the fingertip
/// radius along base, middle joint, distal joint, fingertip, by this file's kinematics) at any
/// sampled point of any grasp's closure.
fn least_link_height(grasps: &[PlannedGrasp]) -> f64 {
    let mut least = f64::INFINITY;
    for g in grasps {
        for t in &g.grasp_posture {
            let p = &t.posture;
            for (d, j) in [p.thumb, p.finger_1, p.finger_2].iter().enumerate() {
                let pts = digit_points(d, [j.theta, j.phi, j.psi], g.abduction);
                for q in &pts[1..] {
                    least = least.min((g.wrist_pose * q).z - FINGERTIP);
                }
            }
        }
    }
    least
}

#[test]
fn no_closing_link_comes_within_the_squeeze_travel_of_the_table() {
    // A 75 × 25 × 15 mm block lying on the table: a fingertip pressing on its 15 mm sides sits
    // low, and the distal links close a few millimetres above the table.
    let mut patches = Solid::cuboid(0.075, 0.025, 0.015).patches(1).unwrap();
    patches.push(preshape_sim::table_patch(100, 0.3));
    let hand = preshape_core::HandModel::default();
    let mut cfg = PlannerConfig::default();
    let mut least = Vec::new();
    for squeeze in [0.0, 0.002, 0.004] {
        cfg.planner.squeeze_travel = squeeze;
        let plan = preshape_core::plan(&patches, &hand, &cfg.planner).unwrap();
        let h = least_link_height(&plan.grasps);
        assert!(
            h >= squeeze - 1e-6,
            "squeeze {squeeze}: a link {:.2} mm above the table",
            h * 1e3
        );
        least.push((plan.grasps.len(), h));
    }
    // Without the band some link closes within 2 mm of the table; with it grasps remain.
    assert!(least[0].1 < 0.002, "{least:?}");
    assert!(least[1].0 > 0, "{least:?}");
}

/// The least gap (m) between the true surface above the table's band and the hand on the
/// published approaches (every link's capsule beyond its radius, and the palm box), and how
/// many grasps were checked, over the objects here planned with `cfg`.
fn least_approach_gap(cfg: &PlannerConfig) -> (f64, usize) {
    let (mut least, mut n) = (f64::INFINITY, 0);
    for scene in objects() {
        let p = plan_on(&scene, cfg, true);
        // The table's band is the support's business (its plane is checked, not its points).
        let above: Vec<P3> = p.surface.iter().filter(|q| q.z >= 0.003).copied().collect();
        for g in &p.grasps {
            n += 1;
            let z = g.wrist_pose.rotation * V3::z();
            for k in 0..=40 {
                let w =
                    Translation3::from(-z * (APPROACH * (1.0 - k as f64 / 40.0))) * g.wrist_pose;
                for (_, _, a, b, r) in capsules(&g.pre_grasp_posture, &w) {
                    let d = above
                        .iter()
                        .map(|q| point_segment_distance(q, &a, &b))
                        .fold(f64::INFINITY, f64::min);
                    least = least.min(d - r);
                }
                let inv = w.inverse();
                for q in &above {
                    least = least.min(outside_box_distance(&(inv * q)));
                }
            }
        }
    }
    (least, n)
}

fn point_segment_distance(p: &P3, a: &P3, b: &P3) -> f64 {
    let t = ((p - a).dot(&(b - a)) / (b - a).norm_squared().max(1e-18)).clamp(0.0, 1.0);
    (p - (a + (b - a) * t)).norm()
}

/// How far a point (palm frame) is outside the palm box: 0 inside.
fn outside_box_distance(q: &P3) -> f64 {
    (0..3)
        .map(|i| (PALM.0[i] - q[i]).max(q[i] - PALM.1[i]).max(0.0))
        .map(|d| d * d)
        .sum::<f64>()
        .sqrt()
}

/// On the approach the hand keeps `approach_clearance` from the objects: by this file's
/// kinematics against the true surface, every published grasp's links and palm stay that far
/// off, less 1 mm for the data's noise, at the default (1 mm) and at the edge margin (1.75 mm,
/// the positioning error the contacts allow for); without the clearance some approach passes
/// nearer than 1.75 mm.
#[test]
fn the_approach_keeps_its_clearance_from_the_objects() {
    let mut cfg = PlannerConfig::default();
    for c in [cfg.planner.approach_clearance, cfg.planner.edge_margin] {
        cfg.planner.approach_clearance = c;
        let (least, n) = least_approach_gap(&cfg);
        println!(
            "clearance {:.2} mm: least gap {:.2} mm over {n} grasps",
            c * 1e3,
            least * 1e3
        );
        assert!(n >= 20, "only {n} grasps");
        assert!(least >= c - 0.001, "{:.2} mm", least * 1e3);
    }
    cfg.planner.approach_clearance = 0.0;
    let (without, m) = least_approach_gap(&cfg);
    println!(
        "without the clearance: least gap {:.2} mm over {m} grasps",
        without * 1e3
    );
    assert!(without < cfg.planner.edge_margin, "{:.2} mm", without * 1e3);
}
