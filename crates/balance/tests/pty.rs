//! Through a real pseudo-terminal: each protocol's simulator against `SerialBalance`, with the
//! faults (unstable for long, overload, unit switch, garbage, error reply, silence, unsolicited
//! lines, streams) and a disconnect followed by a reconnect. One test at a time (a static mutex):
//! the simulators' timing must not compete.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use tintlab_balance::{
    detect, Balance, BalanceConfig, BalanceError, Fault, ProtocolKind, SerialBalance,
    SettingsOverride, SimConfig, SimulatedBalance, StabilityConfig,
};

static PTY: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    PTY.lock().unwrap_or_else(|e| e.into_inner())
}

fn sim(protocol: ProtocolKind) -> SimulatedBalance {
    let mut c = SimConfig::new(protocol);
    c.settle = Duration::from_millis(150);
    c.stable_wait = Duration::from_millis(800);
    SimulatedBalance::start(c).expect("pseudo-terminal")
}

fn client(sim: &SimulatedBalance, protocol: ProtocolKind) -> SerialBalance {
    let mut c = BalanceConfig::new(protocol);
    c.stability = StabilityConfig {
        spread_g: 0.02,
        window: Duration::from_millis(150),
    };
    c.timeouts.reply = Duration::from_millis(300);
    c.timeouts.poll_interval = Duration::from_millis(30);
    c.timeouts.reopen = Duration::from_millis(1500);
    c.settle_timeout = Duration::from_millis(1500);
    SerialBalance::open(sim.path().to_str().unwrap(), c).expect("open the simulator's port")
}

fn stable(b: &mut SerialBalance) -> tintlab_balance::Reading {
    b.read_stable(Duration::from_secs(4))
        .expect("a stable reading")
}

/// A pour settles to the poured mass (within one digit of noise), both verdicts say stable, and
/// tare brings the reading back to zero.
fn pour_tare_identify(protocol: ProtocolKind) {
    let _g = serial();
    let s = sim(protocol);
    let h = s.handle();
    let mut b = client(&s, protocol);
    let first = stable(&mut b);
    assert!(
        first.grams.abs() <= 0.011,
        "{protocol}: empty pan reads {first:?}"
    );

    h.pour(25.0, Duration::from_millis(200));
    let start = b.read_now().unwrap();
    assert!(
        !start.balance_stable,
        "{protocol}: the balance flags a pour at once: {start:?}"
    );
    std::thread::sleep(Duration::from_millis(100));
    let during = b.read_now().unwrap();
    assert!(
        during.grams > 0.5 && during.grams < 24.0,
        "{protocol}: mid-pour {during:?}"
    );
    assert!(
        !during.balance_stable && !during.stable,
        "{protocol}: a pour in progress is not stable: {during:?}"
    );
    let r = stable(&mut b);
    assert!((r.grams - 25.0).abs() <= 0.011, "{protocol}: {r:?}");
    assert!(r.stable && r.balance_stable);
    assert_eq!(r.protocol, protocol);
    assert!(!r.raw.is_empty() && !r.raw.contains('\r'));

    b.tare().unwrap();
    let t = stable(&mut b);
    assert!(t.grams.abs() <= 0.011, "{protocol}: after tare {t:?}");
    assert!((h.tare_g() - 25.0).abs() <= 0.011);
    h.add(3.5);
    let r = stable(&mut b);
    assert!(
        (r.grams - 3.5).abs() <= 0.011,
        "{protocol}: net after tare {r:?}"
    );
    b.zero().unwrap();
    assert!(stable(&mut b).grams.abs() <= 0.011);

    let id = b.identify().unwrap();
    match protocol {
        ProtocolKind::Ohaus => assert!(id.model.is_none() && !id.raw.is_empty()),
        _ => {
            assert!(
                id.model.as_deref().is_some_and(|m| !m.is_empty()),
                "{protocol}: {id:?}"
            );
            assert_eq!(id.serial.as_deref(), Some("0123456789"));
        }
    }
}

