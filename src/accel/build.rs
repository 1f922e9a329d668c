//! The binned SAH builder.
//!
//! Each node's spheres are binned by their box centres into `bins` equal slices of the centres'
//! bounds along the axis on which those spread widest (as many slices as spheres when they are
//! fewer); the split plane is the bin boundary of least SAH cost (`area(left) * count(left) +
//! area(right) * count(right)`). A node of at most `max_leaf` spheres is a leaf; a larger
//! one is always split, in the middle of its range when every centre is the same point and no
//! plane can separate them, so no leaf ever holds more than `max_leaf`.
//!
//! The spheres' boxes and indices are partitioned in place, so every subtree (of a cluster's
//! tree, when there are clusters) owns a contiguous range of [`Bvh::order`]. Subtrees of a
//! few thousand spheres and more are built in parallel (`rayon::join`), each into its own node
//! list ([`Part`]); one final pass lays the parts out in depth-first order, which is exactly
//! the order a single-threaded build produces. Nothing the tree depends on is decided by
//! scheduling (binning sums are exact: min, max and integer counts), so the bytes are the same
//! on any number of threads.
//!
//! From [`BuildOptions::clusters_from`] spheres up, the spheres are first grouped into compact
//! clusters ([`clusters`]); each cluster's own tree is built as above, the clusters in
//! parallel, then the tree over the clusters' boxes (a cluster a leaf), each leaf replaced by
//! its cluster's tree. Both are the same binned SAH splits, so the tree costs about the same
//! (SAH cost within 0.01% on fields of 10^6 and 10^7 spheres) and the passes over every sphere
//! are a cluster's few levels, not the whole tree's 20 or so.

use glam::{Vec3, Vec3A};
use rayon::prelude::*;

use super::clusters;
use super::{padded_boxes, Aabb, BuildOptions, Bvh, Node, MAX_BINS, MAX_DEPTH};
use crate::memory::with_mapped_capacity;
use crate::scene::Sphere;

/// Below this many spheres a subtree is built on the current thread: a fork costs more than it
/// saves.
const PARALLEL_SUBTREE: usize = 4096;
/// From this many spheres up, a pass over a node's spheres (binning; the bounds of the root
/// and of a halved node) is itself split across threads, in chunks of [`PASS_CHUNK`].
const PARALLEL_PASS: usize = 1 << 16;
const PASS_CHUNK: usize = 1 << 14;

/// A node of a tree not yet laid out, as a stand-in for a slot that is filled later.
const UNFILLED: Node = Node {
    min: Vec3::ZERO,
    first: 0,
    max: Vec3::ZERO,
    count: 0,
};

/// The depth from which nodes are halved rather than split by the SAH: halving 2^32 spheres
/// takes 32 more levels, so no tree is deeper than `MAX_DEPTH`.
const SAH_DEPTH: usize = MAX_DEPTH - 32;
/// The depth within a cluster's tree from which its nodes are halved (see
/// [`build_clustered`]); no cluster of a real scene comes near it.
const CLUSTER_SAH_DEPTH: usize = SAH_DEPTH / 2;

/// The tree, and `record(i)` for each sphere `i` in the tree's order (see
/// [`Bvh::build_with_records`]).
pub(super) fn build<R: Copy + Default + Send + Sync>(
    spheres: &[Sphere],
    origins: &Aabb,
    options: &BuildOptions,
    record: impl Fn(u32) -> R + Sync,
) -> (Bvh, Vec<R>) {
    assert!(
        options.max_leaf >= 1,
        "BuildOptions::max_leaf must be at least 1"
    );
    assert!(
        options.cluster_size >= 1,
        "BuildOptions::cluster_size must be at least 1"
    );
    assert!(
        (2..=MAX_BINS).contains(&options.bins),
        "BuildOptions::bins must be in 2..={MAX_BINS}, not {}",
        options.bins
    );
    let count = u32::try_from(spheres.len()).expect("fewer than 2^32 spheres");
    if spheres.is_empty() {
        let empty = Bvh {
            nodes: Vec::new(),
            order: Vec::new(),
        };
        return (empty, Vec::new());
    }
    let builder = Builder {
        max_leaf: options.max_leaf as usize,
        bins: options.bins,
        sah_depth: SAH_DEPTH,
    };
    let (part, order, records) = if spheres.len() >= options.clusters_from {
        let most = options.cluster_size as usize;
        build_clustered(spheres, origins, &builder, most, &record)
    } else {
        let mut order: Vec<u32> = (0..count).into_par_iter().collect();
        let mut boxes: Vec<Box3> = padded_boxes(spheres, None, origins);
        let part = builder.build_root(&mut boxes, &mut order);
        let mut records = with_mapped_capacity(order.len());
        order
            .par_iter()
            .map(|&sphere| record(sphere))
            .collect_into_vec(&mut records);
        (part, order, records)
    };
    // The tree's memory, mapped and filled with stand-ins in parallel, as its nodes are then
    // written.
    let mut nodes = with_mapped_capacity(part.node_count());
    (0..part.node_count())
        .into_par_iter()
        .map(|_| UNFILLED)
        .collect_into_vec(&mut nodes);
    let (root, rest) = nodes.split_first_mut().expect("a tree has a root");
    part.lay_out(root, rest, 1);
    (Bvh { nodes, order }, records)
}

