//! Monochrome images: HDR radiance images (OpenEXR, one channel, f32) and camera frames (16-bit
//! greyscale PNG or TIFF), with the region statistics the import needs. Every reader checks
//! what it gets and names the file when it refuses it.

use std::io::BufWriter;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{MeasureError, Result};

/// A pixel rectangle (x, y of the top-left corner, width, height), in the image's pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rect {
    pub x: usize,
    pub y: usize,
    pub width: usize,
    pub height: usize,
}

impl Rect {
    pub fn fits(&self, width: usize, height: usize) -> bool {
        self.width > 0
            && self.height > 0
            && self.x.checked_add(self.width).is_some_and(|e| e <= width)
            && self.y.checked_add(self.height).is_some_and(|e| e <= height)
    }
    pub fn area(&self) -> usize {
        self.width * self.height
    }
}

/// An HDR image: relative radiance per second of exposure, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
    /// Pixels that were clipped in every frame of their exposure stack (their value is only a
    /// lower bound). Empty when none were.
    pub saturated: Vec<usize>,
}

/// Mean of a region and the standard error of that mean (pixel spread / sqrt(n)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionStats {
    pub mean: f64,
    pub std_error: f64,
    pub pixels: usize,
}

impl Image {
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Image {
        assert_eq!(data.len(), width * height, "image data length");
        Image {
            width,
            height,
            data,
            saturated: Vec::new(),
        }
    }

    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// Refuse NaN, infinite or negative pixels inside `rect` (a radiance cannot be negative;
    /// subtract the camera's black level before writing HDR images, or clamp at 0).
    pub fn check_region(&self, rect: &Rect, what: &str) -> Result<()> {
        for y in rect.y..rect.y + rect.height {
            for x in rect.x..rect.x + rect.width {
                let v = self.at(x, y);
                if !v.is_finite() {
                    return Err(MeasureError::Invalid(format!(
                        "pixel ({x}, {y}) in the {what} is {v}; the image is corrupt or was written with invalid values: re-export the HDR image"
                    )));
                }
                if v < 0.0 {
                    return Err(MeasureError::Invalid(format!(
                        "pixel ({x}, {y}) in the {what} is negative ({v}); radiance cannot be negative: subtract the black level before saving HDR (or clamp at 0) and re-export"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Count of the pixels in `rect` clipped in every frame of the stack.
    pub fn saturated_in(&self, rect: &Rect) -> usize {
        self.saturated
            .iter()
            .filter(|&&i| {
                let (x, y) = (i % self.width, i / self.width);
                x >= rect.x && x < rect.x + rect.width && y >= rect.y && y < rect.y + rect.height
            })
            .count()
    }

    pub fn region_stats(&self, rect: &Rect) -> RegionStats {
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for y in rect.y..rect.y + rect.height {
            let row = &self.data[y * self.width + rect.x..y * self.width + rect.x + rect.width];
            for &v in row {
                let v = v as f64;
                s += v;
                s2 += v * v;
            }
        }
        let n = rect.area() as f64;
        let mean = s / n;
        let var = if n > 1.0 {
            ((s2 - s * mean) / (n - 1.0)).max(0.0)
        } else {
            0.0
        };
        RegionStats {
            mean,
            std_error: (var / n).sqrt(),
            pixels: rect.area(),
        }
    }
}

// ---- OpenEXR ---------------------------------------------------------------------------------

/// Read the luminance of an OpenEXR file: its channel `Y` (or `L`), or its only channel.
pub fn read_exr(path: &Path) -> Result<Image> {
    use exr::prelude::{read_first_flat_layer_from_file, FlatSamples};
    crate::limits::check_image_file(path)?;
    // The header alone first: its sizes are checked before any pixel memory is allocated.
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(|e| match e {
        exr::error::Error::Io(io) => MeasureError::io(path, io),
        other => MeasureError::file(
            path,
            format!("not a readable OpenEXR image ({other}); export the HDR capture as OpenEXR"),
        ),
    })?;
    let mut total_px = 0u64;
    for header in &meta.headers {
        let size = header.layer_size;
        crate::limits::check_image_size(path, size.width() as u64, size.height() as u64)?;
        let channels = header.channels.list.len();
        if channels > crate::limits::MAX_EXR_CHANNELS {
            return Err(MeasureError::file(
                path,
                format!(
                    "has {channels} channels, over tintlab's limit of {} channels per OpenEXR image; save the luminance (Y) channel alone",
                    crate::limits::MAX_EXR_CHANNELS
                ),
            ));
        }
        total_px += (size.width() * size.height()) as u64 * channels as u64;
    }
    if total_px > crate::limits::MAX_IMAGE_PIXELS * crate::limits::MAX_EXR_CHANNELS as u64 {
        return Err(MeasureError::file(
            path,
            "its layers and channels together exceed tintlab's image limit; save one layer with the luminance (Y) channel",
        ));
    }
    let image = read_first_flat_layer_from_file(path).map_err(|e| match e {
        exr::error::Error::Io(io) => MeasureError::io(path, io),
        other => MeasureError::file(
            path,
            format!("not a readable OpenEXR image ({other}); export the HDR capture as OpenEXR"),
        ),
    })?;
    let layer = &image.layer_data;
    let (w, h) = (layer.size.width(), layer.size.height());
    let channels = &layer.channel_data.list;
    let names: Vec<String> = channels.iter().map(|c| c.name.to_string()).collect();
    let pick = names
        .iter()
        .position(|n| n == "Y")
        .or_else(|| names.iter().position(|n| n == "L"))
        .or(if names.len() == 1 { Some(0) } else { None })
        .ok_or_else(|| {
            MeasureError::file(
                path,
                format!("has channels {names:?}; tintlab needs a monochrome image with one channel (or a channel named Y)"),
            )
        })?;
    let data: Vec<f32> = match &channels[pick].sample_data {
        FlatSamples::F32(v) => v.clone(),
        other => other.values_as_f32().collect(),
    };
    if data.len() != w * h {
        return Err(MeasureError::file(
            path,
            "channel size does not match the image size; the file is damaged",
        ));
    }
    Ok(Image::new(w, h, data))
}

/// Write a one-channel (`Y`, f32) OpenEXR file, uncompressed (the import is I/O-bound and these
/// files are intermediate).
pub fn write_exr(path: &Path, image: &Image) -> Result<()> {
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, Layer, LayerAttributes, SmallVec,
        WritableImage,
    };
    let channel = AnyChannel::new("Y", FlatSamples::F32(image.data.clone()));
    let layer = Layer::new(
        (image.width, image.height),
        LayerAttributes::named("tintlab"),
        Encoding::UNCOMPRESSED,
        AnyChannels::sort(SmallVec::from_vec(vec![channel])),
    );
    owned_output(path, |tmp| {
        exr::prelude::Image::from_layer(layer)
            .write()
            .to_file(tmp)
            .map_err(|e| match e {
                exr::error::Error::Io(io) => MeasureError::io(path, io),
                other => MeasureError::file(path, format!("cannot write OpenEXR: {other}")),
            })
    })
}

/// Write a file the command owns (an import's `hdr/` folder, a simulated capture's folder)
/// atomically, replacing an earlier one: `write` fills a temporary file beside `path`, which is
/// then flushed and renamed into place, so a crash or a full disk never leaves half an image.
fn owned_output(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let out = tintlab_files::Output::new(path, tintlab_files::Overwrite::Replace);
    tintlab_files::write_output_via_path(&out, write)
}

// ---- 16-bit frames ---------------------------------------------------------------------------

/// One camera frame: raw digital numbers, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub data: Vec<u16>,
}

/// Read a 16-bit greyscale PNG or TIFF frame (by extension).
pub fn read_frame(path: &Path) -> Result<Frame> {
    match extension(path).as_str() {
        "png" => read_png16(path),
        "tif" | "tiff" => read_tiff16(path),
        other => Err(MeasureError::file(
            path,
            format!("frames must be 16-bit PNG or TIFF (.png, .tif, .tiff), not '.{other}'"),
        )),
    }
}

pub fn write_frame(path: &Path, frame: &Frame) -> Result<()> {
    match extension(path).as_str() {
        "png" => write_png16(path, frame),
        "tif" | "tiff" => write_tiff16(path, frame),
        other => Err(MeasureError::file(
            path,
            format!("cannot write frames as '.{other}'; use .png or .tif"),
        )),
    }
}

pub(crate) fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

fn read_png16(path: &Path) -> Result<Frame> {
    crate::limits::check_image_file(path)?;
    let file = std::fs::File::open(path).map_err(|e| MeasureError::io(path, e))?;
    let bad = |m: String| MeasureError::file(path, m);
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder
        .read_info()
        .map_err(|e| bad(format!("not a readable PNG ({e})")))?;
    let info = reader.info();
    let (w, h) = (info.width as usize, info.height as usize);
    crate::limits::check_image_size(path, w as u64, h as u64)?;
    if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Sixteen {
        return Err(bad(format!(
            "is a {:?} {:?}-bit PNG; camera frames must be 16-bit greyscale (save the RAW frames as 16-bit grey PNG or TIFF)",
            info.color_type, info.bit_depth
        )));
    }
    let mut buf = vec![0u8; reader.output_buffer_size()];
    reader
        .next_frame(&mut buf)
        .map_err(|e| bad(format!("PNG data is damaged ({e})")))?;
    if buf.len() < w * h * 2 {
        return Err(bad("PNG data is shorter than its size says".into()));
    }
    let data = buf
        .chunks_exact(2)
        .take(w * h)
        .map(|b| u16::from_be_bytes([b[0], b[1]]))
        .collect();
    Ok(Frame {
        width: w,
        height: h,
        data,
    })
}

fn write_png16(path: &Path, frame: &Frame) -> Result<()> {
    owned_output(path, |tmp| encode_png16(tmp, path, frame))
}

fn encode_png16(tmp: &Path, path: &Path, frame: &Frame) -> Result<()> {
    let file = std::fs::File::create(tmp).map_err(|e| MeasureError::io(path, e))?;
    let mut enc = png::Encoder::new(
        BufWriter::new(file),
        frame.width as u32,
        frame.height as u32,
    );
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    enc.set_compression(png::Compression::Fast);
    let bytes: Vec<u8> = frame.data.iter().flat_map(|v| v.to_be_bytes()).collect();
    let err = |e: png::EncodingError| MeasureError::file(path, format!("cannot write PNG: {e}"));
    let mut writer = enc.write_header().map_err(err)?;
    writer.write_image_data(&bytes).map_err(err)?;
    writer.finish().map_err(err)
}

fn read_tiff16(path: &Path) -> Result<Frame> {
    crate::limits::check_image_file(path)?;
    // The tiff crate indexes out of bounds on some damaged files (a strip table with no
    // entries): a panic there is a damaged file, reported as one.
    std::panic::catch_unwind(|| decode_tiff16(path)).unwrap_or_else(|_| {
        Err(MeasureError::file(
            path,
            "TIFF is damaged (its strip or tile tables are inconsistent); re-export the frame",
        ))
    })
}

fn decode_tiff16(path: &Path) -> Result<Frame> {
    use tiff::decoder::{Decoder, DecodingResult};
    let file = std::fs::File::open(path).map_err(|e| MeasureError::io(path, e))?;
    let bad = |m: String| MeasureError::file(path, m);
    let mut dec = Decoder::new(std::io::BufReader::new(file))
        .map_err(|e| bad(format!("not a readable TIFF ({e})")))?;
    let (w, h) = dec
        .dimensions()
        .map_err(|e| bad(format!("TIFF has no readable size ({e})")))?;
    crate::limits::check_image_size(path, w as u64, h as u64)?;
    let ct = dec
        .colortype()
        .map_err(|e| bad(format!("TIFF colour type unreadable ({e})")))?;
    if ct != tiff::ColorType::Gray(16) {
        return Err(bad(format!(
            "is a {ct:?} TIFF; camera frames must be 16-bit greyscale"
        )));
    }
    match dec
        .read_image()
        .map_err(|e| bad(format!("TIFF data is damaged ({e})")))?
    {
        DecodingResult::U16(data) if data.len() == w as usize * h as usize => Ok(Frame {
            width: w as usize,
            height: h as usize,
            data,
        }),
        _ => Err(bad(
            "TIFF pixel data does not match a 16-bit greyscale image of its size".into(),
        )),
    }
}

fn write_tiff16(path: &Path, frame: &Frame) -> Result<()> {
    owned_output(path, |tmp| encode_tiff16(tmp, path, frame))
}

fn encode_tiff16(tmp: &Path, path: &Path, frame: &Frame) -> Result<()> {
    let file = std::fs::File::create(tmp).map_err(|e| MeasureError::io(path, e))?;
    let err = |e: tiff::TiffError| MeasureError::file(path, format!("cannot write TIFF: {e}"));
    let mut enc = tiff::encoder::TiffEncoder::new(BufWriter::new(file)).map_err(err)?;
    enc.write_image::<tiff::encoder::colortype::Gray16>(
        frame.width as u32,
        frame.height as u32,
        &frame.data,
    )
    .map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_png_and_tiff_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let img = Image::new(7, 3, (0..21).map(|i| i as f32 * 0.37 + 1e-4).collect());
        let p = dir.path().join("a.exr");
        write_exr(&p, &img).unwrap();
        assert_eq!(read_exr(&p).unwrap(), img);
        let frame = Frame {
            width: 5,
            height: 4,
            data: (0..20).map(|i| (i * 3277) as u16).collect(),
        };
        for ext in ["png", "tif"] {
            let p = dir.path().join(format!("f.{ext}"));
            write_frame(&p, &frame).unwrap();
            assert_eq!(read_frame(&p).unwrap(), frame, "{ext}");
        }
    }

    #[test]
    fn region_stats_and_checks() {
        let mut img = Image::new(4, 4, vec![2.0; 16]);
        img.data[5] = 4.0;
        let r = Rect {
            x: 0,
            y: 0,
            width: 2,
            height: 2,
        };
        let s = img.region_stats(&r);
        assert!((s.mean - 2.5).abs() < 1e-12);
        assert!((s.std_error - 0.5).abs() < 1e-12); // sd 1, n 4
        img.data[0] = f32::NAN;
        assert!(img
            .check_region(&r, "sample patch")
            .unwrap_err()
            .to_string()
            .contains("pixel (0, 0) in the sample patch is NaN"));
        img.data[0] = -1.0;
        assert!(img
            .check_region(&r, "sample patch")
            .unwrap_err()
            .to_string()
            .contains("negative"));
        assert!(!Rect {
            x: 3,
            y: 0,
            width: 2,
            height: 1
        }
        .fits(4, 4));
    }
}
