//! Criterion benchmarks: scalar against packet in one group per workload, on one thread, with
//! throughput in rays so the report reads as rays per second.
//!
//! `frame/*` renders whole frames (the book's demo 05, and seeded random scenes of 4 to 256
//! spheres, with `--accel auto`); `rays/*` replays one frame's recorded rays of each kind
//! through each backend's geometry alone (`raypack::bench::replay`), through the plain loop
//! and through the BVH.

use criterion::measurement::WallTime;
use criterion::{
    criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion, Throughput,
};
use raypack::bench::replay::{packet_hits, packets, record, scalar_hits};
use raypack::packet::{GeometryN, SpheresN};
use raypack::render::{self, render, with_threads, Accel, Backend, RenderOptions, Rendered};
use raypack::scalar::{Geometry, RayKind};
use raypack::scene::random::random_scene;
use raypack::scene::{book, RenderOverrides, Scene};

fn book_scene(width: u32, height: u32) -> Scene {
    book::reflections().with_overrides(&RenderOverrides {
        width: Some(width),
        height: Some(height),
        ..RenderOverrides::default()
    })
}

/// `scene` rendered by `backend` through the tree where it pays.
fn render_with(scene: &Scene, backend: Backend) -> Rendered {
    render(scene, &RenderOptions::new(backend, Accel::Auto)).expect("a valid scene")
}

/// Times `scene` with both backends in `group`, labelled `label`.
fn bench_frame(group: &mut BenchmarkGroup<'_, WallTime>, scene: &Scene, label: &str) {
    let rays = render_with(scene, Backend::Scalar).stats.rays.total();
    group.throughput(Throughput::Elements(rays));
    for backend in Backend::ALL {
        group.bench_with_input(
            BenchmarkId::new(backend.name(), label),
            scene,
            |b, scene| {
                with_threads(1, || b.iter(|| render_with(scene, backend))).expect("a thread pool")
            },
        );
    }
}

fn frames(c: &mut Criterion) {
    let mut group = c.benchmark_group("frame/raytracer-05");
    group.sample_size(10);
    for (width, height) in [(320, 180), (1920, 1080)] {
        bench_frame(
            &mut group,
            &book_scene(width, height),
            &format!("{width}x{height}"),
        );
    }
    group.finish();

    let mut group = c.benchmark_group("frame/random-320x180");
    group.sample_size(10);
    for spheres in [4, 16, 64, 256] {
        let scene = random_scene(1, spheres, 320, 180, 3);
        bench_frame(&mut group, &scene, &format!("{spheres}-spheres"));
    }
    group.finish();
}

/// Each backend's geometry alone, per ray kind, on the rays of one 640x360 frame, through the
/// plain loop and through the BVH.
fn rays(c: &mut Criterion) {
    for (name, scene) in [
        ("raytracer-05", book_scene(640, 360)),
        ("random-64", random_scene(1, 64, 640, 360, 3)),
        ("random-1024", random_scene(1, 1024, 640, 360, 3)),
    ] {
        let mut group = c.benchmark_group(format!("rays/{name}"));
        group.sample_size(20);
        for accel in [Accel::None, Accel::Bvh] {
            let (bvh, _) = render::build(&scene, accel);
            let recording = record(&scene, &bvh);
            let geometry = Geometry::new(&scene.spheres, &bvh);
            let spheres_n = SpheresN::new(&scene.spheres, scene.camera.position, &bvh.order);
            let geometry_n = GeometryN::new(&spheres_n, &bvh);
            for kind in RayKind::ALL {
                let rays = recording.rays(kind);
                if rays.is_empty() {
                    continue;
                }
                let packed = packets(kind, rays);
                let label = format!("{}/{}", kind.name(), accel.name());
                group.throughput(Throughput::Elements(rays.len() as u64));
                group.bench_function(BenchmarkId::new("scalar", &label), |b| {
                    b.iter(|| scalar_hits(kind, rays, &geometry))
                });
                group.bench_function(BenchmarkId::new("packet", &label), |b| {
                    b.iter(|| packet_hits(kind, &packed, &geometry_n))
                });
            }
        }
        group.finish();
    }
}

criterion_group!(benches, frames, rays);
criterion_main!(benches);
