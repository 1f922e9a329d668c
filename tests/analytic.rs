//! Known-answer tests: tiny scenes whose colours, hits and ray counts follow from the book's
//! formulas (SCENES.md) with pencil and paper. Every expected value is a literal worked out by
//! hand, with the arithmetic beside it, and every test runs against both backends, each through
//! the plain loop over the spheres and through a BVH, so a formula that drifts in one backend
//! fails here even if the other drifts with it.
//!
//! Geometry used throughout: an even `W`x`H` image with the default viewport sends its pixel
//! (`W/2`, `H/2 - 1`) straight down the view axis (canvas x = 0, y = 0), so a unit sphere at
//! (0, 0, 4) is hit head-on at P = (0, 0, 3) with normal N = (0, 0, -1) and V = -D = (0, 0, -1).

use glam::{Mat3, Vec3};
use raypack::accel::{BuildOptions, Bvh};
use raypack::film::Framebuffer;
use raypack::packet::lanes::{MaskN, LANES};
use raypack::packet::trace::ScratchN;
use raypack::packet::{trace_ray_n, FrameN, GeometryN, RayN, SpheresN};
use raypack::render::{render, Accel, Backend, RayCounts, RenderOptions, RenderStats};
use raypack::scalar::intersect::{direction_scale, intersect_ray_sphere};
use raypack::scalar::{trace_ray, Frame, Hit, Ray};
use raypack::scene::{Camera, Light, RenderSettings, Scene, Sphere, Viewport};

/// Colours are compared to 0.01 of a level: f32 rounding in normalisations and `pow` is about
/// 1e-6 relative (2.5e-4 of a level at 255), while any wrong term moves a colour by whole levels.
const COLOR_TOLERANCE: f32 = 0.01;

// ---------------------------------------------------------------------------------------------
// Scene building

/// A matte, non-reflective sphere; tests add specular or reflective with struct update syntax.
fn sphere(center: [f32; 3], radius: f32, color: [f32; 3]) -> Sphere {
    Sphere {
        center: Vec3::from(center),
        radius,
        color: Vec3::from(color),
        specular: None,
        reflective: 0.0,
    }
}

/// A `width`x`height` scene with the default camera, a black background, no reflection bounces
/// and shadows on with the book's epsilon.
fn scene(width: u32, height: u32, spheres: Vec<Sphere>, lights: Vec<Light>) -> Scene {
    Scene {
        render: RenderSettings {
            width,
            height,
            background: Vec3::ZERO,
            recursion_depth: 0,
            shadows: true,
            epsilon: 0.001,
            samples: 1,
        },
        camera: Camera::default(),
        spheres,
        lights,
    }
}

/// The 4x4 head-on scene of the module docs: one sphere at (0, 0, 4), radius 1.
fn head_on(target: Sphere, lights: Vec<Light>) -> Scene {
    scene(4, 4, vec![target], lights)
}

fn ambient(intensity: f32) -> Light {
    Light::Ambient { intensity }
}

fn point(intensity: f32, position: [f32; 3]) -> Light {
    Light::Point {
        intensity,
        position: Vec3::from(position),
    }
}

fn directional(intensity: f32, direction: [f32; 3]) -> Light {
    Light::Directional {
        intensity,
        direction: Vec3::from(direction),
    }
}

/// A rotation matrix written row by row, as SCENES.md writes `camera.rotation`.
fn rows(m: [[f32; 3]; 3]) -> Mat3 {
    Mat3::from_cols_array_2d(&m).transpose()
}

fn ray(origin: [f32; 3], direction: [f32; 3], t_min: f32, t_max: f32) -> Ray {
    Ray {
        origin: Vec3::from(origin),
        direction: Vec3::from(direction),
        t_min,
        t_max,
        origin_sphere: None,
    }
}

/// The same ray, leaving the surface of sphere `index` (a shadow or reflection ray).
fn from_surface(ray: Ray, index: u32) -> Ray {
    Ray {
        origin_sphere: Some(index),
        ..ray
    }
}

// ---------------------------------------------------------------------------------------------
// Running both backends

/// A backend and the acceleration structure it traces through.
#[derive(Debug, Clone, Copy)]
struct Tracer {
    backend: Backend,
    accel: Accel,
}

impl Tracer {
    const ALL: [Tracer; 4] = [
        Tracer::new(Backend::Scalar, Accel::None),
        Tracer::new(Backend::Scalar, Accel::Bvh),
        Tracer::new(Backend::Packet, Accel::None),
        Tracer::new(Backend::Packet, Accel::Bvh),
    ];

    const fn new(backend: Backend, accel: Accel) -> Tracer {
        Tracer { backend, accel }
    }

    fn name(&self) -> String {
        format!("{} with accel {}", self.backend.name(), self.accel.name())
    }

    /// The tree over `scene`'s spheres: the plain loop's single leaf, or a BVH with leaves of
    /// one sphere, so that even two spheres make a tree.
    fn tree(&self, scene: &Scene) -> Bvh {
        match self.accel {
            Accel::None => Bvh::linear(&scene.spheres),
            _ => Bvh::build(
                &scene.spheres,
                scene.camera.position,
                &BuildOptions {
                    max_leaf: 1,
                    ..BuildOptions::default()
                },
            ),
        }
    }
}

/// `scene` rendered by every backend, through each acceleration structure.
fn renders(scene: &Scene) -> Vec<(Tracer, Framebuffer, RenderStats)> {
    Tracer::ALL
        .into_iter()
        .map(|tracer| {
            let rendered =
                render(scene, &RenderOptions::new(tracer.backend, tracer.accel)).unwrap();
            let (film, stats) = (rendered.framebuffer, rendered.stats);
            (tracer, film, stats)
        })
        .collect()
}

