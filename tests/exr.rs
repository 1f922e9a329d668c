//! EXR output end to end: the files `raypack render` writes, read back by `raypack diff` and
//! by the library, against the PNG of the same render.

mod common;

use std::path::Path;

use common::{files_in, raypack, stderr};
use raypack::film::exr::{read_exr, Samples};

const BOOK: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/book");

#[track_caller]
fn assert_exit(output: &std::process::Output, code: i32) {
    assert_eq!(output.status.code(), Some(code), "{}", stderr(output));
}

#[track_caller]
fn assert_contains(text: &str, part: &str) {
    assert!(text.contains(part), "{part:?} not in {text}");
}

fn stdout(output: &std::process::Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// Every book scene's EXR, scaled by 255, clamped and rounded, is its PNG exactly.
#[test]
fn the_exr_of_every_book_scene_gives_its_png_back() {
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(BOOK).unwrap() {
        let scene = entry.unwrap().path();
        let size = ["--width", "160", "--height", "120"];
        for output in ["out.png", "out.exr"] {
            let args = [
                &["render", scene.to_str().unwrap(), "-o", output][..],
                &size,
            ]
            .concat();
            assert_exit(&raypack(&args, dir.path()), 0);
        }
        let diff = raypack(
            &["diff", "out.exr", "out.png", "--max-diff", "0"],
            dir.path(),
        );
        assert_exit(&diff, 0);
        assert_contains(&stdout(&diff), "identical: 19200 (100.0000%)");
    }
}

#[test]
fn aov_channels_are_written_and_compared_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let render = |output: &str, extra: &[&str]| {
        let args = [
            &["render", "--width", "64", "--height", "48", "-o", output][..],
            extra,
        ]
        .concat();
        assert_exit(&raypack(&args, dir.path()), 0);
    };
    render("a.exr", &["--aov", "depth,normal,id,albedo"]);
    render("b.exr", &["--aov", "id", "--spp", "9"]);
    let image = read_exr(&dir.path().join("a.exr")).unwrap();
    let mut names = image.channel_names();
    names.sort_unstable();
    assert_eq!(
        names,
        ["B", "G", "N.X", "N.Y", "N.Z", "R", "Z", "albedo.B", "albedo.G", "albedo.R", "id"]
    );
    let Some(Samples::Uint(ids)) = image.channel("id") else {
        panic!("id is an integer channel");
    };
    // The book's scene: the top row is sky; at the bottom, the floor (sphere 3, id 4) in the
    // corner and the red sphere (sphere 0, id 1) in the middle.
    assert!(ids[..64].iter().all(|&id| id == 0));
    assert_eq!((ids[64 * 47], ids[64 * 47 + 32]), (4, 1));
    let depth = image.channel("Z").unwrap().to_f32();
    assert!(depth[..64].iter().all(|z| z.is_infinite()));

    // The id pass comes from the rays through the pixels' points: antialiasing leaves it be,
    // while the colours change.
    let same_ids = raypack(
        &[
            "diff",
            "a.exr",
            "b.exr",
            "--channel",
            "id",
            "--max-diff",
            "0",
        ],
        dir.path(),
    );
    assert_exit(&same_ids, 0);
    assert_contains(&stdout(&same_ids), "channels: id");
    let colours = raypack(&["diff", "a.exr", "b.exr", "--max-mse", "0"], dir.path());
    assert_exit(&colours, 1);
    assert_contains(&stdout(&colours), "R: max absolute difference");
    assert_contains(&stderr(&colours), "--max-mse 0");

    let missing = raypack(&["diff", "a.exr", "b.exr", "--channel", "Z"], dir.path());
    assert_exit(&missing, 1);
    assert_contains(&stderr(&missing), "no channel \"Z\"");
    for usage in [
        &["diff", "a.exr", "b.exr", "--heatmap", "h.png"][..],
        &["diff", "a.exr", "b.exr", "--max-diff", "nan"],
        &["diff", "a.exr", "b.exr", "--max-mse", "-1"],
    ] {
        assert_exit(&raypack(usage, dir.path()), 2);
    }
    assert!(!Path::new(&dir.path().join("h.png")).exists());
    assert_eq!(files_in(dir.path()), ["a.exr", "b.exr"]);
}

