//! Frames at scale: a batch prepares each scene once and brings it from frame to frame (keyframed
//! spheres refitted in place, per-frame sphere files refitted or rebuilt), and none of that may
//! change a byte. Each frame of an animation with a moving camera, a keyframed sphere and
//! per-frame sphere files (whose spheres tie, nest, pass through each other, change in number and
//! leave the box of the first frame) must equal the still scene that names that frame's file,
//! rendered in a process of its own, on both backends, with the tree and without, whole or in
//! shards. Bad frame files fail their frame alone, with exit 3.

use std::path::Path;

use crate::common::{files_in, raypack, stderr};

const FRAMES: u32 = 6;

/// The spheres of frame `frame`'s file, as `(centre, radius, colour)`: chosen so that the
/// batch meets every way of bringing a tree to a frame.
fn frame_spheres(frame: u32) -> Vec<([f32; 3], f32, [u8; 3])> {
    let grid = |count: usize, spacing: f32, shift: f32| -> Vec<([f32; 3], f32, [u8; 3])> {
        (0..count)
            .map(|i| {
                let (x, y) = ((i % 6) as f32, (i / 6) as f32);
                let centre = [
                    (x - 2.5) * spacing + shift,
                    (y - 2.0) * spacing * 0.5,
                    6.0 + x,
                ];
                (
                    centre,
                    0.3 + 0.05 * (i % 4) as f32,
                    [(40 * i % 256) as u8, 200, 90],
                )
            })
            .collect()
    };
    let mut spheres = match frame {
        // The first: built.
        0 => grid(30, 0.8, 0.0),
        // As many, moved a little: refitted.
        1 => grid(30, 0.8, 0.25),
        // As many, scattered far apart: a refit this poor is rebuilt.
        2 => grid(30, 6.0, 0.0),
        // Fewer: rebuilt.
        3 => grid(20, 0.8, 0.0),
        // As many, overlapping: spheres passing through each other.
        4 => grid(20, 0.2, 0.1),
        // As many, one of them far outside every earlier frame's box of ray origins.
        _ => {
            let mut spheres = grid(20, 0.8, -0.3);
            spheres[7].0 = [4000.0, 3000.0, 9000.0];
            spheres
        }
    };
    // Exact ties (a duplicate) and nesting (a shell around a smaller sphere).
    let first = spheres[0];
    spheres.push(first);
    spheres.push(([0.4, 0.1, 7.5], 1.1, [250, 250, 250]));
    spheres.push(([0.4, 0.1, 7.5], 0.5, [10, 10, 250]));
    spheres
}

fn write_ply(path: &Path, spheres: &[([f32; 3], f32, [u8; 3])]) {
    let mut text = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nproperty float radius\nproperty uchar red\nproperty uchar green\n\
         property uchar blue\nproperty float reflective\nend_header\n",
        spheres.len()
    );
    for (i, ([x, y, z], radius, [r, g, b])) in spheres.iter().enumerate() {
        let reflective = if i % 3 == 0 { 0.4 } else { 0.0 };
        text += &format!("{x} {y} {z} {radius} {r} {g} {b} {reflective}\n");
    }
    std::fs::write(path, text).unwrap();
}

/// The camera position and the keyframed ball's centre at `frame`: keyed on every frame, so
/// that a still scene can state them exactly.
fn camera_at(frame: u32) -> [f32; 3] {
    [0.25 * frame as f32, 0.5, -1.0 - 0.5 * frame as f32]
}

fn ball_at(frame: u32) -> [f32; 3] {
    [-1.0 + 0.5 * frame as f32, 0.0, 5.0]
}

fn vector([x, y, z]: [f32; 3]) -> String {
    format!("[{x}, {y}, {z}]")
}

/// The scene's own part: its size, lights, a floor and the ball at `ball`.
fn base(camera: [f32; 3], ball: [f32; 3]) -> String {
    format!(
        r#"[render]
width = 48
height = 32

[camera]
position = {camera}

[[spheres]]
name = "ball"
center = {ball}
radius = 0.7
color = [255, 40, 40]
specular = 50
reflective = 0.3

[[spheres]]
center = [0, -5001, 0]
radius = 5000
color = [255, 255, 0]
reflective = 0.5

[[lights]]
type = "ambient"
intensity = 0.2

[[lights]]
type = "point"
intensity = 0.6
position = [2, 3, 0]

[[lights]]
type = "directional"
intensity = 0.2
direction = [1, 4, 4]
"#,
        camera = vector(camera),
        ball = vector(ball),
    )
}

