//! `raypack bench` end to end: the built binary on tiny scenes, its JSON read back field by
//! field, and its refusals of malformed requests (exit 2, with a message naming the problem).

use std::path::Path;
use std::process::{Command, Output};

use raypack::packet::lanes::LANES;
use serde_json::Value;

/// The tiny benchmark every test starts from: 128 pixels, one timed run, no warm-up.
const TINY: [&str; 9] = [
    "bench", "--width", "16", "--height", "8", "--runs", "1", "--warmup", "0",
];

fn raypack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raypack"))
        .args(args)
        .output()
        .expect("the raypack binary runs")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Runs `TINY` plus `extra`, writing JSON into `folder`, and returns the parsed report.
fn bench_json(folder: &Path, extra: &[&str]) -> Value {
    let json = folder.join("bench.json");
    let json_arg = json.to_str().expect("a UTF-8 temp path");
    let args: Vec<&str> = TINY
        .iter()
        .copied()
        .chain(["--json", json_arg])
        .chain(extra.iter().copied())
        .collect();
    let output = raypack(&args);
    assert!(output.status.success(), "{args:?}: {}", stderr(&output));
    let text = std::fs::read_to_string(&json).expect("the JSON file is written");
    serde_json::from_str(&text).expect("the JSON file parses")
}

fn field<'a>(value: &'a Value, path: &str) -> &'a Value {
    path.split('.')
        .fold(value, |value, key| match value.get(key) {
            Some(inner) => inner,
            None => panic!("missing field {path:?} (at {key:?}) in {value}"),
        })
}

fn number(value: &Value, path: &str) -> f64 {
    field(value, path)
        .as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number: {value}"))
}

/// A `seconds` summary: every field there, and consistent.
fn check_summary(summary: &Value, rays: f64) {
    let (min, median, max) = (
        number(summary, "min_seconds"),
        number(summary, "median_seconds"),
        number(summary, "max_seconds"),
    );
    assert!(0.0 < min && min <= median && median <= max, "{summary}");
    assert!(number(summary, "spread_percent") >= 0.0);
    assert_eq!(number(summary, "runs"), 1.0);
    assert_eq!(field(summary, "samples").as_array().map(Vec::len), Some(1));
    let mrays = number(summary, "mrays_per_s");
    assert!(
        (mrays - rays / median / 1e6).abs() <= 1e-9 * mrays.max(1.0),
        "{summary}"
    );
}

/// Full-frame rows: per thread count, per structure of `accels`, scalar then packet.
fn check_frames(frames: &Value, threads: &[u64], accels: &[&str]) {
    let frames = frames.as_array().expect("frames is a list");
    assert_eq!(frames.len(), 2 * threads.len() * accels.len(), "{frames:?}");
    let series = threads
        .iter()
        .flat_map(|&threads| accels.iter().map(move |&accel| (threads, accel)));
    for (pair, (threads, accel)) in frames.chunks(2).zip(series) {
        assert_eq!(field(&pair[0], "backend"), "scalar");
        assert_eq!(field(&pair[1], "backend"), "packet");
        for row in pair {
            assert_eq!(number(row, "threads"), threads as f64);
            assert_eq!(field(row, "accel"), accel);
            assert!(number(row, "build_seconds") >= 0.0);
            let rays = field(row, "rays");
            let total = number(rays, "total");
            assert_eq!(
                total,
                number(rays, "primary") + number(rays, "shadow") + number(rays, "reflection")
            );
            check_summary(field(row, "seconds"), total);
            assert!(number(row, "speedup") > 0.0);
        }
        assert_eq!(
            field(&pair[0], "rays"),
            field(&pair[1], "rays"),
            "both backends trace the same rays"
        );
        assert_eq!(number(&pair[0], "speedup"), 1.0);
    }
}

