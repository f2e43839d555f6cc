//! The JSON printer of every file and output (contract, "General rules": JSON on
//! stdout or in `-o FILE`): indented, with short arrays of numbers (vectors, matrix
//! rows) kept on one line.

use serde_json::Value;

/// Indented JSON with short arrays of numbers (vectors, matrix rows) kept on one line.
pub fn to_pretty_string(value: &Value) -> String {
    let mut text = String::new();
    pretty(value, 0, &mut text);
    text
}

fn is_flat(v: &Value) -> bool {
    match v {
        Value::Array(a) => a.iter().all(|x| !x.is_array() && !x.is_object()),
        _ => true,
    }
}

fn pretty(value: &Value, indent: usize, out: &mut String) {
    let pad = |n: usize| "  ".repeat(n);
    match value {
        Value::Array(a) if is_flat(value) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                out.push_str(&x.to_string());
            }
            out.push(']');
        }
        Value::Array(a) if a.len() <= 4 && a.iter().all(|x| x.is_array() && is_flat(x)) => {
            // A small matrix: one row per line.
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push_str(",\n");
                    out.push_str(&pad(indent + 1));
                }
                pretty(x, indent + 1, out);
            }
            out.push(']');
        }
        Value::Array(a) => {
            out.push_str("[\n");
            for (i, x) in a.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                pretty(x, indent + 1, out);
                out.push_str(if i + 1 < a.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push(']');
        }
        Value::Object(o) if o.is_empty() => out.push_str("{}"),
        Value::Object(o) => {
            out.push_str("{\n");
            for (i, (k, x)) in o.iter().enumerate() {
                out.push_str(&pad(indent + 1));
                out.push_str(&Value::String(k.clone()).to_string());
                out.push_str(": ");
                pretty(x, indent + 1, out);
                out.push_str(if i + 1 < o.len() { ",\n" } else { "\n" });
            }
            out.push_str(&pad(indent));
            out.push('}');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use serde_json::{Value, json};

    use super::*;

    #[test]
    fn pretty_output_is_valid_json_with_rows_on_lines() {
        let v = json!({"m": [[1.0, 2.0], [3.0, 4.0]], "v": [1, 2, 3], "s": "x", "o": {"a": []},
                       "list": [{"a": 1}, {"b": [0.5]}]});
        let text = to_pretty_string(&v);
        let back: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, v);
        assert!(text.contains("[[1.0, 2.0],\n"), "{text}");
    }
}
