//! Parsing throughput: frames per second for each protocol's parser, on a mix of stable,
//! unstable, negative and special frames.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use tintlab_balance::line::parse_stream;
use tintlab_balance::ProtocolKind;

fn frames(p: ProtocolKind) -> Vec<&'static [u8]> {
    match p {
        ProtocolKind::MtSics => vec![
            b"S S     100.00 g\r\n",
            b"S D     129.07 g\r\n",
            b"S S    -12.34 g\r\n",
            b"S +\r\n",
            b"I4 A \"0123456789\"\r\n",
        ],
        ProtocolKind::Sbi => vec![
            b"+   123.56 g  \r\n",
            b"N     +    0.006 g  \r\n",
            b"N     +    0.031    \r\n",
            b"-    12.34 g  \r\n",
            b"High          \r\n",
        ],
        ProtocolKind::Ohaus => vec![
            b"     12.73 g    ?\r\n",
            b"      0.00 g     \r\n",
            b"    -12.73 g     NET\r\n",
            b"ES\r\n",
            b"     63.65 ct   \r\n",
        ],
        ProtocolKind::And => vec![
            b"ST,+00123.45  g\r\n",
            b"US,-00012.34  g\r\n",
            b"OL,+9999999E+19\r\n",
            b"EC,E01\r\n",
            b"ST,+0012.345 ct\r\n",
        ],
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("parse_line");
    for p in ProtocolKind::ALL {
        let f = frames(p);
        g.throughput(Throughput::Elements(f.len() as u64));
        g.bench_with_input(BenchmarkId::from_parameter(p), &f, |b, f| {
            b.iter(|| {
                for line in f {
                    black_box(p.parse_line(black_box(line)).ok());
                }
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group("parse_stream");
    for p in ProtocolKind::ALL {
        let stream: Vec<u8> = frames(p)
            .iter()
            .cycle()
            .take(1000)
            .flat_map(|l| l.iter().copied())
            .collect();
        g.throughput(Throughput::Elements(1000));
        g.bench_with_input(BenchmarkId::from_parameter(p), &stream, |b, s| {
            b.iter(|| black_box(parse_stream(p, &s[..], false).unwrap().len()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
