//! Property tests: a weight comes only from a line that matches the protocol's grammar (written
//! here independently as regular expressions plus the fixed field widths), formatting then
//! parsing round-trips, line splitting does not depend on how bytes are chunked, and the
//! stability window agrees with a brute-force check.

use std::time::{Duration, Instant};

use proptest::prelude::*;
use regex::Regex;
use tintlab_balance::line::{Line, LineReader};
use tintlab_balance::protocol::{and, mt_sics, ohaus, sbi, Frame, WeightFrame};
use tintlab_balance::{ProtocolKind, StabilityConfig, StabilityJudge};

fn strip(line: &[u8]) -> &[u8] {
    let l = line.strip_suffix(b"\n").unwrap_or(line);
    l.strip_suffix(b"\r").unwrap_or(l)
}

/// The reference grammar of a weight line, per protocol.
fn well_formed(p: ProtocolKind, line: &[u8]) -> bool {
    let Ok(t) = std::str::from_utf8(strip(line)) else {
        return false;
    };
    let num = r"[0-9]+(\.[0-9]*)?";
    match p {
        ProtocolKind::MtSics => Regex::new(&format!(
            // The sign sits inside the value field; the parser accepts an explicit '+' (it is
            // unambiguous), so the grammar does too.
            r"^(S|SI|SIR|T|TI) [SD] +[+\-]?{num} +[A-Za-z/%]{{1,5}} *$"
        ))
        .unwrap()
        .is_match(t),
        ProtocolKind::Sbi => {
            let data = match t.len() {
                14 => t,
                20 if Regex::new(r"^(N|NET|Net|G|G#) *$")
                    .unwrap()
                    .is_match(&t[..6]) =>
                {
                    &t[6..]
                }
                _ => return false,
            };
            data.len() == 14
                && Regex::new(&format!(r"^[+\- ] +{num} [A-Za-z/%]{{0,3}} *$"))
                    .unwrap()
                    .is_match(data)
                && data.as_bytes()[10] == b' '
                && data.as_bytes()[1] == b' '
        }
        ProtocolKind::Ohaus => {
            t.len() >= 12
                && Regex::new(&format!(r"^ *-?{num}$"))
                    .unwrap()
                    .is_match(&t[..10])
                && Regex::new(r"^ [A-Za-z/%]{1,4}( +\?)?( +(NET|N|G|GROSS))? *$")
                    .unwrap()
                    .is_match(&t[10..])
        }
        ProtocolKind::And => {
            t.len() == 15
                && Regex::new(&format!(r"^(ST|US|QT),[+\-]{num} *[A-Za-z/%]{{1,3}}$"))
                    .unwrap()
                    .is_match(t)
                && !t[4..12].contains(' ')
        }
    }
}

fn is_weight(f: &Result<Frame, tintlab_balance::FrameError>) -> bool {
    matches!(f, Ok(Frame::Weight { .. }))
}

/// Lines close to real frames, with one byte changed, inserted or removed.
fn near_miss(p: ProtocolKind) -> impl Strategy<Value = Vec<u8>> {
    let base = (
        -9999.0f64..9999.0,
        0u8..4,
        prop::sample::select(vec!["g", "ct", "mg", "oz", ""]),
        any::<bool>(),
    )
        .prop_map(move |(v, d, u, s)| {
            let u = if u.is_empty() && p != ProtocolKind::Sbi {
                "g"
            } else {
                u
            };
            match p {
                ProtocolKind::MtSics => mt_sics::format_weight("S", v, d, u, s),
                ProtocolKind::Sbi => sbi::format_weight(v / 10.0, d, u, s.then_some("N")),
                ProtocolKind::Ohaus => ohaus::format_weight(v, d, u, s, None),
                ProtocolKind::And => and::format_weight(v / 10.0, d, u, s),
            }
            .into_bytes()
        });
    (base, any::<prop::sample::Index>(), any::<u8>(), 0u8..3).prop_map(|(mut l, i, b, op)| {
        let i = i.index(l.len());
        match op {
            0 => l[i] = b,
            1 => l.insert(i, b),
            _ => {
                l.remove(i);
            }
        }
        l
    })
}

