//! `--crop`: a region of the image, traced alone, is that region of the whole image.

use std::path::Path;

use crate::common::{files_in, raypack, stderr};
use raypack::film::exr::read_exr;
use raypack::film::read_image;

const ORBIT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/animation/orbit.toml");

/// Bounds that start and end inside packets and rows, away from every edge.
const CROP: [u32; 4] = [3, 29, 5, 18];

fn run(dir: &Path, args: &[&str]) {
    let out = raypack(args, dir);
    assert!(out.status.success(), "{args:?}: {}", stderr(&out));
}

/// The samples of `channel` (row-major, `width` wide) inside `CROP`.
fn region<T: Copy>(samples: &[T], width: u32) -> Vec<T> {
    let [x0, x1, y0, y1] = CROP;
    (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (y * width + x) as usize))
        .map(|i| samples[i])
        .collect()
}

#[test]
fn a_crop_is_its_region_of_the_whole_image_with_samples_and_aovs() {
    let dir = tempfile::tempdir().unwrap();
    let crop = CROP.map(|v| v.to_string()).join(",");
    for backend in ["packet", "scalar"] {
        for format in ["png", "exr"] {
            let mut common = vec![
                "render",
                "--width",
                "40",
                "--height",
                "24",
                "--spp",
                "4",
                "--backend",
                backend,
            ];
            if format == "exr" {
                common.extend(["--aov", "depth,normal,id,albedo"]);
            }
            let (whole, part) = (format!("whole.{format}"), format!("part.{format}"));
            run(dir.path(), &[&common[..], &["-o", &whole]].concat());
            run(
                dir.path(),
                &[&common[..], &["-o", &part, "--crop", &crop]].concat(),
            );
            let (whole, part) = (dir.path().join(whole), dir.path().join(part));
            if format == "png" {
                let (whole, part) = (read_image(&whole).unwrap(), read_image(&part).unwrap());
                assert_eq!((part.width(), part.height()), (26, 13));
                let pixels: Vec<[u8; 3]> = whole.pixels().map(|p| p.0).collect();
                let cropped: Vec<[u8; 3]> = part.pixels().map(|p| p.0).collect();
                assert_eq!(cropped, region(&pixels, 40), "{backend} PNG");
                continue;
            }
            let (whole, part) = (read_exr(&whole).unwrap(), read_exr(&part).unwrap());
            assert_eq!((part.width, part.height), (26, 13));
            assert_eq!(whole.channel_names(), part.channel_names());
            assert!(whole.channel_names().len() >= 3 + 1 + 3 + 1 + 3);
            for (name, samples) in &whole.channels {
                let bits =
                    |values: Vec<f32>| values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                let expected = bits(region(&samples.to_f32(), 40));
                let got = bits(part.channel(name).unwrap().to_f32());
                assert_eq!(got, expected, "{backend} EXR channel {name}");
            }
        }
    }
}

#[test]
fn a_crop_goes_with_shards_and_is_checked_against_each_image() {
    let dir = tempfile::tempdir().unwrap();
    let frames = [
        "render", ORBIT, "--frames", "0-3", "--width", "40", "--height", "24",
    ];
    run(
        dir.path(),
        &[&frames[..], &["-o", "whole_{frame}.png"]].concat(),
    );
    for shard in ["0/2", "1/2"] {
        let args = [
            "-o",
            "part_{frame}.png",
            "--crop",
            "3,29,5,18",
            "--shard",
            shard,
        ];
        run(dir.path(), &[&frames[..], &args].concat());
    }
    for frame in 0..4 {
        let whole = read_image(&dir.path().join(format!("whole_{frame}.png"))).unwrap();
        let part = read_image(&dir.path().join(format!("part_{frame}.png"))).unwrap();
        let pixels: Vec<[u8; 3]> = whole.pixels().map(|p| p.0).collect();
        let cropped: Vec<[u8; 3]> = part.pixels().map(|p| p.0).collect();
        assert_eq!(cropped, region(&pixels, 40), "frame {frame}");
    }
    for (crop, fragment) in [
        ("0,41,0,10", "leaves the 40x24 image"),
        ("5,5,0,10", "holds no pixel"),
        ("1,2,3", "four numbers"),
        ("a,b,c,d", "not a crop"),
    ] {
        let out = raypack(
            &[&frames[..], &["-o", "bad_{frame}.png", "--crop", crop]].concat(),
            dir.path(),
        );
        assert_eq!(out.status.code(), Some(2), "{crop}: {}", stderr(&out));
        assert!(stderr(&out).contains(fragment), "{crop}: {}", stderr(&out));
    }
    let written = files_in(dir.path());
    assert!(
        !written.iter().any(|name| name.starts_with("bad")),
        "{written:?}"
    );
}
