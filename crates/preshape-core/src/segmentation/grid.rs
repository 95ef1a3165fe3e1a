//! The pixel grid segmentation works on: a depth camera's organized cloud in its own pixels
//! (pinhole), a striper's organized cloud on its regular x/y grid, and anything else projected
//! onto such a grid along the sensor's optical axis.

use strength_reduce::StrengthReducedUsize;

/// A w × h pixel lattice in row-major order: pixel index ↔ column and row, and 4-neighbours.
/// Division by the width is strength-reduced (a multiplication): it sits on every hot path of
/// growing, filling and flooding.
#[derive(Debug, Clone, Copy)]
pub struct Lattice {
    width: usize,
    height: usize,
    div: StrengthReducedUsize,
}

impl Lattice {
    /// A lattice of `width` (at least 1) × `height` pixels.
    pub fn new(width: usize, height: usize) -> Lattice {
        Lattice {
            width,
            height,
            div: StrengthReducedUsize::new(width.max(1)),
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// Column and row of pixel k.
    pub fn xy(&self, k: usize) -> (usize, usize) {
        let (y, x) = StrengthReducedUsize::div_rem(k, self.div);
        (x, y)
    }

    /// The 4-connected neighbours of pixel k inside the lattice.
    pub fn neighbours4(&self, k: usize) -> impl Iterator<Item = usize> {
        let (x, _) = self.xy(k);
        let (w, n) = (self.width, self.width * self.height);
        let mut v = [usize::MAX; 4];
        if x > 0 {
            v[0] = k - 1;
        }
        if x + 1 < w {
            v[1] = k + 1;
        }
        if k >= w {
            v[2] = k - w;
        }
        if k + w < n {
            v[3] = k + w;
        }
        v.into_iter().filter(|&q| q != usize::MAX)
    }
}

/// How a grid's pixels see: along parallel rays on a regular x/y grid (the striper, and
/// projected clouds), or through a pinhole (a depth camera's organized cloud).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// Pixel (col, row) sees along +z from (x0 + col·spacing, y0 + row·spacing).
    Orthographic {
        /// Grid spacing in x and y, m.
        spacing: f64,
        /// Sensor-frame x of pixel (0, 0).
        x0: f64,
        /// Sensor-frame y of pixel (0, 0).
        y0: f64,
    },
    /// Pixel (u, v) sees along (s, t, 1) from the optical centre, s = (u − cx)/fx,
    /// t = (v − cy)/fy: depth z is a function of (s, t), on a regular grid of steps 1/fx, 1/fy.
    Pinhole {
        /// Focal length in columns, pixels.
        fx: f64,
        /// Focal length in rows, pixels.
        fy: f64,
        /// Principal point column, pixels.
        cx: f64,
        /// Principal point row, pixels.
        cy: f64,
    },
}

/// Depth (sensor z) per pixel, seen through a [`Projection`]; NaN for no return. The lattice
/// and the depths are private so that their sizes always agree.
#[derive(Debug, Clone)]
pub struct DepthGrid {
    lattice: Lattice,
    depth: Vec<f64>,
    projection: Projection,
}

impl DepthGrid {
    /// A grid of `width` × `height` depths (row-major, `depth.len()` = width × height) with
    /// pixel (0, 0) at sensor-frame (`x0`, `y0`). Panics if `depth.len()` ≠ width × height: a
    /// caller's bug, never input (the segmentation entry points check sizes first).
    pub fn new(
        width: usize,
        height: usize,
        spacing: f64,
        x0: f64,
        y0: f64,
        depth: Vec<f64>,
    ) -> Self {
        Self::with_projection(
            width,
            height,
            Projection::Orthographic { spacing, x0, y0 },
            depth,
        )
    }

    /// A grid seen through `projection`; the same size rule as [`DepthGrid::new`].
    pub fn with_projection(
        width: usize,
        height: usize,
        projection: Projection,
        depth: Vec<f64>,
    ) -> Self {
        assert_eq!(depth.len(), width * height, "depth grid size");
        DepthGrid {
            lattice: Lattice::new(width, height),
            depth,
            projection,
        }
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.lattice.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.lattice.height
    }

