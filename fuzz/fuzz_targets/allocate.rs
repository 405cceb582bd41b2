//! A bundled allocation problem with a few numbers changed, then allocated: an input error, or
//! an allocation whose figures are finite; never a panic.
//!
//! The input picks the problem and, for each edit, a number of the file (a bare number or the
//! number of a quantity such as "0.127 mm") and its new value: any float, or the old one scaled
//! by a power of ten. The edits are structured (toml_edit), so they land on values, not on
//! comments or syntax.

#![no_main]

mod checks;
#[allow(dead_code)]
#[path = "../../tests/mutate.rs"]
mod mutate;

use libfuzzer_sys::arbitrary::{self, Arbitrary};
use libfuzzer_sys::fuzz_target;
use tolalloc::Problem;
use tolalloc::workflow::{Request, allocate};
use toml_edit::{DocumentMut, Value};

const PROBLEMS: [(&str, &str); 3] = [
    (
        "puma560_alloc.toml",
        include_str!("../../problems/puma560_alloc.toml"),
    ),
    (
        "ur5_alloc.toml",
        include_str!("../../problems/ur5_alloc.toml"),
    ),
    ("stackup.toml", include_str!("../../problems/stackup.toml")),
];

#[derive(Arbitrary, Debug)]
enum NewValue {
    /// Any float, NaN and infinities included.
    Set(f64),
    /// The old value times 10^e.
    Scale(i16),
}

#[derive(Arbitrary, Debug)]
struct Edit {
    /// Which number of the file, modulo their count.
    at: u16,
    value: NewValue,
}

#[derive(Arbitrary, Debug)]
struct Input {
    problem: u8,
    edits: Vec<Edit>,
}

/// The number a value holds (a bare number, or the number of a quantity string) and its unit.
fn number(v: &Value) -> Option<(f64, String)> {
    match v {
        Value::Integer(i) => Some((*i.value() as f64, String::new())),
        Value::Float(f) => Some((*f.value(), String::new())),
        Value::String(s) => {
            let t = s.value().trim();
            let end = t
                .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
                .unwrap_or(t.len());
            Some((t[..end].parse().ok()?, t[end..].trim().to_string()))
        }
        _ => None,
    }
}

fuzz_target!(|input: Input| {
    let (name, text) = PROBLEMS[usize::from(input.problem) % PROBLEMS.len()];
    let mut doc: DocumentMut = text.parse().expect("a bundled file parses");
    // Ten random poses keep an allocation within a fuzzing iteration.
    let count = [
        mutate::Step::Key("poses".into()),
        mutate::Step::Key("random".into()),
        mutate::Step::Key("count".into()),
    ];
    if mutate::value_at(&mut doc, &count).is_some() {
        mutate::replace(&mut doc, &count, Value::from(10));
    }
    let mut numbers = Vec::new();
    for path in mutate::paths(&doc) {
        if let Some(v) = mutate::value_at(&mut doc, &path)
            && let Some((x, unit)) = number(v)
        {
            numbers.push((path, x, unit));
        }
    }
    for edit in input.edits.iter().take(4) {
        let (path, old, unit) = &numbers[usize::from(edit.at) % numbers.len()];
        let x = match edit.value {
            NewValue::Set(x) => x,
            NewValue::Scale(e) => old * 10f64.powi(i32::from(e % 400)),
        };
        let new = if unit.is_empty() {
            Value::from(x)
        } else {
            Value::from(format!("{x:e} {unit}"))
        };
        mutate::replace(&mut doc, path, new);
    }
    let Ok(p) = Problem::from_toml_str(&doc.to_string(), name) else {
        return;
    };
    if !checks::small(&p) {
        return;
    }
    match allocate(&p, &Request::default(), Default::default()) {
        Ok(a) => checks::assert_finite_allocation(&p, &a),
        Err(e) => panic!("allocate refused a validated problem: {e}"),
    }
});
