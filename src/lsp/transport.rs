//! The server's stdio transport: LSP's base protocol (`Content-Length`
//! headers, then a JSON-RPC body) read defensively, instead of
//! lsp-server's reader, which ends the connection on the first malformed
//! message and allocates whatever `Content-Length` claims.
//!
//! - A header block is at most [`MAX_HEADERS`] lines of at most
//!   [`MAX_HEADER_LINE`] bytes; a body at most [`MAX_MESSAGE_BYTES`]. A
//!   claimed length past it is refused before anything is allocated.
//! - A message that is not JSON is a JSON-RPC parse error (-32700); JSON
//!   that is not a request, response or notification an invalid request
//!   (-32600), answered with its `id` when it has one.
//! - After a framing error (a header that is not one, a length that is not a
//!   number or too large) the reader skips to the next line that starts a
//!   `Content-Length` header: the next well-framed message is read as if
//!   nothing had happened.
//!
//! What cannot be answered as a response is handed to the server as an
//! [`INVALID`] notification, which it answers or logs; the reader itself
//! writes nothing, so the server's sender is the writer's only one.

use lsp_server::{ErrorCode, Message, Notification, RequestId};
use std::io::{self, BufRead, Write};

/// The largest message body the server reads: 64 MiB, the largest input
/// file taskframe reads ([`crate::files::MAX_INPUT_BYTES`]) — a task file is
/// a few kilobytes; the escaping JSON adds is far from a factor of 64.
pub const MAX_MESSAGE_BYTES: usize = 64 << 20;
/// The longest header line (`Content-Length: 123` is 20 bytes).
pub const MAX_HEADER_LINE: usize = 4096;
/// The most header lines of one message (the protocol has two).
pub const MAX_HEADERS: usize = 32;

/// The method of the notification that carries a message the reader could
/// not make into one: `{ "id": …, "code": …, "message": … }`.
pub const INVALID: &str = "$/taskframe/invalidMessage";

/// What one read gives.
#[derive(Debug)]
pub enum Incoming {
    Message(Message),
    /// Not a message; `id` when the body had one to answer.
    Invalid {
        id: Option<RequestId>,
        code: ErrorCode,
        message: String,
    },
    /// The stream ended (or failed).
    End,
}

impl Incoming {
    /// As a message for the server: an invalid one as an [`INVALID`]
    /// notification.
    pub fn into_message(self) -> Option<Message> {
        match self {
            Incoming::Message(m) => Some(m),
            Incoming::Invalid { id, code, message } => {
                Some(Message::Notification(Notification::new(
                    INVALID.into(),
                    serde_json::json!({ "id": id, "code": code as i32, "message": message }),
                )))
            }
            Incoming::End => None,
        }
    }
}

/// A reader of messages from a byte stream.
pub struct Reader<R> {
    input: R,
    /// Skip to the next `Content-Length` line before reading headers.
    resync: bool,
}

/// One line, at most [`MAX_HEADER_LINE`] bytes kept (the rest of a longer
/// line is read and dropped); `None` at the end of the stream, also when it
/// ends inside a line (a header cut short is no header).
fn line(r: &mut impl BufRead) -> io::Result<Option<(Vec<u8>, bool)>> {
    let mut kept = Vec::new();
    let mut long = false;
    loop {
        let buf = r.fill_buf()?;
        if buf.is_empty() {
            return Ok(None);
        }
        let (chunk, done) = match buf.iter().position(|&b| b == b'\n') {
            Some(i) => (&buf[..=i], true),
            None => (buf, false),
        };
        let n = chunk.len();
        let room = MAX_HEADER_LINE.saturating_sub(kept.len());
        kept.extend_from_slice(&chunk[..n.min(room)]);
        long |= n > room;
        r.consume(n);
        if done {
            while kept.last().is_some_and(|b| *b == b'\n' || *b == b'\r') {
                kept.pop();
            }
            return Ok(Some((kept, long)));
        }
    }
}

