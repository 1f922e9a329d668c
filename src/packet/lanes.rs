//! SIMD lanes: the only file that imports `wide`.
//!
//! `wide` picks the instructions at compile time: with AVX an `f32x8` is one 256-bit register,
//! without it two SSE halves (same results, half the speed). [`Vec3x8`] is eight `glam::Vec3`s
//! in structure-of-arrays form, with glam's method names and glam's operation order (`dot` is
//! `(x x' + y y') + z z'`), so a formula reads the same in both backends and rounds the same.

use glam::Vec3;
use std::ops::{Add, BitAnd, BitOr, BitOrAssign, Mul, Neg, Not, Sub};

pub use wide::{f32x8 as F32x8, f64x8 as F64x8, i32x8 as I32x8, u32x8 as U32x8};

/// Lanes in a packet.
pub const LANES: usize = 8;

/// A lane mask: which of a packet's 8 lanes a value or a step applies to.
///
/// Comparisons of `F32x8` and `U32x8` lanes give all-ones or all-zeros lanes of their own type;
/// a `Mask8` holds those bits, so one mask can select floats, integers and vectors alike.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mask8(F32x8);

impl Mask8 {
    /// No lane.
    pub const NONE: Mask8 = Mask8(F32x8::ZERO);

    /// The first `n` lanes.
    #[inline]
    pub fn first_lanes(n: usize) -> Mask8 {
        let lane = F32x8::new([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        lane.simd_lt(F32x8::splat(n as f32)).into()
    }

    /// Whether any lane is set.
    #[inline]
    pub fn any(self) -> bool {
        self.0.any()
    }

    /// The lanes that are set, counted.
    #[inline]
    pub fn count(self) -> u64 {
        u64::from(self.bits().count_ones())
    }

    /// Bit `i` set where lane `i` is.
    #[inline]
    pub fn bits(self) -> u32 {
        self.0.to_bitmask()
    }

    /// Whether lane `lane` is set.
    #[inline]
    pub fn lane(self, lane: usize) -> bool {
        self.bits() & (1 << lane) != 0
    }

    /// `if_true` in the set lanes, `if_false` elsewhere.
    #[inline]
    pub fn select(self, if_true: F32x8, if_false: F32x8) -> F32x8 {
        self.0.select(if_true, if_false)
    }

    /// [`Mask8::select`] for integer lanes.
    #[inline]
    pub fn select_u32(self, if_true: U32x8, if_false: U32x8) -> U32x8 {
        self.0.to_bits().select(if_true, if_false)
    }
}

impl From<F32x8> for Mask8 {
    /// The mask of a float comparison.
    #[inline]
    fn from(comparison: F32x8) -> Mask8 {
        Mask8(comparison)
    }
}

impl From<U32x8> for Mask8 {
    /// The mask of an integer comparison.
    #[inline]
    fn from(comparison: U32x8) -> Mask8 {
        Mask8(F32x8::from_bits(comparison))
    }
}

impl From<I32x8> for Mask8 {
    /// The mask of a signed integer comparison.
    #[inline]
    fn from(comparison: I32x8) -> Mask8 {
        Mask8(F32x8::from_bits(wide::bytemuck::cast(comparison)))
    }
}

/// The lanes where sphere id `a` is below `b`, compared as signed integers: ids stay below
/// 2^31, and `NO_SPHERE` (`u32::MAX`) is -1 there, below every id, so nothing is ever below
/// "no sphere" (and AVX2 compares signed integers in one instruction, unsigned ones in three).
#[inline]
pub fn id_below(a: U32x8, b: U32x8) -> Mask8 {
    let (a, b): (I32x8, I32x8) = (wide::bytemuck::cast(a), wide::bytemuck::cast(b));
    a.simd_lt(b).into()
}

impl BitAnd for Mask8 {
    type Output = Mask8;
    #[inline]
    fn bitand(self, rhs: Mask8) -> Mask8 {
        Mask8(self.0 & rhs.0)
    }
}

impl BitOr for Mask8 {
    type Output = Mask8;
    #[inline]
    fn bitor(self, rhs: Mask8) -> Mask8 {
        Mask8(self.0 | rhs.0)
    }
}

impl BitOrAssign for Mask8 {
    #[inline]
    fn bitor_assign(&mut self, rhs: Mask8) {
        self.0 |= rhs.0;
    }
}

impl Not for Mask8 {
    type Output = Mask8;
    #[inline]
    fn not(self) -> Mask8 {
        Mask8(!self.0)
    }
}

/// The instruction set `F32x8` compiles to in this build.
pub fn instruction_set() -> &'static str {
    if cfg!(all(target_feature = "avx2", target_feature = "fma")) {
        "AVX2, 8 lanes"
    } else if cfg!(target_feature = "avx") {
        "AVX, 8 lanes"
    } else if cfg!(target_feature = "sse2") {
        "SSE2: 8 lanes as two 4-lane halves"
    } else {
        "no SIMD: 8 lanes emulated"
    }
}

/// Whether `F32x8` is a native 8-wide register in this build (false: two halves or emulated).
pub fn native_width() -> bool {
    cfg!(target_feature = "avx")
}

/// `magnitude` with the sign of `sign`, lane by lane (`f32::copysign`).
#[inline]
pub fn copysign(magnitude: F32x8, sign: F32x8) -> F32x8 {
    let sign_bit = F32x8::splat(-0.0);
    (magnitude & !sign_bit) | (sign & sign_bit)
}

/// The IEEE bits of each lane, as integers.
#[inline]
pub fn to_bits(x: F32x8) -> I32x8 {
    wide::bytemuck::cast(x)
}

/// Floats from IEEE bits.
#[inline]
pub fn from_bits(bits: I32x8) -> F32x8 {
    wide::bytemuck::cast(bits)
}

/// Each lane widened to f64 (exact).
#[inline]
pub fn widen(x: F32x8) -> F64x8 {
    // Spelled out lane by lane: `array::map` is not always inlined, and this form compiles to
    // one conversion instruction.
    let a = x.to_array();
    F64x8::new([
        a[0] as f64,
        a[1] as f64,
        a[2] as f64,
        a[3] as f64,
        a[4] as f64,
        a[5] as f64,
        a[6] as f64,
        a[7] as f64,
    ])
}

/// Each lane rounded to f32, as `f64 as f32` does.
#[inline]
pub fn narrow(x: F64x8) -> F32x8 {
    let a = x.to_array();
    F32x8::new([
        a[0] as f32,
        a[1] as f32,
        a[2] as f32,
        a[3] as f32,
        a[4] as f32,
        a[5] as f32,
        a[6] as f32,
        a[7] as f32,
    ])
}

/// Eight `Vec3`s, one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vec3x8 {
    pub x: F32x8,
    pub y: F32x8,
    pub z: F32x8,
}

