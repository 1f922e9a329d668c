//! ComputeLighting for 8 hit points at once: every light's terms in every lane, kept by mask
//! where the scalar code would have taken the branch.

use super::intersect::direction_scale8;
use super::lanes::{from_bits, to_bits, F32x8, I32x8, Mask8, U32x8, Vec3x8};
use super::ray::{Observer8, Ray8};
use super::trace::{Frame8, Surface8};
use crate::scalar::RayKind;
use crate::scene::Light;

/// The light intensity arriving at each lane's `surface`, for the lanes in `lit`.
/// `specular` is each lane's sphere's Phong exponent, negative for matte; `last_blocker` holds,
/// per light, the sphere to try first in its shadow test; `observer` is told of each light's
/// shadow packet.
pub fn compute_lighting8(
    frame: &Frame8,
    surface: &Surface8,
    specular: F32x8,
    origin_sphere: U32x8,
    lit: Mask8,
    last_blocker: &mut [usize],
    observer: &mut impl Observer8,
) -> F32x8 {
    let Surface8 {
        point,
        normal,
        view,
    } = *surface;
    let has_specular: Mask8 = specular.simd_ge(F32x8::ZERO).into();
    let mut intensity = F32x8::ZERO;
    let inverse_length_v = direction_scale8(view).1.sqrt();
    for (light, last_blocker) in frame.lights.iter().zip(last_blocker) {
        let (light_intensity, vec_l, t_max) = match *light {
            Light::Ambient { intensity: ambient } => {
                intensity += F32x8::splat(ambient);
                continue;
            }
            Light::Point {
                intensity,
                position,
            } => (intensity, Vec3x8::splat(position) - point, F32x8::ONE),
            Light::Directional {
                intensity,
                direction,
            } => (
                intensity,
                Vec3x8::splat(direction),
                F32x8::splat(f32::INFINITY),
            ),
        };
        let light_intensity = F32x8::splat(light_intensity);

        let mut unblocked = lit;
        if frame.settings.shadows {
            let shadow_ray = Ray8 {
                origin: point,
                direction: vec_l,
                t_min: F32x8::splat(frame.settings.epsilon),
                t_max,
                origin_sphere,
                active: lit,
                from_camera: false,
            };
            observer.traced8(RayKind::Shadow, &shadow_ray);
            unblocked = lit & !frame.geometry.occluded8(&shadow_ray, last_blocker);
            if !unblocked.any() {
                continue;
            }
        }

        let inverse_length_l = direction_scale8(vec_l).1.sqrt();
        let (lanes, term) = diffuse_term8(light_intensity, normal, vec_l, inverse_length_l);
        intensity = (unblocked & lanes).select(intensity + term, intensity);

        let highlight = unblocked & has_specular;
        if highlight.any() {
            let inverse_lengths = inverse_length_l * inverse_length_v;
            let specular = specular_term8(
                light_intensity,
                normal,
                vec_l,
                view,
                inverse_lengths,
                specular,
                highlight,
            );
            if let Some((lanes, term)) = specular {
                intensity = lanes.select(intensity + term, intensity);
            }
        }
    }
    intensity
}

/// The diffuse term of a light in each lane, and the lanes where `N.L > 0` (the scalar
/// `diffuse_term`).
#[inline(always)]
pub fn diffuse_term8(
    light_intensity: F32x8,
    normal: Vec3x8,
    vec_l: Vec3x8,
    inverse_length_l: F32x8,
) -> (Mask8, F32x8) {
    let n_dot_l = normal.dot(vec_l);
    let lanes = n_dot_l.simd_gt(F32x8::ZERO).into();
    (lanes, light_intensity * (n_dot_l * inverse_length_l))
}

/// The specular term of a light in the lanes of `highlight` where `R.V > 0`, and those lanes,
/// or `None` where there are none: then no lane needs `pow` (the scalar `specular_term`).
#[inline(always)]
pub fn specular_term8(
    light_intensity: F32x8,
    normal: Vec3x8,
    vec_l: Vec3x8,
    view: Vec3x8,
    inverse_lengths: F32x8,
    exponent: F32x8,
    highlight: Mask8,
) -> Option<(Mask8, F32x8)> {
    let r_dot_v = reflect_ray8(vec_l, normal).dot(view);
    let lanes = highlight & r_dot_v.simd_gt(F32x8::ZERO).into();
    if !lanes.any() {
        return None;
    }
    // Where every such lane's power is invisible (0, as the scalar `pow` returns it), the
    // term adds 0 and changes nothing.
    let power = masked_pow8(r_dot_v * inverse_lengths, exponent, lanes)?;
    Some((lanes, light_intensity * power))
}

/// The book's ReflectRay: `ray` mirrored about `normal`, `2 N (N.R) - R`.
#[inline]
pub fn reflect_ray8(ray: Vec3x8, normal: Vec3x8) -> Vec3x8 {
    normal * (F32x8::splat(2.0) * normal.dot(ray)) - ray
}

/// `x^n` lane by lane: the scalar `pow`, step for step, so the results are bit-identical.
pub fn pow8(x: F32x8, n: F32x8) -> F32x8 {
    masked_pow8(x, n, !Mask8::NONE).unwrap_or(F32x8::ZERO)
}

/// [`pow8`] where only the lanes `lanes` matter, or `None` where each of those is below
/// `2^-126` and so 0 (the scalar `pow` returns before its exponential there; a packet skips
/// the exponential when no lane needs it).
#[inline(always)]
pub fn masked_pow8(x: F32x8, n: F32x8, lanes: Mask8) -> Option<F32x8> {
    use std::f32::consts::{LN_2, LOG2_E, SQRT_2};
    let splat = F32x8::splat;
    let bits = to_bits(x);
    let exponent = F32x8::from_i32x8((bits >> 23) - I32x8::splat(127));
    let mantissa = from_bits((bits & I32x8::splat(0x007f_ffff)) | I32x8::splat(0x3f80_0000));
    let halve = Mask8::from(mantissa.simd_gt(splat(SQRT_2)));
    let mantissa = halve.select(mantissa * splat(0.5), mantissa);
    let exponent = halve.select(exponent + splat(1.0), exponent);

    let s = (mantissa - splat(1.0)) / (mantissa + splat(1.0));
    let s2 = s * s;
    let s4 = s2 * s2;
    let series = (splat(1.0) + s2 * splat(1.0 / 3.0))
        + s4 * ((splat(1.0 / 5.0) + s2 * splat(1.0 / 7.0)) + s4 * splat(1.0 / 9.0));
    let log2_x = exponent + splat(2.0) * s * series * splat(LOG2_E);

    let y = (n * log2_x).min(F32x8::ZERO);
    let invisible = Mask8::from(y.simd_lt(splat(-126.0)));
    if !(lanes & !invisible).any() {
        return None;
    }
    let k = y.round_ties_even();
    let z = (y - k) * splat(LN_2);
    let z2 = z * z;
    let z4 = z2 * z2;
    let exp_z = ((splat(1.0) + z) + z2 * (splat(0.5) + z * splat(1.0 / 6.0)))
        + z4 * ((splat(1.0 / 24.0) + z * splat(1.0 / 120.0))
            + z2 * (splat(1.0 / 720.0) + z * splat(1.0 / 5040.0)));
    let scale = from_bits((k.round_int() + I32x8::splat(127)) << 23);
    Some(invisible.select(F32x8::ZERO, scale * exp_z))
}
