//! The split itself: the measured points on a voxel grid, joined by 26-adjacency with a
//! disjoint-set forest, each patch given to the component holding most of its points; each
//! object's upright box; and which objects to plan.

use super::hidden::infer_hidden_faces;
use super::params::{ObjectParams, Selection};
use super::scene_object::{OrientedBox, SceneObject};
use crate::geometry::{Plane, P3, V3};
use crate::surface::SurfacePatch;
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion};
use std::collections::HashMap;

/// Cells are addressed by these; a million-cell span each way is far beyond any workspace.
type Cell = (i32, i32, i32);

/// The objects among `points`, as [`group`] finds them; with `objects.hidden_faces`, each
/// box-like object's sides that no view saw are added to `patches` and to its patch list
/// ([`infer_hidden_faces`]).
pub fn find(
    points: &[(P3, u32)],
    patches: &mut Vec<SurfacePatch>,
    params: &ObjectParams,
) -> Vec<SceneObject> {
    let mut objects = group(points, patches, params);
    if params.hidden_faces {
        infer_hidden_faces(patches, &mut objects);
    }
    objects
}

/// The objects among `points` (planning frame, each with its patch id, 0 for none; the
/// support's points may be among them) and the patches they come from. Only points of a patch
/// take part: a point in no patch is too uncertain to bridge two objects. Objects are ordered
/// by point count, most first; an object that holds the majority of no patch's points is left
/// out (a few stray points of a patch that is mostly elsewhere).
pub fn group(
    points: &[(P3, u32)],
    patches: &[SurfacePatch],
    params: &ObjectParams,
) -> Vec<SceneObject> {
    let support = patches.iter().find(|p| p.support).and_then(|p| p.plane());
    let up = support.as_ref().map_or(V3::z(), |s| s.normal.into_inner());
    let keyed = keyed_points(points, patches, params, support.as_ref());
    let (cell_of_member, component_of_cell, components) = connected_cells(&keyed);
    let (component_points, votes) = points_and_votes(
        points,
        &keyed,
        &cell_of_member,
        &component_of_cell,
        components,
    );
    let mut patches_of = patches_by_component(&votes, components);
    let mut component_points = component_points;
    super::back_to_back::merge(
        &mut component_points,
        &mut patches_of,
        points,
        patches,
        params.max_hidden_width,
    );
    let mut objects: Vec<SceneObject> = component_points
        .iter()
        .zip(patches_of)
        .filter(|(_, ps)| !ps.is_empty())
        .map(|(idx, mut ps)| {
            ps.sort_unstable();
            let pts: Vec<P3> = idx.iter().map(|&i| points[i].0).collect();
            let centroid = P3::from(pts.iter().map(|p| p.coords).sum::<V3>() / pts.len() as f64);
            SceneObject {
                id: 0,
                patches: ps,
                centroid,
                bounding_box: upright_box(&pts, &centroid, &up, support.as_ref()),
                point_count: pts.len() as u32,
            }
        })
        .collect();
    objects.sort_by(|a, b| {
        b.point_count
            .cmp(&a.point_count)
            .then(a.patches.cmp(&b.patches))
    });
    for (k, o) in objects.iter_mut().enumerate() {
        o.id = k as u32 + 1;
    }
    objects
}

/// Every point that takes part (in an object's patch, at least `min_height` above the
/// support), keyed by its cell and sorted. Sorting (not hashing) keeps the cost n log n
/// whatever the coordinates a peer sends.
fn keyed_points(
    points: &[(P3, u32)],
    patches: &[SurfacePatch],
    params: &ObjectParams,
    support: Option<&Plane>,
) -> Vec<(Cell, u32)> {
    let height = |p: &P3| support.map_or(f64::INFINITY, |s| s.signed_distance(p));
    let max_id = patches.iter().map(|p| p.id).max().unwrap_or(0) as usize;
    let mut in_object = vec![false; max_id + 1];
    for p in patches.iter().filter(|p| !p.support && !p.wall) {
        in_object[p.id as usize] = true;
    }
    let cell_size = params.separation / (2.0 * 3f64.sqrt());
    let cell_of = |p: &P3| -> Option<Cell> {
        let c = p.coords / cell_size;
        let ok = c.iter().all(|v| v.is_finite() && v.abs() < 1e6);
        ok.then(|| (c.x.floor() as i32, c.y.floor() as i32, c.z.floor() as i32))
    };
    let mut keyed: Vec<(Cell, u32)> = points
        .iter()
        .enumerate()
        .filter(|(_, (p, label))| {
            let l = *label as usize;
            l != 0 && in_object.get(l).copied().unwrap_or(false) && height(p) >= params.min_height
        })
        .filter_map(|(i, (p, _))| cell_of(p).map(|c| (c, i as u32)))
        .collect();
    keyed.sort_unstable();
    keyed
}

