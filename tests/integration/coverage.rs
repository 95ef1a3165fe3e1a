//! Coverage: does the planner, with its defaults, grasp what a person could pick up with this
//! hand? Objects of every kind (boxes, narrow blocks, prisms, non-convex unions, spheres and
//! cylinders standing and lying, meshes of free-form objects, random unions of convex parts),
//! on the striper's views, on one and two depth cameras, in clutter and under a shelf.
//!
//! Whether an object is graspable is decided here from its size against the hand, before any
//! planning ([`graspable`]); every published grasp is checked against the scene's true mesh
//! ([`mesh_violations`]): contacts on the true surface within 1 mm and 5°, `edge_margin` from
//! its creases, μ by this file's LP from the true normals, and no link or the palm in the mesh
//! or the table over the approach and the closure (`validity::collision_violations`).

use crate::common::lp_min_friction;
use crate::validity::{collision_violations, surface_samples};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use preshape_core::geometry::{P2, P3, V2, V3};
use preshape_core::planning::quality::PlanarContact;
use preshape_core::{plan_views, Plan, PlannedGrasp};
use preshape_core::{PlannerConfig, SegmentationParams, ViewInput};
use preshape_sim::{
    capture, default_camera_views, default_views, load_obj, scan_views, CameraConfig, Mesh,
    RangeScan, Scene, Solid, StriperConfig, FIRST_OBJECT_LABEL,
};
use std::collections::HashMap;
use std::path::Path;

const MM: f64 = 1e-3;

/// The hand's size, from `config/planner.yaml`'s defaults (DESIGN.md §2), for deciding what it
/// can hold before planning.
mod hand {
    /// Fingertip sphere radius, m.
    pub const FINGERTIP: f64 = 0.008;
    /// The widest object a precision grasp spans: thumb and finger bases 60 mm apart, each
    /// digit 93 mm long; with the digits curled so that the fingertips meet the object at least
    /// 30 mm in front of the palm (the palm clear of its top), each tip centre reaches at most
    /// sqrt(93² − 30²) = 88 mm out from its base, so the tips' centres span 236 mm and their
    /// surfaces 220 mm. A person's precision grasp of a hand this size stops well short of
    /// that: we count objects up to 120 mm across as graspable.
    pub const MAX_WIDTH: f64 = 0.120;
    /// The lowest object whose sides a fingertip can touch: its centre a fingertip radius and
    /// the 1 mm clearance above the table, the contact `edge_margin` plus `boundary_overshoot`
    /// (3 mm) below the top edge.
    pub const MIN_HEIGHT: f64 = FINGERTIP + 0.001 + 0.003;
    /// Objects longer than this (m) are not picked up in one hand by a precision grasp.
    pub const MAX_LENGTH: f64 = 0.250;
}

/// Whether a person could grasp the object with this hand, from its size alone: some
/// horizontal width across it between 2 mm and `MAX_WIDTH`, tall enough for a fingertip at
/// its sides, no longer than `MAX_LENGTH`. `min_width` is the least horizontal caliper width
/// of the object, `height` its height, `length` its largest extent.
fn graspable(min_width: f64, height: f64, length: f64) -> bool {
    (0.002..=hand::MAX_WIDTH).contains(&min_width)
        && height >= hand::MIN_HEIGHT
        && length <= hand::MAX_LENGTH
}

/// The sensors a case is seen by.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Sensors {
    /// The laser striper's two default views (0.3 mm noise).
    Striper,
    /// The striper from two views low down (15° above the table), as under a shelf.
    LowStriper,
    /// One depth camera (the two-camera rig's first).
    OneCamera,
    /// The two-camera rig.
    TwoCameras,
}

/// One object in one scene, as a row of the table.
struct Case {
    name: String,
    scene: Scene,
    /// The scene's objects (by `Scene::object_of`) that are this case's object.
    object: u32,
    graspable: bool,
    sensors: Sensors,
}

fn yawed(deg: f64) -> Isometry3<f64> {
    at(0.0, 0.0, deg)
}

fn at(x: f64, y: f64, yaw_deg: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians()),
    )
}

/// The object's least horizontal caliper width, its height and its largest extent, from its
/// true mesh (every triangle not on the table).
fn size_of(scene: &Scene, object: u32) -> (f64, f64, f64) {
    let pts: Vec<P3> = scene
        .mesh
        .triangles
        .iter()
        .zip(&scene.mesh.labels)
        .filter(|(_, &l)| scene.object_of.get(l as usize) == Some(&object))
        .flat_map(|(t, _)| t.map(|i| scene.mesh.vertices[i as usize]))
        .collect();
    let extent = |d: V2| {
        let s = pts.iter().map(|p| p.x * d.x + p.y * d.y);
        s.clone().fold(f64::MIN, f64::max) - s.fold(f64::MAX, f64::min)
    };
    let dirs = (0..180).map(|k| {
        let a = (k as f64).to_radians();
        V2::new(a.cos(), a.sin())
    });
    let widths: Vec<f64> = dirs.map(extent).collect();
    let min_w = widths.iter().cloned().fold(f64::MAX, f64::min);
    let max_w = widths.iter().cloned().fold(f64::MIN, f64::max);
    let height = pts.iter().map(|p| p.z).fold(f64::MIN, f64::max);
    (min_w, height, max_w.max(height))
}

fn case(name: &str, scene: Scene, sensors: Sensors) -> Case {
    case_of(name, scene, 1, sensors)
}

