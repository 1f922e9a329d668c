//! The `raypack` binary as scripts see it: exit codes, messages, files written or not.

use std::path::Path;
use std::process::{Command, Output};

use crate::common::{files_in, raypack, stderr};

const SMALL_SCENE: &str = "[render]\nwidth = 20\nheight = 10\n\n[[spheres]]\ncenter = [0, 0, 3]\n\
radius = 1\ncolor = [255, 0, 0]\n\n[[lights]]\ntype = \"ambient\"\nintensity = 1\n";

#[test]
fn renders_the_built_in_scene_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let out = raypack(&["render", "--width", "24", "--height", "12"], dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    let image = image::open(dir.path().join("render.png")).unwrap();
    assert_eq!((image.width(), image.height()), (24, 12));
    // The summary line: size, backend, SIMD, rays by kind, the rate (Mrays/s or slower units).
    let summary = stderr(&out);
    for part in [
        "24x12",
        "packet",
        "primary",
        "shadow",
        "reflection",
        "rays/s",
    ] {
        assert!(summary.contains(part), "{part:?} missing from {summary:?}");
    }
}

#[test]
fn stats_json_has_the_documented_keys() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SMALL_SCENE).unwrap();
    for backend in ["scalar", "packet"] {
        let out = raypack(
            &[
                "render",
                "s.toml",
                "-o",
                "s.ppm",
                "--backend",
                backend,
                "--stats",
                "json",
                "--threads",
                "1",
            ],
            dir.path(),
        );
        assert!(out.status.success(), "{}", stderr(&out));
        let first = String::from_utf8_lossy(&out.stdout)
            .lines()
            .next()
            .map(str::to_owned);
        let stats: serde_json::Value = serde_json::from_str(&first.unwrap()).unwrap();
        assert_eq!(stats["scene"], "s.toml");
        assert_eq!(stats["backend"], backend);
        assert_eq!(
            (stats["width"].as_u64(), stats["height"].as_u64()),
            (Some(20), Some(10))
        );
        assert_eq!(stats["threads"], 1);
        assert_eq!(stats["rays_primary"], 200);
        // No point or directional light: no shadow rays; nothing reflective: no bounces.
        assert_eq!(
            (
                stats["rays_shadow"].as_u64(),
                stats["rays_reflection"].as_u64()
            ),
            (Some(0), Some(0))
        );
        assert!(stats["seconds"].as_f64().unwrap() > 0.0);
        assert!(stats["mrays_per_s"].as_f64().unwrap() > 0.0);
        let ppm = std::fs::read(dir.path().join("s.ppm")).unwrap();
        assert!(ppm.starts_with(b"P6"), "binary PPM");
    }
}

#[test]
fn a_bad_scene_exits_3_names_file_and_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let scene = SMALL_SCENE.replace("radius = 1", "radius = -2");
    std::fs::write(dir.path().join("bad.toml"), scene).unwrap();
    let out = raypack(&["render", "bad.toml", "-o", "out.png"], dir.path());
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    let message = stderr(&out);
    assert!(
        message.contains("bad.toml:7:10: spheres[0].radius"),
        "{message}"
    );
    assert!(
        message.contains("> 0") && message.contains("-2"),
        "{message}"
    );
    assert_eq!(
        files_in(dir.path()),
        ["bad.toml"],
        "no image, no temporary file"
    );
}

#[test]
fn a_failed_render_keeps_the_previous_image() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("out.png"), b"previous").unwrap();
    std::fs::write(dir.path().join("bad.toml"), "[render]\nwidth = 0\n").unwrap();
    let out = raypack(&["render", "bad.toml", "-o", "out.png"], dir.path());
    assert_eq!(out.status.code(), Some(3));
    assert_eq!(
        std::fs::read(dir.path().join("out.png")).unwrap(),
        b"previous"
    );
}

