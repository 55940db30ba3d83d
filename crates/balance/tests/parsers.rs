//! Fixture frames of each brand: stable, unstable, negative, overload, underload, errors,
//! blank units, 16- and 22-character SBI lines, and replayed sessions through `parse_stream`.
//! The frames here and in `tests/fixtures/*.txt` are written by hand from the protocol
//! descriptions; those in `tests/fixtures/manuals/` are printed in a vendor's manual (cited in
//! its README).

use tintlab_balance::line::parse_stream;
use tintlab_balance::protocol::{and, mt_sics, ohaus, sbi, Frame, IdentityField, WeightFrame};
use tintlab_balance::ProtocolKind;

fn weight(f: Frame) -> WeightFrame {
    match f {
        Frame::Weight { weight, .. } => weight,
        other => panic!("expected a weight, got {other:?}"),
    }
}

fn w(value: f64, unit: &str, stable: bool, decimals: u8) -> WeightFrame {
    WeightFrame {
        value,
        unit: unit.into(),
        stable,
        decimals,
    }
}

#[test]
fn mt_sics_weights() {
    assert_eq!(
        weight(mt_sics::parse_line(b"S S     100.00 g\r\n").unwrap()),
        w(100.0, "g", true, 2)
    );
    assert_eq!(
        weight(mt_sics::parse_line(b"S D     129.07 g\r\n").unwrap()),
        w(129.07, "g", false, 2)
    );
    assert_eq!(
        weight(mt_sics::parse_line(b"S S    -12.3456 g").unwrap()),
        w(-12.3456, "g", true, 4)
    );
    assert_eq!(
        weight(mt_sics::parse_line(b"S S      0.0000 ct\r\n").unwrap()),
        w(0.0, "ct", true, 4)
    );
    match mt_sics::parse_line(b"T S     100.00 g\r\n").unwrap() {
        Frame::Weight { echo, weight } => {
            assert_eq!(echo.as_deref(), Some("T"));
            assert_eq!(weight, w(100.0, "g", true, 2));
        }
        f => panic!("{f:?}"),
    }
}

#[test]
fn mt_sics_status_and_errors() {
    assert_eq!(
        mt_sics::parse_line(b"S +\r\n").unwrap(),
        Frame::Overload {
            echo: Some("S".into())
        }
    );
    assert_eq!(
        mt_sics::parse_line(b"S -\r\n").unwrap(),
        Frame::Underload {
            echo: Some("S".into())
        }
    );
    assert!(matches!(
        mt_sics::parse_line(b"S I\r\n").unwrap(),
        Frame::Refused { .. }
    ));
    assert!(
        matches!(mt_sics::parse_line(b"T I\r\n").unwrap(), Frame::Refused { echo: Some(e), .. } if e == "T")
    );
    assert_eq!(
        mt_sics::parse_line(b"Z A\r\n").unwrap(),
        Frame::Done {
            echo: Some("Z".into())
        }
    );
    for code in ["ES", "ET", "EL"] {
        match mt_sics::parse_line(format!("{code}\r\n").as_bytes()).unwrap() {
            Frame::ErrorReply { code: c, .. } => assert_eq!(c, code),
            f => panic!("{f:?}"),
        }
    }
    match mt_sics::parse_line(b"I4 A \"0123456789\"\r\n").unwrap() {
        Frame::Identity { field, text, .. } => {
            assert_eq!(field, IdentityField::Serial);
            assert_eq!(text, "0123456789");
        }
        f => panic!("{f:?}"),
    }
    match mt_sics::parse_line(b"I2 A \"XS204 Excellence 220.0090 g\"\r\n").unwrap() {
        Frame::Identity { field, text, .. } => {
            assert_eq!(field, IdentityField::Model);
            assert_eq!(text, "XS204 Excellence 220.0090 g");
        }
        f => panic!("{f:?}"),
    }
}

