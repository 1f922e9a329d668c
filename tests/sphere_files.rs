//! `[[sphere_files]]` and `raypack generate`: PLY files in every encoding load as the same
//! spheres as TOML, every bad file is refused with exit 3 naming the file (and the vertex and
//! property of a bad value) with nothing written, a scene renders byte-identically from TOML
//! and from PLY, and generate gives the same bytes for the same arguments and writes the
//! samples per pixel it is given.

use glam::Vec3;
use raypack::scene::{load, load_scene, Sphere};

use std::time::Duration;

use crate::common::{files_in, raypack, raypack_within, stderr};

/// A scene file that takes its spheres from `path`, with one ambient light.
fn scene_with(path: &str) -> String {
    format!(
        "[render]\nwidth = 16\nheight = 8\n\n[[spheres]]\ncenter = [0, 0, 9]\nradius = 1\ncolor = [9, 9, 9]\n\n\
         [[lights]]\ntype = \"ambient\"\nintensity = 1\n\n[[sphere_files]]\npath = \"{path}\"\n"
    )
}

/// A PLY header of `format` with `vertices` vertices of the `properties` lines.
fn header(format: &str, vertices: u64, properties: &[&str]) -> Vec<u8> {
    let mut text = format!("ply\nformat {format} 1.0\ncomment test\nelement vertex {vertices}\n");
    for property in properties {
        text += &format!("property {property}\n");
    }
    text += "end_header\n";
    text.into_bytes()
}

const XYZR: [&str; 4] = ["float x", "float y", "float z", "float radius"];

/// A little-endian body of f32 values.
fn floats(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn binary(properties: &[&str], vertices: u64, values: &[f32]) -> Vec<u8> {
    let mut bytes = header("binary_little_endian", vertices, properties);
    bytes.extend(floats(values));
    bytes
}

fn ascii(properties: &[&str], vertices: u64, body: &str) -> Vec<u8> {
    let mut bytes = header("ascii", vertices, properties);
    bytes.extend(body.as_bytes());
    bytes
}

/// Renders a scene whose sphere file holds `ply`; asserts exit 3, a message naming the file
/// and saying each of `fragments`, and nothing written.
#[track_caller]
fn assert_refused(ply: Option<&[u8]>, fragments: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), scene_with("s.ply")).unwrap();
    if let Some(ply) = ply {
        std::fs::write(dir.path().join("s.ply"), ply).unwrap();
    }
    let before = files_in(dir.path());
    for args in [
        &["render", "scene.toml", "-o", "out.png"][..],
        &["check", "scene.toml"],
    ] {
        let out = raypack(args, dir.path());
        let message = stderr(&out);
        assert_eq!(out.status.code(), Some(3), "{args:?}: {message}");
        assert!(
            message.contains("s.ply"),
            "does not name the file: {message}"
        );
        for fragment in fragments {
            assert!(
                message.contains(fragment),
                "does not say {fragment:?}: {message}"
            );
        }
        assert!(!message.contains("Mrays/s"), "nothing is traced: {message}");
        assert_eq!(files_in(dir.path()), before, "nothing is written");
    }
}

#[test]
fn files_that_are_not_ply_are_refused() {
    assert_refused(Some(b"hello\nworld\n"), &["not a PLY file"]);
    assert_refused(Some(b""), &["not a PLY file"]);
    let mut middle = header("binary_middle_endian", 1, &XYZR);
    middle.extend(floats(&[0.0, 0.0, 5.0, 1.0]));
    assert_refused(
        Some(&middle),
        &["s.ply:2:", "unknown format `binary_middle_endian`"],
    );
    assert_refused(
        Some(b"ply\nformat ascii 1.0\nelement vertex 1\n"),
        &["truncated"],
    );
}

#[test]
fn truncated_data_is_refused_at_its_vertex_and_property() {
    // Long enough for the count, short of the third vertex.
    let body = "0.000000 0.000000 5.000000 1.000000\n0.000000 0.000000 5.000000 1.000000\n";
    assert_refused(
        Some(&ascii(&XYZR, 3, body)),
        &["vertex 2", "property `x`", "truncated"],
    );
    let mut lists = header(
        "binary_little_endian",
        2,
        &[
            "float x",
            "float y",
            "float z",
            "float radius",
            "list uchar int extra",
        ],
    );
    lists.extend(floats(&[0.0, 0.0, 5.0, 1.0]));
    lists.push(3);
    lists.extend([0u8; 12]);
    lists.extend(floats(&[0.0, 0.0, 5.0, 1.0]));
    lists.push(200);
    assert_refused(Some(&lists), &["vertex 1", "property `extra`", "truncated"]);
}

