//! Drawings of a planned grasp the way the paper's figures show them (§3): patch boundaries, the
//! hand at its preshape with links as lines and joints and fingertips as circles, and each
//! fingertip's trajectory from the preshape to its contact, in a 3-D view beside a top view.
//! Part of the shell: [`Figure`] is built from planner data, written as SVG, and rasterised to
//! PNG by resvg.

use nalgebra::{Isometry3, Translation3};
use preshape_core::geometry::{P3, V3};
use preshape_core::hand::{Closure, Strategy};
use preshape_core::hand::{Digit, HandModel};
use preshape_core::planning::failure::{Failure, MissKind};
use preshape_core::planning::planner::PlannedGrasp;
use preshape_core::planning::verification::DigitContact;
use preshape_core::surface::SurfacePatch;
use std::fmt::Write;

/// The widest image drawn, pixels: a PNG's pixels are held in memory (8192 × 3700 × 4 bytes,
/// 120 MB).
pub const MAX_WIDTH: u32 = 8192;

/// Something drawn, in planning-frame coordinates.
#[derive(Debug, Clone)]
enum Shape {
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
    shapes: Vec<Shape>,
    /// Drawn above the views.
    pub title: String,
    /// Lines of text under the views.
    pub notes: Vec<String>,
}

const LEGEND: &str = "links as lines, joints and fingertips as circles, the palm box dashed; blue: fingertip paths to the contacts (dots); orange: aperture plane, approach";
const TABLE_FILL: &str = "#f2f2f2";
/// Font sizes of the title and the notes, px.
const TITLE_SIZE: f64 = 17.0;
const NOTE_SIZE: f64 = 14.0;
/// Space kept clear at each side of a line of text, px.
const TEXT_MARGIN: f64 = 10.0;
/// The widest a character of the sans-serif fonts the SVG names is on average, in ems: DejaVu
/// Sans, the widest of them, averages about 0.55 em over English text; 0.62 leaves room for
/// digits, capitals and symbols.
const EM_PER_CHAR: f64 = 0.62;
const FEATURE_FILL: &str = "#cfe2f3";
const PATCH_STROKE: &str = "#4d4d4d";
const HAND: &str = "#1a1a1a";
const REACHED: &str = "#1f77b4";
const MISSED: &str = "#d62728";
const APPROACH: &str = "#e08000";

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

    /// An SVG document `width` pixels wide: the 3-D view (from azimuth −60°, 30° up) on the
    /// left, the top view on the right.
    pub fn svg(&self, width: u32) -> String {
        let w = width.max(300) as f64;
        let panel = w / 2.0;
        // Title and notes wrapped to the picture's width, so that no line runs past its edges.
        let title = wrap(&self.title, w - 2.0 * TEXT_MARGIN, TITLE_SIZE);
        let notes: Vec<String> = self
            .notes
            .iter()
            .flat_map(|n| wrap(n, w - 2.0 * TEXT_MARGIN, NOTE_SIZE))
            .collect();
        let top = 20.0 + 20.0 * title.len() as f64;
        let bottom = 22.0 * notes.len() as f64 + 16.0;
        let h = panel * 0.9 + top + bottom;
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif">"#
        );
        let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
        for (k, line) in title.iter().enumerate() {
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="{:.1}" font-size="{TITLE_SIZE}" text-anchor="middle">{}</text>"#,
                w / 2.0,
                26.0 + 20.0 * k as f64,
                escape(line)
            );
        }
        let (az, el) = (-60f64.to_radians(), 30f64.to_radians());
        let right = V3::new(-az.sin(), az.cos(), 0.0);
        let toward = V3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        let up = toward.cross(&right);
        let oblique = move |p: &P3| (p.coords.dot(&right), p.coords.dot(&up));
        let plan_view = |p: &P3| (p.x, p.y);
        let views: [(&str, &Projection<'_>); 2] =
            [("3-D view", &oblique), ("top view", &plan_view)];
        for (i, (label, project)) in views.iter().enumerate() {
            let frame = Frame::fit(
                &self.shapes,
                project,
                (i as f64 * panel + 10.0, top + 10.0),
                (panel - 20.0, panel * 0.9 - 30.0),
            );
            let _ = writeln!(
                s,
                r##"<text x="{:.1}" y="{:.1}" font-size="14" fill="#555" text-anchor="middle">{label}</text>"##,
                i as f64 * panel + panel / 2.0,
                top + panel * 0.9 - 4.0
            );
            for shape in &self.shapes {
                frame.draw(&mut s, shape, project);
            }
        }
        for (k, n) in notes.iter().enumerate() {
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="{:.1}" font-size="{NOTE_SIZE}" text-anchor="middle">{}</text>"#,
                w / 2.0,
                top + panel * 0.9 + 18.0 + 22.0 * k as f64,
                escape(n)
            );
        }
        s.push_str("</svg>\n");
        s
    }

    /// The drawing as a PNG, `width` pixels wide, text in the system's fonts.
    pub fn png(&self, width: u32) -> Result<Vec<u8>, PlotError> {
        if width > MAX_WIDTH {
            return Err(PlotError(format!(
                "a PNG {width} pixels wide: at most {MAX_WIDTH}"
            )));
        }
        let svg = self.svg(width);
        let mut opt = resvg::usvg::Options::default();
        opt.fontdb_mut().load_system_fonts();
        let tree =
            resvg::usvg::Tree::from_str(&svg, &opt).map_err(|e| PlotError(format!("SVG: {e}")))?;
        let size = tree.size().to_int_size();
        let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
            .ok_or_else(|| PlotError("empty image".into()))?;
        resvg::render(
            &tree,
            resvg::tiny_skia::Transform::identity(),
            &mut pixmap.as_mut(),
        );
        pixmap
            .encode_png()
            .map_err(|e| PlotError(format!("PNG: {e}")))
    }
}

