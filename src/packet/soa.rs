//! The scene's spheres as the packet loops read them, with the per-sphere constants they need
//! precomputed once per frame.
//!
//! A packet tests its rays against one sphere at a time, broadcasting that sphere's constants
//! into all lanes, so those are one record per sphere ([`SphereConstants`]), stored in the
//! tree's leaf order so that a leaf's spheres are read from consecutive memory. Shading needs,
//! per lane, the sphere that lane hit: those attributes are 8-float records in scene order that
//! a packet gathers with one load per lane and an 8x8 transpose per 8 lanes into
//! structure-of-arrays lanes ([`MaterialN`]).

use glam::Vec3;
use rayon::prelude::*;

use super::lanes::{gather_records, F32xN, F64x8, Vec3xN, F64_PARTS, LANES};
use crate::accel::spheres_in_order;
use crate::memory::with_mapped_capacity;
use crate::scalar::intersect::offset_c_of;
use crate::scene::Sphere;

#[derive(Debug, Clone)]
pub struct SpheresN {
    /// The intersection constants, in the tree's leaf order (`Bvh::order`).
    pub constants: Vec<SphereConstants>,
    /// One shading record per sphere, in scene order ([`MaterialN::gather`]).
    pub materials: Vec<[f32; 8]>,
}

/// What the intersection broadcasts of one sphere: 32 bytes, so that a leaf's spheres share
/// cache lines (the f64 centre and `r^2` of the offset are exact conversions of these, made
/// where they are needed).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(32))]
pub struct SphereConstants {
    pub center: Vec3,
    /// The sphere's index in the scene.
    pub id: u32,
    pub radius: f32,
    /// `r^2`, rounded to f32 as the scalar code computes it.
    pub radius_squared: f32,
    /// The offset of the camera position: the same for every primary ray of the frame. It is
    /// the scalar `offset_c_of` of the camera, which is what [`offset_c_n`] gives each lane
    /// (the same operations in the same order), without widening a whole packet for one origin.
    pub camera_offset: f32,
}

const _: () = assert!(std::mem::size_of::<SphereConstants>() == 32);

/// The shading attributes of the spheres a packet's lanes hit.
#[derive(Debug, Clone, Copy)]
pub struct MaterialN {
    pub center: Vec3xN,
    pub color: Vec3xN,
    /// The Phong exponent; negative (-1) for matte spheres.
    pub specular: F32xN,
    pub reflective: F32xN,
}

impl MaterialN {
    /// The record of each lane's sphere: `materials[indices[lane]]`.
    #[inline(always)]
    pub fn gather(materials: &[[f32; 8]], indices: &[usize; LANES]) -> MaterialN {
        let [cx, cy, cz, r, g, b, specular, reflective] = gather_records(materials, indices);
        MaterialN {
            center: Vec3xN {
                x: cx,
                y: cy,
                z: cz,
            },
            color: Vec3xN { x: r, y: g, z: b },
            specular,
            reflective,
        }
    }
}

/// The shading records of `spheres`, in scene order, in parallel, into `materials` (in the
/// memory it has where that is room enough, else in a block mapped afresh).
fn fill_materials(spheres: &[Sphere], materials: &mut Vec<[f32; 8]>) {
    if materials.capacity() < spheres.len() {
        *materials = with_mapped_capacity(spheres.len());
    }
    spheres
        .par_iter()
        .map(material_record)
        .collect_into_vec(materials);
}

/// A sphere's shading record: centre, colour, Phong exponent (-1 = matte), reflectivity.
fn material_record(sphere: &Sphere) -> [f32; 8] {
    let (c, k) = (sphere.center, sphere.color);
    let specular = sphere.book_specular();
    [c.x, c.y, c.z, k.x, k.y, k.z, specular, sphere.reflective]
}

impl SphereConstants {
    /// The constants of `sphere`, number `id` of the scene, for a camera at `camera`.
    fn of(sphere: &Sphere, id: u32, camera: Vec3) -> SphereConstants {
        SphereConstants {
            center: sphere.center,
            id,
            radius: sphere.radius,
            radius_squared: sphere.radius * sphere.radius,
            camera_offset: offset_c_of(camera, sphere.center, sphere.radius),
        }
    }
}