#[test]
fn vertices_cut_short_after_an_element_with_lists_are_refused_at_their_property() {
    // The face's list takes more than the header's count allows for, so the vertices' fixed
    // records end inside the third one: after its x, before its y.
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uchar int corners\n\
        element vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float radius\n\
        end_header\n"
        .to_vec();
    bytes.push(3);
    bytes.extend([0u8; 12]);
    bytes.extend(floats(&[0.0, 0.0, 5.0, 1.0, 0.0, 0.0, 5.0, 1.0, 0.0]));
    assert_refused(Some(&bytes), &["vertex 2", "property `y`", "truncated"]);
}

/// A binary file of `count` spheres on a line, with `changes` made to vertex values
/// (vertex, property index in x y z radius, value).
fn many_vertices(count: u32, changes: &[(u32, usize, f32)]) -> Vec<u8> {
    let mut values: Vec<f32> = (0..count).flat_map(|i| [i as f32, 0.0, 5.0, 0.5]).collect();
    for &(vertex, property, value) in changes {
        values[vertex as usize * 4 + property] = value;
    }
    binary(&XYZR, u64::from(count), &values)
}

#[test]
fn a_large_binary_file_loads_every_vertex_and_names_its_first_bad_one() {
    // Far more vertices than one block of the reader, so that blocks and their parallel
    // decoding meet in the middle of the file.
    let count = 300_000;
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), scene_with("s.ply")).unwrap();
    std::fs::write(dir.path().join("s.ply"), many_vertices(count, &[])).unwrap();
    let loaded = load(&dir.path().join("scene.toml")).unwrap();
    let spheres = &loaded.animation.scene().spheres[1..];
    assert_eq!(spheres.len(), count as usize);
    for (i, sphere) in spheres.iter().enumerate() {
        assert_eq!(
            (sphere.center, sphere.radius),
            (Vec3::new(i as f32, 0.0, 5.0), 0.5),
            "vertex {i}"
        );
    }
    // The first bad vertex is named, wherever the others are.
    let bad = many_vertices(
        count,
        &[
            (299_999, 0, f32::NAN),
            (200_001, 3, -1.0),
            (70_000, 1, f32::INFINITY),
        ],
    );
    assert_refused(Some(&bad), &["vertex 70000: y must be a finite number"]);
    let bad = many_vertices(count, &[(299_999, 0, f32::NAN), (200_001, 3, -1.0)]);
    assert_refused(Some(&bad), &["vertex 200001: radius must be > 0, got -1"]);
    // Two in one block, decoded by different tasks: the lower one, though listed second.
    let bad = many_vertices(count, &[(130_000, 1, f32::NAN), (66_000, 3, -2.0)]);
    assert_refused(Some(&bad), &["vertex 66000: radius must be > 0, got -2"]);
}

#[test]
fn an_impossible_vertex_count_is_refused_before_allocating() {
    // 10^15 vertices of 16 bytes: a reader that allocated first would abort, not exit 3.
    let ply = binary(&XYZR, 1_000_000_000_000_000, &[0.0, 0.0, 5.0, 1.0]);
    assert_refused(
        Some(&ply),
        &[
            "s.ply:4:",
            "declares 1000000000000000 vertices",
            "16 bytes follow",
        ],
    );
    let ply = binary(&XYZR, 3, &[0.0, 0.0, 5.0, 1.0, 0.0, 0.0, 5.0, 1.0]);
    assert_refused(Some(&ply), &["declares 3 vertices"]);
}

/// A long wait for a load that should take milliseconds: past it the reader hangs.
const HANG: Duration = Duration::from_secs(60);

#[test]
fn elements_without_properties_are_skipped_however_many_are_declared() {
    // They hold no data, so their count is no work: 2^64 - 1 of them, in either encoding.
    for (format, vertex) in [
        ("ascii", b"0 0 5 1\n".to_vec()),
        ("binary_little_endian", floats(&[0.0, 0.0, 5.0, 1.0])),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let mut ply = format!(
            "ply\nformat {format} 1.0\nelement junk {}\nelement vertex 1\nproperty float x\n\
             property float y\nproperty float z\nproperty float radius\nend_header\n",
            u64::MAX
        )
        .into_bytes();
        ply.extend(vertex);
        std::fs::write(dir.path().join("s.ply"), ply).unwrap();
        std::fs::write(dir.path().join("scene.toml"), scene_with("s.ply")).unwrap();
        let out = raypack_within(&["check", "scene.toml"], dir.path(), HANG);
        assert_eq!(out.status.code(), Some(0), "{format}: {}", stderr(&out));
        assert!(
            stderr(&out).contains("1 in s.ply"),
            "{format}: {}",
            stderr(&out)
        );
    }
}

