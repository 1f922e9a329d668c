//! Criterion benchmarks of the BVH builder: build and refit times on sphere fields of 10^3 to
//! 10^6 spheres, with throughput in spheres so the report reads as spheres per second.
//!
//! A field is the book's floor (radius 5000 at (0, -5001, 0)) with spheres of radius 0.05 to
//! 0.3 resting on it, spread over a square in front of the camera whose side grows with the
//! count (200 x 200 for 10^6, a constant density). Builds run on 1 thread, and on 2 for 10^6;
//! each size's node count, bytes per sphere and SAH cost go to stderr once.

use std::time::Duration;

use criterion::measurement::WallTime;
use criterion::{
    criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion, SamplingMode,
    Throughput,
};
use glam::Vec3;
use raypack::accel::{BuildOptions, Bvh};
use raypack::scene::random::SplitMix64;
use raypack::scene::Sphere;

/// `count` spheres in all, the floor first; the camera at the origin.
fn field(seed: u64, count: usize) -> (Vec<Sphere>, Vec3) {
    let mut rng = SplitMix64::new(seed);
    let side = 200.0 * (count as f32 / 1.0e6).sqrt();
    let sphere = |center, radius| Sphere {
        center,
        radius,
        color: Vec3::splat(200.0),
        specular: Some(10.0),
        reflective: 0.0,
    };
    let floor = sphere(Vec3::new(0.0, -5001.0, 0.0), 5000.0);
    let on_floor = std::iter::repeat_with(|| {
        let radius = rng.range(0.05, 0.3);
        let x = rng.range(-0.5 * side, 0.5 * side);
        let z = rng.range(1.0, 1.0 + side);
        sphere(Vec3::new(x, -1.0 + radius, z), radius)
    });
    let spheres = std::iter::once(floor).chain(on_floor).take(count).collect();
    (spheres, Vec3::ZERO)
}

/// Every sphere moved by up to `step` along each axis: one frame of a jittering animation.
fn jittered(spheres: &[Sphere], seed: u64, step: f32) -> Vec<Sphere> {
    let mut rng = SplitMix64::new(seed);
    let mut offset = || rng.range(-step, step);
    spheres
        .iter()
        .map(|s| Sphere {
            center: s.center + Vec3::new(offset(), offset(), offset()),
            ..*s
        })
        .collect()
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
}

fn label(count: usize) -> String {
    format!("10^{}", (count as f64).log10().round())
}

/// A group for runs of a tenth of a second and more: flat sampling, few samples.
fn group<'a>(c: &'a mut Criterion, name: &str) -> BenchmarkGroup<'a, WallTime> {
    let mut group = c.benchmark_group(name);
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    group
}

fn build(c: &mut Criterion) {
    let options = BuildOptions::default();
    let mut group = group(c, "bvh/build");
    for count in [1_000, 10_000, 100_000, 1_000_000] {
        let (spheres, camera) = field(1, count);
        let bvh = Bvh::build(&spheres, camera, &options);
        eprintln!(
            "field of {}: {} nodes, {:.1} bytes per sphere, SAH cost {:.2} (linear {})",
            label(count),
            bvh.nodes.len(),
            bvh.bytes() as f64 / count as f64,
            bvh.sah_cost(),
            count
        );
        group.throughput(Throughput::Elements(count as u64));
        let threads: &[usize] = if count == 1_000_000 { &[1, 2] } else { &[1] };
        for &threads in threads {
            let pool = pool(threads);
            group.bench_function(
                BenchmarkId::new(format!("{threads}-thread"), label(count)),
                |b| pool.install(|| b.iter(|| Bvh::build(&spheres, camera, &options))),
            );
        }
    }
    group.finish();
}

fn refit(c: &mut Criterion) {
    let mut group = group(c, "bvh/refit");
    for count in [10_000, 1_000_000] {
        let (spheres, camera) = field(2, count);
        let mut bvh = Bvh::build(&spheres, camera, &BuildOptions::default());
        let moved = jittered(&spheres, 3, 0.1);
        group.throughput(Throughput::Elements(count as u64));
        for threads in [1, 2] {
            let pool = pool(threads);
            group.bench_function(
                BenchmarkId::new(format!("{threads}-thread"), label(count)),
                |b| pool.install(|| b.iter(|| bvh.refit(&moved, camera))),
            );
        }
    }
    group.finish();
}

criterion_group!(benches, build, refit);
criterion_main!(benches);
