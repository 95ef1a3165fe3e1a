//! Ferrari–Canny ε against geometry worked out by hand (two contacts never close in 3-D; a slab
//! whose sides slope more than the friction cone has no closure, and one at a larger μ has) and
//! against independent computations in the test: every supporting hyperplane of the wrench set
//! by brute force over all its six-point subsets, and its support function in many directions.

use nalgebra::DMatrix;
use preshape_core::geometry::{P3, V3};
use preshape_core::planning::wrench::{
    contacts_of, edge_wrenches, epsilon_l1, epsilon_linf, WrenchContact, WrenchFrame,
};
use rand::{Rng, SeedableRng};

type W = [f64; 6];

fn contact(p: [f64; 3], n: [f64; 3]) -> WrenchContact {
    WrenchContact {
        point: P3::new(p[0], p[1], p[2]),
        normal: V3::new(n[0], n[1], n[2]).normalize(),
    }
}

/// ε, which every case here can compute.
fn eps(contacts: &[WrenchContact], frame: &WrenchFrame, mu: f64, edges: usize) -> f64 {
    epsilon_l1(contacts, frame, mu, edges).expect("an ε")
}

fn frame(radius: f64) -> WrenchFrame {
    WrenchFrame {
        origin: P3::origin(),
        radius,
    }
}

/// A thumb on one side of a 60 × 40 × 80 mm box and two fingers opposite, 15 mm either side.
fn box_grasp() -> Vec<WrenchContact> {
    vec![
        contact([-0.03, 0.0, 0.0], [-1.0, 0.0, 0.0]),
        contact([0.03, 0.015, 0.0], [1.0, 0.0, 0.0]),
        contact([0.03, -0.015, 0.0], [1.0, 0.0, 0.0]),
    ]
}

/// The least distance from the origin to a hyperplane through six of `pts` with all of them on
/// one side, or 0 when the origin is not strictly inside: every subset tried, each plane from
/// an SVD (not the planner's cofactors).
fn brute_force_depth(pts: &[W]) -> f64 {
    let n = pts.len();
    let mut best = f64::INFINITY;
    let mut idx = [0, 1, 2, 3, 4, 5];
    loop {
        if let Some((normal, offset)) = plane_through(pts, &idx) {
            let side: Vec<f64> = pts.iter().map(|p| dot(&normal, p) - offset).collect();
            let tol = 1e-12;
            let above = side.iter().all(|s| *s <= tol);
            let below = side.iter().all(|s| *s >= -tol);
            if above || below {
                // The origin's signed depth on the points' side.
                let depth = if above { offset } else { -offset };
                best = best.min(depth);
            }
        }
        if !next_subset(&mut idx, n) {
            break;
        }
    }
    if best.is_finite() {
        best.max(0.0)
    } else {
        0.0
    }
}

fn plane_through(pts: &[W], idx: &[usize; 6]) -> Option<(W, f64)> {
    let o = pts[idx[0]];
    let m = DMatrix::from_fn(5, 6, |r, c| pts[idx[r + 1]][c] - o[c]);
    // The normal spans the null space of the five differences: the eigenvector of mᵀm with
    // eigenvalue 0, unique when the next one is not 0 too.
    let eig = (m.transpose() * &m).symmetric_eigen();
    let mut order: Vec<usize> = (0..6).collect();
    order.sort_by(|a, b| eig.eigenvalues[*a].total_cmp(&eig.eigenvalues[*b]));
    if eig.eigenvalues[order[1]] < 1e-12 {
        return None;
    }
    let v = eig.eigenvectors.column(order[0]);
    let n: W = std::array::from_fn(|k| v[k] / v.norm());
    Some((n, dot(&n, &o)))
}

fn next_subset(idx: &mut [usize; 6], n: usize) -> bool {
    let k = idx.len();
    let mut i = k;
    while i > 0 {
        i -= 1;
        if idx[i] < n - k + i {
            idx[i] += 1;
            for j in i + 1..k {
                idx[j] = idx[j - 1] + 1;
            }
            return true;
        }
    }
    false
}

