//! The lab's logo as an image: a PNG (`png`) or JPEG (`zune-jpeg`) file named in the template,
//! decoded once when the template loads into 8-bit RGB or RGBA pixels (printpdf turns an alpha
//! channel into a soft mask, so a transparent logo prints on white).

use std::path::Path;

use printpdf::{RawImage, RawImageData, RawImageFormat};

/// The largest logo file read, bytes.
pub const MAX_LOGO_FILE_BYTES: u64 = 16 * 1024 * 1024;
/// The most pixels a logo may have (width x height), checked from the file's header before
/// anything is decoded: 16 megapixels is far more than a logo printed a few cm wide needs.
pub const MAX_LOGO_PIXELS: u64 = 16_000_000;
/// The widest or highest logo, pixels.
pub const MAX_LOGO_SIDE_PX: u64 = 16_384;

/// Refuse a logo whose header claims more pixels than the limits, before decoding it.
fn check_logo_size(width: u64, height: u64) -> Result<(), String> {
    if width > MAX_LOGO_SIDE_PX || height > MAX_LOGO_SIDE_PX || width * height > MAX_LOGO_PIXELS {
        return Err(format!(
            "the image claims {width} x {height} pixels, over tintlab's logo limit of {MAX_LOGO_PIXELS} pixels ({MAX_LOGO_SIDE_PX} per side); scale the logo down (a few hundred pixels high prints sharp)"
        ));
    }
    Ok(())
}

/// A decoded logo.
#[derive(Debug, Clone, PartialEq)]
pub struct LogoImage {
    pub width_px: usize,
    pub height_px: usize,
    /// 3 (RGB) or 4 (RGBA) bytes per pixel, rows top to bottom.
    pub channels: usize,
    pub pixels: Vec<u8>,
}

impl LogoImage {
    /// Width over height.
    pub fn aspect(&self) -> f32 {
        self.width_px as f32 / self.height_px as f32
    }

    pub(crate) fn raw(&self) -> RawImage {
        RawImage {
            pixels: RawImageData::U8(self.pixels.clone()),
            width: self.width_px,
            height: self.height_px,
            data_format: if self.channels == 4 {
                RawImageFormat::RGBA8
            } else {
                RawImageFormat::RGB8
            },
            tag: Vec::new(),
        }
    }

    /// Read a PNG or JPEG (chosen by the file's signature, not its name). The error says what
    /// is wrong with the file; the template loader adds the template file and line.
    pub fn read(path: &Path) -> Result<LogoImage, String> {
        let bytes = tintlab_files::read_limited(path, MAX_LOGO_FILE_BYTES, "a logo image")
            .map_err(|e| e.to_string())?;
        LogoImage::decode(&bytes).map_err(|e| format!("{}: {e}", path.display()))
    }

    pub fn decode(bytes: &[u8]) -> Result<LogoImage, String> {
        let img = if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
            decode_png(bytes)?
        } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
            decode_jpeg(bytes)?
        } else {
            return Err("not a PNG or JPEG image (the logo must be a .png or .jpg file)".into());
        };
        if img.width_px == 0 || img.height_px == 0 {
            return Err("the image is empty (0 pixels wide or high)".into());
        }
        Ok(img)
    }
}

fn decode_png(bytes: &[u8]) -> Result<LogoImage, String> {
    let mut decoder = png::Decoder::new(bytes);
    // Palette and low bit depths to 8 bits, 16 bits down to 8.
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder
        .read_info()
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    check_logo_size(reader.info().width as u64, reader.info().height as u64)?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    buf.truncate(info.buffer_size());
    let (w, h) = (info.width as usize, info.height as usize);
    let (channels, pixels) = match info.color_type {
        png::ColorType::Rgb => (3, buf),
        png::ColorType::Rgba => (4, buf),
        png::ColorType::Grayscale => (3, buf.iter().flat_map(|&v| [v, v, v]).collect()),
        png::ColorType::GrayscaleAlpha => (
            4,
            buf.chunks_exact(2)
                .flat_map(|p| [p[0], p[0], p[0], p[1]])
                .collect(),
        ),
        png::ColorType::Indexed => return Err("indexed PNG was not expanded".into()),
    };
    Ok(LogoImage {
        width_px: w,
        height_px: h,
        channels,
        pixels,
    })
}

fn decode_jpeg(bytes: &[u8]) -> Result<LogoImage, String> {
    let mut decoder = zune_jpeg::JpegDecoder::new(bytes);
    decoder
        .decode_headers()
        .map_err(|e| format!("not a readable JPEG: {e:?}"))?;
    let (w, h) = decoder
        .dimensions()
        .ok_or_else(|| "not a readable JPEG: no header".to_string())?;
    check_logo_size(w as u64, h as u64)?;
    let pixels = decoder
        .decode()
        .map_err(|e| format!("not a readable JPEG: {e:?}"))?;
    let info = decoder
        .info()
        .ok_or_else(|| "not a readable JPEG: no header".to_string())?;
    let (w, h) = (info.width as usize, info.height as usize);
    let n = pixels.len() / (w * h).max(1);
    let pixels = match n {
        3 => pixels,
        1 => pixels.iter().flat_map(|&v| [v, v, v]).collect(),
        4 => pixels
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
        _ => return Err(format!("unsupported JPEG with {n} components per pixel")),
    };
    Ok(LogoImage {
        width_px: w,
        height_px: h,
        channels: 3,
        pixels,
    })
}