#[test]
fn a_missing_scene_file_or_a_directory_is_an_io_failure() {
    let dir = tempfile::tempdir().unwrap();
    for target in ["nope.toml", "."] {
        for command in ["render", "check"] {
            let out = raypack(&[command, target], dir.path());
            assert_eq!(out.status.code(), Some(1), "{target}: {}", stderr(&out));
            assert!(stderr(&out).contains(target), "{}", stderr(&out));
        }
    }
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn a_scene_file_that_never_ends_is_refused_at_the_size_cap() {
    let dir = tempfile::tempdir().unwrap();
    // Under a limit of 2 GB of address space a reader without a cap fails instead of taking
    // the machine's memory.
    let out = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 2000000 && exec \"$0\" check /dev/zero")
        .arg(env!("CARGO_BIN_EXE_raypack"))
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("/dev/zero: is larger than 256 MiB"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn usage_errors_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["render", "-o", "out.jpg"][..],
        &["render", "--width", "0"],
        &["render", "--depth", "65"],
        &["render", "--backend", "gpu"],
        &["render", "--width", "32768", "--height", "32768"],
        &["render", "--threads", "1025"],
        &["render", "--spp", "0"],
        &["render", "--spp", "4097"],
        &["render", "--aov", "depth", "-o", "out.png"],
        &["render", "--aov", "depth,colour", "-o", "out.exr"],
        &["frobnicate"],
        &["check"],
    ] {
        let out = raypack(args, dir.path());
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
    }
    let out = raypack(&["render", "-o", "out.jpg"], dir.path());
    assert!(
        stderr(&out).contains(".png, .ppm or .exr"),
        "{}",
        stderr(&out)
    );
    let out = raypack(&["render", "--aov", "depth", "-o", "out.png"], dir.path());
    assert!(
        stderr(&out).contains("--aov needs an EXR output"),
        "{}",
        stderr(&out)
    );
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn missing_output_folders_are_created_and_one_that_cannot_be_fails_before_tracing() {
    let dir = tempfile::tempdir().unwrap();
    let out = raypack(
        &[
            "render",
            "-o",
            "new/nested/x.png",
            "--width",
            "8",
            "--height",
            "6",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(dir.path().join("new/nested/x.png").is_file());
    std::fs::write(dir.path().join("file"), b"not a folder").unwrap();
    let out = raypack(&["render", "-o", "file/sub/x.png"], dir.path());
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("cannot create the output folder file/sub"),
        "{}",
        stderr(&out)
    );
    assert!(!stderr(&out).contains("Mrays/s"), "nothing was traced");
}

#[test]
fn an_output_folder_that_cannot_be_written_fails_before_tracing() {
    let dir = tempfile::tempdir().unwrap();
    let small = ["--width", "8", "--height", "6", "--stats", "json"];
    let orbit = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/animation/orbit.toml");
    // No one, root included, may create a file in /sys.
    for args in [
        &["render", orbit, "-o", "/sys/{frame}.png", "--frames", "0-3"][..],
        &["render", "-o", "/sys/x.png"],
    ] {
        let out = raypack(&[args, &small].concat(), dir.path());
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", stderr(&out));
        assert!(
            stderr(&out).contains("cannot write to the output folder /sys: "),
            "{args:?}: {}",
            stderr(&out)
        );
        // Nothing was traced: no image failed, no summary.
        assert!(out.stdout.is_empty(), "{args:?}: {:?}", out.stdout);
        assert!(!stderr(&out).contains("images in"), "{}", stderr(&out));
    }
}

#[test]
fn check_reports_every_scene_and_exits_3_if_any_is_invalid() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("good.toml"), SMALL_SCENE).unwrap();
    std::fs::write(dir.path().join("bad.toml"), "[[lights]]\ntype = \"spot\"\n").unwrap();
    let out = raypack(&["check", "good.toml", "bad.toml"], dir.path());
    assert_eq!(out.status.code(), Some(3));
    let message = stderr(&out);
    assert!(message.contains("good.toml: ok"), "{message}");
    assert!(message.contains("bad.toml:2:"), "{message}");
    assert!(message.contains("spot"), "{message}");
    let out = raypack(&["check", "good.toml"], dir.path());
    assert!(out.status.success());
}