impl Vec3x8 {
    pub const ZERO: Vec3x8 = Vec3x8 {
        x: F32x8::ZERO,
        y: F32x8::ZERO,
        z: F32x8::ZERO,
    };

    #[inline]
    pub fn splat(v: Vec3) -> Vec3x8 {
        Vec3x8 {
            x: F32x8::splat(v.x),
            y: F32x8::splat(v.y),
            z: F32x8::splat(v.z),
        }
    }

    #[inline(always)]
    pub fn from_array(vectors: [Vec3; LANES]) -> Vec3x8 {
        Vec3x8::from_fn(|lane| vectors[lane])
    }

    /// Lane `i` is `f(i)`. (A plain loop: `array::map` and `from_fn` are not always inlined.)
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> Vec3) -> Vec3x8 {
        let (mut x, mut y, mut z) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
        for lane in 0..LANES {
            let v = f(lane);
            (x[lane], y[lane], z[lane]) = (v.x, v.y, v.z);
        }
        Vec3x8 {
            x: F32x8::new(x),
            y: F32x8::new(y),
            z: F32x8::new(z),
        }
    }

    #[inline]
    pub fn to_array(self) -> [Vec3; LANES] {
        let (x, y, z) = (self.x.to_array(), self.y.to_array(), self.z.to_array());
        std::array::from_fn(|i| Vec3::new(x[i], y[i], z[i]))
    }

    #[inline]
    pub fn dot(self, rhs: Vec3x8) -> F32x8 {
        (self.x * rhs.x) + (self.y * rhs.y) + (self.z * rhs.z)
    }

    #[inline]
    pub fn length(self) -> F32x8 {
        self.dot(self).sqrt()
    }

    /// `if_true` in the lanes where `mask` is set, `if_false` elsewhere.
    #[inline]
    pub fn select(mask: Mask8, if_true: Vec3x8, if_false: Vec3x8) -> Vec3x8 {
        Vec3x8 {
            x: mask.select(if_true.x, if_false.x),
            y: mask.select(if_true.y, if_false.y),
            z: mask.select(if_true.z, if_false.z),
        }
    }
}

