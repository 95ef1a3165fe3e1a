//! Scenes for the striper simulator: one object standing on a table, as labelled triangle meshes
//! with ground truth for every face label.

use crate::Solid;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use preshape_core::geometry::{P3, V3};
use std::f64::consts::PI;

/// Ground-truth label of the table; object faces are numbered from [`FIRST_OBJECT_LABEL`].
pub const TABLE_LABEL: u32 = 1;
/// The first object face's label.
pub const FIRST_OBJECT_LABEL: u32 = 2;

/// A squat bottle's profile for [`Scene::revolution`], (radius, height) in m from the bottom up:
/// a cylinder body (r 30 mm, 60 mm), a conical shoulder, a neck (r 12 mm) to 100 mm.
pub const BOTTLE: [(f64, f64); 6] = [
    (0.0, 0.0),
    (0.030, 0.0),
    (0.030, 0.060),
    (0.012, 0.085),
    (0.012, 0.100),
    (0.0, 0.100),
];

/// A frustum's profile: r 35 → 25 mm over 70 mm, its side 8.1° from vertical.
pub const FRUSTUM: [(f64, f64); 4] = [(0.0, 0.0), (0.035, 0.0), (0.025, 0.070), (0.0, 0.070)];

/// What a ground-truth face is.
#[derive(Debug, Clone, PartialEq)]
pub enum FaceTruth {
    /// A plane.
    Plane {
        /// Its outward normal.
        normal: V3,
    },
    /// A circular cylinder.
    Cylinder {
        /// Its radius, m.
        radius: f64,
        /// Its axis direction.
        axis: V3,
    },
    /// A sphere.
    Sphere {
        /// Its radius, m.
        radius: f64,
    },
    /// Smooth but neither planar nor a known quadric (e.g. a mug's curved parts).
    Curved,
}

/// A triangle mesh; `labels[t]` is triangle t's face label.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    /// Vertex positions, m.
    pub vertices: Vec<P3>,
    /// Vertex indices of each triangle.
    pub triangles: Vec<[u32; 3]>,
    /// Each triangle's face label.
    pub labels: Vec<u32>,
}

impl Mesh {
    /// The mesh moved by `iso`.
    pub fn transformed(&self, iso: &Isometry3<f64>) -> Mesh {
        Mesh {
            vertices: self.vertices.iter().map(|p| iso * p).collect(),
            ..self.clone()
        }
    }

    /// Adds a convex polygon (its vertices in order) as a fan of triangles labelled `label`.
    pub fn push_polygon(&mut self, poly: &[P3], label: u32) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(poly);
        for k in 1..poly.len() as u32 - 1 {
            self.triangles.push([base, base + k, base + k + 1]);
            self.labels.push(label);
        }
    }

    /// The axis-aligned bounding box (lowest corner, highest corner).
    pub fn bounds(&self) -> (P3, P3) {
        self.vertices.iter().fold(
            (
                P3::from([f64::INFINITY; 3]),
                P3::from([f64::NEG_INFINITY; 3]),
            ),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        )
    }
}

/// An object on a table, with ground truth per label (index = label).
#[derive(Debug, Clone)]
pub struct Scene {
    /// What the object is.
    pub name: String,
    /// The table and the object, labelled.
    pub mesh: Mesh,
    /// `truth[label]` for every label in the mesh (index 0 unused).
    pub truth: Vec<Option<FaceTruth>>,
    /// `object_of[label]`: the object (1, 2, …) face `label` belongs to; 0 for the table.
    pub object_of: Vec<u32>,
}

impl Scene {
    /// What face `label` is, if it is a face.
    pub fn truth(&self, label: u32) -> Option<&FaceTruth> {
        self.truth.get(label as usize).and_then(|t| t.as_ref())
    }