/// The mini-tree build (see [`clusters`]): the spheres grouped into clusters of at most `most`,
/// a tree over the clusters' boxes with one cluster a leaf, and in place of each such leaf
/// the tree of its cluster's spheres. With the spheres' order and their records.
///
/// Each cluster is a task of its own, first: its spheres' boxes, read from the scene into the
/// task's own small buffer, its tree, then its records, made from spheres the task has just
/// read (a cluster's 512 are 20 KB). The scene's spheres are read from memory once, in cluster
/// order, and no block the size of the scene's boxes is made. The tree over the clusters comes
/// after, from their extents; the spheres stay in cluster order, each cluster's own leaves
/// pointing into its range. A cluster's tree is split by the SAH to [`CLUSTER_SAH_DEPTH`] and
/// the tree over the clusters to what that leaves of `MAX_DEPTH`, then each is halved, so the
/// whole stays within `MAX_DEPTH`.
fn build_clustered<R: Copy + Default + Send + Sync>(
    spheres: &[Sphere],
    origins: &Aabb,
    builder: &Builder,
    most: usize,
    record: &(impl Fn(u32) -> R + Sync),
) -> (Part, Vec<u32>, Vec<R>) {
    // Every record is written by its cluster's task; the block is filled first so that the
    // tasks can be handed its parts. Its pages are mapped and filled beside the clustering,
    // whose first passes leave a thread idle.
    let ((mut order, ends), mut records) = rayon::join(
        || clusters::clusters(spheres, most),
        || {
            let mut records = with_mapped_capacity(spheres.len());
            rayon::iter::repeat_n(R::default(), spheres.len()).collect_into_vec(&mut records);
            records
        },
    );
    let mut tasks = Vec::with_capacity(ends.len());
    let (mut ids_rest, mut records_rest, mut begin) = (order.as_mut_slice(), &mut records[..], 0);
    for &end in &ends {
        let (ids, ids_tail) = std::mem::take(&mut ids_rest).split_at_mut(end - begin);
        let (cluster_records, records_tail) =
            std::mem::take(&mut records_rest).split_at_mut(end - begin);
        tasks.push((index(begin), ids, cluster_records));
        (ids_rest, records_rest, begin) = (ids_tail, records_tail, end);
    }
    let cluster_builder = Builder {
        sah_depth: CLUSTER_SAH_DEPTH,
        ..*builder
    };
    let clusters: Vec<(Part, Extent)> = tasks
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new(), Bins::new(builder.bins)),
            |(boxes, bin_of, bins), (begin, ids, cluster_records)| {
                boxes.clear();
                super::append_padded_boxes(spheres, ids, origins, boxes);
                bin_of.resize(ids.len(), 0);
                let extent = Extent::of(boxes);
                let cluster = NodeSpheres {
                    boxes,
                    indices: &mut *ids,
                    bin_of: &mut bin_of[..],
                    begin,
                    extent,
                };
                let tree = if cluster.len() >= PARALLEL_SUBTREE {
                    cluster_builder.build_part(0, cluster)
                } else {
                    cluster_builder.subtree(0, cluster, bins)
                };
                for (slot, &sphere) in cluster_records.iter_mut().zip(ids.iter()) {
                    *slot = record(sphere);
                }
                (tree, extent)
            },
        )
        .collect();
    let (trees, extents): (Vec<Part>, Vec<Extent>) = clusters.into_iter().unzip();
    // The tree over the clusters, halved from the depth that leaves the deepest cluster's
    // tree (split to CLUSTER_SAH_DEPTH, then halved down to single spheres) within MAX_DEPTH.
    let halvings = |count: usize| count.next_power_of_two().trailing_zeros() as usize;
    let top_builder = Builder {
        max_leaf: 1,
        bins: builder.bins,
        sah_depth: MAX_DEPTH
            .saturating_sub(CLUSTER_SAH_DEPTH + halvings(most) + halvings(ends.len())),
    };
    let mut cluster_boxes: Vec<Box3> = extents.iter().map(|e| e.bounds).collect();
    let mut top_order: Vec<u32> = (0..index(ends.len())).collect();
    let top = top_builder.build_root(&mut cluster_boxes, &mut top_order);
    let mut trees: Vec<Option<Part>> = trees.into_iter().map(Some).collect();
    let mut in_top_order = top_order
        .iter()
        .map(|&cluster| trees[cluster as usize].take().expect("each cluster once"));
    (top.graft(&mut in_top_order), order, records)
}