fn pixel(film: &Framebuffer, column: u32, row: u32) -> Vec3 {
    film.pixels()[(row * film.width() + column) as usize]
}

/// The pixel on the view axis of an even-sized image (see the module docs).
fn axis_pixel(film: &Framebuffer) -> Vec3 {
    pixel(film, film.width() / 2, film.height() / 2 - 1)
}

#[track_caller]
fn assert_color(what: &str, tracer: Tracer, got: Vec3, want: [f32; 3]) {
    let want = Vec3::from(want);
    assert!(
        (got - want).abs().max_element() <= COLOR_TOLERANCE,
        "{what} ({}): got {got}, want {want}",
        tracer.name()
    );
}

/// The colour on the view axis of `scene`, checked against `want` for every backend.
#[track_caller]
fn assert_axis_color(what: &str, scene: &Scene, want: [f32; 3]) {
    for (tracer, film, _) in renders(scene) {
        assert_color(what, tracer, axis_pixel(&film), want);
    }
}

/// One ray traced by `tracer` with up to `depth` bounces: its colour and the secondary rays
/// it spawned. The packet backend gets the ray in lane 0 and inactive lanes after it, which must
/// neither change the colour nor be counted.
fn trace_one(tracer: Tracer, scene: &Scene, ray: Ray, depth: u32) -> (Vec3, RayCounts) {
    let mut counts = RayCounts::default();
    let bvh = tracer.tree(scene);
    let color = match tracer.backend {
        Backend::Scalar => trace_ray(
            &Frame::new(scene, &scene.spheres, &bvh),
            &ray,
            depth,
            &mut counts,
        ),
        Backend::Packet => {
            let packet = RayN {
                active: MaskN::first_lanes(1),
                ..RayN::from([ray; LANES])
            };
            let mut scratch = ScratchN::new(depth, scene.lights.len());
            let spheres = SpheresN::new(&scene.spheres, scene.camera.position, &bvh.order);
            let frame = FrameN::new(scene, &spheres, &bvh);
            trace_ray_n(&frame, packet, depth, &mut scratch, &mut counts).to_array()[0]
        }
    };
    (color, counts)
}

/// The scene used by the intersection tests: just the spheres.
fn spheres_only(spheres: &[Sphere]) -> Scene {
    scene(1, 1, spheres.to_vec(), Vec::new())
}

/// The closest hit of `ray` from each tracer. The packet backend traces the ray in all its
/// lanes, which must agree with each other.
fn closest_hits(ray: Ray, spheres: &[Sphere]) -> Vec<(Tracer, Option<Hit>)> {
    let scene = spheres_only(spheres);
    Tracer::ALL
        .into_iter()
        .map(|tracer| {
            let bvh = tracer.tree(&scene);
            let hit = match tracer.backend {
                Backend::Scalar => Frame::new(&scene, &scene.spheres, &bvh)
                    .geometry
                    .closest_hit(&ray),
                Backend::Packet => {
                    let spheres = SpheresN::new(&scene.spheres, scene.camera.position, &bvh.order);
                    let hits =
                        GeometryN::new(&spheres, &bvh).closest_hit_n(&RayN::from([ray; LANES]));
                    let lanes: Vec<Option<Hit>> = (0..LANES).map(|lane| hits.lane(lane)).collect();
                    assert!(
                        lanes.iter().all(|hit| *hit == lanes[0]),
                        "identical lanes disagree: {lanes:?}"
                    );
                    lanes[0]
                }
            };
            (tracer, hit)
        })
        .collect()
}

/// Whether each tracer finds `ray` blocked (all the packet's lanes must agree).
fn occlusions(ray: Ray, spheres: &[Sphere]) -> Vec<(Tracer, bool)> {
    let scene = spheres_only(spheres);
    Tracer::ALL
        .into_iter()
        .map(|tracer| {
            let bvh = tracer.tree(&scene);
            let blocked = match tracer.backend {
                Backend::Scalar => Frame::new(&scene, &scene.spheres, &bvh)
                    .geometry
                    .occluded(&ray),
                Backend::Packet => {
                    let spheres = SpheresN::new(&scene.spheres, scene.camera.position, &bvh.order);
                    let blocked = GeometryN::new(&spheres, &bvh)
                        .occluded_n(&RayN::from([ray; LANES]), &mut 0)
                        .count();
                    let lanes = LANES as u64;
                    assert!(
                        blocked == 0 || blocked == lanes,
                        "identical lanes disagree: {blocked} of {lanes} blocked"
                    );
                    blocked == lanes
                }
            };
            (tracer, blocked)
        })
        .collect()
}

/// Both roots of `ray` against `sphere` (listed first, index 0), as the scalar code solves them.
fn roots(ray: &Ray, sphere: &Sphere) -> Option<(f32, f32)> {
    intersect_ray_sphere(ray, direction_scale(ray.direction), sphere, 0)
}

/// Distance in units in the last place between two finite floats of the same sign.
fn ulps(a: f32, b: f32) -> u32 {
    a.to_bits().abs_diff(b.to_bits())
}

/// Every tracer hits sphere `want.0` at `t = want.1` within `max_ulps`, or both miss.
#[track_caller]
fn assert_hit(what: &str, ray: Ray, spheres: &[Sphere], want: Option<(u32, f32)>, max_ulps: u32) {
    for (tracer, hit) in closest_hits(ray, spheres) {
        let ok = match (hit, want) {
            (None, None) => true,
            (Some(hit), Some((sphere, t))) => hit.sphere == sphere && ulps(hit.t, t) <= max_ulps,
            _ => false,
        };
        assert!(ok, "{what} ({}): got {hit:?}, want {want:?}", tracer.name());
    }
}