#[test]
fn mt_sics_pour_tare_identify() {
    pour_tare_identify(ProtocolKind::MtSics);
}
#[test]
fn sbi_pour_tare_identify() {
    pour_tare_identify(ProtocolKind::Sbi);
}
#[test]
fn ohaus_pour_tare_identify() {
    pour_tare_identify(ProtocolKind::Ohaus);
}
#[test]
fn and_pour_tare_identify() {
    pour_tare_identify(ProtocolKind::And);
}

/// Each fault gives its own error kind, never a weight, and the balance works again afterwards.
fn faults(protocol: ProtocolKind) {
    let _g = serial();
    let s = sim(protocol);
    let h = s.handle();
    let mut b = client(&s, protocol);
    h.add(10.0);
    stable(&mut b);

    h.inject(Fault::Overload(Duration::from_millis(150)));
    assert!(
        matches!(b.read_now(), Err(BalanceError::Overload { .. })),
        "{protocol}"
    );
    std::thread::sleep(Duration::from_millis(170));
    assert!((stable(&mut b).grams - 10.0).abs() <= 0.011);

    h.inject(Fault::Underload(Duration::from_millis(150)));
    assert!(
        matches!(b.read_now(), Err(BalanceError::Underload { .. })),
        "{protocol}"
    );
    std::thread::sleep(Duration::from_millis(170));

    h.inject(Fault::Unit("ct".into()));
    match b.read_stable(Duration::from_secs(2)) {
        Err(BalanceError::NotGrams { unit, .. }) => assert_eq!(unit, "ct"),
        other => panic!("{protocol}: a unit switch must stop the weighing, got {other:?}"),
    }
    h.inject(Fault::Unit("g".into()));
    assert!((stable(&mut b).grams - 10.0).abs() <= 0.011);

    h.inject(Fault::Garbage(b"S S   1#.00 g?".to_vec()));
    match b.read_now() {
        Err(BalanceError::Unparseable { raw, .. }) => assert!(raw.contains('#')),
        other => panic!("{protocol}: garbage must not become a weight, got {other:?}"),
    }

    h.inject(Fault::ErrorReply);
    assert!(
        matches!(b.read_now(), Err(BalanceError::ErrorReply { .. })),
        "{protocol}"
    );

    h.inject(Fault::Silent(Duration::from_millis(400)));
    let t0 = Instant::now();
    assert!(
        matches!(b.read_now(), Err(BalanceError::Timeout { .. })),
        "{protocol}"
    );
    assert!(
        t0.elapsed() < Duration::from_millis(450),
        "timeouts are bounded"
    );
    std::thread::sleep(Duration::from_millis(150));

    h.inject(Fault::Unstable(Duration::from_secs(5)));
    let t0 = Instant::now();
    match b.read_stable(Duration::from_millis(500)) {
        Err(BalanceError::NotStable { last: Some(r), .. }) => assert!(!r.balance_stable),
        other => panic!("{protocol}: expected NotStable, got {other:?}"),
    }
    assert!(t0.elapsed() < Duration::from_millis(1000));
    h.inject(Fault::Unstable(Duration::ZERO));

    // Unsolicited lines and a stream interleaving with the replies are skipped.
    h.inject(Fault::Unsolicited("I4 A \"0123456789\"".into()));
    h.inject(Fault::PowerUp);
    h.inject(Fault::Stream(true));
    std::thread::sleep(Duration::from_millis(250));
    for _ in 0..5 {
        let r = b.read_now().unwrap();
        assert!((r.grams - 10.0).abs() <= 0.011, "{protocol}: {r:?}");
    }
    b.tare().unwrap();
    h.inject(Fault::Stream(false));
    assert!(stable(&mut b).grams.abs() <= 0.011);
}

