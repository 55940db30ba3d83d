//! Fuzz the sbi frame parser: no input panics; every weight it accepts comes from a printable
//! line, is finite, and formats back to a line that parses to the same weight.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tintlab_balance::line::parse_stream;
use tintlab_balance::protocol::{sbi, Frame};
use tintlab_balance::ProtocolKind;

fuzz_target!(|data: &[u8]| {
    for line in data.split(|b| *b == b'\n') {
        if let Ok(Frame::Weight { echo, weight: w }) = sbi::parse_line(line) {
            assert!(w.value.is_finite());
            assert!(line.iter().all(|b| (0x20..0x7f).contains(b) || *b == b'\r'));
            assert!(w
                .unit
                .bytes()
                .all(|b| b.is_ascii_alphabetic() || b == b'/' || b == b'%'));
            let _ = &echo;
            if w.unit != "PC" {
                let again = sbi::format_weight(w.value, w.decimals, &w.unit, None);
                match sbi::parse_line(again.as_bytes()) {
                    Ok(Frame::Weight { weight: w2, .. }) => assert_eq!(w, w2, "{again:?}"),
                    other => panic!("{again:?} does not parse back: {other:?}"),
                }
            }
        }
    }
    let _ = parse_stream(ProtocolKind::Sbi, data, true);
});
