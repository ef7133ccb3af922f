//! The MOOS V10 wire format: messages, packets and the protocol banner.
//!
//! Pure bytes <-> values; no sockets here. The layout follows `shared/moos-wire/PROTOCOL.md`
//! sections 1–5. Strings on the wire are opaque bytes, so every string field is a [`Bytes`]
//! (zero-copy slices of the received packet).
//!
//! [`Bytes`]: bytes::Bytes

mod banner;
mod codec;
mod error;
mod message;
mod packet;
mod view;

pub use banner::{BANNER_LEN, PROTOCOL_STRING, banner_bytes, check_banner};
pub use codec::{CheckedPacketCodec, DEFAULT_MAX_PACKET_SIZE, PacketCodec};
pub use error::WireError;
pub use message::{DataType, MESSAGE_OVERHEAD, Message, MsgType, Value};
pub use packet::{
    PACKET_HEADER_LEN, Packet, check_packet, decode_packet, decode_packet_detached, encode_packet,
    encode_packet_into, packet_views,
};
pub use view::MessageView;
