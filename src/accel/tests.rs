use glam::{DVec3, Vec3};

use super::*;
use crate::scalar::intersect::{direction_scale, intersect_ray_sphere};
use crate::scalar::ray::Ray;
use crate::scene::random::{random_scene, SplitMix64};

/// Checks every structural promise of a built or refitted tree over `spheres`, and returns the
/// spheres of each node's subtree (the leaves' slots of `order` below it).
fn check_tree(bvh: &Bvh, spheres: &[Sphere], camera: Vec3, max_leaf: u32) -> Vec<Vec<u32>> {
    let mut seen = vec![false; spheres.len()];
    assert_eq!(bvh.order.len(), spheres.len());
    for &i in &bvh.order {
        assert!(
            !std::mem::replace(&mut seen[i as usize], true),
            "sphere {i} twice"
        );
    }
    if spheres.is_empty() {
        assert!(bvh.nodes.is_empty());
        return Vec::new();
    }
    let origins = ray_origin_bounds(spheres, camera);
    let mut parents = vec![0u32; bvh.nodes.len()];
    // The leaves must cover every slot of `order` once (in depth-first order within each
    // cluster of a clustered build, the clusters in their own order).
    let mut covered = vec![false; spheres.len()];
    let mut stack = vec![0usize];
    let mut visits = 0;
    while let Some(i) = stack.pop() {
        visits += 1;
        let node = bvh.nodes[i];
        if node.is_leaf() {
            assert!(node.count <= max_leaf, "leaf {i} holds {}", node.count);
            for slot in node.spheres() {
                assert!(
                    !std::mem::replace(&mut covered[slot], true),
                    "slot {slot} in two leaves"
                );
            }
            for &s in &bvh.order[node.spheres()] {
                let sphere = &spheres[s as usize];
                let padded = sphere_bounds(sphere, origin_reach(&origins, sphere.center));
                assert!(node.bounds().contains(&padded), "leaf {i}, sphere {s}");
            }
        } else {
            let first = node.first as usize;
            assert!(
                first > i && first + 1 < bvh.nodes.len(),
                "children of {i} at {first}"
            );
            for child in [first, first + 1] {
                parents[child] += 1;
                assert!(
                    node.bounds().contains(&bvh.nodes[child].bounds()),
                    "{i} / {child}"
                );
            }
            stack.extend([first + 1, first]);
        }
    }
    assert!(covered.iter().all(|&c| c), "a slot in no leaf");
    assert_eq!(visits, bvh.nodes.len(), "unreachable nodes");
    assert!(parents[1..].iter().all(|&p| p == 1) && parents[0] == 0);
    // Each node's spheres, bottom-up: its leaf's, or its children's.
    let mut below: Vec<Vec<u32>> = vec![Vec::new(); bvh.nodes.len()];
    for i in (0..bvh.nodes.len()).rev() {
        let node = bvh.nodes[i];
        below[i] = if node.is_leaf() {
            bvh.order[node.spheres()].to_vec()
        } else {
            let first = node.first as usize;
            [below[first].as_slice(), below[first + 1].as_slice()].concat()
        };
    }
    below
}

/// The boxes of a tree computed from scratch: each node's is the union of the padded boxes of
/// the spheres below it (`check_tree`), independently of how a refit walks the tree.
fn boxes_from_scratch(spheres: &[Sphere], camera: Vec3, below: &[Vec<u32>]) -> Vec<Aabb> {
    let origins = ray_origin_bounds(spheres, camera);
    below
        .iter()
        .map(|node_spheres| {
            node_spheres
                .iter()
                .map(|&s| {
                    let sphere = &spheres[s as usize];
                    sphere_bounds(sphere, origin_reach(&origins, sphere.center))
                })
                .fold(Aabb::EMPTY, Aabb::union)
        })
        .collect()
}

fn random_spheres(seed: u64, count: usize) -> (Vec<Sphere>, Vec3) {
    let scene = random_scene(seed, count, 320, 180, 1);
    (scene.spheres, scene.camera.position)
}