/// Writes the frame files, the animation `anim.toml` and one still scene per frame,
/// `still_K.toml`, naming that frame's file: with `per_frame`, the animation names
/// `step_{frame:04}.ply`, otherwise frame 0's file for every frame (only the camera and the ball
/// move).
fn write_scenes(dir: &Path, per_frame: bool) {
    let file = |frame: u32| match per_frame {
        true => format!("step_{frame:04}.ply"),
        false => "step_0000.ply".to_owned(),
    };
    for frame in 0..FRAMES {
        write_ply(
            &dir.join(format!("step_{frame:04}.ply")),
            &frame_spheres(frame),
        );
        let still = base(camera_at(frame), ball_at(frame))
            + &format!("\n[[sphere_files]]\npath = \"{}\"\n", file(frame));
        std::fs::write(dir.join(format!("still_{frame}.toml")), still).unwrap();
    }
    let mut animation = base(camera_at(0), ball_at(0));
    let path = if per_frame {
        "step_{frame:04}.ply"
    } else {
        "step_0000.ply"
    };
    animation += &format!("\n[[sphere_files]]\npath = \"{path}\"\n");
    animation += &format!("\n[animation]\nframes = {FRAMES}\n");
    for frame in 0..FRAMES {
        animation += &format!(
            "\n[[animation.camera]]\nframe = {frame}\nposition = {}\n\n[[animation.spheres]]\nname = \"ball\"\nframe = {frame}\ncenter = {}\n",
            vector(camera_at(frame)),
            vector(ball_at(frame))
        );
    }
    std::fs::write(dir.join("anim.toml"), animation).unwrap();
}

#[track_caller]
fn render(dir: &Path, args: &[&str]) {
    let output = raypack(&[&["render", "--quiet"], args].concat(), dir);
    assert!(output.status.success(), "{args:?}: {}", stderr(&output));
}

/// The records `--stats json` printed, one JSON object a line.
fn records(output: &std::process::Output) -> Vec<serde_json::Value> {
    let text = String::from_utf8_lossy(&output.stdout);
    text.lines()
        .map(|line| serde_json::from_str(line).unwrap())
        .collect()
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The pixels of an image: a frame and its still scene differ in the scene and frame their
/// files name, not in a pixel.
fn pixels(path: &Path) -> Vec<u8> {
    let image = raypack::film::read_image(path);
    image.unwrap_or_else(|e| panic!("{e}")).into_raw()
}

#[test]
fn every_frame_of_a_batch_equals_its_still_scene_whatever_the_path() {
    frames_equal_their_still_scenes(true);
}

#[test]
fn every_frame_of_a_camera_and_keyframe_animation_equals_its_still_scene() {
    frames_equal_their_still_scenes(false);
}

fn frames_equal_their_still_scenes(per_frame: bool) {
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    write_scenes(dir, per_frame);
    // The reference: each still scene in a process of its own, scalar, every sphere tested.
    for frame in 0..FRAMES {
        let (scene, out) = (format!("still_{frame}.toml"), format!("still/{frame}.png"));
        render(
            dir,
            &[&scene, "-o", &out, "--backend", "scalar", "--accel", "none"],
        );
    }
    let expected = |frame: u32| pixels(&dir.join(format!("still/{frame}.png")));
    // Frames differ from each other, so a batch that showed one frame's spheres in another's
    // image would be seen.
    for frame in 1..FRAMES {
        assert_ne!(
            expected(frame),
            expected(frame - 1),
            "frames {} and {frame}",
            frame - 1
        );
    }
    for backend in ["scalar", "packet"] {
        for accel in ["bvh", "none"] {
            let label = format!("{backend}-{accel}");
            let options = ["--backend", backend, "--accel", accel];
            let batch = format!("{label}/batch/{{frame}}.png");
            render(dir, &[&["anim.toml", "-o", &batch][..], &options].concat());
            for shard in ["0/2", "1/2"] {
                let out = format!("{label}/shards/{{frame}}.png");
                let args = ["anim.toml", "-o", &out, "--shard", shard];
                render(dir, &[&args[..], &options].concat());
            }
            for frame in [4, 2] {
                let (out, frames) = (format!("{label}/single/{frame}.png"), frame.to_string());
                let args = ["anim.toml", "-o", &out, "--frames", &frames];
                render(dir, &[&args[..], &options].concat());
            }
            for frame in 0..FRAMES {
                for how in ["batch", "shards"] {
                    let image = pixels(&dir.join(format!("{label}/{how}/{frame}.png")));
                    assert!(image == expected(frame), "{label} {how}: frame {frame}");
                }
            }
            for frame in [4, 2] {
                let image = pixels(&dir.join(format!("{label}/single/{frame}.png")));
                assert!(image == expected(frame), "{label} single: frame {frame}");
            }
        }
    }
}

/// What each frame's file holds (`None`: no file).
type FrameFiles = Box<dyn Fn(u32) -> Option<Vec<u8>>>;

/// An animation of five frames whose files are written by `file(frame)` (none for `None`).
fn animation_with(dir: &Path, file: impl Fn(u32) -> Option<Vec<u8>>) {
    for frame in 0..5 {
        if let Some(bytes) = file(frame) {
            std::fs::write(dir.join(format!("step_{frame:04}.ply")), bytes).unwrap();
        }
    }
    let scene = base(camera_at(0), ball_at(0))
        + "\n[[sphere_files]]\npath = \"step_{frame:04}.ply\"\n\n[animation]\nframes = 5\n";
    std::fs::write(dir.join("anim.toml"), scene).unwrap();
}

fn good_ply(frame: u32) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.ply");
    write_ply(&path, &frame_spheres(frame));
    read(&path)
}

