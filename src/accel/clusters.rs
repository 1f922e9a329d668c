//! Compact clusters of spheres: the first step of the build of a big scene.
//!
//! A binned SAH build passes over every sphere once for each level of the tree, about 21
//! levels at 10^7 spheres. The mini-tree build (Ganestam et al., "Bonsai: rapid bounding
//! volume hierarchy generation using mini trees", JCGT 2015) first groups the spheres into
//! compact clusters of a few hundred, in a few passes; then the tree over the clusters' boxes
//! and the tree of each cluster are binned SAH builds, the first over a few hundred times
//! fewer items than there are spheres, the second over spheres that stay in the cache.
//!
//! The clusters are the cells of an octree over the centres' bounds, each cell cut until it
//! holds at most the most a cluster may: the spheres are sorted by the Morton code of their
//! centre (10 bits an axis), most significant digits first, up to [`DIGIT_BITS`] bits at a
//! time, and a run of codes that share a prefix is a cell. A cell is sorted further only while
//! it holds too many spheres, so most of the code is never looked at. A cell of too many
//! spheres that share their whole code (a dense clump, or a far outlier that stretched the
//! grid) is coded afresh over its own centres' bounds, and so on until it parts; spheres whose
//! centres are all the same point are cut into runs in their scene order.
//!
//! Every step is a stable counting sort of keys that hold the sphere's index, so the clusters
//! are the same on any number of threads.

use glam::DVec3;
use rayon::prelude::*;

use super::Aabb;
use crate::memory::with_mapped_capacity;
use crate::scene::Sphere;

/// Bits of each axis's coordinate in a Morton code (30 bits in all, above the sphere's index
/// in a 64-bit key).
const AXIS_BITS: u32 = 10;
const CODE_BITS: u32 = 3 * AXIS_BITS;
/// The most code bits one sorting pass orders by: 256 buckets.
const DIGIT_BITS: u32 = 8;
/// Below this many spheres a cell is sorted on the current thread.
const PARALLEL_CELL: usize = 1 << 14;
/// How many times over a cell and the cells cut from it may be coded afresh (see
/// [`Cutter::recode`]); past that, they are cut into runs. Each time parts spheres 1024 times
/// closer than the last, so this is only reached by contrived scenes (such as centres at powers
/// of two), and it bounds the recursion.
const RECODES: u32 = 8;

/// The spheres' indices grouped into clusters of at most `most` spheres: the indices in cluster
/// order, and where each cluster ends in them.
pub(super) fn clusters(spheres: &[Sphere], most: usize) -> (Vec<u32>, Vec<usize>) {
    assert!(most >= 1, "a cluster holds at least one sphere");
    let centres = spheres
        .par_iter()
        .map(|sphere| Aabb::point(sphere.center))
        .reduce(Aabb::empty, Aabb::union);
    let quantize = Quantize::new(&centres);
    // A key is a sphere's code above its index: sorting keys sorts by code, and the scene's
    // order settles ties.
    let mut keys = with_mapped_capacity(spheres.len());
    spheres
        .par_iter()
        .enumerate()
        .map(|(i, sphere)| key(quantize.code(sphere.center), i as u32))
        .collect_into_vec(&mut keys);
    // Scratch space, written before it is read; filled in parallel, as its pages are mapped.
    let mut spare = with_mapped_capacity(keys.len());
    rayon::iter::repeat_n(0, keys.len()).collect_into_vec(&mut spare);
    let mut ends = Vec::new();
    let cutter = Cutter { spheres, most };
    cutter.cut(
        &mut keys, &mut spare, CODE_BITS, RECODES, true, 0, &mut ends,
    );
    let mut in_clusters = with_mapped_capacity(keys.len());
    keys.into_par_iter()
        .map(sphere_of)
        .collect_into_vec(&mut in_clusters);
    (in_clusters, ends)
}

fn key(code: u64, sphere: u32) -> u64 {
    code << 32 | u64::from(sphere)
}

