//! A raw MOOS peer for server tests: bytes and packets over a real loopback socket, nothing
//! hidden (no client library between the test and the wire).
#![allow(dead_code)]

use std::net::SocketAddr;
use std::time::Duration;

use bytes::{Bytes, BytesMut};
use moos_lite::server::{Server, ServerConfig, ServerHandle};
use moos_lite::wire::{
    DataType, Message, MsgType, Packet, PacketCodec, banner_bytes, encode_packet,
};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::time::timeout;
use tokio_util::codec::Decoder;

pub async fn server(cfg: ServerConfig) -> ServerHandle {
    let cfg = ServerConfig {
        bind: "127.0.0.1:0".parse().unwrap(),
        ..cfg
    };
    Server::bind(cfg).await.unwrap().spawn()
}

pub struct Raw {
    pub stream: TcpStream,
    buf: BytesMut,
    codec: PacketCodec,
}

/// What a read ended with.
#[derive(Debug)]
pub enum Got {
    Packet(Packet),
    Closed,
    Nothing,
}

impl Raw {
    pub async fn connect(addr: SocketAddr) -> Raw {
        let stream = TcpStream::connect(addr).await.unwrap();
        stream.set_nodelay(true).unwrap();
        Raw {
            stream,
            buf: BytesMut::new(),
            codec: PacketCodec::default(),
        }
    }

    /// Connects from a chosen local address (any of 127.0.0.0/8 is loopback on Linux).
    #[allow(dead_code)] // not every test binary uses every helper
    pub async fn connect_from(addr: SocketAddr, from: std::net::IpAddr) -> Raw {
        let socket = tokio::net::TcpSocket::new_v4().unwrap();
        socket.bind(SocketAddr::new(from, 0)).unwrap();
        let stream = socket.connect(addr).await.unwrap();
        stream.set_nodelay(true).unwrap();
        Raw {
            stream,
            buf: BytesMut::new(),
            codec: PacketCodec::default(),
        }
    }

    /// Banner + name message; returns the peer and the server's first reply (WELCOME or POISON).
    pub async fn join(addr: SocketAddr, name: &str, asynchronous: bool) -> (Raw, Message) {
        let mut r = Raw::connect(addr).await;
        r.send_bytes(&banner_bytes()).await;
        let mut hello = Message::new(
            MsgType::DATA,
            if asynchronous { "asynchronous" } else { "" },
        );
        hello.data_type = DataType::STRING;
        hello.sval = Bytes::copy_from_slice(name.as_bytes());
        hello.time = moos_lite::server::moos_time(1.0);
        r.send(&[hello]).await;
        match r.recv(Duration::from_secs(5)).await {
            Got::Packet(p) => {
                let m = p.messages.into_iter().next().unwrap();
                (r, m)
            }
            other => panic!("no handshake reply for {name}: {other:?}"),
        }
    }

    pub async fn send_bytes(&mut self, b: &[u8]) {
        self.stream.write_all(b).await.unwrap();
    }

    /// Like `send_bytes` but the server may already have closed.
    pub async fn try_send_bytes(&mut self, b: &[u8]) {
        let _ = self.stream.write_all(b).await;
    }

    pub async fn send(&mut self, msgs: &[Message]) {
        let b = encode_packet(msgs.iter());
        self.send_bytes(&b).await;
    }

    /// The next packet, EOF, or nothing within `limit`.
    pub async fn recv(&mut self, limit: Duration) -> Got {
        let deadline = tokio::time::Instant::now() + limit;
        loop {
            match self.codec.decode(&mut self.buf) {
                Ok(Some(p)) => return Got::Packet(p),
                Ok(None) => {}
                Err(e) => panic!("server sent bad bytes: {e}"),
            }
            let mut chunk = [0u8; 64 * 1024];
            let left = deadline.saturating_duration_since(tokio::time::Instant::now());
            match timeout(left, self.stream.read(&mut chunk)).await {
                Err(_) => return Got::Nothing,
                Ok(Ok(0)) | Ok(Err(_)) => return Got::Closed,
                Ok(Ok(n)) => self.buf.extend_from_slice(&chunk[..n]),
            }
        }
    }

    pub async fn expect_packet(&mut self) -> Packet {
        match self.recv(Duration::from_secs(5)).await {
            Got::Packet(p) => p,
            other => panic!("expected a packet, got {other:?}"),
        }
    }

    /// True if the server closes the connection within `limit`, having sent nothing more.
    pub async fn closed_without_reply(&mut self, limit: Duration) -> bool {
        matches!(self.recv(limit).await, Got::Closed)
    }

    /// A sync poll: one NULL, the reply must be NULL-first.
    pub async fn poll(&mut self) -> Packet {
        let null = Message {
            src: Bytes::from_static(b"poller"),
            ..Message::default()
        };
        self.send(&[null]).await;
        let p = self.expect_packet().await;
        assert_eq!(p.messages[0].msg_type, MsgType::NULL);
        p
    }
}

pub fn register(key: &str, interval: f64) -> Message {
    let mut m = Message::new(MsgType::REGISTER, Bytes::copy_from_slice(key.as_bytes()));
    m.dval = interval;
    m
}

pub fn timing() -> Message {
    let mut m = Message::new(MsgType::TIMING, "_async_timing");
    m.time = moos_lite::server::moos_time(1.0);
    m.dval = 0.0;
    m
}
