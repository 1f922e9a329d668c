//! Renders too large for the memory available are refused before anything is traced, with the
//! figure they need, rather than aborted by a failed allocation.

use std::path::Path;
use std::process::{Command, Output};

/// `raypack ARGS` in `dir` under an address-space limit (`ulimit -v`) of `kib` KiB.
fn raypack_within(dir: &Path, kib: u64, args: &[&str]) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {kib} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_raypack"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// The names in `dir`.
fn names(dir: &Path) -> Vec<String> {
    let entries = std::fs::read_dir(dir).unwrap();
    entries
        .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn an_image_larger_than_the_address_space_left_is_refused_before_tracing() {
    let dir = tempfile::tempdir().unwrap();
    let largest = ["render", "--width", "32768", "--height", "8192"];
    let every_aov = ["--aov", "depth,normal,id,albedo", "-o", "big.exr"];
    for (extra, figure) in [
        (
            &["-o", "big.png"][..],
            "a 32768x8192 image needs about 3.0 GiB of memory (12 bytes a pixel for the framebuffer, and 132 bytes a sphere for 4 spheres)",
        ),
        (
            &every_aov,
            "needs about 11.0 GiB of memory (44 bytes a pixel for the framebuffer and the AOVs, and 132 bytes a sphere for 4 spheres)",
        ),
    ] {
        let output = raypack_within(dir.path(), 400_000, &[&largest[..], extra].concat());
        let message = stderr(&output);
        assert_eq!(output.status.code(), Some(1), "{:?}: {message}", output.status);
        assert!(message.contains(figure), "{figure:?} in {message}");
        assert!(message.contains("the address-space limit (ulimit -v)"), "{message}");
        assert!(message.contains("render it smaller"), "{message}");
        assert!(names(dir.path()).is_empty(), "{:?}", names(dir.path()));
    }
    // What fits renders under the same limit, every output variable with it.
    let small = [
        "render",
        "--width",
        "320",
        "--height",
        "240",
        "-o",
        "small.exr",
    ];
    let output = raypack_within(dir.path(), 400_000, &[&small[..], &every_aov[..2]].concat());
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(names(dir.path()), ["small.exr"]);
}

#[test]
fn a_refusal_counts_the_spheres_where_they_need_the_memory() {
    let dir = tempfile::tempdir().unwrap();
    let generated = Command::new(env!("CARGO_BIN_EXE_raypack"))
        .args(["generate", "field", "--spheres", "2500000"])
        .args(["-o", "field.toml", "--ply", "field.ply"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(generated.status.success(), "{}", stderr(&generated));
    // The 95 MiB of spheres load within the limit; what rendering them takes does not fit.
    let tiny = ["--width", "16", "--height", "16", "-o", "field.png"];
    let output = raypack_within(
        dir.path(),
        450_000,
        &[&["render", "field.toml"][..], &tiny].concat(),
    );
    let message = stderr(&output);
    assert_eq!(
        output.status.code(),
        Some(1),
        "{:?}: {message}",
        output.status
    );
    // 16 x 16 pixels of 12 bytes, and for each sphere two tree nodes of 32 bytes, its place in
    // the tree's order (4) and its packet constants and shading record (32 each): the spheres
    // are nearly all of it.
    let figure = "a 16x16 image needs about 315 MiB of memory (12 bytes a pixel for the \
                  framebuffer, and 132 bytes a sphere for 2500000 spheres)";
    assert!(message.contains(figure), "{figure:?} in {message}");
    assert!(!dir.path().join("field.png").exists());
}
