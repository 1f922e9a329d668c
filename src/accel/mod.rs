//! A bounding volume hierarchy over the spheres: boxes and sphere indices, nothing of shading.
//!
//! The tree is binary, of 32-byte [`Node`]s (two per cache line), with the spheres of each leaf
//! contiguous in [`Bvh::order`]. [`Bvh::build`] is a binned SAH build, parallel over subtrees
//! and deterministic, which in big scenes first groups the spheres into compact clusters;
//! [`Bvh::refit`] keeps the topology and recomputes the boxes for moved spheres;
//! [`Bvh::linear`] is the tree of the linear loop, one leaf holding every sphere.
//!
//! # Exactness: the padded sphere box
//!
//! A traversal skips a node when the ray misses its box, and the image must stay byte-identical
//! to the linear loop. So a node's box must contain every point at which the f32 ray-sphere
//! quadratic ([`crate::scalar::intersect::intersect_ray_sphere`]) can report a hit, not only the
//! exact sphere: a grazing ray whose discriminant rounds up to `>= 0` counts as a hit although
//! the exact ray misses.
//!
//! With `u = 2^-24` and `L = |O - C|` (ray origin to centre), the quadratic computes
//! `oc = O - C` (error `u L` per component), `b = oc . D` (error `3u L |D|`), `b / a`, and the
//! closest-approach vector `oc - (b / a) D`, whose error adds up to about `7u L`. Comparing its
//! square with `r^2` adds about `3u r`. So a reported hit can lie up to `3u r + 7u L` outside
//! the exact sphere, and the point of a computed root (`c / q` or `q / a`, each a few roundings)
//! is within that too. Ray origins are the camera position and points on spheres (hit points),
//! so `L` is at most the distance from `C` to the farthest corner of the box bounding every
//! sphere and the camera ([`ray_origin_bounds`], [`origin_reach`]). Each sphere's box is
//! therefore padded to the half-extent
//!
//! ```text
//! r + pad,   pad = 2^-19 (r + L_max)   (32u: a factor of about 2 over 3u r + 7u L)
//! ```
//!
//! computed in f64 and rounded outward to f32 ([`sphere_bounds`]), so that rounding `c +- (r +
//! pad)` can never shrink it. The test `grazing_hits_lie_inside_the_padded_box` fires grazing
//! rays from origins 10^3 to 10^4 radii away and checks every reported root against this box
//! (and that the unpadded box misses some of them).

mod build;
mod clusters;
mod refit;

pub use refit::Placement;

#[cfg(test)]
mod tests;

use arrayvec::ArrayVec;
use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::scene::Sphere;

/// What a traversal counts as it goes: the boxes it tests and the spheres it tests. The
/// renderers count nothing (`()`, whose calls compile to nothing); `raypack bench` counts into
/// [`Visits`], to show why a scene of each size traces at its rate. A packet's test counts once,
/// whatever its lanes.
pub trait Tally {
    fn boxes(&mut self, count: u64);
    fn spheres(&mut self, count: u64);
}

impl Tally for () {
    #[inline(always)]
    fn boxes(&mut self, _: u64) {}
    #[inline(always)]
    fn spheres(&mut self, _: u64) {}
}

/// Box and sphere tests, added up.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Visits {
    pub boxes: u64,
    pub spheres: u64,
}

impl Tally for Visits {
    fn boxes(&mut self, count: u64) {
        self.boxes += count;
    }
    fn spheres(&mut self, count: u64) {
        self.spheres += count;
    }
}

