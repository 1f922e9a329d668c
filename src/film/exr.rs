//! OpenEXR output and input: the framebuffer as linear float32 `R`, `G`, `B` (the 0..255
//! colours / 255, unclamped), and the output variables as further channels.
//!
//! `255 * R`, clamped and rounded as [`Framebuffer::to_rgb8`] does, gives the PNG's bytes back
//! exactly: dividing by 255 and multiplying again round-trips every f32 the renderer makes
//! within a fraction of an ulp, far from the rounding boundaries of whole levels.

use std::io::{Read, Seek, Write};
use std::path::Path;

use exr::prelude::{
    AnyChannel, AnyChannels, Blocks, Compression, Encoding, FlatSamples, Image, Layer,
    LayerAttributes, LineOrder, ReadChannels, ReadLayers, SmallVec, WritableImage,
};

use image::RgbImage;

use super::{percent, to_channel, Framebuffer};
use crate::error::{Error, Result};
use crate::render::{Aov, Aovs};

/// The image's channels: colour, then each output variable asked for.
fn channels(framebuffer: &Framebuffer, aovs: &Aovs) -> Vec<AnyChannel<FlatSamples>> {
    let pixels = framebuffer.pixels();
    let float = |name: &str, value: &dyn Fn(usize) -> f32| {
        AnyChannel::new(
            name,
            FlatSamples::F32((0..pixels.len()).map(value).collect()),
        )
    };
    let mut channels = vec![
        float("R", &|i| pixels[i].x / 255.0),
        float("G", &|i| pixels[i].y / 255.0),
        float("B", &|i| pixels[i].z / 255.0),
    ];
    let aov = &aovs.pixels;
    for variable in aovs.set.iter() {
        match variable {
            Aov::Depth => channels.push(float("Z", &|i| aov[i].depth)),
            Aov::Normal => channels.extend([
                float("N.X", &|i| aov[i].normal.x),
                float("N.Y", &|i| aov[i].normal.y),
                float("N.Z", &|i| aov[i].normal.z),
            ]),
            Aov::Id => channels.push(AnyChannel::new(
                "id",
                FlatSamples::U32(aov.iter().map(|pixel| pixel.id).collect()),
            )),
            Aov::Albedo => channels.extend([
                float("albedo.R", &|i| aov[i].albedo.x),
                float("albedo.G", &|i| aov[i].albedo.y),
                float("albedo.B", &|i| aov[i].albedo.z),
            ]),
        }
    }
    channels
}

/// Writes `framebuffer` and `aovs` as an EXR file to `out`: RLE-compressed scanlines, which
/// every OpenEXR reader takes. Measured on a 1080p render (11 channels, Xeon, 2 threads): RLE
/// writes in 0.04 s (RGB) / 0.17 s (all AOVs), ZIP in 0.15 / 1.07 s and PIZ in 0.34 / 0.88 s,
/// for files 1.5 times smaller than RLE's; uncompressed is 2.5 times larger.
pub fn write_exr(
    framebuffer: &Framebuffer,
    aovs: &Aovs,
    out: impl Write + Seek,
) -> std::result::Result<(), exr::error::Error> {
    let size = (framebuffer.width() as usize, framebuffer.height() as usize);
    let channels = AnyChannels::sort(SmallVec::from_vec(channels(framebuffer, aovs)));
    let encoding = Encoding {
        compression: Compression::RLE,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let layer = Layer::new(size, LayerAttributes::default(), encoding, channels);
    Image::from_layer(layer).write().to_buffered(out)
}

/// An error of the EXR codec on the file `path`, as the library's error.
pub(super) fn codec_error(path: &Path, error: exr::error::Error) -> Error {
    match error {
        exr::error::Error::Io(source) => Error::io(path, source),
        other => Error::Other(format!("{}: {other}", path.display())),
    }
}

/// The channels of an EXR image, each row-major from the top-left pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct ExrImage {
    pub width: u32,
    pub height: u32,
    /// Name and samples, in the file's (alphabetical) order.
    pub channels: Vec<(String, Samples)>,
}

/// The samples of one channel: float (half floats widened) or integer, as the file holds them,
/// so that ids past 2^24 stay exact.
#[derive(Debug, Clone, PartialEq)]
pub enum Samples {
    Float(Vec<f32>),
    Uint(Vec<u32>),
}

impl Samples {
    /// The samples as floats (integers rounded to the nearest float).
    pub fn to_f32(&self) -> Vec<f32> {
        match self {
            Samples::Float(values) => values.clone(),
            Samples::Uint(values) => values.iter().map(|&value| value as f32).collect(),
        }
    }

    /// Sample `index`, exactly.
    fn value(&self, index: usize) -> f64 {
        match self {
            Samples::Float(values) => f64::from(values[index]),
            Samples::Uint(values) => f64::from(values[index]),
        }
    }

    fn len(&self) -> usize {
        match self {
            Samples::Float(values) => values.len(),
            Samples::Uint(values) => values.len(),
        }
    }
}

