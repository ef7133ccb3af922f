//! Cost per sentence of parse and format for the three sentences of the guidance loop:
//! `$OSI` and the compass line (read by the backseat on every answer to `$OSD`), and `$OMS`
//! (written by it on every command).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use iver2::{Compass, Oms, Osi, Parsed, Sentence, parse};

const OSI: &str = "$OSI,8080808080,N,3,42.2936133,-83.7111050,2.50,120.5,0,33.0,0,-7.4,\
                   survey.mis,315,145.3,12.25,0*64\r\n";
const COMPASS: &str = "$C82.8P-3.89R-2.63T20.3D3.2*78\r\n";

fn sentence(line: &str) -> Sentence {
    match parse(line) {
        Ok(Parsed::Sentence(s)) => s,
        other => panic!("{other:?}"),
    }
}

fn bench_sentences(c: &mut Criterion) {
    let oms: Sentence = Oms::new(359.96, 3.048, 1.0289).into();
    let oms_line = oms.to_line().unwrap();
    let osi = sentence(OSI);
    let compass = sentence(COMPASS);
    assert!(matches!(osi, Sentence::Osi(Osi { .. })));
    assert!(matches!(compass, Sentence::Compass(Compass { .. })));
    for (name, line, value) in [
        ("osi", OSI, &osi),
        ("compass", COMPASS, &compass),
        ("oms", oms_line.as_str(), &oms),
    ] {
        let mut g = c.benchmark_group(name);
        g.throughput(Throughput::Elements(1));
        g.bench_function("parse", |b| b.iter(|| parse(black_box(line)).unwrap()));
        g.bench_function("format", |b| b.iter(|| black_box(value).to_line().unwrap()));
        g.finish();
    }
}

criterion_group!(benches, bench_sentences);
criterion_main!(benches);
