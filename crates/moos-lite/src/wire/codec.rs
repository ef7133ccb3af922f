//! A tokio-util codec for MOOS packets with a maximum packet size.

use bytes::{Buf, Bytes, BytesMut};
use tokio_util::codec::{Decoder, Encoder};

use crate::wire::{
    Message, PACKET_HEADER_LEN, Packet, WireError, check_packet, decode_packet,
    decode_packet_detached, encode_packet_into,
};

/// Far above any real MOOS traffic (the largest messages in practice are images of a few MB).
pub const DEFAULT_MAX_PACKET_SIZE: usize = 64 * 1024 * 1024;

/// How much buffer to reserve ahead of data that has not arrived yet. The buffer grows only as
/// bytes actually arrive, so a peer that announces a huge packet and sends nothing costs nothing.
const RESERVE_AHEAD: usize = 64 * 1024;

/// Frames a byte stream into [`Packet`]s. The banner is not a packet: read it before framing.
#[derive(Debug, Clone)]
pub struct PacketCodec {
    max_packet_size: usize,
    /// Decode each message into a buffer of its own ([`decode_packet_detached`]).
    detached: bool,
}

impl Default for PacketCodec {
    fn default() -> Self {
        PacketCodec {
            max_packet_size: DEFAULT_MAX_PACKET_SIZE,
            detached: false,
        }
    }
}

impl PacketCodec {
    pub fn new(max_packet_size: usize) -> Self {
        PacketCodec {
            max_packet_size,
            detached: false,
        }
    }

    /// Decodes every message into a buffer of its own, for a reader that keeps messages after
    /// their packet (the server: a variable's value, held mail).
    pub fn detached(mut self) -> Self {
        self.detached = true;
        self
    }

    pub fn set_max_packet_size(&mut self, max: usize) {
        self.max_packet_size = max;
    }

    pub fn max_packet_size(&self) -> usize {
        self.max_packet_size
    }

    /// The next whole packet's bytes, cut from `src`, if they have all arrived (the length
    /// checked, the read-ahead bounded).
    fn take_frame(&mut self, src: &mut BytesMut) -> Result<Option<Bytes>, WireError> {
        let Some(len) = self.frame_len(src)? else {
            return Ok(None);
        };
        if src.len() < len {
            src.reserve((len - src.len()).min(RESERVE_AHEAD));
            return Ok(None);
        }
        Ok(Some(src.split_to(len).freeze()))
    }

    /// Checks the length prefix at the front of `src`: `Ok(None)` while fewer than 4 bytes
    /// (the *incomplete* case), `Ok(Some(len))` for a plausible length, else an error.
    pub fn frame_len(&self, src: &[u8]) -> Result<Option<usize>, WireError> {
        if src.len() < 4 {
            return Ok(None);
        }
        let len = i32::from_le_bytes([src[0], src[1], src[2], src[3]]) as i64;
        if len < PACKET_HEADER_LEN as i64 {
            return Err(WireError::PacketTooShort(len));
        }
        let len = len as usize;
        if len > self.max_packet_size {
            return Err(WireError::PacketTooLarge {
                len,
                max: self.max_packet_size,
            });
        }
        Ok(Some(len))
    }
}

impl Decoder for PacketCodec {
    type Item = Packet;
    type Error = WireError;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<Packet>, WireError> {
        let Some(frame) = self.take_frame(src)? else {
            return Ok(None);
        };
        if self.detached {
            decode_packet_detached(frame).map(Some)
        } else {
            decode_packet(frame).map(Some)
        }
    }

    fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<Packet>, WireError> {
        let p = self.decode(buf)?;
        at_eof(p, buf)
    }
}

/// At the end of the stream: what was decoded, or nothing if no byte is left, or the error of a
/// connection closed inside a packet.
fn at_eof<T>(decoded: Option<T>, buf: &mut BytesMut) -> Result<Option<T>, WireError> {
    match decoded {
        Some(p) => Ok(Some(p)),
        None if buf.is_empty() => Ok(None),
        None => {
            let n = buf.remaining();
            buf.clear();
            Err(WireError::Io(std::io::Error::new(
                std::io::ErrorKind::UnexpectedEof,
                format!("connection closed inside a packet ({n} bytes of it received)"),
            )))
        }
    }
}

/// The server's reading: whole packets checked as [`decode_packet`] checks them (the same
/// errors) but left as bytes, to be read in place with [`packet_views`] and copied out only
/// where kept. Framing and limits are [`PacketCodec`]'s.
#[derive(Debug, Clone, Default)]
pub struct CheckedPacketCodec {
    framing: PacketCodec,
}