    /// A scene from an object mesh already on the table (z ≥ 0), adding a square table.
    fn with_table(
        name: &str,
        mut object: Mesh,
        mut truth: Vec<Option<FaceTruth>>,
        half: f64,
    ) -> Scene {
        let mut mesh = Mesh::default();
        mesh.push_polygon(
            &[
                P3::new(-half, -half, 0.0),
                P3::new(half, -half, 0.0),
                P3::new(half, half, 0.0),
                P3::new(-half, half, 0.0),
            ],
            TABLE_LABEL,
        );
        let base = mesh.vertices.len() as u32;
        mesh.vertices.append(&mut object.vertices);
        mesh.triangles
            .extend(object.triangles.iter().map(|t| t.map(|i| i + base)));
        mesh.labels.append(&mut object.labels);
        if truth.len() <= TABLE_LABEL as usize {
            truth.resize(TABLE_LABEL as usize + 1, None);
        }
        truth[TABLE_LABEL as usize] = Some(FaceTruth::Plane { normal: V3::z() });
        let object_of = (0..truth.len() as u32)
            .map(|l| u32::from(l >= FIRST_OBJECT_LABEL))
            .collect();
        Scene {
            name: name.into(),
            mesh,
            truth,
            object_of,
        }
    }

    /// Several scenes' objects on one table, each moved by its pose (a yaw and an offset on the
    /// table): object k (from 1) is `parts[k - 1]`'s, its labels run on from the last.
    pub fn clutter(name: &str, parts: &[(Scene, Isometry3<f64>)]) -> Scene {
        let mut mesh = Mesh::default();
        let mut truth = vec![None; FIRST_OBJECT_LABEL as usize];
        let mut object_of = vec![0; FIRST_OBJECT_LABEL as usize];
        for (k, (scene, pose)) in parts.iter().enumerate() {
            let first = truth.len() as u32;
            for l in FIRST_OBJECT_LABEL..scene.truth.len() as u32 {
                truth.push(scene.truth(l).cloned());
                object_of.push(k as u32 + 1);
            }
            let m = scene.mesh.transformed(pose);
            let mut used: Vec<Option<u32>> = vec![None; m.vertices.len()];
            for (t, &label) in m.triangles.iter().zip(&m.labels) {
                if label < FIRST_OBJECT_LABEL {
                    continue;
                }
                let tri = t.map(|i| {
                    *used[i as usize].get_or_insert_with(|| {
                        mesh.vertices.push(m.vertices[i as usize]);
                        mesh.vertices.len() as u32 - 1
                    })
                });
                mesh.triangles.push(tri);
                mesh.labels.push(label - FIRST_OBJECT_LABEL + first);
            }
        }
        let mut scene = Scene::with_table(name, mesh, truth, 0.30);
        scene.object_of = object_of;
        scene
    }

    /// The scene with a wall standing on the table: an upright `width` × `height` rectangle
    /// through `foot` (a point where it meets the table), facing `normal` (horizontal, towards
    /// the room), centred on `foot`. It is no object's face (`object_of` 0, like the table).
    pub fn with_wall(mut self, foot: P3, normal: V3, width: f64, height: f64) -> Scene {
        let n = V3::new(normal.x, normal.y, 0.0).normalize();
        let along = V3::z().cross(&n) * (width / 2.0);
        let up = V3::z() * height;
        let label = self.truth.len() as u32;
        self.mesh.push_polygon(
            &[
                foot - along,
                foot + along,
                foot + along + up,
                foot - along + up,
            ],
            label,
        );
        self.truth.push(Some(FaceTruth::Plane { normal: n }));
        self.object_of.resize(label as usize, 0);
        self.object_of.push(0);
        self.name = format!("{} against a wall", self.name);
        self
    }

    /// The cluttered table the tests and the shipped bag use: the cuboid, the triangular prism
    /// and the cylinder in a row across the two default cameras' line of sight, 42–46 mm apart.
    pub fn cluttered_table() -> Scene {
        let at = |x: f64, y: f64, yaw_deg: f64| {
            Isometry3::from_parts(
                Translation3::new(x, y, 0.0),
                UnitQuaternion::from_axis_angle(&V3::z_axis(), yaw_deg.to_radians()),
            )
        };
        let d = 0.100 / 2f64.sqrt();
        Scene::clutter(
            "cluttered table",
            &[
                (
                    Scene::from_solid(&Solid::cuboid(0.060, 0.040, 0.080), &Isometry3::identity()),
                    at(-d, d, 20.0),
                ),
                (
                    Scene::from_solid(
                        &Solid::triangular_prism(0.060, 0.050),
                        &Isometry3::identity(),
                    ),
                    at(0.0, 0.0, -85.0),
                ),
                (
                    Scene::cylinder(0.035, 0.080, 128, V3::zeros()),
                    at(d, -d, 0.0),
                ),
            ],
        )
    }

