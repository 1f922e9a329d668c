//! Arbitrary output variables: what the ray through each pixel's point meets, for datasets and
//! compositing (camera-space depth, the world-space normal, the sphere's id and its colour).
//!
//! They come from the book's ray through the pixel's point whatever the samples per pixel, so
//! that an id mask or a depth edge stays one pixel sharp; the geometry layer answers them, so
//! they are the same for both backends and any tree.

use glam::Vec3;
use rayon::prelude::*;

use super::samples::PrimaryRays;
use super::PixelBounds;
use crate::accel::Bvh;
use crate::scalar::trace::Surface;
use crate::scalar::{Geometry, Ray, RayCounts, RayKind};
use crate::scene::{Scene, Sphere};

/// One output variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Aov {
    /// `Z`: camera-space depth of the hit, `t * projection_plane`; +inf on the background.
    Depth,
    /// `N.X`, `N.Y`, `N.Z`: the world-space unit normal at the hit; 0 on the background.
    Normal,
    /// `id`: 0 on the background, `k + 1` for sphere `k` in scene order.
    Id,
    /// `albedo.R`, `.G`, `.B`: the sphere's colour / 255 (written to EXR as linear light, as
    /// the colour is); 0 on the background.
    Albedo,
}

impl Aov {
    pub const ALL: [Aov; 4] = [Aov::Depth, Aov::Normal, Aov::Id, Aov::Albedo];

    /// The name the command line's `--aov` takes.
    pub fn name(self) -> &'static str {
        match self {
            Aov::Depth => "depth",
            Aov::Normal => "normal",
            Aov::Id => "id",
            Aov::Albedo => "albedo",
        }
    }

    pub fn from_name(name: &str) -> Option<Aov> {
        Aov::ALL.into_iter().find(|aov| aov.name() == name)
    }

    fn bit(self) -> u8 {
        1 << self as u8
    }
}

/// A set of output variables.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct AovSet(u8);

impl AovSet {
    pub const NONE: AovSet = AovSet(0);

    pub fn with(self, aov: Aov) -> AovSet {
        AovSet(self.0 | aov.bit())
    }

    pub fn contains(self, aov: Aov) -> bool {
        self.0 & aov.bit() != 0
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The members, in the order of [`Aov::ALL`].
    pub fn iter(self) -> impl Iterator<Item = Aov> {
        Aov::ALL.into_iter().filter(move |&aov| self.contains(aov))
    }
}

impl FromIterator<Aov> for AovSet {
    fn from_iter<I: IntoIterator<Item = Aov>>(aovs: I) -> AovSet {
        aovs.into_iter().fold(AovSet::NONE, AovSet::with)
    }
}

/// Every output variable of one pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AovPixel {
    pub depth: f32,
    pub normal: Vec3,
    pub id: u32,
    pub albedo: Vec3,
}

impl AovPixel {
    /// What a ray that hits nothing leaves.
    pub const BACKGROUND: AovPixel = AovPixel {
        depth: f32::INFINITY,
        normal: Vec3::ZERO,
        id: 0,
        albedo: Vec3::ZERO,
    };
}

/// The output variables of a frame, each a plane row-major like its framebuffer. Only the
/// variables asked for are held: the others' planes are empty.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Aovs {
    /// The variables asked for; an output writes only these.
    pub set: AovSet,
    pub depth: Vec<f32>,
    pub normal: Vec<Vec3>,
    pub id: Vec<u32>,
    /// The sphere's colour / 255, in the framebuffer's display values (an EXR holds it as
    /// linear light, as it does the colour).
    pub albedo: Vec<Vec3>,
}

impl Aovs {
    /// Room for the variables `set` of `pixels` pixels, each the background's.
    pub fn background(set: AovSet, pixels: usize) -> Aovs {
        fn plane<T: Clone>(set: AovSet, aov: Aov, value: T, pixels: usize) -> Vec<T> {
            match set.contains(aov) {
                true => vec![value; pixels],
                false => Vec::new(),
            }
        }
        let background = AovPixel::BACKGROUND;
        Aovs {
            set,
            depth: plane(set, Aov::Depth, background.depth, pixels),
            normal: plane(set, Aov::Normal, background.normal, pixels),
            id: plane(set, Aov::Id, background.id, pixels),
            albedo: plane(set, Aov::Albedo, background.albedo, pixels),
        }
    }

