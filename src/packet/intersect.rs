//! IntersectRaySphere for 8 rays at once: the scalar formulas, lane by lane, with masks and
//! `select` where the scalar code branches. ClosestIntersection and the shadow test are
//! [`super::geometry`].

use super::lanes::{copysign, F32x8, Mask8, U32x8, Vec3x8};
use super::ray::Ray8;
use super::soa::{offset_c8, SphereConstants};

/// `D.D` and its reciprocal, lane by lane (the scalar `direction_scale`).
#[inline(always)]
pub fn direction_scale8(direction: Vec3x8) -> (F32x8, F32x8) {
    let a = direction.dot(direction);
    (a, F32x8::ONE / a)
}

/// The two roots of each lane's ray-sphere equation and the lanes of `lanes` where they exist,
/// or `None` when none of those comes near the sphere. `(a, inv_a)` is [`direction_scale8`].
#[inline(always)]
pub fn intersect_ray_sphere8(
    ray: &Ray8,
    (a, inv_a): (F32x8, F32x8),
    sphere: &SphereConstants,
    lanes: Mask8,
) -> Option<(Mask8, F32x8, F32x8)> {
    let oc = ray.origin - Vec3x8::splat(sphere.center);
    let b = oc.dot(ray.direction);
    let on_sphere: Mask8 = ray.origin_sphere.simd_eq(U32x8::splat(sphere.id)).into();
    let closest_approach = oc - ray.direction * (b * inv_a);
    let discriminant =
        a * (F32x8::splat(sphere.radius_squared) - closest_approach.dot(closest_approach));
    let hit = (!Mask8::from(discriminant.simd_lt(F32x8::ZERO)) | on_sphere) & lanes;
    if !hit.any() {
        return None;
    }
    let q = -(b + copysign(discriminant.sqrt(), b));
    // A lane on the sphere has c = 0 exactly; the others need it from f64, unless no such
    // lane is left (a reflection or shadow packet leaving this very sphere).
    let off_sphere = hit & !on_sphere;
    let c = if !off_sphere.any() {
        F32x8::ZERO
    } else if ray.from_camera {
        F32x8::splat(sphere.camera_offset)
    } else {
        offset_c8(ray.origin, sphere.center, sphere.radius)
    };
    // On the sphere the roots are 0 and -2b'/a. Selecting the numerators first gives the
    // scalar quotients with one division instead of two. (0 / q is 0 or NaN, and either is
    // rejected like the scalar 0: a ray with an origin sphere has t_min > 0.)
    let t1 = on_sphere.select(F32x8::ZERO, c) / q;
    let t2 = on_sphere.select(F32x8::splat(-2.0) * b, q) * inv_a;
    Some((hit, t1, t2))
}
