//! EXR output end to end: the files `raypack render` writes, read back by `raypack diff` and
//! by the library, against the PNG of the same render.

use std::path::Path;

use crate::common::{files_in, raypack, stderr};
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

/// The sRGB EOTF (IEC 61966-2-1), written here from the standard rather than taken from the
/// code under test: a display value (1 = white) to linear light.
fn srgb_eotf(display: f64) -> f64 {
    if display <= 0.04045 {
        display / 12.92
    } else {
        ((display + 0.055) / 1.055).powf(2.4)
    }
}

/// Its inverse, as the standard writes it.
fn srgb_oetf(linear: f64) -> f64 {
    if linear <= 0.0031308 {
        12.92 * linear
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    }
}

/// A canvas's byte of an f32 level: clamped to 0..255, rounded half to even.
fn canvas_byte(level: f32) -> u8 {
    level.clamp(0.0, 255.0).round_ties_even() as u8
}

/// Every channel of the first layer of an EXR file, with its attributes, as the `exr` crate
/// reads it.
fn read_with_exr_crate(
    path: &Path,
) -> exr::prelude::Image<exr::prelude::Layer<exr::prelude::AnyChannels<exr::prelude::FlatSamples>>>
{
    use exr::prelude::{ReadChannels, ReadLayers};
    exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .unwrap()
}

/// The float samples of channel `name`.
fn floats<'a>(
    layer: &'a exr::prelude::Layer<exr::prelude::AnyChannels<exr::prelude::FlatSamples>>,
    name: &str,
) -> &'a [f32] {
    let channel = layer
        .channel_data
        .list
        .iter()
        .find(|channel| channel.name.to_string() == name)
        .unwrap_or_else(|| panic!("no channel {name}"));
    match &channel.sample_data {
        exr::prelude::FlatSamples::F32(samples) => samples,
        _ => panic!("{name} is not float32"),
    }
}

/// The EXR of a book scene holds, for every pixel, the linear light of the PNG's display
/// levels: within the half level the PNG rounded away, and the PNG's byte exactly once encoded
/// back to sRGB and rounded as the canvas does.
#[test]
fn the_exr_holds_the_linear_light_of_the_pngs_levels() {
    let dir = tempfile::tempdir().unwrap();
    let scene = format!("{BOOK}/raytracer-05.toml");
    for output in ["out.png", "out.exr"] {
        let args = [
            "render", &scene, "--width", "300", "--height", "300", "-o", output,
        ];
        assert_exit(&raypack(&args, dir.path()), 0);
    }
    let png = image::open(dir.path().join("out.png")).unwrap().to_rgb8();
    let exr = read_with_exr_crate(&dir.path().join("out.exr"));
    let layer = &exr.layer_data;
    let channels = [floats(layer, "R"), floats(layer, "G"), floats(layer, "B")];
    let mut levels_seen = std::collections::BTreeSet::new();
    for (index, pixel) in png.pixels().enumerate() {
        for (channel, &byte) in channels.iter().zip(&pixel.0) {
            let linear = channel[index];
            levels_seen.insert(byte);
            let low = srgb_eotf((f64::from(byte) - 0.5) / 255.0);
            let high = srgb_eotf((f64::from(byte) + 0.5) / 255.0);
            let linear64 = f64::from(linear);
            assert!(
                (byte == 0 || linear64 >= low * (1.0 - 1e-6))
                    && (byte == 255 || linear64 <= high * (1.0 + 1e-6)),
                "pixel {index}: level {byte} is {low:e}..{high:e} in linear light, not {linear:e}"
            );
            let back = canvas_byte((255.0 * srgb_oetf(linear64)) as f32);
            assert_eq!(back, byte, "pixel {index}: {linear:e}");
        }
    }
    assert!(
        levels_seen.len() > 200,
        "a test of most levels: {}",
        levels_seen.len()
    );
}