/// The header of a scanline EXR image of `width` x `height` pixels and one half-float channel,
/// and no pixels: what a hostile or broken file can claim.
fn exr_header(width: i32, height: i32) -> Vec<u8> {
    let attribute = |name: &str, kind: &str, data: &[u8]| {
        let mut bytes = [name.as_bytes(), b"\0", kind.as_bytes(), b"\0"].concat();
        bytes.extend((data.len() as i32).to_le_bytes());
        bytes.extend(data);
        bytes
    };
    let window: Vec<u8> = [0, 0, width - 1, height - 1]
        .iter()
        .flat_map(|v: &i32| v.to_le_bytes())
        .collect();
    let mut channels = b"R\0".to_vec();
    channels.extend(1i32.to_le_bytes()); // half
    channels.extend([0, 0, 0, 0]);
    channels.extend(1i32.to_le_bytes());
    channels.extend(1i32.to_le_bytes());
    channels.push(0);
    let mut bytes = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
    bytes.extend(attribute("channels", "chlist", &channels));
    bytes.extend(attribute("compression", "compression", &[0]));
    bytes.extend(attribute("dataWindow", "box2i", &window));
    bytes.extend(attribute("displayWindow", "box2i", &window));
    bytes.extend(attribute("lineOrder", "lineOrder", &[0]));
    bytes.extend(attribute("pixelAspectRatio", "float", &1f32.to_le_bytes()));
    bytes.extend(attribute("screenWindowCenter", "v2f", &[0; 8]));
    bytes.extend(attribute("screenWindowWidth", "float", &1f32.to_le_bytes()));
    bytes.push(0);
    bytes
}

#[test]
fn broken_and_hostile_exr_files_are_refused_without_allocating_what_they_claim() {
    let dir = tempfile::tempdir().unwrap();
    let render = ["render", "--width", "16", "--height", "8", "-o", "a.exr"];
    assert_exit(&raypack(&render, dir.path()), 0);
    let files: [(&str, Vec<u8>, &str); 4] = [
        // 10^10 pixels claimed in 300 bytes: refused from the header.
        (
            "huge.exr",
            exr_header(100_000, 100_000),
            "the EXR image is 100000x100000",
        ),
        (
            "truncated.exr",
            exr_header(16, 8),
            "not a readable EXR image",
        ),
        ("text.exr", b"not an image".to_vec(), "not an OpenEXR image"),
        ("empty.exr", Vec::new(), "not an OpenEXR image"),
    ];
    for (name, bytes, message) in files {
        std::fs::write(dir.path().join(name), bytes).unwrap();
        let output = raypack(&["diff", name, "a.exr"], dir.path());
        assert_exit(&output, 1);
        assert_contains(&stderr(&output), message);
    }
}

/// A NaN where the other image has a number fails every limit: it is an infinite difference.
#[test]
fn a_nan_in_an_exr_fails_the_limits() {
    use raypack::film::{self, Framebuffer};
    let dir = tempfile::tempdir().unwrap();
    let mut framebuffer = Framebuffer::new(4, 4);
    let (a, b) = (dir.path().join("a.exr"), dir.path().join("b.exr"));
    film::write(&framebuffer, &Default::default(), &a).unwrap();
    framebuffer.pixels_mut()[5].x = f32::NAN;
    film::write(&framebuffer, &Default::default(), &b).unwrap();
    let output = raypack(
        &[
            "diff",
            "a.exr",
            "b.exr",
            "--max-diff",
            "1000",
            "--max-mse",
            "1000",
        ],
        dir.path(),
    );
    assert_exit(&output, 1);
    assert_contains(&stdout(&output), "max absolute difference: inf");
}
