//! Aperture planes other than the support's (the paper's "further work will also examine the
//! choice of aperture plane"). Every stage plans in a frame whose z is normal to the aperture
//! plane, with the palm moving down it; a side approach is planned in a level frame: the
//! scene turned so that the approach points down, planned as a top-down one, and the grasps
//! turned back. So features, preshape, fitting, the height band (now the offset along the
//! approach), verification, the collision checks against the support and everything measured,
//! and μ all work in the chosen plane unchanged.

use crate::geometry::V3;
use crate::planning::plan::PlannedGrasp;
use crate::surface::{implicit_coefficients, Shape, Surface, SurfacePatch};
use crate::PlannerParams;
use nalgebra::{Isometry3, Matrix4, Rotation3, Unit, UnitQuaternion};

/// An approach: the direction the palm moves (z_palm), planning frame, and which one it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Approach {
    /// Unit direction the palm moves.
    pub direction: Unit<V3>,
    /// 0: top-down; k ≥ 1: the k-th approach besides it.
    pub side: usize,
    /// Tilted: its aperture plane holds a lying cylinder's axis (`axis_tilts`); else level.
    pub tilted: bool,
}

impl Approach {
    /// What a grasp's id says of its approach: nothing top-down, `-sideK` level, `-tiltK`
    /// through an axis.
    pub fn suffix(&self) -> String {
        match (self.side, self.tilted) {
            (0, _) => String::new(),
            (k, false) => format!("-side{k}"),
            (k, true) => format!("-tilt{k}"),
        }
    }
}

impl Approach {
    /// The rotation into the level frame, where this approach points down (−z).
    pub fn to_level(self) -> Rotation3<f64> {
        Rotation3::rotation_between(&self.direction, &-V3::z()).unwrap_or_else(|| {
            // Straight up: half a turn about x.
            Rotation3::from_axis_angle(&V3::x_axis(), std::f64::consts::PI)
        })
    }
}

/// The approaches `params` allow for the patches of one object: top-down (−z, the planning
/// frame's z being up, DESIGN.md §1), `side_approaches` level ones towards the object, the
/// first along the inward normal of its largest upright planar patch (a box is approached
/// square to a face), and `axis_tilts` each side of vertical through every lying convex
/// cylinder's axis; those outside the approach cone are left out. A cone of 0 fixes the
/// aperture plane: the one approach is `approach_axis`.
pub fn approaches(patches: &[SurfacePatch], params: &PlannerParams) -> Vec<Approach> {
    let up = V3::z();
    let axis = Unit::new_normalize(V3::from(params.approach_axis));
    if params.approach_cone == 0.0 {
        // A fixed plane: the approach is the axis itself, whatever the object offers.
        let level = axis.dot(&up).abs() < 1e-9;
        let top_down = axis.dot(&-up) > 1.0 - 1e-12;
        return vec![Approach {
            direction: axis,
            side: usize::from(!top_down),
            tilted: !top_down && !level,
        }];
    }
    let mut out = vec![Approach {
        direction: Unit::new_normalize(-up),
        side: 0,
        tilted: false,
    }];
    side_approaches(patches, params.side_approaches, &mut out);
    axis_tilts(patches, params.axis_tilts, &mut out);
    let cos = params.approach_cone.cos();
    out.retain(|a| a.direction.dot(&axis) >= cos - 1e-12);
    out
}

/// `n` level approaches around the object, the first facing the largest upright planar face
/// (or +x), evenly spaced.
fn side_approaches(patches: &[SurfacePatch], n: usize, out: &mut Vec<Approach>) {
    let up = V3::z();
    if n > 0 {
        let level = |v: V3| {
            let h = v - up * v.dot(&up);
            (h.norm() > 1e-6).then(|| h.normalize())
        };
        let reference = patches
            .iter()
            .filter(|p| !p.support && !p.wall && p.is_planar() && p.normal.dot(&up).abs() < 0.2)
            .max_by(|a, b| a.area.total_cmp(&b.area))
            .and_then(|p| level(-p.normal.into_inner()))
            .or_else(|| level(V3::x()))
            .or_else(|| level(V3::y()))
            .unwrap_or(V3::x());
        let across = up.cross(&reference);
        for k in 0..n {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            out.push(Approach {
                direction: Unit::new_normalize(reference * a.cos() + across * a.sin()),
                side: k + 1,
                tilted: false,
            });
        }
    }
}