/// A figure that could not be rasterised.
#[derive(Debug, thiserror::Error)]
#[error("plot: {0}")]
pub struct PlotError(String);

fn strategy_name(s: Strategy) -> &'static str {
    match s {
        Strategy::P1 => "P1, closure by the proximal joint",
        Strategy::P2 => "P2, closure by the middle and distal joints",
    }
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Planning-frame point → view-plane coordinates, m.
type Projection<'a> = dyn Fn(&P3) -> (f64, f64) + 'a;

/// A projection's fit into a panel: equal scale on both axes, y up.
struct Frame {
    scale: f64,
    origin: (f64, f64),
    centre: (f64, f64),
}

impl Frame {
    fn fit(
        shapes: &[Shape],
        project: &Projection<'_>,
        origin: (f64, f64),
        size: (f64, f64),
    ) -> Frame {
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        let mut grow = |p: &P3, r: f64| {
            let (u, v) = project(p);
            if u.is_finite() && v.is_finite() {
                lo = (lo.0.min(u - r), lo.1.min(v - r));
                hi = (hi.0.max(u + r), hi.1.max(v + r));
            }
        };
        for s in shapes {
            match s {
                Shape::Polygon { points, .. } | Shape::Line { points, .. } => {
                    points.iter().for_each(|p| grow(p, 0.0))
                }
                Shape::Circle { centre, radius, .. } => grow(centre, *radius),
            }
        }
        if !lo.0.is_finite() {
            (lo, hi) = ((-0.1, -0.1), (0.1, 0.1));
        }
        let span = ((hi.0 - lo.0) / size.0)
            .max((hi.1 - lo.1) / size.1)
            .max(1e-6);
        Frame {
            scale: 1.0 / span,
            origin: (origin.0 + size.0 / 2.0, origin.1 + size.1 / 2.0),
            centre: ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0),
        }
    }

    fn px(&self, p: &P3, project: &Projection<'_>) -> (f64, f64) {
        let (u, v) = project(p);
        (
            self.origin.0 + (u - self.centre.0) * self.scale,
            self.origin.1 - (v - self.centre.1) * self.scale,
        )
    }

    fn points(&self, pts: &[P3], project: &Projection<'_>) -> String {
        pts.iter()
            .map(|p| {
                let (x, y) = self.px(p, project);
                format!("{x:.1},{y:.1}")
            })
            .collect::<Vec<_>>()
            .join(" ")
    }

    fn draw(&self, s: &mut String, shape: &Shape, project: &Projection<'_>) {
        let _ = match shape {
            Shape::Polygon {
                points,
                stroke,
                fill,
            } => writeln!(
                s,
                r#"<polygon points="{}" stroke="{stroke}" stroke-width="1.2" fill="{fill}" fill-opacity="0.7"/>"#,
                self.points(points, project)
            ),
            Shape::Line {
                points,
                stroke,
                width,
                dashed,
            } => writeln!(
                s,
                r#"<polyline points="{}" stroke="{stroke}" stroke-width="{width}" fill="none" stroke-linejoin="round"{}/>"#,
                self.points(points, project),
                if *dashed {
                    r#" stroke-dasharray="6 4""#
                } else {
                    ""
                }
            ),
            Shape::Circle {
                centre,
                radius,
                stroke,
                fill,
            } => {
                let (x, y) = self.px(centre, project);
                writeln!(
                    s,
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" stroke="{stroke}" stroke-width="1.2" fill="{fill}"/>"#,
                    (radius * self.scale).max(1.5)
                )
            }
        };
    }
}

