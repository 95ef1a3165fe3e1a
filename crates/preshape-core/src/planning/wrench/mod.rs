//! The grasp wrench space in 3-D: Ferrari & Canny's [`epsilon`] from the contacts' points and
//! normals, over the distance from the origin to a convex [`hull`]'s boundary. Not yet used
//! by the planner: the hull gives no depth for some nearly degenerate wrench sets that have
//! one (docs/DESIGN.md §4.8).

pub mod epsilon;
pub mod hull;

pub use epsilon::{
    edge_wrenches, epsilon_l1, WrenchContact, WrenchFrame, MAX_CONE_EDGES, MAX_CONTACTS,
};
pub use hull::origin_depth;
