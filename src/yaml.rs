//! The one place YAML is touched: serde-saphyr (pinned), wrapped so that its
//! types and errors never leave this module. Values that errors must point at
//! are read as [`Located`]: the value with its line, column and byte offset.

use serde::Serialize;
use serde::de::{Deserialize, DeserializeOwned, Deserializer};

/// A value serde-saphyr could not write.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct WriteError(pub(crate) String);

impl std::fmt::Display for WriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "YAML: {}", self.0)
    }
}

/// Serialize a value to YAML.
pub(crate) fn to_string<T: Serialize>(value: &T) -> Result<String, WriteError> {
    serde_saphyr::to_string(value).map_err(|e| WriteError(e.to_string()))
}

/// Where a YAML value was written: 1-based line and column, and the byte
/// offset and length when known.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Pos {
    pub line: usize,
    pub column: usize,
    pub offset: Option<usize>,
    pub len: usize,
}

/// A value read from YAML with the position of its text.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Located<T> {
    pub value: T,
    pub pos: Pos,
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Located<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = serde_saphyr::Spanned::<T>::deserialize(d)?;
        let loc = s.referenced;
        let span = loc.span();
        Ok(Located {
            value: s.value,
            pos: Pos {
                line: loc.line() as usize,
                column: loc.column() as usize,
                offset: span.byte_offset().map(|o| o as usize),
                len: span.byte_len().unwrap_or(0) as usize,
            },
        })
    }
}

/// A YAML error: its message (without the position) and where it is.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Error {
    pub message: String,
    pub pos: Option<Pos>,
}

/// Parse a whole document. The parser is panic-free and bounded (its
/// default budget limits nesting, aliases and sizes).
pub(crate) fn from_str<T: DeserializeOwned>(text: &str) -> Result<T, Error> {
    serde_saphyr::from_str::<T>(text).map_err(|e| {
        let pos = e.location().map(|loc| {
            let span = loc.span();
            Pos {
                line: loc.line() as usize,
                column: loc.column() as usize,
                offset: span.byte_offset().map(|o| o as usize),
                len: span.byte_len().unwrap_or(0) as usize,
            }
        });
        // the crate's plain message is "error: line L column C: TEXT"; we render
        // positions ourselves
        let text = e.without_snippet().to_string();
        let text = text.strip_prefix("error: ").unwrap_or(&text);
        let text = match text.strip_prefix("line ").and_then(|t| t.split_once(": ")) {
            Some((_, rest)) => rest,
            None => text,
        };
        let message = match text.rfind(" at line ") {
            Some(i) => text[..i].to_string(),
            None => text.to_string(),
        };
        Error { message, pos }
    })
}