/// Read up to and through the next `Content-Length` (any case, anywhere:
/// a refused message's body need not end in a newline); false at the end.
fn skip_to_header(r: &mut impl BufRead) -> io::Result<bool> {
    const P: &[u8] = b"content-length";
    let mut k = 0;
    loop {
        let buf = r.fill_buf()?;
        if buf.is_empty() {
            return Ok(false);
        }
        let mut used = 0;
        let mut found = false;
        for &b in buf {
            used += 1;
            let b = b.to_ascii_lowercase();
            // no proper prefix of P is also its suffix: a mismatch restarts
            // at 0, or at 1 on its first letter
            k = if b == P[k] {
                k + 1
            } else {
                usize::from(b == P[0])
            };
            if k == P.len() {
                found = true;
                break;
            }
        }
        r.consume(used);
        if found {
            return Ok(true);
        }
    }
}

/// `Content-Length: N`'s value, when the line is that header.
fn content_length(line: &[u8]) -> Option<&[u8]> {
    let colon = line.iter().position(|&b| b == b':')?;
    let (name, value) = line.split_at(colon);
    name.trim_ascii()
        .eq_ignore_ascii_case(b"content-length")
        .then(|| value[1..].trim_ascii())
}

impl<R: BufRead> Reader<R> {
    pub fn new(input: R) -> Reader<R> {
        Reader {
            input,
            resync: false,
        }
    }

    fn framing(&mut self, message: String) -> Incoming {
        self.resync = true;
        Incoming::Invalid {
            id: None,
            code: ErrorCode::ParseError,
            message,
        }
    }

    /// The next message, or what was wrong with it.
    pub fn read(&mut self) -> Incoming {
        self.read_io().unwrap_or(Incoming::End)
    }

    fn read_io(&mut self) -> io::Result<Incoming> {
        let mut first: Option<Vec<u8>> = None;
        if self.resync {
            if !skip_to_header(&mut self.input)? {
                return Ok(Incoming::End);
            }
            let Some((rest, _)) = line(&mut self.input)? else {
                return Ok(Incoming::End);
            };
            let mut l = b"Content-Length".to_vec();
            l.extend_from_slice(&rest);
            first = Some(l);
            self.resync = false;
        }
        let mut value: Option<Vec<u8>> = None;
        let mut headers = 0;
        loop {
            let (l, long) = match first.take() {
                Some(l) => (l, false),
                None => match line(&mut self.input)? {
                    Some(l) => l,
                    None => return Ok(Incoming::End),
                },
            };
            if long {
                return Ok(
                    self.framing(format!("a header line longer than {MAX_HEADER_LINE} bytes"))
                );
            }
            if l.is_empty() {
                if headers == 0 {
                    // blank lines between messages
                    continue;
                }
                break;
            }
            headers += 1;
            if headers > MAX_HEADERS {
                return Ok(self.framing(format!("more than {MAX_HEADERS} header lines")));
            }
            match content_length(&l) {
                Some(v) => value = Some(v.to_vec()),
                None if l.contains(&b':') => {} // Content-Type and the like
                None => {
                    return Ok(self.framing(format!(
                        "`{}` is not an LSP header (`Content-Length: N`, then an empty line)",
                        crate::model::text::escape_controls(&String::from_utf8_lossy(
                            &l[..l.len().min(60)]
                        ))
                    )));
                }
            }
        }
        let Some(v) = value else {
            return Ok(self.framing("a message without a Content-Length header".into()));
        };
        let text = String::from_utf8_lossy(&v).into_owned();
        let n: usize = match text.parse() {
            Ok(n) => n,
            Err(_) => {
                return Ok(self.framing(format!(
                    "Content-Length `{}` is not a length",
                    crate::model::text::escape_controls(&text.chars().take(40).collect::<String>())
                )));
            }
        };
        if n > MAX_MESSAGE_BYTES {
            return Ok(self.framing(format!(
                "a message of {n} bytes: the server reads messages up to {MAX_MESSAGE_BYTES} bytes"
            )));
        }
        let mut body = vec![0; n];
        if io::Read::read_exact(&mut self.input, &mut body).is_err() {
            return Ok(Incoming::End);
        }
        Ok(parse(&body))
    }
}