/// A box in SIMD lanes, for the builder's inner loops. Aligned to its 32 bytes: two to a cache
/// line.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
struct Box3 {
    min: Vec3A,
    max: Vec3A,
}

impl Box3 {
    const EMPTY: Box3 = Box3 {
        min: Vec3A::INFINITY,
        max: Vec3A::NEG_INFINITY,
    };

    fn union(self, other: Box3) -> Box3 {
        Box3 {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    fn grow(&mut self, point: Vec3A) {
        self.min = self.min.min(point);
        self.max = self.max.max(point);
    }

    fn centre(&self) -> Vec3A {
        0.5 * (self.min + self.max)
    }

    /// The surface area of a box that is not empty.
    fn area(&self) -> f32 {
        let e = self.max - self.min;
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }
}

impl From<Aabb> for Box3 {
    fn from(b: Aabb) -> Box3 {
        Box3 {
            min: b.min.into(),
            max: b.max.into(),
        }
    }
}

impl From<Box3> for Aabb {
    fn from(b: Box3) -> Aabb {
        Aabb {
            min: b.min.into(),
            max: b.max.into(),
        }
    }
}

/// What a node needs to know of its spheres before splitting them: the union of their boxes
/// (the node's box) and the bounds of their centres (where the bins go).
#[derive(Debug, Clone, Copy)]
struct Extent {
    bounds: Box3,
    centres: Box3,
}

impl Extent {
    const EMPTY: Extent = Extent {
        bounds: Box3::EMPTY,
        centres: Box3::EMPTY,
    };

    fn add(&mut self, sphere: &Box3) {
        self.bounds = self.bounds.union(*sphere);
        self.centres.grow(sphere.centre());
    }

    fn union(self, other: Extent) -> Extent {
        Extent {
            bounds: self.bounds.union(other.bounds),
            centres: self.centres.union(other.centres),
        }
    }

    fn of(boxes: &[Box3]) -> Extent {
        let mut extent = Extent::EMPTY;
        // Nothing to note of each sphere: a slice of `()`, which takes no memory.
        pass(
            boxes,
            &mut vec![(); boxes.len()],
            &mut extent,
            |extent, chunk, _| chunk.iter().for_each(|b| extent.add(b)),
            || Extent::EMPTY,
            Extent::union,
        );
        extent
    }
}

/// One pass over `boxes` that `visit`s them into `result`, which must start as `empty()`,
/// with `notes`, one for each sphere, for the visit to write. Large nodes are split across
/// threads: chunks are visited into fresh `empty()` values and combined with `merge`, which
/// must be exact (min, max, integer sums) so that how the chunks are combined cannot change
/// the result.
fn pass<T: Send, N: Send>(
    boxes: &[Box3],
    notes: &mut [N],
    result: &mut T,
    visit: impl Fn(&mut T, &[Box3], &mut [N]) + Sync,
    empty: impl Fn() -> T + Sync,
    merge: impl Fn(T, T) -> T + Sync,
) {
    debug_assert_eq!(boxes.len(), notes.len());
    if boxes.len() < PARALLEL_PASS {
        visit(result, boxes, notes);
    } else {
        *result = boxes
            .par_chunks(PASS_CHUNK)
            .zip(notes.par_chunks_mut(PASS_CHUNK))
            .map(|(chunk, notes)| {
                let mut part = empty();
                visit(&mut part, chunk, notes);
                part
            })
            .reduce(&empty, &merge);
    }
}

/// Maps box centres to bins: `bins` equal slices of the centres' bounds along one axis.
#[derive(Debug, Clone, Copy)]
struct Binning {
    axis: usize,
    origin: f32,
    /// Bins per unit length.
    scale: f32,
    /// The last bin's index, as an f32.
    last: f32,
}

impl Binning {
    /// The binning along the axis on which the centres spread widest (the lower axis of equal
    /// ones), or `None` when they are all one point. An axis whose spread overflows f32 (a
    /// centre near `f32::MAX`) cannot be binned, so it is passed over for the others.
    fn new(centres: &Box3, bins: u32) -> Option<Binning> {
        let extent = centres.max - centres.min;
        let binnable = |axis: usize| extent[axis] > 0.0 && extent[axis].is_finite();
        let axis = (0..3)
            .filter(|&axis| binnable(axis))
            .reduce(|widest, axis| {
                if extent[axis] > extent[widest] {
                    axis
                } else {
                    widest
                }
            })?;
        Some(Binning {
            axis,
            origin: centres.min[axis],
            scale: bins as f32 / extent[axis],
            last: (bins - 1) as f32,
        })
    }

    /// The bin of a sphere's box centre: clamped to the bins in f32 (`max` first, which turns
    /// a NaN from `0 * inf`, when the extent is tiny, into 0; the top face goes in the last
    /// bin), then truncated.
    fn bin<const AXIS: usize>(&self, sphere: &Box3) -> usize {
        let slot = self.offset::<AXIS>(sphere).max(0.0).min(self.last);
        // Already in 0..MAX_BINS, so the conversion's guards for negative and huge values cannot
        // fire (through i32 they are fewer than through usize); the mask tells the compiler
        // so, which drops the bounds checks of the binning loop.
        slot as i32 as usize & (MAX_BINS as usize - 1)
    }

    /// The centre's distance from the origin along `AXIS`, which must be [`Binning::axis`], in
    /// bins. (The centre is the one [`Extent::add`] bounds, so binning computes it once for
    /// both.) The axis is a constant so that a loop over spheres chooses it once (see
    /// [`Bins::add`]).
    fn offset<const AXIS: usize>(&self, sphere: &Box3) -> f32 {
        debug_assert_eq!(AXIS, self.axis);
        (sphere.centre()[AXIS] - self.origin) * self.scale
    }
}

/// One bin: what [`Extent`] knows of the spheres whose centre falls in it, and their number.
/// A side of a split plane is a run of bins, so the sides' extents come from the bins, with
/// no pass over the spheres after partitioning them.
#[derive(Debug, Clone, Copy)]
struct Bin {
    extent: Extent,
    count: u32,
}

impl Bin {
    const EMPTY: Bin = Bin {
        extent: Extent::EMPTY,
        count: 0,
    };
}

/// The bins of a node. One is reused for every node of a subtree: clearing `used` bins costs
/// far less than making a new one for each of a million nodes.
#[derive(Clone)]
struct Bins {
    bins: [Bin; MAX_BINS as usize],
    used: usize,
}

impl Bins {
    fn new(used: u32) -> Box<Bins> {
        Box::new(Bins {
            bins: [Bin::EMPTY; MAX_BINS as usize],
            used: used as usize,
        })
    }

    /// Empties the first `used` bins, the ones the next node bins into.
    fn clear(&mut self, used: usize) {
        self.used = used;
        self.bins[..used].fill(Bin::EMPTY);
    }

    /// Adds the spheres of `boxes` to their bins, noting each one's bin in `bin_of`.
    fn add(&mut self, boxes: &[Box3], bin_of: &mut [u8], binning: &Binning) {
        match binning.axis {
            0 => self.add_along::<0>(boxes, bin_of, binning),
            1 => self.add_along::<1>(boxes, bin_of, binning),
            _ => self.add_along::<2>(boxes, bin_of, binning),
        }
    }

    /// [`Bins::add`] along `AXIS`, the binning's axis: a loop of its own for each axis, which
    /// keeps the choice of the centre's coordinate out of it.
    fn add_along<const AXIS: usize>(
        &mut self,
        boxes: &[Box3],
        bin_of: &mut [u8],
        binning: &Binning,
    ) {
        for (b, noted) in boxes.iter().zip(bin_of) {
            let index = binning.bin::<AXIS>(b);
            *noted = index as u8;
            let bin = &mut self.bins[index];
            bin.extent.add(b);
            bin.count += 1;
        }
    }

    fn merge(mut self: Box<Bins>, other: Box<Bins>) -> Box<Bins> {
        let used = self.used;
        for (bin, other) in self.bins[..used].iter_mut().zip(&other.bins) {
            bin.extent = bin.extent.union(other.extent);
            bin.count += other.count;
        }
        self
    }
}

struct Builder {
    max_leaf: usize,
    bins: u32,
    /// The depth from which nodes are halved rather than split by the SAH.
    sah_depth: usize,
}

/// A subtree built on one thread, or a fork whose two halves were built in parallel.
enum Part {
    /// Nodes in depth-first order, `nodes[0]` the subtree's root; child indices are local.
    Subtree(Vec<Node>),
    Fork {
        bounds: Aabb,
        children: Box<(Part, Part)>,
    },
}

impl Part {
    fn node_count(&self) -> usize {
        match self {
            Part::Subtree(nodes) => nodes.len(),
            Part::Fork { children, .. } => 1 + children.0.node_count() + children.1.node_count(),
        }
    }

    /// This tree over clusters with each leaf, depth first, replaced by the next of `subtrees`.
    fn graft(self, subtrees: &mut impl Iterator<Item = Part>) -> Part {
        match self {
            Part::Subtree(nodes) => Part::graft_nodes(&nodes, 0, subtrees),
            Part::Fork { bounds, children } => {
                let (left, right) = *children;
                let left = left.graft(subtrees);
                let right = right.graft(subtrees);
                Part::Fork {
                    bounds,
                    children: Box::new((left, right)),
                }
            }
        }
    }

    fn graft_nodes(nodes: &[Node], i: usize, subtrees: &mut impl Iterator<Item = Part>) -> Part {
        let node = nodes[i];
        if node.is_leaf() {
            return subtrees.next().expect("a subtree for each leaf");
        }
        let first = node.first as usize;
        let left = Part::graft_nodes(nodes, first, subtrees);
        let right = Part::graft_nodes(nodes, first + 1, subtrees);
        Part::Fork {
            bounds: node.bounds(),
            children: Box::new((left, right)),
        }
    }

    /// Writes this part's root to `root` and its other nodes, depth first, to `rest`, which
    /// has room for exactly those and lies at index `at` of the whole tree; child indices are
    /// moved to where the nodes land. A fork's halves are written in parallel: at 10^7 spheres
    /// the tree is over 100 MB, and one thread writing it left the other idle.
    fn lay_out(self, root: &mut Node, rest: &mut [Node], at: u32) {
        match self {
            Part::Subtree(subtree) => {
                // Local index i >= 1 lands at at + i - 1; the local root (0) at `root`.
                let offset = at - 1;
                let relocated = |mut node: Node| {
                    if !node.is_leaf() {
                        node.first += offset;
                    }
                    node
                };
                let (local_root, local_rest) = subtree.split_first().expect("a subtree has a root");
                *root = relocated(*local_root);
                for (slot, &node) in rest.iter_mut().zip(local_rest) {
                    *slot = relocated(node);
                }
            }
            Part::Fork { bounds, children } => {
                *root = Node::interior(bounds, at);
                let (left, right) = *children;
                let (pair, rest) = rest.split_at_mut(2);
                let (left_root, right_root) = pair.split_at_mut(1);
                let left_rest_count = left.node_count() - 1;
                let (left_rest, right_rest) = rest.split_at_mut(left_rest_count);
                let (left_at, right_at) = (at + 2, at + 2 + index(left_rest_count));
                rayon::join(
                    || left.lay_out(&mut left_root[0], left_rest, left_at),
                    || right.lay_out(&mut right_root[0], right_rest, right_at),
                );
            }
        }
    }
}

fn index(i: usize) -> u32 {
    u32::try_from(i).expect("fewer than 2^32 nodes")
}

/// A node's spheres: their boxes and indices (permuted together), where they start in the
/// final order, and their extent.
struct NodeSpheres<'a> {
    boxes: &'a mut [Box3],
    indices: &'a mut [u32],
    /// Scratch space: each sphere's bin in its node's binning, which [`Builder::split`] notes
    /// as it bins them and partitions them by.
    bin_of: &'a mut [u8],
    begin: u32,
    extent: Extent,
}

/// The two children's spheres.
type Halves<'a> = (NodeSpheres<'a>, NodeSpheres<'a>);

impl<'a> NodeSpheres<'a> {
    fn len(&self) -> usize {
        self.boxes.len()
    }

