//! The planner: graspable features → candidate sets → preshape → fitting → verification →
//! quality, for both strategies, over analytic patches in the planning frame.

use crate::config::PlannerParams;
use crate::error::Error;
use crate::geometry::{horizontal_direction, Plane, P2, V2};
use crate::hand::HandModel;
use crate::hand::{Closure, Preshape, Strategy};
use crate::objects::{self, ObjectParams, SceneObject};
use crate::planning::aperture::{self, Approach};
use crate::planning::candidates::{self, CandidateSet};
pub use crate::planning::checked::Checked;
use crate::planning::collision::Obstacles;
use crate::planning::extent::Extent;
use crate::planning::failure::{Failure, MissKind};
use crate::planning::features::{self, FeatureVerdict};
use crate::planning::fitting;
pub use crate::planning::plan::{Plan, PlanAttempt, PlannedGrasp, StageTimes, TrajectoryPoint};
use crate::planning::preshape_choice::{self, PreshapeChoice};
use crate::planning::quality::{self, PlanarContact};
use crate::planning::verification::{self, Attempt, DigitContact};
use crate::planning::wrench;
use crate::surface::{Shape, SurfacePatch};
use nalgebra::{Isometry3, Translation3};
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};
use std::time::Instant;

/// Runs `f`, adding its wall time to `slot`.
fn timed<T>(slot: &mut f64, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let r = f();
    *slot += t.elapsed().as_secs_f64();
    r
}

/// Plans every candidate set with both strategies, on patches alone (exact faces, or when no
/// range data is at hand): contacts keep the edge margin, but nothing is checked for
/// collisions. With range data, use [`plan_among`].
pub fn plan(
    patches: &[SurfacePatch],
    hand: &HandModel,
    params: &PlannerParams,
) -> Result<Plan, Error> {
    plan_among(patches, None, hand, params)
}

/// [`plan`], with every grasp also checked against everything measured (`obstacles`): the
/// whole hand at the approach, through closure and at the final posture, and each contact
/// backed by measured points of its patch. Every approach the parameters allow is planned
/// ([`aperture::approaches`]): top-down, and with `side_approaches` the level ones, each in its
/// own level frame. Feature verdicts and the candidate-set counts are the top-down approach's
/// (or the first allowed); attempts are every approach's, each saying its approach, and the
/// grasps of every approach are ranked together.
pub fn plan_among(
    patches: &[SurfacePatch],
    obstacles: Option<&Obstacles>,
    hand: &HandModel,
    params: &PlannerParams,
) -> Result<Plan, Error> {
    if patches.is_empty() {
        return Err(Error::NoPatches);
    }
    plan_checked(patches, obstacles, Checked::new(hand, params)?)
}

/// [`plan_among`] with the configuration checked.
fn plan_checked(
    patches: &[SurfacePatch],
    obstacles: Option<&Obstacles>,
    cfg: Checked,
) -> Result<Plan, Error> {
    if patches.is_empty() {
        return Err(Error::NoPatches);
    }
    let params = cfg.params();
    let mut by_id: HashSet<u32> = HashSet::new();
    for p in patches {
        if !by_id.insert(p.id) {
            return Err(Error::DuplicateId(p.id));
        }
    }
    let approaches = aperture::approaches(patches, params);
    let on_pieces = patches.iter().any(|p| p.piece);
    let mut out: Option<Plan> = None;
    for plan in plan_approaches(patches, obstacles, cfg, &approaches, on_pieces)? {
        match &mut out {
            None => out = Some(plan),
            Some(o) => {
                o.attempts.extend(plan.attempts);
                o.grasps.extend(plan.grasps);
                add_times(&mut o.timings, &plan.timings);
            }
        }
    }
    let mut out = out.unwrap_or_default();
    wrench::rank(&mut out.grasps, patches, params);
    Ok(out)
}

