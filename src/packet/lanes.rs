//! SIMD lanes: the only file that imports `wide` (and, with `accel`'s prefetch, `safe_arch`,
//! for AVX-512's mask registers).
//!
//! The packet width follows the build's target. A build with AVX-512 (`-C
//! target-cpu=x86-64-v4`, or `native` on an AVX-512 CPU) has 16 lanes, one 512-bit register
//! each, with comparisons in mask registers; every other build has 8 lanes: with AVX an `f32x8`
//! is one 256-bit register, without it two SSE halves (same results, half the speed). Nothing
//! but the time depends on the width: each lane computes what the scalar reference computes
//! for its ray. [`Vec3xN`] is `LANES` `glam::Vec3`s in structure-of-arrays form, with glam's
//! method names and glam's operation order (`dot` is `(x x' + y y') + z z'`), so a formula
//! reads the same in both backends and rounds the same.

use glam::Vec3;
use std::ops::{Add, BitAnd, BitOr, BitOrAssign, Mul, Neg, Not, Sub};

pub use wide::f64x8 as F64x8;
#[cfg(target_feature = "avx512f")]
pub use wide::{f32x16 as F32xN, i32x16 as I32xN, u32x16 as U32xN};
#[cfg(not(target_feature = "avx512f"))]
pub use wide::{f32x8 as F32xN, i32x8 as I32xN, u32x8 as U32xN};

/// Lanes in a packet: 16 in an AVX-512 build, 8 otherwise.
pub const LANES: usize = if cfg!(target_feature = "avx512f") {
    16
} else {
    8
};

/// The f64 registers of 8 lanes that hold a packet's lanes widened ([`widen`]).
pub const F64_PARTS: usize = LANES / 8;

/// A lane mask: which of a packet's lanes a value or a step applies to.
///
/// In an AVX-512 build it is a mask register (`__mmask16`, bit `i` for lane `i`), as AVX-512
/// compares, blends and tests; otherwise it is a vector of all-ones or all-zeros lanes, as AVX2
/// compares and blends. Comparisons of `F32xN`, `U32xN` and `I32xN` lanes convert into it, so
/// one mask can select floats, integers and vectors alike.
#[derive(Debug, Clone, Copy)]
pub struct MaskN(MaskBits);

impl PartialEq for MaskN {
    /// The same lanes set. (Not the lanes' floats: a set AVX2 lane is all ones, a NaN, which
    /// equals nothing, not even itself.)
    fn eq(&self, other: &MaskN) -> bool {
        self.bits() == other.bits()
    }
}

impl Eq for MaskN {}

#[cfg(target_feature = "avx512f")]
type MaskBits = u16;
#[cfg(not(target_feature = "avx512f"))]
type MaskBits = F32xN;

#[cfg(target_feature = "avx512f")]
use safe_arch::{blend_varying_i32_m512i, blend_varying_m512, cmp_op_mask_i32, m512, m512i};

#[cfg(target_feature = "avx512f")]
impl MaskN {
    /// No lane.
    pub const NONE: MaskN = MaskN(0);

    /// The first `n` lanes.
    #[inline]
    pub fn first_lanes(n: usize) -> MaskN {
        MaskN(((1u32 << n) - 1) as u16)
    }

    /// Bit `i` set where lane `i` is.
    #[inline]
    pub fn bits(self) -> u32 {
        u32::from(self.0)
    }

    /// `if_true` in the set lanes, `if_false` elsewhere.
    #[inline]
    pub fn select(self, if_true: F32xN, if_false: F32xN) -> F32xN {
        blend_varying_m512(m512(if_false.into()), m512(if_true.into()), self.0)
            .0
            .into()
    }

    /// [`MaskN::select`] for integer lanes.
    #[inline]
    pub fn select_u32(self, if_true: U32xN, if_false: U32xN) -> U32xN {
        blend_varying_i32_m512i(m512i(if_false.into()), m512i(if_true.into()), self.0)
            .0
            .into()
    }

    /// The mask of a comparison's all-ones lanes: their sign bits, which the compiler reads
    /// straight from the mask register the comparison set.
    #[inline]
    fn of_lanes(comparison: I32xN) -> MaskN {
        use std::arch::x86_64::_MM_CMPINT_LT;
        let (lanes, zero) = (m512i(comparison.into()), m512i(I32xN::ZERO.into()));
        MaskN(cmp_op_mask_i32::<_MM_CMPINT_LT>(lanes, zero))
    }
}

#[cfg(not(target_feature = "avx512f"))]
impl MaskN {
    /// No lane.
    pub const NONE: MaskN = MaskN(F32xN::ZERO);

    /// The first `n` lanes.
    #[inline]
    pub fn first_lanes(n: usize) -> MaskN {
        let lane = F32xN::from_array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        lane.simd_lt(F32xN::splat(n as f32)).into()
    }