    fn bounds(&self) -> Aabb {
        self.extent.bounds.into()
    }

    fn leaf(&self) -> Node {
        Node::leaf(self.bounds(), self.begin, index(self.len()))
    }

    /// The first `mid` spheres and the rest, with their extents.
    fn split_at(
        self,
        mid: usize,
        left: Extent,
        right: Extent,
    ) -> (NodeSpheres<'a>, NodeSpheres<'a>) {
        let (left_boxes, right_boxes) = self.boxes.split_at_mut(mid);
        let (left_indices, right_indices) = self.indices.split_at_mut(mid);
        let (left_bins, right_bins) = self.bin_of.split_at_mut(mid);
        (
            NodeSpheres {
                boxes: left_boxes,
                indices: left_indices,
                bin_of: left_bins,
                begin: self.begin,
                extent: left,
            },
            NodeSpheres {
                boxes: right_boxes,
                indices: right_indices,
                bin_of: right_bins,
                begin: self.begin + index(mid),
                extent: right,
            },
        )
    }
}

impl Builder {
    /// The tree over `boxes`, whose spheres' indices `indices` holds, from the root.
    fn build_root(&self, boxes: &mut [Box3], indices: &mut [u32]) -> Part {
        let mut bin_of = vec![0; boxes.len()];
        let extent = Extent::of(boxes);
        self.build_part(
            0,
            NodeSpheres {
                boxes,
                indices,
                bin_of: &mut bin_of,
                begin: 0,
                extent,
            },
        )
    }