/// The header says what the colours are and how the image was made.
#[test]
fn the_exr_header_has_its_primaries_and_how_it_was_made() {
    use exr::prelude::AttributeValue;
    let dir = tempfile::tempdir().unwrap();
    let orbit = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/animation/orbit.toml");
    // Frame 3 of the animation, named by its frame number.
    let render = |name: &str, extra: &[&str]| {
        let pattern = format!("{name}-{{frame}}.exr");
        let args = [
            &[
                "render", orbit, "--frames", "3", "--spp", "4", "-o", &pattern,
            ][..],
            &["--width", "32", "--height", "24"],
            extra,
        ]
        .concat();
        assert_exit(&raypack(&args, dir.path()), 0);
        read_with_exr_crate(&dir.path().join(format!("{name}-3.exr")))
    };
    let image = render("plain", &[]);
    let chromaticities = image.attributes.chromaticities.expect("chromaticities");
    let xy = |point: exr::prelude::Vec2<f32>| (point.0, point.1);
    assert_eq!(xy(chromaticities.red), (0.64, 0.33), "Rec. 709 red");
    assert_eq!(xy(chromaticities.green), (0.30, 0.60));
    assert_eq!(xy(chromaticities.blue), (0.15, 0.06));
    assert_eq!(xy(chromaticities.white), (0.3127, 0.3290), "D65");
    let attributes = &image.layer_data.attributes;
    let software = attributes.software_name.as_ref().expect("software");
    assert_eq!(
        software.to_string(),
        format!("raypack {}", env!("CARGO_PKG_VERSION"))
    );
    let other = |name: &str| attributes.other.get(&exr::prelude::Text::from(name));
    assert!(
        matches!(other("scene"), Some(AttributeValue::Text(text)) if text == orbit),
        "{:?}",
        other("scene")
    );
    assert!(matches!(other("frame"), Some(AttributeValue::I32(3))));
    assert!(matches!(other("samples"), Some(AttributeValue::I32(4))));
    assert!(other("renderTime").is_none(), "not unless asked for");

    let timed = render("timed", &["--record-render-time"]);
    let time = timed
        .layer_data
        .attributes
        .other
        .get(&exr::prelude::Text::from("renderTime"));
    assert!(
        matches!(time, Some(AttributeValue::F32(seconds)) if *seconds > 0.0),
        "{time:?}"
    );
}

/// The albedo is a colour: linear light, as the colour channels are.
#[test]
fn the_albedo_is_linear_light_of_the_spheres_colour() {
    let dir = tempfile::tempdir().unwrap();
    let scene = "[render]\nwidth = 8\nheight = 8\n\n[[spheres]]\ncenter = [0, 0, 3]\n\
                 radius = 1\ncolor = [128, 64, 200]\n\n[[lights]]\ntype = \"ambient\"\n\
                 intensity = 1\n";
    std::fs::write(dir.path().join("s.toml"), scene).unwrap();
    let args = ["render", "s.toml", "--aov", "albedo", "-o", "s.exr"];
    assert_exit(&raypack(&args, dir.path()), 0);
    let image = read_with_exr_crate(&dir.path().join("s.exr"));
    let centre = 4 * 8 + 4;
    for (name, level) in [("albedo.R", 128.0), ("albedo.G", 64.0), ("albedo.B", 200.0)] {
        let albedo = f64::from(floats(&image.layer_data, name)[centre]);
        let expected = srgb_eotf(level / 255.0);
        assert!(
            (albedo - expected).abs() < 1e-6,
            "{name}: {albedo} against {expected}"
        );
    }
}

/// The PNG's text chunks: the program, the scene, the frame and the samples, and the render
/// time only when asked for, so that two renders of a frame are the same bytes.
#[test]
fn the_png_says_how_it_was_made_in_text_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let orbit = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/animation/orbit.toml");
    let render = |output: &str, extra: &[&str]| {
        let args = [
            &["render", orbit, "--frames", "5", "--spp", "2", "-o", output][..],
            &["--width", "32", "--height", "24"],
            extra,
        ]
        .concat();
        assert_exit(&raypack(&args, dir.path()), 0);
        let file = std::fs::File::open(dir.path().join(output)).unwrap();
        let reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .unwrap();
        let text: Vec<(String, String)> = reader
            .info()
            .uncompressed_latin1_text
            .iter()
            .map(|chunk| (chunk.keyword.clone(), chunk.text.clone()))
            .collect();
        text
    };
    let text = render("a.png", &[]);
    let expected = [
        ("Software", format!("raypack {}", env!("CARGO_PKG_VERSION"))),
        ("Scene", orbit.to_owned()),
        ("Frame", "5".to_owned()),
        ("Samples", "2".to_owned()),
    ]
    .map(|(keyword, text)| (keyword.to_owned(), text));
    assert_eq!(text, expected);
    render("b.png", &[]);
    let bytes = |name: &str| std::fs::read(dir.path().join(name)).unwrap();
    assert!(
        bytes("a.png") == bytes("b.png"),
        "the same bytes, run after run"
    );

    let timed = render("timed.png", &["--record-render-time"]);
    let (keyword, time) = timed.last().unwrap();
    assert_eq!(keyword, "Render Time");
    assert!(time.ends_with(" s"), "{time}");
    let decoded = |name: &str| image::open(dir.path().join(name)).unwrap().to_rgb8();
    assert!(decoded("timed.png") == decoded("a.png"), "the same pixels");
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
    let metadata = film::Metadata::default();
    film::write(&framebuffer, &Default::default(), &a, &metadata).unwrap();
    framebuffer.pixels_mut()[5].x = f32::NAN;
    film::write(&framebuffer, &Default::default(), &b, &metadata).unwrap();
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
