use preshape::candidates::CandidateSet;
use preshape::objects::{table_patch, Solid};
use preshape::planner::plan_set;
use preshape::{HandModel, PlannerParams, Strategy};
use std::collections::HashMap;
fn main() {
    let mut p = Solid::cuboid(0.06, 0.04, 0.08).patches(1).unwrap();
    p.push(table_patch(100, 0.3));
    let by: HashMap<u32, _> = p.iter().map(|x| (x.id, x)).collect();
    let sup = p.last().unwrap().plane();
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
            &HandModel::default(),
            &PlannerParams::default(),
        )
        .unwrap();
    }
}
