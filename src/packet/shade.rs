//! ComputeLighting for a packet of hit points at once: every light's terms in every lane, kept
//! by mask where the scalar code would have taken the branch.

use super::intersect::direction_scale_n;
use super::lanes::{from_bits, int_to_float, to_bits, F32xN, I32xN, MaskN, U32xN, Vec3xN};
use super::ray::{ObserverN, RayN};
use super::trace::{FrameN, SurfaceN};
use crate::scalar::RayKind;
use crate::scene::Light;

/// The light intensity arriving at each lane's `surface`, for the lanes in `lit`.
/// `specular` is each lane's sphere's Phong exponent, negative for matte; `last_blocker` holds,
/// per light, the sphere to try first in its shadow test; `observer` is told of each light's
/// shadow packet.
pub fn compute_lighting_n(
    frame: &FrameN,
    surface: &SurfaceN,
    specular: F32xN,
    origin_sphere: U32xN,
    lit: MaskN,
    last_blocker: &mut [usize],
    observer: &mut impl ObserverN,
) -> F32xN {
    let SurfaceN {
        point,
        normal,
        view,
    } = *surface;
    let has_specular: MaskN = specular.simd_ge(F32xN::ZERO).into();
    let mut intensity = F32xN::ZERO;
    let inverse_length_v = direction_scale_n(view).1.sqrt();
    for (light, last_blocker) in frame.lights.iter().zip(last_blocker) {
        let (light_intensity, vec_l, t_max) = match *light {
            Light::Ambient { intensity: ambient } => {
                intensity += F32xN::splat(ambient);
                continue;
            }
            Light::Point {
                intensity,
                position,
            } => (intensity, Vec3xN::splat(position) - point, F32xN::ONE),
            Light::Directional {
                intensity,
                direction,
            } => (
                intensity,
                Vec3xN::splat(direction),
                F32xN::splat(f32::INFINITY),
            ),
        };
        let light_intensity = F32xN::splat(light_intensity);

        let mut unblocked = lit;
        if frame.settings.shadows {
            let shadow_ray = RayN {
                origin: point,
                direction: vec_l,
                t_min: F32xN::splat(frame.settings.epsilon),
                t_max,
                origin_sphere,
                active: lit,
                from_camera: false,
            };
            observer.traced_n(RayKind::Shadow, &shadow_ray);
            unblocked = lit & !frame.geometry.occluded_n(&shadow_ray, last_blocker);
            if !unblocked.any() {
                continue;
            }
        }

        let inverse_length_l = direction_scale_n(vec_l).1.sqrt();
        let (lanes, term) = diffuse_term_n(light_intensity, normal, vec_l, inverse_length_l);
        intensity = (unblocked & lanes).select(intensity + term, intensity);

        let highlight = unblocked & has_specular;
        if highlight.any() {
            let inverse_lengths = inverse_length_l * inverse_length_v;
            let specular = specular_term_n(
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
pub fn diffuse_term_n(
    light_intensity: F32xN,
    normal: Vec3xN,
    vec_l: Vec3xN,
    inverse_length_l: F32xN,
) -> (MaskN, F32xN) {
    let n_dot_l = normal.dot(vec_l);
    let lanes = n_dot_l.simd_gt(F32xN::ZERO).into();
    (lanes, light_intensity * (n_dot_l * inverse_length_l))
}

/// The specular term of a light in the lanes of `highlight` where `R.V > 0`, and those lanes,
/// or `None` where there are none: then no lane needs `pow` (the scalar `specular_term`).
#[inline(always)]
pub fn specular_term_n(
    light_intensity: F32xN,
    normal: Vec3xN,
    vec_l: Vec3xN,
    view: Vec3xN,
    inverse_lengths: F32xN,
    exponent: F32xN,
    highlight: MaskN,
) -> Option<(MaskN, F32xN)> {
    let r_dot_v = reflect_ray_n(vec_l, normal).dot(view);
    let lanes = highlight & r_dot_v.simd_gt(F32xN::ZERO).into();
    if !lanes.any() {
        return None;
    }
    // Where every such lane's power is invisible (0, as the scalar `pow` returns it), the
    // term adds 0 and changes nothing.
    let power = masked_pow_n(r_dot_v * inverse_lengths, exponent, lanes)?;
    Some((lanes, light_intensity * power))
}

/// The book's ReflectRay: `ray` mirrored about `normal`, `2 N (N.R) - R`.
#[inline]
pub fn reflect_ray_n(ray: Vec3xN, normal: Vec3xN) -> Vec3xN {
    normal * (F32xN::splat(2.0) * normal.dot(ray)) - ray
}

/// `x^n` lane by lane: the scalar `pow`, step for step, so the results are bit-identical.
pub fn pow_n(x: F32xN, n: F32xN) -> F32xN {
    masked_pow_n(x, n, !MaskN::NONE).unwrap_or(F32xN::ZERO)
}

/// [`pow_n`] where only the lanes `lanes` matter, or `None` where each of those is below
/// `2^-126` and so 0 (the scalar `pow` returns before its exponential there; a packet skips
/// the exponential when no lane needs it).
#[inline(always)]
pub fn masked_pow_n(x: F32xN, n: F32xN, lanes: MaskN) -> Option<F32xN> {
    use std::f32::consts::{LN_2, LOG2_E, SQRT_2};
    let splat = F32xN::splat;
    let bits = to_bits(x);
    let exponent = int_to_float((bits >> 23) - I32xN::splat(127));
    let mantissa = from_bits((bits & I32xN::splat(0x007f_ffff)) | I32xN::splat(0x3f80_0000));
    let halve = MaskN::from(mantissa.simd_gt(splat(SQRT_2)));
    let mantissa = halve.select(mantissa * splat(0.5), mantissa);
    let exponent = halve.select(exponent + splat(1.0), exponent);

    let s = (mantissa - splat(1.0)) / (mantissa + splat(1.0));
    let s2 = s * s;
    let s4 = s2 * s2;
    let series = (splat(1.0) + s2 * splat(1.0 / 3.0))
        + s4 * ((splat(1.0 / 5.0) + s2 * splat(1.0 / 7.0)) + s4 * splat(1.0 / 9.0));
    let log2_x = exponent + splat(2.0) * s * series * splat(LOG2_E);

    let y = (n * log2_x).min(F32xN::ZERO);
    let invisible = MaskN::from(y.simd_lt(splat(-126.0)));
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
    let scale = from_bits((k.round_int() + I32xN::splat(127)) << 23);
    Some(invisible.select(F32xN::ZERO, scale * exp_z))
}
