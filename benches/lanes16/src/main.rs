//! The closest-hit kernel of raypack's packet backend at 8 and at 16 lanes.
//!
//! `closest_hit8` over a leaf of the book's 4 spheres, with `intersect_ray_sphere8`'s formulas
//! (the stable roots, `c` a per-frame constant for camera rays and an f64 offset otherwise, `c
//! = 0` on the ray's own sphere) and the closest-hit update, written once for any lane count
//! by a macro. It traces one 1920x1080 frame of primary rays and one of rays leaving the floor
//! towards the book's point light, checks that both widths agree bit for bit, and prints the
//! best of 15 alternating runs of each in Mrays/s.

use std::hint::black_box;
use std::time::Instant;
use wide::{f32x16, f32x8, f64x8, u32x16, u32x8};

const NO_SPHERE: u32 = u32::MAX;

struct Sphere {
    center: [f32; 3],
    radius: f32,
    radius_squared: f32,
    camera_offset: f32,
    id: u32,
}

/// Rays in structure-of-arrays form, a multiple of 16 of them.
struct Rays {
    origin: [Vec<f32>; 3],
    direction: [Vec<f32>; 3],
    origin_sphere: u32,
    from_camera: bool,
}

/// `|O - C|^2 - r^2` in f64 for 8 origins, as raypack's `offset_c8`.
fn offset8(x: [f32; 8], y: [f32; 8], z: [f32; 8], sphere: &Sphere) -> [f32; 8] {
    let widen = |a: [f32; 8]| f64x8::new(a.map(f64::from));
    let [cx, cy, cz] = sphere.center.map(|c| f64x8::splat(f64::from(c)));
    let (dx, dy, dz) = (widen(x) - cx, widen(y) - cy, widen(z) - cz);
    let r = f64::from(sphere.radius);
    ((dx * dx) + (dy * dy) + (dz * dz) - f64x8::splat(r * r))
        .to_array()
        .map(|v| v as f32)
}

/// [`offset8`] for a packet's lanes, 8 at a time (an f64x8 is one 512-bit register).
fn offset<const LANES: usize>(o: [[f32; LANES]; 3], sphere: &Sphere) -> [f32; LANES] {
    let mut c = [0.0; LANES];
    for start in (0..LANES).step_by(8) {
        let part = |axis: usize| -> [f32; 8] { o[axis][start..start + 8].try_into().unwrap() };
        c[start..start + 8].copy_from_slice(&offset8(part(0), part(1), part(2), sphere));
    }
    c
}

macro_rules! closest_hit {
    ($name:ident, $F:ident, $U:ident, $LANES:literal) => {
        /// The closest sphere and root of every ray, into `t` and `id`.
        #[inline(never)]
        fn $name(rays: &Rays, spheres: &[Sphere], t_out: &mut [f32], id_out: &mut [u32]) {
            let lanes =
                |s: &[f32], i: usize| -> [f32; $LANES] { s[i..i + $LANES].try_into().unwrap() };
            for i in (0..t_out.len()).step_by($LANES) {
                let o = [0, 1, 2].map(|axis| lanes(&rays.origin[axis], i));
                let [ox, oy, oz] = o.map($F::new);
                let [dx, dy, dz] = [0, 1, 2].map(|axis| $F::new(lanes(&rays.direction[axis], i)));
                let a = (dx * dx) + (dy * dy) + (dz * dz);
                let inv_a = $F::ONE / a;
                let t_min = $F::splat(if rays.from_camera { 1.0 } else { 0.001 });
                let mut closest_t = $F::splat(f32::INFINITY);
                let mut closest_id = $U::splat(NO_SPHERE);
                for sphere in spheres {
                    let [cx, cy, cz] = sphere.center.map($F::splat);
                    let (ocx, ocy, ocz) = (ox - cx, oy - cy, oz - cz);
                    let b = (ocx * dx) + (ocy * dy) + (ocz * dz);
                    let on_sphere = rays.origin_sphere == sphere.id;
                    let k = b * inv_a;
                    let (px, py, pz) = (ocx - dx * k, ocy - dy * k, ocz - dz * k);
                    let discriminant = a
                        * ($F::splat(sphere.radius_squared) - ((px * px) + (py * py) + (pz * pz)));
                    let hit = !discriminant.simd_lt($F::ZERO);
                    if !on_sphere && !hit.any() {
                        continue;
                    }
                    let sign = $F::splat(-0.0);
                    let q = -(b + ((discriminant.sqrt() & !sign) | (b & sign)));
                    let (t1, t2) = if on_sphere {
                        ($F::ZERO, $F::splat(-2.0) * b * inv_a)
                    } else if rays.from_camera {
                        ($F::splat(sphere.camera_offset) / q, q * inv_a)
                    } else {
                        ($F::new(offset(o, sphere)) / q, q * inv_a)
                    };
                    let hit = if on_sphere {
                        $F::splat(f32::from_bits(!0))
                    } else {
                        hit
                    };
                    for t in [t1, t2] {
                        let closer = hit & t_min.simd_lt(t) & t.simd_lt(closest_t);
                        closest_t = closer.select(t, closest_t);
                        closest_id = closer.to_bits().select($U::splat(sphere.id), closest_id);
                    }
                }
                t_out[i..i + $LANES].copy_from_slice(&closest_t.to_array());
                id_out[i..i + $LANES].copy_from_slice(&closest_id.to_array());
            }
        }
    };
}

