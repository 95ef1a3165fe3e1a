//! Decoding a 256 × 256 PointCloud2 into the planner's input (CDR → message → points), and
//! encoding a GraspPlan.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use preshape_ros::wire::msgs::sensor_msgs::msg::PointCloud2;
use preshape_ros::wire::msgs::{decode, encode};

fn bench(c: &mut Criterion) {
    let bag = preshape_ros::bag::read(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/bags/cuboid.mcap"
    )))
    .unwrap();
    let raw = bag
        .iter()
        .find(|m| m.topic == "/striper/view_a/points")
        .unwrap()
        .data
        .clone();
    c.bench_function("cdr decode PointCloud2 256x256", |b| {
        b.iter(|| decode::<PointCloud2>(black_box(&raw)).unwrap())
    });
    let cloud: PointCloud2 = decode(&raw).unwrap();
    c.bench_function("pointcloud::read 256x256 (validate + xyz + label)", |b| {
        b.iter(|| preshape_ros::wire::pointcloud::read(black_box(&cloud), 1 << 20).unwrap())
    });
    c.bench_function("cdr encode PointCloud2 256x256", |b| {
        b.iter(|| encode(black_box(&cloud)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
