//! The planner node: a [`Session`](crate::session::Session) over DDS. Its command line
//! (`--ros-args`, [`args`]), its parameters ([`params`]) and the parameter services that
//! answer for them, planning on request (the service and the action: pure state in
//! [`requests`], their endpoints beside it), the managed node's lifecycle (the same split),
//! the worker thread that plans off the event loop, and the event loop itself.

pub mod args;
mod clock;
mod endpoints;
mod event_loop;
mod lifecycle;
mod lifecycle_services;
mod parameter_services;
mod params;
mod request_endpoints;
mod requests;
mod worker;

pub use event_loop::run;
pub use params::{
    configure, declared_parameters, Configured, Mode, NodeParams, WireMapping, MAX_PAIR_TOLERANCE,
};