/// `spheres` in a random order (Fisher-Yates, seeded).
fn shuffle(spheres: &mut [Sphere], seed: u64) {
    let mut rng = SplitMix64::new(seed);
    for i in (1..spheres.len()).rev() {
        spheres.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
    }
}

#[test]
fn a_built_tree_keeps_every_promise() {
    for (seed, count) in [(1, 2), (2, 5), (3, 17), (4, 1000), (5, 20_000)] {
        let (spheres, camera) = random_spheres(seed, count);
        // Built directly, and over clusters of every size about max_leaf.
        let shapes = [1, 4, 8].into_iter().flat_map(|max_leaf| {
            [(usize::MAX, 1), (0, 1), (0, 3), (0, 64)].map(move |(clusters_from, cluster_size)| {
                BuildOptions {
                    max_leaf,
                    bins: 16,
                    clusters_from,
                    cluster_size,
                }
            })
        });
        for options in shapes {
            let max_leaf = options.max_leaf;
            let bvh = Bvh::build(&spheres, camera, &options);
            let below = check_tree(&bvh, &spheres, camera, max_leaf);
            // Build boxes are tight: exactly the union of the padded sphere boxes.
            let tight = boxes_from_scratch(&spheres, camera, &below);
            assert!(bvh.nodes.iter().zip(&tight).all(|(n, b)| n.bounds() == *b));
            if count > max_leaf as usize {
                assert!(
                    !bvh.nodes[0].is_leaf(),
                    "{count} spheres, max_leaf {max_leaf}"
                );
            }
        }
    }
}

#[test]
fn the_build_is_the_same_on_any_number_of_threads() {
    let (spheres, camera) = random_spheres(11, 100_000);
    let clustered = BuildOptions::default();
    assert!(spheres.len() >= clustered.clusters_from);
    let direct = BuildOptions {
        clusters_from: usize::MAX,
        ..clustered
    };
    for options in [clustered, direct] {
        let builds: Vec<Bvh> = [1, 2, 3]
            .into_iter()
            .map(|threads| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("a thread pool");
                pool.install(|| Bvh::build(&spheres, camera, &options))
            })
            .collect();
        check_tree(&builds[0], &spheres, camera, options.max_leaf);
        assert!(builds[0].nodes.len() > 1000);
        assert_eq!(builds[0], builds[1]);
        assert_eq!(builds[0], builds[2]);
    }
}

/// The records a build makes are each slot's sphere's, in the tree's order, and asking for them
/// changes nothing of the tree: with clusters (made by each cluster's task) and without, and
/// with clusters of one sphere.
#[test]
fn a_build_makes_each_spheres_record_in_the_trees_order() {
    let (spheres, camera) = random_spheres(13, 40_000);
    let origins = ray_origin_bounds(&spheres, camera);
    let record =
        |sphere: u32| (u64::from(sphere) << 32) | u64::from(sphere.wrapping_mul(2_654_435_761));
    for (clusters_from, cluster_size) in [(0, 512), (usize::MAX, 512), (0, 1), (0, 7)] {
        let options = BuildOptions {
            clusters_from,
            cluster_size,
            ..BuildOptions::default()
        };
        let (bvh, records) = Bvh::build_with_records(&spheres, &origins, &options, record);
        assert_eq!(bvh, Bvh::build_for(&spheres, &origins, &options));
        assert_eq!(records.len(), spheres.len());
        for (slot, (&sphere, &made)) in bvh.order.iter().zip(&records).enumerate() {
            assert_eq!(made, record(sphere), "slot {slot}");
        }
    }
}