/// Each approach's plan, in the approaches' order. The approaches are independent: they are
/// planned at once on rayon's pool (and their candidate sets within them, [`plan_level`]), with
/// the same result as one after another. On pieces they go one after another, to stop once
/// [`ENOUGH_ON_PIECES`] grasps are found.
fn plan_approaches(
    patches: &[SurfacePatch],
    obstacles: Option<&Obstacles>,
    cfg: Checked,
    approaches: &[Approach],
    on_pieces: bool,
) -> Result<Vec<Plan>, Error> {
    if !on_pieces {
        return approaches
            .par_iter()
            .map(|a| plan_approach(patches, obstacles, cfg, a))
            .collect();
    }
    let mut plans: Vec<Plan> = Vec::with_capacity(approaches.len());
    for a in approaches {
        if plans.iter().map(|p| p.grasps.len()).sum::<usize>() >= ENOUGH_ON_PIECES {
            break;
        }
        plans.push(plan_approach(patches, obstacles, cfg, a)?);
    }
    Ok(plans)
}

/// One approach's plan: top-down in the planning frame, any other in its own level frame
/// (patches and obstacles turned, grasps turned back), its grasps and attempts marked with it.
fn plan_approach(
    patches: &[SurfacePatch],
    obstacles: Option<&Obstacles>,
    cfg: Checked,
    approach: &Approach,
) -> Result<Plan, Error> {
    let params = cfg.params();
    let mut plan = if approach.side == 0 {
        plan_level(patches, obstacles, cfg)?
    } else {
        let r = approach.to_level();
        let turned: Vec<SurfacePatch> = patches
            .iter()
            .map(|p| aperture::rotate_patch(p, &r))
            .collect();
        let turned_obstacles = obstacles.map(|o| o.rotated(&r));
        let mut plan = plan_level(&turned, turned_obstacles.as_ref(), cfg)?;
        let back = r.inverse();
        for g in &mut plan.grasps {
            aperture::rotate_grasp(g, &back);
        }
        plan
    };
    let suffix = approach.suffix();
    if approach.side > 0 {
        for g in &mut plan.grasps {
            g.id.push_str(&suffix);
            g.quality *= params.side_weight;
        }
    }
    for a in &mut plan.attempts {
        a.approach = approach.direction.into_inner();
        if let Ok(id) = &mut a.result {
            id.push_str(&suffix);
        }
    }
    Ok(plan)
}

/// Pieces of measured surface overlap (a dozen on a small sphere make thousands of sets): of
/// their sets, an approach tries this many, those whose features face each other best.
const MAX_PIECE_SETS: usize = 256;

/// On pieces planning stops at this many grasps (an approach, and the approaches after it):
/// the sets come best first, and more grasps of overlapping pieces are near-copies of these.
const ENOUGH_ON_PIECES: usize = 8;

/// The candidate sets over `graspable`; on pieces, the best [`MAX_PIECE_SETS`] of them.
fn sets_to_try(
    graspable: &[&SurfacePatch],
    by_id: &HashMap<u32, &SurfacePatch>,
    params: &PlannerParams,
) -> Vec<CandidateSet> {
    let sets = candidates::candidate_sets(graspable, params.max_opposition_angle);
    match graspable.iter().any(|p| p.piece) {
        true => candidates::most_antipodal(sets, by_id, MAX_PIECE_SETS),
        false => sets,
    }
}