    /// The subtree over `spheres`, forking while it is large.
    fn build_part(&self, depth: usize, spheres: NodeSpheres<'_>) -> Part {
        if spheres.len() < PARALLEL_SUBTREE {
            return self.subtree(depth, spheres, &mut Bins::new(self.bins));
        }
        let bounds = spheres.bounds();
        match self.split(depth, spheres, &mut Bins::new(self.bins)) {
            Err(leaf) => Part::Subtree(vec![leaf.leaf()]),
            Ok((left, right)) => Part::Fork {
                bounds,
                children: Box::new(rayon::join(
                    || self.build_part(depth + 1, left),
                    || self.build_part(depth + 1, right),
                )),
            },
        }
    }

    /// The subtree over `spheres`, built on this thread.
    fn subtree(&self, depth: usize, spheres: NodeSpheres<'_>, bins: &mut Box<Bins>) -> Part {
        // Room for the nodes of most trees at once (about 0.35 a sphere with leaves of up to
        // 8), rather than the doublings of a vector grown node by node.
        let mut nodes = Vec::with_capacity(spheres.len() / 2 + 1);
        nodes.push(UNFILLED);
        self.build_subtree(depth, spheres, bins, &mut nodes, 0);
        Part::Subtree(nodes)
    }

    /// Builds the subtree over `spheres` into `nodes`, its root at `slot`, children as appended
    /// pairs, depth first.
    fn build_subtree(
        &self,
        depth: usize,
        spheres: NodeSpheres<'_>,
        bins: &mut Box<Bins>,
        nodes: &mut Vec<Node>,
        slot: usize,
    ) {
        let bounds = spheres.bounds();
        match self.split(depth, spheres, bins) {
            Err(leaf) => nodes[slot] = leaf.leaf(),
            Ok((left, right)) => {
                let pair = nodes.len();
                nodes[slot] = Node::interior(bounds, index(pair));
                nodes.extend([UNFILLED; 2]);
                self.build_subtree(depth + 1, left, bins, nodes, pair);
                self.build_subtree(depth + 1, right, bins, nodes, pair + 1);
            }
        }
    }

