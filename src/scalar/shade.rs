//! ComputeLighting: ambient, diffuse and specular terms, with hard shadows.

use glam::Vec3;

use super::intersect::direction_scale;
use super::ray::{Observer, Ray, RayKind};
use super::trace::{Frame, Surface};
use crate::scene::Light;

/// The light intensity arriving at `surface`, summed over the scene's lights in order, as the
/// book's ComputeLighting does. `origin_sphere` is the sphere the surface belongs to, for its
/// shadow rays; `observer` is told of each shadow ray.
///
/// The book divides `N.L` by `|N| |L|` and `R.V` by `|R| |V|`. Here `N` is already a unit
/// vector (see `Surface::of`), and so `|R| = |L|` (a reflection about a unit normal keeps a
/// vector's length): one `1 / |L|` per light serves both terms, and one `1 / |V|` each hit. Both are
/// `sqrt(1 / (D.D))` of the ray concerned, whose `1 / (D.D)` the intersection computes anyway
/// ([`direction_scale`]), so a light costs one square root instead of two square roots and two
/// divisions.
pub fn compute_lighting(
    frame: &Frame,
    surface: &Surface,
    specular: Option<f32>,
    origin_sphere: Option<u32>,
    observer: &mut impl Observer,
) -> f32 {
    let Surface {
        point,
        normal,
        view,
    } = *surface;
    let mut intensity = 0.0;
    let inverse_length_v = direction_scale(view).1.sqrt();
    for light in frame.lights {
        let Some(shadow_ray) = shadow_ray(frame, point, light, origin_sphere) else {
            // Ambient light reaches every point, unshadowed.
            intensity += light.intensity();
            continue;
        };
        if frame.settings.shadows {
            observer.traced(RayKind::Shadow, &shadow_ray);
            if frame.geometry.occluded(&shadow_ray) {
                continue;
            }
        }
        let light_intensity = light.intensity();
        let vec_l = shadow_ray.direction;
        let inverse_length_l = direction_scale(vec_l).1.sqrt();
        if let Some(term) = diffuse_term(light_intensity, normal, vec_l, inverse_length_l) {
            intensity += term;
        }
        if let Some(exponent) = specular {
            let inverse_lengths = inverse_length_l * inverse_length_v;
            if let Some(term) = specular_term(
                light_intensity,
                normal,
                vec_l,
                view,
                inverse_lengths,
                exponent,
            ) {
                intensity += term;
            }
        }
    }
    intensity
}

/// The diffuse term of a light, `I (N.L) / |L|` for a unit `N`, where `N.L > 0`.
#[inline]
pub fn diffuse_term(
    light_intensity: f32,
    normal: Vec3,
    vec_l: Vec3,
    inverse_length_l: f32,
) -> Option<f32> {
    let n_dot_l = normal.dot(vec_l);
    (n_dot_l > 0.0).then_some(light_intensity * (n_dot_l * inverse_length_l))
}

/// The specular term of a light, `I ((R.V) / (|L| |V|))^exponent`, where `R.V > 0`.
/// `inverse_lengths` is `1 / (|L| |V|)`.
#[inline]
pub fn specular_term(
    light_intensity: f32,
    normal: Vec3,
    vec_l: Vec3,
    view: Vec3,
    inverse_lengths: f32,
    exponent: f32,
) -> Option<f32> {
    let r_dot_v = reflect_ray(vec_l, normal).dot(view);
    (r_dot_v > 0.0).then(|| light_intensity * pow(r_dot_v * inverse_lengths, exponent))
}

/// The shadow ray from `point` towards `light`: `L = position - P` with `t_max = 1` for a point
/// light, `L = direction` with `t_max = inf` for a directional one; none for ambient light.
/// `origin_sphere` is the sphere `point` lies on.
pub fn shadow_ray(
    frame: &Frame,
    point: Vec3,
    light: &Light,
    origin_sphere: Option<u32>,
) -> Option<Ray> {
    let (direction, t_max) = match *light {
        Light::Ambient { .. } => return None,
        Light::Point { position, .. } => (position - point, 1.0),
        Light::Directional { direction, .. } => (direction, f32::INFINITY),
    };
    Some(Ray {
        origin: point,
        direction,
        t_min: frame.settings.epsilon,
        t_max,
        origin_sphere,
    })
}