fn case_of(name: &str, scene: Scene, object: u32, sensors: Sensors) -> Case {
    let (w, h, l) = size_of(&scene, object);
    Case {
        name: name.into(),
        graspable: graspable(w, h, l),
        scene,
        object,
        sensors,
    }
}

fn mesh_file(name: &str, scale: f64, rotation: UnitQuaternion<f64>, yaw_deg: f64) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/data/meshes/{name}.obj"));
    let mut raw = load_obj(&path).expect("a shipped mesh");
    for v in &mut raw.vertices {
        *v = P3::from(v.coords * scale);
    }
    Scene::from_mesh(name, &raw, &rotation, yaw_deg.to_radians())
}

fn about_x(deg: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), deg.to_radians())
}

/// A scene's object triangles (no table), moved by `offset`: to build unions of convex parts.
fn object_part(scene: &Scene, offset: V3) -> Mesh {
    let mut m = Mesh::default();
    let skip = 4; // the table's vertices come first
    m.vertices = scene.mesh.vertices[skip..]
        .iter()
        .map(|v| v + offset)
        .collect();
    for (t, &l) in scene.mesh.triangles.iter().zip(&scene.mesh.labels) {
        if l >= FIRST_OBJECT_LABEL {
            m.triangles.push(t.map(|i| i - skip as u32));
            m.labels.push(l);
        }
    }
    m
}

/// The union of parts (overlapping meshes: the sensors see only the outer surface) as one
/// object.
fn union(name: &str, parts: &[Mesh], yaw_deg: f64) -> Scene {
    let mut m = Mesh::default();
    for p in parts {
        let base = m.vertices.len() as u32;
        m.vertices.extend(&p.vertices);
        m.triangles
            .extend(p.triangles.iter().map(|t| t.map(|i| i + base)));
        m.labels.extend(&p.labels);
    }
    Scene::from_mesh(name, &m, &UnitQuaternion::identity(), yaw_deg.to_radians())
}

/// A ring lying on the table: major radius `big`, tube radius `small`.
fn torus(big: f64, small: f64) -> Scene {
    let (n, k) = (96, 32);
    let mut m = Mesh::default();
    let point = |i: usize, j: usize| {
        let u = std::f64::consts::TAU * (i % n) as f64 / n as f64;
        let v = std::f64::consts::TAU * (j % k) as f64 / k as f64;
        let r = big + small * v.cos();
        P3::new(r * u.cos(), r * u.sin(), small + small * v.sin())
    };
    for i in 0..n {
        for j in 0..k {
            m.push_polygon(
                &[
                    point(i, j),
                    point(i + 1, j),
                    point(i + 1, j + 1),
                    point(i, j + 1),
                ],
                FIRST_OBJECT_LABEL,
            );
        }
    }
    Scene::from_mesh("torus", &m, &UnitQuaternion::identity(), 0.0)
}

fn prism(sides: usize, radius: f64, height: f64, yaw_deg: f64) -> Solid {
    let base: Vec<P2> = (0..sides)
        .map(|k| {
            let a = yaw_deg.to_radians() + k as f64 * std::f64::consts::TAU / sides as f64;
            P2::new(radius * a.cos(), radius * a.sin())
        })
        .collect();
    Solid::vertical_prism("prism", &base, height)
}

fn solids(name: &str, parts: &[(Solid, Isometry3<f64>)]) -> Scene {
    Scene::from_solids(name, parts)
}

fn cuboid(x: f64, y: f64, z: f64, yaw_deg: f64) -> Scene {
    Scene::from_solid(&Solid::cuboid(x, y, z), &yawed(yaw_deg))
}

/// A shelf board 30 mm above `height` over the scene's object.
fn under_shelf(scene: Scene, height: f64) -> Scene {
    let board = Scene::from_solid(
        &Solid::cuboid(0.140, 0.140, 0.006),
        &Isometry3::translation(0.0, 0.0, height + 0.030),
    );
    let name = format!("{} under a shelf", scene.name);
    Scene::clutter(
        &name,
        &[
            (scene, Isometry3::identity()),
            (board, Isometry3::identity()),
        ],
    )
}