/// [`plan_among`] in one level frame: the aperture plane normal to z, the palm moving down.
/// The inputs are [`plan_among`]'s, checked there (ids unique, parameters in range).
fn plan_level(
    patches: &[SurfacePatch],
    obstacles: Option<&Obstacles>,
    cfg: Checked,
) -> Result<Plan, Error> {
    let (hand, params) = (cfg.hand(), cfg.params());
    let by_id: HashMap<u32, &SurfacePatch> = patches.iter().map(|p| (p.id, p)).collect();
    let mut times = StageTimes::default();
    let verdicts: Vec<(u32, FeatureVerdict)> = timed(&mut times.features, || {
        patches
            .iter()
            .map(|p| (p.id, features::classify(p, hand, params)))
            .collect()
    });
    let graspable: Vec<&SurfacePatch> = patches
        .iter()
        .zip(&verdicts)
        .filter(|(_, (_, v))| v.is_graspable())
        .map(|(p, _)| p)
        .collect();
    // The support plane the digits may not pass through (the first valid one).
    let support = patches
        .iter()
        .zip(&verdicts)
        .find(|(_, (_, v))| *v == FeatureVerdict::Support)
        .and_then(|(p, _)| p.plane());
    // The walls: upright support planes no part of the hand may pass through either.
    let walls = patches
        .iter()
        .zip(&verdicts)
        .filter(|(_, (_, v))| *v == FeatureVerdict::Wall)
        .filter_map(|(p, _)| p.plane())
        .collect();
    let on_pieces = graspable.iter().any(|p| p.piece);
    let sets = timed(&mut times.candidate_sets, || {
        sets_to_try(&graspable, &by_id, params)
    });
    let obstacles = obstacles.filter(|_| params.collision_checks);
    let feature_ids: Vec<u32> = graspable.iter().map(|p| p.id).collect();
    let on = Planning {
        patches: &by_id,
        support: support.as_ref(),
        walls,
        obstacles,
        twins: match obstacles {
            Some(_) => twins(patches.iter(), &feature_ids),
            None => Vec::new(),
        },
        extent: hypothesis_extent(patches.iter(), support.as_ref()),
        cfg,
    };
    let mut attempts = Vec::new();
    let mut grasps = Vec::new();
    for (set, strategy, result, t) in plan_sets(&sets, &on, on_pieces) {
        add_times(&mut times, &t);
        attempts.push(PlanAttempt {
            set: set.clone(),
            strategy,
            approach: -crate::geometry::V3::z(),
            result: result.as_ref().map(|g| g.id.clone()).map_err(Clone::clone),
        });
        if let Ok(g) = result {
            grasps.push(g);
        }
    }
    grasps.sort_by(|a: &PlannedGrasp, b| b.quality.total_cmp(&a.quality));
    Ok(Plan {
        features: verdicts,
        counts: candidates::count(&sets),
        attempts,
        grasps,
        timings: times,
        ..Plan::default()
    })
}

/// Each candidate set with each strategy, in that order, with the stage times it took. The
/// sets are independent: planned at once on rayon's pool, but on pieces one after another, to
/// stop once [`ENOUGH_ON_PIECES`] grasps are found.
#[allow(clippy::type_complexity)]
fn plan_sets<'s>(
    sets: &'s [CandidateSet],
    on: &Planning,
    on_pieces: bool,
) -> Vec<(
    &'s CandidateSet,
    Strategy,
    Result<PlannedGrasp, Failure>,
    StageTimes,
)> {
    let one = |(set, strategy): (&'s CandidateSet, Strategy)| {
        let mut t = StageTimes::default();
        let result = plan_set_timed(set, strategy, on, &mut t);
        (set, strategy, result, t)
    };
    let tasks = sets
        .iter()
        .flat_map(|s| Strategy::ALL.into_iter().map(move |st| (s, st)));
    if !on_pieces {
        return tasks.collect::<Vec<_>>().into_par_iter().map(one).collect();
    }
    let mut out = Vec::new();
    let mut found = 0;
    for set in sets {
        if found >= ENOUGH_ON_PIECES {
            break;
        }
        for strategy in Strategy::ALL {
            let r = one((set, strategy));
            found += r.2.is_ok() as usize;
            out.push(r);
        }
    }
    out
}

/// [`plan_among`] for each of `objects` that `choice` selects, on that object's patches and the
/// support alone: every grasp's contacts lie on one object, and the other objects are obstacles
/// among the measured points. The grasps of all the objects are ranked together by quality.
/// Patches on no selected object get the verdict that says so.
pub fn plan_objects(
    patches: &[SurfacePatch],
    objects: &[SceneObject],
    obstacles: Option<&Obstacles>,
    hand: &HandModel,
    params: &PlannerParams,
    choice: &ObjectParams,
) -> Result<Plan, Error> {
    if patches.is_empty() {
        return Err(Error::NoPatches);
    }
    let cfg = Checked::new(hand, params)?;
    choice.validate()?;
    let selected = objects::select(objects, choice);
    let object_of: HashMap<u32, u32> = objects
        .iter()
        .flat_map(|o| o.patches.iter().map(move |&p| (p, o.id)))
        .collect();
    let mut out = Plan {
        objects: objects.to_vec(),
        planned_objects: selected.iter().map(|o| o.id).collect(),
        ..Plan::default()
    };
    // The objects are independent too: planned at once, merged in order.
    let plans: Vec<Plan> = selected
        .par_iter()
        .map(|o| {
            let own: Vec<SurfacePatch> = patches
                .iter()
                .filter(|p| p.support || p.wall || object_of.get(&p.id) == Some(&o.id))
                .cloned()
                .collect();
            plan_checked(&own, obstacles, cfg)
        })
        .collect::<Result<_, _>>()?;
    for (o, mut plan) in selected.iter().zip(plans) {
        for g in &mut plan.grasps {
            g.object = o.id;
        }
        out.features.extend(
            plan.features
                .into_iter()
                .filter(|(id, _)| object_of.contains_key(id)),
        );
        out.counts.two_feature += plan.counts.two_feature;
        out.counts.three_feature += plan.counts.three_feature;
        out.attempts.extend(plan.attempts);
        out.grasps.extend(plan.grasps);
        add_times(&mut out.timings, &plan.timings);
    }
    let planned: std::collections::HashSet<u32> = out.features.iter().map(|(id, _)| *id).collect();
    for p in patches.iter().filter(|p| !planned.contains(&p.id)) {
        let verdict = match (p.support, p.wall, object_of.get(&p.id)) {
            (true, _, _) => FeatureVerdict::Support,
            (_, true, _) => FeatureVerdict::Wall,
            (false, false, Some(&object)) => FeatureVerdict::NotSelected { object },
            (false, false, None) => FeatureVerdict::OnNoObject,
        };
        out.features.push((p.id, verdict));
    }
    out.features.sort_by_key(|(id, _)| *id);
    out.grasps
        .sort_by(|a: &PlannedGrasp, b| b.quality.total_cmp(&a.quality));
    Ok(out)
}