impl ExrImage {
    /// The samples of channel `name`.
    pub fn channel(&self, name: &str) -> Option<&Samples> {
        self.channels
            .iter()
            .find(|(channel, _)| channel == name)
            .map(|(_, samples)| samples)
    }

    pub fn channel_names(&self) -> Vec<&str> {
        self.channels
            .iter()
            .map(|(name, _)| name.as_str())
            .collect()
    }
    /// The 8-bit image of its `R`, `G`, `B` channels: `255 x` value, clamped and rounded as
    /// [`Framebuffer::to_rgb8`] does, so a render's EXR gives its PNG's pixels. `None` if a
    /// colour channel is missing.
    pub fn to_rgb8(&self) -> Option<RgbImage> {
        let [r, g, b] = ["R", "G", "B"].map(|name| self.channel(name).map(Samples::to_f32));
        let (r, g, b) = (r?, g?, b?);
        let bytes = (0..r.len())
            .flat_map(|i| [r[i], g[i], b[i]])
            .map(|value| to_channel(255.0 * value))
            .collect();
        RgbImage::from_raw(self.width, self.height, bytes)
    }
}

/// How one channel of two float images differs.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelDiff {
    pub name: String,
    /// The largest absolute difference (infinite where one side is infinite and the other not).
    pub max_difference: f64,
    /// The mean squared difference.
    pub mse: f64,
}

/// How two float images of the same size differ in the channels compared.
#[derive(Debug, Clone, PartialEq)]
pub struct FloatDiff {
    pub pixels: u64,
    /// Pixels whose compared channels are all equal (NaN equal to NaN, infinity to itself).
    pub identical: u64,
    pub channels: Vec<ChannelDiff>,
}

impl FloatDiff {
    pub fn identical_percent(&self) -> f64 {
        percent(self.identical, self.pixels)
    }

    /// The largest absolute difference of any channel.
    pub fn max_difference(&self) -> f64 {
        self.channels
            .iter()
            .map(|channel| channel.max_difference)
            .fold(0.0, f64::max)
    }

    /// The mean squared difference over every channel compared.
    pub fn mse(&self) -> f64 {
        let total: f64 = self.channels.iter().map(|channel| channel.mse).sum();
        total / self.channels.len().max(1) as f64
    }
}

/// The difference of two samples: 0 where they are equal, NaN with NaN included; infinite
/// where only one is NaN, so that no limit lets a NaN pass.
fn sample_difference(a: f64, b: f64) -> f64 {
    match (a.is_nan(), b.is_nan()) {
        (true, true) => 0.0,
        (true, false) | (false, true) => f64::INFINITY,
        _ if a == b => 0.0,
        _ => (a - b).abs(),
    }
}

/// Channel `name` of `image`, or an error that names what `image` (`which`) has instead.
fn named_channel<'a>(
    image: &'a ExrImage,
    name: &str,
    which: &str,
) -> std::result::Result<&'a Samples, String> {
    image.channel(name).ok_or_else(|| {
        let names = image.channel_names().join(", ");
        format!("{which} has no channel {name:?}; it has {names}")
    })
}

/// Compares channels `names` of two images of the same size; the error says which channel
/// one of them lacks.
pub fn diff_channels(
    a: &ExrImage,
    b: &ExrImage,
    names: &[&str],
) -> std::result::Result<FloatDiff, String> {
    let pixels = a.width as usize * a.height as usize;
    let mut differs = vec![false; pixels];
    let mut channels = Vec::new();
    for &name in names {
        let (x, y) = (
            named_channel(a, name, "the first image")?,
            named_channel(b, name, "the second image")?,
        );
        let mut max_difference = 0.0f64;
        let mut squares = 0.0f64;
        for (index, differs) in differs.iter_mut().enumerate() {
            let difference = sample_difference(x.value(index), y.value(index));
            *differs |= difference != 0.0;
            max_difference = max_difference.max(difference);
            squares += difference * difference;
        }
        channels.push(ChannelDiff {
            name: name.to_owned(),
            max_difference,
            mse: squares / pixels.max(1) as f64,
        });
    }
    Ok(FloatDiff {
        pixels: pixels as u64,
        identical: differs.iter().filter(|&&differs| !differs).count() as u64,
        channels,
    })
}

/// Reads the first layer of an EXR file, every channel, at full resolution.
pub fn read_exr(path: &Path) -> Result<ExrImage> {
    check_size(path)?;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    read_exr_from(std::io::BufReader::new(file)).map_err(|message| {
        Error::Other(format!(
            "{}: not a readable EXR image: {message}",
            path.display()
        ))
    })
}

/// The most bytes of samples an EXR image may decode to: every channel of raypack's largest
/// render with all its AOVs (11 channels of 4 bytes at 2^28 pixels), and no more.
const MAX_DECODED_BYTES: u64 = 11 * 4 * crate::scene::MAX_PIXELS;

