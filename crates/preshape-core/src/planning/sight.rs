//! What the views saw through: a point is known free where some view's ray reached past it to
//! a measured surface. The hand may not move through space that every view judging it saw
//! only behind a surface: under a shelf seen from below, the shelf board is measured at its two
//! edges only, and a hand approaching from above would pass through the board unseen.
//!
//! Only organized views say this (their pixels are rays); an unorganized cloud says nothing. A
//! ray with no return says nothing either (the sensor's range may end before the table behind
//! an object, and a ray grazing a silhouette returns nothing), nor does a view whose grid does
//! not hold the point: such points are not judged, as before.

use crate::geometry::P3;
use crate::segmentation::{DepthGrid, Projection};
use nalgebra::{Isometry3, Rotation3};
use std::sync::Arc;

/// The views' depth grids with the planning frame → sensor frame transforms.
#[derive(Debug, Clone, Default)]
pub struct Sight {
    grids: Arc<Vec<DepthGrid>>,
    to_sensor: Vec<Isometry3<f64>>,
}

/// What the views say of a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seen {
    /// Some view saw past it.
    Free,
    /// Some view saw it behind a surface, and none saw past it.
    Hidden,
    /// No view saw a surface along the rays near it (or no view's grid holds it, or no view is
    /// organized).
    Unjudged,
}

impl Sight {
    /// The grids of the views, each with its sensor pose in the planning frame.
    pub fn new(views: Vec<(DepthGrid, Isometry3<f64>)>) -> Sight {
        let to_sensor = views.iter().map(|(_, pose)| pose.inverse()).collect();
        Sight {
            grids: Arc::new(views.into_iter().map(|(g, _)| g).collect()),
            to_sensor,
        }
    }

    /// No views: every point unjudged.
    pub fn is_empty(&self) -> bool {
        self.grids.is_empty()
    }

    /// The same views seen from a frame rotated by `r` (points given in `r · frame`).
    pub fn rotated(&self, r: &Rotation3<f64>) -> Sight {
        let back = Isometry3::from_parts(Default::default(), r.inverse().into());
        Sight {
            grids: self.grids.clone(),
            to_sensor: self.to_sensor.iter().map(|t| t * back).collect(),
        }
    }

    /// What the views say of `q` (planning frame).
    pub fn of(&self, q: &P3) -> Seen {
        self.judge(q, None)
    }

    /// What the views say of `q` when the surfaces where `through` holds (planning frame) are
    /// taken to hide nothing beyond them: a box's own seen faces, behind which the box
    /// hypothesis (`objects.hidden_faces`) puts the box and free space past its unseen sides.
    /// Every other surface hides what is behind it as in [`Sight::of`].
    pub fn of_beyond(&self, q: &P3, through: &dyn Fn(&P3) -> bool) -> Seen {
        self.judge(q, Some(through))
    }

    fn judge(&self, q: &P3, through: Option<&dyn Fn(&P3) -> bool>) -> Seen {
        let mut judged = false;
        for (g, t) in self.grids.iter().zip(&self.to_sensor) {
            let s = t * q;
            let Some((col, row)) = pixel(g, &s) else {
                continue;
            };
            // A return's depth; a surface `through` holds for hides nothing: infinitely deep.
            let depth_at = |c: usize, r: usize| {
                let d = g.depth()[r * g.width() + c];
                let seen_through = |f: &dyn Fn(&P3) -> bool| {
                    d <= s.z && f(&(t.inverse() * sensor_point(g, c, r, d)))
                };
                match d.is_finite() {
                    false => None,
                    true if through.is_some_and(seen_through) => Some(f64::INFINITY),
                    true => Some(d),
                }
            };
            // Most points are decided by their own ray.
            if depth_at(col, row).is_some_and(|d| s.z < d) {
                return Seen::Free;
            }
            // The rays around it: a ray that grazed a silhouette has no return, its neighbours
            // do. No return at all says nothing (the ray may have gone past the sensor's range).
            let mut depths = around(g, col, row)
                .filter_map(|(c, r)| depth_at(c, r))
                .peekable();
            if depths.peek().is_none() {
                continue;
            }
            if depths.any(|d| s.z < d) {
                return Seen::Free;
            }
            judged = true;
        }
        match judged {
            true => Seen::Hidden,
            false => Seen::Unjudged,
        }
    }
}

/// How many pixels each side of a point's own the rays around it reach.
const AROUND: usize = 2;

/// The pixels (col, row) within [`AROUND`] of (col, row).
fn around(g: &DepthGrid, col: usize, row: usize) -> impl Iterator<Item = (usize, usize)> {
    let (w, h) = (g.width(), g.height());
    let cols = col.saturating_sub(AROUND)..(col + AROUND + 1).min(w);
    let rows = row.saturating_sub(AROUND)..(row + AROUND + 1).min(h);
    rows.flat_map(move |r| cols.clone().map(move |c| (c, r)))
}

/// The sensor-frame point pixel (col, row) measured at depth `d`.
fn sensor_point(g: &DepthGrid, col: usize, row: usize, d: f64) -> P3 {
    let (c, r) = (col as f64, row as f64);
    match g.projection() {
        Projection::Orthographic { spacing, x0, y0 } => {
            P3::new(x0 + c * spacing, y0 + r * spacing, d)
        }
        Projection::Pinhole { fx, fy, cx, cy } => P3::new((c - cx) * d / fx, (r - cy) * d / fy, d),
    }
}