/// The occupied cells joined with their neighbours: each keyed point's cell, each cell's
/// component (numbered in cell order), and how many components.
fn connected_cells(keyed: &[(Cell, u32)]) -> (Vec<u32>, Vec<usize>, usize) {
    let mut cells: Vec<Cell> = Vec::new();
    let mut cell_of_member: Vec<u32> = Vec::with_capacity(keyed.len());
    for (c, _) in keyed {
        if cells.last() != Some(c) {
            cells.push(*c);
        }
        cell_of_member.push(cells.len() as u32 - 1);
    }
    let mut sets = DisjointSets::new(cells.len());
    for (a, &(x, y, z)) in cells.iter().enumerate() {
        for (dx, dy, dz) in FORWARD {
            if let Ok(b) = cells.binary_search(&(x + dx, y + dy, z + dz)) {
                sets.union(a, b);
            }
        }
    }
    let mut component_of_root = vec![usize::MAX; cells.len()];
    let mut component_of_cell = Vec::with_capacity(cells.len());
    let mut components = 0;
    for cell in 0..cells.len() {
        let root = sets.find(cell);
        if component_of_root[root] == usize::MAX {
            component_of_root[root] = components;
            components += 1;
        }
        component_of_cell.push(component_of_root[root]);
    }
    (cell_of_member, component_of_cell, components)
}

/// Each component's points, and each patch's points per component (counted a cell at a time:
/// the points of a cell are adjacent).
#[allow(clippy::type_complexity)]
fn points_and_votes(
    points: &[(P3, u32)],
    keyed: &[(Cell, u32)],
    cell_of_member: &[u32],
    component_of_cell: &[usize],
    components: usize,
) -> (Vec<Vec<usize>>, HashMap<(u32, usize), u32>) {
    let mut component_points: Vec<Vec<usize>> = vec![Vec::new(); components];
    let mut votes: HashMap<(u32, usize), u32> = HashMap::new();
    let mut run: Vec<(u32, u32)> = Vec::new();
    let mut k = 0;
    while k < keyed.len() {
        let cell = cell_of_member[k] as usize;
        let c = component_of_cell[cell];
        run.clear();
        while k < keyed.len() && cell_of_member[k] as usize == cell {
            let i = keyed[k].1 as usize;
            component_points[c].push(i);
            let label = points[i].1;
            match run.iter_mut().find(|(l, _)| *l == label) {
                Some(e) => e.1 += 1,
                None => run.push((label, 1)),
            }
            k += 1;
        }
        for &(label, n) in &run {
            *votes.entry((label, c)).or_default() += n;
        }
    }
    (component_points, votes)
}

/// Each component's patches: a patch goes to the component holding most of its points.
fn patches_by_component(votes: &HashMap<(u32, usize), u32>, components: usize) -> Vec<Vec<u32>> {
    let mut best: HashMap<u32, (usize, u32)> = HashMap::new();
    for (&(patch, c), &n) in votes {
        let e = best.entry(patch).or_insert((c, n));
        if n > e.1 || (n == e.1 && c < e.0) {
            *e = (c, n);
        }
    }
    let mut patches_of: Vec<Vec<u32>> = vec![Vec::new(); components];
    for (&patch, &(c, _)) in &best {
        patches_of[c].push(patch);
    }
    patches_of
}