#[test]
fn mt_sics_rejects_malformed() {
    for bad in [
        &b"S S     100.00\r\n"[..], // no unit
        b"S S     1OO.00 g",        // letter O
        b"S X     100.00 g",        // unknown status
        b"Q S     100.00 g",        // unknown command
        b"S S     100.00 g extra",
        b"S S   1.0e3 g",
        b"S S     inf g",
        b"S S    --1.0 g",
        b"S S  .5 g",
        b"",
        b"S",
        b"I4 A 0123", // unquoted
        b"S S \xff100.00 g",
        b"S S     100.00 \x00",
    ] {
        assert!(
            mt_sics::parse_line(bad).is_err(),
            "{:?} parsed",
            String::from_utf8_lossy(bad)
        );
    }
}

#[test]
fn sbi_16_and_22_character_lines() {
    // 16 characters: sign, space, 8-character value, space, 3-character unit, CR LF.
    assert_eq!(
        weight(sbi::parse_line(b"+   123.56 g  \r\n").unwrap()),
        w(123.56, "g", true, 2)
    );
    assert_eq!(b"+   123.56 g  \r\n".len(), 16);
    assert_eq!(
        weight(sbi::parse_line(b"-    12.34 g  \r\n").unwrap()),
        w(-12.34, "g", true, 2)
    );
    // 22 characters: a 6-character identification first.
    let l22 = b"N     +    0.006 g  \r\n";
    assert_eq!(l22.len(), 22);
    assert_eq!(
        weight(sbi::parse_line(l22).unwrap()),
        w(0.006, "g", true, 3)
    );
    // Blank unit field: not stable.
    assert_eq!(
        weight(sbi::parse_line(b"N     +    0.031    \r\n").unwrap()),
        w(0.031, "", false, 3)
    );
    assert_eq!(
        weight(sbi::parse_line(b"+    0.031    \r\n").unwrap()),
        w(0.031, "", false, 3)
    );
    // Another unit is still a weight frame; the balance layer refuses it.
    assert_eq!(
        weight(sbi::parse_line(b"+   617.80 ct \r\n").unwrap()).unit,
        "ct"
    );
    // A tare line identified as such is not the reading.
    assert!(matches!(
        sbi::parse_line(b"T     +   50.000 g  \r\n").unwrap(),
        Frame::Status { .. }
    ));
}

#[test]
fn sbi_special_lines() {
    assert_eq!(
        sbi::parse_line(b"High          \r\n").unwrap(),
        Frame::Overload { echo: None }
    );
    assert_eq!(
        sbi::parse_line(b"Low\r\n").unwrap(),
        Frame::Underload { echo: None }
    );
    assert_eq!(
        sbi::parse_line(b"N     High          \r\n").unwrap(),
        Frame::Overload { echo: None }
    );
    assert!(
        matches!(sbi::parse_line(b"Err 320\r\n").unwrap(), Frame::ErrorReply { code, .. } if code == "Err 320")
    );
    assert!(matches!(
        sbi::parse_line(b"Stat          \r\n").unwrap(),
        Frame::Status { .. }
    ));
    assert!(matches!(
        sbi::parse_line(b"Cal. Ext.\r\n").unwrap(),
        Frame::Status { .. }
    ));
}

#[test]
fn sbi_rejects_malformed() {
    for bad in [
        &b"+    123.56 g  \r\n"[..], // 15 characters: value field misaligned
        b"+   12 .56 g  ",
        b"*   123.56 g  ",
        b"+  +123.56 g  ",
        b"+   123.56  g ",
        b"      +   0.006 g  ", // blank identification
        b"Err 32a",
        b"+   123.5\x016 g ",
        b"",
    ] {
        assert!(
            sbi::parse_line(bad).is_err(),
            "{:?} parsed",
            String::from_utf8_lossy(bad)
        );
    }
}

