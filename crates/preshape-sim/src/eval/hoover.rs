//! Segmentation comparison after Hoover et al., "An experimental comparison of range image
//! segmentation algorithms" (PAMI 1996): correct detection, over-segmentation,
//! under-segmentation, missed and noise regions at overlap tolerance T (0.5 < T ≤ 1).
//!
//! Label 0 means "no region" in both images. A region counts its labelled pixels; overlaps count
//! pixels labelled in both.

use std::collections::HashMap;

/// Hoover et al.'s classification of every region at one tolerance T.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HooverResult {
    /// (ground truth, segmented) pairs with mutual overlap ≥ T.
    pub correct: Vec<(u32, u32)>,
    /// A ground-truth region split into several segmented ones.
    pub over: Vec<(u32, Vec<u32>)>,
    /// Several ground-truth regions merged into one segmented region.
    pub under: Vec<(Vec<u32>, u32)>,
    /// Ground-truth regions with no segmented counterpart.
    pub missed: Vec<u32>,
    /// Segmented regions with no ground-truth counterpart.
    pub noise: Vec<u32>,
}

impl HooverResult {
    /// The segmented region that matches ground-truth region `gt` correctly, if any.
    pub fn is_correct(&self, gt: u32) -> Option<u32> {
        self.correct.iter().find(|(g, _)| *g == gt).map(|(_, s)| *s)
    }
}

/// Compares a ground-truth label image with a segmentation of the same pixels.
pub fn compare(gt: &[u32], seg: &[u32], t: f64) -> HooverResult {
    assert_eq!(gt.len(), seg.len(), "label images of different sizes");
    let t = t.clamp(0.5 + 1e-9, 1.0);
    let mut pm: HashMap<u32, usize> = HashMap::new();
    let mut pn: HashMap<u32, usize> = HashMap::new();
    let mut o: HashMap<(u32, u32), usize> = HashMap::new();
    for (&g, &s) in gt.iter().zip(seg) {
        if g != 0 {
            *pm.entry(g).or_default() += 1;
        }
        if s != 0 {
            *pn.entry(s).or_default() += 1;
        }
        if g != 0 && s != 0 {
            *o.entry((g, s)).or_default() += 1;
        }
    }
    let mut gts: Vec<u32> = pm.keys().copied().collect();
    let mut segs: Vec<u32> = pn.keys().copied().collect();
    gts.sort_unstable();
    segs.sort_unstable();
    let ov = |g: u32, s: u32| *o.get(&(g, s)).unwrap_or(&0) as f64;
    let mut used_g: Vec<u32> = Vec::new();
    let mut used_s: Vec<u32> = Vec::new();
    let mut r = HooverResult::default();
    for &g in &gts {
        for &s in &segs {
            let x = ov(g, s);
            if x >= t * pm[&g] as f64 && x >= t * pn[&s] as f64 {
                r.correct.push((g, s));
                used_g.push(g);
                used_s.push(s);
            }
        }
    }
    for &g in &gts {
        if used_g.contains(&g) {
            continue;
        }
        let parts: Vec<u32> = segs
            .iter()
            .copied()
            .filter(|s| !used_s.contains(s) && ov(g, *s) >= t * pn[s] as f64)
            .collect();
        let total: f64 = parts.iter().map(|s| ov(g, *s)).sum();
        if parts.len() >= 2 && total >= t * pm[&g] as f64 {
            used_s.extend(&parts);
            used_g.push(g);
            r.over.push((g, parts));
        }
    }
    for &s in &segs {
        if used_s.contains(&s) {
            continue;
        }
        let parts: Vec<u32> = gts
            .iter()
            .copied()
            .filter(|g| !used_g.contains(g) && ov(*g, s) >= t * pm[g] as f64)
            .collect();
        let total: f64 = parts.iter().map(|g| ov(*g, s)).sum();
        if parts.len() >= 2 && total >= t * pn[&s] as f64 {
            used_g.extend(&parts);
            used_s.push(s);
            r.under.push((parts, s));
        }
    }
    r.missed = gts.into_iter().filter(|g| !used_g.contains(g)).collect();
    r.noise = segs.into_iter().filter(|s| !used_s.contains(s)).collect();
    r
}

/// Angle between two normals, rad (sign-insensitive: planes have no preferred side here).
pub fn angle_between(a: &nalgebra::Vector3<f64>, b: &nalgebra::Vector3<f64>) -> f64 {
    (a.normalize().dot(&b.normalize()).abs())
        .clamp(0.0, 1.0)
        .acos()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Builds a label image from rows of characters ('.' = 0).
    fn img(rows: &[&str]) -> Vec<u32> {
        rows.iter()
            .flat_map(|r| {
                r.chars()
                    .map(|c| if c == '.' { 0 } else { c as u32 - '0' as u32 })
            })
            .collect()
    }

    #[test]
    fn each_hoover_class_on_hand_made_images() {
        // Ground truth: regions 1 and 2 (20 px each), 3 and 4 (12 px each).
        let gt = img(&[
            "1111122222333444",
            "1111122222333444",
            "1111122222333444",
            "1111122222333444",
        ]);
        // Segmentation: 1 found exactly; 2 split into 5 (top half) and 6 (bottom half);
        // 3 and 4 merged into 7 (neither holds 80% of its 24 px).
        let seg = img(&[
            "1111155555777777",
            "1111155555777777",
            "1111166666777777",
            "1111166666777777",
        ]);
        let r = compare(&gt, &seg, 0.8);
        assert_eq!(r.correct, vec![(1, 1)]);
        assert_eq!(r.over, vec![(2, vec![5, 6])]);
        assert_eq!(r.under, vec![(vec![3, 4], 7)]);
        assert!(r.missed.is_empty() && r.noise.is_empty());
        // A region found with only 75% overlap at T = 0.8 is missed, and its segment is noise;
        // at T = 0.7 it is correct.
        let gt = img(&["1111", "1111", "1111", "1111"]);
        let seg = img(&["2222", "2222", "2222", "...."]);
        assert_eq!(compare(&gt, &seg, 0.8).missed, vec![1]);
        assert_eq!(compare(&gt, &seg, 0.8).noise, vec![2]);
        assert_eq!(compare(&gt, &seg, 0.7).correct, vec![(1, 2)]);
    }
}