/// Boxes, blocks and prisms: planar faces.
fn polyhedra() -> Vec<Case> {
    use Sensors::*;
    let b = Solid::cuboid;
    vec![
        case("cube 50 mm", cuboid(0.05, 0.05, 0.05, 15.0), Striper),
        case("box 60×40×80", cuboid(0.06, 0.04, 0.08, 0.0), Striper),
        case("tall box 70×60×200", cuboid(0.07, 0.06, 0.2, 10.0), Striper),
        case("flat box 100×70×30", cuboid(0.1, 0.07, 0.03, 20.0), Striper),
        case(
            "block on end 15×25×75",
            cuboid(0.015, 0.025, 0.075, 30.0),
            Striper,
        ),
        case(
            "block lying 75×25×15",
            cuboid(0.075, 0.025, 0.015, -20.0),
            Striper,
        ),
        case(
            "domino on end 25×6×50",
            cuboid(0.025, 0.006, 0.05, 40.0),
            Striper,
        ),
        case("big box 160×160×100", cuboid(0.16, 0.16, 0.1, 0.0), Striper),
        case("plate 120×100×6", cuboid(0.12, 0.1, 0.006, 0.0), Striper),
        case(
            "hexagonal prism",
            solids("hex", &[(prism(6, 0.032, 0.07, 10.0), yawed(0.0))]),
            Striper,
        ),
        case(
            "pentagonal prism",
            solids("pent", &[(prism(5, 0.034, 0.07, 20.0), yawed(0.0))]),
            Striper,
        ),
        case(
            "octagonal prism",
            solids("oct", &[(prism(8, 0.036, 0.09, 5.0), yawed(0.0))]),
            Striper,
        ),
        case(
            "triangular prism",
            Scene::from_solid(&Solid::triangular_prism(0.06, 0.05), &yawed(10.0)),
            Striper,
        ),
        case(
            "six-plane polyhedron",
            Scene::from_solid(&Solid::six_plane_polyhedron(), &yawed(-20.0)),
            Striper,
        ),
        case(
            "L-shaped block",
            solids(
                "L",
                &[
                    (b(0.08, 0.03, 0.04), at(0.0, -0.015, 0.0)),
                    (b(0.03, 0.07, 0.04), at(0.025, 0.005, 0.0)),
                ],
            ),
            Striper,
        ),
        case(
            "cross",
            solids(
                "cross",
                &[
                    (b(0.09, 0.026, 0.045), at(0.0, 0.0, 0.0)),
                    (b(0.026, 0.09, 0.045), at(0.0, 0.0, 0.0)),
                ],
            ),
            Striper,
        ),
        case(
            "T-shaped block",
            solids(
                "T",
                &[
                    (b(0.09, 0.025, 0.05), at(0.0, 0.03, 0.0)),
                    (b(0.025, 0.06, 0.05), at(0.0, -0.0125, 0.0)),
                ],
            ),
            Striper,
        ),
        case(
            "box with a slot",
            solids(
                "slot",
                &[
                    (b(0.07, 0.07, 0.015), at(0.0, 0.0, 0.0)),
                    (b(0.07, 0.025, 0.055), at(0.0, 0.0225, 0.0)),
                    (b(0.07, 0.025, 0.055), at(0.0, -0.0225, 0.0)),
                ],
            ),
            Striper,
        ),
        case(
            "toy block (mesh)",
            mesh_file("toy_cube", 1.0, UnitQuaternion::identity(), 10.0),
            Striper,
        ),
        case(
            "toy frustum (mesh)",
            mesh_file("toy_prism", 1.0, UnitQuaternion::identity(), 0.0),
            Striper,
        ),
    ]
}

/// Spheres, cylinders standing and lying, solids of revolution.
fn round() -> Vec<Case> {
    use Sensors::*;
    let z = V3::zeros();
    let bottle = Scene::revolution(
        "bottle",
        &[
            (0.0, 0.0),
            (0.035, 0.0),
            (0.035, 0.15),
            (0.012, 0.175),
            (0.012, 0.2),
            (0.0, 0.2),
        ],
        96,
        z,
    );
    vec![
        case("sphere r 20 mm", Scene::sphere(0.02, 64, z), Striper),
        case("sphere r 32 mm", Scene::sphere(0.032, 64, z), Striper),
        case("ball r 35 mm", Scene::sphere(0.035, 64, z), Striper),
        case("ball r 45 mm", Scene::sphere(0.045, 64, z), Striper),
        case(
            "cylinder r 15 h 100",
            Scene::cylinder(0.015, 0.1, 96, z),
            Striper,
        ),
        case(
            "cylinder r 25 h 120",
            Scene::cylinder(0.025, 0.12, 96, z),
            Striper,
        ),
        case(
            "can r 35 h 80",
            Scene::cylinder(0.035, 0.08, 128, z),
            Striper,
        ),
        case(
            "tin r 45 h 60",
            Scene::cylinder(0.045, 0.06, 128, z),
            Striper,
        ),
        case(
            "rolling pin r 25 × 160",
            Scene::lying_cylinder(0.025, 0.16, 96, 0.3),
            Striper,
        ),
        case(
            "lying cylinder r 20 × 100",
            Scene::lying_cylinder(0.02, 0.1, 96, -0.5),
            Striper,
        ),
        case(
            "lying can r 35 × 90",
            Scene::lying_cylinder(0.035, 0.09, 128, 1.0),
            Striper,
        ),
        case("bottle", bottle, Striper),
        case(
            "toy cylinder (mesh)",
            mesh_file("toy_cylinder", 1.0, UnitQuaternion::identity(), 0.0),
            Striper,
        ),
        case(
            "mug (mesh)",
            mesh_file("mug", 1.0, UnitQuaternion::identity(), 30.0),
            Striper,
        ),
        case("torus R 40 r 12", torus(0.04, 0.012), Striper),
    ]
}

/// Free-form meshes and unions of convex parts.
fn free_form() -> Vec<Case> {
    use Sensors::*;
    let z = V3::zeros();
    let snowman = union(
        "snowman",
        &[
            object_part(&Scene::sphere(0.03, 48, z), z),
            object_part(&Scene::sphere(0.022, 48, z), V3::new(0.0, 0.0, 0.045)),
        ],
        0.0,
    );
    let boxed_bottle = union(
        "box and cylinder",
        &[
            object_part(&cuboid(0.06, 0.06, 0.04, 0.0), z),
            object_part(&Scene::cylinder(0.02, 0.1, 96, z), z),
        ],
        20.0,
    );
    let blob = |n: &str, rot: UnitQuaternion<f64>| mesh_file(n, 0.015, rot, 25.0);
    vec![
        case(
            "bunny (mesh)",
            mesh_file("bunny", 0.05, about_x(90.0), 0.0),
            Striper,
        ),
        case(
            "duck (mesh)",
            mesh_file("duck", 0.05, about_x(90.0), 30.0),
            Striper,
        ),
        case(
            "blob 000 (mesh)",
            blob("blob_000", UnitQuaternion::identity()),
            Striper,
        ),
        case("blob 003 (mesh)", blob("blob_003", about_x(90.0)), Striper),
        case(
            "blob 008 (mesh)",
            blob("blob_008", UnitQuaternion::identity()),
            Striper,
        ),
        case(
            "blob 012 (mesh)",
            blob("blob_012", UnitQuaternion::identity()),
            Striper,
        ),
        case(
            "blob 017 (mesh)",
            blob("blob_017", UnitQuaternion::identity()),
            Striper,
        ),
        case(
            "blob 029 (mesh)",
            blob("blob_029", UnitQuaternion::identity()),
            Striper,
        ),
        case("snowman", snowman, Striper),
        case("box and cylinder", boxed_bottle, Striper),
    ]
}

