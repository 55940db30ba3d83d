//! The simulator's script format, serial settings text, and the auto-detection plan.

use std::time::Duration;

use tintlab_balance::detect::plan;
use tintlab_balance::settings::{DataBits, FlowControl, Parity, StopBits};
use tintlab_balance::sim::ScriptError;
use tintlab_balance::{
    parse_script, Fault, ProtocolKind, ScriptStep, SerialSettings, SettingsOverride,
};

#[test]
fn scripts_parse_every_step() {
    let s = parse_script(
        "# a bench\nwait 500ms\nadd 50g\nremove 10\nset 100g\npour 12.5g 3s  # slowly\ntare\nzero\ndrift 0.002\nnoise 1\n\
         unstable 10s\noverload 3s\nunderload 1.5s\nunit ct\ngarbage ~#S S 1x g\nline I4 A \"123\"\nerror\nsilent 2s\n\
         disconnect 2s\npowerup\nstream on\nstream off\n",
    )
    .unwrap();
    assert_eq!(s.len(), 21);
    assert_eq!(s[0], ScriptStep::Wait(Duration::from_millis(500)));
    assert_eq!(s[2], ScriptStep::Add(-10.0));
    assert_eq!(s[4], ScriptStep::Pour(12.5, Duration::from_secs(3)));
    assert_eq!(
        s[11],
        ScriptStep::Fault(Fault::Underload(Duration::from_millis(1500)))
    );
    assert_eq!(
        s[13],
        ScriptStep::Fault(Fault::Garbage(b"~#S S 1x g".to_vec()))
    );
    assert_eq!(
        s[14],
        ScriptStep::Fault(Fault::Unsolicited("I4 A \"123\"".into()))
    );
    assert_eq!(s[20], ScriptStep::Fault(Fault::Stream(false)));
}

#[test]
fn bad_scripts_name_the_line() {
    for (text, line, word) in [
        ("wait 2\n", 1, "duration"),
        ("add 1g\npour 3g\n", 2, "pour"),
        ("add lots\n", 1, "mass"),
        ("jump 3\n", 1, "unknown step"),
        ("wait -1s\n", 1, "0 to one day"),
        ("stream maybe\n", 1, "on or off"),
        ("unit g5\n", 1, "unit symbol"),
    ] {
        let e: ScriptError = parse_script(text).unwrap_err();
        assert_eq!(e.line, line, "{text:?}: {e}");
        assert!(e.to_string().contains(word), "{text:?}: {e}");
    }
}

#[test]
fn settings_text_round_trips() {
    let s = SerialSettings::parse("1200 7O1 rts").unwrap();
    assert_eq!(s.baud, 1200);
    assert_eq!(s.data_bits, DataBits::Seven);
    assert_eq!(s.parity, Parity::Odd);
    assert_eq!(s.stop_bits, StopBits::One);
    assert_eq!(s.flow_control, FlowControl::Hardware);
    assert_eq!(s.to_string(), "1200 7O1 rts/cts");
    assert_eq!(
        SerialSettings::parse(&s.to_string().replace("rts/cts", "rts")).unwrap(),
        s
    );
    for bad in [
        "",
        "fast 8N1",
        "9600",
        "9600 8X1",
        "9600 9N1",
        "9600 8N3",
        "9600 8N1 maybe",
        "0 8N1",
    ] {
        assert!(SerialSettings::parse(bad).is_err(), "{bad:?}");
    }
}

#[test]
fn detection_tries_every_default_first_and_applies_overrides() {
    let p = plan(&ProtocolKind::ALL, &SettingsOverride::default());
    let first: Vec<_> = p.iter().take(4).map(|(k, s)| (*k, *s)).collect();
    assert_eq!(
        first,
        ProtocolKind::ALL
            .iter()
            .map(|k| (*k, k.default_settings()))
            .collect::<Vec<_>>()
    );
    assert_eq!(p.len(), 3 + 3 + 2 + 3);
    let o = SettingsOverride {
        baud: Some(4800),
        ..Default::default()
    };
    let p = plan(&[ProtocolKind::Ohaus], &o);
    assert!(p.iter().all(|(_, s)| s.baud == 4800));
    assert_eq!(p.len(), 2);
}

#[test]
fn protocol_names_parse() {
    for p in ProtocolKind::ALL {
        assert_eq!(p.name().parse::<ProtocolKind>().unwrap(), p);
    }
    assert_eq!(
        "kern".parse::<ProtocolKind>().unwrap(),
        ProtocolKind::MtSics
    );
    assert!("auto".parse::<ProtocolKind>().is_err());
}

#[test]
fn by_id_alias_points_at_the_same_device() {
    let dir = tempfile::tempdir().unwrap();
    let dev = dir.path().join("ttyUSB0");
    std::fs::write(&dev, b"").unwrap();
    let by_id = dir.path().join("by-id");
    std::fs::create_dir(&by_id).unwrap();
    let alias = by_id.join("usb-Mettler_Toledo_XS204-if00-port0");
    std::os::unix::fs::symlink(&dev, &alias).unwrap();
    std::os::unix::fs::symlink(dir.path().join("elsewhere"), by_id.join("usb-other")).unwrap();
    let found = tintlab_balance::port::by_id_alias_in(&by_id, dev.to_str().unwrap());
    assert_eq!(found.as_deref(), Some(alias.as_path()));
    assert_eq!(
        tintlab_balance::port::by_id_alias_in(&by_id, dir.path().join("ttyUSB9").to_str().unwrap()),
        None
    );
}
