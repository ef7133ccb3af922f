//! Packet framing (`CMOOSCommPkt`), PROTOCOL.md §3: `total_len:i32 | n_msgs:i32 | compressed:u8 | messages`.

use bytes::{BufMut, Bytes, BytesMut};

use crate::wire::{Message, MessageView, WireError};

/// Bytes before the first message: total_len, n_msgs and the compressed flag.
pub const PACKET_HEADER_LEN: usize = 9;

/// A whole packet: every message it holds, in order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Packet {
    /// The "compressed" byte: always written as 0 by MOOS and never tested on receive.
    /// Kept so that any packet re-encodes byte for byte.
    pub compressed: u8,
    pub messages: Vec<Message>,
}

impl Packet {
    pub fn new(messages: Vec<Message>) -> Self {
        Packet {
            compressed: 0,
            messages,
        }
    }

    /// Bytes of the packet on the wire.
    pub fn encoded_len(&self) -> usize {
        PACKET_HEADER_LEN
            + self
                .messages
                .iter()
                .map(Message::encoded_len)
                .sum::<usize>()
    }

    pub fn encode(&self, dst: &mut BytesMut) {
        encode_packet_with_flag(self.compressed, self.messages.iter(), dst);
    }

    pub fn to_bytes(&self) -> Bytes {
        let mut b = BytesMut::with_capacity(self.encoded_len());
        self.encode(&mut b);
        b.freeze()
    }
}

/// Decodes one complete packet (`frame` is exactly `total_len` bytes, header included).
///
/// Unlike the reference DB, which keeps whatever parsed and silently drops the rest, any
/// inconsistency is an error here: a message that runs past the end, fewer messages than
/// `n_msgs` declares, or bytes left over after the last one.
pub fn decode_packet(frame: Bytes) -> Result<Packet, WireError> {
    decode_packet_with(frame, Message::decode)
}

/// Decodes one packet as [`decode_packet`] does, each message into a buffer of its own
/// ([`Message::decode_detached`]): for a holder that keeps messages after the packet is gone
/// (the DB), so that a held message does not keep its whole packet, or the read buffer the packet
/// was cut from, in memory.
pub fn decode_packet_detached(frame: Bytes) -> Result<Packet, WireError> {
    decode_packet_with(frame, Message::decode_detached)
}

fn decode_packet_with(
    frame: Bytes,
    decode: fn(&mut Bytes, usize) -> Result<Message, WireError>,
) -> Result<Packet, WireError> {
    let mut messages = Vec::new();
    let compressed = walk_packet(&frame, |index, at, n| {
        messages.reserve(n.saturating_sub(messages.len()));
        let mut rest = frame.slice(at..);
        let before = rest.len();
        messages.push(decode(&mut rest, index)?);
        Ok(before - rest.len())
    })?;
    Ok(Packet {
        compressed,
        messages,
    })
}

/// Checks one complete packet exactly as [`decode_packet`] does, with the same errors, without
/// building its messages: the server checks a packet so and then reads it in place
/// ([`packet_views`]).
pub fn check_packet(frame: &[u8]) -> Result<(), WireError> {
    walk_packet(frame, |index, at, _| {
        match MessageView::parse(&frame[at..]) {
            Some((_, used)) => Ok(used),
            None => {
                // not a whole, consistent message: `Message::decode` names what is wrong
                let mut rest = Bytes::copy_from_slice(&frame[at..]);
                let before = rest.len();
                Message::decode(&mut rest, index)?;
                Ok(before - rest.len())
            }
        }
    })
    .map(|_| ())
}

/// The messages of a packet read in place, each with its wire bytes. For a packet
/// [`check_packet`] accepted; on other bytes the iteration stops at the first message that does
/// not parse.
pub fn packet_views(frame: &[u8]) -> impl Iterator<Item = (MessageView<'_>, &[u8])> {
    let mut at = PACKET_HEADER_LEN.min(frame.len());
    std::iter::from_fn(move || {
        let (v, used) = MessageView::parse(&frame[at..])?;
        let wire = &frame[at..at + used];
        at += used;
        Some((v, wire))
    })
}