    /// The variables of pixel `index`; those not in the set read as the background's.
    pub fn pixel(&self, index: usize) -> AovPixel {
        let background = AovPixel::BACKGROUND;
        AovPixel {
            depth: self.depth.get(index).copied().unwrap_or(background.depth),
            normal: self.normal.get(index).copied().unwrap_or(background.normal),
            id: self.id.get(index).copied().unwrap_or(background.id),
            albedo: self.albedo.get(index).copied().unwrap_or(background.albedo),
        }
    }

    /// Whether each plane of the set holds `pixels` values, and each other plane none.
    pub fn fits(&self, pixels: usize) -> bool {
        [
            (Aov::Depth, self.depth.len()),
            (Aov::Normal, self.normal.len()),
            (Aov::Id, self.id.len()),
            (Aov::Albedo, self.albedo.len()),
        ]
        .into_iter()
        .all(|(aov, len)| len == if self.set.contains(aov) { pixels } else { 0 })
    }

    /// The bytes a pixel takes in the planes of `set`.
    pub fn bytes_per_pixel(set: AovSet) -> u64 {
        set.iter()
            .map(|aov| match aov {
                Aov::Depth => std::mem::size_of::<f32>(),
                Aov::Normal | Aov::Albedo => std::mem::size_of::<Vec3>(),
                Aov::Id => std::mem::size_of::<u32>(),
            } as u64)
            .sum()
    }
}

/// One row of each plane asked for, to be filled by one worker.
struct AovRow<'a> {
    depth: Option<&'a mut [f32]>,
    normal: Option<&'a mut [Vec3]>,
    id: Option<&'a mut [u32]>,
    albedo: Option<&'a mut [Vec3]>,
}

impl AovRow<'_> {
    fn set(&mut self, column: usize, pixel: &AovPixel) {
        if let Some(depth) = &mut self.depth {
            depth[column] = pixel.depth;
        }
        if let Some(normal) = &mut self.normal {
            normal[column] = pixel.normal;
        }
        if let Some(id) = &mut self.id {
            id[column] = pixel.id;
        }
        if let Some(albedo) = &mut self.albedo {
            albedo[column] = pixel.albedo;
        }
    }
}

/// The `height` rows of `plane`, each `None` when the plane is empty (not asked for).
fn rows_of<T>(
    plane: &mut [T],
    width: usize,
    height: usize,
) -> impl Iterator<Item = Option<&mut [T]>> {
    let mut rows = plane.chunks_mut(width);
    (0..height).map(move |_| rows.next())
}

/// The output variables `set` of the pixels `bounds` of `scene`, whose spheres are `spheres`
/// (nothing when `set` is empty), traced through `bvh`, and the primary rays that took.
pub(super) fn trace(
    scene: &Scene,
    spheres: &[Sphere],
    bvh: &Bvh,
    primary: &PrimaryRays,
    bounds: PixelBounds,
    set: AovSet,
) -> (Aovs, RayCounts) {
    let mut counts = RayCounts::default();
    if set.is_empty() {
        return (Aovs::default(), counts);
    }
    let geometry = Geometry::new(spheres, bvh);
    let camera = &scene.camera;
    let (width, height) = (bounds.width() as usize, bounds.height() as usize);
    let mut aovs = Aovs::background(set, width * height);
    let rows: Vec<AovRow> = rows_of(&mut aovs.depth, width, height)
        .zip(rows_of(&mut aovs.normal, width, height))
        .zip(rows_of(&mut aovs.id, width, height))
        .zip(rows_of(&mut aovs.albedo, width, height))
        .map(|(((depth, normal), id), albedo)| AovRow {
            depth,
            normal,
            id,
            albedo,
        })
        .collect();
    rows.into_par_iter().enumerate().for_each(|(row, mut out)| {
        for column in 0..width {
            let (x, y) = (bounds.x0 + column as u32, bounds.y0 + row as u32);
            let direction = primary.center(x, y);
            let ray = Ray::primary(camera.position, direction, camera.projection_plane);
            let Some(hit) = geometry.closest_hit(&ray) else {
                continue;
            };
            let sphere = geometry.sphere(hit.sphere);
            out.set(
                column,
                &AovPixel {
                    depth: hit.t * camera.projection_plane,
                    normal: Surface::of(&ray, hit.t, sphere).normal,
                    id: hit.sphere + 1,
                    albedo: sphere.color / 255.0,
                },
            );
        }
    });
    counts.tally(RayKind::Primary, (width * height) as u64);
    (aovs, counts)
}
