//! The one place YAML is touched: serde-saphyr (pinned), wrapped so that its
//! types and errors never leave this module.

use serde::Serialize;

/// Serialize a value to YAML; errors come back as text.
pub fn to_string<T: Serialize>(value: &T) -> Result<String, String> {
    serde_saphyr::to_string(value).map_err(|e| e.to_string())
}