    /// Several convex solids on the table, each at its pose: their union where they overlap
    /// (an L-shaped block from two boxes; the z-buffer sees only the outer surface), or
    /// separate objects side by side. Labels run on across the solids' faces.
    pub fn from_solids(name: &str, solids: &[(Solid, Isometry3<f64>)]) -> Scene {
        let mut mesh = Mesh::default();
        let mut truth = vec![None; FIRST_OBJECT_LABEL as usize];
        for (solid, pose) in solids {
            for f in &solid.transformed(pose).faces {
                let label = truth.len() as u32;
                mesh.push_polygon(&f.polygon, label);
                truth.push(Some(FaceTruth::Plane { normal: f.normal }));
            }
        }
        Scene::with_table(name, mesh, truth, 0.25)
    }

    /// A planar-faced solid (its faces relabelled from 2; the bottom face stays, hidden by the
    /// table), posed by `pose` (a yaw and offset on the table).
    pub fn from_solid(solid: &Solid, pose: &Isometry3<f64>) -> Scene {
        let s = solid.transformed(pose);
        let mut mesh = Mesh::default();
        let mut truth = vec![None; FIRST_OBJECT_LABEL as usize];
        for (i, f) in s.faces.iter().enumerate() {
            let label = FIRST_OBJECT_LABEL + i as u32;
            mesh.push_polygon(&f.polygon, label);
            truth.push(Some(FaceTruth::Plane { normal: f.normal }));
        }
        Scene::with_table(&s.name, mesh, truth, 0.25)
    }

    /// A vertical cylinder on the table: curved side (label 2) and top cap (label 3).
    pub fn cylinder(radius: f64, height: f64, segments: usize, offset: V3) -> Scene {
        let mut mesh = Mesh::default();
        let ring = |z: f64| -> Vec<P3> {
            (0..segments)
                .map(|k| {
                    let a = 2.0 * PI * k as f64 / segments as f64;
                    P3::new(radius * a.cos(), radius * a.sin(), z) + offset
                })
                .collect()
        };
        let (bottom, top) = (ring(0.0), ring(height));
        for k in 0..segments {
            let j = (k + 1) % segments;
            mesh.push_polygon(&[bottom[k], bottom[j], top[j], top[k]], 2);
        }
        mesh.push_polygon(&top, 3);
        let truth = vec![
            None,
            None,
            Some(FaceTruth::Cylinder {
                radius,
                axis: V3::z(),
            }),
            Some(FaceTruth::Plane { normal: V3::z() }),
        ];
        Scene::with_table("cylinder", mesh, truth, 0.25)
    }

    /// A sphere resting on the table (label 2).
    pub fn sphere(radius: f64, segments: usize, offset: V3) -> Scene {
        let mut mesh = Mesh::default();
        let rings = segments / 2;
        let centre = P3::new(0.0, 0.0, radius) + offset;
        let point = |i: usize, k: usize| {
            let th = PI * i as f64 / rings as f64;
            let ph = 2.0 * PI * k as f64 / segments as f64;
            centre + V3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * radius
        };
        for i in 0..rings {
            for k in 0..segments {
                let q = [
                    point(i, k),
                    point(i + 1, k),
                    point(i + 1, k + 1),
                    point(i, k + 1),
                ];
                mesh.push_polygon(&q, 2);
            }
        }
        let truth = vec![None, None, Some(FaceTruth::Sphere { radius })];
        Scene::with_table("sphere", mesh, truth, 0.25)
    }