#[test]
fn a_bad_frame_file_fails_its_frame_with_exit_3_and_keep_going_renders_the_rest() {
    let truncated = |frame| {
        let bytes = good_ply(frame);
        bytes[..bytes.len() - 40].to_vec()
    };
    let negative = |frame| {
        let text = String::from_utf8(good_ply(frame)).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
        let first_vertex = lines.iter().position(|line| line == "end_header").unwrap() + 1;
        let vertex = &mut lines[first_vertex + 3];
        let mut values: Vec<&str> = vertex.split(' ').collect();
        values[3] = "-1";
        *vertex = values.join(" ");
        (lines.join("\n") + "\n").into_bytes()
    };
    // Every frame's file good but frame 2's, which `broken` makes.
    let frame_2_made_by = |broken: fn(u32) -> Vec<u8>| -> FrameFiles {
        Box::new(move |frame| {
            Some(if frame == 2 {
                broken(frame)
            } else {
                good_ply(frame)
            })
        })
    };
    let cases: [(&str, FrameFiles, &[&str]); 3] = [
        (
            "missing",
            Box::new(|frame| (frame != 2).then(|| good_ply(frame))),
            &["step_0002.ply", "cannot read"],
        ),
        (
            "truncated",
            frame_2_made_by(truncated),
            &["step_0002.ply", "truncated"],
        ),
        (
            "bad value",
            frame_2_made_by(negative),
            &["step_0002.ply", "vertex 3", "radius must be > 0"],
        ),
    ];
    for (case, file, fragments) in cases {
        let dir = tempfile::tempdir().unwrap();
        let dir = dir.path();
        animation_with(dir, file);
        let output = raypack(&["render", "anim.toml", "-o", "out/{frame}.png"], dir);
        let message = stderr(&output);
        assert_eq!(output.status.code(), Some(3), "{case}: {message}");
        for fragment in fragments {
            assert!(
                message.contains(fragment),
                "{case}: {fragment:?} in {message}"
            );
        }
        let written = files_in(&dir.join("out"));
        assert!(
            !written.contains(&"2.png".to_owned()),
            "{case}: {written:?}"
        );
        assert!(
            written.iter().all(|name| name.ends_with(".png")),
            "{case}: {written:?}"
        );

        let args = [
            "render",
            "anim.toml",
            "-o",
            "kept/{frame}.png",
            "--keep-going",
        ];
        let output = raypack(&[&args[..], &["--stats", "json"]].concat(), dir);
        assert_eq!(output.status.code(), Some(3), "{case}: {}", stderr(&output));
        assert_eq!(
            files_in(&dir.join("kept")),
            ["0.png", "1.png", "3.png", "4.png"],
            "{case}"
        );
        let records = records(&output);
        let failed: Vec<&serde_json::Value> = records
            .iter()
            .filter(|record| record["status"] == "failed")
            .collect();
        assert_eq!(failed.len(), 1, "{case}: {records:?}");
        assert_eq!(failed[0]["frame"], 2, "{case}");
        let error = failed[0]["error"].as_str().unwrap();
        assert!(error.contains("step_0002.ply"), "{case}: {error}");
        let rendered = records.iter().filter(|r| r["status"] == "rendered").count();
        assert_eq!(rendered, 4, "{case}");
    }
}