/// Depth cameras, clutter and shelves.
fn scenes() -> Vec<Case> {
    use Sensors::*;
    let z = V3::zeros();
    let d = 0.1 / 2f64.sqrt();
    let table = Scene::cluttered_table;
    let mut out = vec![
        case("box 60×40×80", cuboid(0.06, 0.04, 0.08, 20.0), TwoCameras),
        case(
            "cross",
            solids(
                "cross",
                &[
                    (Solid::cuboid(0.09, 0.026, 0.045), yawed(0.0)),
                    (Solid::cuboid(0.026, 0.09, 0.045), yawed(0.0)),
                ],
            ),
            TwoCameras,
        ),
        case("ball r 35 mm", Scene::sphere(0.035, 64, z), TwoCameras),
        case(
            "rolling pin r 25 × 160",
            Scene::lying_cylinder(0.025, 0.16, 96, 0.3),
            TwoCameras,
        ),
        case(
            "bunny (mesh)",
            mesh_file("bunny", 0.05, about_x(90.0), 0.0),
            TwoCameras,
        ),
        case("box 60×40×80", cuboid(0.06, 0.04, 0.08, 20.0), OneCamera),
        case(
            "can r 35 h 80",
            Scene::cylinder(0.035, 0.08, 128, z),
            OneCamera,
        ),
        case(
            "tall box under a shelf",
            under_shelf(cuboid(0.07, 0.06, 0.2, 0.0), 0.2),
            Striper,
        ),
        case(
            "cylinder under a shelf",
            under_shelf(Scene::cylinder(0.03, 0.15, 96, z), 0.15),
            Striper,
        ),
        case(
            "40 mm box under a shelf, seen low",
            under_shelf(cuboid(0.04, 0.06, 0.06, 0.0), 0.06),
            LowStriper,
        ),
    ];
    let _ = d;
    for (k, name) in ["cuboid", "triangular prism", "cylinder"]
        .iter()
        .enumerate()
    {
        out.push(case_of(
            &format!("cluttered table: {name}"),
            table(),
            k as u32 + 1,
            TwoCameras,
        ));
        // One camera: the objects hide parts of each other, and the box's unseen sides are
        // inferred (objects.hidden_faces) where its neighbours may stand behind it.
        out.push(case_of(
            &format!("cluttered table, one camera: {name}"),
            table(),
            k as u32 + 1,
            OneCamera,
        ));
    }
    out
}

/// The views of a case's scene.
fn scans(c: &Case) -> Vec<RangeScan> {
    let striper = StriperConfig {
        noise: 0.0003,
        ..Default::default()
    };
    let cam = CameraConfig::default();
    let capture_all = |poses: &[Isometry3<f64>]| -> Vec<RangeScan> {
        poses
            .iter()
            .enumerate()
            .map(|(v, p)| capture(&c.scene, p, v as u32, &cam))
            .collect()
    };
    match c.sensors {
        Sensors::Striper => scan_views(&c.scene, &default_views(), &striper),
        Sensors::LowStriper => {
            // Eyes 55 mm above the table, under the shelf and below the box's top, looking
            // along ±x: each sees one side face and the table, nothing of the top.
            let low = [0f64, 180.0].map(|a| {
                let az = a.to_radians();
                preshape_sim::look_at(
                    P3::new(az.cos() * 0.35, az.sin() * 0.35, 0.055),
                    P3::new(0.0, 0.0, 0.03),
                )
            });
            scan_views(&c.scene, &low, &striper)
        }
        Sensors::OneCamera => capture_all(&default_camera_views()[..1]),
        Sensors::TwoCameras => capture_all(&default_camera_views()),
    }
}

/// The whole pipeline with the defaults: segmentation, objects, planning among everything
/// measured.
fn plan_case(c: &Case, cfg: &PlannerConfig) -> Plan {
    let scans = scans(c);
    let views: Vec<ViewInput> = scans.iter().map(|s| s.view_input()).collect();
    plan_views(&views, &SegmentationParams::default(), cfg)
        .unwrap()
        .plan
}

/// The true mesh's triangles with their labels, its creases (edges whose faces meet at more
/// than 30°, the smooth-group rule of `Scene::from_mesh`: a faceted curve is smooth), and its
/// surface sampled for the palm check.
struct Truth {
    tris: Vec<([P3; 3], V3)>,
    labels: Vec<u32>,
    creases: Vec<(P3, P3)>,
    surface: Vec<P3>,
}