#[test]
fn a_tiny_benchmark_writes_every_field() {
    let folder = tempfile::tempdir().unwrap();
    let report = bench_json(folder.path(), &["--threads", "1"]);

    assert!(field(&report, "raypack_version").is_string());
    for key in ["cpu_model", "instruction_set", "profile"] {
        assert!(!field(&report, &format!("machine.{key}"))
            .as_str()
            .unwrap()
            .is_empty());
    }
    assert!(number(&report, "machine.cores") >= 1.0);
    assert!(field(&report, "machine.native_width").is_boolean());
    assert!(field(&report, "machine").get("load_average").is_some());

    let scene = field(&report, "scene");
    assert_eq!(field(scene, "name"), "<built-in raytracer-05>");
    assert_eq!(
        (number(scene, "width"), number(scene, "height")),
        (16.0, 8.0)
    );
    assert_eq!(number(scene, "recursion_depth"), 3.0);
    assert_eq!(
        (number(scene, "spheres"), number(scene, "lights")),
        (4.0, 3.0)
    );
    assert_eq!(field(scene, "shadows"), true);

    let config = field(&report, "config");
    assert_eq!(field(config, "threads"), &serde_json::json!([1]));
    assert_eq!(
        (number(config, "runs"), number(config, "warmup")),
        (1.0, 0.0)
    );
    assert_eq!(number(config, "max_seconds"), 300.0);
    assert_eq!(number(config, "max_frame_seconds"), 10.0);
    assert_eq!(field(config, "accels"), &serde_json::json!(["auto"]));
    assert_eq!(field(config, "layout"), "random");
    assert!(field(config, "seed").is_u64() && field(config, "replay") == true);

    assert!(field(&report, "warnings").is_array());
    assert_eq!(field(&report, "interrupted"), false);
    assert!(number(&report, "estimated_seconds") > 0.0);
    assert!(number(&report, "elapsed_seconds") > 0.0);
    check_frames(field(&report, "frames"), &[1], &["none"]);
    assert_eq!(field(&report, "skipped"), &serde_json::json!([]));
    assert_eq!(field(&report, "notes"), &serde_json::json!([]));

    let replay = field(&report, "replay");
    assert_eq!(field(replay, "accel"), "none", "auto on 4 spheres");
    assert_eq!(
        field(replay, "rays"),
        field(&report["frames"][0], "rays"),
        "the replay records the rays the renderer traces"
    );
    let kinds = field(replay, "kinds").as_array().unwrap();
    let names: Vec<&str> = kinds.iter().map(|k| k["kind"].as_str().unwrap()).collect();
    assert_eq!(names, ["primary", "shadow", "reflection"]);
    for kind in kinds {
        let rays = number(kind, "rays");
        assert!(rays > 0.0 && number(kind, "hits") <= rays);
        assert_eq!(field(kind, "hits_agree"), true);
        let lanes = number(kind, "lanes_per_packet");
        assert!(
            (1.0..=LANES as f64).contains(&lanes),
            "lanes per packet {lanes}"
        );
        check_summary(field(kind, "scalar"), rays);
        check_summary(field(kind, "packet"), rays);
        assert!(number(kind, "speedup") > 0.0);
    }
    assert_eq!(field(&report, "sweeps"), &serde_json::json!([]));
}