/// For each lying cylinder's axis (once, however many patches show it), `m` tilts each side of
/// vertical of the planes through it.
fn axis_tilts(patches: &[SurfacePatch], m: usize, out: &mut Vec<Approach>) {
    let up = V3::z();
    if m > 0 {
        // Each lying axis once (two views' halves of one cylinder agree to a few degrees).
        let mut axes: Vec<V3> = Vec::new();
        for p in patches.iter().filter(|p| !p.support && !p.wall) {
            let Ok(Shape::Cylinder { axis, sense, .. }) = Shape::of(p) else {
                continue;
            };
            // Upright within 30°: its planes through the axis are (nearly) level ones.
            if sense < 0.0 || axis.dot(&up).abs() > 30f64.to_radians().sin() {
                continue;
            }
            let seen = axes
                .iter()
                .any(|a| a.dot(&axis).abs() > 5f64.to_radians().cos());
            if !seen {
                axes.push(axis.into_inner());
            }
        }
        for a in axes {
            // Level and normal to the axis; z_palm turns about the axis from −up towards it.
            let across = up.cross(&a).normalize();
            let down = -(up - a * a.dot(&up)).normalize();
            for k in 1..=m {
                let t = std::f64::consts::FRAC_PI_2 * k as f64 / (m + 1) as f64;
                for s in [1.0, -1.0] {
                    out.push(Approach {
                        direction: Unit::new_normalize(down * t.cos() + across * (s * t.sin())),
                        side: out.len(),
                        tilted: true,
                    });
                }
            }
        }
    }
}

/// A patch turned by `r` about the planning frame's origin.
pub fn rotate_patch(p: &SurfacePatch, r: &Rotation3<f64>) -> SurfacePatch {
    let surface = match &p.surface {
        Surface::Plane(pl) => {
            let n = r * V3::from(pl.normal);
            Surface::Plane(crate::surface::PlaneParams {
                normal: [n.x, n.y, n.z],
                offset: pl.offset,
            })
        }
        Surface::Quadric {
            class,
            coefficients,
            radius,
            convex,
        } => {
            // [p 1] Q [p 1]ᵀ = 0 with p = rᵀ p': Q' = Tᵀ Q T, T = [rᵀ 0; 0 1].
            let c = coefficients;
            let q = Matrix4::new(
                c[0],
                c[3] / 2.0,
                c[5] / 2.0,
                c[6] / 2.0,
                c[3] / 2.0,
                c[1],
                c[4] / 2.0,
                c[7] / 2.0,
                c[5] / 2.0,
                c[4] / 2.0,
                c[2],
                c[8] / 2.0,
                c[6] / 2.0,
                c[7] / 2.0,
                c[8] / 2.0,
                c[9],
            );
            let mut t = Matrix4::identity();
            t.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&r.inverse().into_inner());
            Surface::Quadric {
                class: *class,
                coefficients: implicit_coefficients(&(t.transpose() * q * t)),
                radius: *radius,
                convex: *convex,
            }
        }
    };
    SurfacePatch {
        surface,
        boundary: p.boundary.iter().map(|q| r * q).collect(),
        normal: Unit::new_normalize(r * p.normal.into_inner()),
        centroid: r * p.centroid,
        ..p.clone()
    }
}

