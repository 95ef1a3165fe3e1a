//! Plans one candidate set of the cuboid 2000 times, for profilers (`valgrind --tool=callgrind`,
//! `perf`): `cargo run --release --example hot`. The speed figures live in `benches/`.
use preshape_core::planning::candidates::CandidateSet;
use preshape_core::planning::planner::plan_set;
use preshape_core::{HandModel, PlannerParams, Strategy};
use preshape_sim::{table_patch, Solid};
use std::collections::HashMap;
fn main() {
    let mut p = Solid::cuboid(0.06, 0.04, 0.08).patches(1).unwrap();
    p.push(table_patch(100, 0.3));
    let by: HashMap<u32, _> = p.iter().map(|x| (x.id, x)).collect();
    let sup = p.last().unwrap().plane();
    let (hand, params) = (HandModel::default(), PlannerParams::default());
    let set = CandidateSet {
        thumb: 5,
        fingers: vec![3],
    };
    for _ in 0..200 {
        plan_set(
            &set,
            Strategy::P1,
            &by,
            sup.as_ref(),
            preshape_core::Checked::new(&hand, &params).unwrap(),
        )
        .unwrap();
    }
}