#[test]
fn diff_reports_and_enforces_limits() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = image::RgbImage::new(4, 2);
    let mut b = a.clone();
    a.put_pixel(1, 0, image::Rgb([10, 10, 10]));
    b.put_pixel(1, 0, image::Rgb([12, 10, 10]));
    b.put_pixel(3, 1, image::Rgb([0, 1, 0]));
    a.save(dir.path().join("a.png")).unwrap();
    b.save(dir.path().join("b.png")).unwrap();

    let out = raypack(
        &["diff", "a.png", "b.png", "--heatmap", "heat.png"],
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(report.contains("pixels: 8"), "{report}");
    assert!(report.contains("identical: 6 (75.0000%)"), "{report}");
    assert!(report.contains("off by more than 1: 1"), "{report}");
    assert!(report.contains("max channel difference: 2"), "{report}");
    // The histogram in powers of two of levels, every bucket a line, and where the heatmap is.
    let histogram: Vec<&str> = report
        .lines()
        .skip_while(|line| !line.starts_with("histogram"))
        .skip(1)
        .take_while(|line| line.starts_with("  "))
        .collect();
    let buckets: Vec<&str> = histogram.iter().map(|line| line.trim()).collect();
    assert_eq!(buckets.len(), 9, "{report}");
    assert_eq!(buckets[0], "0: 6 (75.0000%)");
    assert_eq!(buckets[1], "1: 1 (12.5000%)");
    assert_eq!(buckets[2], "2-3: 1 (12.5000%)");
    assert_eq!(buckets[8], "128-255: 0 (0.0000%)");
    assert!(report.contains("heatmap written to heat.png"), "{report}");
    let heat = image::open(dir.path().join("heat.png")).unwrap().to_rgb8();
    assert_eq!(heat.get_pixel(0, 0).0, [0, 0, 0], "equal pixels are black");
    assert_ne!(heat.get_pixel(1, 0).0, [0, 0, 0]);

    for (args, code) in [
        (&["--max-diff", "2"][..], 0),
        (&["--max-diff", "1"], 1),
        (&["--min-identical", "75"], 0),
        (&["--min-identical", "80"], 1),
    ] {
        let out = raypack(
            &[&["diff", "a.png", "b.png"][..], args].concat(),
            dir.path(),
        );
        assert_eq!(out.status.code(), Some(code), "{args:?}: {}", stderr(&out));
    }
    image::RgbImage::new(3, 3)
        .save(dir.path().join("c.png"))
        .unwrap();
    let out = raypack(&["diff", "a.png", "c.png"], dir.path());
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("differ in size"), "{}", stderr(&out));
}

#[test]
fn version_names_the_simd_instruction_set() {
    let out = raypack(&["--version"], Path::new("."));
    let version = String::from_utf8_lossy(&out.stdout);
    assert!(version.contains("lanes"), "{version}");
}

#[test]
fn diff_help_says_what_a_and_b_are() {
    let out = raypack(&["diff", "--help"], Path::new("."));
    let help = String::from_utf8_lossy(&out.stdout);
    for part in [
        "<A>  The first image: PNG, PPM or EXR",
        "<B>  The second image",
    ] {
        assert!(help.contains(part), "{part:?} in {help}");
    }
}

#[test]
fn help_documents_the_exit_codes() {
    let out = raypack(&["render", "--help"], Path::new("."));
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(help.contains("3 invalid scene"), "{help}");
}

/// Runs `raypack ARGS` with its stdout a pipe that is already closed, as `| head -1` leaves it.
fn with_closed_stdout(args: &[&str], dir: &Path) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_raypack"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    child.wait_with_output().unwrap()
}