fn sphere_of(key: u64) -> u32 {
    key as u32
}

struct Cutter<'a> {
    spheres: &'a [Sphere],
    most: usize,
}

impl Cutter<'_> {
    /// Cuts the cell in `cell`, whose keys are sorted on the code bits above their lowest
    /// `bits`, into clusters, appending where each ends (`at` is where the cell starts), with
    /// `recodes` left. The cell ends up in `cell` if `in_cell`, else in `spare`, scratch space
    /// of the same length.
    #[allow(clippy::too_many_arguments)]
    fn cut(
        &self,
        cell: &mut [u64],
        spare: &mut [u64],
        bits: u32,
        recodes: u32,
        in_cell: bool,
        at: usize,
        ends: &mut Vec<usize>,
    ) {
        if cell.len() <= self.most {
            self.runs(cell, spare, in_cell, at, ends);
            return;
        }
        if bits == 0 {
            self.recode(cell, spare, recodes, in_cell, at, ends);
            return;
        }
        // Enough bits to part the cell into pieces of about `most` (were the centres spread in
        // three dimensions), so that clusters are not much smaller than they may be.
        let wanted = (cell.len() / self.most)
            .next_power_of_two()
            .trailing_zeros()
            .clamp(1, DIGIT_BITS);
        let digit_bits = bits.min(wanted);
        let shift = 32 + bits - digit_bits;
        let mask = (1 << digit_bits) - 1;
        let digit = |key: u64| ((key >> shift) & mask) as usize;
        let mut next = [0usize; 1 << DIGIT_BITS];
        for &key in cell.iter() {
            next[digit(key)] += 1;
        }
        let mut sum = 0;
        for start in next.iter_mut() {
            (*start, sum) = (sum, sum + *start);
        }
        for &key in cell.iter() {
            let slot = &mut next[digit(key)];
            spare[*slot] = key;
            *slot += 1;
        }
        // The sub-cells, now in `spare` (`next` holds where each ends), each cut in turn, in
        // parallel while they are large.
        let mut pieces = Vec::new();
        let (mut cell_rest, mut spare_rest, mut begin) = (cell, spare, 0);
        for &end in &next[..1 << digit_bits] {
            let (sub_cell, rest) = std::mem::take(&mut cell_rest).split_at_mut(end - begin);
            let (sub_spare, spare_tail) = std::mem::take(&mut spare_rest).split_at_mut(end - begin);
            if end > begin {
                pieces.push((sub_spare, sub_cell, at + begin));
            }
            (cell_rest, spare_rest, begin) = (rest, spare_tail, end);
        }
        let bits = bits - digit_bits;
        if pieces
            .iter()
            .any(|(sorted, ..)| sorted.len() >= PARALLEL_CELL)
        {
            let parts: Vec<Vec<usize>> = pieces
                .into_par_iter()
                .map(|(sorted, other, at)| {
                    let mut ends = Vec::new();
                    self.cut(sorted, other, bits, recodes, !in_cell, at, &mut ends);
                    ends
                })
                .collect();
            ends.extend(parts.into_iter().flatten());
        } else {
            for (sorted, other, at) in pieces {
                self.cut(sorted, other, bits, recodes, !in_cell, at, ends);
            }
        }
    }

    /// A cell of too many spheres with one code: coded afresh over its own centres' bounds and
    /// cut again, or, if those centres are all one point or no recode is left, cut into runs of
    /// at most `most`.
    fn recode(
        &self,
        cell: &mut [u64],
        spare: &mut [u64],
        recodes: u32,
        in_cell: bool,
        at: usize,
        ends: &mut Vec<usize>,
    ) {
        let centre = |key: u64| self.spheres[sphere_of(key) as usize].center;
        let bounds = cell.iter().fold(Aabb::empty(), |bounds, &key| {
            bounds.union(Aabb::point(centre(key)))
        });
        if bounds.min == bounds.max || recodes == 0 {
            self.runs(cell, spare, in_cell, at, ends);
            return;
        }
        // The lowest and the highest centre along an axis on which they differ land in the
        // grid's first and last cells, so the cell parts.
        let quantize = Quantize::new(&bounds);
        for key in cell.iter_mut() {
            *key = self::key(quantize.code(centre(*key)), sphere_of(*key));
        }
        // Sorted on no bits yet: cut as a whole cell.
        self.cut(cell, spare, CODE_BITS, recodes - 1, in_cell, at, ends);
    }

    /// The cell, put where [`Cutter::cut`] promises it, as clusters of `most` spheres in the
    /// order it is in (one, if it holds no more).
    fn runs(
        &self,
        cell: &[u64],
        spare: &mut [u64],
        in_cell: bool,
        at: usize,
        ends: &mut Vec<usize>,
    ) {
        if !in_cell {
            spare.copy_from_slice(cell);
        }
        let (len, most) = (cell.len(), self.most);
        ends.extend((1..=len.div_ceil(most)).map(|k| at + (k * most).min(len)));
    }
}