#[test]
fn ascii_values_are_read_whole_and_an_overlong_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), scene_with("s.ply")).unwrap();
    // 66 and 1024 characters, each 50 in the end.
    for zeros in [63, 1021] {
        let body = format!("0 0 {}5e1 1\n", "0".repeat(zeros));
        std::fs::write(dir.path().join("s.ply"), ascii(&XYZR, 1, &body)).unwrap();
        let scene = load_scene(&dir.path().join("scene.toml")).unwrap();
        assert_eq!(
            scene.spheres[1].center,
            Vec3::new(0.0, 0.0, 50.0),
            "{zeros}"
        );
    }
    let body = format!("0 0 {}5e1 1\n", "0".repeat(1022));
    assert_refused(
        Some(&ascii(&XYZR, 1, &body)),
        &["vertex 0: property `z` is a word of more than 1024 characters"],
    );
}

#[test]
fn a_fifo_or_a_device_as_sphere_file_is_refused_without_reading_it() {
    let dir = tempfile::tempdir().unwrap();
    let made = std::process::Command::new("mkfifo")
        .arg(dir.path().join("fifo.ply"))
        .status()
        .unwrap();
    assert!(made.success());
    // Opening the FIFO would wait for a writer that never comes.
    for path in ["fifo.ply", "/dev/zero"] {
        std::fs::write(dir.path().join("scene.toml"), scene_with(path)).unwrap();
        let out = raypack_within(&["check", "scene.toml"], dir.path(), HANG);
        let message = stderr(&out);
        assert_eq!(out.status.code(), Some(3), "{path}: {message}");
        assert!(
            message.contains(&format!("{path}: is not a regular file")),
            "{path}: {message}"
        );
        assert!(!message.contains("truncated"), "{path}: {message}");
    }
}

#[test]
fn missing_required_properties_are_refused() {
    for missing in 0..4 {
        let mut properties = XYZR.to_vec();
        let name = properties.remove(missing).split(' ').nth(1).unwrap();
        let ply = binary(&properties, 1, &[0.0, 5.0, 1.0]);
        let property = format!("no property `{name}`");
        assert_refused(Some(&ply), &[&property, "x, y, z and radius are required"]);
    }
    assert_refused(
        Some(b"ply\nformat ascii 1.0\nelement face 0\nend_header\n"),
        &["no `vertex` element"],
    );
}

#[test]
fn bad_values_are_refused_with_their_vertex_and_property() {
    let good = [0.0, 0.0, 5.0, 1.0];
    let with = |values: [f32; 4]| binary(&XYZR, 2, &[good, values].concat());
    assert_refused(
        Some(&with([f32::NAN, 0.0, 5.0, 1.0])),
        &["vertex 1: x must be a finite number", "got NaN"],
    );
    assert_refused(
        Some(&with([0.0, f32::INFINITY, 5.0, 1.0])),
        &["vertex 1: y must be a finite number"],
    );
    assert_refused(
        Some(&with([0.0, 0.0, 5.0, 0.0])),
        &["vertex 1: radius must be > 0, got 0"],
    );
    assert_refused(
        Some(&with([0.0, 0.0, 5.0, -1.0])),
        &["vertex 1: radius must be > 0, got -1"],
    );
    // A double beyond the f32 range, in ascii.
    assert_refused(
        Some(&ascii(
            &["double x", "float y", "float z", "float radius"],
            1,
            "1e300 0 5 1\n",
        )),
        &["vertex 0: x must be a finite number", "got 1e300"],
    );
    assert_refused(
        Some(&ascii(&XYZR, 1, "0 inf 5 1\n")),
        &["vertex 0: y must be a finite number", "got inf"],
    );
    assert_refused(
        Some(&ascii(&XYZR, 1, "0 0 five 1\n")),
        &["vertex 0: property `z` must be a float number, got `five`"],
    );
    let colored = [
        "float x",
        "float y",
        "float z",
        "float radius",
        "float red",
        "uchar green",
        "float specular",
        "float reflective",
    ];
    let line = |red: &str, specular: &str, reflective: &str| {
        ascii(
            &colored,
            2,
            &format!("0 0 5 1 0 0 -1 0\n0 0 5 1 {red} 7 {specular} {reflective}\n"),
        )
    };
    for (red, specular, reflective, message) in [
        (
            "300",
            "-1",
            "0",
            "vertex 1: red must be from 0 to 255, got 300",
        ),
        (
            "-0.5",
            "-1",
            "0",
            "vertex 1: red must be from 0 to 255, got -0.5",
        ),
        (
            "1",
            "-2",
            "0",
            "vertex 1: specular must be -1 (matte) or a number >= 0, got -2",
        ),
        (
            "1",
            "10",
            "1.5",
            "vertex 1: reflective must be from 0 to 1, got 1.5",
        ),
    ] {
        assert_refused(Some(&line(red, specular, reflective)), &[message]);
    }
    assert_refused(
        Some(&ascii(
            &[
                "float x",
                "float y",
                "float z",
                "float radius",
                "uchar blue",
            ],
            1,
            "0 0 5 1 256\n",
        )),
        &["vertex 0: property `blue` must be a uchar number, got `256`"],
    );
}

