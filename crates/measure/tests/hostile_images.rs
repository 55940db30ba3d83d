//! The capture path's image readers (OpenEXR, 16-bit PNG and TIFF frames) against hostile files:
//! headers claiming sizes far over the stated limits are refused from the header, before any
//! pixel memory is allocated, with an error naming the limit; and randomly damaged files (byte
//! edits, truncation, huge numbers written anywhere) give an error or a correct image, never a
//! panic or an abort. The Measurement JSON reader gets the same treatment with numbers replaced
//! by extreme values. Case counts follow proptest's PROPTEST_CASES (default 256 per property),
//! so a long run is `PROPTEST_CASES=100000 cargo test -p tintlab-measure --test hostile_images`.

use std::path::Path;

use proptest::prelude::*;
use tintlab_measure::image::{read_exr, read_frame, write_exr, write_frame, Frame, Image};
use tintlab_measure::limits::{MAX_IMAGES_PER_CAPTURE, MAX_IMAGE_PIXELS, MAX_PROFILE_POINTS};
use tintlab_measure::Measurement;

fn small_image() -> Image {
    Image::new(6, 4, (0..24).map(|i| 0.5 + i as f32 * 0.01).collect())
}

fn small_frame() -> Frame {
    Frame {
        width: 6,
        height: 4,
        data: (0..24).map(|i| 1000 + i * 37).collect(),
    }
}

fn bytes_of(write: impl Fn(&Path), name: &str) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(name);
    write(&p);
    std::fs::read(p).unwrap()
}

fn exr_bytes() -> Vec<u8> {
    bytes_of(|p| write_exr(p, &small_image()).unwrap(), "a.exr")
}

fn frame_bytes(ext: &str) -> Vec<u8> {
    bytes_of(
        |p| write_frame(p, &small_frame()).unwrap(),
        &format!("f.{ext}"),
    )
}

/// Claim `w` x `h` in an OpenEXR header (data and display windows).
fn exr_claiming(w: i32, h: i32) -> Vec<u8> {
    let mut b = exr_bytes();
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = b.windows(name.len()).position(|x| x == name).unwrap() + name.len() + 4;
        for (i, v) in [0i32, 0, w - 1, h - 1].iter().enumerate() {
            b[at + 4 * i..at + 4 * i + 4].copy_from_slice(&v.to_le_bytes());
        }
    }
    b
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Claim `w` x `h` in a PNG's IHDR, with its CRC fixed so the decoder believes it.
fn png_claiming(w: u32, h: u32) -> Vec<u8> {
    let mut b = frame_bytes("png");
    b[16..20].copy_from_slice(&w.to_be_bytes());
    b[20..24].copy_from_slice(&h.to_be_bytes());
    let crc = crc32(&b[12..29]);
    b[29..33].copy_from_slice(&crc.to_be_bytes());
    b
}

/// Claim `w` x `h` in a little-endian TIFF's first IFD (ImageWidth 256, ImageLength 257).
fn tiff_claiming(w: u32, h: u32) -> Vec<u8> {
    let mut b = frame_bytes("tif");
    assert_eq!(&b[0..2], b"II", "the encoder writes little-endian TIFF");
    let ifd = u32::from_le_bytes(b[4..8].try_into().unwrap()) as usize;
    let n = u16::from_le_bytes(b[ifd..ifd + 2].try_into().unwrap()) as usize;
    for k in 0..n {
        let e = ifd + 2 + 12 * k;
        let tag = u16::from_le_bytes(b[e..e + 2].try_into().unwrap());
        let value = match tag {
            256 => w,
            257 => h,
            _ => continue,
        };
        // Write the value as a LONG (type 4), count 1.
        b[e + 2..e + 4].copy_from_slice(&4u16.to_le_bytes());
        b[e + 4..e + 8].copy_from_slice(&1u32.to_le_bytes());
        b[e + 8..e + 12].copy_from_slice(&value.to_le_bytes());
    }
    b
}