#[test]
fn a_closed_stdout_changes_neither_the_work_nor_the_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let small = ["--width", "8", "--height", "6"];
    let out = raypack(
        &[&["render", "-o", "a.png"][..], &small].concat(),
        dir.path(),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let diff = with_closed_stdout(&["diff", "a.png", "a.png"], dir.path());
    assert_eq!(diff.status.code(), Some(0), "{}", stderr(&diff));
    assert!(!stderr(&diff).contains("panicked"), "{}", stderr(&diff));
    let limit = with_closed_stdout(&["diff", "a.png", "a.png", "--max-diff", "0"], dir.path());
    assert_eq!(limit.status.code(), Some(0), "{}", stderr(&limit));

    let args = [&["render", "-o", "b.png", "--stats", "json"][..], &small].concat();
    let render = with_closed_stdout(&args, dir.path());
    assert_eq!(render.status.code(), Some(0), "{}", stderr(&render));
    assert!(dir.path().join("b.png").exists());
    let orbit = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/animation/orbit.toml");
    let batch = [
        orbit,
        "-o",
        "{frame}.png",
        "--frames",
        "0-3",
        "--stats",
        "json",
    ];
    let render = with_closed_stdout(&[&["render"][..], &batch, &small].concat(), dir.path());
    assert_eq!(render.status.code(), Some(0), "{}", stderr(&render));
    assert!((0..4).all(|frame| dir.path().join(format!("{frame}.png")).exists()));

    let bench = [
        "bench",
        "--runs",
        "1",
        "--warmup",
        "0",
        "--threads",
        "1",
        "--no-replay",
    ];
    let bench = with_closed_stdout(&[&bench[..], &small].concat(), dir.path());
    assert_eq!(bench.status.code(), Some(0), "{}", stderr(&bench));
}

#[test]
fn diff_says_huge_limits_in_a_few_characters() {
    use raypack::film::{self, Framebuffer};
    let dir = tempfile::tempdir().unwrap();
    let mut framebuffer = Framebuffer::new(2, 2);
    let write = |framebuffer: &Framebuffer, name: &str| {
        let path = dir.path().join(name);
        film::write(framebuffer, &Default::default(), &path, &Default::default()).unwrap();
    };
    write(&framebuffer, "a.exr");
    framebuffer.pixels_mut()[1].x = f32::INFINITY;
    write(&framebuffer, "b.exr");
    let limits = ["--max-diff", "1e300", "--max-mse", "1e300"];
    let out = raypack(
        &[&["diff", "a.exr", "b.exr"][..], &limits].concat(),
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert_eq!(
        stderr(&out),
        "raypack: images differ: max difference inf > --max-diff 1e300; MSE inf > --max-mse 1e300\n"
    );
}

/// Runs `raypack ARGS` with its stderr a file that takes no byte, as `2>/dev/full` gives it.
fn with_full_stderr(args: &[&str], dir: &Path) -> Output {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    Command::new(env!("CARGO_BIN_EXE_raypack"))
        .args(args)
        .current_dir(dir)
        .stderr(full)
        .output()
        .unwrap()
}

#[test]
fn a_stderr_that_cannot_be_written_changes_neither_the_work_nor_the_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let small = ["--width", "8", "--height", "6"];
    let orbit = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/animation/orbit.toml");
    let batch = [&["render", orbit, "-o", "pp/{frame:02}.png"][..], &small].concat();
    let out = with_full_stderr(&batch, dir.path());
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(files_in(&dir.path().join("pp")).len(), 64);
    let single = [&["render", "-o", "a.png"][..], &small].concat();
    assert_eq!(with_full_stderr(&single, dir.path()).status.code(), Some(0));
    assert!(dir.path().join("a.png").is_file());
    std::fs::write(dir.path().join("one.toml"), SMALL_SCENE).unwrap();
    let check = with_full_stderr(&["check", "one.toml"], dir.path());
    assert_eq!(check.status.code(), Some(0));
    // A failure keeps its exit code, though its message is lost.
    let missing = with_full_stderr(&["check", "nope.toml"], dir.path());
    assert_eq!(missing.status.code(), Some(1));
    let bench = [
        &["bench", "--runs", "1", "--warmup", "0", "--threads", "1"][..],
        &["--no-replay"],
        &small,
    ]
    .concat();
    assert_eq!(with_full_stderr(&bench, dir.path()).status.code(), Some(0));
}

