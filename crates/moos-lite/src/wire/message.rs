//! One MOOS message (`CMOOSMsg`), PROTOCOL.md §2 and §4.

use bytes::{Buf, BufMut, Bytes};

use crate::wire::WireError;

/// Bytes of a message with every string empty: 2 int32 + 2 chars + 5 string lengths + 3 doubles.
pub const MESSAGE_OVERHEAD: usize = 4 + 4 + 1 + 1 + 5 * 4 + 3 * 8;

/// Message type code (PROTOCOL.md §4). Any byte round-trips; the known codes are constants.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct MsgType(pub u8);

impl MsgType {
    pub const NOTIFY: MsgType = MsgType(b'N');
    pub const REGISTER: MsgType = MsgType(b'R');
    pub const UNREGISTER: MsgType = MsgType(b'U');
    pub const WILDCARD_REGISTER: MsgType = MsgType(b'*');
    pub const WILDCARD_UNREGISTER: MsgType = MsgType(b'/');
    pub const NULL: MsgType = MsgType(b'.');
    pub const DATA: MsgType = MsgType(b'i');
    pub const WELCOME: MsgType = MsgType(b'W');
    pub const POISON: MsgType = MsgType(b'K');
    pub const SERVER_REQUEST: MsgType = MsgType(b'Q');
    pub const TIMING: MsgType = MsgType(b'T');
    pub const COMMAND: MsgType = MsgType(b'C');
    pub const ANONYMOUS: MsgType = MsgType(b'A');
    pub const NOT_SET: MsgType = MsgType(b'~');
    pub const TERMINATE_CONNECTION: MsgType = MsgType(b'^');

    /// The name core-moos gives this code, or `None` for an unknown byte.
    pub fn name(self) -> Option<&'static str> {
        Some(match self.0 {
            b'N' => "NOTIFY",
            b'R' => "REGISTER",
            b'U' => "UNREGISTER",
            b'*' => "WILDCARD_REGISTER",
            b'/' => "WILDCARD_UNREGISTER",
            b'.' => "NULL",
            b'i' => "DATA",
            b'W' => "WELCOME",
            b'K' => "POISON",
            b'Q' => "SERVER_REQUEST",
            b'T' => "TIMING",
            b'C' => "COMMAND",
            b'A' => "ANONYMOUS",
            b'~' => "NOT_SET",
            b'^' => "TERMINATE_CONNECTION",
            _ => return None,
        })
    }
}

impl std::fmt::Debug for MsgType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.name() {
            Some(n) => write!(f, "{n}"),
            None => write!(f, "MsgType({:#04x})", self.0),
        }
    }
}

/// Data type code: `D` double, `S` string, `B` binary, `~` not yet written (DB only).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct DataType(pub u8);

impl DataType {
    pub const DOUBLE: DataType = DataType(b'D');
    pub const STRING: DataType = DataType(b'S');
    pub const BINARY: DataType = DataType(b'B');
    pub const NOT_SET: DataType = DataType(b'~');

    pub fn as_char(self) -> char {
        self.0 as char
    }
}

impl std::fmt::Debug for DataType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            b'D' => write!(f, "DOUBLE"),
            b'S' => write!(f, "STRING"),
            b'B' => write!(f, "BINARY"),
            b'~' => write!(f, "NOT_SET"),
            x => write!(f, "DataType({x:#04x})"),
        }
    }
}

/// A message's payload, as its data type says to read it.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Double(f64),
    String(Bytes),
    Binary(Bytes),
}

impl Value {
    pub fn data_type(&self) -> DataType {
        match self {
            Value::Double(_) => DataType::DOUBLE,
            Value::String(_) => DataType::STRING,
            Value::Binary(_) => DataType::BINARY,
        }
    }
}

impl From<f64> for Value {
    fn from(v: f64) -> Self {
        Value::Double(v)
    }
}
impl From<&str> for Value {
    fn from(v: &str) -> Self {
        Value::String(Bytes::copy_from_slice(v.as_bytes()))
    }
}
impl From<String> for Value {
    fn from(v: String) -> Self {
        Value::String(Bytes::from(v))
    }
}

