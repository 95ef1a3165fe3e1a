//! The range-sensor simulators: primitive solids and mesh files on a table, labelled
//! with ground truth, scanned by the laser striper into orthographic range images or by a
//! pinhole depth camera into perspective ones; PCD files of the scans.

mod camera;
mod error;
pub mod eval;
mod mesh;
pub mod pcd;
mod scene;
mod solids;
mod striper;

pub use camera::{camera_view_from, capture, default_camera_views, CameraConfig};
pub use error::SimError;
pub use mesh::load_obj;

/// A mesh or PCD file the simulator cannot read, with the reason (and the file, where known).
pub use scene::{FaceTruth, Mesh, Scene, BOTTLE, FIRST_OBJECT_LABEL, FRUSTUM, TABLE_LABEL};
pub use solids::{face_is_consistent, table_patch, Face, Solid};
pub use striper::{default_views, look_at, scan, scan_views, view_from, RangeScan, StriperConfig};