#[test]
fn a_missing_file_or_a_folder_is_refused_where_the_scene_names_it() {
    assert_refused(
        None,
        &[
            "scene.toml:15:8: sphere_files[0].path names s.ply, which cannot be read",
            "No such file",
        ],
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), scene_with("s.ply")).unwrap();
    std::fs::create_dir(dir.path().join("s.ply")).unwrap();
    let out = raypack(&["check", "scene.toml"], dir.path());
    assert_eq!(out.status.code(), Some(3));
    assert!(
        stderr(&out).contains("names s.ply, which is a directory"),
        "{}",
        stderr(&out)
    );
}

/// The spheres the encodings below hold.
fn expected() -> Vec<Sphere> {
    let first = Sphere {
        center: Vec3::new(1.5, -2.0, 7.25),
        radius: 0.5,
        color: Vec3::new(255.0, 128.0, 0.0),
        specular: Some(500.0),
        reflective: 0.25,
    };
    let second = Sphere {
        center: Vec3::new(-3.0, 0.0, 9.0),
        radius: 2.0,
        color: Vec3::splat(255.0),
        specular: None,
        reflective: 0.0,
    };
    vec![first, second]
}

#[test]
fn every_encoding_loads_the_same_spheres_after_the_toml_ones() {
    let properties = [
        "double x",
        "float y",
        "float z",
        "ushort radius_ignored",
        "float radius",
        "uchar red",
        "uchar green",
        "uchar blue",
        "int specular",
        "float reflective",
    ];
    // The second vertex has no colour, specular or reflective: the defaults apply.
    let minimal = ["float x", "float y", "float z", "float radius"];
    // The values of `properties`, each as its own type writes it, big endian; the little-endian
    // file holds each value's bytes reversed.
    let values: [Vec<u8>; 10] = [
        1.5f64.to_be_bytes().to_vec(),
        (-2.0f32).to_be_bytes().to_vec(),
        7.25f32.to_be_bytes().to_vec(),
        7u16.to_be_bytes().to_vec(),
        0.5f32.to_be_bytes().to_vec(),
        vec![255],
        vec![128],
        vec![0],
        500i32.to_be_bytes().to_vec(),
        0.25f32.to_be_bytes().to_vec(),
    ];
    let mut little = header("binary_little_endian", 1, &properties);
    let mut big = header("binary_big_endian", 1, &properties);
    for value in values {
        big.extend(&value);
        little.extend(value.iter().rev());
    }
    let second_little = binary(&minimal, 1, &[-3.0, 0.0, 9.0, 2.0]);
    let text = ascii(&properties, 1, "1.5 -2 7.25 7 0.5 255 128 0 500 0.25\n");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("second.ply"), second_little).unwrap();
    for (name, first) in [
        ("little.ply", little),
        ("big.ply", big),
        ("ascii.ply", text),
    ] {
        std::fs::create_dir_all(dir.path().join("sub")).unwrap();
        std::fs::write(dir.path().join("sub").join(name), first).unwrap();
        let scene =
            scene_with(&format!("sub/{name}")) + "\n[[sphere_files]]\npath = \"second.ply\"\n";
        std::fs::write(dir.path().join("scene.toml"), scene).unwrap();
        let loaded = load(&dir.path().join("scene.toml")).unwrap_or_else(|e| panic!("{name}: {e}"));
        let spheres = &loaded.animation.scene().spheres;
        assert_eq!(spheres.len(), 3, "{name}");
        assert_eq!(
            spheres[0].center,
            Vec3::new(0.0, 0.0, 9.0),
            "[[spheres]] first"
        );
        assert_eq!(spheres[1..], expected(), "{name}");
        let counts: Vec<usize> = loaded.sources.iter().map(|source| source.spheres).collect();
        assert_eq!(counts, [1, 1, 1], "{name}");
        assert!(
            loaded.sources[1].file.ends_with(&format!("sub/{name}")),
            "{:?}",
            loaded.sources
        );
    }
}

