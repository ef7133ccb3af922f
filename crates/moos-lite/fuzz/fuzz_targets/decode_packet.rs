//! The packet decoder (PROTOCOL.md §2–§3) on arbitrary bytes: it never panics, never allocates
//! what a length field claims before the bytes arrive, and whatever it accepts re-encodes to
//! exactly the bytes it came from (so nothing is silently misread).

#![no_main]

use bytes::{Bytes, BytesMut};
use libfuzzer_sys::fuzz_target;
use moos_lite::wire::{
    Packet, PacketCodec, check_packet, decode_packet, decode_packet_detached, packet_views,
};
use tokio_util::codec::Decoder;

/// The stream codec's limit here: far above libFuzzer's input sizes, so a declared length up to
/// it must not be allocated up front.
const MAX_PACKET: usize = 1 << 20;

fuzz_target!(|data: &[u8]| {
    // One frame: accepted means byte-exact (§3: total length, count, every length field agree).
    let plain = decode_packet(Bytes::copy_from_slice(data));
    if let Ok(p) = &plain {
        assert_eq!(p.to_bytes().as_ref(), data, "accepted packet does not re-encode");
    }
    // the server's decoder (a buffer per message) agrees: the same packet or the same error
    match (&plain, decode_packet_detached(Bytes::copy_from_slice(data))) {
        (Ok(a), Ok(b)) => assert_eq!(a.to_bytes(), b.to_bytes(), "detached decoding differs"),
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        (a, b) => panic!("plain ok={} but detached ok={}", a.is_ok(), b.is_ok()),
    }
    // the server's check (the packet then read in place) agrees too, and reads the same messages
    match (&plain, check_packet(data)) {
        (Ok(p), Ok(())) => {
            // compared as bytes: a NaN is not equal to itself
            let read = Packet {
                compressed: p.compressed,
                messages: packet_views(data).map(|(v, _)| v.to_message()).collect(),
            };
            assert_eq!(read.to_bytes(), p.to_bytes(), "read in place differs");
        }
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        (a, b) => panic!("plain ok={} but checked ok={}", a.is_ok(), b.is_ok()),
    }

    // The same bytes as a stream, arriving in two chunks split where the data says.
    let split = data.first().map_or(0, |&b| b as usize % (data.len() + 1));
    let mut codec = PacketCodec::new(MAX_PACKET);
    let mut buf = BytesMut::new();
    let mut offset = 0usize;
    for chunk in [&data[..split], &data[split..]] {
        buf.extend_from_slice(chunk);
        loop {
            match codec.decode(&mut buf) {
                Ok(Some(p)) => {
                    // each packet taken from the stream is exactly the next bytes of the stream
                    let b = p.to_bytes();
                    assert!(b.len() <= MAX_PACKET);
                    assert_eq!(&data[offset..offset + b.len()], b.as_ref());
                    offset += b.len();
                }
                Ok(None) => break,
                Err(_) => return,
            }
        }
        // the buffer grows with the bytes received plus a bounded read-ahead, never with the
        // declared length (BytesMut may double its capacity when it grows)
        assert!(
            buf.capacity() <= 2 * (data.len() + 64 * 1024) + 4096,
            "buffer of {} bytes for {} bytes of input",
            buf.capacity(),
            data.len()
        );
    }
    let _ = codec.decode_eof(&mut buf);
});
