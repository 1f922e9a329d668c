//! The packet backend against the scalar reference, bit for bit.
//!
//! Both backends evaluate the same f32 formulas in the same order (DESIGN.md, "Numerics"), so
//! there is no tolerance anywhere in this file: hits are compared by sphere index and the bits
//! of `t`, colours by the bits of every channel, ray counts exactly. Inputs come from a seeded
//! generator, and every failure names the seed that reproduces it.
//!
//! * Lane level: `closest_hit_n` / `occluded_n` against `closest_hit` / `occluded` for random and
//!   hand-made rays, with partly masked packets, each through the plain loop and through a
//!   BVH, against the scalar plain loop; `pow_n` against `pow`.
//! * Image level: random scenes (some with several samples per pixel), edge-case scenes, the
//!   book's scenes, and 1 vs 2 threads, with both backends and both acceleration choices
//!   against the scalar plain loop.

use std::f32::consts::{FRAC_1_SQRT_2, PI};

use glam::{EulerRot, Mat3, Vec3};
use raypack::accel::{BuildOptions, Bvh};
use raypack::film::Framebuffer;
use raypack::packet::lanes::{F32xN, MaskN, LANES};
use raypack::packet::shade::pow_n;
use raypack::packet::{GeometryN, RayN, SpheresN};
use raypack::render::{
    render, with_threads, Accel, Backend, RayCounts, RenderOptions, RenderStats,
};
use raypack::scalar::shade::pow;
use raypack::scalar::{Geometry, Hit, Ray};
use raypack::scene::{Camera, Light, RenderSettings, Scene, Sphere};

// ---------------------------------------------------------------------------------------------
// A small deterministic generator