#[test]
fn ohaus_lines() {
    assert_eq!(
        weight(ohaus::parse_line(b"     12.73 g    ?\r\n").unwrap()),
        w(12.73, "g", false, 2)
    );
    assert_eq!(
        weight(ohaus::parse_line(b"      0.00 g     \r\n").unwrap()),
        w(0.0, "g", true, 2)
    );
    assert_eq!(
        weight(ohaus::parse_line(b"    -12.73 g     NET\r\n").unwrap()),
        w(-12.73, "g", true, 2)
    );
    assert_eq!(
        weight(ohaus::parse_line(b"     12.73 g    ? G\r\n").unwrap()),
        w(12.73, "g", false, 2)
    );
    assert_eq!(
        weight(ohaus::parse_line(b"     63.65 ct   \r\n").unwrap()).unit,
        "ct"
    );
    assert!(matches!(
        ohaus::parse_line(b"ES\r\n").unwrap(),
        Frame::ErrorReply { .. }
    ));
    assert_eq!(
        ohaus::parse_line(b"-OL-\r\n").unwrap(),
        Frame::Overload { echo: None }
    );
    assert!(matches!(
        ohaus::parse_line(b"     50.00 g     T\r\n").unwrap(),
        Frame::Status { .. }
    ));
    for bad in [
        &b"     12.73      ?"[..],
        b"12.73 g",
        b"     12.73 g    ? X",
        b"    1 2.73 g",
        b"    +12.73 g",
        b"",
        b"    12.756 SgWffffffffffffffffffffffffffffffff  ? N",
        b"    12.756 PCSgW?",
    ] {
        assert!(
            ohaus::parse_line(bad).is_err(),
            "{:?} parsed",
            String::from_utf8_lossy(bad)
        );
    }
}

#[test]
fn and_lines() {
    assert_eq!(
        weight(and::parse_line(b"ST,+00123.45  g\r\n").unwrap()),
        w(123.45, "g", true, 2)
    );
    assert_eq!(
        weight(and::parse_line(b"US,-00012.34  g\r\n").unwrap()),
        w(-12.34, "g", false, 2)
    );
    assert_eq!(
        weight(and::parse_line(b"ST,+0012.345 ct\r\n").unwrap()),
        w(12.345, "ct", true, 3)
    );
    assert_eq!(
        weight(and::parse_line(b"QT,+00000012 PC\r\n").unwrap()).unit,
        "PC"
    );
    assert_eq!(
        and::parse_line(b"OL,+9999999E+19\r\n").unwrap(),
        Frame::Overload { echo: None }
    );
    assert_eq!(
        and::parse_line(b"OL,+99999.99  g\r\n").unwrap(),
        Frame::Overload { echo: None }
    );
    assert_eq!(
        and::parse_line(b"OL,-9999999E+19\r\n").unwrap(),
        Frame::Underload { echo: None }
    );
    assert!(
        matches!(and::parse_line(b"EC,E01\r\n").unwrap(), Frame::ErrorReply { code, .. } if code == "EC,E01")
    );
    assert_eq!(
        and::parse_line(b"\x06\r\n").unwrap(),
        Frame::Done { echo: None }
    );
    assert!(matches!(
        and::parse_line(b"TN,   GX-224A\r\n").unwrap(),
        Frame::Identity {
            field: IdentityField::Model,
            ..
        }
    ));
    for bad in [
        &b"ST,+00123.45   g"[..],
        b"ST,+00 23.45  g",
        b"XX,+00123.45  g",
        b"ST,00123.45   g",
        b"ST,+00123.45   ",
        b"ST;+00123.45  g",
        b"",
    ] {
        assert!(
            and::parse_line(bad).is_err(),
            "{:?} parsed",
            String::from_utf8_lossy(bad)
        );
    }
}

#[test]
fn formatters_match_the_fixture_layouts() {
    assert_eq!(
        mt_sics::format_weight("S", 100.0, 2, "g", true),
        "S S     100.00 g\r\n"
    );
    assert_eq!(
        sbi::format_weight(0.006, 3, "g", Some("N")),
        "N     +    0.006 g  \r\n"
    );
    assert_eq!(sbi::format_weight(0.031, 3, "", None), "+    0.031    \r\n");
    assert_eq!(
        ohaus::format_weight(12.73, 2, "g", false, None),
        "     12.73 g    ?\r\n"
    );
    assert_eq!(
        ohaus::format_weight(0.0, 2, "g", true, None),
        "      0.00 g     \r\n"
    );
    assert_eq!(
        and::format_weight(123.45, 2, "g", true),
        "ST,+00123.45  g\r\n"
    );
    assert_eq!(
        and::format_weight(-12.34, 2, "g", false),
        "US,-00012.34  g\r\n"
    );
}

