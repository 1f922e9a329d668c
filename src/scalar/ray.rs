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

/// Directions of primary rays as a structure of arrays: the driver fills it, a packet loads
/// 8 directions from it as three vector loads, the scalar backend reads one at a time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Directions {
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
}

impl Directions {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
    }

    /// Appends `direction(item)` for each item of `items`, in a loop the compiler can
    /// vectorise when `direction` is plain arithmetic.
    #[inline]
    pub fn extend_from<T>(
        &mut self,
        items: impl ExactSizeIterator<Item = T>,
        direction: impl Fn(T) -> Vec3,
    ) {
        let start = self.len();
        for axis in [&mut self.x, &mut self.y, &mut self.z] {
            axis.resize(start + items.len(), 0.0);
        }
        let axes = self.x[start..]
            .iter_mut()
            .zip(&mut self.y[start..])
            .zip(&mut self.z[start..]);
        for (((x, y), z), item) in axes.zip(items) {
            let value = direction(item);
            (*x, *y, *z) = (value.x, value.y, value.z);
        }
    }

    #[inline]
    pub fn get(&self, index: usize) -> Vec3 {
        Vec3::new(self.x[index], self.y[index], self.z[index])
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