/// The book's ReflectRay: `ray` mirrored about `normal`, `2 N (N.R) - R`.
#[inline]
pub fn reflect_ray(ray: Vec3, normal: Vec3) -> Vec3 {
    normal * (2.0 * normal.dot(ray)) - ray
}

/// `x^n` for `0 < x <= 1` (a cosine) and `n >= 0` (a Phong exponent), as `2^(n log2 x)`.
///
/// `f32::powf` would do, but the packet backend needs a pow it can evaluate in every lane at once
/// with bit-identical results; this is that algorithm, written with plain multiplies and adds
/// (no fused multiply-add) so both sides round the same way. Relative error is about 1e-6 for
/// the exponents that matter (`|n log2 x| < 30`), far below one 8-bit level.
pub fn pow(x: f32, n: f32) -> f32 {
    use std::f32::consts::{LN_2, LOG2_E, SQRT_2};
    // x = m 2^e with m in [sqrt(1/2), sqrt(2)), so ln m is small on both sides of 0.
    let bits = x.to_bits();
    let mut exponent = ((bits >> 23) as i32 - 127) as f32;
    let mut mantissa = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    if mantissa > SQRT_2 {
        mantissa *= 0.5;
        exponent += 1.0;
    }
    // ln m = 2 atanh(s), s = (m - 1) / (m + 1), |s| < 0.172: five odd terms reach f32 precision.
    // The polynomials are evaluated in Estrin's scheme, pairs first: the dependency chain is
    // half as long as Horner's, which is what a SIMD core waits on.
    let s = (mantissa - 1.0) / (mantissa + 1.0);
    let s2 = s * s;
    let s4 = s2 * s2;
    let series =
        (1.0 + s2 * (1.0 / 3.0)) + s4 * ((1.0 / 5.0 + s2 * (1.0 / 7.0)) + s4 * (1.0 / 9.0));
    let log2_x = exponent + 2.0 * s * series * LOG2_E;

    // A cosine is at most 1, so y <= 0 up to rounding; below 2^-126 the term is invisible.
    let y = (n * log2_x).min(0.0);
    if y < -126.0 {
        return 0.0;
    }
    // 2^y = 2^k 2^r with k integer and |r| <= 1/2; 2^r = e^(r ln 2) by its Taylor series.
    let k = y.round_ties_even();
    let z = (y - k) * LN_2;
    let z2 = z * z;
    let z4 = z2 * z2;
    let exp_z = ((1.0 + z) + z2 * (0.5 + z * (1.0 / 6.0)))
        + z4 * ((1.0 / 24.0 + z * (1.0 / 120.0)) + z2 * (1.0 / 720.0 + z * (1.0 / 5040.0)));
    f32::from_bits((((k as i32) + 127) as u32) << 23) * exp_z
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pow_matches_f64_powf() {
        let mut worst = 0.0f64;
        for exponent in [0.0f32, 0.5, 1.0, 3.0, 10.0, 500.0, 1000.0] {
            for i in 1..=20_000 {
                let x = i as f32 / 20_000.0;
                let exact = f64::from(x).powf(f64::from(exponent));
                let got = f64::from(pow(x, exponent));
                // Below 1e-9 a term is invisible after scaling to 0..255.
                if exact > 1e-9 {
                    worst = worst.max((got - exact).abs() / exact);
                } else {
                    assert!(got < 2e-9, "pow({x}, {exponent}) = {got}, want {exact}");
                }
            }
        }
        assert!(worst < 4e-6, "worst relative error {worst}");
    }

    #[test]
    fn pow_of_one_is_one_and_anything_to_the_zero_is_one() {
        assert_eq!(pow(1.0, 1000.0), 1.0);
        assert_eq!(pow(0.25, 0.0), 1.0);
        assert_eq!(pow(1e-30, 0.0), 1.0);
    }

    #[test]
    fn reflect_ray_mirrors_about_the_normal() {
        let r = reflect_ray(Vec3::new(1.0, 1.0, 0.0), Vec3::Y);
        assert_eq!(r, Vec3::new(-1.0, 1.0, 0.0));
    }
}