/// The clusters are cells of a grid over the centres' range; one sphere far out stretches that
/// grid until the whole field is one cell, which is then coded afresh over its own range (not
/// cut into runs of the scene's order, here a random one). The leaves over such clusters are as
/// small as a direct build's: the median leaf box (the root's area, which the SAH cost is
/// relative to, is the outlier's).
#[test]
fn clusters_stay_compact_beside_a_far_outlier() {
    let (mut spheres, camera) = random_spheres(41, 20_000);
    spheres.remove(0);
    // In no spatial order, as a simulation's output may be.
    shuffle(&mut spheres, 42);
    let outlier = Sphere {
        center: Vec3::splat(1.0e4),
        ..spheres[0]
    };
    spheres.push(outlier);
    let direct = BuildOptions {
        clusters_from: usize::MAX,
        ..BuildOptions::default()
    };
    let clustered = BuildOptions {
        clusters_from: 0,
        cluster_size: 64,
        ..direct
    };
    let median_leaf_area = |options| {
        let bvh = Bvh::build(&spheres, camera, &options);
        check_tree(&bvh, &spheres, camera, options.max_leaf);
        let mut areas: Vec<f32> = bvh
            .nodes
            .iter()
            .filter(|node| node.is_leaf())
            .map(|node| node.bounds().surface_area())
            .collect();
        areas.sort_by(f32::total_cmp);
        areas[areas.len() / 2]
    };
    let (direct, clustered) = (median_leaf_area(direct), median_leaf_area(clustered));
    assert!(
        clustered < 1.2 * direct,
        "median leaf area {clustered} over clusters, {direct} direct"
    );
}

#[test]
fn a_refit_contains_the_moved_spheres_and_keeps_the_topology() {
    let (spheres, camera) = random_spheres(21, 5000);
    let built = Bvh::build(&spheres, camera, &BuildOptions::default());
    let mut rng = SplitMix64::new(5);
    let moved: Vec<Sphere> = spheres
        .iter()
        .map(|s| Sphere {
            center: s.center
                + Vec3::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                ),
            radius: s.radius * rng.range(0.5, 2.0),
            ..*s
        })
        .collect();
    let moved_camera = camera + Vec3::new(0.0, 3.0, -2.0);
    let mut refitted = built.clone();
    refitted.refit(&moved, moved_camera);
    assert_eq!(refitted.order, built.order);
    let topology = |bvh: &Bvh| {
        bvh.nodes
            .iter()
            .map(|n| (n.first, n.count))
            .collect::<Vec<_>>()
    };
    assert_eq!(topology(&refitted), topology(&built));
    let below = check_tree(
        &refitted,
        &moved,
        moved_camera,
        BuildOptions::default().max_leaf,
    );
    let fresh = boxes_from_scratch(&moved, moved_camera, &below);
    assert!(refitted
        .nodes
        .iter()
        .zip(&fresh)
        .all(|(n, b)| n.bounds() == *b));
    assert_ne!(refitted, built);
    // Moving everything back gives back the built tree, bit for bit.
    refitted.refit(&spheres, camera);
    assert_eq!(refitted, built);
}

#[test]
fn refits_make_the_tree_costlier_and_a_rebuild_restores_it() {
    // The field without its floor, whose box would dwarf every other.
    let (mut spheres, camera) = random_spheres(31, 20_000);
    spheres.remove(0);
    let mut bvh = Bvh::build(&spheres, camera, &BuildOptions::default());
    let built_cost = bvh.sah_cost();
    // Shuffle the spheres: the same set, so a rebuild costs about the same, but the old
    // topology now groups far-apart spheres.
    let mut shuffled = spheres.clone();
    shuffle(&mut shuffled, 9);
    bvh.refit(&shuffled, camera);
    let rebuilt = Bvh::build(&shuffled, camera, &BuildOptions::default());
    assert!(
        bvh.sah_cost() > 5.0 * rebuilt.sah_cost(),
        "{} vs {}",
        bvh.sah_cost(),
        rebuilt.sah_cost()
    );
    assert!((rebuilt.sah_cost() / built_cost - 1.0).abs() < 0.5);
}

