//! The BVH against the plain loop, image by image: whatever the tree, every pixel of every
//! channel must have the same bits as the scalar backend's loop over every sphere, and every
//! ray count must match, for both backends.
//!
//! The scenes are the cases a tree can get wrong: fields and clusters of up to 20000 spheres,
//! overlapping and nested spheres, spheres sharing a centre, exact duplicates (ties in `t`,
//! which the lower index must win in any visiting order), huge spheres around small ones, and
//! cameras inside spheres. Every failure names the seed that reproduces it.

use glam::{Mat3, Vec3};
use raypack::accel::{BuildOptions, Bvh};
use raypack::film::Framebuffer;
use raypack::render::{render, with_threads, Accel, Backend, RenderOptions, RenderStats};
use raypack::scene::random::{field_scene, random_scene, SplitMix64};
use raypack::scene::{Camera, Light, RenderSettings, Scene, Sphere};

/// `scene` rendered by `backend` through `accel` on the current pool.
fn render_with(scene: &Scene, backend: Backend, accel: Accel) -> (Framebuffer, RenderStats) {
    let rendered = render(scene, &RenderOptions::new(backend, accel)).unwrap();
    (rendered.framebuffer, rendered.stats)
}

fn sphere(rng: &mut SplitMix64, center: Vec3, radius: f32) -> Sphere {
    Sphere {
        center,
        radius,
        color: Vec3::new(
            rng.range(0.0, 255.0),
            rng.range(0.0, 255.0),
            rng.range(0.0, 255.0),
        ),
        specular: [None, Some(10.0), Some(500.0)][(rng.next_u64() % 3) as usize],
        reflective: if rng.next_f32() < 0.4 {
            rng.range(0.1, 1.0)
        } else {
            0.0
        },
    }
}

fn direction(rng: &mut SplitMix64) -> Vec3 {
    loop {
        let v = Vec3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        if (1e-3..=1.0).contains(&v.length_squared()) {
            return v.normalize();
        }
    }
}

/// Lights that exercise every shadow-ray kind: ambient, a point light and a directional one.
fn lights(rng: &mut SplitMix64) -> Vec<Light> {
    vec![
        Light::Ambient { intensity: 0.2 },
        Light::Point {
            intensity: 0.6,
            position: Vec3::new(
                rng.range(-5.0, 5.0),
                rng.range(1.0, 8.0),
                rng.range(-2.0, 4.0),
            ),
        },
        Light::Directional {
            intensity: 0.2,
            direction: Vec3::new(1.0, 4.0, 4.0),
        },
    ]
}