    /// Bit `i` set where lane `i` is.
    #[inline]
    pub fn bits(self) -> u32 {
        self.0.to_bitmask()
    }

    /// `if_true` in the set lanes, `if_false` elsewhere.
    #[inline]
    pub fn select(self, if_true: F32xN, if_false: F32xN) -> F32xN {
        self.0.select(if_true, if_false)
    }

    /// [`MaskN::select`] for integer lanes.
    #[inline]
    pub fn select_u32(self, if_true: U32xN, if_false: U32xN) -> U32xN {
        self.0.to_bits().select(if_true, if_false)
    }

    /// The mask of a comparison's all-ones lanes.
    #[inline]
    fn of_lanes(comparison: I32xN) -> MaskN {
        MaskN(from_bits(comparison))
    }
}

impl MaskN {
    /// Whether any lane is set.
    #[inline]
    pub fn any(self) -> bool {
        self.bits() != 0
    }

    /// The lanes that are set, counted.
    #[inline]
    pub fn count(self) -> u64 {
        u64::from(self.bits().count_ones())
    }

    /// Whether lane `lane` is set.
    #[inline]
    pub fn lane(self, lane: usize) -> bool {
        self.bits() & (1 << lane) != 0
    }
}

impl From<F32xN> for MaskN {
    /// The mask of a float comparison.
    #[inline]
    fn from(comparison: F32xN) -> MaskN {
        MaskN::of_lanes(wide::bytemuck::cast(comparison))
    }
}

impl From<U32xN> for MaskN {
    /// The mask of an integer comparison.
    #[inline]
    fn from(comparison: U32xN) -> MaskN {
        MaskN::of_lanes(wide::bytemuck::cast(comparison))
    }
}

impl From<I32xN> for MaskN {
    /// The mask of a signed integer comparison.
    #[inline]
    fn from(comparison: I32xN) -> MaskN {
        MaskN::of_lanes(wide::bytemuck::cast(comparison))
    }
}

/// The lanes where sphere id `a` is below `b`, compared as signed integers: ids stay below
/// 2^31, and `NO_SPHERE` (`u32::MAX`) is -1 there, below every id, so nothing is ever below
/// "no sphere" (and AVX2 compares signed integers in one instruction, unsigned ones in three).
#[inline]
pub fn id_below(a: U32xN, b: U32xN) -> MaskN {
    let (a, b): (I32xN, I32xN) = (wide::bytemuck::cast(a), wide::bytemuck::cast(b));
    a.simd_lt(b).into()
}

impl BitAnd for MaskN {
    type Output = MaskN;
    #[inline]
    fn bitand(self, rhs: MaskN) -> MaskN {
        MaskN(self.0 & rhs.0)
    }
}

impl BitOr for MaskN {
    type Output = MaskN;
    #[inline]
    fn bitor(self, rhs: MaskN) -> MaskN {
        MaskN(self.0 | rhs.0)
    }
}

impl BitOrAssign for MaskN {
    #[inline]
    fn bitor_assign(&mut self, rhs: MaskN) {
        self.0 |= rhs.0;
    }
}

impl Not for MaskN {
    type Output = MaskN;
    #[inline]
    fn not(self) -> MaskN {
        MaskN(!self.0)
    }
}

/// The instruction set `F32xN` compiles to in this build.
pub fn instruction_set() -> &'static str {
    if cfg!(target_feature = "avx512f") {
        "AVX-512, 16 lanes"
    } else if cfg!(all(target_feature = "avx2", target_feature = "fma")) {
        "AVX2, 8 lanes"
    } else if cfg!(target_feature = "avx") {
        "AVX, 8 lanes"
    } else if cfg!(target_feature = "sse2") {
        "SSE2: 8 lanes as two 4-lane halves"
    } else {
        "no SIMD: 8 lanes emulated"
    }
}

/// Whether `F32xN` is one native register in this build (false: two halves or emulated).
pub fn native_width() -> bool {
    cfg!(target_feature = "avx")
}

/// `magnitude` with the sign of `sign`, lane by lane (`f32::copysign`).
#[inline]
pub fn copysign(magnitude: F32xN, sign: F32xN) -> F32xN {
    let sign_bit = F32xN::splat(-0.0);
    (magnitude & !sign_bit) | (sign & sign_bit)
}

/// The IEEE bits of each lane, as integers.
#[inline]
pub fn to_bits(x: F32xN) -> I32xN {
    wide::bytemuck::cast(x)
}

/// Floats from IEEE bits.
#[inline]
pub fn from_bits(bits: I32xN) -> F32xN {
    wide::bytemuck::cast(bits)
}