/// Maps a centre to its cell of a 2^10-per-axis grid over some centres' bounds, and that to its
/// Morton code.
struct Quantize {
    min: DVec3,
    scale: DVec3,
}

impl Quantize {
    fn new(centres: &Aabb) -> Quantize {
        let (min, max) = (centres.min.as_dvec3(), centres.max.as_dvec3());
        let cells = f64::from((1u32 << AXIS_BITS) - 1);
        let extent = max - min;
        // An axis on which every centre is the same has one cell.
        let scale = DVec3::select(extent.cmpgt(DVec3::ZERO), cells / extent, DVec3::ZERO);
        Quantize { min, scale }
    }

    fn code(&self, centre: glam::Vec3) -> u64 {
        // In f64, where no f32 centre's offset overflows; `as` saturates (and maps NaN to 0).
        let cell = ((centre.as_dvec3() - self.min) * self.scale)
            .to_array()
            .map(|c| c as u32);
        spread(cell[0]) | spread(cell[1]) << 1 | spread(cell[2]) << 2
    }
}

/// The low 10 bits of `x` moved to every third bit (bit i to bit 3i).
fn spread(x: u32) -> u64 {
    let mut x = u64::from(x.min((1 << AXIS_BITS) - 1));
    x = (x | x << 16) & 0x0300_00ff;
    x = (x | x << 8) & 0x0300_f00f;
    x = (x | x << 4) & 0x030c_30c3;
    x = (x | x << 2) & 0x0924_9249;
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::random::random_scene;

    /// Every sphere once, in clusters of one to `most` spheres; duplicates (here half the
    /// scene on one centre) are cut into runs.
    #[test]
    fn clusters_hold_every_sphere_once_and_at_most_the_most() {
        let mut spheres = random_scene(3, 5000, 320, 180, 1).spheres;
        let first = spheres[1];
        spheres.extend(std::iter::repeat_n(first, 5000));
        for most in [1, 7, 64, 20_000] {
            let (order, ends) = clusters(&spheres, most);
            let mut sorted = order.clone();
            sorted.sort_unstable();
            assert!(
                sorted.into_iter().eq(0..spheres.len() as u32),
                "most {most}"
            );
            assert_eq!(ends.last(), Some(&spheres.len()));
            let mut start = 0;
            for &end in &ends {
                assert!((1..=most).contains(&(end - start)), "most {most}");
                start = end;
            }
            if most == 64 {
                assert!(ends.len() < spheres.len() / 8, "{} clusters", ends.len());
            }
        }
    }

    #[test]
    fn spread_moves_each_bit_to_every_third() {
        for bit in 0..AXIS_BITS {
            assert_eq!(spread(1 << bit), 1 << (3 * bit), "bit {bit}");
        }
        assert_eq!(spread(0b11_1111_1111), 0o1111111111);
        // Beyond the grid: the last cell.
        assert_eq!(spread(u32::MAX), spread(1023));
    }
}
