//! Lines out of a byte stream of any chunking, in bounded memory.

use crate::error::SentenceError;
use crate::frame::MAX_LINE_LEN;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Collecting,
    /// Inside a line already longer than [`MAX_LINE_LEN`]: its bytes are counted, not kept.
    Skipping {
        len: usize,
    },
}

/// Splits a serial byte stream into lines, whatever chunks the bytes arrive in, holding at
/// most [`MAX_LINE_LEN`] bytes.
///
/// - A line ends at `\r` or `\n`; `\r\n`, `\n\r`, and empty lines between them are nothing.
///   The line end is not part of the line.
/// - A `$` always starts a new line: whatever came before it on the same line (noise after a
///   reconnect, the tail of a sentence cut short) is dropped and counted in
///   [`LineReader::noise_bytes`]. A line with no `$` at all (debug text) is returned as it
///   came, and [`parse`](crate::parse) says [`SentenceError::NoLeadingDollar`].
/// - A line longer than [`MAX_LINE_LEN`] is not buffered: its bytes are skipped up to the next
///   line end (a `$` inside it does not end it), and then it is returned as
///   [`SentenceError::LineTooLong`] with its full length.
///
/// ```
/// let mut reader = iver2::LineReader::new();
/// let mut input: &[u8] = b"garbage$OMSTOP,0*06\r\n$C82.8P-3.8";
/// let line = reader.next_line(&mut input).unwrap().unwrap();
/// assert_eq!(line, b"$OMSTOP,0*06");
/// assert!(reader.next_line(&mut input).is_none()); // the compass line waits for its end
/// let mut input: &[u8] = b"9R-2.63T20.3D3.2*78\r\n";
/// let line = reader.next_line(&mut input).unwrap().unwrap();
/// assert_eq!(line, b"$C82.8P-3.89R-2.63T20.3D3.2*78");
/// assert_eq!(reader.noise_bytes(), 7);
/// ```
#[derive(Debug, Clone)]
pub struct LineReader {
    buf: Vec<u8>,
    state: State,
    /// `buf` holds a line already returned: cleared at the next call.
    returned: bool,
    noise: u64,
}

impl Default for LineReader {
    fn default() -> Self {
        Self::new()
    }
}

impl LineReader {
    pub fn new() -> Self {
        LineReader {
            buf: Vec::with_capacity(MAX_LINE_LEN),
            state: State::Collecting,
            returned: false,
            noise: 0,
        }
    }

