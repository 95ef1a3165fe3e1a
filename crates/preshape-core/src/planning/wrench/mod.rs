//! The grasp wrench space in 3-D: Ferrari & Canny's [`epsilon`] from the contacts' points and
//! normals, over the distance from the origin to a convex [`hull`]'s boundary; each planned
//! grasp's ε and the ranking by it ([`grasps`]).

pub mod epsilon;
pub mod grasps;
pub mod hull;

pub use epsilon::{
    edge_wrenches, epsilon_l1, epsilon_linf, WrenchContact, WrenchFrame, MAX_CONE_EDGES,
    MAX_CONTACTS, MAX_LINF_POINTS,
};
pub use grasps::{contacts_of, object_frame, rank, EPSILON_HALF};
pub use hull::origin_depth;