fn dot(a: &W, b: &W) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The support function of the wrench set in direction `u`: its farthest edge wrench.
fn l1_support(per_contact: &[Vec<W>], u: &W) -> f64 {
    per_contact
        .iter()
        .flatten()
        .map(|w| dot(u, w))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The support function of the L∞ set in direction `u`: each contact's cone cut at unit normal
/// force reaches farthest at the origin or at an edge wrench, and a Minkowski sum's support is
/// the sum of its parts'.
fn linf_support(per_contact: &[Vec<W>], u: &W) -> f64 {
    per_contact
        .iter()
        .map(|ws| ws.iter().map(|w| dot(u, w)).fold(0.0, f64::max))
        .sum()
}

fn random_unit(rng: &mut rand::rngs::StdRng) -> W {
    loop {
        let v: W = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let n = dot(&v, &v).sqrt();
        if n > 0.1 && n <= 1.0 {
            return v.map(|x| x / n);
        }
    }
}

/// The least support over many directions, each refined by a local search: an upper bound on
/// ε (the ball's radius is at most the support in any direction).
fn least_support(support: impl Fn(&W) -> f64, seed: u64) -> f64 {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut starts: Vec<(f64, W)> = (0..20_000)
        .map(|_| {
            let u = random_unit(&mut rng);
            (support(&u), u)
        })
        .collect();
    starts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best = starts[0].0;
    for (mut h, mut u) in starts.into_iter().take(20) {
        let mut step = 0.2;
        while step > 1e-7 {
            let mut moved = false;
            for _ in 0..40 {
                let d = random_unit(&mut rng);
                let mut v: W = std::array::from_fn(|k| u[k] + step * d[k]);
                let n = dot(&v, &v).sqrt();
                v.iter_mut().for_each(|x| *x /= n);
                let hv = support(&v);
                if hv < h {
                    (h, u, moved) = (hv, v, true);
                }
            }
            if !moved {
                step *= 0.5;
            }
        }
        best = best.min(h);
    }
    best
}

#[test]
fn two_contacts_never_close_in_three_dimensions() {
    // Point contacts with friction cannot resist a torque about the line through them.
    let pair = [
        contact([-0.03, 0.0, 0.0], [-1.0, 0.0, 0.0]),
        contact([0.03, 0.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    for mu in [0.3, 1.0, 3.0] {
        assert_eq!(eps(&pair, &frame(0.05), mu, 8), 0.0, "μ {mu}");
    }
}

#[test]
fn a_slab_whose_sides_slope_past_the_friction_cone_has_no_closure() {
    // The slab: sides whose outward normals rise 29° above horizontal. Squeezing pushes
    // the object down, and friction can hold it up only if μ > tan 29° = 0.554. The 8-edge
    // pyramid lies inside the μ cone and holds the μ·cos 22.5° one.
    let rise = 29f64.to_radians();
    let (c, s) = (rise.cos(), rise.sin());
    let slab = [
        contact([-0.04, 0.0, 0.012], [-c, 0.0, s]),
        contact([0.04, 0.02, 0.012], [c, 0.0, s]),
        contact([0.04, -0.02, 0.012], [c, 0.0, s]),
    ];
    assert_eq!(eps(&slab, &frame(0.07), 0.5, 8), 0.0);
    // 0.65 · cos 22.5° = 0.60 > 0.554: closure.
    assert!(eps(&slab, &frame(0.07), 0.65, 8) > 1e-4);
    // The same sides upright close at μ 0.5.
    let upright = [
        contact([-0.04, 0.0, 0.012], [-1.0, 0.0, 0.0]),
        contact([0.04, 0.02, 0.012], [1.0, 0.0, 0.0]),
        contact([0.04, -0.02, 0.012], [1.0, 0.0, 0.0]),
    ];
    assert!(eps(&upright, &frame(0.07), 0.5, 8) > 1e-3);
}

#[test]
fn epsilon_equals_the_brute_force_hull() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let mut cases = vec![(box_grasp(), 0.5, 0.05)];
    // Both fingers at one point (a two-feature set's fingers can nearly meet) and a thumb
    // between two fingers at different heights.
    cases.push((
        vec![
            contact([-0.03, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            contact([0.03, 0.0, 0.01], [1.0, 0.0, 0.0]),
            contact([0.03, 0.0, 0.01], [1.0, 0.0, 0.0]),
        ],
        0.5,
        0.05,
    ));
    cases.push((
        vec![
            contact([-0.03, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            contact([0.03, 0.01, 0.02], [1.0, 0.0, 0.0]),
            contact([0.03, -0.01, -0.02], [1.0, 0.0, 0.0]),
        ],
        0.8,
        0.05,
    ));
    // A side grasp of the cuboid bag: all three contacts in one vertical plane, normals
    // parallel (a thumb between fingers 24 mm apart in height).
    cases.push((
        vec![
            contact([-0.03, 0.0, 0.0399], [-1.0, 0.0, 0.0]),
            contact([0.03, 0.0, 0.0279], [1.0, 0.0, 0.0]),
            contact([0.03, 0.0, 0.0519], [1.0, 0.0, 0.0]),
        ],
        0.5,
        0.06,
    ));
    // Three contacts on a sphere of radius 40 mm at random, normals outward.
    for _ in 0..4 {
        let pts: Vec<WrenchContact> = (0..3)
            .map(|_| {
                let v = V3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-0.4..0.4),
                )
                .normalize();
                contact([0.04 * v.x, 0.04 * v.y, 0.04 * v.z], [v.x, v.y, v.z])
            })
            .collect();
        cases.push((pts, rng.random_range(0.3..0.9), 0.04));
    }
    let mut closed = 0;
    for (i, (contacts, mu, radius)) in cases.iter().enumerate() {
        for edges in [4, 6, 8] {
            let e = eps(contacts, &frame(*radius), *mu, edges);
            let all = edge_wrenches(contacts, &frame(*radius), *mu, edges).concat();
            let truth = brute_force_depth(&all);
            assert!(
                (e - truth).abs() < 1e-6,
                "case {i}, {edges} edges: ε {e} against {truth} (μ {mu})"
            );
            closed += usize::from(truth > 0.0);
        }
    }
    assert!(
        closed >= 9,
        "the cases should include closed grasps: {closed}"
    );
}

#[test]
fn the_epsilon_ball_fits_the_wrench_set_and_touches_its_boundary() {
    let contacts = box_grasp();
    let f = frame(0.05);
    let e = eps(&contacts, &f, 0.5, 8);
    let per = edge_wrenches(&contacts, &f, 0.5, 8);
    assert!(e > 0.0);
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    for _ in 0..20_000 {
        let u = random_unit(&mut rng);
        assert!(l1_support(&per, &u) >= e - 1e-9);
    }
    let least = least_support(|u| l1_support(&per, u), 1);
    assert!(least <= e * 1.01, "least support {least} against ε {e}");
}

#[test]
fn the_linf_epsilon_is_the_least_support_of_the_minkowski_sum_and_within_its_l1_bounds() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let side = vec![
        contact([-0.03, 0.0, 0.0399], [-1.0, 0.0, 0.0]),
        contact([0.03, 0.0, 0.0279], [1.0, 0.0, 0.0]),
        contact([0.03, 0.0, 0.0519], [1.0, 0.0, 0.0]),
    ];
    let pair = vec![
        contact([-0.03, 0.0, 0.0], [-1.0, 0.0, 0.0]),
        contact([0.03, 0.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    let mut cases = vec![
        (box_grasp(), 0.5, 0.05),
        (side, 0.5, 0.06),
        (pair, 1.0, 0.05),
    ];
    for _ in 0..3 {
        let pts: Vec<WrenchContact> = (0..3)
            .map(|_| {
                let v = random_unit(&mut rng);
                let v = V3::new(v[0], v[1], 0.4 * v[2]).normalize();
                contact([0.04 * v.x, 0.04 * v.y, 0.04 * v.z], [v.x, v.y, v.z])
            })
            .collect();
        cases.push((pts, rng.random_range(0.3..0.9), 0.04));
    }
    let mut closed = 0;
    for (i, (contacts, mu, radius)) in cases.iter().enumerate() {
        for edges in [4, 6] {
            let f = frame(*radius);
            let linf = epsilon_linf(contacts, &f, *mu, edges).expect("an L∞ ε");
            let l1 = eps(contacts, &f, *mu, edges);
            let n = contacts.len() as f64;
            assert!(
                l1 <= linf + 1e-9 && linf <= n * l1 + 1e-9,
                "case {i}, {edges} edges: L1 {l1}, L∞ {linf}"
            );
            let per = edge_wrenches(contacts, &f, *mu, edges);
            for _ in 0..2000 {
                let u = random_unit(&mut rng);
                assert!(
                    linf_support(&per, &u) >= linf - 1e-9,
                    "case {i}: ball outside"
                );
            }
            let least = least_support(|u| linf_support(&per, u), 3);
            assert!(
                least <= linf * 1.01 + 1e-6,
                "case {i}, {edges} edges: least support {least} against L∞ ε {linf}"
            );
            closed += usize::from(linf > 0.0);
        }
    }
    assert!(
        closed >= 6,
        "the cases should include closed grasps: {closed}"
    );
    // More points than the set may have: four contacts at 8 edges would be 9⁴.
    let four = [box_grasp(), box_grasp()[..1].to_vec()].concat();
    assert_eq!(epsilon_linf(&four, &frame(0.05), 0.5, 8), None);
}

#[test]
fn more_friction_never_lowers_epsilon_and_bad_inputs_give_nothing() {
    let contacts = box_grasp();
    let f = frame(0.05);
    let mut last = 0.0;
    for mu in [0.2, 0.4, 0.6, 0.8] {
        let e = eps(&contacts, &f, mu, 8);
        assert!(e >= last - 1e-12, "μ {mu}: {e} < {last}");
        last = e;
    }
    // The pyramid of μ·cos 22.5°, which the μ pyramid holds, gives less.
    let eight = eps(&contacts, &f, 0.5, 8);
    let inner = eps(&contacts, &f, 0.5 * (std::f64::consts::PI / 8.0).cos(), 8);
    assert!(inner < eight, "{inner} {eight}");
    // Out-of-range cones and frames give nothing rather than a wrong figure.
    assert_eq!(epsilon_l1(&contacts, &f, 0.5, 17), None);
    assert_eq!(epsilon_l1(&contacts, &frame(0.0), 0.5, 8), None);
    assert_eq!(epsilon_l1(&contacts, &f, f64::NAN, 8), None);
}

/// The triangular prism (60 mm sides, 50 mm high) on the table, as exact patches.
fn prism_on_table() -> Vec<preshape_core::surface::SurfacePatch> {
    let mut patches = preshape_sim::Solid::triangular_prism(0.060, 0.050)
        .patches(1)
        .unwrap();
    patches.push(preshape_sim::table_patch(100, 0.3));
    patches
}

#[test]
fn a_prisms_grasps_close_in_three_dimensions_only_when_their_faces_allow_it() {
    // On the triangular prism's faces, 60° apart (inward normals 120° apart), a thumb on one
    // face and both fingers on another need μ ≥ tan 30° = 0.577 even in the aperture plane, so
    // no closure at 0.5, whose pyramid lies inside the 0.5 cone. Each planned grasp's ε, at 0.5
    // and at 1.0, is the brute-force hull's on its contacts (torques about the prism's centre).
    use preshape_core::planning::planner::plan;
    use preshape_core::HandModel;
    let patches = prism_on_table();
    let planned = plan(&patches, &HandModel::default(), &Default::default()).unwrap();
    let centre = WrenchFrame {
        origin: P3::new(0.0, 0.0, 0.025),
        radius: 0.05,
    };
    let (mut pairs, mut threes) = (0, 0);
    for g in &planned.grasps {
        let cs = contacts_of(g);
        for mu in [0.5, 1.0] {
            let e = eps(&cs, &centre, mu, 8);
            let truth = brute_force_depth(&edge_wrenches(&cs, &centre, mu, 8).concat());
            assert!(
                (e - truth).abs() < 1e-6,
                "{} at μ {mu}: {e} against {truth}",
                g.id
            );
        }
        let e = eps(&cs, &centre, 0.5, 8);
        if g.set.fingers.len() == 1 {
            assert!(
                (g.min_friction_coefficient - 30f64.to_radians().tan()).abs() < 0.01,
                "{}",
                g.id
            );
            assert_eq!(e, 0.0, "{} closes at μ 0.5", g.id);
            pairs += 1;
        } else {
            // Thumb and fingers on three faces need no friction in the plane.
            assert!(e > 1e-3, "{}: {e}", g.id);
            threes += 1;
        }
    }
    assert!(pairs > 0 && threes > 0, "{pairs} {threes}");
}

/// The grasps of a shipped bag's first pair (both striper views), replayed with the defaults.
fn bag_grasps(name: &str) -> Vec<preshape_core::PlannedGrasp> {
    let msgs = preshape_ros::bag::read(std::path::Path::new(&format!(
        "{}/bags/{name}.mcap",
        env!("CARGO_MANIFEST_DIR")
    )))
    .unwrap();
    let mut pairs = Vec::new();
    preshape_ros::session::replay_stream(
        msgs.iter().map(Ok),
        &preshape_ros::session::ReplayOptions::default(),
        &preshape_core::PlannerConfig::default(),
        &preshape_core::SegmentationParams::default(),
        None::<&mut preshape_ros::bag::BagWriter<std::io::BufWriter<std::fs::File>>>,
        |r: &preshape_ros::session::PairOutput, _| pairs.push(r.plan.grasps.clone()),
        |_| {},
    )
    .unwrap();
    pairs.swap_remove(0)
}

#[test]
fn measured_grasps_nearly_degenerate_wrench_sets_get_the_brute_force_epsilon() {
    // On the cuboid bag the contacts are coplanar with normals parallel to within a degree, and
    // the cylinder's side grasps have two fingers on one curved strip: each contact's eight
    // cone edges lie on one ellipse, so the wrench sets are far from general position.
    let mut checked = 0;
    for (name, mu) in [("cuboid", 0.5), ("cylinder", 1.0)] {
        for g in bag_grasps(name) {
            let cs = contacts_of(&g);
            let mid = g
                .contacts
                .iter()
                .fold(V3::zeros(), |s, c| s + c.point.coords)
                / 3.0;
            let f = WrenchFrame {
                origin: P3::from(mid + V3::new(0.0, 0.001, -0.005)),
                radius: 0.05,
            };
            let e = eps(&cs, &f, mu, 8);
            let truth = brute_force_depth(&edge_wrenches(&cs, &f, mu, 8).concat());
            assert!(
                (e - truth).abs() < 1e-9,
                "{name} {} at μ {mu}: ε {e} against {truth}",
                g.id
            );
            // Finer cones are computed too, and hold the coarser one's set.
            let fine = epsilon_l1(&cs, &f, mu, 16).expect("an ε with 16 edges");
            assert!(fine >= e - 1e-9, "{}: {fine} < {e}", g.id);
            checked += 1;
        }
    }
    assert!(checked >= 20, "{checked} grasps");
}

/// The slab: 96 × 96 mm at the table, 24 mm high, its four sides leaning in so that
/// their outward normals rise 29° above horizontal (a 69.4 mm square on top).
fn sloped_slab() -> Vec<preshape_core::surface::SurfacePatch> {
    use preshape_sim::{Face, Solid};
    let (b, h) = (0.048, 0.024);
    let t = b - h * 29f64.to_radians().tan();
    let corner = |s: f64, x: f64, y: f64, z: f64| P3::new(s * x, s * y, z);
    let ring = |s: f64, z: f64| {
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, y)| corner(s, x, y, z))
    };
    let (low, high) = (ring(b, 0.0), ring(t, h));
    let mut faces = vec![
        Face {
            polygon: high.to_vec(),
            normal: V3::z(),
            label: 1,
        },
        Face {
            polygon: low.iter().rev().copied().collect(),
            normal: -V3::z(),
            label: 2,
        },
    ];
    for i in 0..4 {
        let j = (i + 1) % 4;
        let polygon = vec![low[i], low[j], high[j], high[i]];
        let normal = (low[j] - low[i]).cross(&(high[i] - low[i])).normalize();
        faces.push(Face {
            polygon,
            normal,
            label: 3 + i as u32,
        });
    }
    let slab = Solid {
        name: "sloped slab".into(),
        faces,
    };
    assert!(slab.faces.iter().all(preshape_sim::face_is_consistent));
    let mut patches = slab.patches(1).unwrap();
    patches.push(preshape_sim::table_patch(100, 0.3));
    patches
}

#[test]
fn grasps_on_sides_sloping_past_the_friction_cone_get_no_epsilon_and_rank_last() {
    // Each side's inward normal points 29° below horizontal: a fingertip's force pushes the
    // slab down unless friction holds it, which needs μ > tan 29° = 0.554 (0.6 with the 8-edge
    // pyramid's cos 22.5°). The planar μ cannot see it: in the aperture plane the sides oppose.
    use preshape_core::planning::planner::plan;
    use preshape_core::HandModel;
    let patches = sloped_slab();
    let mut cfg = preshape_core::PlannerConfig::default();
    cfg.planner.cone_edges = 8;
    let at_half = plan(&patches, &HandModel::default(), &cfg.planner).unwrap();
    assert!(!at_half.grasps.is_empty());
    for g in &at_half.grasps {
        assert!(g.min_friction_coefficient < 0.01, "{}", g.id);
        assert_eq!(g.epsilon, Some(0.0), "{} closes at μ 0.5", g.id);
        assert_eq!(g.quality, 0.0, "{}", g.id);
    }
    cfg.planner.wrench_friction = 0.7;
    let at_more = plan(&patches, &HandModel::default(), &cfg.planner).unwrap();
    assert!(at_more
        .grasps
        .iter()
        .all(|g| g.epsilon.unwrap() > 0.0 && g.quality > 0.0));
}

#[test]
fn closed_grasps_rank_first_and_the_papers_ranking_stays_available() {
    // On the triangular prism a thumb and both fingers on two faces need μ = tan 30° in the
    // aperture plane (no closure at 0.5); on three faces none. By ε the three-face grasps all
    // come first; by the paper's ranking the order is its quality, which ε does not change.
    use preshape_core::planning::planner::plan;
    use preshape_core::planning::quality::score;
    use preshape_core::HandModel;
    let patches = prism_on_table();
    let mut cfg = preshape_core::PlannerConfig::default();
    let by_eps = plan(&patches, &HandModel::default(), &cfg.planner).unwrap();
    let kinds: Vec<usize> = by_eps.grasps.iter().map(|g| g.set.fingers.len()).collect();
    let first_pair = kinds
        .iter()
        .position(|k| *k == 1)
        .expect("a two-face grasp");
    assert!(
        kinds[..first_pair].iter().all(|k| *k == 2) && first_pair > 0,
        "{kinds:?}"
    );
    assert!(kinds[first_pair..].iter().all(|k| *k == 1), "{kinds:?}");
    cfg.planner.rank_by_epsilon = false;
    let paper = plan(&patches, &HandModel::default(), &cfg.planner).unwrap();
    for w in paper.grasps.windows(2) {
        assert!(w[0].quality >= w[1].quality);
    }
    for g in &paper.grasps {
        let s = score(
            g.min_friction_coefficient,
            g.distance_variance,
            g.preshape_deviation,
        );
        assert!(
            (g.quality - s).abs() < 1e-12,
            "{}: {} against {s}",
            g.id,
            g.quality
        );
        assert!(g.epsilon.is_some(), "{}: ε is computed either way", g.id);
    }
}
