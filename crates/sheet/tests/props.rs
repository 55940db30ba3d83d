//! Property tests of the sheet crate's file readers: the logo decoder (any bytes: an image or a
//! clear error, never a panic; PNGs of every colour type decode to the pixels that were
//! encoded) and the template parser (a damaged template gives an error naming its file and a
//! line inside it, never a panic).

use proptest::prelude::*;
use tintlab_sheet::{LogoImage, ProtocolTemplate, DEFAULT_PROTOCOL};

fn encode_png(w: u32, h: u32, ct: png::ColorType, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(ct);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header().unwrap().write_image_data(data).unwrap();
    }
    out
}

proptest! {
    #[test]
    fn any_bytes_decode_or_fail_cleanly(bytes in proptest::collection::vec(any::<u8>(), 0..400), png_head in any::<bool>()) {
        let mut b = if png_head { b"\x89PNG\r\n\x1a\n".to_vec() } else { Vec::new() };
        b.extend_from_slice(&bytes);
        match LogoImage::decode(&b) {
            Ok(img) => prop_assert_eq!(img.pixels.len(), img.width_px * img.height_px * img.channels),
            Err(e) => prop_assert!(!e.is_empty()),
        }
    }

    #[test]
    fn png_pixels_round_trip(w in 1u32..24, h in 1u32..24, kind in 0usize..4, seed in any::<u64>()) {
        let (ct, n) = [
            (png::ColorType::Rgb, 3),
            (png::ColorType::Rgba, 4),
            (png::ColorType::Grayscale, 1),
            (png::ColorType::GrayscaleAlpha, 2),
        ][kind];
        let mut x = seed | 1;
        let data: Vec<u8> = (0..(w * h) as usize * n)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 24) as u8
            })
            .collect();
        let img = LogoImage::decode(&encode_png(w, h, ct, &data)).unwrap();
        prop_assert_eq!((img.width_px, img.height_px), (w as usize, h as usize));
        // The reference: grey expands to equal R, G, B; alpha is kept.
        let want: Vec<u8> = match n {
            3 | 4 => data.clone(),
            1 => data.iter().flat_map(|&v| [v, v, v]).collect(),
            _ => data.chunks(2).flat_map(|p| [p[0], p[0], p[0], p[1]]).collect(),
        };
        prop_assert_eq!(img.channels, if n == 2 || n == 4 { 4 } else { 3 });
        prop_assert_eq!(img.pixels, want);
    }

    #[test]
    fn damaged_templates_name_a_line(pos in 0usize..2000, cut in 0usize..40, insert in "[ -~]{0,12}") {
        let src = DEFAULT_PROTOCOL;
        let at = pos.min(src.len());
        let at = (0..=at).rev().find(|&i| src.is_char_boundary(i)).unwrap();
        let end = (at + cut).min(src.len());
        let end = (end..=src.len()).find(|&i| src.is_char_boundary(i)).unwrap();
        let damaged = format!("{}{insert}{}", &src[..at], &src[end..]);
        if let Err(e) = ProtocolTemplate::parse(&damaged, "lab.toml") {
            let msg = e.to_string();
            prop_assert!(msg.starts_with("lab.toml:"), "{}", msg);
            let line: usize = msg["lab.toml:".len()..].split(':').next().unwrap().parse().unwrap();
            prop_assert!(line >= 1 && line <= damaged.lines().count() + 1, "line {} of {}: {}", line, damaged.lines().count(), msg);
        }
    }
}