/// An axis-aligned box. [`Aabb::EMPTY`] (min +inf, max -inf) is the identity of [`Aabb::union`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    /// The box of nothing: the union with it changes nothing.
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::INFINITY,
        max: Vec3::NEG_INFINITY,
    };

    /// The box of everything: a traversal never culls it.
    pub const EVERYTHING: Aabb = Aabb {
        min: Vec3::NEG_INFINITY,
        max: Vec3::INFINITY,
    };

    pub fn empty() -> Aabb {
        Aabb::EMPTY
    }

    /// The box of one point.
    pub fn point(point: Vec3) -> Aabb {
        Aabb {
            min: point,
            max: point,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// The smallest box holding both.
    pub fn union(self, other: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// Widens the box to hold `point`.
    pub fn grow(&mut self, point: Vec3) {
        self.min = self.min.min(point);
        self.max = self.max.max(point);
    }

    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }

    pub fn centre(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// The surface area; 0 for an empty box. Infinite for [`Aabb::EVERYTHING`].
    pub fn surface_area(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// Whether `other` lies inside this box (faces included). Everything holds the empty box.
    pub fn contains(&self, other: &Aabb) -> bool {
        other.is_empty() || (self.min.cmple(other.min).all() && other.max.cmple(self.max).all())
    }

    /// Whether `point` (in f64, so that a test can place it exactly) lies inside, faces included.
    pub fn contains_point(&self, point: DVec3) -> bool {
        self.min.as_dvec3().cmple(point).all() && point.cmple(self.max.as_dvec3()).all()
    }
}

/// One node of the binary tree: 32 bytes, two per cache line.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct Node {
    pub min: Vec3,
    /// Interior (count == 0): index of the first child; the second is first + 1. Leaf: index
    /// into [`Bvh::order`] of its first sphere.
    pub first: u32,
    pub max: Vec3,
    /// Spheres in the leaf; 0 for an interior node.
    pub count: u32,
}

const _: () = assert!(std::mem::size_of::<Node>() == 32);

impl Node {
    pub fn leaf(bounds: Aabb, first: u32, count: u32) -> Node {
        debug_assert!(count > 0, "a leaf holds at least one sphere");
        Node {
            min: bounds.min,
            first,
            max: bounds.max,
            count,
        }
    }

    pub fn interior(bounds: Aabb, first_child: u32) -> Node {
        Node {
            min: bounds.min,
            first: first_child,
            max: bounds.max,
            count: 0,
        }
    }

    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }

    pub fn bounds(&self) -> Aabb {
        Aabb {
            min: self.min,
            max: self.max,
        }
    }

    fn set_bounds(&mut self, bounds: Aabb) {
        self.min = bounds.min;
        self.max = bounds.max;
    }

    /// The range of [`Bvh::order`] a leaf holds.
    pub fn spheres(&self) -> std::ops::Range<usize> {
        self.first as usize..(self.first + self.count) as usize
    }
}

/// How [`Bvh::build`] shapes the tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BuildOptions {
    /// The most spheres in a leaf (at least 1). A node of more is always split; one of at most
    /// this many is a leaf.
    pub max_leaf: u32,
    /// Bins for the SAH sweep (along one axis a node), `2..=`[`MAX_BINS`].
    pub bins: u32,
    /// From this many spheres up, the build first groups the spheres into compact clusters of
    /// at most `cluster_size`, then builds the tree over the clusters' boxes and each cluster's
    /// own (the mini-tree build, see `src/accel/clusters.rs`): trees of the same SAH cost, in
    /// 80-85% of the time at 10^5 spheres and more. `usize::MAX` never clusters.
    pub clusters_from: usize,
    /// The most spheres in a cluster of the mini-tree build (at least 1).
    pub cluster_size: u32,
}

/// The SAH cost of visiting an interior node, relative to [`INTERSECTION_COST`]. A box test
/// and a sphere test cost about the same here (a few multiplies and compares each).
pub const TRAVERSAL_COST: f32 = 1.0;
/// The SAH cost of testing one sphere.
pub const INTERSECTION_COST: f32 = 1.0;

/// The most SAH bins [`BuildOptions::bins`] may ask for.
pub const MAX_BINS: u32 = 64;

impl Default for BuildOptions {
    /// Leaves of up to 8 spheres: on fields of 10^3 to 10^6 spheres the packet backend traced
    /// 6-9% faster than with leaves of 4 (an 8-lane packet tests a sphere about as fast
    /// as it tests a box), and the tree is smaller. Clusters from 2^15 spheres, of up to 512: on
    /// fields of 3 x 10^4 and 10^5 spheres the mini-tree build took 10% and 17% less time, at
    /// 10^4 about the same (and a few clusters of 10^3 spheres would not part the floor sphere
    /// from the rest), and clusters of 256 to 2048 built 10^7 spheres about as fast (512 best
    /// at 10^6).
    fn default() -> Self {
        BuildOptions {
            max_leaf: 8,
            bins: 16,
            clusters_from: 1 << 15,
            cluster_size: 512,
        }
    }
}

/// The deepest a tree may be (the root at depth 0): traversal stacks hold this many nodes.
pub const MAX_DEPTH: usize = 96;

