//! The scene's spheres in structure-of-arrays form, with the per-sphere constants the packet
//! loops need precomputed once per frame.

use glam::{DVec3, Vec3};

use super::lanes::{F32x8, F64x8, Vec3x8, LANES};
use crate::scene::{Scene, Sphere};

/// One column per sphere attribute. A packet tests its 8 rays against one sphere at a time, so
/// the intersection loop reads one entry of each column and broadcasts it; shading gathers the
/// attributes of the sphere each lane hit.
#[derive(Debug, Clone)]
pub struct Spheres8 {
    pub center: Vec<Vec3>,
    /// `r^2`, rounded to f32 as the scalar code computes it.
    pub radius_squared: Vec<f32>,
    /// The centre and `r^2` in f64, for the offset `|O - C|^2 - r^2`.
    pub center_f64: Vec<DVec3>,
    pub radius_squared_f64: Vec<f64>,
    /// The offset of the camera position: the same for every primary ray of the frame.
    pub camera_offset: Vec<f32>,
    /// What shading needs of the sphere a lane hit, one record of 8 floats per sphere, so
    /// gathering it for a packet is 8 loads and a transpose ([`Surface8::gather`]).
    pub surface: Vec<[f32; LANES]>,
}

/// The shading attributes of the spheres a packet's lanes hit.
#[derive(Debug, Clone, Copy)]
pub struct Surface8 {
    pub center: Vec3x8,
    pub color: Vec3x8,
    /// The Phong exponent; negative (-1) for matte spheres.
    pub specular: F32x8,
    pub reflective: F32x8,
}

impl Surface8 {
    /// The record of each lane's sphere: `surfaces[indices[lane]]`.
    #[inline(always)]
    pub fn gather(surfaces: &[[f32; LANES]], indices: &[usize; LANES]) -> Surface8 {
        let records = indices.map(|index| F32x8::new(surfaces[index]));
        let [cx, cy, cz, r, g, b, specular, reflective] = F32x8::transpose(records);
        Surface8 {
            center: Vec3x8 {
                x: cx,
                y: cy,
                z: cz,
            },
            color: Vec3x8 { x: r, y: g, z: b },
            specular,
            reflective,
        }
    }
}

/// A sphere's shading record: centre, colour, Phong exponent (-1 = matte), reflectivity.
fn surface_record(sphere: &Sphere) -> [f32; LANES] {
    let (c, k) = (sphere.center, sphere.color);
    let specular = sphere.specular.unwrap_or(-1.0);
    [c.x, c.y, c.z, k.x, k.y, k.z, specular, sphere.reflective]
}

impl Spheres8 {
    pub fn new(scene: &Scene) -> Spheres8 {
        let spheres = &scene.spheres;
        let column = |f: fn(&Sphere) -> f32| spheres.iter().map(f).collect::<Vec<f32>>();
        let center_f64: Vec<DVec3> = spheres.iter().map(|s| s.center.as_dvec3()).collect();
        let radius_squared_f64: Vec<f64> = spheres
            .iter()
            .map(|s| f64::from(s.radius) * f64::from(s.radius))
            .collect();
        let camera = Vec3x8::splat(scene.camera.position);
        let camera_offset = center_f64
            .iter()
            .zip(&radius_squared_f64)
            .map(|(&center, &radius_squared)| {
                offset_c8(camera, center, radius_squared).to_array()[0]
            })
            .collect();
        Spheres8 {
            center: spheres.iter().map(|s| s.center).collect(),
            radius_squared: column(|s| s.radius * s.radius),
            center_f64,
            radius_squared_f64,
            camera_offset,
            surface: spheres.iter().map(surface_record).collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.center.len()
    }

    pub fn is_empty(&self) -> bool {
        self.center.is_empty()
    }
}

/// `|O - C|^2 - r^2` for 8 origins, in f64 like the scalar `offset_c`: the difference and
/// squares are exact there, so only the sum rounds, in the same order.
#[inline]
pub fn offset_c8(origin: Vec3x8, center: DVec3, radius_squared: f64) -> F32x8 {
    use super::lanes::{narrow, widen};
    let dx = widen(origin.x) - F64x8::splat(center.x);
    let dy = widen(origin.y) - F64x8::splat(center.y);
    let dz = widen(origin.z) - F64x8::splat(center.z);
    narrow((dx * dx) + (dy * dy) + (dz * dz) - F64x8::splat(radius_squared))
}