/// Refuses, from its header alone, an image larger than raypack renders, before the decoder
/// allocates what the header claims.
fn check_size(path: &Path) -> Result<()> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let meta = exr::meta::MetaData::read_from_buffered(std::io::BufReader::new(file), false)
        .map_err(|error| {
            Error::Other(format!(
                "{}: not a readable EXR image: {error}",
                path.display()
            ))
        })?;
    for header in &meta.headers {
        let (width, height) = (header.layer_size.width(), header.layer_size.height());
        let pixels = width as u64 * height as u64;
        let channels = header.channels.list.len() as u64;
        let side = crate::scene::MAX_SIDE as usize;
        if width > side || height > side || pixels * channels * 4 > MAX_DECODED_BYTES {
            return Err(Error::Other(format!(
                "{}: the EXR image is {width}x{height} with {channels} channels; raypack reads \
                 images of at most {side} pixels a side and {MAX_DECODED_BYTES} bytes of samples",
                path.display()
            )));
        }
    }
    Ok(())
}

fn read_exr_from(input: impl Read + Seek) -> std::result::Result<ExrImage, String> {
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(input)
        .map_err(|error| error.to_string())?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.width(), layer.size.height());
    let side = |n: usize| u32::try_from(n).map_err(|_| format!("a side of {n} pixels"));
    let channels = layer
        .channel_data
        .list
        .into_iter()
        .map(|channel| {
            let samples = match channel.sample_data {
                FlatSamples::U32(values) => Samples::Uint(values),
                FlatSamples::F32(values) => Samples::Float(values),
                FlatSamples::F16(values) => {
                    Samples::Float(values.iter().map(|v| v.to_f32()).collect())
                }
            };
            if samples.len() != width * height {
                return Err(format!(
                    "channel {} has {} samples for {width}x{height} pixels",
                    channel.name,
                    samples.len()
                ));
            }
            Ok((channel.name.to_string(), samples))
        })
        .collect::<std::result::Result<_, String>>()?;
    Ok(ExrImage {
        width: side(width)?,
        height: side(height)?,
        channels,
    })
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::render::{AovPixel, AovSet};

    /// `255 x (v / 255)` has the 8-bit level of `v` wherever a level's rounding could tip:
    /// every f32 within 64 ulps of each half-integer (the ties of round half to even) and of
    /// each whole level, from -1 to 256.
    #[test]
    fn colours_over_255_give_their_levels_back() {
        for twice in -2..=512 {
            let boundary = twice as f32 / 2.0;
            for ulps in -64..=64i32 {
                let value = f32::from_bits(boundary.to_bits().wrapping_add_signed(ulps));
                if !value.is_finite() || (value - boundary).abs() > 0.01 {
                    continue;
                }
                assert_eq!(
                    to_channel(255.0 * (value / 255.0)),
                    to_channel(value),
                    "{value:e}"
                );
            }
        }
    }

    #[test]
    fn a_nan_against_a_number_is_an_infinite_difference() {
        assert_eq!(sample_difference(f64::NAN, 1.0), f64::INFINITY);
        assert_eq!(sample_difference(0.0, f64::NAN), f64::INFINITY);
        assert_eq!(sample_difference(f64::NAN, f64::NAN), 0.0);
        assert_eq!(sample_difference(f64::INFINITY, f64::INFINITY), 0.0);
        assert_eq!(sample_difference(1.0, 3.5), 2.5);
    }

    #[test]
    fn an_image_and_its_variables_read_back_as_written() {
        let mut framebuffer = Framebuffer::new(3, 2);
        for (i, pixel) in framebuffer.pixels_mut().iter_mut().enumerate() {
            *pixel = Vec3::new(i as f32 * 100.0, 300.0, -2.5);
        }
        let hit = AovPixel {
            depth: 4.5,
            normal: Vec3::new(0.0, 0.6, -0.8),
            id: 7,
            albedo: Vec3::new(1.0, 0.5, 0.0),
        };
        let aovs = Aovs {
            set: Aov::ALL.into_iter().collect::<AovSet>(),
            pixels: vec![hit, AovPixel::BACKGROUND, hit, hit, hit, hit],
        };
        let mut file = std::io::Cursor::new(Vec::new());
        write_exr(&framebuffer, &aovs, &mut file).unwrap();
        file.set_position(0);
        let image = read_exr_from(file).unwrap();
        assert_eq!((image.width, image.height), (3, 2));
        let mut names = image.channel_names();
        names.sort_unstable();
        let expected = [
            "B", "G", "N.X", "N.Y", "N.Z", "R", "Z", "albedo.B", "albedo.G", "albedo.R", "id",
        ];
        assert_eq!(names, expected);
        let floats = |name| image.channel(name).unwrap().to_f32();
        assert_eq!(floats("R")[5], 500.0 / 255.0, "unclamped, over 1");
        assert_eq!(floats("B")[0], -2.5 / 255.0, "below 0");
        assert_eq!(floats("Z")[..2], [4.5, f32::INFINITY]);
        assert_eq!(floats("N.Z")[..2], [-0.8, 0.0]);
        assert_eq!(floats("albedo.G")[0], 0.5);
        let ids = Samples::Uint(vec![7, 0, 7, 7, 7, 7]);
        assert_eq!(image.channel("id"), Some(&ids), "an integer channel");
    }
}
