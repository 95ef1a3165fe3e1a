//! The space an object's patches span above the support: their outline seen along the
//! support's normal (a convex hull) from just above the support up to their highest point.
//! Under the box hypothesis (`objects.hidden_faces`) the object's own seen faces hide only the
//! object and free space behind it; a surface outside its extent (a shelf board, another
//! object) still hides what is behind it (`verification.rs`, the seen-space check).

use crate::geometry::{convex_hull_2d, point_in_polygon_2d, Plane, PlaneBasis, P2, P3};
use crate::surface::SurfacePatch;

/// An object's outline over the support and its height above it.
#[derive(Debug, Clone)]
pub struct Extent {
    support: Plane,
    basis: PlaneBasis,
    outline: Vec<P2>,
    top: f64,
}

/// Points this near the support are the support's, not the object's, m.
const ABOVE_SUPPORT: f64 = 0.002;

impl Extent {
    /// The extent of `patches`' boundaries (the support and walls left out) over `support`;
    /// `None` when they outline no area.
    pub fn of<'a>(
        patches: impl Iterator<Item = &'a SurfacePatch>,
        support: &Plane,
    ) -> Option<Extent> {
        let basis = PlaneBasis::new(support.project(&P3::origin()), &support.normal);
        let mut top = f64::NEG_INFINITY;
        let mut uv = Vec::new();
        for p in patches.filter(|p| !p.support && !p.wall) {
            for q in &p.boundary {
                top = top.max(support.signed_distance(q));
                let w = basis.to_2d(q);
                uv.push([w.x, w.y]);
            }
        }
        let outline: Vec<P2> = convex_hull_2d(&mut uv).into_iter().map(P2::from).collect();
        (outline.len() >= 3).then_some(Extent {
            support: *support,
            basis,
            outline,
            top,
        })
    }

    /// Whether `p` is within `margin` of the extent (and not on the support).
    pub fn holds(&self, p: &P3, margin: f64) -> bool {
        let h = self.support.signed_distance(p);
        h > ABOVE_SUPPORT
            && h <= self.top + margin
            && point_in_polygon_2d(&self.basis.to_2d(p), &self.outline, margin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::V3;
    use nalgebra::Unit;

    /// A planar patch with this boundary and outward normal.
    fn patch(pts: Vec<P3>, outward: V3) -> SurfacePatch {
        SurfacePatch::planar(1, 0, pts, outward).unwrap()
    }

    #[test]
    fn a_box_top_and_side_span_the_box_and_nothing_above_or_beside_it() {
        // A 40 × 60 mm box 80 mm tall on the table z = 0: its top and its x = 0.02 side.
        let table = Plane::through(&P3::origin(), Unit::new_normalize(V3::z()));
        let top = patch(
            vec![
                P3::new(-0.02, -0.03, 0.08),
                P3::new(0.02, -0.03, 0.08),
                P3::new(0.02, 0.03, 0.08),
                P3::new(-0.02, 0.03, 0.08),
            ],
            V3::z(),
        );
        let side = patch(
            vec![
                P3::new(0.02, -0.03, 0.0),
                P3::new(0.02, 0.03, 0.0),
                P3::new(0.02, 0.03, 0.08),
                P3::new(0.02, -0.03, 0.08),
            ],
            V3::x(),
        );
        let e = Extent::of([&top, &side].into_iter(), &table).unwrap();
        assert!(e.holds(&P3::new(0.0, 0.0, 0.04), 0.0));
        assert!(
            e.holds(&P3::new(0.0215, 0.0, 0.04), 0.002),
            "within the margin"
        );
        assert!(!e.holds(&P3::new(0.025, 0.0, 0.04), 0.002), "beside it");
        assert!(
            !e.holds(&P3::new(0.0, 0.0, 0.09), 0.002),
            "a shelf above it"
        );
        assert!(
            !e.holds(&P3::new(0.0, 0.0, 0.001), 0.002),
            "the table under it"
        );
        assert!(Extent::of(std::iter::empty(), &table).is_none());
    }
}