/// A binary BVH over a scene's spheres.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    /// `nodes[0]` is the root; children always come after their parent. Empty for a scene without
    /// spheres.
    pub nodes: Vec<Node>,
    /// Sphere indices (into `scene.spheres`) in leaf order: leaf n holds `order[first .. first +
    /// count]`.
    pub order: Vec<u32>,
}

impl Bvh {
    /// The tree of the linear loop: one root leaf holding every sphere in scene order (order =
    /// 0..n). No box test is ever made for a root that is a leaf, so this is exactly "every ray
    /// tests every sphere"; its box is [`Aabb::EVERYTHING`] all the same, so that even a
    /// traversal that did test it would cull nothing. Empty `nodes` for 0 spheres.
    pub fn linear(spheres: &[Sphere]) -> Bvh {
        let count = u32::try_from(spheres.len()).expect("fewer than 2^32 spheres");
        Bvh {
            nodes: if count == 0 {
                Vec::new()
            } else {
                vec![Node::leaf(Aabb::EVERYTHING, 0, count)]
            },
            order: (0..count).collect(),
        }
    }

    /// Binned SAH build over `spheres`, on the current rayon pool; `camera` is the camera
    /// position (an origin of rays, which the box padding accounts for, see the module docs).
    /// Deterministic: the same `Vec` bytes whatever the thread count.
    ///
    /// # Panics
    /// If `options` are out of range (see [`BuildOptions`]) or there are 2^32 spheres or more.
    pub fn build(spheres: &[Sphere], camera: Vec3, options: &BuildOptions) -> Bvh {
        Bvh::build_for(spheres, &ray_origin_bounds(spheres, camera), options)
    }

    /// [`Bvh::build`] for rays from anywhere in `origins`, which must hold every ray origin:
    /// the camera position and every sphere (see [`ray_origin_bounds`]). A tree built for the
    /// box of an animation's every camera position and sphere serves all of its frames.
    pub fn build_for(spheres: &[Sphere], origins: &Aabb, options: &BuildOptions) -> Bvh {
        build::build(spheres, origins, options, |_| ()).0
    }

    /// [`Bvh::build_for`], with a record for each sphere in the tree's order, `record(i)` for
    /// sphere `i` at `order` slot of `i`: the packet layout's constants, made by the build
    /// while it has each cluster's spheres in the cache (where a layout made after the build
    /// would read them from memory once more, in a random walk through the scene's).
    pub fn build_with_records<R: Copy + Default + Send + Sync>(
        spheres: &[Sphere],
        origins: &Aabb,
        options: &BuildOptions,
        record: impl Fn(u32) -> R + Sync,
    ) -> (Bvh, Vec<R>) {
        build::build(spheres, origins, options, record)
    }

    /// New sphere positions/radii, same count and order: boxes recomputed bottom-up, topology
    /// kept.
    ///
    /// # Panics
    /// If `spheres` does not have as many spheres as the tree.
    pub fn refit(&mut self, spheres: &[Sphere], camera: Vec3) {
        self.refit_for(spheres, &ray_origin_bounds(spheres, camera));
    }

    /// [`Bvh::refit`] for rays from anywhere in `origins` (see [`Bvh::build_for`]).
    pub fn refit_for(&mut self, spheres: &[Sphere], origins: &Aabb) {
        refit::refit(self, spheres, origins);
    }

    /// [`Bvh::refit_for`] when only the spheres `moved` changed: their leaves' boxes and every
    /// box above them are recomputed, the rest kept. The result is the box a full refit gives
    /// to every node. `placement` is [`Placement::of`] this tree.
    pub fn refit_spheres(
        &mut self,
        placement: &Placement,
        spheres: &[Sphere],
        moved: &[u32],
        origins: &Aabb,
    ) {
        refit::refit_spheres(self, placement, spheres, moved, origins);
    }

    /// The tree's SAH cost, normalised by the root's area: the expected cost of node visits
    /// ([`TRAVERSAL_COST`] each) and sphere tests ([`INTERSECTION_COST`] each) for a ray through
    /// the root box. The linear tree costs its sphere count; a caller can
    /// rebuild when refits have made it grow.
    pub fn sah_cost(&self) -> f32 {
        refit::sah_cost(self)
    }

    /// Bytes of nodes + order.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.nodes.as_slice()) + std::mem::size_of_val(self.order.as_slice())
    }
}

