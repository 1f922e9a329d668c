//! Seeded random scenes, for benchmarks that sweep the sphere count.
//!
//! A scene is a pure function of its seed and sizes, so a benchmark figure can be reproduced on
//! another machine from the command that made it. The layout follows the book's demos: its yellow
//! floor sphere, spheres resting on or floating above it in front of the camera, and its three
//! lights (ambient, point, directional), with some of the spheres mirrors.

use glam::Vec3;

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
    // The book's floor and lights, from the built-in scene itself.
    let book = book::reflections();
    let mut rng = SplitMix64::new(seed);
    let aspect = width as f32 / height.max(1) as f32;
    let count = spheres.saturating_sub(1);
    let size = (1.5 / (count.max(1) as f32).sqrt()).clamp(0.08, 1.0);
    let random_sphere = |rng: &mut SplitMix64| {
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
        Sphere {
            center: Vec3::new(rng.range(-half_width, half_width), -1.0 + radius + lift, z),
            radius,
            color: Vec3::new(
                rng.range(0.0, 255.0).round(),
                rng.range(0.0, 255.0).round(),
                rng.range(0.0, 255.0).round(),
            ),
            specular: [None, Some(10.0), Some(500.0), Some(1000.0)][(rng.next_u64() % 4) as usize],
            reflective: if mirror { rng.range(0.2, 0.6) } else { 0.0 },
        }
    };
    let floor = *book
        .spheres
        .last()
        .expect("the book's scene ends with its floor");
    let spheres = std::iter::once(floor)
        .take(spheres.min(1))
        .chain(std::iter::repeat_with(|| random_sphere(&mut rng)).take(count))
        .collect();
    Scene {
        render: RenderSettings {
            width,
            height,
            recursion_depth: depth,
            ..RenderSettings::default()
        },
        camera: Camera::default(),
        spheres,
        lights: book.lights,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_gives_the_same_scene() {
        assert_eq!(
            random_scene(7, 64, 32, 16, 2),
            random_scene(7, 64, 32, 16, 2)
        );
        assert_ne!(
            random_scene(7, 64, 32, 16, 2),
            random_scene(8, 64, 32, 16, 2)
        );
    }

    #[test]
    fn the_count_includes_the_floor() {
        assert!(random_scene(1, 0, 8, 8, 0).spheres.is_empty());
        // The book's floor (its demo 05), written out.
        let floor = Sphere {
            center: Vec3::new(0.0, -5001.0, 0.0),
            radius: 5000.0,
            color: Vec3::new(255.0, 255.0, 0.0),
            specular: Some(1000.0),
            reflective: 0.5,
        };
        assert_eq!(random_scene(1, 1, 8, 8, 0).spheres, vec![floor]);
        let scene = random_scene(1, 100, 8, 8, 3);
        assert_eq!(scene.spheres.len(), 100);
        assert_eq!(scene.render.recursion_depth, 3);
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
    fn next_f32_stays_below_one() {
        let mut rng = SplitMix64::new(0);
        assert!((0..10_000)
            .map(|_| rng.next_f32())
            .all(|x| (0.0..1.0).contains(&x)));
    }
}