#[test]
fn check_counts_the_frame_files_and_names_the_first_missing() {
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    animation_with(dir, |frame| {
        (frame != 3 && frame != 1).then(|| good_ply(frame))
    });
    let output = raypack(&["check", "anim.toml"], dir);
    let message = stderr(&output);
    assert_eq!(output.status.code(), Some(3), "{message}");
    assert!(
        message.contains("3 of the 5 frame files exist"),
        "{message}"
    );
    assert!(
        message.contains("the first missing is step_0001.ply"),
        "{message}"
    );

    animation_with(dir, |frame| Some(good_ply(frame)));
    let output = raypack(&["check", "anim.toml"], dir);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stderr(&output).contains("spheres per frame from step_{frame:04}.ply"));
}

#[test]
fn a_frame_path_needs_an_animation_and_a_known_placeholder() {
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    for (files, expected) in [
        ("path = \"step_{frame}.ply\"", "needs [animation] frames"),
        (
            "path = \"step_{frame:4}.ply\"\n[animation]\nframes = 2",
            "{frame:4} is not a frame placeholder",
        ),
    ] {
        let scene = base(camera_at(0), ball_at(0)) + "\n[[sphere_files]]\n" + files + "\n";
        std::fs::write(dir.join("s.toml"), scene).unwrap();
        let output = raypack(&["check", "s.toml"], dir);
        let message = stderr(&output);
        assert_eq!(output.status.code(), Some(3), "{message}");
        assert!(message.contains("sphere_files[0].path"), "{message}");
        assert!(message.contains(expected), "{expected:?} in {message}");
    }
}

#[test]
fn each_rendered_record_says_where_its_time_went() {
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    write_scenes(dir, true);
    let args = [
        "render",
        "anim.toml",
        "-o",
        "out/{frame}.png",
        "--stats",
        "json",
    ];
    let output = raypack(&args, dir);
    assert!(output.status.success(), "{}", stderr(&output));
    let mut frames = 0;
    let mut records = records(&output);
    assert_eq!(records.pop().unwrap()["status"], "summary");
    for record in records {
        assert_eq!(record["status"], "rendered");
        let seconds = |key: &str| {
            let value = record[key].as_f64();
            value.unwrap_or_else(|| panic!("{key} in {record}"))
        };
        let stages = ["load_seconds", "build_seconds", "seconds", "write_seconds"];
        let sum: f64 = stages.iter().map(|key| seconds(key)).sum();
        for key in stages {
            assert!(seconds(key) > 0.0, "{key} in {record}");
        }
        assert!(seconds("total_seconds") >= sum, "{record}");
        frames += 1;
    }
    assert_eq!(frames, FRAMES);
    let summary = stderr(&output);
    for stage in ["time: load", "build", "trace", "write", "other"] {
        assert!(summary.contains(stage), "{stage:?} in {summary}");
    }
}

#[test]
fn large_images_read_each_next_frame_ahead_and_still_equal_their_still_scenes() {
    // 512x512 is past the size rendered side by side: one image at a time, the next frame's
    // file read while this one traces.
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    write_scenes(dir, true);
    let size = ["--width", "512", "--height", "512"];
    for frame in 0..FRAMES {
        let (scene, out) = (format!("still_{frame}.toml"), format!("still/{frame}.png"));
        render(dir, &[&[&scene, "-o", &out][..], &size].concat());
    }
    render(
        dir,
        &[&["anim.toml", "-o", "batch/{frame}.png"][..], &size].concat(),
    );
    for frame in 0..FRAMES {
        let (batch, still) = (format!("batch/{frame}.png"), format!("still/{frame}.png"));
        assert!(
            pixels(&dir.join(batch)) == pixels(&dir.join(still)),
            "frame {frame}"
        );
    }
    // A frame file gone: that frame alone fails, the one after it (read ahead) is rendered.
    std::fs::remove_file(dir.join("step_0003.ply")).unwrap();
    let args = ["anim.toml", "-o", "kept/{frame}.png", "--keep-going"];
    let output = raypack(&[&["render"][..], &args, &size].concat(), dir);
    assert_eq!(output.status.code(), Some(3), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("step_0003.ply"),
        "{}",
        stderr(&output)
    );
    let expected: Vec<String> = [0, 1, 2, 4, 5].iter().map(|f| format!("{f}.png")).collect();
    assert_eq!(files_in(&dir.join("kept")), expected);
}
