//! The regular depth grid segmentation works on: organized clouds map onto it directly,
//! unorganized ones are projected onto it along the sensor's optical axis.

/// Depth (sensor z) on a regular x/y grid in the sensor frame; NaN for no return.
#[derive(Debug, Clone)]
pub struct DepthGrid {
    pub width: usize,
    pub height: usize,
    /// Grid spacing in x and y, m.
    pub spacing: f64,
    /// Sensor-frame x, y of pixel (0, 0).
    pub x0: f64,
    pub y0: f64,
    pub depth: Vec<f64>,
}

impl DepthGrid {
    pub fn xy(&self, k: usize) -> (f64, f64) {
        (
            self.x0 + (k % self.width) as f64 * self.spacing,
            self.y0 + (k / self.width) as f64 * self.spacing,
        )
    }

    pub fn point(&self, k: usize) -> [f64; 3] {
        let (x, y) = self.xy(k);
        [x, y, self.depth[k]]
    }

    pub fn valid(&self, k: usize) -> bool {
        self.depth[k].is_finite()
    }

    pub fn invalid_sat(&self) -> Sat {
        Sat::new(self.width, self.height, |k| !self.valid(k))
    }
}

/// A summed-area table of a boolean image.
pub struct Sat {
    w: usize,
    s: Vec<u32>,
}

impl Sat {
    pub fn new(w: usize, h: usize, f: impl Fn(usize) -> bool) -> Sat {
        let mut s = vec![0u32; (w + 1) * (h + 1)];
        for y in 0..h {
            let mut row = 0u32;
            for x in 0..w {
                row += f(y * w + x) as u32;
                s[(y + 1) * (w + 1) + x + 1] = s[y * (w + 1) + x + 1] + row;
            }
        }
        Sat { w, s }
    }

    /// Count over the inclusive box [x0, x1] × [y0, y1] (coordinates must be in range).
    pub fn sum(&self, x0: isize, y0: isize, x1: isize, y1: isize) -> u32 {
        let w = self.w + 1;
        let at = |x: isize, y: isize| self.s[y as usize * w + x as usize];
        at(x1 + 1, y1 + 1) + at(x0, y0) - at(x0, y1 + 1) - at(x1 + 1, y0)
    }
}