#[track_caller]
fn assert_occluded(what: &str, ray: Ray, spheres: &[Sphere], want: bool) {
    for (tracer, blocked) in occlusions(ray, spheres) {
        assert_eq!(blocked, want, "{what} ({}): occluded", tracer.name());
    }
}

// ---------------------------------------------------------------------------------------------
// Lighting

#[test]
fn ambient_lights_scale_the_sphere_colour_and_misses_show_the_background() {
    // Ambient intensities add: 0.5 + 0.25 = 0.75, so (200, 100, 40) * 0.75 = (150, 75, 30).
    let mut lit = head_on(
        sphere([0.0, 0.0, 4.0], 1.0, [200.0, 100.0, 40.0]),
        vec![ambient(0.5), ambient(0.25)],
    );
    lit.render.background = Vec3::new(10.0, 20.0, 30.0);
    // Which of the 4x4 pixels hit: canvas x = c - 2 and y = 1 - r give D = (x/4, y/4, 1), and
    // the line through the origin misses (0, 0, 4) by d with d^2 = 16 - 16 / (1 + s),
    // s = (x^2 + y^2) / 16. d < 1 needs s < 1/15 = 0.0667: the centre (s = 0) and its four
    // neighbours (s = 1/16 = 0.0625); the next ring has s >= 2/16. A plus sign of 5 pixels.
    let plus = [(2, 1), (1, 1), (3, 1), (2, 0), (2, 2)];
    for (tracer, film, _) in renders(&lit) {
        for row in 0..4 {
            for column in 0..4 {
                let want = if plus.contains(&(column, row)) {
                    [150.0, 75.0, 30.0]
                } else {
                    [10.0, 20.0, 30.0]
                };
                let got = pixel(&film, column, row);
                assert_color(&format!("pixel ({column}, {row})"), tracer, got, want);
            }
        }
        assert_eq!(film.to_rgb8().get_pixel(2, 1).0, [150, 75, 30]);
    }

    // The 8-bit image rounds half to even, like the canvas: (255, 253, 1) * 0.5 =
    // (127.5, 126.5, 0.5), all exact in f32, becomes (128, 126, 0).
    let halves = head_on(
        sphere([0.0, 0.0, 4.0], 1.0, [255.0, 253.0, 1.0]),
        vec![ambient(0.5)],
    );
    for (tracer, film, _) in renders(&halves) {
        assert_color(
            "half levels",
            tracer,
            axis_pixel(&film),
            [127.5, 126.5, 0.5],
        );
        assert_eq!(
            film.to_rgb8().get_pixel(2, 1).0,
            [128, 126, 0],
            "{}",
            tracer.name()
        );
    }
}

#[test]
fn point_light_adds_intensity_times_cosine() {
    let target = sphere([0.0, 0.0, 4.0], 1.0, [200.0, 100.0, 50.0]);
    // Light at the camera: L = (0, 0, 0) - (0, 0, 3) = (0, 0, -3), cos = N.L / |N||L| = 3/3 = 1,
    // lighting 0.6: (200, 100, 50) * 0.6 = (120, 60, 30).
    let camera_light = head_on(target, vec![point(0.6, [0.0, 0.0, 0.0])]);
    assert_axis_color("light at the camera", &camera_light, [120.0, 60.0, 30.0]);

    // Light at (0, 3, -1): L = (0, 3, -4), |L| = 5, cos = 4/5, lighting 0.6 * 0.8 = 0.48:
    // (96, 48, 24).
    let oblique = head_on(target, vec![point(0.6, [0.0, 3.0, -1.0])]);
    assert_axis_color("light at 37 degrees", &oblique, [96.0, 48.0, 24.0]);

    // Light behind the surface: L = (0, 0, 10) - (0, 0, 3) = (0, 0, 7), N.L = -7 <= 0: no
    // diffuse term (shadows off, so this is the cosine test and not the sphere's self-shadow).
    let mut behind = head_on(target, vec![point(0.6, [0.0, 0.0, 10.0])]);
    behind.render.shadows = false;
    assert_axis_color("light behind the surface", &behind, [0.0, 0.0, 0.0]);
}

#[test]
fn directional_light_uses_a_direction_whatever_its_length() {
    let target = sphere([0.0, 0.0, 4.0], 1.0, [200.0, 100.0, 50.0]);
    // L = (0, 4, -3): N.L = 3, |L| = 5, cos = 0.6, lighting 0.5 * 0.6 = 0.3: (60, 30, 15).
    // Doubling L changes nothing: the cosine divides by |L|.
    for direction in [[0.0, 4.0, -3.0], [0.0, 8.0, -6.0]] {
        let lit = head_on(target, vec![directional(0.5, direction)]);
        assert_axis_color("directional light", &lit, [60.0, 30.0, 15.0]);
    }
}

#[test]
fn specular_highlight_is_the_cosine_to_the_phong_exponent() {
    // Point light 0.5 at (0, 3, -1): L = (0, 3, -4), diffuse 0.5 * 4/5 = 0.4.
    // R = 2 N (N.L) - L = 2 (0, 0, -1) 4 - (0, 3, -4) = (0, -3, -4), |R| = 5;
    // V = (0, 0, -1): R.V / (|R||V|) = 4/5 = 0.8, specular 0.5 * 0.8^n.
    // Colour 100: total 100 * (0.4 + 0.5 * 0.8^n).
    let cases = [
        (None, 40.0),           // matte: 100 * 0.4
        (Some(0.0), 90.0),      // 0.8^0 = 1: 100 * (0.4 + 0.5)
        (Some(0.5), 84.7214),   // sqrt(0.8) = 0.894427: 100 * (0.4 + 0.447214)
        (Some(1.0), 80.0),      // 100 * (0.4 + 0.4)
        (Some(2.0), 72.0),      // 0.8^2 = 0.64: 100 * (0.4 + 0.32)
        (Some(10.0), 45.36871), // 0.8^10 = 0.1073742: 100 * (0.4 + 0.0536871)
    ];
    for (specular, level) in cases {
        let target = Sphere {
            specular,
            ..sphere([0.0, 0.0, 4.0], 1.0, [100.0, 100.0, 100.0])
        };
        let lit = head_on(target, vec![point(0.5, [0.0, 3.0, -1.0])]);
        let what = format!("specular {specular:?}");
        assert_axis_color(&what, &lit, [level; 3]);
    }
}