    /// Partitions the spheres of a node at `depth` into two non-empty halves, or gives them
    /// back as a leaf. `bins` is scratch space.
    // The leaf's spheres are handed back as they came, a few slices and their extent, on the
    // stack: boxing them would allocate once a leaf.
    #[allow(clippy::result_large_err)]
    fn split<'a>(
        &self,
        depth: usize,
        spheres: NodeSpheres<'a>,
        bins: &mut Box<Bins>,
    ) -> Result<Halves<'a>, NodeSpheres<'a>> {
        if spheres.len() <= self.max_leaf {
            return Err(spheres);
        }
        // Past SAH_DEPTH (a pathological layout, such as sizes growing geometrically, where
        // each plane cuts off a few spheres) the range is halved, so the tree stays within the
        // traversal stacks' MAX_DEPTH whatever the scene.
        let split = if depth < self.sah_depth {
            self.best_split(spheres.boxes, spheres.bin_of, &spheres.extent, bins)
        } else {
            None
        };
        let (mid, left, right) = match split {
            Some(Split { bin, left, right }) => {
                let mid = partition(spheres.boxes, spheres.indices, spheres.bin_of, bin as u8);
                (mid, left, right)
            }
            None => {
                // Every centre is the same point (or no axis can be binned, or the tree is
                // deep already): halve the range to keep leaves bounded.
                let mid = spheres.len() / 2;
                let (front, back) = spheres.boxes.split_at(mid);
                (mid, Extent::of(front), Extent::of(back))
            }
        };
        Ok(spheres.split_at(mid, left, right))
    }