/// The boxes made sixteen at a time are each sphere's own, in the order asked for, at lengths
/// on either side of a chunk's.
#[test]
fn padded_boxes_are_each_spheres_box_in_order() {
    let (spheres, camera) = random_spheres(11, 100);
    let origins = ray_origin_bounds(&spheres, camera);
    let own = |sphere: &Sphere| sphere_bounds(sphere, origin_reach(&origins, sphere.center));
    for len in [0, 1, 15, 16, 17, 33, 100] {
        let in_scene_order: Vec<Aabb> = padded_boxes(&spheres[..len], None, &origins);
        let expected: Vec<Aabb> = spheres[..len].iter().map(own).collect();
        assert_eq!(in_scene_order, expected, "{len} spheres in scene order");
        // Every third sphere, backwards and around: an order that is neither the scene's nor
        // a slice of it.
        let order: Vec<u32> = (0..len as u32)
            .map(|i| (len as u32 - 1 - i) * 3 % 100)
            .collect();
        let in_order: Vec<Aabb> = padded_boxes(&spheres, Some(&order), &origins);
        let expected: Vec<Aabb> = order.iter().map(|&i| own(&spheres[i as usize])).collect();
        assert_eq!(in_order, expected, "{len} spheres in an order");
    }
}

#[test]
fn a_tree_of_one_leaf_keeps_the_scene_order() {
    // The packet closest hit relies on it to skip the tie compare of the order rule.
    let (spheres, camera) = random_spheres(11, 4);
    let bvh = Bvh::build(&spheres, camera, &BuildOptions::default());
    assert_eq!(bvh.nodes.len(), 1);
    assert_eq!(bvh.order, vec![0, 1, 2, 3]);
}

#[test]
fn no_spheres_and_one_sphere() {
    let camera = Vec3::ZERO;
    for bvh in [
        Bvh::build(&[], camera, &BuildOptions::default()),
        Bvh::linear(&[]),
    ] {
        assert!(bvh.nodes.is_empty() && bvh.order.is_empty());
        assert_eq!((bvh.sah_cost(), bvh.bytes()), (0.0, 0));
    }
    let (spheres, camera) = random_spheres(1, 1);
    let bvh = Bvh::build(&spheres, camera, &BuildOptions::default());
    check_tree(&bvh, &spheres, camera, 1);
    assert_eq!(bvh.nodes.len(), 1);
    assert_eq!(bvh.order, vec![0]);
    assert_eq!(bvh.sah_cost(), 1.0);
    assert_eq!(bvh.bytes(), 36);
}

#[test]
fn spheres_sharing_a_centre_still_make_small_leaves() {
    let mut rng = SplitMix64::new(3);
    let centre = Vec3::new(1.0, 2.0, 7.0);
    let mut spheres: Vec<Sphere> = (0..1000)
        .map(|_| Sphere {
            center: centre,
            radius: rng.range(0.1, 2.0),
            color: Vec3::ONE,
            specular: None,
            reflective: 0.0,
        })
        .collect();
    // And a few elsewhere, so that the shared centre is one side of real splits.
    let first = spheres[0];
    spheres.extend((0..50).map(|i| Sphere {
        center: Vec3::new(i as f32, 0.0, 20.0),
        ..first
    }));
    for max_leaf in [1, 4] {
        for clusters_from in [usize::MAX, 0] {
            let options = BuildOptions {
                max_leaf,
                clusters_from,
                cluster_size: 8,
                ..BuildOptions::default()
            };
            let bvh = Bvh::build(&spheres, Vec3::ZERO, &options);
            check_tree(&bvh, &spheres, Vec3::ZERO, max_leaf);
        }
    }
}

/// The depth of the deepest leaf (the root at 0).
fn depth(bvh: &Bvh) -> usize {
    let mut deepest = 0;
    let mut stack = vec![(0usize, 0usize)];
    while let Some((node, depth)) = stack.pop() {
        deepest = deepest.max(depth);
        let node = &bvh.nodes[node];
        if !node.is_leaf() {
            let first = node.first as usize;
            stack.extend([(first, depth + 1), (first + 1, depth + 1)]);
        }
    }
    deepest
}