fn replay(protocol: ProtocolKind, name: &str, drop_first: bool) -> Vec<Result<Frame, String>> {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(&path).unwrap();
    parse_stream(protocol, &bytes[..], drop_first)
        .unwrap()
        .into_iter()
        .map(|(_, r)| r.map_err(|e| e.reason))
        .collect()
}

#[test]
fn replayed_mt_sics_session_drops_the_partial_first_line() {
    // The capture starts in the middle of a line ("07 g"), then a power-up line, readings, an
    // overload and an error reply.
    let frames = replay(ProtocolKind::MtSics, "mt-sics-session.txt", true);
    assert!(
        matches!(
            &frames[0],
            Ok(Frame::Identity {
                field: IdentityField::Serial,
                ..
            })
        ),
        "{frames:?}"
    );
    assert_eq!(weight(frames[1].clone().unwrap()), w(129.07, "g", false, 2));
    assert_eq!(weight(frames[2].clone().unwrap()), w(130.01, "g", true, 2));
    assert!(matches!(frames[3], Ok(Frame::Overload { .. })));
    assert!(matches!(frames[4], Ok(Frame::ErrorReply { .. })));
    assert!(frames[5].is_err(), "the garbage line must not parse");
    assert_eq!(frames.len(), 6);
    // Without dropping, the partial first line is an error, never a weight.
    let all = replay(ProtocolKind::MtSics, "mt-sics-session.txt", false);
    assert!(all[0].is_err());
}

/// The `S` command's replies as Mettler Toledo's operating instructions print them
/// (`tests/fixtures/manuals/README.md` cites the manual and section).
#[test]
fn mt_sics_replies_printed_in_the_vendors_manual() {
    let frames = replay(ProtocolKind::MtSics, "manuals/mt-sics-s-command.txt", false);
    assert_eq!(frames.len(), 4, "{frames:?}");
    assert_eq!(weight(frames[0].clone().unwrap()), w(100.0, "g", true, 2));
    assert!(
        matches!(&frames[1], Ok(Frame::Refused { echo: Some(e), .. }) if e == "S"),
        "{frames:?}"
    );
    assert!(
        matches!(&frames[2], Ok(Frame::Overload { .. })),
        "{frames:?}"
    );
    assert!(
        matches!(&frames[3], Ok(Frame::Underload { .. })),
        "{frames:?}"
    );
}

#[test]
fn replayed_sessions_of_the_other_brands() {
    let sbi = replay(ProtocolKind::Sbi, "sbi-session.txt", true);
    let kinds: Vec<_> = sbi
        .iter()
        .map(|f| f.as_ref().map(std::mem::discriminant).ok())
        .collect();
    assert_eq!(sbi.len(), 5, "{sbi:?}");
    assert_eq!(weight(sbi[0].clone().unwrap()), w(0.031, "", false, 3));
    assert_eq!(weight(sbi[1].clone().unwrap()), w(12.345, "g", true, 3));
    assert!(matches!(sbi[2], Ok(Frame::Overload { .. })));
    assert!(matches!(sbi[3], Ok(Frame::ErrorReply { .. })));
    assert!(kinds[4].is_none());

    let oh = replay(ProtocolKind::Ohaus, "ohaus-session.txt", true);
    assert_eq!(oh.len(), 3, "{oh:?}");
    assert!(!weight(oh[0].clone().unwrap()).stable);
    assert!(weight(oh[1].clone().unwrap()).stable);
    assert!(matches!(oh[2], Ok(Frame::ErrorReply { .. })));

    let ad = replay(ProtocolKind::And, "and-session.txt", true);
    assert_eq!(ad.len(), 4, "{ad:?}");
    assert_eq!(weight(ad[0].clone().unwrap()), w(-0.02, "g", false, 2));
    assert_eq!(weight(ad[1].clone().unwrap()), w(45.67, "g", true, 2));
    assert!(matches!(ad[2], Ok(Frame::Overload { .. })));
    assert!(ad[3].is_err());
}
