//! Objects on the support (beyond the paper, which had one object on the table): the measured
//! points above the support, split where they are further apart than any one object's surface
//! leaves them, with each patch given to the object that holds its points. The planner then
//! plans each object on its own patches, with everything else measured as obstacles.
//!
//! The split is 3-D connectivity on a voxel grid: points in the same or 26-adjacent cells of
//! size s / (2√3) are one object, so points closer than that cell always join and points
//! further apart than the separation s never do. Connectivity over a few thousand occupied
//! cells costs a small fraction of the segmentation; a clustering crate (DBSCAN and its kin)
//! would search every point's neighbourhood instead.

mod back_to_back;
mod group;
mod hidden;
mod params;
mod pieces;
mod scene_object;

pub use group::{find, group, select};
pub use hidden::infer_hidden_faces;
pub use params::{ObjectParams, Selection};
pub use pieces::pieces;
pub use scene_object::{OrientedBox, SceneObject};