/// The box holding every ray origin: every sphere (unpadded: hit points are on spheres, within
/// rounding) and the camera position. Empty spheres give the camera's point box.
pub fn ray_origin_bounds(spheres: &[Sphere], camera: Vec3) -> Aabb {
    use rayon::prelude::*;
    // min/max are exact, so the reduction order cannot change the result.
    spheres
        .par_iter()
        .map(|sphere| Aabb {
            min: sphere.center - sphere.radius,
            max: sphere.center + sphere.radius,
        })
        .reduce(|| Aabb::point(camera), Aabb::union)
}

/// How far ahead in an order [`spheres_in_order`] and [`padded_boxes`] ask for spheres: a
/// tree's order is a random walk through the scene's, so nearly every sphere is a cache miss,
/// and a dozen or so in flight at once hide most of their latency.
const PREFETCH_AHEAD: usize = 16;

/// The spheres `order` lists, each with its index, as a parallel iterator: the gather of the
/// spheres into a tree's order (the packet layout in leaf order), asking the cache for the
/// sphere 16 places on at each step.
pub fn spheres_in_order<'a>(
    spheres: &'a [Sphere],
    order: &'a [u32],
) -> impl IndexedParallelIterator<Item = (u32, &'a Sphere)> + 'a {
    order.par_iter().enumerate().map(move |(slot, &id)| {
        if let Some(&ahead) = order.get(slot + PREFETCH_AHEAD) {
            prefetch(&spheres[ahead as usize]);
        }
        (id, &spheres[id as usize])
    })
}

/// How many spheres [`padded_boxes`] bounds at a time.
const BOX_CHUNK: usize = 16;

/// The padded boxes ([`sphere_bounds`]) of the spheres `order` lists, in that order (of every
/// sphere, in scene order, for `None`), for rays from anywhere in `origins`, as `B`s.
///
/// Sixteen at a time, copied from the scene first (asking the cache for the next sixteen of
/// `order`, a random walk through the spheres, as [`spheres_in_order`] does): the loop of
/// `sphere_bounds` over consecutive spheres into `Aabb`s is one the compiler vectorizes, where
/// one that makes each box in the builder's SIMD layout, or hands rayon's `collect` a box at a
/// time, is not. Trees of 10^4 to 10^5 spheres build 10-15% faster so; from 10^6 up the walk
/// through the spheres takes the time either way.
pub fn padded_boxes<B: From<Aabb> + Copy + Send>(
    spheres: &[Sphere],
    order: Option<&[u32]>,
    origins: &Aabb,
) -> Vec<B> {
    let len = order.map_or(spheres.len(), <[u32]>::len);
    let mut chunks = crate::memory::with_mapped_capacity(len.div_ceil(BOX_CHUNK));
    (0..len.div_ceil(BOX_CHUNK))
        .into_par_iter()
        .map(|chunk| padded_box_chunk(spheres, order, chunk, origins))
        .collect_into_vec(&mut chunks);
    let mut boxes = chunks.into_flattened();
    boxes.truncate(len);
    boxes
}

/// [`padded_boxes`] of the spheres `order` lists, on this thread, appended to `boxes`: those of
/// one cluster of the mini-tree build, a task of its own.
fn append_padded_boxes<B: From<Aabb> + Copy>(
    spheres: &[Sphere],
    order: &[u32],
    origins: &Aabb,
    boxes: &mut Vec<B>,
) {
    for chunk in 0..order.len().div_ceil(BOX_CHUNK) {
        let chunk_boxes = padded_box_chunk(spheres, Some(order), chunk, origins);
        let count = BOX_CHUNK.min(order.len() - chunk * BOX_CHUNK);
        boxes.extend_from_slice(&chunk_boxes[..count]);
    }
}

/// The padded boxes of chunk `chunk` of [`padded_boxes`] (past the end, empty ones).
#[inline(always)]
fn padded_box_chunk<B: From<Aabb> + Copy>(
    spheres: &[Sphere],
    order: Option<&[u32]>,
    chunk: usize,
    origins: &Aabb,
) -> [B; BOX_CHUNK] {
    let len = order.map_or(spheres.len(), <[u32]>::len);
    let range = chunk * BOX_CHUNK..len.min((chunk + 1) * BOX_CHUNK);
    // Only the centre and radius: the first 16 of a sphere's 40 bytes, in one cache line for
    // seven spheres in eight, where the whole sphere spans two lines for five in eight.
    let ball = |sphere: &Sphere| Ball {
        center: sphere.center,
        radius: sphere.radius,
    };
    let local: ArrayVec<Ball, BOX_CHUNK> = match order {
        Some(order) => {
            for &ahead in &order[range.end..len.min(range.end + PREFETCH_AHEAD)] {
                prefetch(&spheres[ahead as usize].center);
            }
            order[range]
                .iter()
                .map(|&id| ball(&spheres[id as usize]))
                .collect()
        }
        None => spheres[range].iter().map(ball).collect(),
    };
    let mut bounds = [Aabb::EMPTY; BOX_CHUNK];
    for (bounds, ball) in bounds.iter_mut().zip(&local) {
        *bounds = ball_bounds(ball.center, ball.radius, origin_reach(origins, ball.center));
    }
    let mut boxes = [B::from(Aabb::EMPTY); BOX_CHUNK];
    for (b, &bounds) in boxes.iter_mut().zip(&bounds) {
        *b = B::from(bounds);
    }
    boxes
}

/// Asks the cache for `value` without waiting for it.
#[inline(always)]
fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    safe_arch::prefetch_t0(value);
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}