    /// Takes bytes from the front of `input` until a line is complete and returns it, with
    /// `input` left at the byte after its line end. `None` when `input` is used up without
    /// completing a line (its bytes are kept for the next call, up to the bound). Call it
    /// again until `None` for each chunk received.
    pub fn next_line<'r>(
        &'r mut self,
        input: &mut &[u8],
    ) -> Option<Result<&'r [u8], SentenceError>> {
        self.clear_returned();
        while let Some((&b, rest)) = input.split_first() {
            *input = rest;
            match (b, self.state) {
                (b'\r' | b'\n', State::Skipping { len }) => {
                    self.state = State::Collecting;
                    return Some(Err(SentenceError::too_long(len)));
                }
                (b'\r' | b'\n', State::Collecting) => {
                    if !self.buf.is_empty() {
                        self.returned = true;
                        return Some(Ok(&self.buf));
                    }
                }
                (_, State::Skipping { len }) => {
                    self.state = State::Skipping {
                        len: len.saturating_add(1),
                    };
                }
                (_, State::Collecting) => {
                    if b == b'$' && !self.buf.is_empty() {
                        self.noise += self.buf.len() as u64;
                        self.buf.clear();
                    }
                    if self.buf.len() == MAX_LINE_LEN {
                        self.state = State::Skipping {
                            len: MAX_LINE_LEN + 1,
                        };
                        self.buf.clear();
                    } else {
                        self.buf.push(b);
                    }
                }
            }
        }
        None
    }

    /// At the end of the stream: the last line if it had no line end (or the error of an
    /// over-long one), and the reader starts afresh.
    pub fn finish(&mut self) -> Option<Result<&[u8], SentenceError>> {
        self.clear_returned();
        match std::mem::replace(&mut self.state, State::Collecting) {
            State::Skipping { len } => Some(Err(SentenceError::too_long(len))),
            State::Collecting if self.buf.is_empty() => None,
            State::Collecting => {
                self.returned = true;
                Some(Ok(&self.buf))
            }
        }
    }

    /// Bytes held for an unfinished line (never more than [`MAX_LINE_LEN`]).
    pub fn buffered(&self) -> usize {
        if self.returned { 0 } else { self.buf.len() }
    }

    /// Bytes dropped so far because a `$` came after them on the same line.
    pub fn noise_bytes(&self) -> u64 {
        self.noise
    }

    fn clear_returned(&mut self) {
        if self.returned {
            self.buf.clear();
            self.returned = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every line of `chunks`, each as text or as the error.
    fn lines(chunks: &[&[u8]]) -> Vec<Result<String, SentenceError>> {
        let mut reader = LineReader::new();
        let mut out = Vec::new();
        for chunk in chunks {
            let mut input = *chunk;
            while let Some(line) = reader.next_line(&mut input) {
                out.push(line.map(|l| String::from_utf8_lossy(l).into_owned()));
                assert!(reader.buffered() <= MAX_LINE_LEN);
            }
            assert!(input.is_empty());
        }
        if let Some(line) = reader.finish() {
            out.push(line.map(|l| String::from_utf8_lossy(l).into_owned()));
        }
        out
    }

    fn ok(lines: &[&str]) -> Vec<Result<String, SentenceError>> {
        lines.iter().map(|l| Ok(l.to_string())).collect()
    }

    #[test]
    fn any_line_end_and_any_chunking() {
        let stream = b"$A*41\r\n$B*42\n$C*43\r\r\n\n$D*44";
        let want = ok(&["$A*41", "$B*42", "$C*43", "$D*44"]);
        assert_eq!(lines(&[stream]), want);
        // byte by byte
        let bytes: Vec<&[u8]> = stream.chunks(1).collect();
        assert_eq!(lines(&bytes), want);
        // split inside the CRLF
        assert_eq!(lines(&[b"$A*41\r", b"\n$B*42\n"]), ok(&["$A*41", "$B*42"]));
    }

    #[test]
    fn noise_before_a_dollar_is_dropped_and_counted() {
        let mut reader = LineReader::new();
        let mut input: &[u8] = b"\x00\xff$OSI,1$C1P2R3T4D5*00\r\n";
        let line = reader.next_line(&mut input).unwrap().unwrap();
        assert_eq!(line, b"$C1P2R3T4D5*00");
        assert_eq!(reader.noise_bytes(), 2 + 6);
    }

    #[test]
    fn a_line_without_a_dollar_is_returned_for_parse_to_refuse() {
        assert_eq!(
            lines(&[b"UVC ready\r\n$A*41\r\n"]),
            ok(&["UVC ready", "$A*41"])
        );
    }

    #[test]
    fn an_over_long_line_is_an_error_and_skipped_to_its_end() {
        let long = vec![b'x'; 1000];
        let mut stream = b"$".to_vec();
        stream.extend_from_slice(&long);
        stream.extend_from_slice(b"$inside*00\r\n$A*41\r\n");
        let len = 1 + 1000 + "$inside*00".len();
        let want = vec![Err(SentenceError::too_long(len)), Ok("$A*41".to_string())];
        assert_eq!(lines(&[&stream]), want);
        let chunks: Vec<&[u8]> = stream.chunks(7).collect();
        assert_eq!(lines(&chunks), want);
    }

    #[test]
    fn a_line_of_exactly_the_maximum_is_kept() {
        let mut line = vec![b'$'];
        line.resize(MAX_LINE_LEN, b'a');
        let mut stream = line.clone();
        stream.extend_from_slice(b"\r\n");
        assert_eq!(
            lines(&[&stream]),
            vec![Ok(String::from_utf8(line.clone()).unwrap())]
        );
        stream.insert(1, b'a');
        assert_eq!(
            lines(&[&stream]),
            vec![Err(SentenceError::too_long(MAX_LINE_LEN + 1))]
        );
    }

    #[test]
    fn finish_returns_the_unterminated_tail_once() {
        let mut reader = LineReader::new();
        let mut input: &[u8] = b"$A*41";
        assert!(reader.next_line(&mut input).is_none());
        assert_eq!(reader.buffered(), 5);
        assert_eq!(reader.finish(), Some(Ok(&b"$A*41"[..])));
        assert_eq!(reader.finish(), None);
        assert_eq!(reader.buffered(), 0);
    }
}
