//! What the DB holds and sends: a message encoded once, in wire order, in one allocation shared
//! by every subscriber's outbox and the variable it was written to. Forwarding a write costs one
//! copy of its bytes, a count per holder, and a copy into each writer's buffer.

use std::sync::Arc;

use crate::wire::{Message, MessageView};

/// A scratch buffer larger than this is given back after use.
const SCRATCH_KEPT: usize = 64 * 1024;

/// One message as the DB holds it (see the module).
#[derive(Clone, PartialEq)]
pub struct Mail(Arc<[u8]>);

impl Mail {
    /// Encodes `m`.
    pub fn new(m: &Message) -> Mail {
        let mut b = Vec::with_capacity(m.encoded_len());
        m.encode(&mut b);
        Mail(Arc::from(b))
    }

    /// The message `v`, with `community` in place of its own if given. `wire`, if given, is the
    /// encoding `v` was read from: with no community to fill, it is copied as it is. Otherwise
    /// `v` is encoded in `scratch` first, so that the mail is still one allocation.
    pub fn from_view(
        v: &MessageView<'_>,
        wire: Option<&[u8]>,
        community: Option<&[u8]>,
        scratch: &mut Vec<u8>,
    ) -> Mail {
        match (wire, community) {
            (Some(w), None) => {
                debug_assert_eq!(w.len(), v.encoded_len_with(None));
                Mail(Arc::from(w))
            }
            _ => {
                scratch.clear();
                v.encode_with(community, scratch);
                let m = Mail(Arc::from(&scratch[..]));
                if scratch.capacity() > SCRATCH_KEPT {
                    *scratch = Vec::new();
                }
                m
            }
        }
    }

    /// The message's wire bytes.
    pub fn wire(&self) -> &[u8] {
        &self.0
    }

    /// The message read in place.
    pub fn view(&self) -> MessageView<'_> {
        MessageView::parse(&self.0)
            .expect("a Mail holds one whole message")
            .0
    }

    /// The message owned (its fields copied out).
    pub fn to_message(&self) -> Message {
        self.view().to_message()
    }
}

impl std::fmt::Debug for Mail {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.to_message().fmt(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mail_holds_the_message_byte_for_byte() {
        let mut m = Message::notify("DEPTH", 12.5, 1797162190.25);
        m.src = bytes::Bytes::from_static(b"uSimAUV");
        let mail = Mail::new(&m);
        let mut wire = Vec::new();
        m.encode(&mut wire);
        assert_eq!(mail.wire(), &wire[..]);
        assert_eq!(mail.to_message(), m);
        let v = mail.view();
        let mut scratch = Vec::new();
        assert_eq!(
            Mail::from_view(&v, Some(mail.wire()), None, &mut scratch),
            mail
        );
        assert_eq!(Mail::from_view(&m.view(), None, None, &mut scratch), mail);
        let filled = Mail::from_view(&v, Some(mail.wire()), Some(b"#1"), &mut scratch);
        assert_eq!(filled.view().community, b"#1");
        assert_eq!(filled.view().key, b"DEPTH");
    }
}
