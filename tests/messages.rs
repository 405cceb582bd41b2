//! Every message about a value of the wrong type is in the file's words: no Rust type names
//! from serde ("expected struct RawFrame", "expected f64", "wanted string or table").

use crate::mutate::{self, Node, Step, WRONG_TYPES, key_path};
use tolalloc::{Error, Problem};
use toml_edit::{DocumentMut, Item, Value};

/// Words of serde's and Rust's that a user cannot act on: type names, matched as written...
pub const RUST_NAMES: [&str; 8] = ["Raw", "f64", "f32", "i64", "u64", "usize", "Option", "$__"];
/// ...and serde's words, in any case.
pub const SERDE_WORDS: [&str; 8] = [
    "struct", "spanned", "serde", "variant", "sequence", "map", "wanted", "tuple",
];

fn type_of(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "string",
        Value::Integer(_) => "integer",
        Value::Float(_) => "float",
        Value::Boolean(_) => "boolean",
        Value::Datetime(_) => "datetime",
        Value::Array(_) => "array",
        Value::InlineTable(_) => "table",
    }
}

/// The TOML type of the node at `path`, if it can be replaced by a value.
fn replaceable_type(doc: &mut DocumentMut, path: &[Step]) -> Option<&'static str> {
    match mutate::node(doc, path)? {
        Node::Item(Item::Value(v)) | Node::Value(v) => Some(type_of(v)),
        Node::Item(Item::Table(_) | Item::ArrayOfTables(_)) => Some("table"),
        Node::Item(Item::None) | Node::Table(_) => None,
    }
}

#[test]
fn wrong_types_are_reported_in_the_files_words() {
    let mut checked = 0;
    for (name, text) in mutate::bundled() {
        let doc: DocumentMut = text.parse().unwrap();
        for path in mutate::paths(&doc) {
            let mut probe = doc.clone();
            let Some(original) = replaceable_type(&mut probe, &path) else {
                continue;
            };
            for wrong in WRONG_TYPES {
                let new = mutate::v(wrong);
                if type_of(&new) == original {
                    continue;
                }
                let mut edited = doc.clone();
                assert!(mutate::replace(&mut edited, &path, new));
                // Under its path, so that a URDF problem finds its URDF file.
                let file = format!("problems/{name}.toml");
                let e = match Problem::from_toml_str(&edited.to_string(), &file) {
                    Err(Error::Input(e)) => e,
                    // A string where any string will do, a list where an empty one is fine.
                    Ok(_) => continue,
                    Err(e) => panic!(
                        "{file}: {} = {wrong}: not an input error: {e}",
                        key_path(&path)
                    ),
                };
                let shown = e.to_string();
                let lower = shown.to_lowercase();
                for word in RUST_NAMES {
                    assert!(
                        !shown.contains(word),
                        "{file}: {} = {wrong}: {word:?} in: {shown}",
                        key_path(&path)
                    );
                }
                for word in SERDE_WORDS {
                    assert!(
                        !lower.contains(word),
                        "{file}: {} = {wrong}: {word:?} in: {shown}",
                        key_path(&path)
                    );
                }
                assert!(
                    e.line().is_some(),
                    "{file}: {} = {wrong}: no line: {shown}",
                    key_path(&path)
                );
                assert!(
                    e.key.is_some(),
                    "{file}: {} = {wrong}: no key: {shown}",
                    key_path(&path)
                );
                checked += 1;
            }
        }
    }
    // Nine files of some 40 to 110 values each, most of them wrong as any other type.
    assert!(checked > 2000, "only {checked} messages checked");
}
