//! The scene's spheres as the packet loops read them, with the per-sphere constants they need
//! precomputed once per frame.
//!
//! A packet tests its 8 rays against one sphere at a time, broadcasting that sphere's
//! constants into all lanes, so those are one record per sphere ([`SphereConstants`]), stored
//! in the tree's leaf order so that a leaf's spheres are read from consecutive memory. Shading
//! needs, per lane, the sphere that lane hit: those attributes are 8-float records in scene
//! order that a packet gathers with 8 loads and one transpose into structure-of-arrays lanes
//! ([`Material8`]).

use glam::Vec3;

use super::lanes::{F32x8, F64x8, Vec3x8, LANES};
use crate::scene::{Scene, Sphere};

#[derive(Debug, Clone)]
pub struct Spheres8 {
    /// The intersection constants, in the tree's leaf order (`Bvh::order`).
    pub constants: Vec<SphereConstants>,
    /// One shading record per sphere, in scene order ([`Material8::gather`]).
    pub materials: Vec<[f32; LANES]>,
}

/// What the intersection broadcasts of one sphere: 32 bytes, so that a leaf's spheres share
/// cache lines (the f64 centre and `r^2` of the offset are exact conversions of these, made
/// where they are needed).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(32))]
pub struct SphereConstants {
    pub center: Vec3,
    /// The sphere's index in the scene.
    pub id: u32,
    pub radius: f32,
    /// `r^2`, rounded to f32 as the scalar code computes it.
    pub radius_squared: f32,
    /// The offset of the camera position: the same for every primary ray of the frame.
    pub camera_offset: f32,
}

const _: () = assert!(std::mem::size_of::<SphereConstants>() == 32);

/// The shading attributes of the spheres a packet's lanes hit.
#[derive(Debug, Clone, Copy)]
pub struct Material8 {
    pub center: Vec3x8,
    pub color: Vec3x8,
    /// The Phong exponent; negative (-1) for matte spheres.
    pub specular: F32x8,
    pub reflective: F32x8,
}

impl Material8 {
    /// The record of each lane's sphere: `materials[indices[lane]]`.
    #[inline(always)]
    pub fn gather(materials: &[[f32; LANES]], indices: &[usize; LANES]) -> Material8 {
        // A plain loop: `array::map` is not always inlined in this hot path.
        let mut records = [F32x8::ZERO; LANES];
        for (record, &index) in records.iter_mut().zip(indices) {
            *record = F32x8::new(materials[index]);
        }
        let [cx, cy, cz, r, g, b, specular, reflective] = F32x8::transpose(records);
        Material8 {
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
fn material_record(sphere: &Sphere) -> [f32; LANES] {
    let (c, k) = (sphere.center, sphere.color);
    let specular = sphere.specular.unwrap_or(-1.0);
    [c.x, c.y, c.z, k.x, k.y, k.z, specular, sphere.reflective]
}

impl Spheres8 {
    /// The spheres of `scene`, their intersection constants in the order `order` lists them
    /// (a tree's leaf order, `Bvh::order`).
    pub fn new(scene: &Scene, order: &[u32]) -> Spheres8 {
        let camera = Vec3x8::splat(scene.camera.position);
        let constants = order
            .iter()
            .map(|&id| {
                let sphere = &scene.spheres[id as usize];
                SphereConstants {
                    center: sphere.center,
                    id,
                    radius: sphere.radius,
                    radius_squared: sphere.radius * sphere.radius,
                    camera_offset: offset_c8(camera, sphere.center, sphere.radius).to_array()[0],
                }
            })
            .collect();
        Spheres8 {
            constants,
            materials: scene.spheres.iter().map(material_record).collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.constants.len()
    }

    pub fn is_empty(&self) -> bool {
        self.constants.is_empty()
    }
}

/// `|O - C|^2 - r^2` for 8 origins, in f64 like the scalar `offset_c`: the difference and
/// squares are exact there, so only the sum rounds, in the same order.
#[inline]
pub fn offset_c8(origin: Vec3x8, center: Vec3, radius: f32) -> F32x8 {
    use super::lanes::{narrow, widen};
    let center = center.as_dvec3();
    let radius = f64::from(radius);
    let dx = widen(origin.x) - F64x8::splat(center.x);
    let dy = widen(origin.y) - F64x8::splat(center.y);
    let dz = widen(origin.z) - F64x8::splat(center.z);
    narrow((dx * dx) + (dy * dy) + (dz * dz) - F64x8::splat(radius * radius))
}