#[test]
fn diff_reads_images_up_to_the_size_raypack_writes() {
    let dir = tempfile::tempdir().unwrap();
    // Headers only: the decoder's limits are checked before any pixel is read.
    std::fs::write(dir.path().join("cap.ppm"), b"P6\n16384 16384\n255\n").unwrap();
    std::fs::write(dir.path().join("over.ppm"), b"P6\n32769 1\n255\n").unwrap();
    let out = raypack(&["diff", "cap.ppm", "cap.ppm"], dir.path());
    assert_eq!(out.status.code(), Some(1));
    let message = stderr(&out);
    assert!(message.contains("cap.ppm"), "{message}");
    assert!(!message.to_lowercase().contains("limit"), "{message}");
    let out = raypack(&["diff", "over.ppm", "over.ppm"], dir.path());
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("limit"), "{}", stderr(&out));
}

#[test]
fn diff_limits_must_be_numbers_in_range() {
    let dir = tempfile::tempdir().unwrap();
    let image = image::RgbImage::new(2, 2);
    image.save(dir.path().join("a.png")).unwrap();
    for value in ["nan", "NaN", "inf", "-inf", "-1", "100.5", "1e3", "x"] {
        let limit = format!("--min-identical={value}");
        let out = raypack(&["diff", "a.png", "a.png", &limit], dir.path());
        assert_eq!(out.status.code(), Some(2), "{value}: {}", stderr(&out));
        assert!(
            stderr(&out).contains("0 to 100"),
            "{value}: {}",
            stderr(&out)
        );
    }
    for value in ["0", "100", "99.99"] {
        let out = raypack(
            &["diff", "a.png", "a.png", "--min-identical", value],
            dir.path(),
        );
        assert_eq!(out.status.code(), Some(0), "{value}: {}", stderr(&out));
    }
}

#[test]
fn messages_say_each_thing_once_and_plainly() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("folder.png")).unwrap();
    // The cause of an I/O error once, not twice.
    let out = raypack(&["diff", "folder.png", "folder.png"], dir.path());
    assert_eq!(out.status.code(), Some(1));
    let message = stderr(&out);
    assert_eq!(message.matches("os error 21").count(), 1, "{message}");
    // The pattern as written, not a stand-in for its placeholders.
    let out = raypack(&["render", "-o", "out/{scene}.gif"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("out/{scene}.gif: unsupported image format"),
        "{}",
        stderr(&out)
    );
    // A lone frame item is quoted once, by the command line.
    let out = raypack(&["render", "--frames", "9-2"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(stderr(&out).matches("9-2").count(), 1, "{}", stderr(&out));
    // One sphere, one light.
    std::fs::write(dir.path().join("one.toml"), SMALL_SCENE).unwrap();
    let out = raypack(&["check", "one.toml"], dir.path());
    assert!(
        stderr(&out).contains("ok: 20x10, 1 sphere, 1 light, 1 frame;"),
        "{}",
        stderr(&out)
    );
    // An unknown key is cut short like a value.
    let long_key = "k".repeat(10_000_000);
    std::fs::write(
        dir.path().join("key.toml"),
        format!("[render]\n{long_key} = 1\n"),
    )
    .unwrap();
    let out = raypack(&["check", "key.toml"], dir.path());
    assert_eq!(out.status.code(), Some(3));
    assert!(out.stderr.len() < 1000, "{} bytes", out.stderr.len());
    assert!(
        stderr(&out).contains("kkk ..."),
        "{}",
        &stderr(&out)[..200.min(out.stderr.len())]
    );
}

#[test]
fn a_write_error_names_the_image_and_its_folder_not_a_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("file"), b"not a folder").unwrap();
    let image = image::RgbImage::new(2, 2);
    let path = dir.path().join("file/x.png");
    let error = raypack::film::write_image(&image, &path).unwrap_err();
    let message = error.to_string();
    let folder = dir.path().join("file");
    let expected = format!(
        "{}: cannot create a temporary file in {}: ",
        path.display(),
        folder.display()
    );
    assert!(message.starts_with(&expected), "{message}");
    assert!(!message.contains(".raypack-"), "{message}");
}