fn protocols() -> impl Strategy<Value = ProtocolKind> {
    prop::sample::select(ProtocolKind::ALL.to_vec())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_give_a_weight_only_when_well_formed(p in protocols(), bytes in prop::collection::vec(any::<u8>(), 0..40)) {
        let f = p.parse_line(&bytes);
        prop_assert!(!is_weight(&f) || well_formed(p, &bytes), "{:?} gave {f:?}", String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn near_misses_give_a_weight_only_when_well_formed(p in protocols(), line in protocols().prop_flat_map(near_miss)) {
        let f = p.parse_line(&line);
        prop_assert!(!is_weight(&f) || well_formed(p, &line), "{:?} gave {f:?}", String::from_utf8_lossy(&line));
    }

    #[test]
    fn formatted_frames_parse_back(v in -9999.0f64..9999.0, d in 0u8..5, u in prop::sample::select(vec!["g", "ct", "mg", "oz", "dwt"]), stable in any::<bool>()) {
        let round = |x: f64, d: u8| { let s = 10f64.powi(d as i32); let r = (x * s).round() / s; if r == 0.0 { 0.0 } else { r } };
        let check = |line: String, p: ProtocolKind, want: WeightFrame| -> Result<(), TestCaseError> {
            prop_assert!(well_formed(p, line.as_bytes()), "{line:?}");
            match p.parse_line(line.as_bytes()) {
                Ok(Frame::Weight { weight, .. }) => {
                    prop_assert_eq!(weight.unit, want.unit);
                    prop_assert_eq!(weight.stable, want.stable);
                    prop_assert_eq!(weight.decimals, want.decimals);
                    prop_assert!((weight.value - want.value).abs() < 1e-9, "{line:?}: {} vs {}", weight.value, want.value);
                }
                other => prop_assert!(false, "{line:?} gave {other:?}"),
            }
            Ok(())
        };
        let w = |value: f64, unit: &str, stable: bool| WeightFrame { value, unit: unit.into(), stable, decimals: d };
        check(mt_sics::format_weight("S", v, d, u, stable), ProtocolKind::MtSics, w(round(v, d), u, stable))?;
        check(ohaus::format_weight(v, d, u, stable, None), ProtocolKind::Ohaus, w(round(v, d), u, stable))?;
        let small = v / 100.0; // fits the 8-character SBI and A&D value fields at any d < 5
        check(and::format_weight(small, d, u, stable), ProtocolKind::And, w(round(small, d), u, stable))?;
        let sbi_unit = if stable { u } else { "" };
        check(sbi::format_weight(small, d, sbi_unit, None), ProtocolKind::Sbi, w(round(small, d), sbi_unit, stable))?;
        check(sbi::format_weight(small, d, sbi_unit, Some("N")), ProtocolKind::Sbi, w(round(small, d), sbi_unit, stable))?;
    }

    #[test]
    fn line_splitting_does_not_depend_on_chunking(bytes in prop::collection::vec(prop::sample::select(vec![b'a', b'\r', b'\n', b' ', b'7']), 0..300), cuts in prop::collection::vec(any::<prop::sample::Index>(), 0..8)) {
        let mut whole = Vec::new();
        LineReader::new(false).push(&bytes, &mut whole);
        let mut at: Vec<usize> = cuts.iter().map(|c| c.index(bytes.len() + 1)).collect();
        at.sort();
        let mut r = LineReader::new(false);
        let mut pieces = Vec::new();
        let mut prev = 0;
        for c in at.into_iter().chain([bytes.len()]) {
            r.push(&bytes[prev..c], &mut pieces);
            prev = c;
        }
        prop_assert_eq!(&whole, &pieces);
        // The first line (partial) is dropped: one fewer line than line ends.
        let ends = bytes.iter().filter(|b| **b == b'\n').count();
        prop_assert_eq!(whole.len(), ends.saturating_sub(1));
        prop_assert!(whole.iter().all(|l| matches!(l, Line::Complete(l) if !l.contains(&b'\n'))));
    }

    #[test]
    fn stability_window_matches_brute_force(steps in prop::collection::vec((1u64..200, -0.05f64..0.05), 1..60), spread in 0.0f64..0.06, window_ms in 50u64..800) {
        let config = StabilityConfig { spread_g: spread, window: Duration::from_millis(window_ms) };
        let mut j = StabilityJudge::new(config);
        let t0 = Instant::now();
        let mut t = 0u64;
        let mut seen: Vec<(u64, f64)> = Vec::new();
        for (dt, g) in steps {
            t += dt;
            seen.push((t, g));
            let got = j.push(t0 + Duration::from_millis(t), g);
            // Reference: the readings from the last one at or before t - window onwards.
            let want = if t < window_ms { false } else {
                let start = t - window_ms;
                match seen.iter().rposition(|(ts, _)| *ts <= start) {
                    None => false,
                    Some(k) => {
                        let w = &seen[k..];
                        let lo = w.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
                        let hi = w.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
                        hi - lo <= spread + 1e-9
                    }
                }
            };
            prop_assert_eq!(got, want, "at t={} ms", t);
        }
    }
}

#[test]
fn the_grammar_accepts_the_fixture_frames() {
    // The reference grammar itself must not be vacuous.
    assert!(well_formed(ProtocolKind::MtSics, b"S S     100.00 g\r\n"));
    assert!(well_formed(ProtocolKind::Sbi, b"N     +    0.031    \r\n"));
    assert!(well_formed(ProtocolKind::Ohaus, b"     12.73 g    ?\r\n"));
    assert!(well_formed(ProtocolKind::And, b"ST,+00123.45  g\r\n"));
    assert!(!well_formed(ProtocolKind::And, b"ST,+00123.45   "));
}