/// `text` broken at spaces into lines that fit `width` px at `size` px (a word longer than a
/// line is broken inside).
fn wrap(text: &str, width: f64, size: f64) -> Vec<String> {
    let max = ((width / (EM_PER_CHAR * size)).floor() as usize).max(8);
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        let mut word: Vec<char> = word.chars().collect();
        while word.len() > max {
            if !line.is_empty() {
                lines.push(std::mem::take(&mut line));
            }
            lines.push(word.drain(..max).collect());
        }
        let word: String = word.into_iter().collect();
        let len = line.chars().count();
        if len > 0 && len + 1 + word.chars().count() > max {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(&word);
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;
    use preshape_sim::{table_patch, Solid};

    fn cuboid_grasp() -> (Vec<SurfacePatch>, PlannedGrasp) {
        let mut p = Solid::cuboid(0.06, 0.04, 0.08).patches(1).unwrap();
        p.push(table_patch(100, 0.3));
        let cfg = preshape_core::PlannerConfig::default();
        let plan = preshape_core::planning::planner::plan(&p, &cfg.hand, &cfg.planner).unwrap();
        (p, plan.grasps[0].clone())
    }

    fn bbox(poly_line: &str) -> (f64, f64) {
        let pts: Vec<(f64, f64)> = poly_line
            .split('"')
            .nth(1)
            .unwrap()
            .split(' ')
            .map(|xy| {
                let (x, y) = xy.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect();
        let w = pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max)
            - pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let h = pts.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max)
            - pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        (w, h)
    }

    #[test]
    fn the_views_hold_every_shape_at_true_proportions() {
        let (p, g) = cuboid_grasp();
        let f = Figure::grasp(&p, &g, &HandModel::default());
        let svg = f.svg(1000);
        // Per view: the table square, 5 object faces and the aperture plane; the palm box (2
        // faces, 4 edges), the palm, 3 digits, 3 trajectories and the approach; 3 joints per
        // digit, 3 fingertips at the preshape and at contact, 3 contact dots.
        assert_eq!(svg.matches("<polygon").count(), 2 * 7);
        assert_eq!(svg.matches("<polyline").count(), 2 * (6 + 1 + 3 + 3 + 1));
        assert_eq!(svg.matches(APPROACH).count(), 2 * 2);
        assert!(svg.contains("approach top-down"));
        assert_eq!(svg.matches("<circle").count(), 2 * (9 + 3 + 3 + 3));
        // In the top view the cuboid's 60 × 40 mm top keeps its 3:2 aspect ratio.
        let (w, h) = svg
            .lines()
            .filter(|l| {
                l.starts_with("<polygon") && !l.contains(TABLE_FILL) && !l.contains(APPROACH)
            })
            .skip(5)
            .map(bbox)
            .max_by(|a, b| (a.0 * a.1).total_cmp(&(b.0 * b.1)))
            .unwrap();
        assert!((w / h - 1.5).abs() < 0.02, "{w} × {h}");
    }

    #[test]
    fn png_is_a_png() {
        let (p, g) = cuboid_grasp();
        let png = Figure::grasp(&p, &g, &HandModel::default())
            .png(600)
            .unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }

    /// A line's width in DejaVu Sans (the widest of the fonts the SVG names), from its glyphs'
    /// advance widths in ems, rounded up by class: digits 0.64, capitals 0.72, lower case
    /// 0.56 (m and w 0.92), space 0.32, anything else 0.64.
    fn dejavu_width(text: &str, size: f64) -> f64 {
        let em = |c: char| match c {
            '0'..='9' => 0.64,
            'A'..='Z' => 0.72,
            'm' | 'w' => 0.92,
            'a'..='z' => 0.56,
            ' ' => 0.32,
            _ => 0.64,
        };
        text.chars().map(em).sum::<f64>() * size
    }

    #[test]
    fn every_line_of_text_fits_the_picture() {
        let (p, g) = cuboid_grasp();
        let f = Figure::grasp(&p, &g, &HandModel::default());
        for width in [300u32, 600, 1000, 1600] {
            let svg = f.svg(width);
            let texts: Vec<(f64, String)> = svg
                .lines()
                .filter(|l| l.starts_with("<text"))
                .map(|l| {
                    let size: f64 = l
                        .split("font-size=\"")
                        .nth(1)
                        .unwrap()
                        .split('"')
                        .next()
                        .unwrap()
                        .parse()
                        .unwrap();
                    let text = l.split('>').nth(1).unwrap().split('<').next().unwrap();
                    (
                        size,
                        text.replace("&amp;", "&")
                            .replace("&lt;", "<")
                            .replace("&gt;", ">"),
                    )
                })
                .collect();
            assert!(texts.len() >= 6, "{width}: {texts:?}");
            for (size, t) in &texts {
                let w = dejavu_width(t, *size);
                assert!(w <= width as f64, "{width} px: {w:.0} px of text: {t}");
            }
            // Nothing is lost to the wrapping: every word of the title and the notes is drawn.
            let drawn: Vec<&str> = texts.iter().flat_map(|(_, t)| t.split(' ')).collect();
            for word in f
                .title
                .split(' ')
                .chain(f.notes.iter().flat_map(|n| n.split(' ')))
            {
                if word.chars().count() < 8 {
                    assert!(drawn.contains(&word), "{width}: {word:?} missing");
                }
            }
        }
        // The old caption at 1000 px: one line of the notes alone was wider than the picture.
        let legend = dejavu_width(LEGEND, NOTE_SIZE);
        assert!(legend > 1000.0, "{legend}");
    }
}
