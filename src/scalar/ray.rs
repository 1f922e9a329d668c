//! Rays and hits, one at a time.

use glam::Vec3;

/// A ray `origin + t * direction` that counts intersections with `t_min < t < t_max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub direction: Vec3,
    pub t_min: f32,
    pub t_max: f32,
    /// The sphere whose surface the origin lies on (shadow and reflection rays). Its offset
    /// `|O - C|^2 - r^2` is then exactly 0, which the intersection uses instead of the
    /// rounding noise it would compute.
    pub origin_sphere: Option<u32>,
}

impl Ray {
    /// A primary ray from the camera: it starts at the projection plane (`t_min = d`).
    pub fn primary(origin: Vec3, direction: Vec3, t_min: f32) -> Ray {
        Ray {
            origin,
            direction,
            t_min,
            t_max: f32::INFINITY,
            origin_sphere: None,
        }
    }
}

/// The closest intersection of a ray: which sphere, and where along the ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub sphere: u32,
    pub t: f32,
}

/// Rays traced, by kind. Both backends count the same rays: one primary ray per pixel, one
/// shadow ray per hit and non-ambient light when shadows are on, one reflection ray per bounce.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RayCounts {
    pub primary: u64,
    pub shadow: u64,
    pub reflection: u64,
}

impl RayCounts {
    pub fn total(&self) -> u64 {
        self.primary + self.shadow + self.reflection
    }
}

impl std::ops::Add for RayCounts {
    type Output = RayCounts;
    fn add(self, other: RayCounts) -> RayCounts {
        RayCounts {
            primary: self.primary + other.primary,
            shadow: self.shadow + other.shadow,
            reflection: self.reflection + other.reflection,
        }
    }
}