pub(crate) fn add_times(sum: &mut StageTimes, t: &StageTimes) {
    sum.objects += t.objects;
    sum.pieces += t.pieces;
    sum.features += t.features;
    sum.candidate_sets += t.candidate_sets;
    sum.preshape += t.preshape;
    sum.fitting += t.fitting;
    sum.verification += t.verification;
    sum.quality += t.quality;
}

/// The paper's Figure 4(d): a planned grasp's preshape, at its wrist pose, closed along `by`'s
/// finger trajectories instead of its own. Verification only (the same height shifts), no refit:
/// it shows whether those trajectories would still reach the features.
pub fn reclose(
    grasp: &PlannedGrasp,
    by: Strategy,
    patches: &[SurfacePatch],
    cfg: Checked,
) -> Result<verification::Verified, Failure> {
    let (attempt, fitted) = reclose_inputs(grasp, by, patches, cfg)?;
    verification::verify(&attempt, &fitted)
}

/// [`reclose`] digit by digit at the fitted wrist pose (no height shifts): each digit's contact
/// or how its trajectory misses. What a drawing of Figure 4(d) shows.
pub fn reclose_each(
    grasp: &PlannedGrasp,
    by: Strategy,
    patches: &[SurfacePatch],
    cfg: Checked,
) -> Result<[Result<DigitContact, MissKind>; 3], Failure> {
    let (attempt, fitted) = reclose_inputs(grasp, by, patches, cfg)?;
    verification::sweep_each(&attempt, &fitted)
}

/// The attempt a grasp came from, closing along `by`, and its fitted wrist pose.
fn reclose_inputs<'a>(
    grasp: &PlannedGrasp,
    by: Strategy,
    patches: &'a [SurfacePatch],
    cfg: Checked<'a>,
) -> Result<(Attempt<'a>, Isometry3<f64>), Failure> {
    let (hand, params) = (cfg.hand(), cfg.params());
    let closure = Closure::new(grasp.preshape, by)?;
    let find = |id: u32| {
        patches
            .iter()
            .find(|p| p.id == id)
            .ok_or(Failure::MissingPatch { patch: id })
    };
    let targets = [
        find(grasp.set.thumb)?,
        find(grasp.finger_patches[0])?,
        find(grasp.finger_patches[1])?,
    ];
    let support = patches
        .iter()
        .find(|p| features::classify(p, hand, params) == FeatureVerdict::Support)
        .and_then(|p| p.plane());
    // The grasp's wrist already carries its own height shift; start from the fitted pose.
    let fitted = Translation3::new(0.0, 0.0, -grasp.height_shift) * grasp.wrist_pose;
    let attempt = Attempt {
        hand,
        closure,
        targets,
        support,
        walls: walls_of(patches.iter()),
        params,
        obstacles: None,
        twins: &[],
        extent: None,
    };
    Ok((attempt, fitted))
}

