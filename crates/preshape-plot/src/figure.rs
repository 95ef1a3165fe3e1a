//! A grasp's figure as the paper draws it: patch boundaries (the grasp's features filled), the
//! hand at its preshape, and each fingertip's trajectory to its contact, as shapes in the
//! planning frame.

use nalgebra::{Isometry3, Translation3};
use preshape_core::geometry::{P3, V3};
use preshape_core::hand::{Closure, Strategy};
use preshape_core::hand::{Digit, HandModel};
use preshape_core::planning::failure::{Failure, MissKind};
use preshape_core::planning::planner::PlannedGrasp;
use preshape_core::planning::verification::DigitContact;
use preshape_core::surface::SurfacePatch;

/// The widest image drawn, pixels: a PNG's pixels are held in memory (8192 × 3700 × 4 bytes,
/// 120 MB).
pub const MAX_WIDTH: u32 = 8192;

/// Something drawn, in planning-frame coordinates.
#[derive(Debug, Clone)]
pub(crate) enum Shape {
    Polygon {
        points: Vec<P3>,
        stroke: &'static str,
        fill: &'static str,
    },
    Line {
        points: Vec<P3>,
        stroke: &'static str,
        width: f64,
        dashed: bool,
    },
    /// A circle of `radius` metres (a joint, a fingertip sphere, a contact).
    Circle {
        centre: P3,
        radius: f64,
        stroke: &'static str,
        fill: &'static str,
    },
}

/// A grasp drawing: shapes in 3-D, a title and lines of notes under the views.
#[derive(Debug, Clone)]
pub struct Figure {
    pub(crate) shapes: Vec<Shape>,
    /// Drawn above the views.
    pub title: String,
    /// Lines of text under the views.
    pub notes: Vec<String>,
}

pub(crate) const LEGEND: &str = "links as lines, joints and fingertips as circles, the palm box dashed; blue: fingertip paths to the contacts (dots); orange: aperture plane, approach";
pub(crate) const TABLE_FILL: &str = "#f2f2f2";
pub(crate) const FEATURE_FILL: &str = "#cfe2f3";
pub(crate) const PATCH_STROKE: &str = "#4d4d4d";
pub(crate) const HAND: &str = "#1a1a1a";
pub(crate) const REACHED: &str = "#1f77b4";
pub(crate) const MISSED: &str = "#d62728";
pub(crate) const APPROACH: &str = "#e08000";

/// The collision model's palm box, dashed: its two faces parallel to the palm and the edges
/// between them.
fn palm_box_shapes(hand: &HandModel, wrist: &Isometry3<f64>) -> Vec<Shape> {
    let (lo, hi) = (hand.palm_box_min, hand.palm_box_max);
    let corner = |x: f64, y: f64, z: f64| wrist * P3::new(x, y, z);
    let face = |z: f64| {
        vec![
            corner(lo[0], lo[1], z),
            corner(hi[0], lo[1], z),
            corner(hi[0], hi[1], z),
            corner(lo[0], hi[1], z),
            corner(lo[0], lo[1], z),
        ]
    };
    let dashed = |points: Vec<P3>| Shape::Line {
        points,
        stroke: HAND,
        width: 1.0,
        dashed: true,
    };
    let mut v = vec![dashed(face(lo[2])), dashed(face(hi[2]))];
    for (x, y) in [
        (lo[0], lo[1]),
        (hi[0], lo[1]),
        (hi[0], hi[1]),
        (lo[0], hi[1]),
    ] {
        v.push(dashed(vec![corner(x, y, lo[2]), corner(x, y, hi[2])]));
    }
    v
}

/// The hand's links, joints and fingertips at `posture`-like joints through `wrist`, and the
/// palm box of its collision model.
fn hand_shapes(
    hand: &HandModel,
    wrist: &Isometry3<f64>,
    joints: impl Fn(Digit) -> preshape_core::hand::DigitJoints,
    abduction: f64,
) -> Vec<Shape> {
    let mut v = palm_box_shapes(hand, wrist);
    let bases: Vec<P3> = Digit::ALL.iter().map(|d| wrist * hand.base(*d)).collect();
    v.push(Shape::Line {
        points: vec![bases[0], bases[1], bases[2], bases[0]],
        stroke: HAND,
        width: 2.0,
        dashed: false,
    });
    for d in Digit::ALL {
        let pts = hand
            .digit_points(d, &joints(d), abduction)
            .map(|p| wrist * p);
        v.push(Shape::Line {
            points: pts.to_vec(),
            stroke: HAND,
            width: 2.0,
            dashed: false,
        });
        for p in &pts[..3] {
            v.push(Shape::Circle {
                centre: *p,
                radius: 0.003,
                stroke: HAND,
                fill: "white",
            });
        }
        v.push(Shape::Circle {
            centre: pts[3],
            radius: hand.fingertip_radius,
            stroke: HAND,
            fill: "none",
        });
    }
    v
}

