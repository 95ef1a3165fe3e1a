//! Object models as solids with planar faces: the primitives of the tests and of the striper
//! simulator (cuboid, triangular prism, the six-plane polyhedron of the paper's Figure 4), and the
//! analytic patches the planner sees when segmentation is perfect.

use nalgebra::Isometry3;
use preshape_core::geometry::{newell_normal, P2, P3, V2, V3};
use preshape_core::surface::{PatchError, SurfacePatch};

/// A planar face: a convex polygon with its outward normal. `label` is the ground-truth id
/// (1-based; 0 means unlabelled).
#[derive(Debug, Clone, PartialEq)]
pub struct Face {
    /// Its vertices in order, m.
    pub polygon: Vec<P3>,
    /// Its outward unit normal.
    pub normal: V3,
    /// Its ground-truth label.
    pub label: u32,
}

/// A convex polyhedron on the table (z ≥ 0) as its planar faces.
#[derive(Debug, Clone, PartialEq)]
pub struct Solid {
    /// What it is.
    pub name: String,
    /// Its faces.
    pub faces: Vec<Face>,
}

impl Solid {
    /// A vertical prism of `height` standing on z = 0 over a convex counter-clockwise base polygon.
    /// Faces: bottom, top, then one side per base edge (edge i from vertex i to i + 1).
    pub fn vertical_prism(name: &str, base: &[P2], height: f64) -> Solid {
        let lift = |p: &P2, z: f64| P3::new(p.x, p.y, z);
        let mut faces = vec![
            Face {
                polygon: base.iter().rev().map(|p| lift(p, 0.0)).collect(),
                normal: -V3::z(),
                label: 1,
            },
            Face {
                polygon: base.iter().map(|p| lift(p, height)).collect(),
                normal: V3::z(),
                label: 2,
            },
        ];
        for i in 0..base.len() {
            let (a, b) = (base[i], base[(i + 1) % base.len()]);
            let e = b - a;
            faces.push(Face {
                polygon: vec![
                    lift(&a, 0.0),
                    lift(&b, 0.0),
                    lift(&b, height),
                    lift(&a, height),
                ],
                normal: V3::new(e.y, -e.x, 0.0).normalize(),
                label: faces.len() as u32 + 1,
            });
        }
        Solid {
            name: name.into(),
            faces,
        }
    }

    /// A cuboid `sx × sy × sz` centred on the z axis, on the table.
    pub fn cuboid(sx: f64, sy: f64, sz: f64) -> Solid {
        let (x, y) = (sx / 2.0, sy / 2.0);
        let base = [
            P2::new(-x, -y),
            P2::new(x, -y),
            P2::new(x, y),
            P2::new(-x, y),
        ];
        Solid::vertical_prism("cuboid", &base, sz)
    }

    /// An equilateral triangular prism of side `side`, centroid on the z axis, one face normal to
    /// −x (facing −x) and the opposite edge towards +x.
    pub fn triangular_prism(side: f64, height: f64) -> Solid {
        let h = side * 3f64.sqrt() / 2.0;
        let base = [
            P2::new(-h / 3.0, -side / 2.0),
            P2::new(2.0 * h / 3.0, 0.0),
            P2::new(-h / 3.0, side / 2.0),
        ];
        Solid::vertical_prism("triangular_prism", &base, height)
    }

    /// A vertical prism whose base polygon has edges with outward normals at `angles` (radians,
    /// counter-clockwise order) and distances `support` from the z axis.
    pub fn from_edge_normals(name: &str, angles: &[f64], support: &[f64], height: f64) -> Solid {
        let n = angles.len();
        let base: Vec<P2> = (0..n)
            .map(|i| {
                // Vertex between edge i−1 and edge i: solve n_{i−1}·p = h_{i−1}, n_i·p = h_i.
                let j = (i + n - 1) % n;
                let (a, b) = (
                    V2::new(angles[j].cos(), angles[j].sin()),
                    V2::new(angles[i].cos(), angles[i].sin()),
                );
                let det = a.x * b.y - a.y * b.x;
                P2::new(
                    (support[j] * b.y - support[i] * a.y) / det,
                    (a.x * support[i] - b.x * support[j]) / det,
                )
            })
            .collect();
        Solid::vertical_prism(name, &base, height)
    }