#[test]
fn sizes_growing_geometrically_stay_within_the_traversal_depth() {
    // Each sphere 10% farther out than the last, from 10^-29 to 10^29: the bins are even
    // slices of the centres' range, so each split cuts off only the farthest few dozen and
    // the tree is deeper than a balanced one (22 levels for 1400 spheres, against 11).
    let spheres: Vec<Sphere> = (-700..700)
        .map(|i| Sphere {
            center: Vec3::new(1.1f32.powi(i), 0.0, 0.0),
            radius: 0.01 * 1.1f32.powi(i),
            color: Vec3::ONE,
            specular: None,
            reflective: 0.0,
        })
        .collect();
    // Directly, and over clusters: the centres cannot be told apart by a grid over their
    // range, so each cluster is coded afresh over its own, again and again.
    for (clusters_from, cluster_size) in [(usize::MAX, 1), (0, 1), (0, 16)] {
        let options = BuildOptions {
            max_leaf: 1,
            bins: 16,
            clusters_from,
            cluster_size,
        };
        let bvh = Bvh::build(&spheres, Vec3::ZERO, &options);
        check_tree(&bvh, &spheres, Vec3::ZERO, 1);
        let depth = depth(&bvh);
        assert!(
            depth > 20,
            "the layout is not deep enough to be a test: {depth}"
        );
        assert!(depth < MAX_DEPTH, "depth {depth}, {options:?}");
    }
}

#[test]
fn the_linear_tree_is_one_leaf_that_culls_nothing() {
    let (spheres, _) = random_spheres(2, 300);
    let bvh = Bvh::linear(&spheres);
    assert_eq!(bvh.nodes, vec![Node::leaf(Aabb::EVERYTHING, 0, 300)]);
    assert_eq!(bvh.order, (0..300).collect::<Vec<u32>>());
    assert_eq!(bvh.sah_cost(), 300.0);
    assert_eq!(bvh.bytes(), 32 + 300 * 4);
}

#[test]
fn the_sah_tree_costs_far_less_than_the_linear_loop() {
    let (spheres, camera) = random_spheres(41, 10_000);
    let bvh = Bvh::build(&spheres, camera, &BuildOptions::default());
    let linear = Bvh::linear(&spheres).sah_cost();
    assert_eq!(linear, 10_000.0);
    // log2(10^4) levels of two box tests and a leaf or two: a few dozen, not thousands.
    assert!(bvh.sah_cost() < 100.0, "{}", bvh.sah_cost());
    assert!(bvh.bytes() <= 64 * spheres.len());
}

/// A unit vector, uniform on the sphere.
fn unit(rng: &mut SplitMix64) -> DVec3 {
    loop {
        let v = DVec3::new(
            f64::from(rng.range(-1.0, 1.0)),
            f64::from(rng.range(-1.0, 1.0)),
            f64::from(rng.range(-1.0, 1.0)),
        );
        let length = v.length();
        if (0.1..=1.0).contains(&length) {
            return v / length;
        }
    }
}

/// A ray grazing `sphere`: its exact closest approach is `(1 + excess) r` from the centre, at a
/// point `distance` from the origin; towards a face centre of the sphere's box (where a point
/// just outside the sphere is outside the unpadded box) every other time.
fn grazing_ray(rng: &mut SplitMix64, sphere: &Sphere, distance: f64, excess: f64) -> Ray {
    let normal = if rng.next_u64().is_multiple_of(2) {
        let mut axis = DVec3::ZERO;
        axis[(rng.next_u64() % 3) as usize] = if rng.next_f32() < 0.5 { -1.0 } else { 1.0 };
        axis
    } else {
        unit(rng)
    };
    let along = unit(rng);
    let tangent = (along - along.dot(normal) * normal).normalize();
    let radius = f64::from(sphere.radius);
    let closest = sphere.center.as_dvec3() + (1.0 + excess) * radius * normal;
    // Direction lengths vary as they do in the renderer (viewport rays, unnormalised light vectors).
    let length = 10f64.powf(f64::from(rng.range(-2.0, 2.0)));
    Ray {
        origin: (closest - distance * tangent).as_vec3(),
        direction: (length * tangent).as_vec3(),
        t_min: 0.0,
        t_max: f32::INFINITY,
        origin_sphere: None,
    }
}

