//! Latency through a real pseudo-terminal.
//! - `frame_to_reading`: a frame written on the master side until the parsed weight is available
//!   on the slave side (the line splitter and parser tintlab uses, no command).
//! - `read_now_roundtrip`: `SerialBalance::read_now` against the in-process simulator: command
//!   out, the simulator's answer, the reply matched and turned into a `Reading` (an upper bound of
//!   frame-to-reading, since it adds the command's trip and the simulator's turn).
//!
//! Target: under 5 ms.

use std::io::{Read, Write};
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use serialport::{SerialPort, TTYPort};
use tintlab_balance::line::{Line, LineReader};
use tintlab_balance::protocol::Frame;
use tintlab_balance::{
    Balance, BalanceConfig, ProtocolKind, SerialBalance, SimConfig, SimulatedBalance,
};

fn frame_to_reading(c: &mut Criterion) {
    let (mut master, _slave) = TTYPort::pair().expect("pty");
    let name = _slave.name().unwrap();
    let mut client = serialport::new(&name, 9600)
        .timeout(Duration::from_millis(100))
        .open()
        .expect("open slave");
    let frame = b"S S     100.00 g\r\n";
    c.bench_function("frame_to_reading/mt-sics", |b| {
        let mut lines = LineReader::new(true);
        let mut got = Vec::new();
        let mut buf = [0u8; 64];
        b.iter(|| {
            master.write_all(frame).unwrap();
            loop {
                let n = client.read(&mut buf).unwrap();
                lines.push(&buf[..n], &mut got);
                if let Some(Line::Complete(l)) = got.pop() {
                    match ProtocolKind::MtSics.parse_line(&l) {
                        Ok(Frame::Weight { weight, .. }) => break weight.value,
                        other => panic!("{other:?}"),
                    }
                }
            }
        })
    });
}

fn read_now_roundtrip(c: &mut Criterion) {
    for p in ProtocolKind::ALL {
        let mut sc = SimConfig::new(p);
        sc.power_up_line = false;
        sc.settle = Duration::from_millis(10);
        let sim = SimulatedBalance::start(sc).expect("simulator");
        sim.handle().add(50.0);
        std::thread::sleep(Duration::from_millis(100));
        let mut b =
            SerialBalance::open(sim.path().to_str().unwrap(), BalanceConfig::new(p)).expect("open");
        c.bench_function(&format!("read_now_roundtrip/{p}"), |bench| {
            bench.iter(|| b.read_now().expect("reading").grams)
        });
    }
}

criterion_group!(benches, frame_to_reading, read_now_roundtrip);
criterion_main!(benches);