    /// The bin boundary of least SAH cost along the axis on which the centres spread widest,
    /// with the extents of its sides, or `None` when no axis can be binned; each sphere's bin
    /// is noted in `bin_of`. Ties go to the lower bin. (Binning all three axes, as this
    /// builder once did, costs three times the binning for trees that traced no faster on
    /// fields of 10^6 spheres; the widest axis is Wald's 2007 choice.)
    fn best_split(
        &self,
        boxes: &[Box3],
        bin_of: &mut [u8],
        extent: &Extent,
        bins: &mut Box<Bins>,
    ) -> Option<Split> {
        // A node of few spheres gets as many bins as spheres: more could only be empty.
        let used = self.bins.min(index(boxes.len()));
        let binning = Binning::new(&extent.centres, used)?;
        bins.clear(used as usize);
        pass(
            boxes,
            bin_of,
            bins,
            |bins, chunk, bin_of| bins.add(chunk, bin_of, &binning),
            || Bins::new(used),
            Bins::merge,
        );
        let used = used as usize;
        let bins = &bins.bins[..used];
        // right[i]: area and count of bins i.. (the right side of boundary i).
        let mut right = [(0.0f32, 0u32); MAX_BINS as usize];
        let (mut union, mut count) = (Box3::EMPTY, 0);
        for i in (1..used).rev() {
            union = union.union(bins[i].extent.bounds);
            count += bins[i].count;
            right[i] = (if count > 0 { union.area() } else { 0.0 }, count);
        }
        let mut best: Option<(f32, usize)> = None;
        let (mut union, mut count) = (Box3::EMPTY, 0);
        for i in 1..used {
            union = union.union(bins[i - 1].extent.bounds);
            count += bins[i - 1].count;
            let (right_area, right_count) = right[i];
            if count == 0 || right_count == 0 {
                continue;
            }
            let cost = union.area() * count as f32 + right_area * right_count as f32;
            if best.is_none_or(|(best_cost, _)| cost < best_cost) {
                best = Some((cost, i));
            }
        }
        let (_, bin) = best?;
        let extent = |bins: &[Bin]| {
            bins.iter()
                .fold(Extent::EMPTY, |e, bin| e.union(bin.extent))
        };
        Some(Split {
            bin,
            left: extent(&bins[..bin]),
            right: extent(&bins[bin..]),
        })
    }
}

/// A node's best split: the spheres of the bins below `bin` go left. With the extents of the
/// spheres on either side.
#[derive(Debug, Clone, Copy)]
struct Split {
    bin: usize,
    left: Extent,
    right: Extent,
}

/// The spheres [`partition`] scans at once at either end.
const BLOCK: usize = 64;

/// Moves the spheres whose bin (`bin_of`) is below `bin` to the front (boxes, indices and bins
/// together), returning how many there are. (The bins the binning noted, not the boxes, tell
/// where each sphere goes: one byte read a sphere, not a box and the arithmetic of its bin.)
///
/// Block partitioning (Edelkamp and Weiss's BlockQuicksort): a block at each end is scanned
/// without a branch on the outcome, which for a good split is a coin toss, noting the spheres
/// on the wrong side; then those of the two blocks are swapped pairwise, and a block all of
/// whose spheres are on their side is passed. Only misplaced spheres move, once each, and no
/// load waits on the store before it (the swap-everything Lomuto loop this replaced chained
/// every sphere through the store at its front boundary). What is left between the last blocks
/// goes through [`partition_tail`].
fn partition(boxes: &mut [Box3], indices: &mut [u32], bin_of: &mut [u8], bin: u8) -> usize {
    // Invariant: every sphere before `low` goes left, every one from `high` on goes right.
    let (mut low, mut high) = (0, boxes.len());
    // Offsets (into the block at `low`, and back from `high`) of misplaced spheres not yet
    // swapped: `wrong_low[done_low..found_low]`.
    let (mut wrong_low, mut found_low, mut done_low) = ([0u8; BLOCK], 0, 0);
    let (mut wrong_high, mut found_high, mut done_high) = ([0u8; BLOCK], 0, 0);
    while high - low > 2 * BLOCK {
        if done_low == found_low {
            (found_low, done_low) = (0, 0);
            for (offset, &sphere_bin) in bin_of[low..low + BLOCK].iter().enumerate() {
                wrong_low[found_low] = offset as u8;
                found_low += usize::from(sphere_bin >= bin);
            }
        }
        if done_high == found_high {
            (found_high, done_high) = (0, 0);
            for (offset, &sphere_bin) in bin_of[high - BLOCK..high].iter().rev().enumerate() {
                wrong_high[found_high] = offset as u8;
                found_high += usize::from(sphere_bin < bin);
            }
        }
        let pairs = (found_low - done_low).min(found_high - done_high);
        for k in 0..pairs {
            let a = low + usize::from(wrong_low[done_low + k]);
            let b = high - 1 - usize::from(wrong_high[done_high + k]);
            boxes.swap(a, b);
            indices.swap(a, b);
            bin_of.swap(a, b);
        }
        done_low += pairs;
        done_high += pairs;
        if done_low == found_low {
            low += BLOCK;
        }
        if done_high == found_high {
            high -= BLOCK;
        }
    }
    let tail = low..high;
    low + partition_tail(
        &mut boxes[tail.clone()],
        &mut indices[tail.clone()],
        &bin_of[tail],
        bin,
    )
}