/// A scene of `count` spheres in one of the layouts, seen through a small image.
fn scene(seed: u64) -> (String, Scene) {
    let mut rng = SplitMix64::new(seed);
    // Log-uniform sphere counts from 1 to 20000: most scenes small, a few large.
    let count = (20_000f32.powf(rng.next_f32()) as usize).max(1);
    let (width, height) = (
        16 + (rng.next_u64() % 9) as u32,
        9 + (rng.next_u64() % 7) as u32,
    );
    let depth = (rng.next_u64() % 4) as u32;
    let layout = rng.next_u64() % 6;
    let (name, mut scene) = match layout {
        0 => ("field", field_scene(seed, count, width, height, depth)),
        1 => ("random", random_scene(seed, count, width, height, depth)),
        _ => {
            let mut spheres = Vec::with_capacity(count);
            let name = match layout {
                2 => {
                    // Clusters of overlapping spheres.
                    let clusters: Vec<Vec3> = (0..1 + count / 50)
                        .map(|_| {
                            Vec3::new(
                                rng.range(-6.0, 6.0),
                                rng.range(-3.0, 3.0),
                                rng.range(3.0, 20.0),
                            )
                        })
                        .collect();
                    while spheres.len() < count {
                        let around = clusters[(rng.next_u64() % clusters.len() as u64) as usize];
                        let center = around + direction(&mut rng) * rng.range(0.0, 1.5);
                        let radius = rng.range(0.02, 0.6);
                        spheres.push(sphere(&mut rng, center, radius));
                    }
                    "clusters"
                }
                3 => {
                    // Nested spheres sharing centres, and exact duplicates at other indices.
                    while spheres.len() < count {
                        let center = Vec3::new(
                            rng.range(-4.0, 4.0),
                            rng.range(-2.0, 2.0),
                            rng.range(3.0, 12.0),
                        );
                        let radius = rng.range(0.1, 1.0);
                        for shell in 0..1 + rng.next_u64() % 4 {
                            spheres.push(sphere(&mut rng, center, radius * (1.0 + shell as f32)));
                        }
                        if rng.next_f32() < 0.5 {
                            let twin = *spheres.last().expect("just pushed");
                            spheres.push(Sphere {
                                color: Vec3::new(255.0, 0.0, 255.0),
                                ..twin
                            });
                        }
                    }
                    spheres.truncate(count);
                    "nested and duplicated"
                }
                4 => {
                    // Huge spheres (the book's floor, a dome) around many small ones.
                    spheres.push(sphere(&mut rng, Vec3::new(0.0, -5001.0, 0.0), 5000.0));
                    spheres.push(sphere(&mut rng, Vec3::new(0.0, 0.0, 0.0), 800.0));
                    while spheres.len() < count {
                        let center = Vec3::new(
                            rng.range(-20.0, 20.0),
                            rng.range(-1.0, 5.0),
                            rng.range(2.0, 60.0),
                        );
                        let radius = rng.range(0.01, 0.3);
                        spheres.push(sphere(&mut rng, center, radius));
                    }
                    spheres.truncate(count);
                    "huge around small"
                }
                _ => {
                    // A grid: many equal distances along axis-aligned rays (ties in t).
                    let side = (count as f32).cbrt().ceil() as i32;
                    'grid: for x in 0..side {
                        for y in 0..side {
                            for z in 0..side {
                                if spheres.len() == count {
                                    break 'grid;
                                }
                                let center = Vec3::new(
                                    x as f32 - side as f32 / 2.0,
                                    y as f32 - side as f32 / 2.0,
                                    3.0 + z as f32,
                                );
                                spheres.push(sphere(&mut rng, center, 0.5));
                            }
                        }
                    }
                    "grid"
                }
            };
            let scene = Scene {
                render: RenderSettings {
                    width,
                    height,
                    recursion_depth: depth,
                    ..RenderSettings::default()
                },
                camera: Camera::default(),
                spheres,
                lights: lights(&mut rng),
            };
            (name, scene)
        }
    };
    // Now and then the camera stands inside one of the spheres, or looks another way.
    if rng.next_f32() < 0.15 && !scene.spheres.is_empty() {
        let inside = scene.spheres[(rng.next_u64() % scene.spheres.len() as u64) as usize];
        scene.camera.position = inside.center + direction(&mut rng) * inside.radius * 0.5;
    }
    if rng.next_f32() < 0.2 {
        scene.camera.rotation = Mat3::from_rotation_y(rng.range(-3.0, 3.0))
            * Mat3::from_rotation_x(rng.range(-0.5, 0.5));
    }
    if rng.next_f32() < 0.1 {
        scene.render.epsilon = 0.0;
    }
    (format!("seed {seed}: {name}, {count} spheres"), scene)
}

fn bits(film: &Framebuffer) -> Vec<[u32; 3]> {
    film.pixels()
        .iter()
        .map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

#[test]
fn bvh_renders_equal_the_plain_loop_bit_for_bit() {
    let mut largest = 0;
    for seed in 0..240 {
        let (label, scene) = scene(seed);
        largest = largest.max(scene.spheres.len());
        let (oracle, oracle_stats) = render_with(&scene, Backend::Scalar, Accel::None);
        let want = bits(&oracle);
        for backend in Backend::ALL {
            for accel in [Accel::Bvh, Accel::None] {
                let (image, stats) = render_with(&scene, backend, accel);
                let got = bits(&image);
                if let Some(pixel) = (0..want.len()).find(|&i| got[i] != want[i]) {
                    panic!(
                        "{label}: {} with accel {} differs from the scalar plain loop at pixel \
                         ({}, {}): {:08x?} vs {:08x?}",
                        backend.name(),
                        accel.name(),
                        pixel % image.width() as usize,
                        pixel / image.width() as usize,
                        got[pixel],
                        want[pixel]
                    );
                }
                assert_eq!(stats.rays, oracle_stats.rays, "{label}: ray counts");
            }
        }
    }
    assert!(
        largest > 10_000,
        "the largest scene had only {largest} spheres"
    );
}

#[test]
fn the_tree_and_the_image_do_not_depend_on_the_thread_count() {
    let scene = field_scene(3, 60_000, 24, 16, 2);
    let options = BuildOptions::default();
    let trees: Vec<Bvh> = [1, 2, 3]
        .iter()
        .map(|&threads| {
            with_threads(threads, || {
                Bvh::build(&scene.spheres, scene.camera.position, &options)
            })
            .expect("a thread pool")
        })
        .collect();
    assert!(
        trees.windows(2).all(|pair| pair[0] == pair[1]),
        "the trees differ"
    );
    let images: Vec<Vec<[u32; 3]>> = [1, 2]
        .iter()
        .map(|&threads| {
            with_threads(threads, || {
                bits(&render_with(&scene, Backend::Packet, Accel::Bvh).0)
            })
            .expect("a thread pool")
        })
        .collect();
    assert_eq!(images[0], images[1]);
}