#[test]
fn generate_gives_the_same_bytes_for_the_same_arguments() {
    let run = |seed: &str| {
        let dir = tempfile::tempdir().unwrap();
        for layout in ["field", "random"] {
            let (toml, ply) = (format!("{layout}.toml"), format!("{layout}.ply"));
            let inline = format!("{layout}-inline.toml");
            let base = ["generate", layout, "--spheres", "500", "--seed", seed, "-o"];
            for outputs in [&[&toml, "--ply", &ply][..], &[&inline]] {
                let out = raypack(&[&base[..], outputs].concat(), dir.path());
                assert!(out.status.success(), "{}", stderr(&out));
            }
        }
        files_in(dir.path())
            .into_iter()
            .map(|name| std::fs::read(dir.path().join(&name)).unwrap())
            .collect::<Vec<_>>()
    };
    let first = run("7");
    assert_eq!(first.len(), 6);
    assert_eq!(first, run("7"));
    assert_ne!(first, run("8"));
}

#[test]
fn generate_writes_the_samples_per_pixel_it_is_given() {
    let dir = tempfile::tempdir().unwrap();
    let base = ["generate", "random", "--spheres", "20", "-o", "scene.toml"];
    for (extra, samples) in [(&[][..], 1), (&["--spp", "16"][..], 16)] {
        let out = raypack(&[&base[..], extra].concat(), dir.path());
        assert!(out.status.success(), "{}", stderr(&out));
        let scene = load_scene(&dir.path().join("scene.toml")).unwrap();
        assert_eq!(scene.render.samples, samples, "generate {extra:?}");
    }
}

#[test]
fn generate_refuses_one_file_for_the_scene_and_its_spheres() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("d")).unwrap();
    for (output, ply) in [("p.toml", "p.toml"), ("p.toml", "./d/../p.toml")] {
        let args = [
            "generate",
            "field",
            "--spheres",
            "5",
            "-o",
            output,
            "--ply",
            ply,
        ];
        let out = raypack(&args, dir.path());
        assert_eq!(out.status.code(), Some(2), "{ply}: {}", stderr(&out));
        assert!(stderr(&out).contains("name one file"), "{}", stderr(&out));
        assert_eq!(files_in(dir.path()), ["d"], "nothing is written");
    }
}

#[test]
fn a_scene_renders_byte_identically_from_toml_and_from_ply() {
    let dir = tempfile::tempdir().unwrap();
    let generate = |args: &[&str]| {
        let out = raypack(
            &[
                &[
                    "generate",
                    "field",
                    "--spheres",
                    "3000",
                    "--seed",
                    "3",
                    "--width",
                    "96",
                    "--height",
                    "54",
                ],
                args,
            ]
            .concat(),
            dir.path(),
        );
        assert!(out.status.success(), "{}", stderr(&out));
    };
    generate(&["-o", "inline.toml"]);
    std::fs::create_dir(dir.path().join("spheres")).unwrap();
    generate(&["-o", "from-ply.toml", "--ply", "spheres/field.ply"]);
    let inline = load_scene(&dir.path().join("inline.toml")).unwrap();
    assert_eq!(
        inline,
        load_scene(&dir.path().join("from-ply.toml")).unwrap()
    );
    assert_eq!(inline.spheres.len(), 3000);
    for backend in ["packet", "scalar"] {
        let mut images = Vec::new();
        for scene in ["inline.toml", "from-ply.toml"] {
            let out_name = format!("{scene}.{backend}.ppm");
            let out = raypack(
                &["render", scene, "-o", &out_name, "--backend", backend],
                dir.path(),
            );
            assert!(out.status.success(), "{}", stderr(&out));
            images.push(std::fs::read(dir.path().join(out_name)).unwrap());
        }
        assert_eq!(images[0], images[1], "{backend}");
    }
    let out = raypack(&["check", "from-ply.toml"], dir.path());
    let message = stderr(&out);
    assert!(message.contains("3000 spheres (0 in from-ply.toml, 3000 in spheres/field.ply), 3 lights, 1 frame; loaded in"), "{message}");
}