/// A ray from `distance` off the surface aimed at a point of `sphere` it can see: head-on to grazing,
/// where the error of the root's distance along the ray moves the hit point radially.
fn aimed_ray(rng: &mut SplitMix64, sphere: &Sphere, distance: f64) -> Ray {
    let centre = sphere.center.as_dvec3();
    let origin = centre + (f64::from(sphere.radius) + distance) * unit(rng);
    let mut normal = unit(rng);
    if normal.dot(origin - centre) < 0.0 {
        normal = -normal;
    }
    let target = centre + f64::from(sphere.radius) * normal;
    let length = 10f64.powf(f64::from(rng.range(-2.0, 2.0)));
    Ray {
        origin: origin.as_vec3(),
        direction: (length * (target - origin).normalize()).as_vec3(),
        t_min: 0.0,
        t_max: f32::INFINITY,
        origin_sphere: None,
    }
}

/// How far outside `bounds` a point is, relative to `scale` (<= 0 inside).
fn excursion(bounds: &Aabb, point: DVec3, scale: f64) -> f64 {
    let below = bounds.min.as_dvec3() - point;
    let above = point - bounds.max.as_dvec3();
    below.max(above).max_element() / scale
}

#[test]
fn grazing_hits_lie_inside_the_padded_box() {
    let mut rng = SplitMix64::new(2024);
    let floor = Sphere {
        center: Vec3::new(0.0, -5001.0, 0.0),
        radius: 5000.0,
        color: Vec3::ONE,
        specular: None,
        reflective: 0.0,
    };
    let (mut hits, mut outside_unpadded, mut worst) = (0, 0, f64::NEG_INFINITY);
    for case in 0..400_000u32 {
        // Small spheres seen from 10^3 to 10^4 radii away, and the book's floor seen from up
        // to 4 radii away (a camera or a hit point 20000 units off).
        let (sphere, distance) = if case.is_multiple_of(3) {
            (floor, 5000.0 * 10f64.powf(f64::from(rng.range(-3.0, 0.6))))
        } else {
            let sphere = Sphere {
                center: Vec3::new(
                    rng.range(-100.0, 100.0),
                    rng.range(-2.0, 5.0),
                    rng.range(-100.0, 100.0),
                ),
                radius: rng.range(0.05, 1.0),
                ..floor
            };
            (
                sphere,
                f64::from(sphere.radius) * 10f64.powf(f64::from(rng.range(3.0, 4.0))),
            )
        };
        // Closest approaches within a few times the quadratic's error of the surface.
        let error = 8.0 * 2f64.powi(-24) * distance / f64::from(sphere.radius);
        let ray = if case.is_multiple_of(2) {
            let excess = error * f64::from(rng.range(-1.0, 1.0));
            grazing_ray(&mut rng, &sphere, distance, excess)
        } else {
            aimed_ray(&mut rng, &sphere, distance)
        };
        let Some((t1, t2)) = intersect_ray_sphere(&ray, direction_scale(ray.direction), &sphere, 0)
        else {
            continue;
        };
        let origins = Aabb::point(ray.origin).union(sphere_bounds(&sphere, 0.0));
        let reach = origin_reach(&origins, sphere.center);
        let padded = sphere_bounds(&sphere, reach);
        let r = f64::from(sphere.radius);
        let unpadded = Aabb {
            min: (sphere.center.as_dvec3() - r).as_vec3(),
            max: (sphere.center.as_dvec3() + r).as_vec3(),
        };
        let pad = PAD * (r + f64::from(reach));
        for t in [t1, t2].into_iter().filter(|&t| t > 0.0) {
            let point = ray.origin.as_dvec3() + f64::from(t) * ray.direction.as_dvec3();
            hits += 1;
            assert!(
                padded.contains_point(point),
                "{ray:?} hits {sphere:?} at t = {t}, outside {padded:?}"
            );
            worst = worst.max(excursion(&unpadded, point, pad));
            outside_unpadded += usize::from(!unpadded.contains_point(point));
        }
    }
    // The test can fail: the unpadded boxes miss some of these hits.
    assert!(
        hits > 100_000 && outside_unpadded > 100,
        "{hits} hits, {outside_unpadded} outside"
    );
    // How much of the pad the worst hit used (it must be below 1; see the module docs).
    eprintln!(
        "{hits} hits, {outside_unpadded} outside the unpadded box, worst at {worst:.3} of the pad"
    );
    assert!(worst < 1.0);
}

