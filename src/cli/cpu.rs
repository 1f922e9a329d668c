//! The processor check that runs before anything else: a binary built for x86-64-v3 (see
//! `.cargo/config.toml`) says which instructions the CPU lacks and exits 1, rather than dying of
//! SIGILL at the first AVX2 instruction.
//!
//! Everything here runs before the processor is known to have what the rest of the binary was
//! compiled for, and the compiler may use AVX for any code of this crate, even a copy of a
//! 16-byte value. So the check is plain integer work on `cpuid` words, its result a bit mask,
//! and the message goes out piece by piece through the standard library (compiled for the
//! baseline). `is_x86_feature_detected!` cannot serve: for a feature the build enables it
//! answers `true` without asking the processor. `.ci/run` checks all this under QEMU.

use std::io::Write;

macro_rules! feature {
    ($name:tt, $word:ident, $bit:expr, $state:ident) => {
        Feature {
            name: $name,
            compiled: cfg!(target_feature = $name),
            word: Word::$word,
            mask: 1 << $bit,
            state: State::$state,
        }
    };
}

/// The features this build may use, one bit each in a [`missing_features`] mask.
const FEATURES: &[Feature] = &[
    feature!("sse3", Leaf1Ecx, 0, Xmm),
    feature!("ssse3", Leaf1Ecx, 9, Xmm),
    feature!("fma", Leaf1Ecx, 12, Ymm),
    feature!("sse4.1", Leaf1Ecx, 19, Xmm),
    feature!("sse4.2", Leaf1Ecx, 20, Xmm),
    feature!("movbe", Leaf1Ecx, 22, Xmm),
    feature!("popcnt", Leaf1Ecx, 23, Xmm),
    feature!("avx", Leaf1Ecx, 28, Ymm),
    feature!("f16c", Leaf1Ecx, 29, Ymm),
    feature!("bmi1", Leaf7Ebx, 3, Xmm),
    feature!("avx2", Leaf7Ebx, 5, Ymm),
    feature!("bmi2", Leaf7Ebx, 8, Xmm),
    feature!("avx512f", Leaf7Ebx, 16, Zmm),
    feature!("avx512dq", Leaf7Ebx, 17, Zmm),
    feature!("avx512bw", Leaf7Ebx, 30, Zmm),
    feature!("avx512vl", Leaf7Ebx, 31, Zmm),
    feature!("lzcnt", ExtendedEcx, 5, Xmm),
];

/// A feature by its `rustc` name: whether this build uses it, where `cpuid` reports it, and
/// which register state the operating system must save for it to be usable.
struct Feature {
    name: &'static str,
    compiled: bool,
    word: Word,
    /// The feature's bit in `word`.
    mask: u32,
    state: State,
}

#[derive(Clone, Copy)]
enum Word {
    Leaf1Ecx,
    Leaf7Ebx,
    ExtendedEcx,
}

/// The register file a feature uses: 128-bit registers are always saved; 256- and 512-bit ones
/// only where the operating system has enabled their state in XCR0.
#[derive(Clone, Copy)]
enum State {
    Xmm,
    Ymm,
    Zmm,
}

/// One bit per entry of `FEATURES` (the first is bit 0) that this build uses and the processor
/// lacks; 0 when the processor runs this binary.
#[inline(never)]
pub fn missing_features() -> u32 {
    let cpu = Cpu::detect();
    let mut missing = 0;
    for (bit, feature) in bits().zip(FEATURES) {
        if feature.compiled && !cpu.has(feature) {
            missing |= bit;
        }
    }
    missing
}

/// The bits of a mask, one per entry of `FEATURES`, by doubling: a variable shift would be a
/// BMI2 instruction in this build.
fn bits() -> impl Iterator<Item = u32> {
    std::iter::successors(Some(1u32), |bit| bit.checked_add(*bit))
}

/// Writes why this processor cannot run the binary and ends the process with exit code 1.
#[cold]
#[inline(never)]
pub fn refuse(missing: u32) -> ! {
    // If stderr is closed there is nothing left to tell; the exit code still says it.
    let _ = write_refusal(&mut std::io::stderr(), missing);
    std::process::exit(1)
}