impl Add for Vec3x8 {
    type Output = Vec3x8;
    #[inline]
    fn add(self, rhs: Vec3x8) -> Vec3x8 {
        Vec3x8 {
            x: self.x + rhs.x,
            y: self.y + rhs.y,
            z: self.z + rhs.z,
        }
    }
}

impl Sub for Vec3x8 {
    type Output = Vec3x8;
    #[inline]
    fn sub(self, rhs: Vec3x8) -> Vec3x8 {
        Vec3x8 {
            x: self.x - rhs.x,
            y: self.y - rhs.y,
            z: self.z - rhs.z,
        }
    }
}

impl Neg for Vec3x8 {
    type Output = Vec3x8;
    #[inline]
    fn neg(self) -> Vec3x8 {
        Vec3x8 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

/// Scaling by one factor per lane (glam's `Vec3 * f32`).
impl Mul<F32x8> for Vec3x8 {
    type Output = Vec3x8;
    #[inline]
    fn mul(self, rhs: F32x8) -> Vec3x8 {
        Vec3x8 {
            x: self.x * rhs,
            y: self.y * rhs,
            z: self.z * rhs,
        }
    }
}

/// Component by component (glam's `Vec3 * Vec3`), for colours.
impl Mul for Vec3x8 {
    type Output = Vec3x8;
    #[inline]
    fn mul(self, rhs: Vec3x8) -> Vec3x8 {
        Vec3x8 {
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
        let (a8, b8) = (Vec3x8::from_array(a), Vec3x8::from_array(b));
        let dots = a8.dot(b8).to_array();
        let lengths = a8.length().to_array();
        let sums = (a8 + b8 * a8.x - -b8).to_array();
        for i in 0..LANES {
            assert_eq!(dots[i].to_bits(), a[i].dot(b[i]).to_bits());
            assert_eq!(lengths[i].to_bits(), a[i].length().to_bits());
            assert_eq!(sums[i], a[i] + b[i] * a[i].x - -b[i]);
        }
    }

    #[test]
    fn masks_count_and_select() {
        assert_eq!(Mask8::first_lanes(3).count(), 3);
        assert_eq!(Mask8::first_lanes(8).count(), 8);
        assert_eq!(Mask8::NONE.count(), 0);
        assert_eq!((!Mask8::first_lanes(3)).bits(), 0b1111_1000);
        let picked = Mask8::first_lanes(2)
            .select(F32x8::ONE, F32x8::ZERO)
            .to_array();
        assert_eq!(picked, [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let ids = U32x8::new([5, 6, 7, 8, 9, 10, 11, 12]);
        let low: Mask8 = ids.simd_lt(U32x8::splat(7)).into();
        assert_eq!(low.bits(), 0b11);
        let picked = low.select_u32(U32x8::splat(1), U32x8::splat(2)).to_array();
        assert_eq!(picked, [1, 1, 2, 2, 2, 2, 2, 2]);
        assert!(low.lane(1) && !low.lane(2));
        let below = id_below(ids, U32x8::new([6, 6, u32::MAX, 0, 10, 9, 12, 13]));
        assert_eq!(below.bits(), 0b1101_0001);
        assert_eq!(id_below(U32x8::splat(u32::MAX), ids).bits(), 0xff);
    }
}
