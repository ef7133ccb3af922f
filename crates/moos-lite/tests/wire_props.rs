//! Properties of the codec: the decoder never panics on any bytes, and every valid message and
//! packet round-trips exactly (PROTOCOL.md §1–§3).

use bytes::{Bytes, BytesMut};
use moos_lite::wire::{
    DataType, Message, MsgType, Packet, PacketCodec, check_packet, decode_packet,
    decode_packet_detached, packet_views,
};
use proptest::prelude::*;
use tokio_util::codec::Decoder;

fn bytes(max: usize) -> impl Strategy<Value = Bytes> {
    proptest::collection::vec(any::<u8>(), 0..max).prop_map(Bytes::from)
}

fn message() -> impl Strategy<Value = Message> {
    (
        any::<i32>(),
        any::<u8>(),
        prop_oneof![Just(b'D'), Just(b'S'), Just(b'B'), any::<u8>()],
        (bytes(24), bytes(24), bytes(8), bytes(32)),
        (any::<f64>(), any::<f64>(), any::<f64>()),
        bytes(300),
    )
        .prop_map(
            |(id, t, d, (src, src_aux, community, key), (time, dval, dval2), sval)| Message {
                id,
                msg_type: MsgType(t),
                data_type: DataType(d),
                src,
                src_aux,
                community,
                key,
                time,
                dval,
                dval2,
                sval,
            },
        )
}

/// Equality that treats NaNs with the same bits as equal.
fn same(a: &Message, b: &Message) -> bool {
    a.id == b.id
        && a.msg_type == b.msg_type
        && a.data_type == b.data_type
        && a.src == b.src
        && a.src_aux == b.src_aux
        && a.community == b.community
        && a.key == b.key
        && a.time.to_bits() == b.time.to_bits()
        && a.dval.to_bits() == b.dval.to_bits()
        && a.dval2.to_bits() == b.dval2.to_bits()
        && a.sval == b.sval
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn decode_packet_never_panics(data in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let _ = decode_packet(Bytes::from(data));
    }

    #[test]
    fn codec_never_panics_on_any_chunking(
        data in proptest::collection::vec(any::<u8>(), 0..4096),
        cut in 0usize..4096,
        max in 9usize..100_000,
    ) {
        let mut codec = PacketCodec::new(max);
        let mut buf = BytesMut::new();
        let cut = cut.min(data.len());
        for chunk in [&data[..cut], &data[cut..]] {
            buf.extend_from_slice(chunk);
            while let Ok(Some(_)) = codec.decode(&mut buf) {}
        }
        let _ = codec.decode_eof(&mut buf);
        // never reserves more than what arrived plus a bounded read-ahead
        prop_assert!(buf.capacity() <= data.len() + 2 * 64 * 1024 + 8192);
    }

    #[test]
    fn every_valid_message_round_trips(m in message()) {
        let mut b = Vec::new();
        m.encode(&mut b);
        prop_assert_eq!(b.len(), m.encoded_len());
        let mut bytes = Bytes::from(b);
        let back = Message::decode(&mut bytes, 0).unwrap();
        prop_assert!(bytes.is_empty());
        prop_assert!(same(&m, &back), "{:?} != {:?}", m, back);
    }

    #[test]
    fn every_valid_packet_round_trips_through_the_codec(
        msgs in proptest::collection::vec(message(), 0..8),
        split in any::<prop::sample::Index>(),
    ) {
        let p = Packet::new(msgs);
        let wire = p.to_bytes();
        let mut codec = PacketCodec::default();
        let mut buf = BytesMut::new();
        let at = split.index(wire.len() + 1);
        buf.extend_from_slice(&wire[..at]);
        let first = codec.decode(&mut buf).unwrap();
        let got = match first {
            Some(got) => got,
            None => {
                buf.extend_from_slice(&wire[at..]);
                codec.decode(&mut buf).unwrap().expect("whole packet")
            }
        };
        prop_assert_eq!(got.messages.len(), p.messages.len());
        for (a, b) in got.messages.iter().zip(&p.messages) {
            prop_assert!(same(a, b));
        }
        prop_assert_eq!(got.to_bytes(), wire);
    }

    #[test]
    fn corrupting_one_byte_never_panics(
        msgs in proptest::collection::vec(message(), 1..4),
        at in any::<prop::sample::Index>(),
        byte in any::<u8>(),
    ) {
        let mut wire = Packet::new(msgs).to_bytes().to_vec();
        let i = at.index(wire.len());
        wire[i] = byte;
        let _ = decode_packet(Bytes::from(wire.clone()));
        let mut codec = PacketCodec::new(1 << 20);
        let mut buf = BytesMut::from(&wire[..]);
        let _ = codec.decode(&mut buf);
    }

    /// The server's readers (each message copied into a buffer of its own; the packet checked and
    /// read in place) accept what the plain decoder accepts, as the same messages, and refuse the
    /// rest with the same error.
    #[test]
    fn detached_decoding_agrees_with_plain_decoding(
        msgs in proptest::collection::vec(message(), 0..6),
        corrupt in proptest::option::of((any::<prop::sample::Index>(), any::<u8>())),
    ) {
        let mut wire = Packet::new(msgs).to_bytes().to_vec();
        if let Some((at, byte)) = corrupt {
            let i = at.index(wire.len());
            wire[i] = byte;
        }
        let plain = decode_packet(Bytes::from(wire.clone()));
        // the server's check then reading in place: the same answer, the same messages
        match (&plain, check_packet(&wire)) {
            (Ok(p), Ok(())) => {
                let views: Vec<Message> = packet_views(&wire).map(|(v, _)| v.to_message()).collect();
                prop_assert_eq!(views.len(), p.messages.len());
                for (x, y) in views.iter().zip(&p.messages) {
                    prop_assert!(same(x, y), "{:?} != {:?}", x, y);
                }
            }
            (Err(a), Err(b)) => prop_assert_eq!(a.to_string(), b.to_string()),
            (a, b) => prop_assert!(false, "plain {:?} but checked {:?}", a.is_ok(), b.is_ok()),
        }
        let detached = decode_packet_detached(Bytes::from(wire));
        match (plain, detached) {
            (Ok(a), Ok(b)) => {
                prop_assert_eq!(a.messages.len(), b.messages.len());
                for (x, y) in a.messages.iter().zip(&b.messages) {
                    prop_assert!(same(x, y), "{:?} != {:?}", x, y);
                }
            }
            (Err(a), Err(b)) => prop_assert_eq!(a.to_string(), b.to_string()),
            (a, b) => prop_assert!(false, "plain {:?} but detached {:?}", a.is_ok(), b.is_ok()),
        }
    }
}