impl Figure {
    /// `grasp` on `patches` at its preshape, with its own trajectories to the contacts.
    pub fn grasp(patches: &[SurfacePatch], grasp: &PlannedGrasp, hand: &HandModel) -> Figure {
        let mut f = Figure::at_preshape(patches, grasp, hand, &grasp.wrist_pose);
        for c in &grasp.contacts {
            f.shapes.push(Shape::Line {
                points: c.path.clone(),
                stroke: REACHED,
                width: 2.0,
                dashed: false,
            });
            if let Some(tip) = c.path.last() {
                f.shapes.push(Shape::Circle {
                    centre: *tip,
                    radius: hand.fingertip_radius,
                    stroke: REACHED,
                    fill: "none",
                });
            }
            f.shapes.push(Shape::Circle {
                centre: c.point,
                radius: 0.0015,
                stroke: REACHED,
                fill: REACHED,
            });
        }
        f.aperture_and_approach(grasp);
        let z = grasp.approach();
        let kinds: Vec<String> = grasp
            .contacts
            .iter()
            .map(|c| format!("{}: {:?}", c.digit, c.kind).to_lowercase())
            .collect();
        f.title = format!(
            "{} ({}): aperture {:.1} mm, abduction {:.1}°, μ = {:.3}",
            grasp.id,
            strategy_name(grasp.strategy),
            grasp.aperture * 1e3,
            grasp.abduction.to_degrees(),
            grasp.min_friction_coefficient
        );
        f.notes.push(LEGEND.into());
        let how = if z.z < -0.999 {
            "top-down"
        } else if z.z.abs() < 1e-6 {
            "from the side"
        } else {
            "tilted"
        };
        f.notes.push(format!(
            "approach {how}: z_palm ({:.2}, {:.2}, {:.2}), the aperture plane normal to it",
            z.x, z.y, z.z
        ));
        f.notes.push(format!(
            "contacts {}; travel {}",
            kinds.join(", "),
            grasp
                .contacts
                .iter()
                .map(|c| format!("{:.1}", c.travel * 1e3))
                .collect::<Vec<_>>()
                .join(" / ")
                + " mm"
        ));
        f
    }