closest_hit!(closest_hit8, f32x8, u32x8, 8);
closest_hit!(closest_hit16, f32x16, u32x16, 16);

fn sphere(center: [f32; 3], radius: f32, id: u32) -> Sphere {
    let d = center.map(f64::from);
    let r = f64::from(radius);
    Sphere {
        center,
        radius,
        radius_squared: radius * radius,
        camera_offset: (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - r * r) as f32,
        id,
    }
}

fn main() {
    let (width, height) = (1920usize, 1080usize);
    let spheres = [
        sphere([0.0, -1.0, 3.0], 1.0, 0),
        sphere([-2.0, 0.0, 4.0], 1.0, 1),
        sphere([2.0, 0.0, 4.0], 1.0, 2),
        sphere([0.0, -5001.0, 0.0], 5000.0, 3),
    ];
    let pixels: Vec<(f32, f32)> = (0..height)
        .flat_map(|row| (0..width).map(move |column| (column as f32, row as f32)))
        .map(|(c, r)| {
            let x = (c - width as f32 / 2.0) * (width as f32 / height as f32) / width as f32;
            (x, (height as f32 / 2.0 - 1.0 - r) / height as f32)
        })
        .collect();
    let n = pixels.len();
    let primary = Rays {
        origin: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        direction: [
            pixels.iter().map(|p| p.0).collect(),
            pixels.iter().map(|p| p.1).collect(),
            vec![1.0; n],
        ],
        origin_sphere: NO_SPHERE,
        from_camera: true,
    };
    // Points on the floor's top (y = -1) in front of the camera, towards the light at (2, 1, 0).
    let floor: Vec<[f32; 3]> = pixels
        .iter()
        .map(|&(x, y)| [x * 8.0, -1.0, 3.0 - y * 6.0])
        .collect();
    let shadow = Rays {
        origin: [0, 1, 2].map(|axis| floor.iter().map(|p| p[axis]).collect()),
        direction: [0, 1, 2].map(|axis| {
            floor
                .iter()
                .map(|p| [2.0, 1.0, 0.0][axis] - p[axis])
                .collect()
        }),
        origin_sphere: 3,
        from_camera: false,
    };
    let (mut t8, mut id8, mut t16, mut id16) = (vec![0.0; n], vec![0; n], vec![0.0; n], vec![0; n]);
    for (label, rays) in [
        ("primary rays", &primary),
        ("rays leaving the floor", &shadow),
    ] {
        let (mut best8, mut best16) = (f64::MAX, f64::MAX);
        for _ in 0..15 {
            let start = Instant::now();
            closest_hit8(black_box(rays), &spheres, &mut t8, &mut id8);
            best8 = best8.min(start.elapsed().as_secs_f64());
            let start = Instant::now();
            closest_hit16(black_box(rays), &spheres, &mut t16, &mut id16);
            best16 = best16.min(start.elapsed().as_secs_f64());
        }
        assert!(t8.iter().zip(&t16).all(|(a, b)| a.to_bits() == b.to_bits()) && id8 == id16);
        let hits = id8.iter().filter(|&&id| id != NO_SPHERE).count();
        println!(
            "{label} ({:.0}% hit): 8 lanes {:.1} Mrays/s, 16 lanes {:.1} Mrays/s ({:.2}x)",
            100.0 * hits as f64 / n as f64,
            n as f64 / best8 / 1e6,
            n as f64 / best16 / 1e6,
            best8 / best16
        );
    }
}
