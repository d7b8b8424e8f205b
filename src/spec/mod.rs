//! Job documents: serde types for the JSON a user submits (DESIGN.md §3.2), their validation,
//! and the error type that names the offending field by JSON Pointer (RFC 6901).
//!
//! Parsing is two-step, as in zero2prod's `domain/`: serde turns JSON into plain spec structs
//! (unknown fields rejected), then each stage's `TryFrom`/`validate` turns the spec into domain
//! values that cannot be invalid. Either step reports [`ValidationErrors`], a list of
//! `{path, message}` with `path` a JSON Pointer such as `/spar/ply_thickness`.

pub mod analysis;
pub mod blade;
pub mod flight;
pub mod limits;
pub mod presets;
pub mod rotor;
pub mod sweep;

use serde::{de::DeserializeOwned, Deserialize, Serialize};

/// One problem with a submitted document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldError {
    /// JSON Pointer to the offending field, e.g. `/spar/walls/top`.
    pub path: String,
    /// What is wrong, for a person.
    pub message: String,
}

/// All problems found in a document (never empty when returned as an error).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ValidationErrors {
    pub errors: Vec<FieldError>,
}

impl ValidationErrors {
    pub fn new() -> Self {
        Self::default()
    }
    /// A single error at `path`.
    pub fn single(path: impl Into<String>, message: impl Into<String>) -> Self {
        let mut e = Self::new();
        e.push(path, message);
        e
    }
    pub fn push(&mut self, path: impl Into<String>, message: impl Into<String>) {
        self.errors.push(FieldError {
            path: path.into(),
            message: message.into(),
        });
    }
    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }
    /// Prefix every path with `prefix` (a JSON Pointer such as `/spar`), for nested documents.
    pub fn prefixed(mut self, prefix: &str) -> Self {
        for e in &mut self.errors {
            e.path = format!("{prefix}{}", e.path);
        }
        self
    }
    /// Merge `other` into `self`.
    pub fn extend(&mut self, other: ValidationErrors) {
        self.errors.extend(other.errors);
    }
    /// `Ok(())` when no error was recorded.
    pub fn into_result(self) -> Result<(), ValidationErrors> {
        if self.is_empty() {
            Ok(())
        } else {
            Err(self)
        }
    }
}

impl std::fmt::Display for ValidationErrors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, e) in self.errors.iter().enumerate() {
            if i > 0 {
                write!(f, "; ")?;
            }
            let path = if e.path.is_empty() { "/" } else { &e.path };
            write!(f, "{path}: {}", e.message)?;
        }
        Ok(())
    }
}

impl std::error::Error for ValidationErrors {}

/// Escape one JSON Pointer reference token (RFC 6901 §3).
pub fn escape_token(token: &str) -> String {
    token.replace('~', "~0").replace('/', "~1")
}

/// Deserialize `value` into `T`, turning a serde error into a [`ValidationErrors`] whose path is
/// the JSON Pointer of the field serde stopped at.
pub fn from_value<T: DeserializeOwned>(value: &serde_json::Value) -> Result<T, ValidationErrors> {
    let de = value.clone();
    serde_path_to_error::deserialize(de).map_err(|err| {
        let path = pointer_from_path(err.path());
        let message = err.inner().to_string();
        ValidationErrors::single(path, message)
    })
}

fn pointer_from_path(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => out.push_str(&format!("/{index}")),
            Segment::Map { key } => out.push_str(&format!("/{}", escape_token(key))),
            Segment::Enum { variant } => out.push_str(&format!("/{}", escape_token(variant))),
            Segment::Unknown => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Inner {
        x: f64,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Outer {
        inner: Vec<Inner>,
    }

    #[test]
    fn serde_errors_carry_json_pointer() {
        let v = serde_json::json!({"inner": [{"x": 1.0}, {"x": "no"}]});
        let err = from_value::<Outer>(&v).unwrap_err();
        assert_eq!(err.errors[0].path, "/inner/1/x");
        let v = serde_json::json!({"inner": [{"x": 1.0, "y": 2}]});
        let err = from_value::<Outer>(&v).unwrap_err();
        assert_eq!(err.errors[0].path, "/inner/0/y");
        assert!(err.errors[0].message.contains("unknown field"));
    }

    #[test]
    fn pointer_tokens_are_escaped() {
        assert_eq!(escape_token("a/b~c"), "a~1b~0c");
    }
}
