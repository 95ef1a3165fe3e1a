//! The grasp wrench space in 3-D: Ferrari & Canny's [`epsilon`] from the contacts' points and
//! normals, over the distance from the origin to a convex [`hull`]'s boundary, and set on the
//! planned [`grasps`] in their object's frame.

pub mod epsilon;
pub mod grasps;
pub mod hull;

pub use epsilon::{edge_wrenches, epsilon_l1, WrenchContact, WrenchFrame, MAX_CONE_EDGES};
pub use grasps::{object_frame, set_epsilons};
pub use hull::origin_depth;