fn read_bytes<T>(
    bytes: &[u8],
    name: &str,
    read: fn(&Path) -> tintlab_measure::Result<T>,
) -> tintlab_measure::Result<T> {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(name);
    std::fs::write(&p, bytes).unwrap();
    read(&p)
}

#[test]
fn the_crafted_files_are_valid_before_they_are_edited() {
    assert_eq!(
        read_bytes(&exr_bytes(), "a.exr", read_exr).unwrap(),
        small_image()
    );
    for ext in ["png", "tif"] {
        let f = read_bytes(&frame_bytes(ext), &format!("f.{ext}"), read_frame).unwrap();
        assert_eq!(f, small_frame(), "{ext}");
    }
}

#[test]
fn an_exr_claiming_100000_squared_is_refused_from_its_header() {
    let e = read_bytes(&exr_claiming(100_000, 100_000), "big.exr", read_exr).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("claims 100000 x 100000 pixels")
            && msg.contains(&format!("limit of {MAX_IMAGE_PIXELS} pixels per image")),
        "{msg}"
    );
}

#[test]
fn png_and_tiff_frames_claiming_30000_squared_are_refused_from_their_headers() {
    let e = read_bytes(&png_claiming(30_000, 30_000), "big.png", read_frame).unwrap_err();
    assert!(e.to_string().contains("claims 30000 x 30000 pixels"), "{e}");
    let e = read_bytes(&tiff_claiming(30_000, 30_000), "big.tif", read_frame).unwrap_err();
    assert!(e.to_string().contains("claims 30000 x 30000 pixels"), "{e}");
    // One side alone over the limit is refused too (a 1-pixel-high, 40000-wide strip).
    let e = read_bytes(&png_claiming(40_000, 1), "strip.png", read_frame).unwrap_err();
    assert!(e.to_string().contains("32768 per side"), "{e}");
}

#[cfg(unix)]
#[test]
fn a_fifo_frame_is_refused_before_it_is_opened() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("frame.png");
    assert!(std::process::Command::new("mkfifo")
        .arg(&p)
        .status()
        .unwrap()
        .success());
    let e = read_frame(&p).unwrap_err();
    assert!(e.to_string().contains("FIFO"), "{e}");
    let e = read_exr(&p.with_extension("exr")).unwrap_err();
    assert!(e.to_string().contains("cannot read"), "{e}");
}

#[test]
fn a_profile_over_the_point_limit_is_refused() {
    let n = MAX_PROFILE_POINTS + 1;
    let r: Vec<f64> = (0..n).map(|i| 0.9 + i as f64 * 1e-3).collect();
    let p = tintlab_measure::Profile {
        value: r.iter().map(|r| (-r).exp()).collect(),
        r_mm: r,
        std_error: None,
    };
    let e = p.validate().unwrap_err();
    assert!(
        e.to_string()
            .contains(&format!("limit of {MAX_PROFILE_POINTS} points per profile")),
        "{e}"
    );
}

#[test]
fn a_manifest_naming_too_many_images_is_refused() {
    let ex = tintlab_measure::manifest::CaptureManifest::example_toml();
    // Grow one stack far past the limit.
    let frames: String = (0..=MAX_IMAGES_PER_CAPTURE)
        .map(|i| format!("{{ file = \"f{i}.png\", exposure_s = 0.01 }},"))
        .collect();
    let at = ex.find("frames = [").expect("the example has a stack");
    let text = format!(
        "{}frames = [{frames}{}",
        &ex[..at],
        &ex[at + "frames = [".len()..]
    );
    let m = tintlab_measure::manifest::CaptureManifest::parse(&text, false).unwrap();
    let e = m.validate(Path::new("capture.toml")).unwrap_err();
    assert!(
        e.to_string().contains(&format!(
            "limit of {MAX_IMAGES_PER_CAPTURE} images per capture"
        )),
        "{e}"
    );
}