#[test]
fn the_table_has_a_header_and_a_row_per_backend() {
    let output = raypack(&[&TINY[..], &["--threads", "1,2", "--no-replay"]].concat());
    assert!(output.status.success(), "{}", stderr(&output));
    let table = String::from_utf8_lossy(&output.stdout);
    for expected in [
        "machine: ",
        "cores",
        "packet SIMD ",
        " build",
        "16x8, depth 3",
        "| speedup |",
        "| accel |",
        "| build s |",
        "accel auto; frame budget 10 s",
    ] {
        assert!(table.contains(expected), "{expected:?} in\n{table}");
    }
    let rows = table
        .lines()
        .filter(|l| l.starts_with("| scalar") || l.starts_with("| packet"));
    assert_eq!(rows.count(), 4, "{table}");
    assert!(!table.contains("Trace only"), "--no-replay: {table}");
    // Not a terminal: progress is plain lines, one per run.
    assert!(
        stderr(&output).contains("[4/4] packet, none, 2 threads"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn a_sweep_writes_a_table_a_plot_and_its_json() {
    let folder = tempfile::tempdir().unwrap();
    let plot = folder.path().join("spheres.svg");
    let report = bench_json(
        folder.path(),
        &[
            "--threads",
            "1",
            "--sweep",
            "spheres=1,4,8",
            "--plot",
            plot.to_str().unwrap(),
        ],
    );
    assert_eq!(field(&report, "frames"), &serde_json::json!([]));
    assert!(field(&report, "replay").is_null());
    let sweep = &report["sweeps"][0];
    assert_eq!(field(sweep, "parameter"), "spheres");
    let points = field(sweep, "points").as_array().unwrap();
    let labels: Vec<&str> = points
        .iter()
        .map(|p| p["label"].as_str().unwrap())
        .collect();
    assert_eq!(labels, ["1", "4", "8"]);
    for (point, spheres) in points.iter().zip([1.0, 4.0, 8.0]) {
        assert_eq!(number(point, "x"), spheres);
        assert_eq!(number(point, "scene.spheres"), spheres);
        assert_eq!(
            (number(point, "scene.width"), number(point, "scene.height")),
            (16.0, 8.0)
        );
        check_frames(field(point, "frames"), &[1], &["none"]);
        assert_eq!(field(point, "skipped"), &serde_json::json!([]));
    }
    assert_eq!(field(&points[2], "scene.name"), "random scene, 8 spheres");
    check_plot(
        &plot,
        &[
            "Mrays/s",
            "speedup",
            "scalar, none, 1 thread",
            "packet, none, 1 thread",
            "random layout",
            "(log scale)",
        ],
    );
}

/// The SVG at `path`: whole, and with every `expected` text.
fn check_plot(path: &Path, expected: &[&str]) {
    let svg = std::fs::read_to_string(path).expect("the plot is written");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for expected in expected {
        assert!(svg.contains(expected), "{expected:?} in the plot");
    }
}

#[test]
fn depth_and_size_sweeps_vary_the_scene() {
    let folder = tempfile::tempdir().unwrap();
    let report = bench_json(
        folder.path(),
        &[
            "--threads",
            "1",
            "--sweep",
            "depth=0..1",
            "--sweep",
            "size=8x4,16",
        ],
    );
    let sweeps = field(&report, "sweeps").as_array().unwrap();
    assert_eq!(sweeps.len(), 2);
    assert_eq!(sweeps[0]["points"][0]["frames"][0]["rays"]["reflection"], 0);
    let sizes: Vec<&str> = sweeps[1]["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["label"].as_str().unwrap())
        .collect();
    assert_eq!(sizes, ["8x4", "16x8"], "a bare width keeps the aspect");
}

#[test]
fn a_sweep_measures_every_structure_of_the_list_on_a_field() {
    let folder = tempfile::tempdir().unwrap();
    let plot = folder.path().join("field.svg");
    let report = bench_json(
        folder.path(),
        &[
            "--threads",
            "1,2",
            "--sweep",
            "spheres=2,40",
            "--accel",
            "bvh,none",
            "--layout",
            "field",
            "--plot",
            plot.to_str().unwrap(),
        ],
    );
    let config = field(&report, "config");
    assert_eq!(field(config, "accels"), &serde_json::json!(["bvh", "none"]));
    assert_eq!(field(config, "layout"), "field");
    let points = report["sweeps"][0]["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    for point in points {
        check_frames(field(point, "frames"), &[1, 2], &["bvh", "none"]);
        assert_eq!(field(point, "skipped"), &serde_json::json!([]));
    }
    assert_eq!(field(&points[1], "scene.name"), "field scene, 40 spheres");
    check_plot(
        &plot,
        &[
            "packet, bvh, 1 thread",
            "scalar, none, 2 threads",
            "packet / scalar, bvh, 1 thread",
            "packet / scalar, none, 2 threads",
            "field layout",
        ],
    );
}

/// The frame budget by prediction, not by the clock: one sphere at 16x8 takes microseconds a
/// frame, a million through the plain loop at least 128 million sphere tests (seconds), so with
/// a budget of 10 ms the plain loop runs at the first point and is left out at the second,
/// whatever the machine.
#[test]
fn the_frame_budget_leaves_the_plain_loop_out_of_larger_scenes() {
    let folder = tempfile::tempdir().unwrap();
    let json = folder.path().join("bench.json");
    let args = [
        &TINY[..],
        &[
            "--threads",
            "1",
            "--sweep",
            "spheres=1,1000000",
            "--accel",
            "none",
            "--max-frame-seconds",
            "0.01",
            "--json",
            json.to_str().unwrap(),
        ],
    ]
    .concat();
    let output = raypack(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    let report: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(number(&report, "config.max_frame_seconds"), 0.01);
    let points = report["sweeps"][0]["points"].as_array().unwrap();
    check_frames(field(&points[0], "frames"), &[1], &["none"]);
    assert_eq!(field(&points[0], "skipped"), &serde_json::json!([]));
    assert_eq!(field(&points[1], "frames"), &serde_json::json!([]));
    let skipped = field(&points[1], "skipped").as_array().unwrap();
    let series: Vec<(&str, &str)> = skipped
        .iter()
        .map(|s| (s["backend"].as_str().unwrap(), s["accel"].as_str().unwrap()))
        .collect();
    assert_eq!(series, [("scalar", "none"), ("packet", "none")]);
    for skipped in skipped {
        assert!(number(skipped, "predicted_seconds") > 0.01, "{skipped}");
    }
    let notes = field(&report, "notes").as_array().unwrap();
    assert_eq!(notes.len(), 2, "{notes:?}");
    assert!(notes[0]
        .as_str()
        .unwrap()
        .starts_with("spheres=1000000: scalar, none left out from here on: "));

    let table = String::from_utf8_lossy(&output.stdout);
    let skipped_rows = table.lines().filter(|line| {
        line.starts_with("| 1000000 |") && line.contains("skipped: over the frame budget")
    });
    assert_eq!(skipped_rows.count(), 2, "{table}");
    assert!(
        table.contains("Note: spheres=1000000: packet, none left out"),
        "{table}"
    );
    assert!(stderr(&output).contains("note: spheres=1000000: scalar, none left out"));
}

/// The refusals: exit 2 (usage), a message that says what is wrong, nothing traced.
#[test]
fn malformed_requests_exit_2_and_say_why() {
    let cases: [(&[&str], &str); 13] = [
        (&["--sweep", "spheres="], "no values after \"=\""),
        (&["--sweep", "depth=5..2"], "the range 5..2 is empty"),
        (&["--sweep", "bogus=1"], "unknown parameter \"bogus\""),
        (&["--sweep", "spheres=4,x"], "\"x\" is not a sphere count"),
        (&["--threads", "0,x"], "\"0\" is not a thread count"),
        (&["--threads", "1,x"], "\"x\" is not a thread count"),
        (
            &["--runs", "10000000", "--max-seconds", "1"],
            "more than --max-seconds 1",
        ),
        (&["--plot", "out.png", "--sweep", "depth=0"], "SVG"),
        (&["--plot", "out.svg"], "add --sweep"),
        (
            &["--accel", "bvh,fast"],
            "--accel \"bvh,fast\": \"fast\" is not an acceleration structure (auto, bvh or none)",
        ),
        (&["--accel", "none,none"], "none is given twice"),
        (&["--accel", ""], "\"\" is not an acceleration structure"),
        (
            &["--layout", "field", "--sweep", "depth=0"],
            "--layout field lays out the scenes of a sphere sweep",
        ),
    ];
    for (extra, message) in cases {
        // Without TINY's --runs, which one case sets; every case fails before a run.
        let output = raypack(&[&TINY[..5], extra].concat());
        assert_eq!(
            output.status.code(),
            Some(2),
            "{extra:?}: {}",
            stderr(&output)
        );
        let text = stderr(&output);
        assert!(text.contains(message), "{extra:?}: {message:?} in {text:?}");
        assert!(text.starts_with("raypack: "), "{text:?}");
        assert!(
            output.stdout.is_empty(),
            "{extra:?}: nothing is benchmarked"
        );
    }
}

#[test]
fn an_invalid_scene_exits_3() {
    let folder = tempfile::tempdir().unwrap();
    let scene = folder.path().join("bad.toml");
    std::fs::write(&scene, "[render]\nwidth = 0\n").unwrap();
    let output = raypack(&[&TINY[..], &[scene.to_str().unwrap()]].concat());
    assert_eq!(output.status.code(), Some(3), "{}", stderr(&output));
    assert!(stderr(&output).contains("bad.toml:"), "{}", stderr(&output));
}