    /// The pixel lattice.
    pub fn lattice(&self) -> Lattice {
        self.lattice
    }

    /// How the pixels see.
    pub fn projection(&self) -> Projection {
        self.projection
    }

    /// Whether the pixels see through a pinhole.
    pub fn is_pinhole(&self) -> bool {
        matches!(self.projection, Projection::Pinhole { .. })
    }

    /// The depths, row-major.
    pub fn depth(&self) -> &[f64] {
        &self.depth
    }

    /// Marks pixel k as having no return.
    pub fn clear(&mut self, k: usize) {
        self.depth[k] = f64::NAN;
    }

    /// The grid steps in the coordinates depth is a function of (m for an orthographic grid,
    /// normalised image coordinates for a pinhole), columns then rows.
    pub fn steps(&self) -> [f64; 2] {
        match self.projection {
            Projection::Orthographic { spacing, .. } => [spacing, spacing],
            Projection::Pinhole { fx, fy, .. } => [1.0 / fx, 1.0 / fy],
        }
    }

    /// Those coordinates of pixel (col, row): sensor x, y, or the ray's s, t.
    pub fn coords(&self, col: f64, row: f64) -> (f64, f64) {
        match self.projection {
            Projection::Orthographic { spacing, x0, y0 } => {
                (x0 + col * spacing, y0 + row * spacing)
            }
            Projection::Pinhole { fx, fy, cx, cy } => ((col - cx) / fx, (row - cy) / fy),
        }
    }

    /// The metric size of pixel k's footprint across the ray, x and y, m: the spacing, or
    /// depth over focal length.
    pub fn footprint(&self, k: usize) -> [f64; 2] {
        match self.projection {
            Projection::Orthographic { spacing, .. } => [spacing, spacing],
            Projection::Pinhole { fx, fy, .. } => [self.depth[k] / fx, self.depth[k] / fy],
        }
    }

    /// The direction of the ray through p, scaled to unit depth: (0, 0, 1) for an orthographic
    /// grid, (x/z, y/z, 1) for a pinhole. Depth noise displaces a point along it.
    #[inline(always)]
    pub fn ray(&self, p: &[f64; 3]) -> [f64; 3] {
        match self.projection {
            Projection::Orthographic { .. } => [0.0, 0.0, 1.0],
            Projection::Pinhole { .. } => [p[0] / p[2], p[1] / p[2], 1.0],
        }
    }

    /// Where the ray of pixel (col, row) meets the plane n · p = d (sensor frame).
    pub fn on_plane(&self, col: f64, row: f64, n: &[f64; 3], d: f64) -> [f64; 3] {
        let (a, b) = self.coords(col, row);
        match self.projection {
            Projection::Orthographic { .. } => [a, b, (d - n[0] * a - n[1] * b) / n[2]],
            Projection::Pinhole { .. } => {
                let z = d / (n[0] * a + n[1] * b + n[2]);
                [a * z, b * z, z]
            }
        }
    }

    /// Sensor-frame x, y of pixel k.
    pub fn xy(&self, k: usize) -> (f64, f64) {
        let (x, y) = self.lattice.xy(k);
        let (a, b) = self.coords(x as f64, y as f64);
        match self.projection {
            Projection::Orthographic { .. } => (a, b),
            Projection::Pinhole { .. } => (a * self.depth[k], b * self.depth[k]),
        }
    }

    /// Pixel k's sensor-frame point.
    #[inline(always)]
    pub fn point(&self, k: usize) -> [f64; 3] {
        let (x, y) = self.xy(k);
        [x, y, self.depth[k]]
    }

    /// Whether pixel k has a return.
    pub fn valid(&self, k: usize) -> bool {
        self.depth[k].is_finite()
    }
}
