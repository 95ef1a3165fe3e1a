//! Ordered region boundaries: Moore-neighbour tracing of a pixel mask's outer contour, then
//! Douglas–Peucker simplification.

/// The outer contour of the 8-connected component of `mask` containing `start` (which must be
/// its top-most, then left-most, pixel), as pixel indices in order.
pub fn trace(
    mask: &dyn Fn(isize, isize) -> bool,
    start: (isize, isize),
    max_len: usize,
) -> Vec<(isize, isize)> {
    // Neighbours clockwise from west (in image coordinates, y down).
    const DIRS: [(isize, isize); 8] = [
        (-1, 0),
        (-1, -1),
        (0, -1),
        (1, -1),
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
    ];
    let mut contour = vec![start];
    let mut cur = start;
    // We arrived at the start from its west (nothing is above or left of it).
    let mut back = 0usize;
    loop {
        let mut found = None;
        for i in 1..=8 {
            let d = (back + i) % 8;
            let p = (cur.0 + DIRS[d].0, cur.1 + DIRS[d].1);
            if mask(p.0, p.1) {
                found = Some((p, d));
                break;
            }
        }
        let Some((next, d)) = found else { break }; // an isolated pixel
                                                    // The background pixel checked just before `next`, as a direction from `next`: the next
                                                    // scan starts after it. (Consecutive neighbours of `cur` are neighbours of each other.)
        let prev = (cur.0 + DIRS[(d + 7) % 8].0, cur.1 + DIRS[(d + 7) % 8].1);
        let rel = (prev.0 - next.0, prev.1 - next.1);
        back = DIRS.iter().position(|&q| q == rel).unwrap_or(0);
        if next == start && contour.len() > 1 {
            break;
        }
        contour.push(next);
        cur = next;
        if contour.len() > max_len {
            break;
        }
    }
    contour
}

/// Douglas–Peucker on a closed polyline of 2-D points; returns the kept indices in order.
pub fn simplify_closed(pts: &[(f64, f64)], tol: f64) -> Vec<usize> {
    let n = pts.len();
    if n <= 3 {
        return (0..n).collect();
    }
    // Split at the point farthest from the first.
    let far = (1..n)
        .max_by(|&a, &b| {
            let da = (pts[a].0 - pts[0].0).hypot(pts[a].1 - pts[0].1);
            let db = (pts[b].0 - pts[0].0).hypot(pts[b].1 - pts[0].1);
            da.total_cmp(&db)
        })
        .unwrap();
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[far] = true;
    let mut stack = vec![(0, far), (far, n)];
    while let Some((a, b)) = stack.pop() {
        let pb = pts[b % n];
        let pa = pts[a];
        let (dx, dy) = (pb.0 - pa.0, pb.1 - pa.1);
        let len = dx.hypot(dy).max(1e-12);
        let mut best = (0.0, 0);
        for (i, p) in pts.iter().enumerate().take(b).skip(a + 1) {
            let d = ((p.0 - pa.0) * dy - (p.1 - pa.1) * dx).abs() / len;
            if d > best.0 {
                best = (d, i);
            }
        }
        if best.0 > tol {
            keep[best.1] = true;
            stack.push((a, best.1));
            stack.push((best.1, b));
        }
    }
    (0..n).filter(|&i| keep[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn traces_and_simplifies_a_rectangle() {
        let mask = |x: isize, y: isize| (2..=9).contains(&x) && (3..=6).contains(&y);
        let c = trace(&mask, (2, 3), 10_000);
        // Perimeter pixels of an 8 × 4 block: 2·8 + 2·4 − 4 = 20.
        assert_eq!(c.len(), 20, "{c:?}");
        let pts: Vec<(f64, f64)> = c.iter().map(|&(x, y)| (x as f64, y as f64)).collect();
        let keep = simplify_closed(&pts, 0.5);
        assert_eq!(keep.len(), 4, "{keep:?}");
    }
}