#[test]
fn specular_is_not_gated_on_the_diffuse_term() {
    // A ray D = (10, -1, 0) from (-100, 11, 0) reaches the unit sphere at the origin at t = 10,
    // P = (0, 1, 0), N = (0, 1, 0) (the other root, 1012/101, is the exit). A directional light
    // along L = (10, -1, 0) is just below the horizon: N.L = -1, no diffuse. But
    // R = 2 N (N.L) - L = (0, -2, 0) - (10, -1, 0) = (-10, -1, 0) and V = (-10, 1, 0) give
    // R.V = 100 - 1 = 99 > 0, |R||V| = 101, so with exponent 1 the highlight is 99/101 and
    // colour 101 becomes 99. Shadows off: the sphere would shadow its own far side.
    let target = Sphere {
        specular: Some(1.0),
        ..sphere([0.0, 0.0, 0.0], 1.0, [101.0, 101.0, 101.0])
    };
    let mut lit = scene(
        1,
        1,
        vec![target],
        vec![directional(1.0, [10.0, -1.0, 0.0])],
    );
    lit.render.shadows = false;
    let grazing = Ray::primary(
        Vec3::new(-100.0, 11.0, 0.0),
        Vec3::new(10.0, -1.0, 0.0),
        1.0,
    );
    for tracer in Tracer::ALL {
        let (color, counts) = trace_one(tracer, &lit, grazing, 0);
        assert_color("highlight below the horizon", tracer, color, [99.0; 3]);
        assert_eq!(counts, RayCounts::default(), "{}", tracer.name());
    }
}

// ---------------------------------------------------------------------------------------------
// Shadows

/// The head-on sphere (colour 250) under ambient 0.2 and `light`, with `blocker` somewhere.
fn shadow_scene(light: Light, blocker: Sphere, shadows: bool) -> Scene {
    let target = sphere([0.0, 0.0, 4.0], 1.0, [250.0, 250.0, 250.0]);
    let mut lit = scene(4, 4, vec![target, blocker], vec![ambient(0.2), light]);
    lit.render.shadows = shadows;
    lit
}

#[test]
fn a_blocked_light_adds_nothing_when_shadows_are_on() {
    // Point light 0.6 at (0, 3, -1): L = (0, 3, -4), unblocked lighting 0.2 + 0.6 * 4/5 = 0.68,
    // colour 250 * 0.68 = 170. A ball of radius 0.5 at the midpoint P + L/2 = (0, 1.5, 1)
    // blocks the shadow ray at t = 0.5 (< t_max = 1), leaving ambient: 250 * 0.2 = 50. The
    // ball is 1.5 away from the view axis, so it does not hide the axis pixel.
    let light = point(0.6, [0.0, 3.0, -1.0]);
    let blocker = sphere([0.0, 1.5, 1.0], 0.5, [0.0, 0.0, 0.0]);
    assert_axis_color("shadows on", &shadow_scene(light, blocker, true), [50.0; 3]);
    assert_axis_color(
        "shadows off",
        &shadow_scene(light, blocker, false),
        [170.0; 3],
    );

    // A directional light along the same L is blocked by the same ball.
    let sun = directional(0.6, [0.0, 3.0, -4.0]);
    assert_axis_color(
        "sun, shadows on",
        &shadow_scene(sun, blocker, true),
        [50.0; 3],
    );
    assert_axis_color(
        "sun, shadows off",
        &shadow_scene(sun, blocker, false),
        [170.0; 3],
    );
}

#[test]
fn point_light_shadow_rays_stop_at_the_light() {
    // Point light at (0, 1.5, 1): L = (0, 1.5, -2), |L| = 2.5, cos = 2/2.5 = 0.8, lighting
    // 0.2 + 0.6 * 0.8 = 0.68: 170. A ball at P + 2L = (0, 3, -1) lies beyond the light
    // (t = 2 > t_max = 1): no shadow. A directional light along the same L has t_max = +inf,
    // so the same ball blocks it: 250 * 0.2 = 50.
    let blocker = sphere([0.0, 3.0, -1.0], 0.5, [0.0, 0.0, 0.0]);
    let light = point(0.6, [0.0, 1.5, 1.0]);
    assert_axis_color(
        "ball beyond the lamp",
        &shadow_scene(light, blocker, true),
        [170.0; 3],
    );
    let sun = directional(0.6, [0.0, 1.5, -2.0]);
    assert_axis_color(
        "ball in the sun's way",
        &shadow_scene(sun, blocker, true),
        [50.0; 3],
    );
}

// ---------------------------------------------------------------------------------------------
// Reflections