    /// The aperture plane (normal to z_palm, through the contacts), 100 mm across, and the
    /// approach: the last 60 mm of the palm's way in along z_palm.
    fn aperture_and_approach(&mut self, grasp: &PlannedGrasp) {
        let r = grasp.wrist_pose.rotation;
        let (x, y, z) = (r * V3::x(), r * V3::y(), grasp.approach());
        let centre = grasp.contact_centroid();
        let half = 0.05;
        self.shapes.push(Shape::Polygon {
            points: [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .iter()
                .map(|(a, b)| centre + x * (a * half) + y * (b * half))
                .collect(),
            stroke: APPROACH,
            fill: "none",
        });
        let wrist = P3::from(grasp.wrist_pose.translation.vector);
        self.shapes.push(Shape::Line {
            points: vec![wrist - z * 0.06, wrist],
            stroke: APPROACH,
            width: 1.5,
            dashed: true,
        });
    }

    /// The paper's Figure 4(d): `grasp`'s preshape and wrist pose, closed along `by`'s
    /// trajectories instead. `each` is every digit's sweep at the fitted wrist pose
    /// ([`preshape_core::planning::planner::reclose_each`]): a reached contact ends its curve; a digit that misses
    /// has its whole trajectory drawn, in red. `outcome` is the verdict with height shifts.
    pub fn reclosed(
        patches: &[SurfacePatch],
        grasp: &PlannedGrasp,
        hand: &HandModel,
        by: Strategy,
        each: &[Result<DigitContact, MissKind>; 3],
        outcome: &Result<preshape_core::planning::verification::Verified, Failure>,
    ) -> Figure {
        // The sweep starts from the fitted wrist pose, before the grasp's own height shift.
        let fitted = Translation3::new(0.0, 0.0, -grasp.height_shift) * grasp.wrist_pose;
        let mut f = Figure::at_preshape(patches, grasp, hand, &fitted);
        let mut digits = Vec::new();
        for (d, r) in Digit::ALL.into_iter().zip(each) {
            match r {
                Ok(c) => {
                    f.shapes.push(Shape::Line {
                        points: c.path.clone(),
                        stroke: REACHED,
                        width: 2.0,
                        dashed: true,
                    });
                    f.shapes.push(Shape::Circle {
                        centre: c.point,
                        radius: 0.0015,
                        stroke: REACHED,
                        fill: REACHED,
                    });
                    digits.push(format!("{d} reaches"));
                }
                Err(kind) => {
                    if let Ok(closure) = Closure::new(grasp.preshape, by) {
                        let (q0, q1) = closure.closure_range();
                        let path: Vec<P3> = (0..=48)
                            .map(|k| {
                                let q = q0 + (q1 - q0) * k as f64 / 48.0;
                                fitted * hand.fingertip(d, &closure.joints_at(q), grasp.abduction)
                            })
                            .collect();
                        f.shapes.push(Shape::Line {
                            points: path,
                            stroke: MISSED,
                            width: 2.0,
                            dashed: true,
                        });
                    }
                    digits.push(format!("{d} {}", kind.describe().trim_start_matches("it ")));
                }
            }
        }
        f.title = format!(
            "{}'s preshape closed along {} trajectories ({})",
            grasp.id,
            by.name(),
            match by {
                Strategy::P1 => "the proximal joint",
                Strategy::P2 => "the middle and distal joints",
            }
        );
        f.notes.push(
            "dashed: fingertip trajectories to contact (blue) or to the end of closure (red: misses)"
                .into(),
        );
        f.notes
            .push(format!("at the fitted wrist pose: {}", digits.join("; ")));
        f.notes.push(match outcome {
            Ok(v) => format!(
                "{} trajectories reach every feature (height shift {:.0} mm)",
                by.name(),
                v.height_shift * 1e3
            ),
            Err(e) => format!("verdict: {e}"),
        });
        f
    }

    /// The patches and the hand at `grasp`'s preshape, palm at `wrist`.
    fn at_preshape(
        patches: &[SurfacePatch],
        grasp: &PlannedGrasp,
        hand: &HandModel,
        wrist: &Isometry3<f64>,
    ) -> Figure {
        let mut f = Figure::patches(patches, grasp);
        let pre = grasp.preshape.posture();
        f.shapes
            .extend(hand_shapes(hand, wrist, |d| *pre.digit(d), grasp.abduction));
        f
    }

    /// Every patch's boundary but the support's and the walls' (a wall would fill the figure);
    /// the grasp's features filled.
    fn patches(patches: &[SurfacePatch], grasp: &PlannedGrasp) -> Figure {
        let mut shapes = Vec::new();
        // The support plane as a square 15 mm beyond the object's footprint (its segmented
        // extent is the whole view).
        let object: Vec<&P3> = patches
            .iter()
            .filter(|p| !p.support && !p.wall)
            .flat_map(|p| &p.boundary)
            .collect();
        if let Some(table) = patches.iter().find(|p| p.support).and_then(|p| p.plane()) {
            if !object.is_empty() {
                let lo = object
                    .iter()
                    .fold(P3::from([f64::INFINITY; 3]), |a, p| a.inf(p));
                let hi = object
                    .iter()
                    .fold(P3::from([f64::NEG_INFINITY; 3]), |a, p| a.sup(p));
                let m = 0.015;
                let corners = [
                    (lo.x - m, lo.y - m),
                    (hi.x + m, lo.y - m),
                    (hi.x + m, hi.y + m),
                    (lo.x - m, hi.y + m),
                ];
                let mut points: Vec<P3> = corners
                    .iter()
                    .map(|&(x, y)| table.project(&P3::new(x, y, lo.z)))
                    .collect();
                points.push(points[0]);
                shapes.push(Shape::Polygon {
                    points,
                    stroke: "#bbbbbb",
                    fill: TABLE_FILL,
                });
            }
        }
        for p in patches.iter().filter(|p| !p.support && !p.wall) {
            let used = p.id == grasp.set.thumb || grasp.set.fingers.contains(&p.id);
            let mut points = p.boundary.clone();
            if let Some(first) = points.first().copied() {
                points.push(first);
            }
            shapes.push(Shape::Polygon {
                points,
                stroke: PATCH_STROKE,
                fill: if used { FEATURE_FILL } else { "none" },
            });
            // A curved patch's shape: three iso-lines each way across it.
            for points in preshape_core::surface::iso_lines(p, 3) {
                shapes.push(Shape::Line {
                    points,
                    stroke: PATCH_STROKE,
                    width: 0.5,
                    dashed: false,
                });
            }
        }
        Figure {
            shapes,
            title: String::new(),
            notes: Vec::new(),
        }
    }
}

fn strategy_name(s: Strategy) -> &'static str {
    match s {
        Strategy::P1 => "P1, closure by the proximal joint",
        Strategy::P2 => "P2, closure by the middle and distal joints",
    }
}