impl SpheresN {
    /// A scene's `spheres` seen from a camera at `camera`, their intersection constants in
    /// the order `order` lists them (a tree's leaf order, `Bvh::order`).
    pub fn new(spheres: &[Sphere], camera: Vec3, order: &[u32]) -> SpheresN {
        let mut layout = SpheresN {
            constants: Vec::new(),
            materials: Vec::new(),
        };
        layout.lay_out(spheres, camera, order);
        layout
    }

    /// The constants of sphere `id` of `spheres` for a camera at `camera`: the records for
    /// `Bvh::build_with_records` to make in its order, which [`SpheresN::with_constants`]
    /// then takes.
    pub fn constants_of(
        spheres: &[Sphere],
        camera: Vec3,
    ) -> impl Fn(u32) -> SphereConstants + Sync + '_ {
        move |id| SphereConstants::of(&spheres[id as usize], id, camera)
    }

    /// The layout of `spheres` whose constants, in a tree's order, `constants` makes: a build
    /// that makes them (`Bvh::build_with_records` with [`SpheresN::constants_of`]), run beside
    /// the shading records, which need no tree. With what `constants` gives besides.
    pub fn with_constants<T: Send>(
        spheres: &[Sphere],
        constants: impl FnOnce() -> (T, Vec<SphereConstants>) + Send,
    ) -> (T, SpheresN) {
        let ((other, constants), materials) = rayon::join(constants, || {
            let mut materials = Vec::new();
            fill_materials(spheres, &mut materials);
            materials
        });
        assert_eq!(constants.len(), spheres.len(), "a constant for each sphere");
        let layout = SpheresN {
            constants,
            materials,
        };
        (other, layout)
    }

    /// Lays out `spheres` in `order` again, in place: what [`SpheresN::new`] gives, in the
    /// memory this layout already has (in parallel on the current rayon pool).
    pub fn lay_out(&mut self, spheres: &[Sphere], camera: Vec3, order: &[u32]) {
        if self.constants.capacity() < order.len() {
            self.constants = with_mapped_capacity(order.len());
        }
        spheres_in_order(spheres, order)
            .map(|(id, sphere)| SphereConstants::of(sphere, id, camera))
            .collect_into_vec(&mut self.constants);
        fill_materials(spheres, &mut self.materials);
    }

    /// The primary rays' offsets for a camera moved to `camera`, the rest kept.
    pub fn move_camera(&mut self, camera: Vec3) {
        self.constants.par_iter_mut().for_each(|constants| {
            constants.camera_offset = offset_c_of(camera, constants.center, constants.radius);
        });
    }

    /// The records of sphere `id`, at `slot` of the tree's order, from its new value `sphere`,
    /// for a camera at `camera`.
    pub fn set_sphere(&mut self, slot: usize, id: u32, sphere: &Sphere, camera: Vec3) {
        debug_assert_eq!(self.constants[slot].id, id);
        self.constants[slot] = SphereConstants::of(sphere, id, camera);
        self.materials[id as usize] = material_record(sphere);
    }

    pub fn len(&self) -> usize {
        self.constants.len()
    }

    pub fn is_empty(&self) -> bool {
        self.constants.is_empty()
    }
}

/// `|O - C|^2 - r^2` for each lane's origin, in f64 like the scalar `offset_c`: the
/// difference and squares are exact there, so only the sum rounds, in the same order.
#[inline]
pub fn offset_c_n(origin: Vec3xN, center: Vec3, radius: f32) -> F32xN {
    use super::lanes::{narrow, widen};
    let center = center.as_dvec3();
    let radius = f64::from(radius);
    let (x, y, z) = (widen(origin.x), widen(origin.y), widen(origin.z));
    let mut offsets = [F64x8::ZERO; F64_PARTS];
    for (part, offset) in offsets.iter_mut().enumerate() {
        let dx = x[part] - F64x8::splat(center.x);
        let dy = y[part] - F64x8::splat(center.y);
        let dz = z[part] - F64x8::splat(center.z);
        *offset = (dx * dx) + (dy * dy) + (dz * dz) - F64x8::splat(radius * radius);
    }
    narrow(offsets)
}