impl CheckedPacketCodec {
    pub fn new(max_packet_size: usize) -> Self {
        CheckedPacketCodec {
            framing: PacketCodec::new(max_packet_size),
        }
    }

    /// Changes the largest packet accepted from now on.
    pub fn set_max_packet_size(&mut self, max: usize) {
        self.framing.set_max_packet_size(max);
    }
}

impl Decoder for CheckedPacketCodec {
    type Item = Bytes;
    type Error = WireError;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<Bytes>, WireError> {
        let Some(frame) = self.framing.take_frame(src)? else {
            return Ok(None);
        };
        check_packet(&frame)?;
        Ok(Some(frame))
    }

    fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<Bytes>, WireError> {
        let f = self.decode(buf)?;
        at_eof(f, buf)
    }
}

impl Encoder<&Packet> for PacketCodec {
    type Error = WireError;

    fn encode(&mut self, item: &Packet, dst: &mut BytesMut) -> Result<(), WireError> {
        let len = item.encoded_len();
        if len > self.max_packet_size {
            return Err(WireError::PacketTooLarge {
                len,
                max: self.max_packet_size,
            });
        }
        dst.reserve(len);
        item.encode(dst);
        Ok(())
    }
}

impl Encoder<&[Message]> for PacketCodec {
    type Error = WireError;

    fn encode(&mut self, item: &[Message], dst: &mut BytesMut) -> Result<(), WireError> {
        let len = PACKET_HEADER_LEN + item.iter().map(Message::encoded_len).sum::<usize>();
        if len > self.max_packet_size {
            return Err(WireError::PacketTooLarge {
                len,
                max: self.max_packet_size,
            });
        }
        dst.reserve(len);
        encode_packet_into(item, dst);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::MsgType;

    fn sample() -> Packet {
        Packet::new(vec![
            Message::notify("NAV_X", 1.5, 100.0),
            Message::notify("TEXT", "hello", 101.0),
            Message::new(MsgType::REGISTER, "NAV_Y"),
        ])
    }

    #[test]
    fn decodes_byte_by_byte() {
        let bytes = sample().to_bytes();
        let mut codec = PacketCodec::default();
        let mut buf = BytesMut::new();
        for (i, b) in bytes.iter().enumerate() {
            buf.extend_from_slice(&[*b]);
            let r = codec.decode(&mut buf).unwrap();
            if i + 1 < bytes.len() {
                assert!(r.is_none(), "complete too early at {i}");
            } else {
                assert_eq!(r.unwrap(), sample());
            }
        }
        assert!(buf.is_empty());
    }

    #[test]
    fn two_packets_in_one_buffer() {
        let mut buf = BytesMut::new();
        buf.extend_from_slice(&sample().to_bytes());
        buf.extend_from_slice(&sample().to_bytes());
        let mut codec = PacketCodec::default();
        assert_eq!(codec.decode(&mut buf).unwrap().unwrap(), sample());
        assert_eq!(codec.decode(&mut buf).unwrap().unwrap(), sample());
        assert!(codec.decode(&mut buf).unwrap().is_none());
    }

    #[test]
    fn huge_length_is_rejected_without_allocating() {
        let mut codec = PacketCodec::new(1024);
        let mut buf = BytesMut::from(&(i32::MAX).to_le_bytes()[..]);
        assert!(matches!(
            codec.decode(&mut buf),
            Err(WireError::PacketTooLarge { .. })
        ));
        let mut buf = BytesMut::from(&(-7i32).to_le_bytes()[..]);
        assert!(matches!(
            codec.decode(&mut buf),
            Err(WireError::PacketTooShort(-7))
        ));
    }

    #[test]
    fn pending_large_packet_reserves_only_a_bounded_amount() {
        let mut codec = PacketCodec::default();
        let mut buf = BytesMut::from(&(60_000_000i32).to_le_bytes()[..]);
        assert!(codec.decode(&mut buf).unwrap().is_none());
        assert!(buf.capacity() < 1024 * 1024);
    }

    #[test]
    fn encoder_refuses_oversized_packets() {
        let mut codec = PacketCodec::new(64);
        let mut dst = BytesMut::new();
        assert!(codec.encode(&sample(), &mut dst).is_err());
    }

    #[test]
    fn eof_inside_a_packet_is_an_error() {
        let bytes = sample().to_bytes();
        let mut codec = PacketCodec::default();
        let mut buf = BytesMut::from(&bytes[..10]);
        assert!(codec.decode_eof(&mut buf).is_err());
    }
}