/// The partition of at most `2 * BLOCK` spheres (what [`partition`] leaves between its last
/// blocks, and the whole of most nodes): where each sphere goes is noted in one pass without a
/// branch, then the spheres in front of the left side's end that go right are swapped with
/// those past it that go left, pair by pair. (The branch-free Lomuto loop this replaced read
/// back at its front boundary the box it had just stored there, a load the store could not be
/// forwarded to, which stalled it on every sphere.)
fn partition_tail(boxes: &mut [Box3], indices: &mut [u32], bin_of: &[u8], bin: u8) -> usize {
    const MOST: usize = 2 * BLOCK;
    debug_assert!(boxes.len() <= MOST);
    let mut left = [false; MOST];
    let mut count = 0;
    for (left, &sphere_bin) in left.iter_mut().zip(bin_of) {
        *left = sphere_bin < bin;
        count += usize::from(*left);
    }
    // The misplaced on either side of `count`, as many on each.
    let (mut in_front, mut found_front) = ([0u8; MOST], 0);
    for (at, &left) in left[..count].iter().enumerate() {
        in_front[found_front] = at as u8;
        found_front += usize::from(!left);
    }
    let (mut behind, mut found_behind) = ([0u8; MOST], 0);
    for (at, &left) in left[count..boxes.len()].iter().enumerate() {
        behind[found_behind] = (count + at) as u8;
        found_behind += usize::from(left);
    }
    debug_assert_eq!(found_front, found_behind);
    for (&a, &b) in in_front[..found_front].iter().zip(&behind[..found_behind]) {
        let (a, b) = (usize::from(a), usize::from(b));
        boxes.swap(a, b);
        indices.swap(a, b);
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::random::SplitMix64;

    /// The widest axis that can be binned: a centre near `f32::MAX` makes the centres' spread
    /// along x overflow (the box centre `0.5 * (min + max)` is infinite), and binning x would
    /// put every sphere in one bin; y and z can still split them.
    #[test]
    fn an_axis_whose_spread_overflows_is_passed_over() {
        let centres = |max: Vec3A| Box3 {
            min: Vec3A::ZERO,
            max,
        };
        let binning = Binning::new(&centres(Vec3A::new(f32::INFINITY, 100.0, 10.0)), 16)
            .expect("y and z can be binned");
        assert_eq!((binning.axis, binning.scale), (1, 0.16));
        let binning = Binning::new(&centres(Vec3A::new(f32::INFINITY, 0.0, 10.0)), 16)
            .expect("z can be binned");
        assert_eq!(binning.axis, 2);
        assert!(Binning::new(&centres(Vec3A::new(f32::INFINITY, 0.0, 0.0)), 16).is_none());
        assert!(Binning::new(&centres(Vec3A::ZERO), 16).is_none());
        // Equal spreads go to the lower axis.
        assert_eq!(
            Binning::new(&centres(Vec3A::splat(2.0)), 16).unwrap().axis,
            0
        );
    }

    /// Every size about the block partition's edges (empty, one block at each end, the tail),
    /// with sides of every proportion: the front holds exactly the spheres whose bin is below
    /// the split's, and each box still travels with its index. (Each box's y is its bin.)
    #[test]
    fn partition_puts_the_left_spheres_first_and_keeps_each_box_with_its_index() {
        const SPLIT: u8 = 2;
        let mut random = SplitMix64::new(5);
        for len in (0..300).chain([511, 512, 513, 1000, 4097]) {
            for left_share in [0.0, 0.1, 0.5, 0.9, 1.0] {
                let mut bin_of: Vec<u8> = (0..len)
                    .map(|_| {
                        let side = if random.next_f32() < left_share {
                            0
                        } else {
                            SPLIT
                        };
                        side + (random.next_f32() < 0.5) as u8
                    })
                    .collect();
                let boxes: Vec<Box3> = bin_of
                    .iter()
                    .enumerate()
                    .map(|(i, &bin)| {
                        let corner = Vec3A::new(i as f32, f32::from(bin), 0.0);
                        Box3 {
                            min: corner,
                            max: corner,
                        }
                    })
                    .collect();
                let goes_left = |b: &Box3| b.min.y < f32::from(SPLIT);
                let expected = boxes.iter().filter(|b| goes_left(b)).count();
                let (mut moved, mut indices) = (boxes.clone(), (0..len as u32).collect::<Vec<_>>());
                let mid = partition(&mut moved, &mut indices, &mut bin_of, SPLIT);
                assert_eq!(mid, expected, "{len} spheres, {left_share} left");
                assert!(moved[..mid].iter().all(goes_left));
                assert!(!moved[mid..].iter().any(goes_left));
                for (b, &index) in moved.iter().zip(&indices) {
                    assert_eq!(*b, boxes[index as usize], "a box parted from its index");
                }
                let mut sorted = indices.clone();
                sorted.sort_unstable();
                assert!(
                    sorted.iter().copied().eq(0..len as u32),
                    "not a permutation"
                );
            }
        }
    }
}
