//! One UDP datagram = one MOOS message, serialized exactly as one message inside a MOOS packet
//! (PROTOCOL.md §2), with no header and no framing.
//!
//! The bytes are written and read by `moos_lite::wire::Message`'s own codec; this module adds
//! the datagram's rules around it: a message over [`MAX_DATAGRAM_OUT`] is not sent (as the
//! reference refuses it), and a received datagram is read without trusting its length field:
//! it must be one whole message, no more and no less, of at most [`MAX_DATAGRAM_IN`] bytes (or
//! the limit given to [`decode_limited`]).

use bytes::Bytes;
use moos_lite::wire::{Message, WireError};

/// The largest message sent: 48 KiB, as the reference (`MAX_UDP_SIZE`).
pub const MAX_DATAGRAM_OUT: usize = 48 * 1024;
/// The largest datagram read by default: the reference's 128 KiB receive buffer.
pub const MAX_DATAGRAM_IN: usize = 128 * 1024;

/// Why a message cannot be sent as a datagram.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShareError {
    #[error("message `{key}` takes {len} bytes, over the {max}-byte datagram limit: not sent")]
    TooLarge { key: String, len: usize, max: usize },
}

/// Why received bytes are not one MOOS message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DatagramError {
    #[error("empty datagram")]
    Empty,
    #[error("datagram of {len} bytes is over the {max}-byte limit")]
    TooLarge { len: usize, max: usize },
    #[error("datagram of {len} bytes ends inside field `{field}`")]
    Truncated { field: &'static str, len: usize },
    #[error("length field says {declared} bytes but the message takes {actual}")]
    LengthField { declared: i64, actual: usize },
    #[error("{extra} bytes after the message")]
    TrailingBytes { extra: usize },
    #[error("not a MOOS message: {0}")]
    Malformed(String),
}

/// The datagram that carries `msg`: its wire bytes, refused over [`MAX_DATAGRAM_OUT`].
pub fn encode(msg: &Message) -> Result<Vec<u8>, ShareError> {
    let mut out = Vec::new();
    encode_into(msg, &mut out)?;
    Ok(out)
}

/// [`encode`] into a buffer, which is cleared first (so one buffer serves every send).
pub fn encode_into(msg: &Message, out: &mut Vec<u8>) -> Result<(), ShareError> {
    out.clear();
    let len = msg.encoded_len();
    if len > MAX_DATAGRAM_OUT {
        return Err(ShareError::TooLarge {
            key: msg.key_str().into_owned(),
            len,
            max: MAX_DATAGRAM_OUT,
        });
    }
    out.reserve(len);
    msg.encode(out);
    Ok(())
}

/// The message as a route sends it: renamed to `dest_name`, every other field (source, source
/// aux, community, time, id, values) as it came from the DB.
pub fn renamed(msg: &Message, dest_name: &str) -> Message {
    Message {
        key: Bytes::copy_from_slice(dest_name.as_bytes()),
        ..msg.clone()
    }
}

/// Reads one datagram of at most [`MAX_DATAGRAM_IN`] bytes.
pub fn decode(datagram: &[u8]) -> Result<Message, DatagramError> {
    decode_limited(datagram, MAX_DATAGRAM_IN)
}

/// Reads one datagram of at most `max` bytes. Its fields are copied out of `datagram` into one
/// buffer of the message's own.
pub fn decode_limited(datagram: &[u8], max: usize) -> Result<Message, DatagramError> {
    check_size(datagram.len(), max)?;
    decode_bytes_unchecked(Bytes::copy_from_slice(datagram))
}

/// [`decode_limited`] on bytes already owned: the message's fields are slices of `datagram`.
pub fn decode_bytes(datagram: Bytes, max: usize) -> Result<Message, DatagramError> {
    check_size(datagram.len(), max)?;
    decode_bytes_unchecked(datagram)
}

fn check_size(len: usize, max: usize) -> Result<(), DatagramError> {
    if len == 0 {
        Err(DatagramError::Empty)
    } else if len > max {
        Err(DatagramError::TooLarge { len, max })
    } else {
        Ok(())
    }
}

