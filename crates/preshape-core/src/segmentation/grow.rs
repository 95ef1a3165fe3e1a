//! Region growing under a surface model, and the variable-order choice of that model (paper
//! §2.1): a plane first, a quadric when the plane does not explain the points.

use super::derivatives::{Noise, Normals};
use super::fit::{fit_cylinder, fit_graph, fit_plane_facing, fit_sphere, rms, Model, P};
use super::grid::DepthGrid;
use super::{fit, SegmentationParams};
use nalgebra::Vector3;

/// Whether a quadric's residual is clearly below a plane's on the same points: on a plane both
/// fit the noise alike; on a curved surface the plane leaves the sagitta.
pub(super) fn prefers_quadric(plane_rms: f64, quadric_rms: f64) -> bool {
    quadric_rms < 0.9 * plane_rms
}

/// A curved surface for points a graph quadric (`quad`, residual `quad_rms`) explains better
/// than a plane: a cylinder or a sphere when one fits within `limit` (the better of the two: a
/// strip of a sphere also passes for a cylinder, and vice versa), else the graph quadric. The
/// one rule growth and the finished patch both use.
pub(super) fn curved_model(
    pts: &[P],
    normals: &[Vector3<f64>],
    quad: Model,
    quad_rms: f64,
    tau: f64,
) -> (Model, f64) {
    let limit = curved_limit(quad_rms, tau);
    let c = fit::centroid(pts);
    let n_c = quad.normal(&[c.x, c.y, c.z]);
    let cyl = fit_cylinder(pts, normals).filter(|cy| cy.rms <= limit);
    let sph = fit_sphere(pts).filter(|sp| sp.rms <= limit);
    // +1 where the points bulge towards the quadric's normal at their centroid (convex).
    let sense = |from_axis: Vector3<f64>| f64::from(from_axis.dot(&n_c) > 0.0) * 2.0 - 1.0;
    match (cyl, sph) {
        (Some(cy), s) if s.as_ref().is_none_or(|s| cy.rms <= s.rms) => {
            let foot = cy.point + cy.axis * (c - cy.point).dot(&cy.axis);
            let m = Model::Cylinder {
                axis: cy.axis,
                point: cy.point,
                r: cy.radius,
                sense: sense(c - foot),
            };
            (m, cy.rms)
        }
        (_, Some(sp)) => {
            let m = Model::Sphere {
                centre: sp.centre,
                r: sp.radius,
                sense: sense(c - sp.centre),
            };
            (m, sp.rms)
        }
        _ => (quad, quad_rms),
    }
}

/// The residual a cylinder or sphere may leave and still be taken for the points: the growth
/// tolerance τ that admitted them, or the graph quadric's own residual where that is larger.
/// (Growth used to take 1.5 × the quadric's residual or τ/2, the finished patch this rule; this
/// one leaves every test view's labels and patch classes as they were, the other turned a
/// mug's concave cylinder into a general quadric.)
fn curved_limit(quad_rms: f64, tau: f64) -> f64 {
    tau.max(quad_rms)
}

/// Region growing's residual tolerance: so many noise σ at the point's depth.
#[derive(Debug, Clone, Copy)]
pub(super) struct Tolerance {
    pub sigmas: f64,
    pub noise: Noise,
}

impl Tolerance {
    #[inline(always)]
    pub fn at(&self, z: f64) -> f64 {
        self.sigmas * self.noise.sigma(z)
    }
}

/// Region growing over one view: each seed's model grown over unclaimed pixels and refitted.
pub(super) struct Grower<'a> {
    g: &'a DepthGrid,
    d: &'a Normals,
    /// Each pixel's region (0: unclaimed); regions index `models`.
    pub(super) region: Vec<u32>,
    /// Index 0 unused.
    pub(super) models: Vec<Model>,
    stamp: Vec<u32>,
    mark: u32,
    /// Growth's tolerance at depth z is `tau.at(z)`.
    tau: Tolerance,
    params: &'a SegmentationParams,
}

impl<'a> Grower<'a> {
    pub(super) fn new(
        g: &'a DepthGrid,
        d: &'a Normals,
        tau: Tolerance,
        params: &'a SegmentationParams,
    ) -> Self {
        let n = g.width() * g.height();
        Grower {
            g,
            d,
            region: vec![0; n],
            models: vec![Model::Plane {
                n: Vector3::z(),
                d: 0.0,
            }],
            stamp: vec![0; n],
            mark: 0,
            tau,
            params,
        }
    }

