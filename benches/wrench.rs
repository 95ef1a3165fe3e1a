//! Ferrari–Canny ε for one grasp (planning/wrench): three contacts of a box grasp (thumb on one
//! side, two fingers opposite) with 4, 6, 8 and 12 cone edges, the hull of 12, 18, 24 and 36 wrenches;
//! the L∞ ε of the same grasp with 4 and 6 edges, the hull of 125 and 343 sums.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use preshape_core::geometry::{P3, V3};
use preshape_core::planning::wrench::{epsilon_l1, epsilon_linf, WrenchContact, WrenchFrame};

fn contact(p: [f64; 3], n: [f64; 3]) -> WrenchContact {
    WrenchContact {
        point: P3::new(p[0], p[1], p[2]),
        normal: V3::new(n[0], n[1], n[2]),
    }
}

fn epsilon(c: &mut Criterion) {
    let grasp = [
        contact([-0.03, 0.0, 0.01], [-1.0, 0.0, 0.0]),
        contact([0.03, 0.015, 0.0], [1.0, 0.0, 0.0]),
        contact([0.03, -0.015, 0.0], [1.0, 0.0, 0.0]),
    ];
    let frame = WrenchFrame {
        origin: P3::origin(),
        radius: 0.05,
    };
    for edges in [4, 6, 8, 12] {
        c.bench_function(&format!("epsilon/box grasp/{edges} edges"), |b| {
            b.iter(|| epsilon_l1(black_box(&grasp), &frame, 0.5, edges))
        });
    }
    for edges in [4, 6] {
        c.bench_function(&format!("epsilon_linf/box grasp/{edges} edges"), |b| {
            b.iter(|| epsilon_linf(black_box(&grasp), &frame, 0.5, edges))
        });
    }
}

criterion_group!(benches, epsilon);
criterion_main!(benches);