/// The objects `params.selection` picks, in the order their grasps rank (all: by id).
pub fn select<'a>(objects: &'a [SceneObject], params: &ObjectParams) -> Vec<&'a SceneObject> {
    match params.selection {
        Selection::All => objects.iter().collect(),
        Selection::Largest => objects.iter().take(1).collect(),
        Selection::Nearest => {
            let q = P3::from(params.point);
            objects
                .iter()
                .min_by(|a, b| {
                    let (da, db) = ((a.centroid - q).norm(), (b.centroid - q).norm());
                    da.total_cmp(&db).then(a.id.cmp(&b.id))
                })
                .into_iter()
                .collect()
        }
    }
}

/// The 13 neighbours of a cell that come after it: each adjacent pair is visited once.
const FORWARD: [Cell; 13] = [
    (1, 0, 0),
    (-1, 1, 0),
    (0, 1, 0),
    (1, 1, 0),
    (-1, -1, 1),
    (0, -1, 1),
    (1, -1, 1),
    (-1, 0, 1),
    (0, 0, 1),
    (1, 0, 1),
    (-1, 1, 1),
    (0, 1, 1),
    (1, 1, 1),
];

/// The box of `pts` with z along `up`, its horizontal axes those of the least-area rectangle
/// around the points seen from above (x along its longer side), its bottom on the support
/// where there is one.
fn upright_box(
    pts: &[P3],
    centroid: &P3,
    up: &V3,
    support: Option<&crate::geometry::Plane>,
) -> OrientedBox {
    let seed = if up.x.abs() < 0.9 { V3::x() } else { V3::y() };
    let e1 = (seed - up * up.dot(&seed)).normalize();
    let e2 = up.cross(&e1);
    let flat: Vec<[f64; 2]> = pts
        .iter()
        .map(|p| {
            let d = p - centroid;
            [d.dot(&e1), d.dot(&e2)]
        })
        .collect();
    let [a0, a1] = least_area_direction(flat);
    let x = (e1 * a0 + e2 * a1).normalize();
    let y = up.cross(&x);
    let axes = [x, y, *up];
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in pts {
        for k in 0..3 {
            let t = axes[k].dot(&p.coords);
            lo[k] = lo[k].min(t);
            hi[k] = hi[k].max(t);
        }
    }
    if let Some(s) = support {
        // n · p = d on the support: the box reaches down to it.
        lo[2] = lo[2].min(s.offset);
    }
    let mid: Vec<f64> = (0..3).map(|k| (lo[k] + hi[k]) / 2.0).collect();
    let centre = x * mid[0] + y * mid[1] + up * mid[2];
    let rot = Rotation3::from_basis_unchecked(&[x, y, *up]);
    OrientedBox {
        pose: Isometry3::from_parts(
            Translation3::from(centre),
            UnitQuaternion::from_rotation_matrix(&rot),
        ),
        size: V3::new(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]),
    }
}

/// The direction of the longer side of the least-area rectangle around `pts` (2-D): the
/// rectangle has a side along an edge of the convex hull (Freeman & Shapira), so each hull edge
/// is tried. (1, 0) for fewer than three points off one line.
fn least_area_direction(mut pts: Vec<[f64; 2]>) -> [f64; 2] {
    let hull = crate::geometry::convex_hull_2d(&mut pts);
    let mut best = (f64::INFINITY, [1.0, 0.0]);
    for i in 0..hull.len() {
        let (p, q) = (hull[i], hull[(i + 1) % hull.len()]);
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        let len = dx.hypot(dy);
        if len < 1e-12 {
            continue;
        }
        let (u, v) = ([dx / len, dy / len], [-dy / len, dx / len]);
        let extent = |d: [f64; 2]| {
            let t = hull.iter().map(|h| h[0] * d[0] + h[1] * d[1]);
            let (lo, hi) = t.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
                (lo.min(t), hi.max(t))
            });
            hi - lo
        };
        let (wu, wv) = (extent(u), extent(v));
        if wu * wv < best.0 {
            best = (wu * wv, if wu >= wv { u } else { v });
        }
    }
    best.1
}

/// Union–find with path halving and union by size.
struct DisjointSets {
    parent: Vec<usize>,
    size: Vec<u32>,
}

impl DisjointSets {
    fn new(n: usize) -> Self {
        DisjointSets {
            parent: (0..n).collect(),
            size: vec![1; n],
        }
    }

    fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    fn union(&mut self, a: usize, b: usize) {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return;
        }
        if self.size[a] < self.size[b] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b] = a;
        self.size[a] += self.size[b];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box's four sides and top sampled every 2 mm (x, y extents at `at`, height `h`), one
    /// patch id per face from `first`, with those faces as patches.
    fn box_points(
        at: [f64; 2],
        size: [f64; 2],
        h: f64,
        first: u32,
    ) -> (Vec<(P3, u32)>, Vec<SurfacePatch>) {
        let [x0, y0] = at;
        let [sx, sy] = size;
        let corners = [
            P3::new(x0, y0, 0.0),
            P3::new(x0 + sx, y0, 0.0),
            P3::new(x0 + sx, y0 + sy, 0.0),
            P3::new(x0, y0 + sy, 0.0),
        ];
        let up = V3::new(0.0, 0.0, h);
        let mut faces: Vec<(Vec<P3>, V3)> = (0..4)
            .map(|k| {
                let (a, b) = (corners[k], corners[(k + 1) % 4]);
                let out = (b - a).cross(&V3::z()).normalize();
                (vec![a, b, b + up, a + up], out)
            })
            .collect();
        faces.push((corners.iter().map(|c| c + up).collect(), V3::z()));
        let mut pts = Vec::new();
        let mut patches = Vec::new();
        for (k, (poly, n)) in faces.into_iter().enumerate() {
            let id = first + k as u32;
            let (u, v) = (poly[1] - poly[0], poly[3] - poly[0]);
            let (nu, nv) = ((u.norm() / 0.002) as usize, (v.norm() / 0.002) as usize);
            for i in 0..=nu {
                for j in 0..=nv {
                    let p = poly[0] + u * (i as f64 / nu as f64) + v * (j as f64 / nv as f64);
                    pts.push((p, id));
                }
            }
            patches.push(SurfacePatch::planar(id, 0, poly, n).unwrap());
        }
        (pts, patches)
    }

    fn table() -> SurfacePatch {
        let c = [(-0.3, -0.3), (0.3, -0.3), (0.3, 0.3), (-0.3, 0.3)];
        let poly = c.iter().map(|&(x, y)| P3::new(x, y, 0.0)).collect();
        SurfacePatch::planar(1, 0, poly, V3::z())
            .unwrap()
            .as_support()
    }

    fn scene(gap: f64) -> (Vec<(P3, u32)>, Vec<SurfacePatch>) {
        let (mut pts, mut patches) = box_points([0.0, 0.0], [0.060, 0.040], 0.080, 2);
        let (p2, q2) = box_points([0.060 + gap, 0.0], [0.030, 0.030], 0.050, 10);
        pts.extend(p2);
        patches.extend(q2);
        patches.push(table());
        // The table's own points, which belong to no object.
        for i in 0..50 {
            pts.push((P3::new(-0.1 + i as f64 * 0.004, -0.05, 0.0), 1));
        }
        (pts, patches)
    }

    #[test]
    fn objects_further_apart_than_the_separation_are_told_apart() {
        let (pts, patches) = scene(0.040);
        let objs = group(&pts, &patches, &ObjectParams::default());
        assert_eq!(objs.len(), 2, "{objs:?}");
        // The bigger box first, with its five faces; the smaller one second.
        assert_eq!(objs[0].patches, vec![2, 3, 4, 5, 6]);
        assert_eq!(objs[1].patches, vec![10, 11, 12, 13, 14]);
        assert!(objs[0].point_count > objs[1].point_count);
        // The boxes: upright, their long side along x, from the table up to the top.
        let b = objs[0].bounding_box;
        let s = b.size;
        assert!(
            (s.x - 0.060).abs() < 1e-9 && (s.y - 0.040).abs() < 1e-9,
            "{s}"
        );
        assert!((s.z - 0.080).abs() < 1e-9, "{s}");
        let c = b.pose.translation.vector;
        assert!((c - V3::new(0.030, 0.020, 0.040)).norm() < 1e-9, "{c}");
        assert!((b.pose.rotation * V3::z() - V3::z()).norm() < 1e-9);
        let s2 = objs[1].bounding_box.size;
        assert!((s2 - V3::new(0.030, 0.030, 0.050)).norm() < 1e-9, "{s2}");
    }

    #[test]
    fn objects_nearer_than_a_cell_are_one() {
        let (pts, patches) = scene(0.004);
        let objs = group(&pts, &patches, &ObjectParams::default());
        assert_eq!(objs.len(), 1);
        assert_eq!(objs[0].patches.len(), 10);
    }

    #[test]
    fn points_on_or_near_the_support_make_no_object() {
        // A second table patch, every point of it 2 mm above the support.
        let (mut pts, mut patches) = scene(0.040);
        let poly: Vec<P3> = [(0.2, 0.2), (0.25, 0.2), (0.25, 0.25), (0.2, 0.25)]
            .iter()
            .map(|&(x, y)| P3::new(x, y, 0.002))
            .collect();
        patches.push(SurfacePatch::planar(20, 0, poly, V3::z()).unwrap());
        for i in 0..20 {
            for j in 0..20 {
                pts.push((
                    P3::new(0.2 + i as f64 * 0.0025, 0.2 + j as f64 * 0.0025, 0.002),
                    20,
                ));
            }
        }
        let objs = group(&pts, &patches, &ObjectParams::default());
        assert_eq!(objs.len(), 2);
        assert!(objs
            .iter()
            .all(|o| !o.patches.contains(&20) && !o.patches.contains(&1)));
    }

    #[test]
    fn the_selection_picks_by_size_or_by_distance() {
        let (pts, patches) = scene(0.040);
        let objs = group(&pts, &patches, &ObjectParams::default());
        let pick = |selection, point| {
            let p = ObjectParams {
                selection,
                point,
                ..Default::default()
            };
            select(&objs, &p).iter().map(|o| o.id).collect::<Vec<_>>()
        };
        assert_eq!(pick(Selection::All, [0.0; 3]), vec![1, 2]);
        assert_eq!(pick(Selection::Largest, [0.0; 3]), vec![1]);
        assert_eq!(pick(Selection::Nearest, [0.12, 0.0, 0.0]), vec![2]);
        assert_eq!(pick(Selection::Nearest, [0.0, 0.0, 0.0]), vec![1]);
        assert!(select(&[], &ObjectParams::default()).is_empty());
    }

    #[test]
    fn the_least_area_rectangle_lies_along_a_turned_rectangle() {
        // A 60 × 20 mm rectangle, filled on a 1 mm grid, turned 30°: its long side's direction.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let mut pts = Vec::new();
        for i in 0..=60 {
            for j in 0..=20 {
                let (u, v) = (i as f64 * 1e-3 - 0.03, j as f64 * 1e-3 - 0.01);
                pts.push([c * u - s * v, s * u + c * v]);
            }
        }
        let [dx, dy] = least_area_direction(pts);
        assert!((dx * c + dy * s).abs() > 1.0 - 1e-9, "({dx}, {dy})");
        // A square's box is the square, not its diagonal's.
        let square: Vec<[f64; 2]> = (0..=30)
            .flat_map(|i| (0..=30).map(move |j| [i as f64, j as f64]))
            .collect();
        let [dx, dy] = least_area_direction(square);
        assert!(dx.abs() < 1e-9 || dy.abs() < 1e-9, "({dx}, {dy})");
    }

    #[test]
    fn unusable_parameters_are_refused_by_name() {
        for (p, name) in [
            (
                ObjectParams {
                    separation: f64::NAN,
                    ..Default::default()
                },
                "separation",
            ),
            (
                ObjectParams {
                    separation: 1e-6,
                    ..Default::default()
                },
                "separation",
            ),
            (
                ObjectParams {
                    min_height: -1.0,
                    ..Default::default()
                },
                "min_height",
            ),
            (
                ObjectParams {
                    point: [0.0, f64::INFINITY, 0.0],
                    ..Default::default()
                },
                "point",
            ),
        ] {
            assert_eq!(p.validate().unwrap_err().name, name);
        }
        assert!(ObjectParams::default().validate().is_ok());
    }
}