/// An upper bound on `|O - centre|` for every ray origin `O` in `origins`: the distance to the
/// farthest corner, in f64, rounded up. This is the `pad_scale` of [`sphere_bounds`].
pub fn origin_reach(origins: &Aabb, centre: Vec3) -> f32 {
    let centre = centre.as_dvec3();
    let far = (centre - origins.min.as_dvec3())
        .abs()
        .max((origins.max.as_dvec3() - centre).abs());
    round_up(far.length())
}

/// The padded box of one sphere (see the module docs): what every leaf's box is the union of.
/// `pad_scale` bounds the distance from any ray origin to the sphere's centre
/// ([`origin_reach`]); the half-extent is `r + 2^-19 (r + pad_scale)`, rounded outward.
pub fn sphere_bounds(sphere: &Sphere, pad_scale: f32) -> Aabb {
    ball_bounds(sphere.center, sphere.radius, pad_scale)
}

/// The centre and radius of a sphere, all that its box needs.
#[derive(Debug, Clone, Copy)]
struct Ball {
    center: Vec3,
    radius: f32,
}

/// [`sphere_bounds`] of the sphere of centre `center` and radius `radius`.
#[inline(always)]
fn ball_bounds(center: Vec3, radius: f32, pad_scale: f32) -> Aabb {
    let radius = f64::from(radius);
    let half = radius + PAD * (radius + f64::from(pad_scale));
    let centre = center.as_dvec3();
    let (low, high) = (centre - half, centre + half);
    Aabb {
        min: Vec3::new(round_down(low.x), round_down(low.y), round_down(low.z)),
        max: Vec3::new(round_up(high.x), round_up(high.y), round_up(high.z)),
    }
}

/// The relative padding, 2^-19 = 32u: twice the 16u that bounds the quadratic's error.
const PAD: f64 = 1.0 / (1u32 << 19) as f64;

/// An f32 not above `x`: the nearest one, stepped down. One ulp looser than the largest such
/// f32 at worst, and without a data-dependent branch (it was a coin toss, and mispredicted).
fn round_down(x: f64) -> f32 {
    step_down(x as f32)
}

/// An f32 not below `x` (see [`round_down`]).
fn round_up(x: f64) -> f32 {
    -step_down(-(x as f32))
}

/// `f32::next_down` with selects where it branches: its branch on the sign was a coin toss for
/// the coordinates of spheres on both sides of the origin, about two mispredictions a box
/// ([`sphere_bounds`] took a quarter more time). (`next_up(x)` is `-next_down(-x)`, exactly.)
fn step_down(x: f32) -> f32 {
    let bits = x.to_bits();
    // A bit pattern away from zero for a negative number, towards it for a positive one; both
    // zeros step to the negative number nearest zero.
    let negative = bits >> 31;
    let stepped = bits.wrapping_add(2 * negative).wrapping_sub(1);
    let stepped = if bits << 1 == 0 { 0x8000_0001 } else { stepped };
    // NaN and -infinity are their own next_down.
    if x.is_nan() || x == f32::NEG_INFINITY {
        x
    } else {
        f32::from_bits(stepped)
    }
}