#[test]
fn likely_mistakes_in_valid_scenes_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let fractions = SMALL_SCENE.replace("[255, 0, 0]", "[1, 0, 0]");
    std::fs::write(dir.path().join("fractions.toml"), fractions).unwrap();
    let out = raypack(&["render", "fractions.toml", "-o", "a.png"], dir.path());
    assert!(out.status.success());
    assert!(
        stderr(&out).contains("warning: fractions.toml: every colour is at most 1"),
        "{}",
        stderr(&out)
    );

    let square = format!("{SMALL_SCENE}\n[camera]\nviewport = [2, 1]\n");
    std::fs::write(dir.path().join("viewport.toml"), square).unwrap();
    let stretched = ["render", "viewport.toml", "-o", "b.png", "--width", "10"];
    let out = raypack(&stretched, dir.path());
    assert!(out.status.success());
    assert!(
        stderr(&out).contains("warning: viewport.toml: the image is 10x10"),
        "{}",
        stderr(&out)
    );
    assert!(stderr(&out).contains("stretched"), "{}", stderr(&out));
    // The scene's own aspect, or no explicit viewport: no warning.
    for args in [
        &[
            "render",
            "viewport.toml",
            "-o",
            "c.png",
            "--width",
            "40",
            "--height",
            "20",
        ][..],
        &["render", "one.toml", "-o", "d.png", "--width", "10"],
    ] {
        std::fs::write(dir.path().join("one.toml"), SMALL_SCENE).unwrap();
        let out = raypack(args, dir.path());
        assert!(out.status.success(), "{}", stderr(&out));
        assert!(
            !stderr(&out).contains("warning"),
            "{args:?}: {}",
            stderr(&out)
        );
    }
}

/// A log hears of a frame still tracing whenever nothing was written for `--progress-every`:
/// the share traced, the estimate, a rate that is not zero; `--quiet` silences it.
#[test]
fn a_long_frame_writes_progress_lines_to_a_log() {
    let dir = tempfile::tempdir().unwrap();
    let generated = raypack(
        &[
            "generate",
            "field",
            "--spheres",
            "20000",
            "--seed",
            "3",
            "-o",
            "f.toml",
        ],
        dir.path(),
    );
    assert!(generated.status.success(), "{}", stderr(&generated));
    let args = [
        "render",
        "f.toml",
        "--width",
        "480",
        "--height",
        "270",
        "--spp",
        "16",
        "--threads",
        "1",
        "--progress-every",
        "0.02",
        "-o",
        "f.png",
    ];
    let out = raypack(&args, dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    let log = stderr(&out);
    // Lines of the loading and building before the first ray say so; then the tracing's.
    let lines: Vec<&str> = log
        .lines()
        .filter(|l| !l.contains("loading and preparing"))
        .filter(|l| !l.starts_with("f.png: "))
        .collect();
    assert!(!lines.is_empty(), "no progress line in {log:?}");
    for line in &lines {
        assert!(
            line.contains("% traced in") && line.contains("rays/s") && !line.contains(" 0.00 "),
            "{line:?}"
        );
    }
    let quiet = raypack(&[&args[..], &["--quiet"]].concat(), dir.path());
    assert!(quiet.status.success());
    assert_eq!(stderr(&quiet), "");
    let bad = raypack(&["render", "--progress-every", "0"], dir.path());
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
}
