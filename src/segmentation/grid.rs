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
}
