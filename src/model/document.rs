//! Versioned JSON documents (the compiled artifact, the batch report): each
//! carries a `schema` string, and a reader refuses a document of another
//! schema instead of misreading it.

use serde::de::DeserializeOwned;

/// A JSON document with a schema version.
pub trait Versioned: DeserializeOwned {
    /// The schema this build reads and writes, e.g. `taskframe/compiled/3`.
    const SCHEMA: &'static str;
    /// What the document is, for messages: "a compiled artifact".
    const WHAT: &'static str;
    /// The schema the document says it has.
    fn schema(&self) -> &str;
}

/// A document that did not read.
#[derive(Debug)]
pub enum DocumentError {
    /// Not JSON of the document's shape; the position is serde_json's.
    Json {
        path: String,
        what: &'static str,
        line: usize,
        column: usize,
        message: String,
    },
    /// JSON of another schema version.
    Schema {
        path: String,
        found: String,
        expected: &'static str,
    },
}

impl std::fmt::Display for DocumentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DocumentError::Json {
                path,
                what,
                line,
                column,
                message,
            } => write!(f, "{path}:{line}:{column}: not {what}: {message}"),
            DocumentError::Schema {
                path,
                found,
                expected,
            } => write!(f, "{path}: schema `{found}`, expected `{expected}`"),
        }
    }
}

impl std::error::Error for DocumentError {}

/// Read a document from JSON bytes; `path` names it in errors. The schema
/// is read first, so a document of another version is refused as such
/// rather than for the first field it lacks.
pub fn from_json<T: Versioned>(path: &str, bytes: &[u8]) -> Result<T, DocumentError> {
    #[derive(serde::Deserialize)]
    struct Head {
        schema: Option<String>,
    }
    let json = |e: serde_json::Error| DocumentError::Json {
        path: path.to_string(),
        what: T::WHAT,
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    };
    let head: Head = serde_json::from_slice(bytes).map_err(json)?;
    if let Some(found) = head.schema
        && found != T::SCHEMA
    {
        return Err(DocumentError::Schema {
            path: path.to_string(),
            found,
            expected: T::SCHEMA,
        });
    }
    serde_json::from_slice(bytes).map_err(json)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    struct Doc {
        schema: String,
        n: u32,
    }

    impl Versioned for Doc {
        const SCHEMA: &'static str = "test/2";
        const WHAT: &'static str = "a test document";
        fn schema(&self) -> &str {
            &self.schema
        }
    }

    #[test]
    fn another_version_is_refused_by_its_schema_before_its_fields() {
        let old = br#"{"schema": "test/1", "m": 3}"#;
        match from_json::<Doc>("old.json", old) {
            Err(DocumentError::Schema {
                found, expected, ..
            }) => {
                assert_eq!((found.as_str(), expected), ("test/1", "test/2"))
            }
            other => panic!("{other:?}"),
        }
        let d = from_json::<Doc>("new.json", br#"{"schema": "test/2", "n": 3}"#).unwrap();
        assert_eq!((d.schema(), d.n), ("test/2", 3));
        let e = from_json::<Doc>("bad.json", b"{\n  \"schema\": \"test/2\"\n}").unwrap_err();
        let text = e.to_string();
        assert!(
            text.starts_with("bad.json:3:1: not a test document: missing field `n`"),
            "{text}"
        );
        assert!(matches!(
            from_json::<Doc>("x", b"[1"),
            Err(DocumentError::Json { .. })
        ));
    }
}