/// The pixel (column, row) whose ray passes nearest the sensor-frame point `s`, if the grid
/// holds it.
fn pixel(g: &DepthGrid, s: &P3) -> Option<(usize, usize)> {
    let (col, row) = match g.projection() {
        Projection::Orthographic { spacing, x0, y0 } => {
            ((s.x - x0) / spacing, (s.y - y0) / spacing)
        }
        Projection::Pinhole { fx, fy, cx, cy } => {
            if s.z <= 0.0 {
                return None;
            }
            (fx * s.x / s.z + cx, fy * s.y / s.z + cy)
        }
    };
    let (col, row) = (col.round(), row.round());
    let inside = col >= 0.0 && row >= 0.0 && col < g.width() as f64 && row < g.height() as f64;
    inside.then_some((col as usize, row as usize))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 × 10 orthographic grid at 1 cm, pixel (0, 0) at sensor (0, 0), a wall at depth 0.5 m
    /// in columns 0–6 and no return in columns 7–9; the sensor at the origin of the planning
    /// frame.
    fn wall() -> Sight {
        let depth = (0..100)
            .map(|k| if k % 10 < 7 { 0.5 } else { f64::NAN })
            .collect();
        let g = DepthGrid::new(10, 10, 0.01, 0.0, 0.0, depth);
        Sight::new(vec![(g, Isometry3::identity())])
    }

    #[test]
    fn in_front_of_a_seen_surface_is_free_behind_it_hidden_and_without_returns_unjudged() {
        let s = wall();
        assert_eq!(s.of(&P3::new(0.02, 0.03, 0.4)), Seen::Free);
        assert_eq!(s.of(&P3::new(0.02, 0.03, 0.6)), Seen::Hidden);
        // Behind the wall's edge, two pixels into the rays with no return: the wall's rays
        // around it judge it.
        assert_eq!(s.of(&P3::new(0.08, 0.03, 0.6)), Seen::Hidden);
        assert_eq!(
            s.of(&P3::new(0.09, 0.03, 0.6)),
            Seen::Unjudged,
            "no return around"
        );
        assert_eq!(
            s.of(&P3::new(0.2, 0.03, 0.4)),
            Seen::Unjudged,
            "outside the grid"
        );
        assert_eq!(Sight::default().of(&P3::new(0.0, 0.0, 0.0)), Seen::Unjudged);
    }

    #[test]
    fn a_surface_seen_through_hides_nothing_and_the_rest_of_the_wall_still_does() {
        // The wall's columns 0–2 (x < 0.025) are the object's own face; behind them is free.
        let s = wall();
        let own = |p: &P3| p.x < 0.025;
        assert_eq!(s.of_beyond(&P3::new(0.02, 0.03, 0.6), &own), Seen::Free);
        assert_eq!(s.of(&P3::new(0.02, 0.03, 0.6)), Seen::Hidden);
        // Column 5: its own ray and those within two columns (3–7) meet the rest of the wall.
        assert_eq!(s.of_beyond(&P3::new(0.05, 0.03, 0.6), &own), Seen::Hidden);
        // In front of the wall, free either way.
        assert_eq!(s.of_beyond(&P3::new(0.05, 0.03, 0.4), &own), Seen::Free);
    }

    #[test]
    fn a_second_view_that_sees_past_frees_what_the_first_saw_behind() {
        // The second sensor looks along −z from z = 1 m (rotated 180° about x), so the point
        // at z = 0.6 is 0.4 m in front of it and its wall at depth 0.5 is beyond.
        let g = DepthGrid::new(10, 10, 0.01, 0.0, -0.1, vec![0.5; 100]);
        let flip = Isometry3::new(
            nalgebra::Vector3::new(0.0, 0.0, 1.0),
            nalgebra::Vector3::x() * std::f64::consts::PI,
        );
        let first = wall();
        let both = Sight::new(vec![
            (first.grids[0].clone(), Isometry3::identity()),
            (g, flip),
        ]);
        assert_eq!(both.of(&P3::new(0.02, 0.03, 0.6)), Seen::Free);
        // Rotated: the same point given in the rotated frame is judged the same.
        let r = Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), 0.7);
        let q = r * P3::new(0.02, 0.03, 0.6);
        assert_eq!(both.rotated(&r).of(&q), Seen::Free);
        assert_eq!(first.rotated(&r).of(&q), Seen::Hidden);
    }

    #[test]
    fn a_pinhole_pixel_is_found_by_projection() {
        // fx = fy = 100, principal point (5, 5): the point (0.01, −0.02, 0.5) is at pixel
        // (5 + 2, 5 − 4) = (7, 1).
        let mut depth = vec![f64::NAN; 100];
        depth[17] = 0.8;
        let projection = Projection::Pinhole {
            fx: 100.0,
            fy: 100.0,
            cx: 5.0,
            cy: 5.0,
        };
        let g = DepthGrid::with_projection(10, 10, projection, depth);
        let s = Sight::new(vec![(g, Isometry3::identity())]);
        assert_eq!(s.of(&P3::new(0.01, -0.02, 0.5)), Seen::Free);
        assert_eq!(s.of(&P3::new(0.01, -0.02, 0.9)), Seen::Hidden);
        assert_eq!(
            s.of(&P3::new(0.0, 0.0, -0.5)),
            Seen::Unjudged,
            "behind the camera"
        );
    }
}