#[test]
fn a_perfect_mirror_shows_the_background_and_depth_zero_its_own_colour() {
    // Mirror (reflective 1) under ambient 1: local colour (100, 100, 100). On the axis the
    // reflected ray is 2 N (N.V) - V = 2 (0,0,-1) 1 - (0,0,-1) = (0, 0, -1), back past the
    // camera into nothing: local * (1 - 1) + background * 1 = background.
    let mirror = Sphere {
        reflective: 1.0,
        ..sphere([0.0, 0.0, 4.0], 1.0, [100.0, 100.0, 100.0])
    };
    let mut mirrored = head_on(mirror, vec![ambient(1.0)]);
    mirrored.render.background = Vec3::new(10.0, 20.0, 30.0);
    for (depth, want) in [
        (0, [100.0; 3]),
        (1, [10.0, 20.0, 30.0]),
        (3, [10.0, 20.0, 30.0]),
    ] {
        mirrored.render.recursion_depth = depth;
        assert_axis_color(&format!("depth {depth}"), &mirrored, want);
    }

    // Reflective 0 never bounces, whatever the depth.
    let matte = Sphere {
        reflective: 0.0,
        ..mirror
    };
    let mut plain = head_on(matte, vec![ambient(1.0)]);
    plain.render.recursion_depth = 3;
    plain.render.background = Vec3::new(10.0, 20.0, 30.0);
    assert_axis_color("reflective 0", &plain, [100.0; 3]);
}

#[test]
fn a_mirror_facing_a_coloured_sphere_mixes_the_two() {
    // Blue mirror (0, 0, 200), reflective 0.25, at (0, 0, 4); red ball (255, 0, 0) at
    // (0, 0, -4), behind the camera where no primary ray goes (they start at t = d = 1 along
    // +z). The axis ray reflects from (0, 0, 3) along (0, 0, -1) and hits the red ball at
    // (0, 0, -3). Ambient 1: (0, 0, 200) * 0.75 + (255, 0, 0) * 0.25 = (63.75, 0, 150).
    let mirror = Sphere {
        reflective: 0.25,
        ..sphere([0.0, 0.0, 4.0], 1.0, [0.0, 0.0, 200.0])
    };
    let red = sphere([0.0, 0.0, -4.0], 1.0, [255.0, 0.0, 0.0]);
    let mut facing = scene(4, 4, vec![mirror, red], vec![ambient(1.0)]);
    facing.render.recursion_depth = 0;
    assert_axis_color("depth 0", &facing, [0.0, 0.0, 200.0]);
    facing.render.recursion_depth = 2;
    assert_axis_color("depth 2", &facing, [63.75, 0.0, 150.0]);
}