fn truth(scene: &Scene) -> Truth {
    let m = &scene.mesh;
    // Vertices matched by position (to 1 µm): meshes repeat them between faces.
    let key = |p: &P3| [p.x, p.y, p.z].map(|c| (c * 1e6).round() as i64);
    type Edge = ([i64; 3], [i64; 3]);
    let mut edges: HashMap<Edge, (P3, P3, Vec<V3>)> = HashMap::new();
    let (mut tris, mut labels) = (Vec::new(), Vec::new());
    for (t, &l) in m.triangles.iter().zip(&m.labels) {
        let p = t.map(|i| m.vertices[i as usize]);
        let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
        if n.norm() < 1e-14 {
            continue;
        }
        tris.push((p, n.normalize()));
        labels.push(l);
        for k in 0..3 {
            let (a, b) = (p[k], p[(k + 1) % 3]);
            let e = (key(&a).min(key(&b)), key(&a).max(key(&b)));
            edges
                .entry(e)
                .or_insert((a, b, Vec::new()))
                .2
                .push(n.normalize());
        }
    }
    let creases = edges
        .into_values()
        .filter(|(.., ns)| ns.len() != 2 || ns[0].dot(&ns[1]).abs() < 30f64.to_radians().cos())
        .map(|(a, b, _)| (a, b))
        .collect();
    Truth {
        surface: surface_samples(&tris),
        tris,
        labels,
        creases,
    }
}

/// A contact's neighbourhood on the true mesh: the triangles whose boxes come within 5 mm, the
/// nearest of them and its distance.
struct Near<'a> {
    t: &'a Truth,
    tris: Vec<usize>,
    nearest: usize,
    distance: f64,
}