/// Each integer lane converted to f32.
#[inline]
pub fn int_to_float(x: I32xN) -> F32xN {
    #[cfg(target_feature = "avx512f")]
    {
        F32xN::from_i32x16(x)
    }
    #[cfg(not(target_feature = "avx512f"))]
    {
        F32xN::from_i32x8(x)
    }
}

/// Each lane widened to f64 (exact), 8 lanes to a part.
#[inline]
pub fn widen(x: F32xN) -> [F64x8; F64_PARTS] {
    let a = x.to_array();
    let mut parts = [F64x8::ZERO; F64_PARTS];
    for (part, a) in parts.iter_mut().zip(a.chunks_exact(8)) {
        // Spelled out lane by lane: `array::map` is not always inlined, and this form compiles
        // to one conversion instruction.
        *part = F64x8::from_array([
            a[0] as f64,
            a[1] as f64,
            a[2] as f64,
            a[3] as f64,
            a[4] as f64,
            a[5] as f64,
            a[6] as f64,
            a[7] as f64,
        ]);
    }
    parts
}

/// Each lane rounded to f32, as `f64 as f32` does: [`widen`]'s inverse.
#[inline]
pub fn narrow(parts: [F64x8; F64_PARTS]) -> F32xN {
    let mut a = [0.0; LANES];
    for (a, part) in a.chunks_exact_mut(8).zip(parts) {
        let p = part.to_array();
        a.copy_from_slice(&[
            p[0] as f32,
            p[1] as f32,
            p[2] as f32,
            p[3] as f32,
            p[4] as f32,
            p[5] as f32,
            p[6] as f32,
            p[7] as f32,
        ]);
    }
    F32xN::from_array(a)
}

/// Records of 8 floats gathered into lanes: lane `i` of attribute `k` is
/// `records[indices[i]][k]` (8 loads and one 8x8 transpose for each 8 lanes).
#[inline(always)]
pub fn gather_records(records: &[[f32; 8]], indices: &[usize; LANES]) -> [F32xN; 8] {
    // Plain loops: `array::map` is not always inlined in this hot path.
    let transposed = |indices: &[usize]| {
        let mut rows = [wide::f32x8::ZERO; 8];
        for (row, &index) in rows.iter_mut().zip(indices) {
            *row = wide::f32x8::from_array(records[index]);
        }
        wide::f32x8::transpose(rows)
    };
    #[cfg(not(target_feature = "avx512f"))]
    {
        transposed(indices)
    }
    #[cfg(target_feature = "avx512f")]
    {
        let (low, high) = (transposed(&indices[..8]), transposed(&indices[8..]));
        let mut attributes = [F32xN::ZERO; 8];
        for ((attribute, low), high) in attributes.iter_mut().zip(low).zip(high) {
            *attribute = wide::bytemuck::cast::<[wide::f32x8; 2], F32xN>([low, high]);
        }
        attributes
    }
}

/// `LANES` `Vec3`s, one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vec3xN {
    pub x: F32xN,
    pub y: F32xN,
    pub z: F32xN,
}

impl Vec3xN {
    pub const ZERO: Vec3xN = Vec3xN {
        x: F32xN::ZERO,
        y: F32xN::ZERO,
        z: F32xN::ZERO,
    };

    #[inline]
    pub fn splat(v: Vec3) -> Vec3xN {
        Vec3xN {
            x: F32xN::splat(v.x),
            y: F32xN::splat(v.y),
            z: F32xN::splat(v.z),
        }
    }

    #[inline(always)]
    pub fn from_array(vectors: [Vec3; LANES]) -> Vec3xN {
        Vec3xN::from_fn(|lane| vectors[lane])
    }

    /// Lane `i` is `f(i)`. (A plain loop: `array::map` and `from_fn` are not always inlined.)
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> Vec3) -> Vec3xN {
        let (mut x, mut y, mut z) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
        for lane in 0..LANES {
            let v = f(lane);
            (x[lane], y[lane], z[lane]) = (v.x, v.y, v.z);
        }
        Vec3xN {
            x: F32xN::from_array(x),
            y: F32xN::from_array(y),
            z: F32xN::from_array(z),
        }
    }

    #[inline]
    pub fn to_array(self) -> [Vec3; LANES] {
        let (x, y, z) = (self.x.to_array(), self.y.to_array(), self.z.to_array());
        std::array::from_fn(|i| Vec3::new(x[i], y[i], z[i]))
    }

    #[inline]
    pub fn dot(self, rhs: Vec3xN) -> F32xN {
        (self.x * rhs.x) + (self.y * rhs.y) + (self.z * rhs.z)
    }

    #[inline]
    pub fn length(self) -> F32xN {
        self.dot(self).sqrt()
    }

    /// `if_true` in the lanes where `mask` is set, `if_false` elsewhere.
    #[inline]
    pub fn select(mask: MaskN, if_true: Vec3xN, if_false: Vec3xN) -> Vec3xN {
        Vec3xN {
            x: mask.select(if_true.x, if_false.x),
            y: mask.select(if_true.y, if_false.y),
            z: mask.select(if_true.z, if_false.z),
        }
    }
}

