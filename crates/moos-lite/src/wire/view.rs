//! A message read in place (PROTOCOL.md §1): its fields borrowed from the bytes it arrived in, so
//! that reading it costs no allocation and no reference count. The server reads every packet so
//! and copies out only what it keeps.

use bytes::{BufMut, Bytes, BytesMut};

use crate::wire::{DataType, MESSAGE_OVERHEAD, Message, MsgType};

/// One message's fields, borrowed from its wire bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MessageView<'a> {
    pub id: i32,
    pub msg_type: MsgType,
    pub data_type: DataType,
    pub src: &'a [u8],
    pub src_aux: &'a [u8],
    pub community: &'a [u8],
    pub key: &'a [u8],
    pub time: f64,
    pub dval: f64,
    pub dval2: f64,
    pub sval: &'a [u8],
}

impl<'a> MessageView<'a> {
    /// The message at the start of `b` and the bytes it takes, if `b` starts with a whole message
    /// whose length field agrees with its contents: exactly what [`Message::decode`] accepts
    /// (which, given the same bytes, says what is wrong with them).
    pub fn parse(b: &'a [u8]) -> Option<(MessageView<'a>, usize)> {
        let i32_at = |at: usize| -> Option<i32> {
            Some(i32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
        };
        let f64_at = |at: usize| -> Option<f64> {
            Some(f64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
        };
        let declared = usize::try_from(i32_at(0)?).ok()?;
        let id = i32_at(4)?;
        let (msg_type, data_type) = (MsgType(*b.get(8)?), DataType(*b.get(9)?));
        let mut at = 10;
        let field = |at: &mut usize| -> Option<&'a [u8]> {
            let n = usize::try_from(i32_at(*at)?).ok()?;
            let start = *at + 4;
            *at = start.checked_add(n)?;
            b.get(start..*at)
        };
        let src = field(&mut at)?;
        let src_aux = field(&mut at)?;
        let community = field(&mut at)?;
        let key = field(&mut at)?;
        let (time, dval, dval2) = (f64_at(at)?, f64_at(at + 8)?, f64_at(at + 16)?);
        at += 24;
        let sval = field(&mut at)?;
        if at != declared {
            return None;
        }
        let v = MessageView {
            id,
            msg_type,
            data_type,
            src,
            src_aux,
            community,
            key,
            time,
            dval,
            dval2,
            sval,
        };
        Some((v, declared))
    }

    /// Bytes of the message on the wire, with `community` in place of its own if given.
    pub fn encoded_len_with(&self, community: Option<&[u8]>) -> usize {
        MESSAGE_OVERHEAD
            + self.src.len()
            + self.src_aux.len()
            + community.unwrap_or(self.community).len()
            + self.key.len()
            + self.sval.len()
    }

    /// Appends the message in wire order (`CMOOSMsg::Serialize`), with `community` in place of
    /// its own if given.
    pub fn encode_with(&self, community: Option<&[u8]>, dst: &mut impl BufMut) {
        let community = community.unwrap_or(self.community);
        dst.put_i32_le(self.encoded_len_with(Some(community)) as i32);
        dst.put_i32_le(self.id);
        dst.put_u8(self.msg_type.0);
        dst.put_u8(self.data_type.0);
        for s in [self.src, self.src_aux, community, self.key] {
            dst.put_i32_le(s.len() as i32);
            dst.put_slice(s);
        }
        dst.put_f64_le(self.time);
        dst.put_f64_le(self.dval);
        dst.put_f64_le(self.dval2);
        dst.put_i32_le(self.sval.len() as i32);
        dst.put_slice(self.sval);
    }

    /// The message owned, its five fields copied into one buffer of its own (see
    /// [`Message::detach`]). The fields are cut from the copy with `BytesMut::split_to`, which
    /// shares it without a compare-and-swap; an empty field refers to no buffer at all.
    pub fn to_message(&self) -> Message {
        let fields = [self.src, self.src_aux, self.community, self.key, self.sval];
        let mut buf = BytesMut::with_capacity(fields.iter().map(|f| f.len()).sum());
        for f in fields {
            buf.extend_from_slice(f);
        }
        let mut take = |n: usize| {
            if n == 0 {
                Bytes::new()
            } else {
                buf.split_to(n).freeze()
            }
        };
        let src = take(self.src.len());
        let src_aux = take(self.src_aux.len());
        let community = take(self.community.len());
        let key = take(self.key.len());
        let sval = take(self.sval.len());
        Message {
            id: self.id,
            msg_type: self.msg_type,
            data_type: self.data_type,
            src,
            src_aux,
            community,
            key,
            time: self.time,
            dval: self.dval,
            dval2: self.dval2,
            sval,
        }
    }
}

impl Message {
    /// The message's fields borrowed.
    pub fn view(&self) -> MessageView<'_> {
        MessageView {
            id: self.id,
            msg_type: self.msg_type,
            data_type: self.data_type,
            src: &self.src,
            src_aux: &self.src_aux,
            community: &self.community,
            key: &self.key,
            time: self.time,
            dval: self.dval,
            dval2: self.dval2,
            sval: &self.sval,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Message {
        let mut m = Message::notify(bytes::Bytes::from_static(b"NAV_X"), 12.5, 1797162190.25);
        m.id = 7;
        m.src = Bytes::from_static(b"uSimAUV");
        m.community = Bytes::from_static(b"auv1");
        m
    }

    #[test]
    fn a_view_reads_what_decode_reads_and_re_encodes_the_same_bytes() {
        let m = sample();
        let mut wire = Vec::new();
        m.encode(&mut wire);
        wire.extend_from_slice(b"next message");
        let (v, n) = MessageView::parse(&wire).expect("whole message");
        assert_eq!(n, m.encoded_len());
        assert_eq!(v.to_message(), m);
        let mut again = Vec::new();
        v.encode_with(None, &mut again);
        assert_eq!(again, wire[..n]);
        // with another community, as the DB fills an empty one
        let mut filled = Vec::new();
        v.encode_with(Some(b"#2"), &mut filled);
        assert_eq!(filled.len(), v.encoded_len_with(Some(b"#2")));
        let mut expect = m.clone();
        expect.community = Bytes::from_static(b"#2");
        assert_eq!(MessageView::parse(&filled).unwrap().0.to_message(), expect);
    }

    #[test]
    fn a_view_refuses_a_short_or_inconsistent_message() {
        let mut wire = Vec::new();
        sample().encode(&mut wire);
        for cut in 0..wire.len() {
            assert!(MessageView::parse(&wire[..cut]).is_none(), "cut at {cut}");
        }
        wire[0] = wire[0].wrapping_add(1); // length field one more than the contents
        assert!(MessageView::parse(&wire).is_none());
    }
}