impl<'a> Near<'a> {
    fn of(t: &'a Truth, p: &P3) -> Option<Near<'a>> {
        let tris: Vec<usize> = (0..t.tris.len())
            .filter(|&i| {
                let [a, b, c] = &t.tris[i].0;
                let (lo, hi) = (a.inf(b).inf(c), a.sup(b).sup(c));
                (0..3).all(|j| p[j] > lo[j] - 5.0 * MM && p[j] < hi[j] + 5.0 * MM)
            })
            .collect();
        let mut near = Near {
            t,
            tris,
            nearest: 0,
            distance: f64::INFINITY,
        };
        for &i in &near.tris {
            let d = near.dist(p, i);
            if d < near.distance {
                (near.nearest, near.distance) = (i, d);
            }
        }
        near.distance.is_finite().then_some(near)
    }

    fn dist(&self, p: &P3, i: usize) -> f64 {
        let [a, b, c] = &self.t.tris[i].0;
        crate::common::triangle_distance(p, a, b, c)
    }

    fn normal(&self, i: usize) -> V3 {
        self.t.tris[i].1
    }

    /// The triangles within `r` of `p` on the nearest one's smooth piece (within 20°).
    fn piece(&self, p: &P3, r: f64) -> Vec<usize> {
        let n0 = self.normal(self.nearest);
        self.tris
            .iter()
            .copied()
            .filter(|&j| self.normal(j).dot(&n0) > 20f64.to_radians().cos() && self.dist(p, j) < r)
            .collect()
    }
}

/// The true outward normal at a contact: the mean of the faces within 4 mm (the contact's
/// footprint) on the same smooth piece, turned the way the contact's is (some meshes wind their
/// triangles inwards); and the contact normal's angle from it, degrees, or from any facet within
/// 2 mm, or from between two such facets that meet convexly, whichever is less (on a faceted
/// curve the fingertip may rest on either facet or on the edge between them: the toy
/// cylinder's facets turn by 11°, the torus's by 11°).
fn true_normal(k: &preshape_core::planning::verification::DigitContact, near: &Near) -> (V3, f64) {
    let sum: V3 = near
        .piece(&k.point, 4.0 * MM)
        .iter()
        .map(|&j| near.normal(j))
        .sum();
    let n = sum.normalize() * sum.dot(&k.normal).signum();
    let angle = |m: &V3| {
        k.normal
            .normalize()
            .dot(m)
            .abs()
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    };
    let close = near.piece(&k.point, 2.0 * MM);
    let off = close
        .iter()
        .map(|&j| angle(&near.normal(j)))
        .fold(angle(&n), f64::min);
    (n, off.min(between_facets(k, near, &close)))
}

/// On a faceted convex curve a fingertip touching where two facets meet presses along any
/// normal between theirs: the contact normal's angle, degrees, from the arc between the
/// normals of two facets within 2 mm that meet convexly (each behind the other's plane).
fn between_facets(
    k: &preshape_core::planning::verification::DigitContact,
    near: &Near,
    close: &[usize],
) -> f64 {
    let m = k.normal.normalize();
    let facet = |j: usize| {
        let n = near.normal(j);
        let n = n * n.dot(&m).signum();
        let [a, b, c] = near.t.tris[j].0;
        (n, (a.coords + b.coords + c.coords) / 3.0)
    };
    let mut best = f64::INFINITY;
    for (x, &i) in close.iter().enumerate() {
        for &j in &close[x + 1..] {
            let ((ni, ci), (nj, cj)) = (facet(i), facet(j));
            let convex = (cj - ci).dot(&ni) <= 1e-9 && (ci - cj).dot(&nj) <= 1e-9;
            let axis = ni.cross(&nj);
            if !convex || axis.norm() < 1e-9 {
                continue;
            }
            // m projected on the plane of the two normals, and whether it lies between them.
            let a = axis.normalize();
            let p = m - a * m.dot(&a);
            if p.norm() < 1e-9 {
                continue;
            }
            let p = p.normalize();
            let inside = ni.cross(&p).dot(&a) >= 0.0 && p.cross(&nj).dot(&a) >= 0.0;
            if inside {
                best = best.min(m.dot(&p).clamp(-1.0, 1.0).acos().to_degrees());
            }
        }
    }
    best
}

/// How near a true edge a contact with true normal `n` is, if nearer than `margin`. On a flat
/// face (the faces within `margin` + 1 mm parallel to the nearest) every point of the disc of
/// radius `margin` about the contact's foot, in the face's plane, lies on the true surface (within 0.2 mm, facing within 20°): no edge, convex or
/// concave, nearer, also where a union's faces meet. On a curved piece, no crease of the mesh
/// nearer.
fn near_edge(p: &P3, n: &V3, near: &Near, margin: f64) -> Option<f64> {
    let n0 = near.normal(near.nearest);
    let flat = near.tris.iter().all(|&j| {
        let c = near.normal(j).dot(&n0).abs();
        near.dist(p, j) > margin + 1.0 * MM
            || c < 30f64.to_radians().cos()
            || c > 2f64.to_radians().cos()
    });
    if !flat {
        let edge = near
            .t
            .creases
            .iter()
            .map(|(a, b)| crate::common::segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min);
        return (edge < margin - 0.05 * MM).then_some(edge);
    }
    // The disc in the face's own plane.
    let n = &(n0 * n0.dot(n).signum());
    let foot = p - n * (p - near.t.tris[near.nearest].0[0]).dot(n);
    let u = n
        .cross(&(if n.x.abs() < 0.9 { V3::x() } else { V3::y() }))
        .normalize();
    let v = n.cross(&u);
    for ring in 1..=4 {
        let rr = margin * ring as f64 / 4.0;
        for s in 0..24 {
            let a = s as f64 * std::f64::consts::TAU / 24.0;
            let q = foot + (u * a.cos() + v * a.sin()) * rr;
            let on = near.tris.iter().any(|&j| {
                near.normal(j).dot(n).abs() > 20f64.to_radians().cos()
                    && near.dist(&q, j) < 0.2 * MM
            });
            if !on {
                return Some(rr);
            }
        }
    }
    None
}

/// Why a grasp's contacts are not on the true surface of the case's object, with the right
/// normal, `margin` from its edges and in equilibrium at μ ≤ 1 by the LP from the true
/// normals (in the grasp's aperture plane).
fn contact_violations(g: &PlannedGrasp, c: &Case, t: &Truth, margin: f64) -> Vec<String> {
    let mut out = Vec::new();
    let mut planar = Vec::new();
    let z = g.approach().normalize();
    let e1 = if z.x.abs() < 0.9 { V3::x() } else { V3::y() };
    let e1 = (e1 - z * z.dot(&e1)).normalize();
    let e2 = z.cross(&e1);
    for k in &g.contacts {
        let at = format!("{}: {:?} contact", g.id, k.digit);
        let Some(near) = Near::of(t, &k.point) else {
            out.push(format!("{at} 5 mm or more off the true surface"));
            continue;
        };
        if c.scene.object_of.get(t.labels[near.nearest] as usize) != Some(&c.object) {
            out.push(format!("{at} on another object or the table"));
            continue;
        }
        if near.distance > 1.0 * MM {
            out.push(format!(
                "{at} {:.1} mm off the true surface",
                near.distance / MM
            ));
            continue;
        }
        let (n, off) = true_normal(k, &near);
        if off > 5.0 {
            out.push(format!("{at} normal {off:.1}° off the true surface's"));
        }
        if let Some(d) = near_edge(&k.point, &n, &near, margin) {
            out.push(format!("{at} within {:.2} mm of a true edge", d / MM));
        }
        planar.push(PlanarContact {
            point: P2::new(k.point.coords.dot(&e1), k.point.coords.dot(&e2)),
            push: V2::new(-n.dot(&e1), -n.dot(&e2)).normalize(),
        });
    }
    if out.is_empty() && lp_min_friction(&planar, 1.0).is_none() {
        out.push(format!(
            "{}: no equilibrium at μ ≤ 1 with the true normals",
            g.id
        ));
    }
    out
}

/// Every way a grasp is not valid on the case's true mesh.
fn mesh_violations(g: &PlannedGrasp, c: &Case, t: &Truth, margin: f64) -> Vec<String> {
    let mut out = contact_violations(g, c, t, margin);
    let all: Vec<([P3; 3], V3)> = t.tris.clone();
    out.extend(collision_violations(g, &all, &t.surface));
    out
}

/// Which true object a grasp holds: the object of the triangle nearest its thumb contact.
fn object_held(g: &PlannedGrasp, c: &Case, t: &Truth) -> u32 {
    let p = g.contacts[0].point;
    let (i, _) = t
        .tris
        .iter()
        .enumerate()
        .map(|(i, ([a, b, cc], _))| (i, crate::common::triangle_distance(&p, a, b, cc)))
        .min_by(|x, y| x.1.total_cmp(&y.1))
        .unwrap();
    c.scene
        .object_of
        .get(t.labels[i] as usize)
        .copied()
        .unwrap_or(0)
}

/// Why no grasp: the first failed attempt's reason, or what the features were.
fn first_failure(plan: &Plan) -> String {
    if let Some(e) = plan.attempts.iter().find_map(|a| a.result.as_ref().err()) {
        return e.to_string();
    }
    let mut why: Vec<String> = plan
        .features
        .iter()
        .filter(|(_, v)| !v.is_graspable())
        .map(|(id, v)| format!("patch {id}: {v}"))
        .collect();
    why.truncate(2);
    if why.is_empty() {
        "no candidate set".into()
    } else {
        format!("no candidate set; {}", why.join("; "))
    }
}

/// One row of the table.
struct Row {
    name: String,
    sensors: Sensors,
    graspable: bool,
    grasps: usize,
    valid: usize,
    invalid: Vec<String>,
    why: String,
}

fn run(c: &Case, cfg: &PlannerConfig) -> Row {
    let plan = plan_case(c, cfg);
    if std::env::var_os("COVERAGE_DEBUG").is_some() && plan.grasps.is_empty() {
        let v: Vec<String> = plan
            .features
            .iter()
            .map(|(id, v)| format!("{id}: {v}"))
            .collect();
        let mut f: Vec<String> = plan
            .attempts
            .iter()
            .filter_map(|a| a.result.as_ref().err().map(|e| (a, e)))
            .map(|(a, e)| {
                format!("{} {:?}: {}", a.strategy, a.set, e)
                    .chars()
                    .take(400)
                    .collect()
            })
            .collect();
        f.sort();
        f.dedup();
        println!(
            "DEBUG {} {:?}: {} objects {:?}\n  {}\n  failures: {}",
            c.name,
            c.sensors,
            plan.objects.len(),
            plan.objects
                .iter()
                .map(|o| (o.id, o.patches.clone()))
                .collect::<Vec<_>>(),
            v.join("\n  "),
            f.join("\n    ")
        );
    }
    let t = truth(&c.scene);
    let mine: Vec<&PlannedGrasp> = plan
        .grasps
        .iter()
        .filter(|g| object_held(g, c, &t) == c.object)
        .collect();
    let mut invalid = Vec::new();
    let mut valid = 0;
    for g in &mine {
        let v = mesh_violations(g, c, &t, cfg.planner.edge_margin);
        if v.is_empty() {
            valid += 1;
        } else {
            invalid.extend(v.into_iter().take(2));
        }
    }
    Row {
        name: c.name.clone(),
        sensors: c.sensors,
        graspable: c.graspable,
        grasps: mine.len(),
        valid,
        invalid,
        why: if mine.is_empty() {
            first_failure(&plan)
        } else {
            String::new()
        },
    }
}

/// Every case, or those whose name contains `COVERAGE_ONLY` (for working on a few).
fn all_cases() -> Vec<Case> {
    let mut v = polyhedra();
    v.extend(round());
    v.extend(free_form());
    v.extend(scenes());
    if let Ok(only) = std::env::var("COVERAGE_ONLY") {
        v.retain(|c| only.split(',').any(|o| c.name.contains(o)));
    }
    v
}

/// Runs every case on both cores and prints the table.
fn coverage(cfg: &PlannerConfig) -> Vec<Row> {
    let cases = all_cases();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let rows = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(c) = cases.get(i) else { break };
                let r = run(c, cfg);
                rows.lock().unwrap().push((i, r));
            });
        }
    });
    let mut rows = rows.into_inner().unwrap();
    rows.sort_by_key(|(i, _)| *i);
    let rows: Vec<Row> = rows.into_iter().map(|(_, r)| r).collect();
    println!("| object | sensors | graspable | grasps | valid | first failure when none |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for r in &rows {
        println!(
            "| {} | {:?} | {} | {} | {} | {} |",
            r.name,
            r.sensors,
            if r.graspable { "yes" } else { "no" },
            r.grasps,
            r.valid,
            r.why
        );
    }
    rows
}