/// One MOOS message, every field as on the wire (PROTOCOL.md §2).
#[derive(Clone, PartialEq)]
pub struct Message {
    pub id: i32,
    pub msg_type: MsgType,
    pub data_type: DataType,
    pub src: Bytes,
    pub src_aux: Bytes,
    pub community: Bytes,
    pub key: Bytes,
    /// MOOSTime, seconds since the Unix epoch.
    pub time: f64,
    pub dval: f64,
    pub dval2: f64,
    /// String payload, or the binary payload when `data_type` is `B`.
    pub sval: Bytes,
}

impl std::fmt::Debug for Message {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = |b: &Bytes| String::from_utf8_lossy(b).into_owned();
        let mut d = f.debug_struct("Message");
        d.field("id", &self.id)
            .field("type", &self.msg_type)
            .field("data_type", &self.data_type)
            .field("key", &s(&self.key))
            .field("src", &s(&self.src));
        if !self.src_aux.is_empty() {
            d.field("src_aux", &s(&self.src_aux));
        }
        d.field("community", &s(&self.community))
            .field("time", &self.time)
            .field("dval", &self.dval)
            .field("dval2", &self.dval2);
        if self.data_type == DataType::BINARY {
            d.field("bval_len", &self.sval.len());
        } else {
            d.field("sval", &s(&self.sval));
        }
        d.finish()
    }
}

impl Default for Message {
    /// A default `CMOOSMsg`: id, time, dval and dval2 -1, everything else empty, type NULL/double.
    fn default() -> Self {
        Message {
            id: -1,
            msg_type: MsgType::NULL,
            data_type: DataType::DOUBLE,
            src: Bytes::new(),
            src_aux: Bytes::new(),
            community: Bytes::new(),
            key: Bytes::new(),
            time: -1.0,
            dval: -1.0,
            dval2: -1.0,
            sval: Bytes::new(),
        }
    }
}

impl Message {
    /// A message of the given type and key; the rest as in [`Message::default`].
    pub fn new(msg_type: MsgType, key: impl Into<Bytes>) -> Self {
        Message {
            msg_type,
            key: key.into(),
            ..Default::default()
        }
    }

    /// A NOTIFY carrying `value` (a double keeps sval empty, a string keeps dval = -1).
    pub fn notify(key: impl Into<Bytes>, value: impl Into<Value>, time: f64) -> Self {
        let mut m = Message {
            time,
            ..Message::new(MsgType::NOTIFY, key)
        };
        m.set_value(value.into());
        m
    }

    /// Sets the payload and the data type to match it.
    pub fn set_value(&mut self, value: Value) {
        self.data_type = value.data_type();
        match value {
            Value::Double(v) => {
                self.dval = v;
                self.sval = Bytes::new();
            }
            Value::String(b) | Value::Binary(b) => {
                self.dval = -1.0;
                self.sval = b;
            }
        }
    }

    /// The payload as its data type says; `None` for a type that carries no value.
    pub fn value(&self) -> Option<Value> {
        match self.data_type {
            DataType::DOUBLE => Some(Value::Double(self.dval)),
            DataType::STRING => Some(Value::String(self.sval.clone())),
            DataType::BINARY => Some(Value::Binary(self.sval.clone())),
            _ => None,
        }
    }

    pub fn is_double(&self) -> bool {
        self.data_type == DataType::DOUBLE
    }

