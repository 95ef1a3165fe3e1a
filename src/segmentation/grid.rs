//! The regular depth grid segmentation works on: organized clouds map onto it directly,
//! unorganized ones are projected onto it along the sensor's optical axis.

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

/// Depth (sensor z) on a regular x/y grid in the sensor frame; NaN for no return. The lattice
/// and the depths are private so that their sizes always agree.
#[derive(Debug, Clone)]
pub struct DepthGrid {
    lattice: Lattice,
    depth: Vec<f64>,
    /// Grid spacing in x and y, m.
    pub spacing: f64,
    /// Sensor-frame x, y of pixel (0, 0).
    pub x0: f64,
    pub y0: f64,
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
        assert_eq!(depth.len(), width * height, "depth grid size");
        DepthGrid {
            lattice: Lattice::new(width, height),
            spacing,
            x0,
            y0,
            depth,
        }
    }

    pub fn width(&self) -> usize {
        self.lattice.width
    }

    pub fn height(&self) -> usize {
        self.lattice.height
    }

    pub fn lattice(&self) -> Lattice {
        self.lattice
    }

    /// The depths, row-major.
    pub fn depth(&self) -> &[f64] {
        &self.depth
    }

    /// Sensor-frame x, y of pixel k.
    pub fn xy(&self, k: usize) -> (f64, f64) {
        let (x, y) = self.lattice.xy(k);
        (
            self.x0 + x as f64 * self.spacing,
            self.y0 + y as f64 * self.spacing,
        )
    }

    pub fn point(&self, k: usize) -> [f64; 3] {
        let (x, y) = self.xy(k);
        [x, y, self.depth[k]]
    }

    pub fn valid(&self, k: usize) -> bool {
        self.depth[k].is_finite()
    }
}