fn decode_bytes_unchecked(mut datagram: Bytes) -> Result<Message, DatagramError> {
    let len = datagram.len();
    let msg = Message::decode(&mut datagram, 0).map_err(|e| match e {
        WireError::Truncated { field, .. } => DatagramError::Truncated { field, len },
        WireError::MessageLength {
            declared, actual, ..
        } => DatagramError::LengthField { declared, actual },
        other => DatagramError::Malformed(other.to_string()),
    })?;
    if !datagram.is_empty() {
        return Err(DatagramError::TrailingBytes {
            extra: datagram.len(),
        });
    }
    Ok(msg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use moos_lite::wire::{MsgType, Value};
    use proptest::prelude::*;

    fn sample() -> Message {
        let mut m = Message::notify("NAV_X", 12.5, 1_700_000_000.25);
        m.src = Bytes::from_static(b"uSimAUV");
        m.community = Bytes::from_static(b"auv1");
        m.id = 42;
        m
    }

    #[test]
    fn a_message_round_trips_and_its_length_is_the_datagram_length() {
        let m = sample();
        let d = encode(&m).unwrap();
        assert_eq!(d.len(), m.encoded_len());
        assert_eq!(
            i32::from_le_bytes(d[..4].try_into().unwrap()) as usize,
            d.len()
        );
        assert_eq!(decode(&d).unwrap(), m);
    }

    #[test]
    fn the_48_kib_limit_is_inclusive() {
        let mut m = sample();
        let overhead = m.encoded_len();
        m.set_value(Value::String(Bytes::from(vec![
            b'a';
            MAX_DATAGRAM_OUT - overhead
        ])));
        assert_eq!(encode(&m).unwrap().len(), MAX_DATAGRAM_OUT);
        m.set_value(Value::String(Bytes::from(vec![
            b'a';
            MAX_DATAGRAM_OUT - overhead
                + 1
        ])));
        assert_eq!(
            encode(&m),
            Err(ShareError::TooLarge {
                key: "NAV_X".into(),
                len: MAX_DATAGRAM_OUT + 1,
                max: MAX_DATAGRAM_OUT
            })
        );
    }

    #[test]
    fn renaming_changes_the_key_only() {
        let m = sample();
        let r = renamed(&m, "OTHER_X");
        assert_eq!(r.key.as_ref(), b"OTHER_X");
        assert_eq!(
            Message {
                key: m.key.clone(),
                ..r
            },
            m
        );
    }

    #[test]
    fn every_cut_is_truncated_and_every_extra_byte_is_trailing() {
        let d = encode(&Message::notify("K", "some text", 3.0)).unwrap();
        assert_eq!(decode(&[]), Err(DatagramError::Empty));
        for cut in 1..d.len() {
            assert!(
                matches!(decode(&d[..cut]), Err(DatagramError::Truncated { .. })),
                "cut at {cut}: {:?}",
                decode(&d[..cut])
            );
        }
        let mut long = d.clone();
        long.extend_from_slice(b"xyz");
        // the length field still says the message's own length: the rest is garbage
        assert_eq!(
            decode(&long),
            Err(DatagramError::TrailingBytes { extra: 3 })
        );
    }

    #[test]
    fn a_lying_length_field_is_refused() {
        let mut d = encode(&sample()).unwrap();
        let real = d.len();
        d[..4].copy_from_slice(&(real as i32 + 100).to_le_bytes());
        assert_eq!(
            decode(&d),
            Err(DatagramError::LengthField {
                declared: real as i64 + 100,
                actual: real
            })
        );
        d[..4].copy_from_slice(&(-1i32).to_le_bytes());
        assert!(matches!(
            decode(&d),
            Err(DatagramError::LengthField { declared: -1, .. })
        ));
    }

    #[test]
    fn a_negative_string_length_is_truncated_not_a_panic() {
        let mut d = encode(&sample()).unwrap();
        d[10..14].copy_from_slice(&i32::MIN.to_le_bytes());
        assert!(matches!(
            decode(&d),
            Err(DatagramError::Truncated { field: "src", .. })
        ));
    }

    #[test]
    fn the_input_limit_is_configurable() {
        let d = encode(&sample()).unwrap();
        assert!(decode_limited(&d, d.len()).is_ok());
        assert_eq!(
            decode_limited(&d, d.len() - 1),
            Err(DatagramError::TooLarge {
                len: d.len(),
                max: d.len() - 1
            })
        );
        let big = vec![0u8; MAX_DATAGRAM_IN + 1];
        assert!(matches!(decode(&big), Err(DatagramError::TooLarge { .. })));
    }

    fn bytes_of(max: usize) -> impl Strategy<Value = Bytes> {
        proptest::collection::vec(any::<u8>(), 0..max).prop_map(Bytes::from)
    }

    fn any_message() -> impl Strategy<Value = Message> {
        (
            (any::<i32>(), any::<u8>(), any::<u8>()),
            (bytes_of(24), bytes_of(8), bytes_of(12), bytes_of(40)),
            (any::<f64>(), any::<f64>(), any::<f64>()),
            bytes_of(600),
        )
            .prop_map(
                |((id, t, d), (src, src_aux, community, key), (time, dval, dval2), sval)| Message {
                    id,
                    msg_type: MsgType(t),
                    data_type: moos_lite::wire::DataType(d),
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

    /// Equal as bytes: NaN payloads compare equal to themselves.
    fn same(a: &Message, b: &Message) -> bool {
        let (mut x, mut y) = (Vec::new(), Vec::new());
        a.encode(&mut x);
        b.encode(&mut y);
        x == y
    }

    proptest! {
        #[test]
        fn round_trip(m in any_message()) {
            let d = encode(&m).unwrap();
            let back = decode(&d).unwrap();
            prop_assert!(same(&back, &m), "{back:?} != {m:?}");
            prop_assert_eq!(encode(&back).unwrap(), d);
        }

        #[test]
        fn decode_never_panics(data in proptest::collection::vec(any::<u8>(), 0..300)) {
            if let Ok(m) = decode(&data) {
                // what decodes is exactly the bytes it came from
                prop_assert_eq!(encode(&m).unwrap(), data);
            }
        }

        #[test]
        fn decode_of_a_damaged_message_never_panics(
            m in any_message(),
            at in any::<prop::sample::Index>(),
            byte in any::<u8>(),
            cut in any::<prop::sample::Index>(),
        ) {
            let mut d = encode(&m).unwrap();
            let i = at.index(d.len());
            d[i] = byte;
            let d = &d[..cut.index(d.len() + 1)];
            if let Ok(back) = decode(d) {
                prop_assert_eq!(encode(&back).unwrap(), d.to_vec());
            }
        }
    }
}
