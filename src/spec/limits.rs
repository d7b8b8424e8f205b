//! Size limits of a job document, checked before anything else reads it.
//!
//! A document that parses as JSON can still be hostile: a string of thousands of nested groups
//! for the recursive ply-notation parser, a megabyte-long name, an array of a million numbers.
//! [`check_document`] walks the document once (iteratively, so its own depth cannot overflow a
//! stack) and names every field past a limit by its JSON Pointer. The limits are far above any
//! real job: the paper's longest stacking sequence has 40 characters, its sweeps 30 points.

use super::{escape_token, ValidationErrors};
use serde_json::Value;

/// Deepest nesting of arrays and objects accepted (a job document nests five deep).
pub const MAX_DEPTH: usize = 32;
/// Longest string accepted anywhere in a document (characters). Stacking sequences are the
/// longest strings a job holds; [`crate::section::notation::MAX_TEXT_CHARS`] is the same bound.
pub const MAX_STRING_CHARS: usize = crate::section::notation::MAX_TEXT_CHARS;
/// Longest object key accepted (characters).
pub const MAX_KEY_CHARS: usize = 256;
/// Longest array accepted (a sweep grid holds at most [`super::sweep::MAX_SWEEP_POINTS`]).
pub const MAX_ARRAY_LEN: usize = super::sweep::MAX_SWEEP_POINTS;
/// Most members of one object.
pub const MAX_OBJECT_MEMBERS: usize = 1000;
/// Most values (objects, arrays, scalars) in one document.
pub const MAX_VALUES: usize = 100_000;
/// Errors reported at most; the walk stops after this many.
const MAX_REPORTED: usize = 20;

/// Check `doc` against the limits above. The errors name the offending fields.
pub fn check_document(doc: &Value) -> Result<(), ValidationErrors> {
    let mut errors = ValidationErrors::new();
    let mut seen = 0usize;
    // (value, its pointer, its depth); the pointer is built only for values that are visited.
    let mut stack: Vec<(&Value, String, usize)> = vec![(doc, String::new(), 0)];
    while let Some((v, path, depth)) = stack.pop() {
        if errors.errors.len() >= MAX_REPORTED {
            break;
        }
        seen += 1;
        if seen > MAX_VALUES {
            errors.push(
                path,
                format!("the document holds more than {MAX_VALUES} values"),
            );
            break;
        }
        match v {
            Value::String(s) => {
                if s.chars().nth(MAX_STRING_CHARS).is_some() {
                    errors.push(path, format!("longer than {MAX_STRING_CHARS} characters"));
                }
            }
            Value::Array(items) => {
                if depth >= MAX_DEPTH {
                    errors.push(path, format!("nested deeper than {MAX_DEPTH} levels"));
                } else if items.len() > MAX_ARRAY_LEN {
                    errors.push(
                        path,
                        format!("{} items exceed the limit of {MAX_ARRAY_LEN}", items.len()),
                    );
                } else {
                    for (i, item) in items.iter().enumerate().rev() {
                        if !is_scalar_within_limits(item) {
                            stack.push((item, format!("{path}/{i}"), depth + 1));
                        } else {
                            seen += 1;
                        }
                    }
                }
            }
            Value::Object(members) => {
                if depth >= MAX_DEPTH {
                    errors.push(path, format!("nested deeper than {MAX_DEPTH} levels"));
                } else if members.len() > MAX_OBJECT_MEMBERS {
                    errors.push(
                        path,
                        format!(
                            "{} members exceed the limit of {MAX_OBJECT_MEMBERS}",
                            members.len()
                        ),
                    );
                } else {
                    for (k, item) in members.iter().rev() {
                        if k.chars().nth(MAX_KEY_CHARS).is_some() {
                            let short: String = k.chars().take(32).collect();
                            errors.push(
                                path.clone(),
                                format!(
                                    "member name `{short}…` is longer than {MAX_KEY_CHARS} characters"
                                ),
                            );
                            continue;
                        }
                        stack.push((item, format!("{path}/{}", escape_token(k)), depth + 1));
                    }
                }
            }
            Value::Null | Value::Bool(_) | Value::Number(_) => {}
        }
    }
    errors.into_result()
}

/// Numbers, booleans and null need no visit of their own (no pointer is built for them).
fn is_scalar_within_limits(v: &Value) -> bool {
    matches!(v, Value::Null | Value::Bool(_) | Value::Number(_))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn real_documents_pass() {
        let doc = json!({"kind": "section", "spar": {"walls": {"top": "[0_3/(15/-15)_3/(45/-45)_2]_s"}},
                         "values": (0..30).map(f64::from).collect::<Vec<_>>()});
        check_document(&doc).unwrap();
    }

    #[test]
    fn long_strings_and_keys_are_named() {
        let doc = json!({"spar": {"walls": {"top": "(".repeat(MAX_STRING_CHARS + 1)}}});
        let e = check_document(&doc).unwrap_err();
        assert_eq!(e.errors[0].path, "/spar/walls/top");
        let mut m = serde_json::Map::new();
        m.insert("k".repeat(MAX_KEY_CHARS + 1), json!(1));
        let e = check_document(&json!({"a": Value::Object(m)})).unwrap_err();
        assert_eq!(e.errors[0].path, "/a");
    }

    #[test]
    fn deep_and_wide_documents_are_refused() {
        let mut v = json!(0);
        for _ in 0..(MAX_DEPTH + 5) {
            v = json!([v]);
        }
        let e = check_document(&json!({ "x": v })).unwrap_err();
        assert!(e.errors[0].message.contains("nested"), "{e}");
        assert_eq!(e.errors[0].path.matches('/').count(), MAX_DEPTH);
        let e = check_document(&json!({"values": vec![0; MAX_ARRAY_LEN + 1]})).unwrap_err();
        assert_eq!(e.errors[0].path, "/values");
        let many: Vec<Value> = (0..MAX_ARRAY_LEN).map(|_| json!(vec![0; 20])).collect();
        let e = check_document(&json!({ "a": many })).unwrap_err();
        assert!(e.errors[0].message.contains("values"), "{e}");
    }
}