/// A damaged copy of `base`: bytes overwritten, a 32-bit value written somewhere (sizes,
/// offsets, counts), and maybe truncated.
fn damage(
    base: &[u8],
    edits: &[(usize, u8)],
    word_at: usize,
    word: u32,
    cut: Option<usize>,
) -> Vec<u8> {
    let mut b = base.to_vec();
    for &(i, v) in edits {
        let i = i % b.len();
        b[i] = v;
    }
    let i = word_at % b.len().saturating_sub(4).max(1);
    b[i..i + 4].copy_from_slice(&word.to_le_bytes());
    if let Some(c) = cut {
        b.truncate(c % (b.len() + 1));
    }
    b
}

fn words() -> impl Strategy<Value = u32> {
    prop_oneof![
        any::<u32>(),
        Just(u32::MAX),
        Just(0x7FFF_FFFF),
        Just(100_000),
        Just(0)
    ]
}

proptest! {
    #[test]
    fn damaged_exr_files_never_crash(
        edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6),
        word_at in any::<usize>(), word in words(), cut in proptest::option::of(any::<usize>()),
    ) {
        let b = damage(&exr_bytes(), &edits, word_at, word, cut);
        if let Ok(img) = read_bytes(&b, "d.exr", read_exr) {
            prop_assert!((img.width * img.height) as u64 <= MAX_IMAGE_PIXELS);
            prop_assert_eq!(img.data.len(), img.width * img.height);
        }
    }

    #[test]
    fn damaged_png_and_tiff_frames_never_crash(
        tiff in any::<bool>(),
        edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6),
        word_at in any::<usize>(), word in words(), cut in proptest::option::of(any::<usize>()),
    ) {
        let ext = if tiff { "tif" } else { "png" };
        let b = damage(&frame_bytes(ext), &edits, word_at, word, cut);
        if let Ok(f) = read_bytes(&b, &format!("d.{ext}"), read_frame) {
            prop_assert!((f.width * f.height) as u64 <= MAX_IMAGE_PIXELS);
            prop_assert_eq!(f.data.len(), f.width * f.height);
        }
    }

    #[test]
    fn measurement_json_with_extreme_numbers_never_crashes_and_what_reads_is_valid(
        picks in proptest::collection::vec((any::<usize>(), prop_oneof![
            Just("1e308".to_string()), Just("-1e308".to_string()), Just("0".to_string()),
            Just("-0.001".to_string()), Just("1e-320".to_string()), Just("0.001".to_string()),
            Just("null".to_string()), Just("\"x\"".to_string()), Just("[]".to_string()),
            Just("99999999999999999999".to_string()), (-1e6f64..1e6).prop_map(|v| v.to_string()),
        ]), 1..8),
    ) {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/examples/measurement.json"),
        ).unwrap();
        // Replace whole numbers of the document, chosen by index.
        let re = regex_lite_numbers(&text);
        let mut out = text.clone();
        let mut chosen: Vec<(std::ops::Range<usize>, String)> = picks
            .iter()
            .map(|(i, v)| (re[i % re.len()].clone(), v.clone()))
            .collect();
        chosen.sort_by_key(|(r, _)| std::cmp::Reverse(r.start));
        chosen.dedup_by_key(|(r, _)| r.start);
        for (r, v) in chosen {
            out.replace_range(r, &v);
        }
        if let Ok(m) = Measurement::from_json_str(&out) {
            prop_assert!(m.validate().is_ok());
        }
    }
}

/// The byte ranges of the JSON numbers in `text` (digits, sign, point, exponent).
fn regex_lite_numbers(text: &str) -> Vec<std::ops::Range<usize>> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let in_number = |c: u8| c.is_ascii_digit() || matches!(c, b'-' | b'+' | b'.' | b'e' | b'E');
    let mut in_string = false;
    while i < b.len() {
        let c = b[i];
        if c == b'"' {
            in_string = !in_string;
            i += 1;
            continue;
        }
        if !in_string && (c.is_ascii_digit() || c == b'-') {
            let s = i;
            while i < b.len() && in_number(b[i]) {
                i += 1;
            }
            out.push(s..i);
            continue;
        }
        i += 1;
    }
    out
}
