//! Memory: how much the process may still take, and the mapping of large blocks ahead of the
//! loops that fill them.
//!
//! How much the process may still take, so that a render too large for the machine is refused
//! before it is traced rather than killed by the allocator or the OOM killer ([`available`]):
//! three limits apply on Linux, and the smallest is what is available: the memory the kernel
//! could give without swapping (`MemAvailable`), what the process's cgroup leaves (its limit
//! less its working set, as the kubelet counts it), and what the address-space limit
//! (`ulimit -v`) leaves of the process's own address space. Each is read from /proc and /sys;
//! where none can be read (another system), nothing is known and nothing is refused.
//!
//! A big scene's spheres, the clusters' keys and the packet layout are blocks of hundreds of MB
//! that the allocator takes fresh from the kernel, so their first writes fault their pages in
//! one at a time: at 10^7 spheres some 1.8 GB, 460,000 faults, a third of the CPU time of
//! loading and building the scene. [`map_spare_capacity`] maps such a block's pages in
//! parallel before the loop that fills it, at about two thirds of the kernel's time a page.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

/// Memory the process may still take, and which limit says so.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Available {
    pub bytes: u64,
    /// The limit, for messages: `MemAvailable in /proc/meminfo`, ...
    pub limit: String,
}

/// The smallest of the limits that can be read, if any.
pub fn available() -> Option<Available> {
    let read = |path: &str| std::fs::read_to_string(path).ok();
    let memory = read("/proc/meminfo").and_then(|text| {
        Some(Available {
            bytes: kib_field(&text, "MemAvailable")?,
            limit: "MemAvailable in /proc/meminfo".to_owned(),
        })
    });
    let address_space = read("/proc/self/limits").and_then(|limits| {
        let limit = address_space_limit(&limits)?;
        let used = kib_field(&read("/proc/self/status")?, "VmSize")?;
        Some(Available {
            bytes: limit.saturating_sub(used),
            limit: format!(
                "the address-space limit (ulimit -v) of {} less the {} the process has mapped",
                bytes(limit),
                bytes(used)
            ),
        })
    });
    let cgroup = read("/proc/self/cgroup").and_then(|text| cgroup_headroom(&text));
    [memory, address_space, cgroup]
        .into_iter()
        .flatten()
        .min_by_key(|available| available.bytes)
}

/// A field of /proc/meminfo or /proc/self/status, `Name:   123 kB`, in bytes.
fn kib_field(text: &str, name: &str) -> Option<u64> {
    text.lines().find_map(|line| {
        let value = line.strip_prefix(name)?.strip_prefix(':')?;
        let kib = value
            .trim()
            .strip_suffix("kB")?
            .trim()
            .parse::<u64>()
            .ok()?;
        Some(kib * 1024)
    })
}

/// The soft limit of `Max address space` in /proc/self/limits, in bytes; `None` when
/// unlimited.
fn address_space_limit(limits: &str) -> Option<u64> {
    let line = limits
        .lines()
        .find_map(|line| line.strip_prefix("Max address space"))?;
    line.split_whitespace().next()?.parse().ok()
}

/// The files a cgroup version keeps its memory limit, usage and statistics in.
struct CgroupFiles {
    /// Where the hierarchy is mounted.
    root: &'static str,
    limit: &'static str,
    usage: &'static str,
    /// The key in `memory.stat` of the page cache the kernel reclaims first.
    inactive_file: &'static str,
}

const CGROUP_V2: CgroupFiles = CgroupFiles {
    root: "/sys/fs/cgroup",
    limit: "memory.max",
    usage: "memory.current",
    inactive_file: "inactive_file",
};

const CGROUP_V1: CgroupFiles = CgroupFiles {
    root: "/sys/fs/cgroup/memory",
    limit: "memory.limit_in_bytes",
    usage: "memory.usage_in_bytes",
    inactive_file: "total_inactive_file",
};

/// Limits of cgroup v1 at or past this are "no limit" (the kernel writes its largest page
/// count in bytes, about 2^63).
const UNLIMITED: u64 = 1 << 60;

