//! One TCP connection as MOOS frames it: the 32-byte banner, then packets both ways
//! (PROTOCOL.md §3, §5). Reading uses [`PacketCodec`] (bounded packet size, explicit incomplete
//! case); writing coalesces any number of packets into one reusable buffer and one write.

use std::borrow::Borrow;
use std::io;

use bytes::{BufMut, Bytes, BytesMut};
use futures::StreamExt;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio_util::codec::FramedRead;

use crate::db::Mail;
use crate::wire::{
    BANNER_LEN, CheckedPacketCodec, Message, PACKET_HEADER_LEN, Packet, WireError,
    decode_packet_detached, encode_packet_into,
};

/// Buffers above this are given back after a flush instead of being kept for reuse.
const KEEP_BUFFER: usize = 1024 * 1024;

/// Reads exactly the 32 banner bytes (the reference takes one `recv`; reading them all is stricter
/// about short reads and equal for every real client).
pub async fn read_banner(rd: &mut OwnedReadHalf) -> io::Result<[u8; BANNER_LEN]> {
    let mut b = [0u8; BANNER_LEN];
    rd.read_exact(&mut b).await?;
    Ok(b)
}

/// The reading side: whole packets, checked, or an error saying why the bytes are not MOOS.
pub struct PacketReader {
    inner: FramedRead<OwnedReadHalf, CheckedPacketCodec>,
}

impl PacketReader {
    pub fn new(rd: OwnedReadHalf, max_packet_size: usize) -> Self {
        PacketReader {
            inner: FramedRead::new(rd, CheckedPacketCodec::new(max_packet_size)),
        }
    }

    /// Changes the largest packet accepted from now on (the handshake uses a small one).
    pub fn set_max_packet_size(&mut self, max: usize) {
        self.inner.decoder_mut().set_max_packet_size(max);
    }

    /// The next packet's bytes, checked by [`crate::wire::check_packet`], to be read in place;
    /// `Ok(None)` on a clean close between packets. Cancel-safe.
    pub async fn read_frame(&mut self) -> Result<Option<Bytes>, WireError> {
        self.inner.next().await.transpose()
    }

    /// The next packet decoded, each message detached (the handshake's name message).
    pub async fn read_packet(&mut self) -> Result<Option<Packet>, WireError> {
        match self.read_frame().await? {
            Some(f) => decode_packet_detached(f).map(Some),
            None => Ok(None),
        }
    }
}

/// The writing side: packets are queued into one buffer and written together.
pub struct PacketWriter {
    wr: OwnedWriteHalf,
    buf: BytesMut,
    max_packet_size: usize,
}

impl PacketWriter {
    pub fn new(wr: OwnedWriteHalf, max_packet_size: usize) -> Self {
        PacketWriter {
            wr,
            buf: BytesMut::with_capacity(16 * 1024),
            max_packet_size,
        }
    }

    /// Queues `messages` as one packet, or as several if one would exceed the maximum packet size.
    /// Returns the number of packets queued.
    pub fn queue<M: Borrow<Message>>(&mut self, messages: &[M]) -> usize {
        let buf = &mut self.buf;
        packet_runs(
            messages.len(),
            |i| messages[i].borrow().encoded_len(),
            self.max_packet_size,
            |run, len| {
                buf.reserve(len);
                encode_packet_into(messages[run].iter().map(Borrow::borrow), buf);
            },
        )
    }

    /// Queues `mail` as one packet, or as several if one would exceed the maximum packet size,
    /// each message copied as it is held. Returns the number of packets queued.
    pub fn queue_mail(&mut self, mail: &[Mail]) -> usize {
        let buf = &mut self.buf;
        packet_runs(
            mail.len(),
            |i| mail[i].wire().len(),
            self.max_packet_size,
            |run, len| {
                // the packet header (§3): total length, message count, the "compressed" byte 0
                buf.reserve(len);
                buf.put_i32_le(len as i32);
                buf.put_i32_le(run.len() as i32);
                buf.put_u8(0);
                for m in &mail[run] {
                    buf.put_slice(m.wire());
                }
            },
        )
    }

    /// Bytes waiting to be written.
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    /// Writes everything queued. Not cancel-safe: a cancelled flush leaves the stream unusable.
    pub async fn flush(&mut self) -> io::Result<()> {
        if !self.buf.is_empty() {
            self.wr.write_all(&self.buf).await?;
        }
        self.buf.clear();
        if self.buf.capacity() > KEEP_BUFFER {
            self.buf = BytesMut::with_capacity(16 * 1024);
        }
        Ok(())
    }

    /// Queues one packet and writes it.
    pub async fn send<M: Borrow<Message>>(&mut self, messages: &[M]) -> io::Result<()> {
        self.queue(messages);
        self.flush().await
    }

    /// Closes the sending direction (FIN).
    pub async fn shutdown(&mut self) -> io::Result<()> {
        self.wr.shutdown().await
    }
}

/// Splits `n` messages, the i-th `len(i)` bytes on the wire, into runs that each fit in one
/// packet of at most `max` bytes (a message too large for that alone gets a packet of its own),
/// and calls `emit(run, packet_len)` for each; no messages make one empty packet. Returns the
/// number of packets.
fn packet_runs(
    n: usize,
    len: impl Fn(usize) -> usize,
    max: usize,
    mut emit: impl FnMut(std::ops::Range<usize>, usize),
) -> usize {
    if n == 0 {
        emit(0..0, PACKET_HEADER_LEN);
        return 1;
    }
    let mut packets = 0;
    let mut start = 0;
    while start < n {
        let mut end = start;
        let mut bytes = PACKET_HEADER_LEN;
        while end < n {
            let m = len(end);
            if end > start && bytes + m > max {
                break;
            }
            bytes += m;
            end += 1;
        }
        emit(start..end, bytes);
        packets += 1;
        start = end;
    }
    packets
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runs(lens: &[usize], max: usize) -> Vec<(std::ops::Range<usize>, usize)> {
        let mut out = Vec::new();
        let n = packet_runs(lens.len(), |i| lens[i], max, |r, b| out.push((r, b)));
        assert_eq!(n, out.len());
        out
    }

    #[test]
    fn messages_are_split_into_packets_that_fit() {
        let h = PACKET_HEADER_LEN;
        assert_eq!(
            runs(&[], 100),
            vec![(0..0, h)],
            "no messages: one empty packet"
        );
        assert_eq!(
            runs(&[10, 10, 10], h + 20),
            vec![(0..2, h + 20), (2..3, h + 10)]
        );
        // a message larger than the limit alone still goes, in a packet of its own
        assert_eq!(
            runs(&[5, 500, 5], h + 20),
            vec![(0..1, h + 5), (1..2, h + 500), (2..3, h + 5)]
        );
    }
}