#[test]
fn mt_sics_faults() {
    faults(ProtocolKind::MtSics);
}
#[test]
fn sbi_faults() {
    faults(ProtocolKind::Sbi);
}
#[test]
fn ohaus_faults() {
    faults(ProtocolKind::Ohaus);
}
#[test]
fn and_faults() {
    faults(ProtocolKind::And);
}

/// The cable is pulled mid-step: the request fails with `Disconnected`, the same `SerialBalance`
/// reopens the port under the same name once it is back, and the weighing carries on.
fn reconnect(protocol: ProtocolKind) {
    let _g = serial();
    let s = sim(protocol);
    let h = s.handle();
    let mut b = client(&s, protocol);
    h.add(42.0);
    assert!((stable(&mut b).grams - 42.0).abs() <= 0.011);
    b.tare().unwrap();

    h.inject(Fault::Disconnect(Duration::from_millis(400)));
    let t0 = Instant::now();
    while !h.is_disconnected() && h.connections() == 1 && t0.elapsed() < Duration::from_secs(1) {
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(30));
    match b.read_now() {
        Err(BalanceError::Disconnected { .. }) => {}
        other => panic!("{protocol}: expected Disconnected, got {other:?}"),
    }
    assert!(!b.is_connected());
    // The pour goes on while the cable is out.
    h.add(5.0);
    let r = stable(&mut b);
    assert_eq!(b.reconnects(), 1);
    assert_eq!(h.connections(), 2);
    assert!(
        (r.grams - 5.0).abs() <= 0.011,
        "{protocol}: the tare survives on the balance: {r:?}"
    );
}

#[test]
fn mt_sics_reconnect() {
    reconnect(ProtocolKind::MtSics);
}
#[test]
fn sbi_reconnect() {
    reconnect(ProtocolKind::Sbi);
}
#[test]
fn ohaus_reconnect() {
    reconnect(ProtocolKind::Ohaus);
}
#[test]
fn and_reconnect() {
    reconnect(ProtocolKind::And);
}

#[test]
fn auto_detection_finds_each_protocol() {
    let _g = serial();
    for protocol in ProtocolKind::ALL {
        let s = sim(protocol);
        let d = detect(
            s.path().to_str().unwrap(),
            &ProtocolKind::ALL,
            &SettingsOverride::default(),
            Duration::from_millis(250),
        )
        .unwrap_or_else(|e| panic!("{protocol}: {e}"));
        assert_eq!(d.protocol, protocol, "{d:?}");
        assert_eq!(d.settings, protocol.default_settings());
    }
}

#[test]
fn auto_detection_reports_what_it_tried() {
    let _g = serial();
    let mut c = SimConfig::new(ProtocolKind::MtSics);
    c.power_up_line = false;
    let s = SimulatedBalance::start(c).unwrap();
    s.handle().inject(Fault::Silent(Duration::from_secs(30)));
    let o = SettingsOverride {
        baud: Some(4800),
        ..Default::default()
    };
    match detect(
        s.path().to_str().unwrap(),
        &[ProtocolKind::MtSics, ProtocolKind::And],
        &o,
        Duration::from_millis(100),
    ) {
        Err(e @ BalanceError::NoAnswer { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains("mt-sics at 4800 8N1") && msg.contains("and at 4800 7E1"),
                "{msg}"
            );
            assert!(msg.contains("host") && msg.contains("cable"), "{msg}");
        }
        other => panic!("expected NoAnswer, got {other:?}"),
    }
}

#[test]
fn a_stream_running_at_connect_is_cancelled_and_its_partial_line_dropped() {
    let _g = serial();
    let s = sim(ProtocolKind::MtSics);
    let h = s.handle();
    h.add(7.0);
    h.inject(Fault::Stream(true));
    std::thread::sleep(Duration::from_millis(170));
    let mut b = client(&s, ProtocolKind::MtSics);
    let r = stable(&mut b);
    assert!((r.grams - 7.0).abs() <= 0.011);
    assert!(
        h.commands().first().is_some_and(|c| c == "SI"),
        "the stream is cancelled first: {:?}",
        h.commands()
    );
}