/// How many graspable cases get a valid grasp, how many cases are graspable, and every way a
/// published grasp is not valid.
fn tally(rows: &[Row]) -> (usize, usize, Vec<&String>) {
    let graspable: Vec<&Row> = rows.iter().filter(|r| r.graspable).collect();
    let covered = graspable.iter().filter(|r| r.valid > 0).count();
    let invalid = rows.iter().flat_map(|r| &r.invalid).collect();
    (covered, graspable.len(), invalid)
}

/// The defaults against the suite, and against the planner before the coverage work
/// (`common::top_down`: top-down only, fingertip-sized features). Issue 28's target is 90% of
/// the graspable cases; what the defaults reach today is the floor asserted here, so that a
/// change that loses an object fails.
#[test]
fn the_defaults_grasp_more_graspable_objects_and_every_grasp_is_valid() {
    let rows = coverage(&PlannerConfig::default());
    let (covered, graspable, invalid) = tally(&rows);
    let published: usize = rows.iter().map(|r| r.grasps).sum();
    println!(
        "defaults: {} cases, {graspable} graspable, {covered} of them with a valid grasp; {} of {published} grasps invalid",
        rows.len(),
        invalid.len()
    );
    let before = coverage(&crate::common::top_down());
    let (covered_before, _, invalid_before) = tally(&before);
    println!(
        "top-down, fingertip-sized features: {covered_before} of {graspable} ({} invalid)",
        invalid_before.len()
    );
    if std::env::var_os("COVERAGE_ONLY").is_some() {
        println!("{invalid:#?}");
        return;
    }
    assert!(rows.len() >= 40);
    assert!(invalid.is_empty(), "{invalid:#?}");
    assert!(invalid_before.is_empty(), "{invalid_before:#?}");
    assert!(covered >= 52, "{covered} of {graspable}");
    assert!(covered > covered_before);
}

