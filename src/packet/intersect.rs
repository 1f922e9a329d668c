//! IntersectRaySphere for a packet of rays at once: the scalar formulas, lane by lane, with masks
//! and `select` where the scalar code branches. ClosestIntersection and the shadow test are
//! [`super::geometry`].

use super::lanes::{copysign, F32xN, MaskN, U32xN, Vec3xN};
use super::ray::RayN;
use super::soa::{offset_c_n, SphereConstants};

/// `D.D` and its reciprocal, lane by lane (the scalar `direction_scale`).
#[inline(always)]
pub fn direction_scale_n(direction: Vec3xN) -> (F32xN, F32xN) {
    let a = direction.dot(direction);
    (a, F32xN::ONE / a)
}

/// The two roots of each lane's ray-sphere equation and the lanes of `lanes` where they exist,
/// or `None` when none of those comes near the sphere. `(a, inv_a)` is [`direction_scale_n`].
#[inline(always)]
pub fn intersect_ray_sphere_n(
    ray: &RayN,
    (a, inv_a): (F32xN, F32xN),
    sphere: &SphereConstants,
    lanes: MaskN,
) -> Option<(MaskN, F32xN, F32xN)> {
    let oc = ray.origin - Vec3xN::splat(sphere.center);
    let b = oc.dot(ray.direction);
    let on_sphere: MaskN = ray.origin_sphere.simd_eq(U32xN::splat(sphere.id)).into();
    let closest_approach = oc - ray.direction * (b * inv_a);
    let discriminant =
        a * (F32xN::splat(sphere.radius_squared) - closest_approach.dot(closest_approach));
    let hit = (!MaskN::from(discriminant.simd_lt(F32xN::ZERO)) | on_sphere) & lanes;
    if !hit.any() {
        return None;
    }
    let q = -(b + copysign(discriminant.sqrt(), b));
    // A lane on the sphere has c = 0 exactly; the others need it from f64, unless no such
    // lane is left (a reflection or shadow packet leaving this very sphere).
    let off_sphere = hit & !on_sphere;
    let c = if !off_sphere.any() {
        F32xN::ZERO
    } else if ray.from_camera {
        F32xN::splat(sphere.camera_offset)
    } else {
        offset_c_n(ray.origin, sphere.center, sphere.radius)
    };
    // On the sphere the roots are 0 and -2b'/a. Selecting the numerators first gives the
    // scalar quotients with one division instead of two. (0 / q is 0 or NaN, and either is
    // rejected like the scalar 0: a ray with an origin sphere has t_min > 0.)
    let t1 = on_sphere.select(F32xN::ZERO, c) / q;
    let t2 = on_sphere.select(F32xN::splat(-2.0) * b, q) * inv_a;
    Some((hit, t1, t2))
}
