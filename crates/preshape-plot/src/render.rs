//! A figure drawn: a 3-D view beside a top view, the title and notes wrapped to the picture's
//! width, as SVG; and rasterised to PNG by resvg.

use crate::figure::{Figure, Shape, MAX_WIDTH};
use preshape_core::geometry::{P3, V3};
use std::fmt::Write;

/// Font sizes of the title and the notes, px.
/// Font sizes of the title and the notes, px.
const TITLE_SIZE: f64 = 17.0;
const NOTE_SIZE: f64 = 14.0;
/// Space kept clear at each side of a line of text, px.
const TEXT_MARGIN: f64 = 10.0;
/// The widest a character of the sans-serif fonts the SVG names is on average, in ems: DejaVu
/// Sans, the widest of them, averages about 0.55 em over English text; 0.62 leaves room for
/// digits, capitals and symbols.
const EM_PER_CHAR: f64 = 0.62;

impl Figure {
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
            return Err(PlotError::TooWide { width });
        }
        let svg = self.svg(width);
        let mut opt = resvg::usvg::Options::default();
        opt.fontdb_mut().load_system_fonts();
        let tree = resvg::usvg::Tree::from_str(&svg, &opt).map_err(PlotError::Svg)?;
        let size = tree.size().to_int_size();
        let mut pixmap =
            resvg::tiny_skia::Pixmap::new(size.width(), size.height()).ok_or(PlotError::Empty)?;
        resvg::render(
            &tree,
            resvg::tiny_skia::Transform::identity(),
            &mut pixmap.as_mut(),
        );
        pixmap
            .encode_png()
            .map_err(|e| PlotError::Png(e.to_string()))
    }
}

/// A figure that could not be rasterised.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Wider than [`MAX_WIDTH`].
    #[error("plot: a PNG {width} pixels wide: at most {MAX_WIDTH}")]
    TooWide {
        /// The width asked for, px.
        width: u32,
    },
    /// The SVG the figure wrote did not parse.
    #[error("plot: SVG: {0}")]
    Svg(#[from] resvg::usvg::Error),
    /// A drawing of no pixels.
    #[error("plot: empty image")]
    Empty,
    /// The encoder's own words.
    #[error("plot: PNG: {0}")]
    Png(String),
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
    use crate::figure::{APPROACH, LEGEND, TABLE_FILL};
    use preshape_core::hand::HandModel;
    use preshape_core::planning::planner::PlannedGrasp;
    use preshape_core::surface::SurfacePatch;
    use preshape_sim::{table_patch, Solid};

    fn cuboid_grasp() -> (Vec<SurfacePatch>, PlannedGrasp) {
        let mut p = Solid::cuboid(0.06, 0.04, 0.08).patches(1).unwrap();
        p.push(table_patch(100, 0.3));
        // The best top-down grasp (the test draws the approach as top-down).
        let cfg = preshape_core::PlannerConfig::default();
        let plan = preshape_core::planning::planner::plan(&p, &cfg.hand, &cfg.planner).unwrap();
        let g = plan
            .grasps
            .iter()
            .find(|g| !g.id.contains("-side") && !g.id.contains("-tilt"))
            .unwrap();
        (p, g.clone())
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