/// What the memory cgroup of the process, and each one above it, leaves: the smallest limit
/// less working set, given `/proc/self/cgroup`.
fn cgroup_headroom(proc_self_cgroup: &str) -> Option<Available> {
    let mut smallest: Option<Available> = None;
    for (files, path) in cgroup_paths(proc_self_cgroup) {
        for folder in path.ancestors() {
            let folder = Path::new(files.root).join(folder.strip_prefix("/").unwrap_or(folder));
            let Some(headroom) = headroom(&folder, &files) else {
                continue;
            };
            if smallest.as_ref().is_none_or(|s| headroom.bytes < s.bytes) {
                smallest = Some(headroom);
            }
        }
    }
    smallest
}

/// The memory cgroup paths of the process, with their version's files: the `0::` line (v2)
/// and the line whose controllers include `memory` (v1).
fn cgroup_paths(proc_self_cgroup: &str) -> Vec<(CgroupFiles, PathBuf)> {
    proc_self_cgroup
        .lines()
        .filter_map(|line| {
            let mut fields = line.splitn(3, ':');
            let (_, controllers, path) = (fields.next()?, fields.next()?, fields.next()?);
            let files = match controllers {
                "" => CGROUP_V2,
                _ if controllers.split(',').any(|c| c == "memory") => CGROUP_V1,
                _ => return None,
            };
            Some((files, PathBuf::from(path)))
        })
        .collect()
}

/// What the cgroup at `folder` leaves: its limit less its working set (usage less the
/// inactive page cache, which the kernel reclaims before it fails an allocation).
fn headroom(folder: &Path, files: &CgroupFiles) -> Option<Available> {
    let read = |name: &str| std::fs::read_to_string(folder.join(name)).ok();
    let limit: u64 = read(files.limit)?.trim().parse().ok()?;
    if limit >= UNLIMITED {
        return None;
    }
    let usage: u64 = read(files.usage)?.trim().parse().ok()?;
    let inactive = read("memory.stat")
        .and_then(|stat| stat_field(&stat, files.inactive_file))
        .unwrap_or(0);
    let working_set = usage.saturating_sub(inactive);
    Some(Available {
        bytes: limit.saturating_sub(working_set),
        limit: format!(
            "the cgroup limit of {} in {} less the {} its processes use",
            bytes(limit),
            folder.join(files.limit).display(),
            bytes(working_set)
        ),
    })
}

/// A field of `memory.stat`, `name 1234`.
fn stat_field(stat: &str, name: &str) -> Option<u64> {
    stat.lines().find_map(|line| {
        let (key, value) = line.split_once(' ')?;
        (key == name).then(|| value.trim().parse().ok()).flatten()
    })
}

/// `bytes` for people: `3.2 GiB`, `512 MiB`, `40 KiB`.
pub fn bytes(bytes: u64) -> String {
    const KIB: f64 = 1024.0;
    let value = bytes as f64;
    if value >= KIB * KIB * KIB {
        format!("{:.1} GiB", value / (KIB * KIB * KIB))
    } else if value >= KIB * KIB {
        format!("{:.0} MiB", value / (KIB * KIB))
    } else {
        format!("{:.0} KiB", (value / KIB).ceil())
    }
}

/// Blocks smaller than this are left to fault in as they are written: mapping them would save
/// less than its calls cost.
const MAP_FROM_BYTES: usize = 1 << 20;
/// The span of one mapping call, a task of the parallel loop.
const MAP_CHUNK_BYTES: usize = 4 << 20;
/// The page of x86-64 Linux, the one system the mapping is asked of: elsewhere pages may be
/// larger, and the kernel would round a range that is not whole pages out past its block.
#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
const PAGE_BYTES: usize = 4096;

/// An empty vector with room for `len` elements, its pages mapped ([`map_spare_capacity`]): for a
/// large block that a parallel loop then fills.
pub fn with_mapped_capacity<T>(len: usize) -> Vec<T> {
    let mut vec = Vec::with_capacity(len);
    map_spare_capacity(&mut vec, len);
    vec
}

/// Maps the pages of the next `count` elements of `vec`'s spare capacity (what it has reserved
/// beyond its length), in parallel on the current rayon pool (rayon's global one outside any),
/// so that the loop that then fills them does not fault them in one by one. Nothing is written:
/// the memory reads as it did.
///
/// With `MADV_POPULATE_WRITE` (Linux 5.14 and later), the kernel faults a range's pages in
/// without trapping on each of them: on this project's 2-vCPU test machine, 1 GB of fresh pages
/// took 0.23 s on two threads this way against 0.35 s written page by page, and loading and
/// building 10^7 spheres 0.25-0.3 s less. Off x86-64 Linux this does nothing, and on an older
/// kernel it stops asking after the first refusal; the pages then fault in as they are written.
pub fn map_spare_capacity<T>(vec: &mut Vec<T>, count: usize) {
    #[cfg(all(target_os = "linux", target_arch = "x86_64"))]
    populate_write(vec, count);
    #[cfg(not(all(target_os = "linux", target_arch = "x86_64")))]
    let _ = (vec, count);
}

