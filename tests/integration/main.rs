//! Every integration test in one binary (as ripgrep keeps them): one link of the library and its
//! dependencies instead of one per file, which on CI's two cores saves link time and over half a
//! gigabyte of `target/`. Each module is what was one test file.

mod common;

mod abduction;
mod aperture;
mod bags;
mod camera;
mod clutter;
mod coverage;
mod curved;
mod depth;
mod docs;
mod friction;
mod hostile;
mod house;
mod kinematics;
mod node;
mod paper;
mod planner;
mod rosbag2;
mod segmentation;
mod striper;
mod validity;
mod wrench;