/// A body as a message.
pub fn parse(body: &[u8]) -> Incoming {
    let value: serde_json::Value = match serde_json::from_slice(body) {
        Ok(v) => v,
        Err(e) => {
            return Incoming::Invalid {
                id: None,
                code: ErrorCode::ParseError,
                message: format!("not JSON: {e}"),
            };
        }
    };
    let id = value
        .get("id")
        .and_then(|id| serde_json::from_value::<RequestId>(id.clone()).ok());
    match serde_json::from_value::<Message>(value) {
        Ok(m) => Incoming::Message(m),
        Err(e) => Incoming::Invalid {
            id,
            code: ErrorCode::InvalidRequest,
            message: format!("not a JSON-RPC request, response or notification: {e}"),
        },
    }
}

/// Write one message with its header.
pub fn write(out: &mut impl Write, m: &Message) -> io::Result<()> {
    let body = serde_json::to_vec(m)?;
    write!(out, "Content-Length: {}\r\n\r\n", body.len())?;
    out.write_all(&body)?;
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(body: &str) -> String {
        format!("Content-Length: {}\r\n\r\n{body}", body.len())
    }

    fn all(input: &str) -> Vec<String> {
        let mut r = Reader::new(input.as_bytes());
        let mut out = Vec::new();
        loop {
            match r.read() {
                Incoming::Message(m) => {
                    out.push(format!("ok {}", serde_json::to_string(&m).unwrap()))
                }
                Incoming::Invalid { id, code, .. } => {
                    out.push(format!("bad {id:?} {}", code as i32))
                }
                Incoming::End => return out,
            }
        }
    }

    const PING: &str = r#"{"jsonrpc":"2.0","id":7,"method":"textDocument/hover","params":{}}"#;

    #[test]
    fn each_malformed_message_is_one_error_and_the_next_is_read() {
        let cases = [
            "Content-Length: 18446744073709551615\r\n\r\n".to_string(),
            "Content-Length: 1000000000\r\n\r\n{\"a\":".to_string(),
            "Content-Length: -3\r\n\r\n".to_string(),
            "Content-Length: 12x\r\n\r\nabc".to_string(),
            "garbage line\r\n\r\n".to_string(),
            "Content-Type: x\r\n\r\n".to_string(),
            format!("X-Long: {}\r\n\r\n", "a".repeat(10_000)),
            frame("not json"),
            frame("[1, 2]"),
            frame(r#"{"jsonrpc":"2.0","id":3,"method":5}"#),
            frame(&"[".repeat(100_000)),
        ];
        for c in &cases {
            let got = all(&format!("{c}{}", frame(PING)));
            assert_eq!(got.len(), 2, "{:?}: {got:?}", &c[..c.len().min(60)]);
            assert!(got[0].starts_with("bad"), "{got:?}");
            assert!(
                got[1].starts_with("ok") && got[1].contains("\"id\":7"),
                "{got:?}"
            );
        }
        // an invalid request is answered with its id
        let got = all(&frame(r#"{"jsonrpc":"2.0","id":3,"method":5}"#));
        assert_eq!(got, vec!["bad Some(RequestId(I32(3))) -32600".to_string()]);
    }

    #[test]
    fn a_stream_cut_short_ends_without_a_message() {
        for cut in [1, 10, 20, 25, frame(PING).len() - 1] {
            let s = &frame(PING)[..cut];
            assert!(all(s).is_empty(), "{s:?}");
        }
        assert_eq!(all(&format!("{}{}", frame(PING), frame(PING))).len(), 2);
    }
}
