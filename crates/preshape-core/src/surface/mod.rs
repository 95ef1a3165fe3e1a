//! Surface patches: what segmentation produces and the planner consumes, in the planning frame
//! ([`SurfacePatch`], the perception → planning boundary), and a patch's surface as geometry
//! ([`Shape`]) and as a region along it ([`SurfaceRegion`]).

mod patch;
mod piece;
mod region;
mod shape;

pub use patch::{
    PatchError, PatchRegion, PlaneParams, QuadricClass, Surface, SurfacePatch, PLANARITY_TOLERANCE,
};
pub use piece::PieceSurface;
pub use region::{iso_lines, Chart, SurfaceRegion};
pub use shape::{implicit_coefficients, Shape, ShapeError};