#[test]
fn a_normal_between_two_convex_facets_is_true_and_one_beyond_them_is_not() {
    // Worked by hand: a ridge along y at x = 0, z = 0, its two facets falling away at 10°
    // (normals (±sin 10°, 0, cos 10°)); a fingertip on the ridge may press along any normal
    // in the arc between them. Along z: inside, 0°. Tilted 25° towards +x: 15° beyond the
    // +x facet's normal. The same facets as a valley (normals turned inward, meeting
    // concavely): nothing between counts.
    let s = 10f64.to_radians();
    let ridge = |sign: f64| {
        let (x, z) = (sign * 0.01, -0.01 * s.tan());
        let tri = if sign > 0.0 {
            [
                P3::new(0.0, -0.01, 0.0),
                P3::new(x, 0.0, z),
                P3::new(0.0, 0.01, 0.0),
            ]
        } else {
            [
                P3::new(0.0, 0.01, 0.0),
                P3::new(x, 0.0, z),
                P3::new(0.0, -0.01, 0.0),
            ]
        };
        (tri, V3::new(sign * s.sin(), 0.0, s.cos()))
    };
    let truth = |tris: Vec<([P3; 3], V3)>| Truth {
        labels: vec![0; tris.len()],
        tris,
        creases: Vec::new(),
        surface: Vec::new(),
    };
    let contact = |n: V3| preshape_core::planning::verification::DigitContact {
        digit: preshape_core::Digit::Thumb,
        patch: 1,
        point: P3::new(0.0, 0.0, 0.0),
        normal: n,
        kind: preshape_core::planning::verification::ContactKind::Tip,
        distal_angle: 0.0,
        closure_start: 0.0,
        closure_contact: 0.0,
        travel: 0.0,
        path: Vec::new(),
        boundary_distance: 0.0,
    };
    let convex = truth(vec![ridge(1.0), ridge(-1.0)]);
    let near = Near::of(&convex, &P3::origin()).unwrap();
    let both = [0, 1];
    assert!(between_facets(&contact(V3::z()), &near, &both) < 1e-9);
    let tilted = V3::new(25f64.to_radians().sin(), 0.0, 25f64.to_radians().cos());
    let beyond = between_facets(&contact(tilted), &near, &both);
    assert!(beyond.is_infinite(), "{beyond}");
    let (_, off) = true_normal(&contact(tilted), &near);
    assert!((off - 15.0).abs() < 1e-6, "{off}");
    // A valley: the ridge's facets mirrored in z = 0, normals up: each facet's centroid is in
    // front of the other's plane.
    let valley = truth(
        [ridge(1.0), ridge(-1.0)]
            .map(|(t, n)| (t.map(|p| P3::new(p.x, p.y, -p.z)), V3::new(-n.x, 0.0, n.z)))
            .to_vec(),
    );
    let near = Near::of(&valley, &P3::origin()).unwrap();
    assert!(between_facets(&contact(V3::z()), &near, &both).is_infinite());
}

/// The seen-space check is what keeps the hand out of the shelf board that the low views see
/// at its two edges only: planned without the views' rays, the same data gives grasps that the
/// true mesh shows come down through the board; with them, none does and grasps remain.
#[test]
fn under_a_shelf_seen_low_the_hand_keeps_to_space_the_views_saw_free() {
    let c = all_cases()
        .into_iter()
        .find(|c| c.name.contains("seen low"))
        .expect("the case");
    let cfg = PlannerConfig::default();
    let scans = scans(&c);
    let views: Vec<ViewInput> = scans.iter().map(|s| s.view_input()).collect();
    let segs = preshape_core::segment_views(&views, &SegmentationParams::default()).unwrap();
    let measured = preshape_core::obstacle_points(&views, &segs);
    let t = truth(&c.scene);
    let invalid = |sight: &preshape_core::planning::sight::Sight| {
        let mut patches: Vec<_> = segs.iter().flat_map(|s| s.patches.clone()).collect();
        let plan = preshape_core::plan_measured(&mut patches, &measured, sight, &cfg).unwrap();
        let mine: Vec<_> = plan
            .grasps
            .into_iter()
            .filter(|g| object_held(g, &c, &t) == c.object)
            .collect();
        let bad = mine
            .iter()
            .filter(|g| !mesh_violations(g, &c, &t, cfg.planner.edge_margin).is_empty())
            .count();
        (mine.len(), bad)
    };
    let (blind, blind_bad) = invalid(&Default::default());
    assert!(
        blind_bad > 0,
        "{blind_bad} of {blind} invalid without the rays"
    );
    let (seen, seen_bad) = invalid(&preshape_core::sight_of(&views, &segs));
    assert!(seen > 0 && seen_bad == 0, "{seen_bad} of {seen} invalid");
}

/// A 6 mm domino on end, seen by the striper at its two 6 mm ends only (its broad faces and
/// most of its top unseen): the two ends face away from each other 25 mm apart with the
/// domino between them, so they are one object, although the table is seen a few
/// millimetres beside that line and the top's few points make no patch.
#[test]
fn a_thin_block_seen_at_its_two_ends_only_is_one_object() {
    let c = all_cases()
        .into_iter()
        .find(|c| c.name.starts_with("domino"))
        .expect("the case");
    let scans = scans(&c);
    let views: Vec<ViewInput> = scans.iter().map(|s| s.view_input()).collect();
    let cfg = PlannerConfig::default();
    let vp = plan_views(&views, &SegmentationParams::default(), &cfg).unwrap();
    let objects = &vp.plan.objects;
    assert_eq!(objects.len(), 1, "{objects:?}");
    // Its patches are both ends, one from each view, facing away from each other.
    let ends: Vec<_> = vp
        .patches
        .iter()
        .filter(|p| objects[0].patches.contains(&p.id) && !p.piece)
        .collect();
    let seen_by: std::collections::BTreeSet<u32> = ends.iter().map(|p| p.view).collect();
    assert_eq!(seen_by.len(), 2, "{:?}", objects[0].patches);
    assert!(ends
        .iter()
        .any(|a| ends.iter().any(|b| a.normal.dot(&b.normal) < -0.99)));
}