    /// A solid of revolution about the vertical axis through `offset`, standing on the table:
    /// `profile` lists (radius, height) from the bottom up, each consecutive pair one face (label
    /// 2, 3, ...): a cylinder where the radius stays, a cap (plane) where the height stays, a
    /// cone or frustum otherwise. A last point at radius 0 closes the top.
    pub fn revolution(name: &str, profile: &[(f64, f64)], segments: usize, offset: V3) -> Scene {
        let mut mesh = Mesh::default();
        let mut truth = vec![None; FIRST_OBJECT_LABEL as usize];
        let ring = |r: f64, z: f64| -> Vec<P3> {
            (0..segments)
                .map(|k| {
                    let a = 2.0 * PI * k as f64 / segments as f64;
                    P3::new(r * a.cos(), r * a.sin(), z) + offset
                })
                .collect()
        };
        for w in profile.windows(2) {
            let ((r0, z0), (r1, z1)) = (w[0], w[1]);
            let label = truth.len() as u32;
            let (lo, hi) = (ring(r0, z0), ring(r1, z1));
            if r1 <= 0.0 || r0 <= 0.0 {
                // A flat cap or a cone closing at the axis.
                let (rim, z) = if r1 <= 0.0 { (&lo, z1) } else { (&hi, z0) };
                let apex = P3::new(0.0, 0.0, z) + offset;
                for k in 0..segments {
                    mesh.push_polygon(&[rim[k], rim[(k + 1) % segments], apex], label);
                }
            } else {
                for k in 0..segments {
                    let j = (k + 1) % segments;
                    mesh.push_polygon(&[lo[k], lo[j], hi[j], hi[k]], label);
                }
            }
            truth.push(Some(if (r1 - r0).abs() < 1e-12 {
                FaceTruth::Cylinder {
                    radius: r0,
                    axis: V3::z(),
                }
            } else if (z1 - z0).abs() < 1e-12 {
                FaceTruth::Plane {
                    normal: if r1 < r0 { V3::z() } else { -V3::z() },
                }
            } else {
                FaceTruth::Curved
            }));
        }
        Scene::with_table(name, mesh, truth, 0.25)
    }

    /// A circular cylinder lying on the table, its axis along `yaw` from +x: curved side (label
    /// 2) and the two end caps (3, 4).
    pub fn lying_cylinder(radius: f64, length: f64, segments: usize, yaw: f64) -> Scene {
        let standing = Scene::revolution(
            "lying cylinder",
            &[(0.0, 0.0), (radius, 0.0), (radius, length), (0.0, length)],
            segments,
            V3::zeros(),
        );
        // Built standing: its labels 2 (bottom cap), 3 (side), 4 (top cap), then laid down.
        let mut object = Mesh::default();
        let rot = UnitQuaternion::from_axis_angle(&V3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&V3::y_axis(), PI / 2.0);
        let pose = Isometry3::from_parts(Translation3::new(0.0, 0.0, radius), rot)
            * Isometry3::translation(0.0, 0.0, -length / 2.0);
        let table_tris = 2;
        let m = standing.mesh.transformed(&pose);
        let skip = 4; // the table's four vertices
        object.vertices = m.vertices[skip..].to_vec();
        object.triangles = m.triangles[table_tris..]
            .iter()
            .map(|t| t.map(|i| i - skip as u32))
            .collect();
        object.labels = m.labels[table_tris..]
            .iter()
            .map(|&l| match l {
                3 => 2,
                2 => 3,
                other => other,
            })
            .collect();
        let axis = rot * V3::z();
        let truth = vec![
            None,
            None,
            Some(FaceTruth::Cylinder { radius, axis }),
            Some(FaceTruth::Plane { normal: -axis }),
            Some(FaceTruth::Plane { normal: axis }),
        ];
        Scene::with_table("lying cylinder", object, truth, 0.25)
    }

