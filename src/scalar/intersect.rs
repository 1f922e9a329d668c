//! IntersectRaySphere, in f32, numerically stable. ClosestIntersection and the shadow test,
//! which call it for the spheres a ray may meet, are [`super::geometry`].
//!
//! The book solves `a t^2 + 2 b' t + c = 0` with the school formula in f64. In f32 that fails on
//! the book's floor (radius 5000): `|OC|^2 - r^2` cancels at the 2.5e7 scale, so rays leaving the
//! floor re-hit it. The same roots are computed here without that cancellation:
//!
//! * `c = |O - C|^2 - r^2` in f64, the one quantity that needs it ([`offset_c`]);
//! * a ray that starts on a sphere uses `c = 0` for it, its exact value, so its roots are
//!   exactly 0 and `-2 b' / a` (a sphere still shadows its own dark side);
//! * the discriminant as `a (r^2 - |OC - (b'/a) D|^2)` (Ray Tracing Gems, ch. 7), and the roots
//!   as `q / a` and `c / q` with `q = -(b' + sign(b') sqrt(disc))`, so neither root subtracts
//!   two nearly equal numbers.
//!

use glam::Vec3;

use super::ray::Ray;
use crate::scene::Sphere;

/// `|O - C|^2 - r^2`, computed in f64 from the f32 inputs: the difference and squares are exact
/// there, so only the final sum rounds.
#[inline]
pub fn offset_c(origin: Vec3, sphere: &Sphere) -> f32 {
    offset_c_of(origin, sphere.center, sphere.radius)
}

/// [`offset_c`] of the sphere of `center` and `radius`.
#[inline]
pub fn offset_c_of(origin: Vec3, center: Vec3, radius: f32) -> f32 {
    let oc = origin.as_dvec3() - center.as_dvec3();
    let radius = f64::from(radius);
    (oc.dot(oc) - radius * radius) as f32
}

/// `D.D` and its reciprocal: per ray, shared by every sphere the ray is tested against. Dividing
/// by `a` is multiplying by `1 / a` here, in both backends: one division per ray instead of
/// several per sphere, which is what SIMD division throughput asks for.
#[inline]
pub fn direction_scale(direction: Vec3) -> (f32, f32) {
    let a = direction.dot(direction);
    (a, 1.0 / a)
}

/// The two roots of the ray-sphere equation, or `None` when the ray misses.
/// `(a, inv_a)` is [`direction_scale`] of the ray's direction.
#[inline]
pub fn intersect_ray_sphere(
    ray: &Ray,
    (a, inv_a): (f32, f32),
    sphere: &Sphere,
    index: u32,
) -> Option<(f32, f32)> {
    let oc = ray.origin - sphere.center;
    let b = oc.dot(ray.direction);
    if ray.origin_sphere == Some(index) {
        return Some((0.0, -2.0 * b * inv_a));
    }
    let closest_approach = oc - (b * inv_a) * ray.direction;
    let discriminant = a * (sphere.radius * sphere.radius - closest_approach.dot(closest_approach));
    if discriminant < 0.0 {
        return None;
    }
    let q = -(b + discriminant.sqrt().copysign(b));
    Some((offset_c(ray.origin, sphere) / q, q * inv_a))
}