#[test]
fn facing_mirrors_bounce_exactly_depth_times() {
    // Two half mirrors on the axis, A = (200, 0, 0) at (0, 0, 4) and B = (0, 0, 200) at
    // (0, 0, -4), ambient 1. The axis ray goes A, B, A, ... and with f_X(d) the colour seen on
    // X with d bounces left: f_X(0) = x, f_A(d) = a/2 + f_B(d - 1)/2 (and symmetrically):
    //   f_A(0) = a                      = (200, 0, 0)
    //   f_A(1) = a/2 + b/2              = (100, 0, 100)
    //   f_A(2) = a/2 + (b/2 + a/2)/2    = 3a/4 + b/4      = (150, 0, 50)
    //   f_A(3) = a/2 + (3b/4 + a/4)/2   = 5a/8 + 3b/8     = (125, 0, 75)
    //   f_A(4) = a/2 + (5b/8 + 3a/8)/2  = 11a/16 + 5b/16  = (137.5, 0, 62.5)
    //   f_A(5) = a/2 + (11b/16 + 5a/16)/2 = 21a/32 + 11b/32 = (131.25, 0, 68.75)
    // and depth d traces d reflection rays, no shadow rays (only ambient light).
    let half_mirror = |z: f32, color: [f32; 3]| Sphere {
        reflective: 0.5,
        ..sphere([0.0, 0.0, z], 1.0, color)
    };
    let mirrors = scene(
        1,
        1,
        vec![
            half_mirror(4.0, [200.0, 0.0, 0.0]),
            half_mirror(-4.0, [0.0, 0.0, 200.0]),
        ],
        vec![ambient(1.0)],
    );
    let expected = [
        [200.0, 0.0, 0.0],
        [100.0, 0.0, 100.0],
        [150.0, 0.0, 50.0],
        [125.0, 0.0, 75.0],
        [137.5, 0.0, 62.5],
        [131.25, 0.0, 68.75],
    ];
    let axis = Ray::primary(Vec3::ZERO, Vec3::Z, 1.0);
    for (depth, want) in (0u32..).zip(expected) {
        for tracer in Tracer::ALL {
            let (color, counts) = trace_one(tracer, &mirrors, axis, depth);
            assert_color(&format!("depth {depth}"), tracer, color, want);
            let want_counts = RayCounts {
                primary: 0,
                shadow: 0,
                reflection: u64::from(depth),
            };
            assert_eq!(counts, want_counts, "depth {depth} ({})", tracer.name());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Camera

#[track_caller]
fn assert_direction(viewport: &Viewport, column: u32, row: u32, want: [f32; 3]) {
    let got = viewport.direction(column, row);
    let want = Vec3::from(want);
    assert!(
        got.abs_diff_eq(want, 1e-6),
        "pixel ({column}, {row}): got {got}, want {want}"
    );
}

#[test]
fn pixel_directions_follow_the_canvas_to_viewport_formula() {
    // 4x3, default viewport Vw = 4/3, Vh = 1, d = 1: x = c - 2, y = 3/2 - 1 - r,
    // D = (x (4/3) / 4, y / 3, 1) = (x / 3, y / 3, 1).
    let camera = Camera::default();
    let four_by_three = Viewport::new(&camera, 4, 3);
    assert_direction(&four_by_three, 0, 0, [-2.0 / 3.0, 1.0 / 6.0, 1.0]); // x = -2, y = 1/2
    assert_direction(&four_by_three, 2, 1, [0.0, -1.0 / 6.0, 1.0]); // x = 0, y = -1/2
    assert_direction(&four_by_three, 3, 2, [1.0 / 3.0, -0.5, 1.0]); // x = 1, y = -3/2

    // 3x2 (odd width: half-integer x), Vw = 3/2: D = (x (3/2) / 3, y / 2, 1) = (x / 2, y / 2, 1).
    let three_by_two = Viewport::new(&camera, 3, 2);
    assert_direction(&three_by_two, 0, 0, [-0.75, 0.0, 1.0]); // x = -3/2, y = 0
    assert_direction(&three_by_two, 2, 1, [0.25, -0.5, 1.0]); // x = 1/2, y = -1

    // An explicit 2x1 viewport at d = 2 on a 4x4 image: D = (x 2 / 4, y / 4, 2).
    let wide = Camera {
        viewport: Some((2.0, 1.0)),
        projection_plane: 2.0,
        ..camera
    };
    assert_direction(&Viewport::new(&wide, 4, 4), 3, 0, [0.5, 0.25, 2.0]); // x = 1, y = 1

    // A quarter turn about z, rows [[0,-1,0],[1,0,0],[0,0,1]]: R (x, y, z) = (-y, x, z). Its
    // transpose would give (y, -x, z), so this also pins the row-major reading.
    let rolled = Camera {
        rotation: rows([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
        ..camera
    };
    assert_direction(
        &Viewport::new(&rolled, 4, 3),
        0,
        0,
        [-1.0 / 6.0, -2.0 / 3.0, 1.0],
    );

    // The book's demo 06 camera: position (3, 0, 1), rows [[k,0,-k],[0,1,0],[k,0,k]] with
    // k = 0.7071: R (x, y, z) = (k (x - z), y, k (x + z)). The position moves the origin only.
    // The scene file's four digits, not 1/sqrt(2): the book's demo uses exactly this matrix.
    #[allow(clippy::approx_constant)]
    let k = 0.7071;
    let book = Camera {
        position: Vec3::new(3.0, 0.0, 1.0),
        rotation: rows([[k, 0.0, -k], [0.0, 1.0, 0.0], [k, 0.0, k]]),
        ..camera
    };
    let book_view = Viewport::new(&book, 4, 4);
    assert_direction(&book_view, 2, 1, [-k, 0.0, k]); // D = (0, 0, 1)
                                                      // Pixel (0, 0): D = (-2/4, 1/4, 1) -> (k (-1.5), 0.25, k (0.5)).
    assert_direction(&book_view, 0, 0, [-1.5 * k, 0.25, 0.5 * k]);
}

#[test]
fn camera_position_and_rotation_move_the_primary_rays() {
    // Camera at (4, 0, 4) turned to look along -x: rows [[0,0,-1],[0,1,0],[1,0,0]] map
    // (x, y, z) to (-z, y, x), so forward (0, 0, 1) -> (-1, 0, 0) and right (1, 0, 0) ->
    // (0, 0, 1). Red ball at (0, 0, 3), green ball at (0, 0, 5), radius 0.5, ambient 1.
    // 4x4 image, row 1 (y = 0):
    //   column 2, D = R (0, 0, 1) = (-1, 0, 0): passes (0, 0, 4), 1 from both centres: miss;
    //   column 1, D = R (-1/4, 0, 1) = (-1, 0, -1/4): reaches (0, 0, 3) at t = 4: red;
    //   column 3, D = R (1/4, 0, 1) = (-1, 0, 1/4): reaches (0, 0, 5) at t = 4: green.
    let balls = vec![
        sphere([0.0, 0.0, 3.0], 0.5, [255.0, 0.0, 0.0]),
        sphere([0.0, 0.0, 5.0], 0.5, [0.0, 255.0, 0.0]),
    ];
    let mut turned = scene(4, 4, balls, vec![ambient(1.0)]);
    turned.render.background = Vec3::new(10.0, 20.0, 30.0);
    turned.camera.position = Vec3::new(4.0, 0.0, 4.0);
    turned.camera.rotation = rows([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]);
    for (tracer, film, _) in renders(&turned) {
        assert_color("centre", tracer, pixel(&film, 2, 1), [10.0, 20.0, 30.0]);
        assert_color("left", tracer, pixel(&film, 1, 1), [255.0, 0.0, 0.0]);
        assert_color("right", tracer, pixel(&film, 3, 1), [0.0, 255.0, 0.0]);
    }

    // Without the turn the camera looks along +z, away from both balls: all background.
    let mut unturned = turned.clone();
    unturned.camera.rotation = Mat3::IDENTITY;
    for (tracer, film, _) in renders(&unturned) {
        for &color in film.pixels() {
            assert_color("unturned", tracer, color, [10.0, 20.0, 30.0]);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Ray counts

#[test]
fn ray_counts_match_a_hand_count() {
    // 2x2 image, default viewport: D = (x/2, y/2, 1) with x = c - 1, y = -r:
    //   (0, 0): (-1/2, 0, 1)    (1, 0): (0, 0, 1)
    //   (0, 1): (-1/2, -1/2, 1) (1, 1): (0, -1/2, 1)
    // Front ball at (0, 0, 10), radius 5: with a = D.D, b' = -10, c = 75, a ray hits when
    // b'^2 - a c = 100 - 75 a >= 0, i.e. a <= 4/3: a = 1 and 1.25 hit, a = 1.5 (pixel (0, 1))
    // misses. Back ball at (0, 0, -10), radius 8, behind the camera.
    // Both reflective 0.5. The axis ray reflects from (0, 0, 5) straight back, hits the back
    // ball at (0, 0, -2), reflects straight forward to (0, 0, 5), and so on. The two oblique
    // rays hit the front ball at (-3, 0, 6) and (0, -3, 6), N = (-0.6, 0, -0.8) (and its
    // twin), and reflect along (-1.1, 0, 0.2) (and its twin): forward and out, into nothing.
    // Per depth d: the axis pixel has d + 1 hits and d reflection rays, each oblique pixel
    // min(d, 1) reflection rays and that many hits more than its primary hit.
    // Two non-ambient lights: two shadow rays per hit.
    let reflective = |center: [f32; 3], radius: f32| Sphere {
        reflective: 0.5,
        specular: Some(10.0),
        ..sphere(center, radius, [200.0, 150.0, 100.0])
    };
    let spheres = vec![
        reflective([0.0, 0.0, 10.0], 5.0),
        reflective([0.0, 0.0, -10.0], 8.0),
    ];
    let lights = vec![
        ambient(0.2),
        point(0.5, [0.0, 20.0, 0.0]),
        directional(0.3, [1.0, 1.0, -1.0]),
    ];
    let mut counted = scene(2, 2, spheres, lights);
    // (depth, shadows, primary, shadow, reflection)
    let cases = [
        (0, true, 4, 2 * 3, 0),       // hits 3 (primary only)
        (1, true, 4, 2 * (2 + 2), 3), // axis 2 hits, obliques 2 each with the escaping bounce
        (2, true, 4, 2 * (3 + 2), 4), // axis 3 hits, 2 bounces; obliques 1 hit, 1 bounce each
        (5, true, 4, 2 * (6 + 2), 7), // axis 6 hits, 5 bounces
        (5, false, 4, 0, 7),          // no shadow rays at all
    ];
    for (depth, shadows, primary, shadow, reflection) in cases {
        counted.render.recursion_depth = depth;
        counted.render.shadows = shadows;
        let want = RayCounts {
            primary,
            shadow,
            reflection,
        };
        for (tracer, _, stats) in renders(&counted) {
            assert_eq!(
                stats.rays,
                want,
                "depth {depth}, shadows {shadows} ({})",
                tracer.name()
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Intersection edge cases

/// The book's floor: radius 5000 at (0, -5001, 0), its top at y = -1.
fn floor() -> Sphere {
    sphere([0.0, -5001.0, 0.0], 5000.0, [255.0, 255.0, 0.0])
}

#[test]
fn a_tangent_ray_touches_once() {
    // Unit sphere at (0, 0, 5), ray from (1, 0, 0) along z: OC = (1, 0, -5), b' = -5,
    // OC - (b'/a) D = (1, 0, 0), disc = 1 (1 - 1) = 0; q = 5, c = 1 + 25 - 1 = 25: the double
    // root 25/5 = 5/1 = 5, both exact.
    let ball = sphere([0.0, 0.0, 5.0], 1.0, [1.0; 3]);
    let tangent = ray([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.0, f32::INFINITY);
    assert_eq!(roots(&tangent, &ball), Some((5.0, 5.0)));
    assert_hit("tangent", tangent, &[ball], Some((0, 5.0)), 0);
    // A hair further out the ray misses.
    let outside = ray([1.0001, 0.0, 0.0], [0.0, 0.0, 1.0], 0.0, f32::INFINITY);
    assert_eq!(roots(&outside, &ball), None);
    assert_hit("just outside", outside, &[ball], None, 0);
}

#[test]
fn from_inside_only_the_far_root_counts() {
    // Radius 2 at (0, 0, 1), ray from the origin along z: b' = -1, disc = 4, q = 3, c = -3:
    // roots -3/3 = -1 (behind) and 3/1 = 3.
    let ball = sphere([0.0, 0.0, 1.0], 2.0, [1.0; 3]);
    let inside = ray([0.0; 3], [0.0, 0.0, 1.0], 0.001, f32::INFINITY);
    assert_hit("inside", inside, &[ball], Some((0, 3.0)), 0);
    assert_occluded(
        "inside, t < 3",
        Ray {
            t_max: 3.0,
            ..inside
        },
        &[ball],
        false,
    );
    assert_occluded(
        "inside, t < 3.5",
        Ray {
            t_max: 3.5,
            ..inside
        },
        &[ball],
        true,
    );
}

#[test]
fn a_sphere_behind_the_origin_is_not_hit() {
    // Unit sphere at (0, 0, -5), ray along +z: b' = 5, disc = 1, q = -6, c = 24: roots
    // 24/-6 = -4 and -6/1 = -6, both behind.
    let ball = sphere([0.0, 0.0, -5.0], 1.0, [1.0; 3]);
    let away = ray([0.0; 3], [0.0, 0.0, 1.0], 0.0, f32::INFINITY);
    assert_eq!(roots(&away, &ball), Some((-4.0, -6.0)));
    assert_hit("behind", away, &[ball], None, 0);
    assert_occluded("behind", away, &[ball], false);
}

#[test]
fn t_min_and_t_max_are_strict() {
    // Unit sphere at (0, 0, 3), ray along +z: b' = -3, disc = 1, q = 4, c = 8: roots
    // 8/4 = 2 and 4/1 = 4, both exact.
    let ball = [sphere([0.0, 0.0, 3.0], 1.0, [1.0; 3])];
    let along = |t_min, t_max| ray([0.0; 3], [0.0, 0.0, 1.0], t_min, t_max);
    assert_hit("open", along(0.0, f32::INFINITY), &ball, Some((0, 2.0)), 0);
    assert_hit(
        "t_min at the near root",
        along(2.0, f32::INFINITY),
        &ball,
        Some((0, 4.0)),
        0,
    );
    assert_hit("both roots at the ends", along(2.0, 4.0), &ball, None, 0);
    assert_hit("t_max at the near root", along(0.0, 2.0), &ball, None, 0);
    assert_hit(
        "t_max past the near root",
        along(0.0, 2.001),
        &ball,
        Some((0, 2.0)),
        0,
    );
    assert_occluded("both roots at the ends", along(2.0, 4.0), &ball, false);
    assert_occluded("t_max past the far root", along(2.0, 4.001), &ball, true);
}

#[test]
fn of_two_equally_close_spheres_the_first_listed_wins() {
    // Along +z from the origin: A, unit at (0, 0, 3), is entered at t = 2; B, unit at
    // (1, 0, 2), is touched at t = 2 (OC - (b'/a) D = (-1, 0, 0), disc = 0, q = 2, c = 4).
    let a = sphere([0.0, 0.0, 3.0], 1.0, [1.0; 3]);
    let b = sphere([1.0, 0.0, 2.0], 1.0, [2.0; 3]);
    let along = ray([0.0; 3], [0.0, 0.0, 1.0], 0.0, f32::INFINITY);
    assert_hit("A listed first", along, &[a, b], Some((0, 2.0)), 0);
    assert_hit("B listed first", along, &[b, a], Some((0, 2.0)), 0);
    assert_hit("the same sphere twice", along, &[a, a], Some((0, 2.0)), 0);
}

#[test]
fn the_book_floor_is_hit_at_its_top_and_never_by_itself() {
    // Straight down from the origin: OC = (0, 5001, 0), b' = -5001, disc = 5000^2 = 2.5e7
    // (exact in f32), q = 5001 + 5000 = 10001, c = 5001^2 - 5000^2 = 10001 (exact in f64):
    // the near root c/q = 1.
    let floor_and_ball = [sphere([0.0, 3.0, 10.0], 1.0, [1.0; 3]), floor()];
    let down = ray([0.0; 3], [0.0, -1.0, 0.0], 0.001, f32::INFINITY);
    assert_hit("straight down", down, &floor_and_ball, Some((1, 1.0)), 1);

    // Rays leaving the top (0, -1, 0) upwards, with the origin-sphere hint: roots 0 and
    // -2 b'/a < 0, so the floor is not hit again.
    let top = [0.0, -1.0, 0.0];
    for up in [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.3, 0.01, -2.0]] {
        let bounce = from_surface(ray(top, up, 0.001, f32::INFINITY), 1);
        assert_hit(&format!("bounce {up:?}"), bounce, &floor_and_ball, None, 0);
    }
    // The same from a point found by an oblique primary ray, which is on the floor only up to
    // rounding: the hint, not the arithmetic, keeps the bounce off the floor.
    let oblique = ray([0.0; 3], [0.3, -0.2, 1.0], 1.0, f32::INFINITY);
    let (_, hit) = closest_hits(oblique, &floor_and_ball)[0];
    let hit = hit.expect("the floor is below");
    assert_eq!(hit.sphere, 1);
    let landing = oblique.origin + oblique.direction * hit.t;
    let mirrored = Vec3::new(0.3, 0.2, 1.0); // D with its vertical part flipped
    let bounce = from_surface(
        ray(landing.into(), mirrored.into(), 0.001, f32::INFINITY),
        1,
    );
    assert_hit(
        "bounce from an oblique landing",
        bounce,
        &floor_and_ball,
        None,
        0,
    );

    // Shadow rays from the top to the book's lights are not blocked by the floor itself:
    // point (2, 1, 0) gives L = (2, 2, 0) with t_max = 1; directional (1, 4, 4), t_max = +inf.
    let to_lamp = from_surface(ray(top, [2.0, 2.0, 0.0], 0.001, 1.0), 1);
    assert_occluded("to the lamp", to_lamp, &floor_and_ball, false);
    let to_sun = from_surface(ray(top, [1.0, 4.0, 4.0], 0.001, f32::INFINITY), 1);
    assert_occluded("to the sun", to_sun, &floor_and_ball, false);
    // But a light under the floor is: roots 0 and -2 b'/a = -2 (5000 * -1) / 1 = 10000.
    let to_underground = from_surface(ray(top, [0.0, -1.0, 0.0], 0.001, f32::INFINITY), 1);
    assert_occluded(
        "from the top downwards",
        to_underground,
        &floor_and_ball,
        true,
    );
}

#[test]
fn a_ray_leaving_a_surface_inwards_hits_the_far_side_at_the_chord() {
    // Radius 5 at the origin; (-3, -4, 0) and (3, -4, 0) are on it, 6 apart. With the hint the
    // roots are 0 and -2 b'/a: D = (1, 0, 0) gives b' = -3, a = 1, t = 6 (the chord);
    // D = (2, 0, 0) gives b' = -6, a = 4, t = 3 (chord / |D|).
    let ball = [sphere([0.0; 3], 5.0, [1.0; 3])];
    let start = [-3.0, -4.0, 0.0];
    let unit = from_surface(ray(start, [1.0, 0.0, 0.0], 0.001, f32::INFINITY), 0);
    assert_hit("unit direction", unit, &ball, Some((0, 6.0)), 0);
    let double = from_surface(ray(start, [2.0, 0.0, 0.0], 0.001, f32::INFINITY), 0);
    assert_hit("double direction", double, &ball, Some((0, 3.0)), 0);
    // From (0, 0, -5) along (0.6, 0, 0.8): b' = -4, a = 1, t = 8, ending at (4.8, 0, 1.4)
    // (4.8^2 + 1.4^2 = 25). 0.6 and 0.8 round in f32, so allow a few ulps.
    let slanted = from_surface(
        ray([0.0, 0.0, -5.0], [0.6, 0.0, 0.8], 0.001, f32::INFINITY),
        0,
    );
    assert_hit("slanted", slanted, &ball, Some((0, 8.0)), 4);
    // Pointing outwards, both roots are <= 0: no hit.
    let outwards = from_surface(ray(start, [-1.0, 0.0, 0.0], 0.001, f32::INFINITY), 0);
    assert_hit("outwards", outwards, &ball, None, 0);
}
