//! The resource limits of every importer, stated once. Each is checked before anything large is
//! allocated: image sizes from the file's header, file sizes from the file system, counts from
//! the manifest, so a damaged or hostile file is refused with an error naming the limit instead
//! of exhausting memory. The limits are far above what the contact device produces (a frame of
//! a few megapixels, about 20 images per capture, profiles of a few hundred points).

use std::path::Path;

use crate::error::{MeasureError, Result};

/// The most pixels one image (an OpenEXR image or a camera frame) may have.
pub const MAX_IMAGE_PIXELS: u64 = 64_000_000;
/// The widest or highest image, pixels.
pub const MAX_IMAGE_SIDE_PX: u64 = 32_768;
/// The largest image file, bytes (an uncompressed 64-megapixel one-channel f32 EXR is 256 MB).
pub const MAX_IMAGE_FILE_BYTES: u64 = 1 << 30;
/// The most channels an OpenEXR image may carry (tintlab reads one of them).
pub const MAX_EXR_CHANNELS: usize = 16;
/// The most image files one capture manifest may name (five bands, profile and reflectance
/// stacks, calibration images).
pub const MAX_IMAGES_PER_CAPTURE: usize = 1_000;
/// The most points one band's profile may have.
pub const MAX_PROFILE_POINTS: usize = 100_000;
/// The largest text input (Measurement JSON, profile CSV, manifest, band definitions), bytes.
pub const MAX_TEXT_FILE_BYTES: u64 = 64 * 1024 * 1024;

/// Refuse an image whose header claims more than [`MAX_IMAGE_PIXELS`] or [`MAX_IMAGE_SIDE_PX`].
pub fn check_image_size(path: &Path, width: u64, height: u64) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(MeasureError::file(
            path,
            format!("the image is {width} x {height} pixels (empty); re-export it"),
        ));
    }
    if width > MAX_IMAGE_SIDE_PX || height > MAX_IMAGE_SIDE_PX || width * height > MAX_IMAGE_PIXELS
    {
        return Err(MeasureError::file(
            path,
            format!(
                "the image header claims {width} x {height} pixels, over tintlab's limit of {MAX_IMAGE_PIXELS} pixels per image ({MAX_IMAGE_SIDE_PX} per side); the file is damaged or not a capture image"
            ),
        ));
    }
    Ok(())
}

/// A regular image file of at most [`MAX_IMAGE_FILE_BYTES`] (a FIFO or device is refused before
/// it is opened).
pub fn check_image_file(path: &Path) -> Result<()> {
    tintlab_files::check_size(path, MAX_IMAGE_FILE_BYTES, "an image file")?;
    Ok(())
}

/// Read a text input of at most [`MAX_TEXT_FILE_BYTES`], naming the file in the error.
pub fn read_text(path: &Path) -> Result<String> {
    Ok(tintlab_files::read_text_limited(
        path,
        MAX_TEXT_FILE_BYTES,
        "a text input (JSON, TOML or CSV)",
    )?)
}

/// Refuse a profile of more than [`MAX_PROFILE_POINTS`] points.
pub fn check_profile_points(points: usize, what: &str) -> Result<()> {
    if points > MAX_PROFILE_POINTS {
        return Err(MeasureError::Invalid(format!(
            "{what} has {points} points, over tintlab's limit of {MAX_PROFILE_POINTS} points per profile; resample it more coarsely"
        )));
    }
    Ok(())
}