/// Whether the kernel has taken `MADV_POPULATE_WRITE`: it has not yet refused it.
#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
static POPULATE_WRITE_WORKS: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(true);

/// [`map_spare_capacity`] on x86-64 Linux.
#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
fn populate_write<T>(vec: &mut Vec<T>, count: usize) {
    use std::sync::atomic::Ordering::Relaxed;
    if !POPULATE_WRITE_WORKS.load(Relaxed) {
        return;
    }
    let spare = vec.spare_capacity_mut();
    let count = count.min(spare.len());
    let spare = &mut spare[..count];
    let start = spare.as_mut_ptr() as usize;
    let end = start + std::mem::size_of_val(spare);
    // Whole pages only: a partial one at either end may be shared with another block, and is
    // faulted in by the first write anyway.
    let (first, last) = (
        start.next_multiple_of(PAGE_BYTES),
        end / PAGE_BYTES * PAGE_BYTES,
    );
    if last < first + MAP_FROM_BYTES {
        return;
    }
    (first..last)
        .into_par_iter()
        .step_by(MAP_CHUNK_BYTES)
        .for_each(|begin| {
            let end = (begin + MAP_CHUNK_BYTES).min(last);
            // SAFETY: `begin..end` is whole pages within the spare capacity of `vec`, which is
            // borrowed mutably, so it is memory this process has mapped and that nothing else
            // reads or writes while this runs; MADV_POPULATE_WRITE only maps those pages (as a
            // write would, without writing), so the contents do not change. A kernel without
            // it answers EINVAL, and nothing has happened.
            #[allow(unsafe_code)]
            let answer = unsafe {
                libc::madvise(
                    begin as *mut libc::c_void,
                    end - begin,
                    libc::MADV_POPULATE_WRITE,
                )
            };
            if answer != 0 && std::io::Error::last_os_error().raw_os_error() == Some(libc::EINVAL) {
                POPULATE_WRITE_WORKS.store(false, Relaxed);
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The minor page faults of the calling thread so far, from /proc/thread-self/stat.
    #[cfg(all(target_os = "linux", target_arch = "x86_64"))]
    fn minor_faults_of_this_thread() -> u64 {
        let stat = std::fs::read_to_string("/proc/thread-self/stat").expect("stat");
        // The fields after the command name's closing parenthesis, from the third (the
        // state); minflt is the tenth.
        let after_name = stat.rsplit_once(')').expect("a command name").1;
        after_name
            .split_whitespace()
            .nth(10 - 3)
            .expect("minflt")
            .parse()
            .expect("a count")
    }

    #[test]
    #[cfg(all(target_os = "linux", target_arch = "x86_64"))]
    fn spare_capacity_is_mapped_and_what_the_vector_holds_is_kept() {
        let release = std::fs::read_to_string("/proc/sys/kernel/osrelease").expect("osrelease");
        let mut version = release
            .split(['.', '-'])
            .map(|n| n.parse::<u32>().unwrap_or(0));
        let (major, minor) = (version.next().unwrap_or(0), version.next().unwrap_or(0));
        if (major, minor) < (5, 14) {
            eprintln!("Linux {release} has no MADV_POPULATE_WRITE: nothing to check");
            return;
        }
        const LEN: usize = (64 << 20) / 8;
        let mut vec: Vec<u64> = (0..1000).collect();
        vec.reserve_exact(LEN);
        map_spare_capacity(&mut vec, LEN);
        assert!(vec.iter().copied().eq(0..1000), "the elements are kept");
        // Filled on this thread: 16,384 fresh pages would fault once each; mapped, they do not
        // (the faults are counted for this thread alone, whatever other tests do meanwhile).
        let before = minor_faults_of_this_thread();
        vec.resize(LEN, 7);
        let faults = minor_faults_of_this_thread() - before;
        assert!(
            faults < 100,
            "{faults} faults filling 64 MB of mapped pages"
        );
        assert_eq!(vec[1000..].iter().filter(|&&x| x != 7).count(), 0);
        assert!(vec[..1000].iter().copied().eq(0..1000));
    }

    /// The crate denies unsafe code rather than forbidding it, so that the `madvise` can be
    /// allowed: no other code may allow it.
    #[test]
    fn unsafe_code_is_allowed_for_the_mapping_alone() {
        fn rust_files(folder: &Path, files: &mut Vec<PathBuf>) {
            for entry in std::fs::read_dir(folder).expect("a source folder") {
                let path = entry.expect("an entry").path();
                if path.is_dir() {
                    rust_files(&path, files);
                } else if path.extension().is_some_and(|e| e == "rs") {
                    files.push(path);
                }
            }
        }
        let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut files = Vec::new();
        rust_files(&source, &mut files);
        let attribute = concat!("#[allow(", "unsafe_code)]");
        let allowed: Vec<String> = files
            .iter()
            .flat_map(|file| {
                let text = std::fs::read_to_string(file).expect("a source file");
                let name = file
                    .strip_prefix(&source)
                    .expect("under src")
                    .display()
                    .to_string();
                text.lines()
                    .filter(|line| line.trim() == attribute)
                    .map(|_| name.clone())
                    .collect::<Vec<_>>()
            })
            .collect();
        assert_eq!(allowed, ["memory.rs"], "where unsafe code is allowed");
    }

    #[test]
    fn proc_files_are_read_in_bytes() {
        let meminfo =
            "MemTotal:       24684000 kB\nMemFree:  100 kB\nMemAvailable:   23912448 kB\n";
        assert_eq!(kib_field(meminfo, "MemAvailable"), Some(23_912_448 * 1024));
        assert_eq!(kib_field(meminfo, "Mem"), None, "a whole name");
        assert_eq!(
            kib_field("VmPeak:\t  9 kB\nVmSize:\t  8 kB\n", "VmSize"),
            Some(8192)
        );
        let limits = "Limit                     Soft Limit           Hard Limit           Units     \n\
                      Max stack size            8388608              unlimited            bytes     \n\
                      Max address space         409600000            unlimited            bytes     \n";
        assert_eq!(address_space_limit(limits), Some(409_600_000));
        let unlimited = limits.replace("409600000 ", "unlimited ");
        assert_eq!(address_space_limit(&unlimited), None);
        assert_eq!(
            stat_field("anon 5\ninactive_file 300\n", "inactive_file"),
            Some(300)
        );
        assert_eq!(stat_field("total_inactive_file 7\n", "inactive_file"), None);
    }

    #[test]
    fn the_memory_cgroup_is_found_in_either_version() {
        let v1 = "9:name=systemd:/\n4:memory:/jobs/a1\n3:cpu,cpuacct:/x\n";
        let paths = cgroup_paths(v1);
        assert_eq!(paths.len(), 1);
        assert_eq!(paths[0].0.limit, "memory.limit_in_bytes");
        assert_eq!(paths[0].1, Path::new("/jobs/a1"));
        let v2 = cgroup_paths("0::/system.slice/farm.service\n");
        assert_eq!(v2[0].0.limit, "memory.max");
        assert_eq!(v2[0].1, Path::new("/system.slice/farm.service"));
        assert!(cgroup_paths("5:cpu:/\n").is_empty());
    }

    #[test]
    fn a_cgroup_leaves_its_limit_less_its_working_set() {
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, text: &str| std::fs::write(dir.path().join(name), text).unwrap();
        write("memory.max", "1073741824\n");
        write("memory.current", "600000000\n");
        write("memory.stat", "anon 400000000\ninactive_file 100000000\n");
        let found = headroom(dir.path(), &CGROUP_V2).unwrap();
        assert_eq!(found.bytes, 1_073_741_824 - 500_000_000);
        assert!(found.limit.contains("1.0 GiB"), "{}", found.limit);
        write("memory.max", "max\n");
        assert_eq!(headroom(dir.path(), &CGROUP_V2), None, "no limit");
    }

    #[test]
    fn sizes_read_in_binary_units() {
        assert_eq!(bytes(3_221_225_472), "3.0 GiB");
        assert_eq!(bytes(11_811_160_064), "11.0 GiB");
        assert_eq!(bytes(400 * 1024 * 1024), "400 MiB");
        assert_eq!(bytes(1000), "1 KiB");
    }
}