    /// Variable order: a plane, unless a graph quadric explains the points clearly better; a
    /// curved region that is a cylinder or a sphere then grows under that surface, whose
    /// geometric residual holds up to the silhouette where a graph quadric's cannot.
    fn fit(&self, pix: &[usize]) -> Option<Model> {
        // Model choice during growth needs no more than a few thousand points; the patch is
        // refitted on all of them at the end.
        let stride = pix.len().div_ceil(3000).max(1);
        let pix: Vec<usize> = pix.iter().copied().step_by(stride).collect();
        let pts: Vec<P> = pix.iter().map(|&k| self.g.point(k)).collect();
        let plane = fit_plane_facing(&pts, self.g)?;
        if pts.len() < 50 {
            return Some(plane);
        }
        let Some(quad) = fit_graph(&pts) else {
            return Some(plane);
        };
        let quad_rms = rms(&quad, &pts);
        if !prefers_quadric(rms(&plane, &pts), quad_rms) {
            return Some(plane);
        }
        let normals: Vec<Vector3<f64>> = pix
            .iter()
            .filter_map(|&k| self.d.normal(k))
            .map(Vector3::from)
            .collect();
        let tau = self.tau.at(fit::centroid(&pts).z);
        Some(curved_model(&pts, &normals, quad, quad_rms, tau).0)
    }

    /// Grows from `seed` under `model` over unclaimed pixels; returns the region.
    fn grow(&mut self, seed: &[usize], model: &Model) -> Vec<usize> {
        self.mark += 1;
        let mark = self.mark;
        let tol = match model {
            Model::Plane { .. } => self.params.plane_normal_tolerance,
            _ => self.params.quadric_normal_tolerance,
        }
        .cos();
        let lat = self.g.lattice();
        let (g, d, region, tau) = (self.g, self.d, &self.region, self.tau);
        let accepts = |k: usize| -> bool {
            if region[k] != 0 || !g.valid(k) {
                return false;
            }
            let p = g.point(k);
            model.admits(&p, &g.ray(&p), tau.at(p[2]), d.raw(k), tol)
        };
        let mut out = Vec::new();
        for &k in seed {
            if self.stamp[k] != mark && accepts(k) {
                self.stamp[k] = mark;
                out.push(k);
            }
        }
        let mut i = 0;
        while i < out.len() {
            let k = out[i];
            i += 1;
            for q in lat.neighbours4(k) {
                if self.stamp[q] != mark && accepts(q) {
                    self.stamp[q] = mark;
                    out.push(q);
                }
            }
        }
        out
    }

    /// Grows every seed that is still mostly unclaimed, refitting until the region settles, and
    /// keeps the regions of at least `min_seed` pixels.
    pub(super) fn grow_all(&mut self, seeds: &[Vec<usize>]) {
        let (min_seed, tau) = (self.params.min_seed, self.tau);
        for seed in seeds {
            // A seed may hold pixels without a return whose derivatives came from filled holes.
            let free: Vec<usize> = seed
                .iter()
                .copied()
                .filter(|&k| self.region[k] == 0 && self.g.valid(k))
                .collect();
            if free.len() * 2 < seed.len() || free.len() < min_seed {
                continue;
            }
            let Some(mut model) = self.fit(&free) else {
                continue;
            };
            let mut reg = Vec::new();
            for _ in 0..5 {
                let next = self.grow(&free, &model);
                if next.len() < min_seed {
                    break;
                }
                let changed = next.len().abs_diff(reg.len()) * 50 > next.len();
                reg = next;
                let Some(m) = self.fit(&reg) else {
                    break;
                };
                // A refit that moves the surface by under a tenth of the tolerance anywhere on
                // the region would grow the same region again.
                let step = reg.len().div_ceil(200).max(1);
                let moved = reg.iter().step_by(step).any(|&k| {
                    let p = self.g.point(k);
                    let ray = self.g.ray(&p);
                    (m.depth_residual(&p, &ray) - model.depth_residual(&p, &ray)).abs()
                        > 0.1 * tau.at(p[2])
                });
                model = m;
                if !changed || !moved {
                    break;
                }
            }
            if reg.len() < min_seed {
                continue;
            }
            let id = self.models.len() as u32;
            for &k in &reg {
                self.region[k] = id;
            }
            self.models.push(model);
        }
    }
}