impl Add for Vec3xN {
    type Output = Vec3xN;
    #[inline]
    fn add(self, rhs: Vec3xN) -> Vec3xN {
        Vec3xN {
            x: self.x + rhs.x,
            y: self.y + rhs.y,
            z: self.z + rhs.z,
        }
    }
}

impl Sub for Vec3xN {
    type Output = Vec3xN;
    #[inline]
    fn sub(self, rhs: Vec3xN) -> Vec3xN {
        Vec3xN {
            x: self.x - rhs.x,
            y: self.y - rhs.y,
            z: self.z - rhs.z,
        }
    }
}

impl Neg for Vec3xN {
    type Output = Vec3xN;
    #[inline]
    fn neg(self) -> Vec3xN {
        Vec3xN {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

/// Scaling by one factor per lane (glam's `Vec3 * f32`).
impl Mul<F32xN> for Vec3xN {
    type Output = Vec3xN;
    #[inline]
    fn mul(self, rhs: F32xN) -> Vec3xN {
        Vec3xN {
            x: self.x * rhs,
            y: self.y * rhs,
            z: self.z * rhs,
        }
    }
}

/// Component by component (glam's `Vec3 * Vec3`), for colours.
impl Mul for Vec3xN {
    type Output = Vec3xN;
    #[inline]
    fn mul(self, rhs: Vec3xN) -> Vec3xN {
        Vec3xN {
            x: self.x * rhs.x,
            y: self.y * rhs.y,
            z: self.z * rhs.z,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_ops_match_glam_lane_by_lane() {
        let a: [Vec3; LANES] =
            std::array::from_fn(|i| Vec3::new(i as f32 * 0.37, -1.3, 2.0 / (i as f32 + 1.0)));
        let b: [Vec3; LANES] =
            std::array::from_fn(|i| Vec3::new(0.1, i as f32 - 3.7, 1e-3 * i as f32));
        let (a_lanes, b_lanes) = (Vec3xN::from_array(a), Vec3xN::from_array(b));
        let dots = a_lanes.dot(b_lanes).to_array();
        let lengths = a_lanes.length().to_array();
        let sums = (a_lanes + b_lanes * a_lanes.x - -b_lanes).to_array();
        for i in 0..LANES {
            assert_eq!(dots[i].to_bits(), a[i].dot(b[i]).to_bits());
            assert_eq!(lengths[i].to_bits(), a[i].length().to_bits());
            assert_eq!(sums[i], a[i] + b[i] * a[i].x - -b[i]);
        }
    }

    #[test]
    fn masks_count_and_select() {
        let all_lanes = (1u32 << LANES) - 1;
        assert_eq!(MaskN::first_lanes(3).count(), 3);
        assert_eq!(MaskN::first_lanes(LANES).count(), LANES as u64);
        assert_eq!(MaskN::NONE.count(), 0);
        assert_eq!(MaskN::first_lanes(3), MaskN::first_lanes(3));
        assert_ne!(MaskN::first_lanes(3), MaskN::first_lanes(2));
        assert_eq!(MaskN::NONE, MaskN::first_lanes(0));
        assert_eq!((!MaskN::first_lanes(3)).bits(), all_lanes & !0b111);
        let picked = MaskN::first_lanes(2)
            .select(F32xN::ONE, F32xN::ZERO)
            .to_array();
        assert_eq!(picked[..3], [1.0, 1.0, 0.0]);
        assert!(picked[3..].iter().all(|&lane| lane == 0.0));
        // 5, 6, 7, ...
        let ids = U32xN::from_array(std::array::from_fn(|lane| lane as u32 + 5));
        let low: MaskN = ids.simd_lt(U32xN::splat(7)).into();
        assert_eq!(low.bits(), 0b11);
        let picked = low.select_u32(U32xN::splat(1), U32xN::splat(2)).to_array();
        assert_eq!(picked[..3], [1, 1, 2]);
        assert!(picked[3..].iter().all(|&lane| lane == 2));
        assert!(low.lane(1) && !low.lane(2));
        // Against 6, 6, none, 0, 10, 9, 12, 13, then each id + 1 from lane 8 on.
        let others = [6, 6, u32::MAX, 0, 10, 9, 12, 13];
        let below = id_below(
            ids,
            U32xN::from_array(std::array::from_fn(|lane| {
                others.get(lane).copied().unwrap_or(lane as u32 + 6)
            })),
        );
        assert_eq!(below.bits(), 0b1101_0001 | (all_lanes & !0xff));
        assert_eq!(id_below(U32xN::splat(u32::MAX), ids).bits(), all_lanes);
    }
}