    /// A mesh (e.g. from an OBJ file) placed on the table: rotated by `rotation`, centred on
    /// the z axis and lowered onto z = 0. Ground-truth faces are the smooth groups of triangles
    /// (edge-adjacent, meeting at under 30°: the creases a segmentation must respect are the
    /// sharper ones); a group whose normals all agree within 2° is a plane, any other is curved.
    pub fn from_mesh(name: &str, raw: &Mesh, rotation: &UnitQuaternion<f64>, yaw: f64) -> Scene {
        let r = Isometry3::from_parts(Translation3::identity(), *rotation);
        let mut m = raw.transformed(&r);
        let (lo, hi) = m.bounds();
        let shift = Translation3::new(-(lo.x + hi.x) / 2.0, -(lo.y + hi.y) / 2.0, -lo.z);
        let pose = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&V3::z_axis(), yaw),
        ) * Isometry3::from_parts(shift, UnitQuaternion::identity());
        m = m.transformed(&pose);
        let (labels, truth) = smooth_groups(&m);
        m.labels = labels;
        Scene::with_table(name, m, truth, 0.25)
    }
}

fn triangle_normal(m: &Mesh, t: &[u32; 3]) -> Option<V3> {
    let [a, b, c] = t.map(|i| m.vertices[i as usize]);
    let n = (b - a).cross(&(c - a));
    (n.norm() > 1e-14).then(|| n.normalize())
}

/// Labels triangles by smooth groups (see [`Scene::from_mesh`]); vertices are matched by
/// position, since OBJ files often duplicate them.
fn smooth_groups(m: &Mesh) -> (Vec<u32>, Vec<Option<FaceTruth>>) {
    use std::collections::HashMap;
    let key = |p: &P3| {
        (
            (p.x * 1e6).round() as i64,
            (p.y * 1e6).round() as i64,
            (p.z * 1e6).round() as i64,
        )
    };
    let normals: Vec<Option<V3>> = m.triangles.iter().map(|t| triangle_normal(m, t)).collect();
    type Key = (i64, i64, i64);
    let mut edges: HashMap<(Key, Key), Vec<usize>> = HashMap::new();
    for (ti, t) in m.triangles.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (
                key(&m.vertices[t[e] as usize]),
                key(&m.vertices[t[(e + 1) % 3] as usize]),
            );
            edges
                .entry(if a < b { (a, b) } else { (b, a) })
                .or_default()
                .push(ti);
        }
    }
    let mut parent: Vec<usize> = (0..m.triangles.len()).collect();
    fn find(p: &mut [usize], i: usize) -> usize {
        let mut r = i;
        while p[r] != r {
            p[r] = p[p[r]];
            r = p[r];
        }
        r
    }
    let smooth = 30f64.to_radians().cos();
    for tris in edges.values() {
        for i in 0..tris.len() {
            for j in i + 1..tris.len() {
                if let (Some(a), Some(b)) = (normals[tris[i]], normals[tris[j]]) {
                    if a.dot(&b) > smooth {
                        let (ra, rb) = (find(&mut parent, tris[i]), find(&mut parent, tris[j]));
                        parent[ra] = rb;
                    }
                }
            }
        }
    }
    let mut label_of: HashMap<usize, u32> = HashMap::new();
    let mut labels = Vec::with_capacity(m.triangles.len());
    let mut members: Vec<Vec<usize>> = Vec::new();
    for ti in 0..m.triangles.len() {
        let root = find(&mut parent, ti);
        let next = FIRST_OBJECT_LABEL + label_of.len() as u32;
        let l = *label_of.entry(root).or_insert(next);
        if (l - FIRST_OBJECT_LABEL) as usize >= members.len() {
            members.push(Vec::new());
        }
        members[(l - FIRST_OBJECT_LABEL) as usize].push(ti);
        labels.push(l);
    }
    let mut truth = vec![None; FIRST_OBJECT_LABEL as usize];
    let planar = 2f64.to_radians().cos();
    for group in &members {
        let ns: Vec<V3> = group.iter().filter_map(|&t| normals[t]).collect();
        let mean = ns.iter().fold(V3::zeros(), |s, n| s + n);
        let t = if mean.norm() > 0.0 && ns.iter().all(|n| n.dot(&mean.normalize()) > planar) {
            FaceTruth::Plane {
                normal: mean.normalize(),
            }
        } else {
            FaceTruth::Curved
        };
        truth.push(Some(t));
    }
    (labels, truth)
}