#[test]
fn rays_leaving_a_sphere_hit_its_far_side_inside_the_padded_box() {
    let mut rng = SplitMix64::new(77);
    for _ in 0..100_000 {
        let sphere = Sphere {
            center: Vec3::new(
                rng.range(-100.0, 100.0),
                rng.range(-100.0, 100.0),
                rng.range(-100.0, 100.0),
            ),
            radius: 10f32.powf(rng.range(-2.0, 3.7)),
            color: Vec3::ONE,
            specular: None,
            reflective: 0.0,
        };
        let normal = unit(&mut rng);
        let mut inwards = unit(&mut rng);
        if inwards.dot(normal) > 0.0 {
            inwards = -inwards;
        }
        let origin = (sphere.center.as_dvec3() + f64::from(sphere.radius) * normal).as_vec3();
        let ray = Ray {
            origin,
            direction: inwards.as_vec3(),
            t_min: 0.0,
            t_max: f32::INFINITY,
            origin_sphere: Some(0),
        };
        let (_, far) =
            intersect_ray_sphere(&ray, direction_scale(ray.direction), &sphere, 0).expect("a hit");
        let origins = Aabb::point(origin).union(sphere_bounds(&sphere, 0.0));
        let padded = sphere_bounds(&sphere, origin_reach(&origins, sphere.center));
        let point = origin.as_dvec3() + f64::from(far) * ray.direction.as_dvec3();
        assert!(
            padded.contains_point(point),
            "{ray:?} leaves {sphere:?} at {far}"
        );
    }
}

#[test]
fn the_pad_rounds_outward() {
    // A centre whose f32 neighbours are far apart: c +- (r + pad) rounded to nearest would
    // fall back onto c +- r.
    let sphere = Sphere {
        center: Vec3::splat(1.0e7),
        radius: 1.0,
        color: Vec3::ONE,
        specular: None,
        reflective: 0.0,
    };
    let bounds = sphere_bounds(&sphere, 10.0);
    assert!(f64::from(bounds.max.x) - 1.0e7 > 1.0 + PAD * 11.0);
    assert!(1.0e7 - f64::from(bounds.min.x) > 1.0 + PAD * 11.0);
    assert_eq!(bounds.max.x, (1.0e7f32 + 1.0).next_up());
}

/// The padded boxes' outward steps are the standard library's `next_down` and `next_up`, bit
/// for bit: on the special values (zeros, the smallest and largest numbers, infinities, NaNs)
/// and on random bit patterns of every sign and exponent.
#[test]
fn the_outward_steps_are_next_down_and_next_up() {
    let mut rng = SplitMix64::new(17);
    let specials = [
        0.0,
        -0.0,
        f32::from_bits(1),
        -f32::from_bits(1),
        f32::MIN_POSITIVE,
        f32::MAX,
        f32::MIN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        -f32::NAN,
        1.0,
        -1.0,
    ];
    let random = (0..100_000).map(|_| f32::from_bits(rng.next_u64() as u32));
    for x in specials.into_iter().chain(random) {
        let down = f64::from(x);
        assert_eq!(
            round_down(down).to_bits(),
            x.next_down().to_bits(),
            "down from {x:e} ({:#x})",
            x.to_bits()
        );
        assert_eq!(
            round_up(down).to_bits(),
            x.next_up().to_bits(),
            "up from {x:e} ({:#x})",
            x.to_bits()
        );
    }
}
