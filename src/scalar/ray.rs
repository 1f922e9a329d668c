//! Rays and hits, one at a time, and the observer that is told of every ray traced.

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

/// The kinds of ray a render traces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RayKind {
    Primary,
    Shadow,
    Reflection,
}

impl RayKind {
    pub const ALL: [RayKind; 3] = [RayKind::Primary, RayKind::Shadow, RayKind::Reflection];

    pub fn name(self) -> &'static str {
        match self {
            RayKind::Primary => "primary",
            RayKind::Shadow => "shadow",
            RayKind::Reflection => "reflection",
        }
    }
}

/// Told of every ray the scalar tracer traces, as it traces it. [`RayCounts`] counts them; the
/// benchmark's recorder keeps them.
pub trait Observer {
    fn traced(&mut self, kind: RayKind, ray: &Ray);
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

    /// Adds `rays` rays of `kind`.
    #[inline]
    pub fn tally(&mut self, kind: RayKind, rays: u64) {
        match kind {
            RayKind::Primary => self.primary += rays,
            RayKind::Shadow => self.shadow += rays,
            RayKind::Reflection => self.reflection += rays,
        }
    }
}

impl Observer for RayCounts {
    #[inline]
    fn traced(&mut self, kind: RayKind, _ray: &Ray) {
        self.tally(kind, 1);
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