/// Plans one candidate set with one strategy. `patches` must hold the set's patches.
pub fn plan_set(
    set: &CandidateSet,
    strategy: Strategy,
    patches: &HashMap<u32, &SurfacePatch>,
    support: Option<&Plane>,
    cfg: Checked,
) -> Result<PlannedGrasp, Failure> {
    plan_set_among(set, strategy, patches, support, None, cfg)
}

/// [`plan_set`], checked against everything measured as [`plan_among`] checks every set.
pub fn plan_set_among(
    set: &CandidateSet,
    strategy: Strategy,
    patches: &HashMap<u32, &SurfacePatch>,
    support: Option<&Plane>,
    obstacles: Option<&Obstacles>,
    cfg: Checked,
) -> Result<PlannedGrasp, Failure> {
    let params = cfg.params();
    let obstacles = obstacles.filter(|_| params.collision_checks);
    let mut ids = set.fingers.clone();
    ids.push(set.thumb);
    let on = Planning {
        patches,
        support,
        walls: walls_of(patches.values().copied()),
        obstacles,
        twins: match obstacles {
            Some(_) => twins(patches.values().copied(), &ids),
            None => Vec::new(),
        },
        extent: hypothesis_extent(patches.values().copied(), support),
        cfg,
    };
    plan_set_timed(set, strategy, &on, &mut StageTimes::default())
}

/// The planes of the walls among `patches`.
fn walls_of<'a>(patches: impl Iterator<Item = &'a SurfacePatch>) -> Vec<Plane> {
    patches
        .filter(|p| p.wall && !p.support)
        .filter_map(|p| p.plane())
        .collect()
}

/// What every candidate set of one plan is planned on: the patches by id, the support plane
/// and the walls, the hand and the parameters.
struct Planning<'a> {
    patches: &'a HashMap<u32, &'a SurfacePatch>,
    support: Option<&'a Plane>,
    walls: Vec<Plane>,
    obstacles: Option<&'a Obstacles>,
    /// Pairs (a, b) and (b, a) of patches that are one surface, a among the features.
    twins: Vec<(u32, u32)>,
    /// The object's extent, when some of its sides are inferred (the box hypothesis).
    extent: Option<Extent>,
    cfg: Checked<'a>,
}

/// The extent of an object some of whose sides are inferred (`objects.hidden_faces`): its
/// own seen faces hide nothing beyond it from the seen-space check.
fn hypothesis_extent<'a>(
    patches: impl Iterator<Item = &'a SurfacePatch> + Clone,
    support: Option<&Plane>,
) -> Option<Extent> {
    let inferred = patches.clone().any(|p| p.inferred);
    support
        .filter(|_| inferred)
        .and_then(|s| Extent::of(patches, s))
}

