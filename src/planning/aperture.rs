//! Aperture planes other than the support's (the paper's "further work will also examine the
//! choice of aperture plane"). Every stage plans in a frame whose z is normal to the aperture
//! plane, with the palm moving down it; a side approach is planned in a level frame: the
//! scene turned so that the approach points down, planned as a top-down one, and the grasps
//! turned back. So features, preshape, fitting, the height band (now the offset along the
//! approach), verification, the collision checks against the support and everything measured,
//! and μ all work in the chosen plane unchanged.

use crate::geometry::V3;
use crate::planning::planner::PlannedGrasp;
use crate::surface::{implicit_coefficients, Surface, SurfacePatch};
use crate::PlannerParams;
use nalgebra::{Isometry3, Matrix4, Rotation3, Unit, UnitQuaternion};

/// An approach: the direction the palm moves (z_palm), planning frame, and whether it is a
/// side approach (not the support's top-down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Approach {
    /// Unit direction the palm moves.
    pub direction: Unit<V3>,
    /// 0: top-down; k ≥ 1: the k-th side approach.
    pub side: usize,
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
/// frame's z being up, DESIGN.md §1), and `side_approaches` level ones towards the object, the
/// first along the inward normal of its largest upright planar patch (a box is approached
/// square to a face); those outside the approach cone are left out.
pub fn approaches(patches: &[SurfacePatch], params: &PlannerParams) -> Vec<Approach> {
    let up = V3::z();
    let mut out = vec![Approach {
        direction: Unit::new_normalize(-up),
        side: 0,
    }];
    let n = params.side_approaches;
    if n > 0 {
        let level = |v: V3| {
            let h = v - up * v.dot(&up);
            (h.norm() > 1e-6).then(|| h.normalize())
        };
        let reference = patches
            .iter()
            .filter(|p| !p.support && p.is_planar() && p.normal.dot(&up).abs() < 0.2)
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
            });
        }
    }
    let axis = Unit::new_normalize(V3::from(params.approach_axis));
    let cos = params.approach_cone.cos();
    out.retain(|a| a.direction.dot(&axis) >= cos - 1e-12);
    out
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
        let a = approaches(std::slice::from_ref(&face), &params);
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
}
