//! IntersectRaySphere and ClosestIntersection for 8 rays at once: the scalar formulas, lane by
//! lane, with masks and `select` where the scalar code branches.

use super::lanes::{copysign, none, F32x8, Mask8, Vec3x8};
use super::ray::{Hit8, Ray8};
use super::soa::{offset_c8, SphereConstants, Spheres8};

/// `D.D` and its reciprocal, lane by lane (the scalar `direction_scale`).
#[inline(always)]
pub fn direction_scale8(direction: Vec3x8) -> (F32x8, F32x8) {
    let a = direction.dot(direction);
    (a, F32x8::ONE / a)
}

/// The two roots of each lane's ray-sphere equation and the lanes where they exist, or `None`
/// when no active lane comes near the sphere. `(a, inv_a)` is [`direction_scale8`].
#[inline(always)]
pub fn intersect_ray_sphere8(
    ray: &Ray8,
    (a, inv_a): (F32x8, F32x8),
    sphere: &SphereConstants,
    index: usize,
) -> Option<(Mask8, F32x8, F32x8)> {
    let oc = ray.origin - Vec3x8::splat(sphere.center);
    let b = oc.dot(ray.direction);
    let on_sphere = ray.origin_sphere.simd_eq(F32x8::splat(index as f32));
    let closest_approach = oc - ray.direction * (b * inv_a);
    let discriminant =
        a * (F32x8::splat(sphere.radius_squared) - closest_approach.dot(closest_approach));
    let hit = (!discriminant.simd_lt(F32x8::ZERO) | on_sphere) & ray.active;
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
        offset_c8(ray.origin, sphere.center_f64, sphere.radius_squared_f64)
    };
    // On the sphere the roots are 0 and -2b'/a. Selecting the numerators first gives the
    // scalar quotients with one division instead of two. (0 / q is 0 or NaN, and either is
    // rejected like the scalar 0: a ray with an origin sphere has t_min > 0.)
    let t1 = on_sphere.select(F32x8::ZERO, c) / q;
    let t2 = on_sphere.select(F32x8::splat(-2.0) * b, q) * inv_a;
    Some((hit, t1, t2))
}

/// The nearest sphere each active lane hits within `(t_min, t_max)`.
pub fn closest_intersection8(ray: &Ray8, spheres: &Spheres8) -> Hit8 {
    let a = direction_scale8(ray.direction);
    let mut closest_sphere = F32x8::splat(-1.0);
    let mut closest_t = ray.t_max;
    for (index, sphere) in spheres.constants.iter().enumerate() {
        let Some((hit, t1, t2)) = intersect_ray_sphere8(ray, a, sphere, index) else {
            continue;
        };
        let index_lanes = F32x8::splat(index as f32);
        for t in [t1, t2] {
            let closer = hit & ray.t_min.simd_lt(t) & t.simd_lt(closest_t);
            closest_t = closer.select(t, closest_t);
            closest_sphere = closer.select(index_lanes, closest_sphere);
        }
    }
    Hit8 {
        sphere: closest_sphere,
        t: closest_t,
    }
}

/// The active lanes whose ray is blocked within `(t_min, t_max)`: the shadow test. Stops as
/// soon as every active lane is blocked. Sphere `*first` is tried first, and `*first` is left
/// at the last sphere that blocked a lane: neighbouring packets tend to share their blocker, so
/// trying it first lets a fully shadowed packet stop after one test.
pub fn occluded8(ray: &Ray8, spheres: &Spheres8, first: &mut usize) -> Mask8 {
    let a = direction_scale8(ray.direction);
    let mut blocked = none();
    let hint = (*first < spheres.len()).then_some(*first);
    let order = hint
        .into_iter()
        .chain((0..spheres.len()).filter(|&i| Some(i) != hint));
    for index in order {
        let sphere = &spheres.constants[index];
        let Some((hit, t1, t2)) = intersect_ray_sphere8(ray, a, sphere, index) else {
            continue;
        };
        let mut blocks = none();
        for t in [t1, t2] {
            blocks |= hit & ray.t_min.simd_lt(t) & t.simd_lt(ray.t_max);
        }
        if blocks.any() {
            blocked |= blocks;
            *first = index;
        }
        if !(ray.active & !blocked).any() {
            break;
        }
    }
    blocked
}