/// Every pair of patches, one of them among `of`, that are one surface ([`Shape::same_surface`]),
/// both ways round. Only with range data, where the collision checks need them.
fn twins<'a>(
    patches: impl Iterator<Item = &'a SurfacePatch> + Clone,
    of: &[u32],
) -> Vec<(u32, u32)> {
    let shapes: Vec<(u32, Shape)> = patches
        .filter(|p| !p.support && !p.wall)
        .filter_map(|p| Shape::of(p).ok().map(|s| (p.id, s)))
        .collect();
    let mut out = Vec::new();
    for (a, sa) in shapes.iter().filter(|(id, _)| of.contains(id)) {
        for (b, sb) in &shapes {
            if a != b && sa.same_surface(sb) {
                out.push((*a, *b));
                out.push((*b, *a));
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

fn plan_set_timed(
    set: &CandidateSet,
    strategy: Strategy,
    on: &Planning,
    times: &mut StageTimes,
) -> Result<PlannedGrasp, Failure> {
    let Planning { patches, cfg, .. } = *on;
    let (hand, params) = (cfg.hand(), cfg.params());
    let thumb = patches[&set.thumb];
    let fingers: Vec<&SurfacePatch> = set.fingers.iter().map(|id| patches[id]).collect();
    let normal = timed(&mut times.preshape, || {
        preshape_choice::choose(set, thumb, &fingers, hand)
    })?;
    let first = plan_choice(
        set,
        strategy,
        on,
        times,
        normal.clone(),
        params.fit_candidates,
    );
    let Err(why) = first else { return first };
    if !params.accessible_abduction || !why.is_inaccessible() {
        return Err(why);
    }
    accessible_abduction(set, strategy, on, times, &normal, why)
}

/// The nearest abduction on a coarse grid that works, then halving steps back toward the
/// normals' own: the accessible abduction that deviates least from them, to within a degree.
/// The search samples thumb positions at twice the spacing (a quarter of the fits' cost); the
/// abduction it finds is planned again at the full resolution.
fn accessible_abduction(
    set: &CandidateSet,
    strategy: Strategy,
    on: &Planning,
    times: &mut StageTimes,
    normal: &PreshapeChoice,
    why: Failure,
) -> Result<PlannedGrasp, Failure> {
    let (hand, params) = (on.cfg.hand(), on.cfg.params());
    let coarse_params = PlannerParams {
        sampling_resolution: SEARCH_SAMPLING_FACTOR * params.sampling_resolution,
        ..*params
    };
    let coarse = Planning {
        patches: on.patches,
        support: on.support,
        walls: on.walls.clone(),
        obstacles: on.obstacles,
        twins: on.twins.clone(),
        extent: on.extent.clone(),
        cfg: on.cfg.with_params(&coarse_params),
    };
    let try_at = |a: f64, times: &mut StageTimes| {
        let choice = preshape_choice::with_abduction(normal, a);
        plan_choice(set, strategy, &coarse, times, choice, RETRY_FIT_CANDIDATES)
    };
    // The abductions two at a time, nearest first, on rayon's pool (a set that fails at every
    // one is the longest task a plane has); taken in order, as one after another would.
    let others = preshape_choice::other_abductions(normal, hand);
    let tried_in_pairs = others.chunks(2).flat_map(|pair| {
        let done: Vec<_> = pair
            .par_iter()
            .map(|&a| {
                let mut t = StageTimes::default();
                (a, try_at(a, &mut t), t)
            })
            .collect();
        done
    });
    // Verification is what costs (the collision checks): abductions that place the preshape but
    // whose grasps verification refuses count against a budget.
    let mut refused = 0;
    let mut tried = 0;
    for (a, result, t) in tried_in_pairs {
        add_times(times, &t);
        tried += 1;
        let mut best = match result {
            Ok(g) => g,
            Err(f) if f.is_inaccessible() => continue,
            Err(_) => {
                refused += 1;
                if refused >= MAX_REFUSED_ABDUCTIONS {
                    break;
                }
                continue;
            }
        };
        let (mut works, mut fails) = (a, normal.abduction);
        for _ in 0..preshape_choice::ABDUCTION_REFINEMENTS {
            let mid = 0.5 * (works + fails);
            match try_at(mid, times) {
                Ok(g) => (best, works) = (g, mid),
                Err(_) => fails = mid,
            }
        }
        let full = preshape_choice::with_abduction(normal, best.abduction);
        return Ok(
            plan_choice(set, strategy, on, times, full, params.fit_candidates).unwrap_or(best),
        );
    }
    Err(Failure::AtNoAbduction {
        normal: Box::new(why),
        tried,
    })
}

/// How much coarser the abduction search samples thumb positions than `sampling_resolution`.
const SEARCH_SAMPLING_FACTOR: f64 = 2.0;

/// Abductions whose placements verification refuses before the search gives up on a set.
const MAX_REFUSED_ABDUCTIONS: usize = 2;

/// Fitted thumb positions verified at each abduction the search tries (the normals' own gets
/// `fit_candidates`): a collision there is more often the abduction's fault than the position's.
const RETRY_FIT_CANDIDATES: usize = 2;

/// [`plan_set_timed`] at one preshape choice, verifying up to `candidates` fitted positions.
fn plan_choice(
    set: &CandidateSet,
    strategy: Strategy,
    on: &Planning,
    times: &mut StageTimes,
    choice: PreshapeChoice,
    candidates: usize,
) -> Result<PlannedGrasp, Failure> {
    let Planning {
        patches,
        support,
        cfg,
        ..
    } = *on;
    let (hand, params) = (cfg.hand(), cfg.params());
    let (choice, pre, targets) = timed(&mut times.preshape, || {
        let targets = [
            patches[&set.thumb],
            patches[&choice.finger_features[0]],
            patches[&choice.finger_features[1]],
        ];
        // On curved finger features the abduction depends on where the fingers meet them.
        let (choice, pre) = fitting::refine_abduction(hand, strategy, &choice, targets, params)?;
        Ok::<_, Failure>((choice, pre, targets))
    })?;
    let fits = timed(&mut times.fitting, || {
        fitting::fit_ranked(hand, &pre, &choice, targets, params, candidates)
    })?;
    let attempt = Attempt {
        hand,
        closure: Closure::own(pre),
        targets,
        support: support.copied(),
        walls: on.walls.clone(),
        params,
        obstacles: on.obstacles,
        twins: &on.twins,
        extent: on
            .extent
            .as_ref()
            .filter(|_| targets.iter().any(|t| t.inferred)),
    };
    // The best-fitting thumb position first; where its grasp is not valid (a collision, a
    // contact at an edge or where nothing was measured), the next ones. A miss ends the search
    // as it always has: the next positions fit worse.
    let mut first_invalid = None;
    let mut found = None;
    for fit in fits {
        match timed(&mut times.verification, || {
            verification::verify(&attempt, &fit.wrist)
        }) {
            Ok(v) => {
                found = Some((fit, v));
                break;
            }
            Err(f) if f.is_invalid_grasp() => {
                first_invalid.get_or_insert(f);
            }
            Err(f) => return Err(first_invalid.unwrap_or(f)),
        }
    }
    let Some((fit, ver)) = found else {
        return Err(first_invalid.expect("at least one fit was verified"));
    };
    let mut g = timed(&mut times.quality, || {
        finish(set, strategy, &choice, pre, fit, ver, hand, params)
    })?;
    if on.obstacles.is_some() {
        g.approach_distance = params.approach_distance;
    }
    Ok(g)
}

/// Contact posture check, friction, ranking and the published trajectories.
#[allow(clippy::too_many_arguments)]
fn finish(
    set: &CandidateSet,
    strategy: Strategy,
    choice: &PreshapeChoice,
    pre: Preshape,
    fit: fitting::Fit,
    ver: verification::Verified,
    hand: &HandModel,
    params: &PlannerParams,
) -> Result<PlannedGrasp, Failure> {
    let q_contact = ver.contacts.clone().map(|c| c.closure_contact);
    let q0 = pre.closure_range().0;
    let contact_posture = pre.posture_at(q_contact);
    hand.check_posture(&contact_posture)?;

    let planar: Vec<PlanarContact> = ver
        .contacts
        .iter()
        .map(|c| {
            let push = horizontal_direction(&-c.normal).unwrap_or(-c.normal);
            PlanarContact {
                point: P2::new(c.point.x, c.point.y),
                push: V2::new(push.x, push.y).normalize(),
            }
        })
        .collect();
    let mu = quality::min_friction(&planar).ok_or(Failure::NoEquilibrium)?;
    if mu > params.max_friction_coefficient {
        return Err(Failure::InsufficientFriction {
            needed: mu,
            max: params.max_friction_coefficient,
        });
    }
    let deviation = (ver
        .contacts
        .iter()
        .map(|c| c.closure_angle().powi(2))
        .sum::<f64>()
        / 3.0)
        .sqrt();
    let n = params.trajectory_points;
    let grasp_posture = (0..n)
        .map(|k| {
            let f = k as f64 / (n - 1) as f64;
            TrajectoryPoint {
                fraction: f,
                posture: pre.posture_at(q_contact.map(|qc| q0 + f * (qc - q0))),
            }
        })
        .collect();
    let fingers: Vec<String> = set.fingers.iter().map(|f| f.to_string()).collect();
    Ok(PlannedGrasp {
        id: format!("{}-t{}-f{}", strategy, set.thumb, fingers.join("+")),
        strategy,
        set: set.clone(),
        finger_patches: choice.finger_features,
        wrist_pose: ver.wrist,
        aperture: choice.aperture,
        abduction: choice.abduction,
        preshape: pre,
        pre_grasp_posture: pre.posture(),
        grasp_posture,
        contacts: ver.contacts,
        distance_variance: fit.variance,
        min_friction_coefficient: mu,
        // Set with the object's frame once the grasp is in the planning frame.
        epsilon: None,
        preshape_deviation: deviation,
        height_shift: ver.height_shift,
        quality: quality::score(mu, fit.variance, deviation),
        approach_distance: 0.0,
        object: 0,
    })
}
