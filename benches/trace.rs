//! Criterion benchmarks: scalar against packet, in one group per workload, one thread, with
//! throughput in rays so the report reads as rays per second.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use raypack::render::{render, with_threads, Backend};
use raypack::scene::{book, RenderOverrides, Scene};

/// Whole frames of the book's reflections demo, at the 1920x1080 and a small size.
fn frames(c: &mut Criterion) {
    let mut group = c.benchmark_group("frame/raytracer-05");
    group.sample_size(10);
    for (width, height) in [(320, 180), (1920, 1080)] {
        let scene = book::reflections().with_overrides(&RenderOverrides {
            width: Some(width),
            height: Some(height),
            recursion_depth: None,
        });
        bench_backends(&mut group, &scene, &format!("{width}x{height}"));
    }
    group.finish();
}

fn bench_backends(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    scene: &Scene,
    label: &str,
) {
    let rays = render(scene, Backend::Scalar).1.rays.total();
    group.throughput(Throughput::Elements(rays));
    for backend in Backend::ALL {
        group.bench_with_input(
            BenchmarkId::new(backend.name(), label),
            scene,
            |b, scene| {
                with_threads(1, || b.iter(|| render(scene, backend))).expect("a thread pool")
            },
        );
    }
}

criterion_group!(benches, frames);
criterion_main!(benches);