fn write_refusal(out: &mut dyn Write, missing: u32) -> std::io::Result<()> {
    out.write_all(b"raypack: this binary uses instructions this processor does not have (")?;
    let mut separator: &[u8] = b"";
    for (bit, feature) in bits().zip(FEATURES) {
        if missing & bit != 0 {
            out.write_all(separator)?;
            out.write_all(feature.name.as_bytes())?;
            separator = b", ";
        }
    }
    out.write_all(
        b"); raypack builds for x86-64-v3 by default (AVX2 and FMA: Intel Haswell, AMD Zen or \
          newer). Build it for this machine with: \
          RUSTFLAGS=\"-C target-cpu=native\" cargo install --path .\n",
    )
}

/// What `cpuid` and XCR0 report.
struct Cpu {
    leaf1_ecx: u32,
    leaf7_ebx: u32,
    extended_ecx: u32,
    /// XCR0: the register states the operating system saves across context switches.
    saved_states: u64,
}

impl Cpu {
    #[cfg(target_arch = "x86_64")]
    // `cpuid` exists on every x86-64 processor; older toolchains declare it unsafe.
    #[allow(unused_unsafe)]
    fn detect() -> Cpu {
        use std::arch::x86_64::__cpuid_count;
        let cpuid = |leaf, subleaf| unsafe { __cpuid_count(leaf, subleaf) };
        let max_leaf = cpuid(0, 0).eax;
        let max_extended = cpuid(0x8000_0000, 0).eax;
        let leaf1_ecx = cpuid(1, 0).ecx;
        let osxsave = leaf1_ecx & 1 << 27 != 0;
        Cpu {
            leaf1_ecx,
            leaf7_ebx: if max_leaf >= 7 { cpuid(7, 0).ebx } else { 0 },
            extended_ecx: if max_extended >= 0x8000_0001 {
                cpuid(0x8000_0001, 0).ecx
            } else {
                0
            },
            saved_states: if osxsave { xcr0() } else { 0 },
        }
    }

    /// Other architectures are compiled for their baseline unless the builder asks otherwise,
    /// and none of the features above is theirs.
    #[cfg(not(target_arch = "x86_64"))]
    fn detect() -> Cpu {
        Cpu {
            leaf1_ecx: 0,
            leaf7_ebx: 0,
            extended_ecx: 0,
            saved_states: 0,
        }
    }

    fn has(&self, feature: &Feature) -> bool {
        let word = match feature.word {
            Word::Leaf1Ecx => self.leaf1_ecx,
            Word::Leaf7Ebx => self.leaf7_ebx,
            Word::ExtendedEcx => self.extended_ecx,
        };
        // XCR0 bits: 1 SSE, 2 AVX (upper halves of ymm), 5-7 AVX-512 (opmasks, zmm).
        let state: u64 = match feature.state {
            State::Xmm => 0,
            State::Ymm => 0b110,
            State::Zmm => 0b1110_0110,
        };
        word & feature.mask != 0 && self.saved_states & state == state
    }
}

/// XCR0, read only when CPUID reports OSXSAVE (the OS has enabled XSAVE).
#[cfg(target_arch = "x86_64")]
fn xcr0() -> u64 {
    let (low, high): (u32, u32);
    // SAFETY: OSXSAVE makes XGETBV available, and reading XCR0 has no side effects. (Assembly,
    // since `_xgetbv` requires the `xsave` target feature, which a baseline build lacks.)
    unsafe {
        std::arch::asm!(
            "xgetbv",
            in("ecx") 0,
            out("eax") low,
            out("edx") high,
            options(nomem, nostack, preserves_flags)
        );
    }
    u64::from(high) << 32 | u64::from(low)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refusal(missing: u32) -> String {
        let mut out = Vec::new();
        write_refusal(&mut out, missing).unwrap();
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn the_processor_that_runs_the_tests_has_what_the_build_uses() {
        assert_eq!(missing_features(), 0, "{}", refusal(missing_features()));
    }

    #[test]
    fn the_refusal_names_the_missing_features_and_the_way_out() {
        let bit = |name| 1 << FEATURES.iter().position(|f| f.name == name).unwrap();
        let message = refusal(bit("avx2") | bit("fma"));
        assert!(message.contains("(fma, avx2)"), "{message}");
        assert!(message.contains("target-cpu=native"), "{message}");
    }

    #[test]
    fn a_cpu_without_the_os_saving_ymm_has_no_avx() {
        let avx = FEATURES.iter().find(|f| f.name == "avx").unwrap();
        let cpu = |saved_states| Cpu {
            leaf1_ecx: 1 << 28,
            leaf7_ebx: 0,
            extended_ecx: 0,
            saved_states,
        };
        assert!(cpu(0b111).has(avx));
        assert!(!cpu(0b011).has(avx));
    }
}