/// The packet's framing (§3): checks the header, then calls `each(index, offset, count)` for
/// every message, which reads the message at `offset` and returns the bytes it took; then checks
/// that nothing is left over. Returns the "compressed" byte.
fn walk_packet(
    frame: &[u8],
    mut each: impl FnMut(usize, usize, usize) -> Result<usize, WireError>,
) -> Result<u8, WireError> {
    let len = frame.len();
    if len < PACKET_HEADER_LEN {
        return Err(WireError::PacketTooShort(len as i64));
    }
    let total = i32::from_le_bytes(frame[0..4].try_into().expect("4 bytes"));
    if total as i64 != len as i64 {
        return Err(WireError::PacketTooShort(total as i64));
    }
    let n = i32::from_le_bytes(frame[4..8].try_into().expect("4 bytes"));
    if n < 0 {
        return Err(WireError::NegativeMessageCount(n));
    }
    let compressed = frame[8];
    // Each message takes at least 54 bytes, so the count is bounded by the bytes present:
    // no allocation of an attacker-chosen size.
    let max_fit = (len - PACKET_HEADER_LEN) / crate::wire::MESSAGE_OVERHEAD;
    if n as usize > max_fit {
        return Err(WireError::MessageCountMismatch {
            declared: n,
            parsed: max_fit,
            len,
        });
    }
    let mut at = PACKET_HEADER_LEN;
    for index in 0..n as usize {
        at += each(index, at, n as usize)?;
    }
    if at != len {
        return Err(WireError::TrailingBytes(len - at));
    }
    Ok(compressed)
}

/// Encodes the given messages as one packet and returns it.
pub fn encode_packet<'a>(messages: impl IntoIterator<Item = &'a Message>) -> BytesMut {
    let mut b = BytesMut::new();
    encode_packet_into(messages, &mut b);
    b
}

/// Appends the given messages as one packet to `dst` (the length and count are back-patched,
/// so the messages are walked once).
pub fn encode_packet_into<'a>(messages: impl IntoIterator<Item = &'a Message>, dst: &mut BytesMut) {
    encode_packet_with_flag(0, messages, dst)
}

fn encode_packet_with_flag<'a>(
    compressed: u8,
    messages: impl IntoIterator<Item = &'a Message>,
    dst: &mut BytesMut,
) {
    let start = dst.len();
    dst.put_i32_le(0);
    dst.put_i32_le(0);
    dst.put_u8(compressed);
    let mut n: i32 = 0;
    for m in messages {
        dst.reserve(m.encoded_len());
        m.encode(dst);
        n += 1;
    }
    let total = (dst.len() - start) as i32;
    dst[start..start + 4].copy_from_slice(&total.to_le_bytes());
    dst[start + 4..start + 8].copy_from_slice(&n.to_le_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::MsgType;

    #[test]
    fn null_packet_is_63_bytes() {
        let p = Packet::new(vec![Message::default()]);
        let b = p.to_bytes();
        assert_eq!(b.len(), 0x3f);
        assert_eq!(decode_packet(b).unwrap(), p);
    }

    #[test]
    fn empty_packet_round_trips() {
        let p = Packet::new(vec![]);
        let b = p.to_bytes();
        assert_eq!(b.len(), 9);
        assert_eq!(decode_packet(b).unwrap(), p);
    }

    #[test]
    fn count_larger_than_content_is_an_error() {
        let p = Packet::new(vec![Message::new(MsgType::NOTIFY, "A")]);
        let mut b = BytesMut::from(&p.to_bytes()[..]);
        b[4..8].copy_from_slice(&2i32.to_le_bytes());
        assert!(decode_packet(b.freeze()).is_err());
        let mut b = BytesMut::from(&p.to_bytes()[..]);
        b[4..8].copy_from_slice(&i32::MAX.to_le_bytes());
        assert!(matches!(
            decode_packet(b.freeze()),
            Err(WireError::MessageCountMismatch { .. })
        ));
    }

    #[test]
    fn trailing_bytes_are_an_error() {
        let p = Packet::new(vec![Message::new(MsgType::NOTIFY, "A")]);
        let mut b = BytesMut::from(&p.to_bytes()[..]);
        b.put_u8(7);
        let total = b.len() as i32;
        b[0..4].copy_from_slice(&total.to_le_bytes());
        assert!(matches!(
            decode_packet(b.freeze()),
            Err(WireError::TrailingBytes(1))
        ));
    }

    #[test]
    fn negative_count_is_an_error() {
        let p = Packet::new(vec![]);
        let mut b = BytesMut::from(&p.to_bytes()[..]);
        b[4..8].copy_from_slice(&(-1i32).to_le_bytes());
        assert!(matches!(
            decode_packet(b.freeze()),
            Err(WireError::NegativeMessageCount(-1))
        ));
    }
}