/// SplitMix64: tiny, fast, and the same sequence on every machine, so a seed in a failure
/// message reproduces the failing input exactly.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1), on the 2^-24 grid so every value is an exact f32.
    fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    fn range(&mut self, low: f32, high: f32) -> f32 {
        low + (high - low) * self.unit()
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    fn chance(&mut self, probability: f32) -> bool {
        self.unit() < probability
    }

    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }

    fn vec3(&mut self, low: f32, high: f32) -> Vec3 {
        Vec3::new(
            self.range(low, high),
            self.range(low, high),
            self.range(low, high),
        )
    }

    /// A uniformly distributed unit vector (rejection sampling in the unit ball).
    fn direction(&mut self) -> Vec3 {
        loop {
            let v = self.vec3(-1.0, 1.0);
            let length_squared = v.length_squared();
            if length_squared > 1e-4 && length_squared <= 1.0 {
                return v / length_squared.sqrt();
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Random spheres and scenes

/// The book's floor: radius 5000 at (0, -5001, 0), the case that needs the stable quadratic.
fn book_floor(color: Vec3, specular: Option<f32>, reflective: f32) -> Sphere {
    Sphere {
        center: Vec3::new(0.0, -5001.0, 0.0),
        radius: 5000.0,
        color,
        specular,
        reflective,
    }
}

fn random_material(rng: &mut Rng) -> (Vec3, Option<f32>, f32) {
    let color = if rng.chance(0.8) {
        rng.vec3(0.0, 255.0)
    } else {
        // Whole levels, as scene files usually give them.
        rng.vec3(0.0, 255.0).round()
    };
    let specular = match rng.below(8) {
        0 | 1 => None,
        2 => Some(0.0),
        3..=5 => Some(rng.pick(&[1.0, 10.0, 500.0, 1000.0])),
        _ => Some(rng.range(0.0, 1500.0)),
    };
    let reflective = match rng.below(4) {
        0 => 0.0,
        1 => 1.0,
        _ => rng.unit(),
    };
    (color, specular, reflective)
}

/// A sphere 1.5 to 15 away from `around` in the direction `rotation * d` for a random `d`,
/// in front of a camera at `around` with that rotation more often than not.
fn random_sphere(rng: &mut Rng, around: Vec3, rotation: Mat3) -> Sphere {
    let mut direction = rng.direction();
    if rng.chance(0.7) {
        direction.z = direction.z.abs();
    }
    let (color, specular, reflective) = random_material(rng);
    Sphere {
        center: around + rotation * direction * rng.range(1.5, 15.0),
        radius: rng.range(0.05, 3.0),
        color,
        specular,
        reflective,
    }
}

/// `count` random spheres, with the book's floor inserted at a random place if `floor`.
fn random_spheres(
    rng: &mut Rng,
    around: Vec3,
    rotation: Mat3,
    count: usize,
    floor: bool,
) -> Vec<Sphere> {
    let mut spheres: Vec<Sphere> = (0..count)
        .map(|_| random_sphere(rng, around, rotation))
        .collect();
    if floor {
        let (color, specular, reflective) = random_material(rng);
        let at = rng.below(spheres.len() + 1);
        spheres.insert(at, book_floor(color, specular, reflective));
    }
    if rng.chance(0.2) {
        // The same sphere twice in a different material: every hit on it is an exact tie,
        // which the first listed must win in both backends.
        let (color, specular, reflective) = random_material(rng);
        let twin = Sphere {
            color,
            specular,
            reflective,
            ..spheres[rng.below(spheres.len())]
        };
        let at = rng.below(spheres.len() + 1);
        spheres.insert(at, twin);
    }
    spheres
}

fn random_light(rng: &mut Rng, around: Vec3) -> Light {
    match rng.below(3) {
        0 => Light::Ambient {
            intensity: rng.range(0.0, 0.6),
        },
        1 => Light::Point {
            intensity: rng.range(0.0, 1.0),
            position: around + rng.vec3(-10.0, 10.0),
        },
        _ => Light::Directional {
            intensity: rng.range(0.0, 1.0),
            // Not normalised, as in scene files.
            direction: rng.direction() * rng.range(0.1, 5.0),
        },
    }
}

/// A proper rotation from random Euler angles (or the identity, as in most of the book).
fn random_rotation(rng: &mut Rng) -> Mat3 {
    if rng.chance(0.3) {
        return Mat3::IDENTITY;
    }
    Mat3::from_euler(
        EulerRot::YXZ,
        rng.range(-PI, PI),
        rng.range(-PI / 2.0, PI / 2.0),
        rng.range(-PI, PI),
    )
}

/// Random scene number `seed`: mostly tiny images, a few odd sizes up to 257x181.
fn random_scene(seed: u64) -> Scene {
    let mut rng = Rng::new(seed);
    let (width, height) = match seed % 40 {
        7 => (257, 181),
        3 | 23 => (13, 7),
        13 | 33 => (31, 17),
        _ => (1 + rng.below(40) as u32, 1 + rng.below(30) as u32),
    };
    let position = rng.vec3(-3.0, 3.0);
    let rotation = random_rotation(&mut rng);
    let camera = Camera {
        position,
        rotation,
        viewport: rng
            .chance(0.2)
            .then(|| (rng.range(0.2, 3.0), rng.range(0.2, 3.0))),
        projection_plane: if rng.chance(0.2) {
            rng.range(0.2, 3.0)
        } else {
            1.0
        },
    };
    // Mostly a handful of spheres, sometimes up to 64.
    let most = if rng.chance(0.6) { 8 } else { 64 };
    let count = 1 + rng.below(most);
    let floor = rng.chance(0.3);
    let spheres = random_spheres(&mut rng, position, rotation, count, floor);
    let lights = (0..rng.below(5))
        .map(|_| random_light(&mut rng, position))
        .collect();
    let render = RenderSettings {
        width,
        height,
        background: if rng.chance(0.5) {
            Vec3::ZERO
        } else {
            rng.vec3(0.0, 255.0)
        },
        recursion_depth: rng.below(6) as u32,
        shadows: rng.chance(0.7),
        epsilon: match rng.below(5) {
            0 => 0.0,
            1 | 2 => 0.001,
            3 => 0.05,
            _ => rng.range(1e-5, 0.1),
        },
        // Some scenes antialiased, with sample counts that fill packets and some that do not.
        samples: if rng.chance(0.25) {
            1 + rng.below(9) as u32
        } else {
            1
        },
    };
    Scene {
        render,
        camera,
        spheres,
        lights,
    }
}

// ---------------------------------------------------------------------------------------------
// Lane level: intersections

/// A mask with lane `i` set where bit `i` of `bits` is.
fn mask(bits: u32) -> MaskN {
    let lanes: [f32; LANES] = std::array::from_fn(|i| f32::from((bits >> i) & 1 == 1));
    F32xN::from_array(lanes).simd_gt(F32xN::ZERO).into()
}

/// The trees every lane check runs through: the plain loop, and a BVH with leaves of one
/// sphere, so that even a handful of spheres makes a tree of several levels, built directly and
/// by the mini-tree build over clusters of up to three spheres. Each comes with the packet
/// layout of its order, made once per scene: a layout is made on the thread pool, whose round
/// trip costs more than the packets checked against it.
fn trees(scene: &Scene) -> [(&'static str, Bvh, SpheresN); 3] {
    let options = BuildOptions {
        max_leaf: 1,
        clusters_from: usize::MAX,
        ..BuildOptions::default()
    };
    let clustered = BuildOptions {
        clusters_from: 0,
        cluster_size: 3,
        ..options
    };
    let laid_out = |name, bvh: Bvh| {
        let spheres = SpheresN::new(&scene.spheres, scene.camera.position, &bvh.order);
        (name, bvh, spheres)
    };
    [
        laid_out("plain loop", Bvh::linear(&scene.spheres)),
        laid_out(
            "BVH",
            Bvh::build(&scene.spheres, scene.camera.position, &options),
        ),
        laid_out(
            "BVH over clusters",
            Bvh::build(&scene.spheres, scene.camera.position, &clustered),
        ),
    ]
}

/// A hit as exactly comparable data: sphere index and the bits of `t`.
fn hit_bits(hit: Option<Hit>) -> Option<(u32, u32)> {
    hit.map(|hit| (hit.sphere, hit.t.to_bits()))
}

/// What the lane checks saw, to make sure the random cases exercise both outcomes.
#[derive(Default)]
struct Tally {
    lanes: u64,
    hits: u64,
    blocked: u64,
    surface: u64,
}

/// Traces `rays` as one packet with `active` lanes through each of `trees` and checks every
/// lane against the scalar plain loop, and the scalar traversal of each tree too: active lanes
/// must agree bit for bit, inactive lanes must report no hit and no blocker.
fn check_packet(
    label: &str,
    scene: &Scene,
    trees: &[(&'static str, Bvh, SpheresN)],
    rays: [Ray; LANES],
    active: u32,
    from_camera: bool,
    tally: &mut Tally,
) {
    let oracle = Bvh::linear(&scene.spheres);
    let oracle = Geometry::new(&scene.spheres, &oracle);
    for (tree, bvh, spheres) in trees {
        let label = format!("{label}, {tree}");
        let scalar = Geometry::new(&scene.spheres, bvh);
        let packet = GeometryN::new(spheres, bvh);
        check_lanes(&label, &oracle, &scalar, &packet, rays, active, from_camera);
    }
    for (lane, ray) in rays.iter().enumerate() {
        if (active >> lane) & 1 == 1 {
            let hit = oracle.closest_hit(ray);
            tally.lanes += 1;
            tally.hits += u64::from(hit.is_some());
            tally.blocked += u64::from(oracle.occluded(ray));
            tally.surface += u64::from(ray.origin_sphere.is_some());
        }
    }
}

fn check_lanes(
    label: &str,
    oracle: &Geometry,
    scalar: &Geometry,
    geometry_n: &GeometryN,
    rays: [Ray; LANES],
    active: u32,
    from_camera: bool,
) {
    let packet = RayN {
        active: mask(active),
        from_camera,
        ..RayN::from(rays)
    };
    let hits = geometry_n.closest_hit_n(&packet);
    // Any sphere may be tried first (the shadow test's blocker hint): the answer must not
    // depend on it. The label's length varies the choice from packet to packet.
    let mut first = label.len() % geometry_n.spheres.constants.len().max(1);
    let blocked = geometry_n.occluded_n(&packet, &mut first).bits();
    for (lane, &ray) in rays.iter().enumerate() {
        assert_eq!(
            ray_bits(&packet.lane(lane)),
            ray_bits(&ray),
            "{label}, lane {lane}: RayN round trip"
        );
        let got_hit = hits.lane(lane);
        let got_blocked = (blocked >> lane) & 1 == 1;
        if (active >> lane) & 1 == 0 {
            assert_eq!(got_hit, None, "{label}, inactive lane {lane} hit something");
            assert!(!got_blocked, "{label}, inactive lane {lane} is blocked");
            continue;
        }
        let want_hit = oracle.closest_hit(&ray);
        let want_blocked = oracle.occluded(&ray);
        for (side, hit, blocked) in [
            ("packet", got_hit, got_blocked),
            ("scalar", scalar.closest_hit(&ray), scalar.occluded(&ray)),
        ] {
            assert_eq!(
                hit_bits(hit),
                hit_bits(want_hit),
                "{label}, lane {lane}, {ray:?}: {side} hit {hit:?} vs the plain loop's \
                 {want_hit:?} (compared as sphere and t bits)",
            );
            assert_eq!(
                blocked, want_blocked,
                "{label}, lane {lane}, {ray:?}: {side} occluded vs the plain loop's"
            );
        }
    }
}

fn scene_with(spheres: Vec<Sphere>, camera_position: Vec3) -> Scene {
    Scene {
        render: RenderSettings::default(),
        camera: Camera {
            position: camera_position,
            ..Camera::default()
        },
        spheres,
        lights: Vec::new(),
    }
}

fn random_t_range(rng: &mut Rng) -> (f32, f32) {
    let t_min = match rng.below(4) {
        0 => 0.0,
        1 => 0.001,
        2 => 1.0,
        _ => rng.range(0.0, 3.0),
    };
    let t_max = match rng.below(3) {
        0 => f32::INFINITY,
        1 => 1.0,
        _ => t_min + rng.range(0.0, 30.0),
    };
    (t_min, t_max)
}

/// One random ray of one of several kinds: anywhere, aimed at a sphere, grazing one, starting
/// inside one, leaving one's surface (with the origin-sphere hint), pointing away from one, or
/// far outside everything and leaving.
fn random_ray(rng: &mut Rng, spheres: &[Sphere]) -> Ray {
    let (t_min, t_max) = random_t_range(rng);
    let index = rng.below(spheres.len());
    let target = spheres[index];
    let anywhere = rng.vec3(-10.0, 10.0);
    // Directions of random length: nothing assumes unit directions.
    let length = rng.range(0.1, 10.0);
    let (origin, direction, origin_sphere) = match rng.below(8) {
        0 => (anywhere, rng.direction() * length, None),
        1 => {
            let aim = target.center + rng.direction() * target.radius * rng.unit();
            (anywhere, aim - anywhere, None)
        }
        2 => {
            // The edge of the silhouette, a hair inside or outside or exactly on it.
            let towards = target.center - anywhere;
            let side = towards.cross(rng.direction()).normalize_or(Vec3::X);
            let scale = 1.0 + rng.pick(&[-1e-3, -1e-6, 0.0, 1e-6, 1e-3]);
            let aim = target.center + side * target.radius * scale;
            (anywhere, aim - anywhere, None)
        }
        3 => {
            let inside = target.center + rng.direction() * target.radius * rng.range(0.0, 0.99);
            (inside, rng.direction() * length, None)
        }
        4 => {
            // On the surface up to rounding, in any direction (inwards: a chord).
            let on = target.center + rng.direction() * target.radius;
            (on, rng.direction() * length, Some(index as u32))
        }
        5 => {
            // A hit point exactly as tracing computes it, leaving towards a random point.
            let probe = Ray::primary(anywhere, target.center - anywhere, 0.0);
            let linear = Bvh::linear(spheres);
            match Geometry::new(spheres, &linear).closest_hit(&probe) {
                Some(hit) => {
                    let point = probe.origin + probe.direction * hit.t;
                    let towards = anywhere + rng.vec3(-5.0, 5.0) - point;
                    (point, towards, Some(hit.sphere))
                }
                None => (anywhere, rng.direction(), None),
            }
        }
        6 => {
            let out = rng.direction();
            let outside = target.center + out * (target.radius + rng.range(0.01, 5.0));
            (outside, (out + rng.vec3(-0.3, 0.3)) * length, None)
        }
        _ => {
            // Past the book floor's far side too: nothing anywhere ahead.
            let out = rng.direction();
            (out * 5.0e4, out * length, None)
        }
    };
    Ray {
        origin,
        direction,
        t_min,
        t_max,
        origin_sphere,
    }
}

/// Active-lane masks: full packets, ragged ends (as at an image's right edge), random
/// subsets, single lanes and the empty packet.
fn random_mask(rng: &mut Rng) -> u32 {
    match rng.below(5) {
        0 | 1 => ALL_LANES,
        2 => (1 << (1 + rng.below(LANES - 1))) - 1,
        3 => rng.next_u64() as u32 & ALL_LANES,
        _ => rng.pick(&[0x00, 0x01, 1 << (LANES - 1), 0x10]),
    }
}

/// The mask of every lane of a packet.
const ALL_LANES: u32 = ((1u64 << LANES) - 1) as u32;

#[test]
fn random_rays_hit_and_are_blocked_exactly_as_in_the_scalar_code() {
    let mut tally = Tally::default();
    for seed in 0..1_000u64 {
        let mut rng = Rng::new(1_000 + seed);
        let count = 1 + rng.below(16);
        let floor = rng.chance(0.3);
        let camera = rng.vec3(-3.0, 3.0);
        let spheres = random_spheres(&mut rng, camera, Mat3::IDENTITY, count, floor);
        let scene = scene_with(spheres, camera);
        let trees = trees(&scene);
        for packet in 0..16 {
            let label = format!("sphere set seed {}, packet {packet}", 1_000 + seed);
            let rays: [Ray; LANES] = std::array::from_fn(|_| random_ray(&mut rng, &scene.spheres));
            let active = random_mask(&mut rng);
            check_packet(&label, &scene, &trees, rays, active, false, &mut tally);

            // A primary-ray packet: every lane from the camera, whose sphere offsets the packet
            // backend takes from its per-frame table instead of computing them.
            let t_min = rng.pick(&[1.0, 0.5, 2.0]);
            let primary: [Ray; LANES] = std::array::from_fn(|_| {
                Ray::primary(camera, rng.direction() * rng.range(0.5, 2.0), t_min)
            });
            let label = format!("{label} (from the camera)");
            let active = random_mask(&mut rng);
            check_packet(&label, &scene, &trees, primary, active, true, &mut tally);
        }
    }
    // The random cases are worth something only if they produce both outcomes plenty.
    assert!(
        tally.hits > tally.lanes / 5,
        "too few hits: {} of {}",
        tally.hits,
        tally.lanes
    );
    assert!(
        tally.hits < tally.lanes * 4 / 5,
        "too few misses: {} of {}",
        tally.hits,
        tally.lanes
    );
    assert!(
        tally.blocked > tally.lanes / 5,
        "too few blocked: {}",
        tally.blocked
    );
    assert!(
        tally.surface > tally.lanes / 10,
        "too few surface rays: {}",
        tally.surface
    );
}

#[test]
fn hand_made_rays_agree_in_every_lane_under_every_mask() {
    let unit = |center: [f32; 3], radius: f32| Sphere {
        center: Vec3::from(center),
        radius,
        color: Vec3::ONE,
        specular: None,
        reflective: 0.0,
    };
    let spheres = vec![
        unit([0.0, 0.0, 5.0], 1.0),
        unit([0.0, 0.0, -5.0], 1.0),
        unit([4.0, 0.0, 0.0], 2.0),
        book_floor(Vec3::ONE, None, 0.5),
    ];
    let scene = scene_with(spheres, Vec3::ZERO);
    let trees = trees(&scene);
    let ray = |origin: [f32; 3], direction: [f32; 3], t_min: f32, origin_sphere: Option<u32>| Ray {
        origin: Vec3::from(origin),
        direction: Vec3::from(direction),
        t_min,
        t_max: f32::INFINITY,
        origin_sphere,
    };
    let eight = [
        // Tangent to sphere 0: discriminant exactly 0.
        ray([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.0, None),
        // A hair outside the tangent: a miss.
        ray([1.000_001, 0.0, 0.0], [0.0, 0.0, 1.0], 0.0, None),
        // From inside sphere 2: only the far root.
        ray([4.5, 0.0, 0.0], [0.0, 1.0, 0.3], 0.001, None),
        // Spheres 0 and 1 both lie behind the origin on its line.
        ray([0.0, 0.0, 7.0], [0.0, 0.0, 1.0], 0.0, None),
        // Straight down onto the floor at t = 1.
        ray([0.0, 0.0, 0.0], [0.0, -1.0, 0.0], 0.001, None),
        // Leaving the floor's top upwards, and into it.
        ray([0.0, -1.0, 0.0], [0.2, 1.0, 0.1], 0.001, Some(3)),
        ray([0.0, -1.0, 0.0], [0.0, -1.0, 0.0], 0.001, Some(3)),
        // Nothing in that direction.
        ray([0.0, 10.0, 0.0], [0.0, 1.0, 0.0], 0.0, None),
    ];
    // A packet of 16 lanes holds the eight rays twice, its high half under other masks.
    let rays: [Ray; LANES] = std::array::from_fn(|lane| eight[lane % 8]);
    let mut tally = Tally::default();
    for low in 0..=u8::MAX {
        let active = (0..LANES / 8).fold(0u32, |mask, half| {
            mask | u32::from(low ^ (0x5a * half as u8)) << (8 * half)
        });
        let label = format!("hand-made packet, mask {active:#b}");
        check_packet(&label, &scene, &trees, rays, active, false, &mut tally);
    }
    assert_eq!(
        tally.lanes,
        LANES as u64 * 128,
        "every lane is active in half of the masks"
    );
}

/// A ray as exactly comparable data (a `PartialEq` on floats would equate 0 and -0).
type RayBits = ([u32; 3], [u32; 3], u32, u32, Option<u32>);

fn ray_bits(ray: &Ray) -> RayBits {
    (
        ray.origin.to_array().map(f32::to_bits),
        ray.direction.to_array().map(f32::to_bits),
        ray.t_min.to_bits(),
        ray.t_max.to_bits(),
        ray.origin_sphere,
    )
}

// ---------------------------------------------------------------------------------------------
// Lane level: pow

/// Bases for `pow`: the cosines that matter (near 1) and a spread over every binade of (0, 1],
/// subnormals included, plus the edges of the algorithm's mantissa reduction and a few values
/// just above 1, which a rounded cosine can reach.
fn pow_bases(rng: &mut Rng) -> Vec<f32> {
    let mut bases = vec![
        1.0,
        0.5,
        0.25,
        0.8,
        1e-30,
        f32::MIN_POSITIVE,
        1e-40,
        f32::from_bits(1),
        FRAC_1_SQRT_2,
        f32::from_bits(FRAC_1_SQRT_2.to_bits() - 1),
        f32::from_bits(FRAC_1_SQRT_2.to_bits() + 1),
        f32::from_bits(1.0f32.to_bits() - 1),
        f32::from_bits(1.0f32.to_bits() + 1),
        f32::from_bits(1.0f32.to_bits() + 4),
    ];
    for _ in 0..4_000 {
        bases.push(1.0 - rng.unit()); // (0, 1]
        bases.push(1.0 - rng.unit() * 1e-3); // bright highlights
        bases.push(f32::from_bits(
            1 + rng.below(1.0f32.to_bits() as usize) as u32,
        )); // any binade
    }
    bases
}

#[test]
fn pow8_equals_pow_bit_for_bit() {
    let mut rng = Rng::new(7);
    let bases = pow_bases(&mut rng);
    let exponents = [0.0, 0.5, 1.0, 10.0, 500.0, 1000.0];
    let check = |x: [f32; LANES], n: [f32; LANES]| {
        let got = pow_n(F32xN::from_array(x), F32xN::from_array(n)).to_array();
        for lane in 0..LANES {
            let want = pow(x[lane], n[lane]);
            assert_eq!(
                got[lane].to_bits(),
                want.to_bits(),
                "pow({:e}, {}): packet {:e} vs scalar {:e}",
                x[lane],
                n[lane],
                got[lane],
                want
            );
        }
    };
    for chunk in bases.chunks_exact(LANES) {
        let x: [f32; LANES] = chunk.try_into().expect("a chunk of 8");
        for &n in &exponents {
            check(x, [n; LANES]);
        }
        // A different exponent in every lane, as when a packet's lanes hit different spheres.
        let mixed: [f32; LANES] = std::array::from_fn(|_| match rng.below(3) {
            0 => rng.pick(&exponents),
            1 => rng.range(0.0, 2000.0),
            _ => rng.range(0.0, 20.0),
        });
        check(x, mixed);
    }
}

// ---------------------------------------------------------------------------------------------
// Image level

fn pixel_bits(color: Vec3) -> [u32; 3] {
    color.to_array().map(f32::to_bits)
}

/// Every channel of every pixel, compared by its bits; a failure names the pixel and both
/// values.
#[track_caller]
fn assert_same_pixels(label: &str, a: (&str, &Framebuffer), b: (&str, &Framebuffer)) {
    let ((a_name, a), (b_name, b)) = (a, b);
    assert_eq!(
        (a.width(), a.height()),
        (b.width(), b.height()),
        "{label}: image sizes"
    );
    let width = a.width() as usize;
    for (index, (&p, &q)) in a.pixels().iter().zip(b.pixels()).enumerate() {
        if pixel_bits(p) != pixel_bits(q) {
            panic!(
                "{label}: pixel ({}, {}) differs: {a_name} {p:?} (bits {:08x?}) vs {b_name} {q:?} \
                 (bits {:08x?})",
                index % width,
                index / width,
                pixel_bits(p),
                pixel_bits(q),
            );
        }
    }
}

/// Renders `scene` with both backends, with and without the BVH, and requires framebuffers
/// and ray counts identical to the scalar plain loop's. Returns the ray counts.
#[track_caller]
fn assert_backends_agree(label: &str, scene: &Scene) -> RayCounts {
    let (oracle, oracle_stats) = render_with(scene, Backend::Scalar, Accel::None);
    for backend in Backend::ALL {
        for accel in [Accel::None, Accel::Bvh] {
            let name = format!("{} with accel {}", backend.name(), accel.name());
            let (image, stats) = render_with(scene, backend, accel);
            assert_same_pixels(label, ("scalar with accel none", &oracle), (&name, &image));
            assert_eq!(
                stats.rays, oracle_stats.rays,
                "{label}: ray counts, {name} vs scalar with accel none"
            );
        }
    }
    oracle_stats.rays
}

#[test]
fn random_scenes_render_identically() {
    let mut total = RayCounts::default();
    for seed in 0..2_000 {
        let scene = random_scene(seed);
        let label = format!(
            "random scene seed {seed} ({}x{}, {} spheres, depth {}, shadows {}, epsilon {})",
            scene.render.width,
            scene.render.height,
            scene.spheres.len(),
            scene.render.recursion_depth,
            scene.render.shadows,
            scene.render.epsilon
        );
        total = total + assert_backends_agree(&label, &scene);
    }
    // Guard against a generator that only ever shows the background.
    assert!(total.shadow > 50_000, "few shadow rays: {total:?}");
    assert!(total.reflection > 50_000, "few reflection rays: {total:?}");
}

/// The book's four spheres, lit by its three lights, with the material features a demo uses.
fn book_scene(specular: bool, reflective: bool) -> Scene {
    let ball =
        |center: [f32; 3], radius: f32, color: [f32; 3], exponent: f32, mirror: f32| Sphere {
            center: Vec3::from(center),
            radius,
            color: Vec3::from(color),
            specular: specular.then_some(exponent),
            reflective: if reflective { mirror } else { 0.0 },
        };
    Scene {
        render: RenderSettings {
            width: 257,
            height: 181,
            background: Vec3::ZERO,
            recursion_depth: 3,
            shadows: true,
            epsilon: 0.001,
            samples: 1,
        },
        camera: Camera::default(),
        spheres: vec![
            ball([0.0, -1.0, 3.0], 1.0, [255.0, 0.0, 0.0], 500.0, 0.2),
            ball([-2.0, 0.0, 4.0], 1.0, [0.0, 255.0, 0.0], 10.0, 0.4),
            ball([2.0, 0.0, 4.0], 1.0, [0.0, 0.0, 255.0], 500.0, 0.3),
            ball(
                [0.0, -5001.0, 0.0],
                5000.0,
                [255.0, 255.0, 0.0],
                1000.0,
                0.5,
            ),
        ],
        lights: vec![
            Light::Ambient { intensity: 0.2 },
            Light::Point {
                intensity: 0.6,
                position: Vec3::new(2.0, 1.0, 0.0),
            },
            Light::Directional {
                intensity: 0.2,
                direction: Vec3::new(1.0, 4.0, 4.0),
            },
        ],
    }
}

/// The book's demos (scenes/book), built in code at 257x181.
// Demo 06's rotation is written 0.7071 in the scene file, not 1/sqrt(2); it is kept as is.
#[allow(clippy::approx_constant)]
fn book_demos() -> Vec<(&'static str, Scene)> {
    let white = Vec3::splat(255.0);
    let chapter_3 = |specular: bool, shadows: bool, epsilon: f32| {
        let mut scene = book_scene(specular, false);
        scene.render.background = white;
        scene.render.recursion_depth = 0;
        scene.render.shadows = shadows;
        scene.render.epsilon = epsilon;
        scene
    };
    let mut flat = chapter_3(false, false, 0.001);
    flat.lights = vec![Light::Ambient { intensity: 1.0 }];
    let reflections = book_scene(true, true);
    let mut camera = reflections.clone();
    camera.camera.position = Vec3::new(3.0, 0.0, 1.0);
    camera.camera.rotation = Mat3::from_cols_array_2d(&[
        [0.7071, 0.0, -0.7071],
        [0.0, 1.0, 0.0],
        [0.7071, 0.0, 0.7071],
    ])
    .transpose(); // the file's rows
    let mut listing = reflections.clone();
    // The chapter's own listing has green and blue on the other sides.
    listing.spheres[1].center = Vec3::new(2.0, 0.0, 4.0);
    listing.spheres[2].center = Vec3::new(-2.0, 0.0, 4.0);
    vec![
        ("01 flat colours", flat),
        ("02 diffuse", chapter_3(false, false, 0.001)),
        ("03 specular", chapter_3(true, false, 0.001)),
        ("04 shadows", chapter_3(true, true, 0.001)),
        ("04-eps0 shadow acne", chapter_3(true, true, 0.0)),
        ("05 reflections", reflections),
        ("06 camera", camera),
        ("chapter 4 listing", listing),
    ]
}

#[test]
fn the_book_scenes_render_identically() {
    for (name, scene) in book_demos() {
        let counts = assert_backends_agree(&format!("book demo {name}"), &scene);
        assert_eq!(
            counts.primary,
            257 * 181,
            "{name}: one primary ray per pixel"
        );
    }
}

#[test]
fn edge_case_scenes_render_identically() {
    let book = book_scene(true, true);
    let small = |mut scene: Scene| {
        scene.render.width = 37;
        scene.render.height = 23;
        scene
    };
    let mut no_spheres = small(book.clone());
    no_spheres.spheres.clear();
    no_spheres.render.background = Vec3::new(1.0, 2.0, 3.0);
    let mut no_lights = small(book.clone());
    no_lights.lights.clear();
    // Inside the floor: every primary ray meets the floor from within, and every secondary ray
    // starts on a surface that curves around it.
    let mut inside_the_floor = small(book.clone());
    inside_the_floor.camera.position = Vec3::new(0.0, -10.0, 0.0);
    // Inside a perfect mirror at the deepest allowed recursion, with the red and blue balls:
    // everything a ray can meet is reflective, so every pixel bounces MAX_RECURSION_DEPTH
    // times. The mirror is listed before a copy of itself in another material, so every hit on
    // it is also a tie that the mirror must win.
    let mut hall_of_mirrors = small(book.clone());
    let mirror = Sphere {
        center: Vec3::new(0.0, 0.0, 2.0),
        radius: 6.0,
        color: Vec3::new(200.0, 200.0, 255.0),
        specular: Some(50.0),
        reflective: 1.0,
    };
    let matte_twin = Sphere {
        color: Vec3::new(10.0, 200.0, 10.0),
        specular: None,
        reflective: 0.3,
        ..mirror
    };
    hall_of_mirrors.spheres = vec![book.spheres[0], mirror, matte_twin, book.spheres[2]];
    hall_of_mirrors.render.recursion_depth = raypack::scene::MAX_RECURSION_DEPTH;
    let cases = [
        ("no spheres", no_spheres),
        ("no lights", no_lights),
        ("camera inside the floor", inside_the_floor),
        ("hall of mirrors", hall_of_mirrors),
    ];
    for (name, scene) in cases {
        let counts = assert_backends_agree(name, &scene);
        if name == "hall of mirrors" {
            let bounces = u64::from(raypack::scene::MAX_RECURSION_DEPTH) * 37 * 23;
            assert_eq!(counts.reflection, bounces, "{name}: reflection rays");
        }
    }
}

/// `scene` rendered by `backend` through `accel` on the current pool.
fn render_with(scene: &Scene, backend: Backend, accel: Accel) -> (Framebuffer, RenderStats) {
    let rendered = render(scene, &RenderOptions::new(backend, accel)).unwrap();
    (rendered.framebuffer, rendered.stats)
}

/// `scene` rendered by `backend` on a pool of `threads` threads.
fn render_on(threads: usize, scene: &Scene, backend: Backend) -> (Framebuffer, RenderStats) {
    with_threads(threads, || render_with(scene, backend, Accel::Bvh)).expect("a thread pool")
}

#[test]
fn thread_count_does_not_change_the_image() {
    let mut scenes: Vec<(String, Scene)> = (0..8)
        .map(|seed| {
            let mut scene = random_scene(5_000 + seed);
            // Enough rows that two threads really split the work.
            scene.render.width = 61;
            scene.render.height = 47;
            (format!("random scene seed {}", 5_000 + seed), scene)
        })
        .collect();
    scenes.push(("book demo 05".to_string(), book_scene(true, true)));
    for (label, scene) in &scenes {
        for backend in Backend::ALL {
            let label = format!("{label}, {}", backend.name());
            let (one, one_stats) = render_on(1, scene, backend);
            let (two, two_stats) = render_on(2, scene, backend);
            assert_same_pixels(&label, ("1 thread", &one), ("2 threads", &two));
            assert_eq!(
                one.to_rgb8().as_raw(),
                two.to_rgb8().as_raw(),
                "{label}: 8-bit images"
            );
            assert_eq!(one_stats.rays, two_stats.rays, "{label}: ray counts");
        }
    }
}
