//! Codec cost per message: encode and decode of a double NOTIFY and of a 1 KiB binary NOTIFY,
//! one message per packet and 64 per packet (how a flush of the outbox goes out); and decode into
//! a buffer per message, as the server reads (`decode_detached`).

use std::hint::black_box;

use bytes::{Bytes, BytesMut};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use moos_lite::wire::{Message, Value, decode_packet, decode_packet_detached, encode_packet_into};

fn double_notify() -> Message {
    let mut m = Message::notify("NAV_X", 1234.5678, 1797162190.439198);
    m.id = 42;
    m.src = Bytes::from_static(b"pNav");
    m.community = Bytes::from_static(b"#1");
    m
}

fn binary_notify() -> Message {
    let payload: Vec<u8> = (0..1024u32).map(|i| (i * 7) as u8).collect();
    let mut m = Message::notify(
        "SONAR_PING",
        Value::Binary(Bytes::from(payload)),
        1797162190.5,
    );
    m.id = 43;
    m.src = Bytes::from_static(b"iSonar");
    m.community = Bytes::from_static(b"#1");
    m
}

fn bench_codec(c: &mut Criterion) {
    for (label, msg) in [("double", double_notify()), ("binary_1k", binary_notify())] {
        for per_packet in [1usize, 64] {
            let msgs = vec![msg.clone(); per_packet];
            let mut g = c.benchmark_group(format!("{label}/{per_packet}_per_packet"));
            g.throughput(Throughput::Elements(per_packet as u64));
            let mut buf = BytesMut::with_capacity(64 * 1024 * 80);
            g.bench_function("encode", |b| {
                b.iter(|| {
                    buf.clear();
                    encode_packet_into(black_box(&msgs).iter(), &mut buf);
                    black_box(buf.len())
                })
            });
            let mut enc = BytesMut::new();
            encode_packet_into(msgs.iter(), &mut enc);
            let frame = enc.freeze();
            g.bench_function("decode", |b| {
                b.iter(|| {
                    let p = decode_packet(black_box(frame.clone())).unwrap();
                    black_box(p.messages.len())
                })
            });
            g.bench_function("decode_detached", |b| {
                b.iter(|| {
                    let p = decode_packet_detached(black_box(frame.clone())).unwrap();
                    black_box(p.messages.len())
                })
            });
            g.finish();
        }
    }
}

criterion_group!(benches, bench_codec);
criterion_main!(benches);