    /// The six-plane polyhedron standing in for the paper's Figure 4 object, whose drawing is lost
    /// in our copy. The paper's text fixes what matters: six visible planes giving 8 two-feature
    /// and 4 three-feature sets, a preshape fits only one two-feature set, three of the four
    /// three-feature sets are graspable, and P2's trajectories from a P1 preshape can miss the
    /// object (Fig. 4(d)). This pentagonal prism, 50 mm tall, was found by a search over prisms
    /// to show all of that with the default hand, from simulated range data as well as from its
    /// exact faces, with every opposition angle at least 5° from the 75° limit.
    ///
    /// Six planes are visible: the top and five sides with outward normals at 30°, 90°, 155°,
    /// 195° and 305°, at 15.5, 21, 15.5, 18 and 10 mm from the z axis. The 90° side is a 13.1 mm
    /// strip (too narrow for a fingertip); the others are 24.0, 25.5, 19.9 and 37.5 mm wide.
    pub fn six_plane_polyhedron() -> Solid {
        let deg = [30.0f64, 90.0, 155.0, 195.0, 305.0].map(f64::to_radians);
        Solid::from_edge_normals(
            "six_plane_polyhedron",
            &deg,
            &[0.0155, 0.021, 0.0155, 0.018, 0.010],
            0.050,
        )
    }

    /// The solid moved by `iso`.
    pub fn transformed(&self, iso: &Isometry3<f64>) -> Solid {
        Solid {
            name: self.name.clone(),
            faces: self
                .faces
                .iter()
                .map(|f| Face {
                    polygon: f.polygon.iter().map(|p| iso * p).collect(),
                    normal: iso.rotation * f.normal,
                    label: f.label,
                })
                .collect(),
        }
    }

    /// The faces a top-down striper can see (all but those facing down) as planar patches, ids
    /// from `first_id` in face order.
    pub fn patches(&self, first_id: u32) -> Result<Vec<SurfacePatch>, PatchError> {
        self.faces
            .iter()
            .filter(|f| f.normal.z > -0.5)
            .enumerate()
            .map(|(i, f)| SurfacePatch::planar(first_id + i as u32, 0, f.polygon.clone(), f.normal))
            .collect()
    }
}

/// The table: a square support patch of half-size `half` at z = 0.
pub fn table_patch(id: u32, half: f64) -> SurfacePatch {
    let poly = vec![
        P3::new(-half, -half, 0.0),
        P3::new(half, -half, 0.0),
        P3::new(half, half, 0.0),
        P3::new(-half, half, 0.0),
    ];
    SurfacePatch::planar(id, 0, poly, V3::z())
        .expect("a square is a valid patch")
        .as_support()
}

/// Checks that a face's polygon is planar and agrees with its stated normal (for model input).
pub fn face_is_consistent(f: &Face) -> bool {
    let n = newell_normal(&f.polygon);
    n.norm() > 0.0 && n.normalize().dot(&f.normal) > 0.999
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_have_consistent_outward_faces() {
        for s in [
            Solid::cuboid(0.06, 0.04, 0.08),
            Solid::triangular_prism(0.06, 0.05),
            Solid::six_plane_polyhedron(),
        ] {
            // Every face's normal points away from the solid's axis point at mid-height.
            let centre = P3::new(0.0, 0.0, 0.02);
            for f in &s.faces {
                assert!(face_is_consistent(f), "{} face {}", s.name, f.label);
                assert!(
                    (f.polygon[0] - centre).dot(&f.normal) > 0.0,
                    "{} face {}",
                    s.name,
                    f.label
                );
            }
        }
        let c = Solid::cuboid(0.06, 0.04, 0.08);
        assert_eq!(c.faces.len(), 6);
        assert_eq!(c.patches(1).unwrap().len(), 5);
    }
}