/// A grasp planned in a level frame, turned back by `r` (that frame's inverse rotation): its
/// wrist pose and every contact's point, normal and fingertip path. Joint values are frame-free.
pub fn rotate_grasp(g: &mut PlannedGrasp, r: &Rotation3<f64>) {
    let q = UnitQuaternion::from_rotation_matrix(r);
    g.wrist_pose = Isometry3::from_parts(Default::default(), q) * g.wrist_pose;
    for c in &mut g.contacts {
        c.point = r * c.point;
        c.normal = r * c.normal;
        for p in &mut c.path {
            *p = r * *p;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::P3;
    use crate::surface::QuadricClass;

    #[test]
    fn a_turned_quadric_holds_the_turned_points() {
        // x² + y² − r² = 0: a cylinder about z, r = 0.03; turned a quarter about x, its axis is y.
        let r = 0.03;
        let mut c = [0.0; 10];
        c[0] = 1.0;
        c[1] = 1.0;
        c[9] = -r * r;
        let p = SurfacePatch::planar(
            7,
            0,
            vec![
                P3::new(r, 0.0, 0.0),
                P3::new(r, 0.01, 0.0),
                P3::new(r, 0.0, 0.01),
            ],
            V3::x(),
        )
        .unwrap();
        let p = SurfacePatch {
            surface: Surface::Quadric {
                class: QuadricClass::Cylinder,
                coefficients: c,
                radius: r,
                convex: true,
            },
            ..p
        };
        let turn = Rotation3::from_axis_angle(&V3::x_axis(), std::f64::consts::FRAC_PI_2);
        let Surface::Quadric {
            coefficients: q, ..
        } = rotate_patch(&p, &turn).surface
        else {
            panic!("still a quadric")
        };
        let f = |x: f64, y: f64, z: f64| {
            q[0] * x * x
                + q[1] * y * y
                + q[2] * z * z
                + q[3] * x * y
                + q[4] * y * z
                + q[5] * z * x
                + q[6] * x
                + q[7] * y
                + q[8] * z
                + q[9]
        };
        // By hand: (x, y, z) on the old cylinder goes to (x, −z, y); the new axis is y.
        for (x, y, z) in [(r, 0.0, 0.05), (0.0, r, -0.02), (r * 0.6, r * 0.8, 0.1)] {
            assert!(f(x, -z, y).abs() < 1e-12, "({x}, {y}, {z})");
        }
        assert!(f(0.0, 0.0, 0.0) < 0.0 && f(0.05, 0.0, 0.0) > 0.0);
    }

    #[test]
    fn side_approaches_face_the_largest_upright_face_and_keep_to_the_cone() {
        let face = SurfacePatch::planar(
            2,
            0,
            vec![
                P3::new(-0.02, -0.02, 0.0),
                P3::new(-0.02, 0.02, 0.0),
                P3::new(-0.02, 0.02, 0.1),
                P3::new(-0.02, -0.02, 0.1),
            ],
            -V3::x(),
        )
        .unwrap();
        let mut params = PlannerParams {
            side_approaches: 4,
            ..Default::default()
        };
        // A wall behind, larger than the face: not the object's, so not what it is squared to.
        let wall = SurfacePatch {
            wall: true,
            ..SurfacePatch::planar(
                3,
                0,
                vec![
                    P3::new(-0.3, 0.1, 0.0),
                    P3::new(0.3, 0.1, 0.0),
                    P3::new(0.3, 0.1, 0.3),
                    P3::new(-0.3, 0.1, 0.3),
                ],
                -V3::y(),
            )
            .unwrap()
        };
        let a = approaches(&[face.clone(), wall], &params);
        let dirs: Vec<V3> = a.iter().map(|a| a.direction.into_inner()).collect();
        // Top-down, then towards +x (into the −x face), +y, −x, −y.
        let want = [-V3::z(), V3::x(), V3::y(), -V3::x(), -V3::y()];
        assert_eq!(dirs.len(), 5);
        for (d, w) in dirs.iter().zip(want) {
            assert!((d - w).norm() < 1e-9, "{dirs:?}");
        }
        // Level frames point each approach down.
        for a in &a {
            assert!((a.to_level() * a.direction.into_inner() + V3::z()).norm() < 1e-9);
        }
        params.approach_axis = [1.0, 0.0, 0.0];
        params.approach_cone = 0.5;
        let a = approaches(&[face], &params);
        assert_eq!(a.len(), 1);
        assert_eq!(a[0].side, 1);
    }

    /// A cylinder patch of radius `r` about `axis` through `point` (its half facing `facing`).
    fn cylinder(point: P3, axis: V3, r: f64, facing: V3) -> SurfacePatch {
        // |w|² − (w·a)² − r² with w = p − point: expanded into the ten coefficients.
        let a = axis.normalize();
        let m = nalgebra::Matrix3::identity() - a * a.transpose();
        let l = -(m * point.coords);
        let c0 = point.coords.dot(&(m * point.coords)) - r * r;
        let c = [
            m[(0, 0)],
            m[(1, 1)],
            m[(2, 2)],
            2.0 * m[(0, 1)],
            2.0 * m[(1, 2)],
            2.0 * m[(0, 2)],
            2.0 * l.x,
            2.0 * l.y,
            2.0 * l.z,
            c0,
        ];
        let side = facing.normalize();
        let across = a.cross(&side).normalize();
        let at = |s: f64, t: f64| point + side * r * t.cos() + across * r * t.sin() + a * s;
        let p = SurfacePatch::planar(
            3,
            0,
            vec![
                at(-0.04, -0.5),
                at(0.04, -0.5),
                at(0.04, 0.5),
                at(-0.04, 0.5),
            ],
            side,
        )
        .unwrap();
        SurfacePatch {
            surface: Surface::Quadric {
                class: QuadricClass::Cylinder,
                coefficients: c,
                radius: r,
                convex: true,
            },
            centroid: at(0.0, 0.0),
            ..p
        }
    }

    #[test]
    fn axis_tilts_turn_the_aperture_plane_about_a_lying_cylinders_axis_only() {
        let r = 0.035;
        // Lying along (cos 20°, sin 20°, 0), seen from above.
        let axis = V3::new(20f64.to_radians().cos(), 20f64.to_radians().sin(), 0.0);
        let lying = cylinder(P3::new(0.0, 0.0, r), axis, r, V3::z());
        let mut params = PlannerParams {
            axis_tilts: 2,
            side_approaches: 0,
            ..Default::default()
        };
        let a = approaches(std::slice::from_ref(&lying), &params);
        // Top-down, then ±30° and ±60° from vertical, each normal to the axis.
        assert_eq!(a.len(), 5, "{a:?}");
        let mut tilts: Vec<f64> = Vec::new();
        for t in &a[1..] {
            let d = t.direction.into_inner();
            assert!(t.tilted && t.suffix().starts_with("-tilt"));
            assert!(d.dot(&axis).abs() < 1e-9, "{d:?}");
            assert!(d.z < 0.0);
            tilts.push((-d.z).acos().to_degrees());
        }
        tilts.sort_by(f64::total_cmp);
        for (t, want) in tilts.iter().zip([30.0, 30.0, 60.0, 60.0]) {
            assert!((t - want).abs() < 1e-6, "{tilts:?}");
        }
        // Both sides of vertical.
        let across = V3::z().cross(&axis);
        let signs: Vec<f64> = a[1..]
            .iter()
            .map(|t| t.direction.dot(&across).signum())
            .collect();
        assert_eq!(signs.iter().filter(|s| **s > 0.0).count(), 2);
        // An upright cylinder gets none (its planes through the axis are the side approaches').
        let upright = cylinder(P3::new(0.0, 0.0, 0.0), V3::z(), r, V3::x());
        assert_eq!(approaches(&[upright], &params).len(), 1);
        // The cone keeps only what is within it.
        params.approach_axis = a[1].direction.into_inner().into();
        params.approach_cone = 10f64.to_radians();
        let kept = approaches(&[lying], &params);
        assert_eq!(kept.len(), 1);
        assert!((kept[0].direction.into_inner() - a[1].direction.into_inner()).norm() < 1e-12);
    }

    #[test]
    fn a_cone_of_zero_fixes_the_approach_whatever_the_object_offers() {
        let fixed = |axis: [f64; 3]| {
            let params = PlannerParams {
                side_approaches: 4,
                approach_axis: axis,
                approach_cone: 0.0,
                ..Default::default()
            };
            approaches(&[], &params)
        };
        let a = fixed([2.0, 0.0, 0.0]);
        assert_eq!(a.len(), 1);
        assert!((a[0].direction.into_inner() - V3::x()).norm() < 1e-12);
        assert_eq!(a[0].suffix(), "-side1");
        assert_eq!(fixed([0.0, 0.0, -1.0])[0].suffix(), "");
        assert_eq!(fixed([1.0, 0.0, -1.0])[0].suffix(), "-tilt1");
    }
}
