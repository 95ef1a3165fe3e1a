//! Scoring a segmentation against ground truth (Hoover et al., PAMI 1996).

mod hoover;

pub use hoover::{angle_between, compare, HooverResult};
