//! The map page's HTTP server: `GET /` (the page, self-contained), `GET /config.json` (where
//! the WebSocket is, what may be posted). The request parser is pure, bounded and typed; the
//! server answers one request per connection and closes it, with a limit on connections and
//! on the time a client may take to send its request.

use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpListener;
use tokio::sync::Semaphore;

/// The longest request head read.
pub const MAX_REQUEST: usize = 8 * 1024;
/// Connections served at once; more wait in the accept queue.
pub const MAX_CONNECTIONS: usize = 32;
/// How long a client may take to send its request.
pub const REQUEST_TIMEOUT: Duration = Duration::from_secs(5);

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// `GET` or `HEAD`.
    pub head_only: bool,
    /// The path, without the query.
    pub path: String,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HttpError {
    /// The head has not all arrived yet.
    #[error("incomplete request")]
    Incomplete,
    #[error("request head over {MAX_REQUEST} bytes")]
    TooLarge,
    #[error("bad request line")]
    BadRequestLine,
    #[error("method {0} (GET or HEAD)")]
    Method(String),
}

/// Reads a request head from the bytes received so far.
pub fn parse_request(buf: &[u8]) -> Result<Request, HttpError> {
    let end = buf.windows(4).position(|w| w == b"\r\n\r\n");
    let Some(end) = end else {
        return Err(if buf.len() >= MAX_REQUEST {
            HttpError::TooLarge
        } else {
            HttpError::Incomplete
        });
    };
    if end + 4 > MAX_REQUEST {
        return Err(HttpError::TooLarge);
    }
    let head = std::str::from_utf8(&buf[..end]).map_err(|_| HttpError::BadRequestLine)?;
    let line = head.split("\r\n").next().unwrap_or("");
    let mut parts = line.split(' ');
    let (Some(method), Some(target), Some(version), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(HttpError::BadRequestLine);
    };
    if !version.starts_with("HTTP/1.") || !target.starts_with('/') {
        return Err(HttpError::BadRequestLine);
    }
    let head_only = match method {
        "GET" => false,
        "HEAD" => true,
        m => return Err(HttpError::Method(m.chars().take(16).collect())),
    };
    let path = target.split(['?', '#']).next().unwrap_or("/").to_string();
    Ok(Request { head_only, path })
}

/// One response, with `Connection: close`.
pub fn response(status: &str, content_type: &str, body: &[u8], head_only: bool) -> Vec<u8> {
    let mut r = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    )
    .into_bytes();
    if !head_only {
        r.extend_from_slice(body);
    }
    r
}

/// What the server serves.
pub struct Pages {
    pub index_html: String,
    pub config_json: String,
}

impl Pages {
    pub fn answer(&self, req: &Request) -> Vec<u8> {
        match req.path.as_str() {
            "/" | "/index.html" => response(
                "200 OK",
                "text/html; charset=utf-8",
                self.index_html.as_bytes(),
                req.head_only,
            ),
            "/config.json" => response(
                "200 OK",
                "application/json",
                self.config_json.as_bytes(),
                req.head_only,
            ),
            _ => response("404 Not Found", "text/plain", b"not found\n", req.head_only),
        }
    }
}

/// Serves until the listener fails or the task is dropped.
pub async fn serve(listener: TcpListener, pages: Arc<Pages>) {
    let limit = Arc::new(Semaphore::new(MAX_CONNECTIONS));
    loop {
        let Ok(permit) = limit.clone().acquire_owned().await else {
            return;
        };
        let (mut sock, peer) = match listener.accept().await {
            Ok(s) => s,
            Err(e) => {
                tracing::warn!("map page: accept: {e}");
                tokio::time::sleep(Duration::from_millis(100)).await;
                continue;
            }
        };
        let pages = pages.clone();
        tokio::spawn(async move {
            let _permit = permit;
            let mut buf = Vec::with_capacity(1024);
            let mut chunk = [0u8; 2048];
            let req = tokio::time::timeout(REQUEST_TIMEOUT, async {
                loop {
                    match parse_request(&buf) {
                        Err(HttpError::Incomplete) => {}
                        other => return other,
                    }
                    match sock.read(&mut chunk).await {
                        Ok(0) | Err(_) => return Err(HttpError::Incomplete),
                        Ok(n) => buf.extend_from_slice(&chunk[..n.min(MAX_REQUEST)]),
                    }
                }
            })
            .await;
            let reply = match req {
                Ok(Ok(r)) => pages.answer(&r),
                Ok(Err(HttpError::Incomplete)) | Err(_) => return,
                Ok(Err(e)) => {
                    tracing::info!("map page: {peer}: {e}");
                    let status = match e {
                        HttpError::Method(_) => "405 Method Not Allowed",
                        HttpError::TooLarge => "431 Request Header Fields Too Large",
                        _ => "400 Bad Request",
                    };
                    response(status, "text/plain", format!("{e}\n").as_bytes(), false)
                }
            };
            let _ = sock.write_all(&reply).await;
            let _ = sock.shutdown().await;
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn requests() {
        assert_eq!(
            parse_request(b"GET /?x=1 HTTP/1.1\r\nHost: a\r\n\r\n"),
            Ok(Request {
                head_only: false,
                path: "/".into()
            })
        );
        assert_eq!(
            parse_request(b"HEAD /config.json HTTP/1.0\r\n\r\n")
                .unwrap()
                .path,
            "/config.json"
        );
        assert_eq!(
            parse_request(b"GET / HTTP/1.1\r\nHost"),
            Err(HttpError::Incomplete)
        );
        assert_eq!(
            parse_request(b"POST / HTTP/1.1\r\n\r\n"),
            Err(HttpError::Method("POST".into()))
        );
        assert_eq!(
            parse_request(b"GET  / HTTP/1.1\r\n\r\n"),
            Err(HttpError::BadRequestLine)
        );
        assert_eq!(
            parse_request(b"GET x HTTP/1.1\r\n\r\n"),
            Err(HttpError::BadRequestLine)
        );
        assert_eq!(
            parse_request(&vec![b'a'; MAX_REQUEST]),
            Err(HttpError::TooLarge)
        );
    }

    proptest! {
        #[test]
        fn any_bytes_parse_or_fail_cleanly(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = parse_request(&bytes);
        }
    }

    #[tokio::test]
    async fn serves_the_page_and_refuses_others_on_loopback() {
        let l = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = l.local_addr().unwrap();
        let pages = Arc::new(Pages {
            index_html: "<html>map</html>".into(),
            config_json: "{}".into(),
        });
        tokio::spawn(serve(l, pages));
        let get = |req: &'static [u8]| async move {
            let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
            s.write_all(req).await.unwrap();
            let mut out = String::new();
            s.read_to_string(&mut out).await.unwrap();
            out
        };
        let r = get(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n").await;
        assert!(
            r.starts_with("HTTP/1.1 200 OK\r\n") && r.ends_with("<html>map</html>"),
            "{r}"
        );
        assert!(
            get(b"GET /nothing HTTP/1.1\r\n\r\n")
                .await
                .starts_with("HTTP/1.1 404")
        );
        assert!(
            get(b"DELETE / HTTP/1.1\r\n\r\n")
                .await
                .starts_with("HTTP/1.1 405")
        );
        // a client that sends half a request and goes quiet holds one slot only until the
        // timeout; the others are served meanwhile
        let _idle = tokio::net::TcpStream::connect(addr).await.unwrap();
        assert!(
            get(b"GET /config.json HTTP/1.1\r\n\r\n")
                .await
                .ends_with("{}")
        );
    }
}