    /// The key as text (lossy for non-UTF-8 bytes).
    pub fn key_str(&self) -> std::borrow::Cow<'_, str> {
        String::from_utf8_lossy(&self.key)
    }

    /// The source as text (lossy for non-UTF-8 bytes).
    pub fn src_str(&self) -> std::borrow::Cow<'_, str> {
        String::from_utf8_lossy(&self.src)
    }

    /// The string payload as text (lossy for non-UTF-8 bytes).
    pub fn sval_str(&self) -> std::borrow::Cow<'_, str> {
        String::from_utf8_lossy(&self.sval)
    }

    /// Copies the variable-length fields (key, source, source aux, community, payload) into one
    /// buffer of their own. A decoded message's fields are slices of the packet it came in, so
    /// without this, holding one small message keeps its whole packet in memory.
    pub fn detach(&mut self) {
        let mut buf = bytes::BytesMut::with_capacity(
            self.key.len()
                + self.src.len()
                + self.src_aux.len()
                + self.community.len()
                + self.sval.len(),
        );
        let fields = [
            &mut self.key,
            &mut self.src,
            &mut self.src_aux,
            &mut self.community,
            &mut self.sval,
        ];
        for f in &fields {
            buf.extend_from_slice(f);
        }
        let mut all = buf.freeze();
        for f in fields {
            *f = all.split_to(f.len());
        }
    }

    /// Bytes this message takes on the wire (its length field).
    pub fn encoded_len(&self) -> usize {
        MESSAGE_OVERHEAD
            + self.src.len()
            + self.src_aux.len()
            + self.community.len()
            + self.key.len()
            + self.sval.len()
    }

    /// Appends the message in wire order (`CMOOSMsg::Serialize`).
    pub fn encode(&self, dst: &mut impl BufMut) {
        dst.put_i32_le(self.encoded_len() as i32);
        dst.put_i32_le(self.id);
        dst.put_u8(self.msg_type.0);
        dst.put_u8(self.data_type.0);
        for s in [&self.src, &self.src_aux, &self.community, &self.key] {
            dst.put_i32_le(s.len() as i32);
            dst.put_slice(s);
        }
        dst.put_f64_le(self.time);
        dst.put_f64_le(self.dval);
        dst.put_f64_le(self.dval2);
        dst.put_i32_le(self.sval.len() as i32);
        dst.put_slice(&self.sval);
    }

    /// Decodes one message as [`Message::decode`] does, but into a buffer of its own: the
    /// message's wire bytes are copied out of `src` at once and its fields are slices of that
    /// copy, so the message keeps no larger buffer alive ([`Message::detach`] in one step: one
    /// copy of contiguous bytes instead of five, and no reference into the packet per field).
    /// Accepts and refuses exactly what `decode` does, with the same errors.
    pub fn decode_detached(src: &mut Bytes, index: usize) -> Result<Message, WireError> {
        if let Some((v, n)) = crate::wire::MessageView::parse(src) {
            let m = v.to_message();
            src.advance(n);
            return Ok(m);
        }
        // a length that does not frame a message: `decode` names what is wrong
        let mut m = Message::decode(src, index)?;
        m.detach();
        Ok(m)
    }

    /// Reads one message from the front of `src`, which it advances. String fields are
    /// zero-copy slices of `src`. `index` is only used in errors. Every read is checked
    /// against the bytes left, and the length field must equal the bytes the fields took.
    pub fn decode(src: &mut Bytes, index: usize) -> Result<Message, WireError> {
        let start_len = src.len();
        let need = |src: &Bytes, n: usize, field: &'static str| {
            if src.len() < n {
                Err(WireError::Truncated { index, field })
            } else {
                Ok(())
            }
        };
        need(src, 10, "header")?;
        let declared = src.get_i32_le();
        let id = src.get_i32_le();
        let msg_type = MsgType(src.get_u8());
        let data_type = DataType(src.get_u8());
        let string = |src: &mut Bytes, field: &'static str| -> Result<Bytes, WireError> {
            need(src, 4, field)?;
            let n = src.get_i32_le();
            if n < 0 {
                return Err(WireError::Truncated { index, field });
            }
            need(src, n as usize, field)?;
            Ok(src.split_to(n as usize))
        };
        let src_f = string(src, "src")?;
        let src_aux = string(src, "src_aux")?;
        let community = string(src, "community")?;
        let key = string(src, "key")?;
        need(src, 24, "time/dval/dval2")?;
        let time = src.get_f64_le();
        let dval = src.get_f64_le();
        let dval2 = src.get_f64_le();
        let sval = string(src, "sval")?;
        let actual = start_len - src.len();
        if declared as i64 != actual as i64 {
            return Err(WireError::MessageLength {
                index,
                declared: declared as i64,
                actual,
            });
        }
        Ok(Message {
            id,
            msg_type,
            data_type,
            src: src_f,
            src_aux,
            community,
            key,
            time,
            dval,
            dval2,
            sval,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_message_is_54_bytes() {
        let m = Message::default();
        let mut b = Vec::new();
        m.encode(&mut b);
        assert_eq!(b.len(), 54);
        assert_eq!(m.encoded_len(), 54);
        let mut bytes = Bytes::from(b);
        assert_eq!(Message::decode(&mut bytes, 0).unwrap(), m);
        assert!(bytes.is_empty());
    }

    #[test]
    fn notify_sets_type_and_value() {
        let d = Message::notify("NAV_X", 3.5, 10.0);
        assert_eq!(d.data_type, DataType::DOUBLE);
        assert_eq!(d.value(), Some(Value::Double(3.5)));
        assert!(d.sval.is_empty());
        let s = Message::notify("S", "hi", 10.0);
        assert_eq!(s.data_type, DataType::STRING);
        assert_eq!(s.dval, -1.0);
        let b = Message::notify("B", Value::Binary(Bytes::from_static(&[0, 1, 255])), 1.0);
        assert_eq!(b.data_type, DataType::BINARY);
        assert_eq!(b.sval.as_ref(), &[0, 1, 255]);
    }

    #[test]
    fn truncated_string_is_an_error() {
        let m = Message::notify("NAV_X", "hello", 1.0);
        let mut b = Vec::new();
        m.encode(&mut b);
        for cut in 0..b.len() {
            let mut bytes = Bytes::copy_from_slice(&b[..cut]);
            assert!(Message::decode(&mut bytes, 0).is_err(), "cut at {cut}");
        }
    }

    #[test]
    fn negative_string_length_is_an_error() {
        let m = Message::notify("K", "v", 1.0);
        let mut b = Vec::new();
        m.encode(&mut b);
        // src length lives at offset 10
        b[10..14].copy_from_slice(&(-5i32).to_le_bytes());
        assert!(Message::decode(&mut Bytes::from(b), 0).is_err());
    }

    #[test]
    fn wrong_length_field_is_an_error() {
        let m = Message::notify("K", "v", 1.0);
        let mut b = Vec::new();
        m.encode(&mut b);
        b[0..4].copy_from_slice(&100i32.to_le_bytes());
        assert!(matches!(
            Message::decode(&mut Bytes::from(b), 0),
            Err(WireError::MessageLength { .. })
        ));
    }

    #[test]
    fn a_detached_message_keeps_its_values_and_not_its_packet() {
        let mut m = Message::notify(Bytes::from_static(b"NAV_X"), "some text", 12.5);
        m.src = Bytes::from_static(b"uSimAUV");
        m.src_aux = Bytes::from_static(b"aux");
        m.community = Bytes::from_static(b"auv1");
        let mut packet = bytes::BytesMut::new();
        m.encode(&mut packet);
        packet.extend_from_slice(&[0u8; 4096]); // the rest of a big packet
        let packet = packet.freeze();
        let (start, end) = (
            packet.as_ptr() as usize,
            packet.as_ptr() as usize + packet.len(),
        );
        let mut d = Message::decode(&mut packet.clone(), 0).expect("decodes");
        let inside = |b: &Bytes| (start..end).contains(&(b.as_ptr() as usize));
        assert!(inside(&d.key), "decoding slices the packet");
        d.detach();
        assert_eq!(d, m);
        for f in [&d.key, &d.src, &d.src_aux, &d.community, &d.sval] {
            assert!(f.is_empty() || !inside(f));
        }
    }

    #[test]
    fn a_message_decoded_detached_is_the_same_message_outside_its_packet() {
        let mut m = Message::notify(Bytes::from_static(b"NAV_X"), "some text", 12.5);
        m.src = Bytes::from_static(b"uSimAUV");
        m.community = Bytes::from_static(b"auv1");
        let mut packet = bytes::BytesMut::new();
        m.encode(&mut packet);
        let one = packet.len();
        m.encode(&mut packet);
        let packet = packet.freeze();
        let (start, end) = (
            packet.as_ptr() as usize,
            packet.as_ptr() as usize + packet.len(),
        );
        let inside = |b: &Bytes| (start..end).contains(&(b.as_ptr() as usize));
        let mut rest = packet.clone();
        let d = Message::decode_detached(&mut rest, 0).expect("decodes");
        assert_eq!(d, m);
        assert_eq!(rest.len(), packet.len() - one, "exactly one message taken");
        for f in [&d.key, &d.src, &d.src_aux, &d.community, &d.sval] {
            assert!(f.is_empty() || !inside(f));
        }
        // what plain decoding refuses, detached decoding refuses with the same error
        let mut short = packet.slice(..one - 1);
        let plain = Message::decode(&mut short.clone(), 0)
            .unwrap_err()
            .to_string();
        let detached = Message::decode_detached(&mut short, 0)
            .unwrap_err()
            .to_string();
        assert_eq!(plain, detached);
    }
}
