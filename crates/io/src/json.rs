//! JSON files: pretty text as every writer of the workspace produces it, and reading with
//! errors that give the line and column.

use crate::error::{FormatError, IoError};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::Path;

/// Pretty JSON text (two-space indent, no trailing newline).
pub fn to_json_pretty<T: Serialize + ?Sized>(value: &T) -> Result<String, FormatError> {
    serde_json::to_string_pretty(value).map_err(FormatError::new)
}

/// Pretty JSON text ending in a newline.
pub fn to_json_pretty_line<T: Serialize + ?Sized>(value: &T) -> Result<String, FormatError> {
    let mut s = to_json_pretty(value)?;
    s.push('\n');
    Ok(s)
}

/// Parses JSON text; `origin` names it in errors: `ORIGIN: line L column C: MESSAGE`.
pub fn parse_json<T: DeserializeOwned>(text: &str, origin: &Path) -> Result<T, IoError> {
    serde_json::from_str(text).map_err(|e| {
        IoError::new(
            origin,
            format!("line {} column {}: {e}", e.line(), e.column()),
        )
    })
}

/// Reads and parses a JSON file (errors as [`parse_json`]; a read error is the operating
/// system's message).
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, IoError> {
    parse_json(&crate::fs::read_text(path)?, path)
}

/// Serialises `value` through a [`serde_json::Value`]: object keys come out sorted and `f32`
/// numbers widened to `f64`, as JSON built with `serde_json::json!` is written. For schema
/// fields whose type belongs to another crate but whose bytes must stay those of such a writer.
pub fn serialize_as_json_value<T: Serialize, S: serde::Serializer>(
    value: &T,
    serializer: S,
) -> Result<S::Ok, S::Error> {
    serde_json::to_value(value)
        .map_err(serde::ser::Error::custom)?
        .serialize(serializer)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn parse_errors_give_the_position() {
        let e = parse_json::<Vec<u32>>("[1,\n x]", Path::new("a.json")).unwrap_err();
        assert!(
            e.to_string().starts_with("a.json: line 2 column 2: "),
            "{e}"
        );
        assert_eq!(to_json_pretty_line(&[1, 2]).unwrap(), "[\n  1,\n  2\n]\n");
    }
}
