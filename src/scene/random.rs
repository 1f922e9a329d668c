//! Seeded random scenes, for benchmarks that sweep the sphere count.
//!
//! A scene is a pure function of its seed and sizes, so a benchmark figure can be reproduced on
//! another machine from the command that made it. Both layouts follow the book's demos: its
//! yellow floor sphere, spheres resting on (or floating above) it in front of the camera, and its
//! three lights (ambient, point, directional), with some of the spheres mirrors.
//!
//! * [`random_scene`] fills the book's default view (camera at the origin, looking along +z)
//!   with spheres whose size shrinks as their number grows: what grows along a sweep is the cost
//!   of testing every sphere.
//! * [`field_scene`] spreads spheres of a fixed size over a square that grows with their number,
//!   seen from above: a carpet of constant density, the layout for scenes of 10^5 to 10^7
//!   spheres, where an acceleration structure is what is being measured.

use glam::{Mat3, Vec3};

use super::{book, Camera, RenderSettings, Scene, Sphere};

/// A small, fast, well-mixed generator (Steele, Lea and Flood's SplitMix64). Good enough to
/// scatter spheres; not for anything that needs unpredictability.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`: the top 24 bits, exactly representable in an f32.
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[low, high)`.
    pub fn range(&mut self, low: f32, high: f32) -> f32 {
        low + (high - low) * self.next_f32()
    }
}

/// A scene of `spheres` spheres in all, the floor included (1 = the floor alone, 0 = empty),
/// rendered at `width` x `height` with `depth` reflection bounces, from the book's default
/// camera (at the origin, looking along +z).
///
/// The spheres fill the camera's view between z = 3 and z = 14. Their radius shrinks as their
/// number grows, so that a thousand spheres still cover the picture without all overlapping:
/// how much of the image each ray kind covers stays comparable along a sweep, and what grows is
/// the cost of testing every sphere.
pub fn random_scene(seed: u64, spheres: usize, width: u32, height: u32, depth: u32) -> Scene {
    let mut rng = SplitMix64::new(seed);
    let aspect = width as f32 / height.max(1) as f32;
    let size = (1.5 / (spheres.saturating_sub(1).max(1) as f32).sqrt()).clamp(0.08, 1.0);
    let random_sphere = move || {
        let z = rng.range(3.0, 14.0);
        // The viewport is `aspect` wide and 1 high at distance 1; stay a little inside it.
        let half_width = 0.45 * aspect * z;
        let radius = size * rng.range(0.5, 1.0);
        let lift = if rng.next_f32() < 0.3 {
            rng.range(0.0, 0.4 * z)
        } else {
            0.0
        };
        let mirror = rng.next_f32() < 0.3;
        let center = Vec3::new(rng.range(-half_width, half_width), -1.0 + radius + lift, z);
        painted(&mut rng, center, radius, mirror)
    };
    on_the_book_floor(
        spheres,
        Camera::default(),
        width,
        height,
        depth,
        random_sphere,
    )
}

/// The layouts of seeded scenes, by the names `raypack generate` takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// [`random_scene`], what the benchmark sweeps over sphere counts use.
    Random,
    /// [`field_scene`].
    Field,
}

impl Layout {
    pub fn name(self) -> &'static str {
        match self {
            Layout::Random => "random",
            Layout::Field => "field",
        }
    }

    /// The scene of this layout for a seed, a sphere count (the floor included) and a size.
    pub fn scene(self, seed: u64, spheres: usize, width: u32, height: u32, depth: u32) -> Scene {
        let layout = match self {
            Layout::Random => random_scene,
            Layout::Field => field_scene,
        };
        layout(seed, spheres, width, height, depth)
    }
}

/// Sphere centres per square unit of a field: the square's side is `2 sqrt(n)` for `n` spheres.
const FIELD_DENSITY: f32 = 0.25;
/// How far the field's camera looks down, in degrees (the viewport spans about 53 degrees
/// vertically, so the top rows still see the horizon of a large field).
const FIELD_TILT_DEGREES: f32 = 25.0;

/// A field of `spheres` spheres in all, the floor included (1 = the floor alone, 0 = empty):
/// spheres of radius 0.2 to 0.5 resting on the book's floor (centre `y = -1 + r`), scattered
/// uniformly over a square in front of the camera whose side grows as `2 sqrt(n)`, so the
/// density stays the same whatever the count. The camera stands above the near edge, raised
/// with the field's size and turned 25 degrees down, so most pixels see spheres; at 10^6 spheres
/// the picture is a dense carpet reaching the horizon.
///
/// The camera is `rotation` only (no `look_at`), so the scene is the same whether it is used in
/// memory or written out.
pub fn field_scene(seed: u64, spheres: usize, width: u32, height: u32, depth: u32) -> Scene {
    let mut rng = SplitMix64::new(seed);
    let side = field_side(spheres);
    let field_sphere = move || {
        let x = rng.range(-0.5 * side, 0.5 * side);
        let z = rng.range(1.0, 1.0 + side);
        let radius = rng.range(0.2, 0.5);
        let mirror = rng.next_f32() < 0.2;
        painted(&mut rng, Vec3::new(x, -1.0 + radius, z), radius, mirror)
    };
    let camera = Camera {
        position: Vec3::new(0.0, 2.0 + 0.02 * side, 0.0),
        rotation: Mat3::from_rotation_x(FIELD_TILT_DEGREES.to_radians()),
        ..Camera::default()
    };
    on_the_book_floor(spheres, camera, width, height, depth, field_sphere)
}

/// The side of the square a field of `spheres` spheres covers (x in `[-side/2, side/2)`, z in
/// `[1, 1 + side)`).
pub fn field_side(spheres: usize) -> f32 {
    (spheres.saturating_sub(1).max(1) as f32 / FIELD_DENSITY).sqrt()
}

/// A sphere at `center` with a random colour and Phong exponent, and, for a `mirror`, a random
/// reflectivity.
fn painted(rng: &mut SplitMix64, center: Vec3, radius: f32, mirror: bool) -> Sphere {
    Sphere {
        center,
        radius,
        color: Vec3::new(
            rng.range(0.0, 255.0).round(),
            rng.range(0.0, 255.0).round(),
            rng.range(0.0, 255.0).round(),
        ),
        specular: [None, Some(10.0), Some(500.0), Some(1000.0)][(rng.next_u64() % 4) as usize],
        reflective: if mirror { rng.range(0.2, 0.6) } else { 0.0 },
    }
}

/// The book's floor followed by `spheres - 1` spheres from `next_sphere`, under the book's
/// lights (both from the built-in scene itself), seen from `camera`.
fn on_the_book_floor(
    spheres: usize,
    camera: Camera,
    width: u32,
    height: u32,
    depth: u32,
    next_sphere: impl FnMut() -> Sphere,
) -> Scene {
    let book = book::reflections();
    let floor = *book
        .spheres
        .last()
        .expect("the book's scene ends with its floor");
    let spheres = std::iter::once(floor)
        .take(spheres.min(1))
        .chain(std::iter::repeat_with(next_sphere).take(spheres.saturating_sub(1)))
        .collect();
    Scene {
        render: RenderSettings {
            width,
            height,
            recursion_depth: depth,
            ..RenderSettings::default()
        },
        camera,
        spheres,
        lights: book.lights,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Viewport;

    /// The book's floor (its demo 05), written out.
    fn book_floor() -> Sphere {
        Sphere {
            center: Vec3::new(0.0, -5001.0, 0.0),
            radius: 5000.0,
            color: Vec3::new(255.0, 255.0, 0.0),
            specular: Some(1000.0),
            reflective: 0.5,
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_scene() {
        for layout in [random_scene, field_scene] {
            assert_eq!(layout(7, 64, 32, 16, 2), layout(7, 64, 32, 16, 2));
            assert_ne!(layout(7, 64, 32, 16, 2), layout(8, 64, 32, 16, 2));
        }
    }

    #[test]
    fn the_count_includes_the_floor() {
        for layout in [random_scene, field_scene] {
            assert!(layout(1, 0, 8, 8, 0).spheres.is_empty());
            assert_eq!(layout(1, 1, 8, 8, 0).spheres, vec![book_floor()]);
            let scene = layout(1, 100, 8, 8, 3);
            assert_eq!(scene.spheres.len(), 100);
            assert_eq!(scene.render.recursion_depth, 3);
        }
    }

    #[test]
    fn spheres_are_in_front_of_the_camera_and_above_the_floor() {
        for sphere in &random_scene(3, 500, 160, 90, 1).spheres[1..] {
            assert!(sphere.center.z - sphere.radius > 1.0, "{sphere:?}");
            assert!(sphere.center.y - sphere.radius >= -1.0 - 1e-6, "{sphere:?}");
            assert!(sphere.radius > 0.0 && (0.0..1.0).contains(&sphere.reflective));
        }
    }

    #[test]
    fn field_spheres_rest_on_the_floor_inside_the_square() {
        let spheres = 10_001;
        let scene = field_scene(5, spheres, 160, 90, 1);
        let side = field_side(spheres);
        assert_eq!(side, 200.0);
        let mut mirrors = 0;
        for sphere in &scene.spheres[1..] {
            assert!((0.2..0.5).contains(&sphere.radius), "{sphere:?}");
            // Resting on the floor: the lowest point at y = -1, to the rounding of one addition.
            assert!(
                (sphere.center.y - sphere.radius + 1.0).abs() <= 1e-6,
                "{sphere:?}"
            );
            assert!(sphere.center.x.abs() <= 0.5 * side, "{sphere:?}");
            assert!((1.0..=1.0 + side).contains(&sphere.center.z), "{sphere:?}");
            mirrors += usize::from(sphere.reflective > 0.0);
        }
        // About a fifth are mirrors.
        assert!((1_500..2_500).contains(&mirrors), "{mirrors} mirrors");
        // Uniform: each quarter of the square holds about a quarter of the spheres.
        let near_left = scene.spheres[1..]
            .iter()
            .filter(|s| s.center.x < 0.0 && s.center.z < 1.0 + 0.5 * side)
            .count();
        assert!(
            (2_300..2_700).contains(&near_left),
            "{near_left} in one quarter"
        );
    }

    /// Where the ray through a pixel meets the plane `y = -1` the spheres stand on, if it does.
    fn floor_point(scene: &Scene, column: u32, row: u32) -> Option<Vec3> {
        let view = Viewport::new(&scene.camera, scene.render.width, scene.render.height);
        let direction = view.direction(column, row);
        let origin = scene.camera.position;
        let t = (-1.0 - origin.y) / direction.y;
        (t > 0.0).then(|| origin + t * direction)
    }

    #[test]
    fn the_field_camera_looks_down_onto_the_field() {
        for spheres in [100, 10_000, 1_000_000] {
            let scene = field_scene(1, spheres, 192, 108, 0);
            let side = field_side(spheres);
            let inside = |p: Vec3| p.x.abs() <= 0.5 * side && (1.0..=1.0 + side).contains(&p.z);
            // The bottom corners and the centre of the image look at the field, the top row's
            // centre at the horizon.
            for (column, row) in [(0, 107), (191, 107), (96, 54)] {
                let point = floor_point(&scene, column, row).expect("looks down");
                assert!(
                    inside(point),
                    "{spheres}: pixel ({column}, {row}) sees {point}"
                );
            }
            assert!(
                floor_point(&scene, 96, 0).is_none_or(|p| p.z > 1.0 + side),
                "{spheres}: the top row sees the horizon beyond the field"
            );
        }
    }
}
