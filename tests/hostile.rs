//! A hostile corpus: problem files made from the bundled ones by structured mutation, each of
//! which must be an input error with its file, line and key, or a problem that analyses and
//! allocates to finite figures. Nothing may panic.
//!
//! The files are in `tests/hostile/`, made by [`generate`] from `problems/*.toml` with a fixed
//! seed; a test checks that they are what the generator makes. After changing the generator or
//! a bundled file, rewrite them with
//!
//! ```sh
//! TOLALLOC_WRITE_HOSTILE=1 cargo test --test integration hostile::corpus_is_up_to_date
//! ```

use crate::finite::{non_finite_fields, non_finite_token};
use crate::messages::{RUST_NAMES, SERDE_WORDS};
use crate::mutate::{self, Node, Path, Step, WRONG_TYPES, key_path, v};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::{RngCore, SeedableRng};
use std::panic::{AssertUnwindSafe, catch_unwind};
use tolalloc::allocate::{Allocation, Status};
use tolalloc::analysis::{PerCase, analyze};
use tolalloc::measures::{Measure, Settings};
use tolalloc::report::analysis::{to_csv, to_json, to_text};
use tolalloc::{Error, InputError, Problem};
use toml_edit::{DocumentMut, Item, Value};

/// The generator's seed: another seed is another corpus.
const SEED: u64 = 0x7011_a110c;
/// Hostile variants made of each bundled file.
const PER_FILE: usize = 28;
/// More variants of each file with an `[allocation]`, by mutations that mostly keep it valid.
const EXTRA_PER_ALLOCATION: usize = 12;
/// Random pose sets are cut to this many poses before mutating, so the corpus runs in seconds.
const MAX_POSES: i64 = 10;

/// Task samples, coverage poses and search starts of a workspace region in the corpus.
const WORKSPACE_SAMPLES: i64 = 16;

/// Where the corpus is, below the package.
const CORPUS: &str = "tests/hostile";

fn corpus_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(CORPUS)
}

/// Uniform choices from Xoshiro256++ by plain remainders, so the corpus depends on the seed
/// alone and not on a version of `rand`.
struct Rng(Xoshiro256PlusPlus);

impl Rng {
    fn below(&mut self, n: usize) -> usize {
        (self.0.next_u64() % n.max(1) as u64) as usize
    }

    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }

    fn chance(&mut self, percent: usize) -> bool {
        self.below(100) < percent
    }
}

/// What a node of the document is, for choosing what to do to it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// An integer or a float.
    Number,
    /// A string that starts like a number: a quantity such as "0.127 mm".
    Quantity,
    /// Any other string.
    Text,
    Boolean,
    Datetime,
    Array,
    InlineTable,
    /// A table with a header (or a dotted-key table).
    Table,
    /// `[[chain.links]]` and the like.
    ArrayOfTables,
    /// One table of an array of tables.
    TableInArray,
}

fn kind(doc: &mut DocumentMut, path: &[Step]) -> Option<Kind> {
    let value = |v: &Value| match v {
        Value::Integer(_) | Value::Float(_) => Kind::Number,
        Value::String(s) => {
            let t = s.value().trim_start_matches(['-', '+']);
            if t.starts_with(|c: char| c.is_ascii_digit() || c == '.') {
                Kind::Quantity
            } else {
                Kind::Text
            }
        }
        Value::Boolean(_) => Kind::Boolean,
        Value::Datetime(_) => Kind::Datetime,
        Value::Array(_) => Kind::Array,
        Value::InlineTable(_) => Kind::InlineTable,
    };
    Some(match mutate::node(doc, path)? {
        Node::Item(Item::Value(v)) | Node::Value(v) => value(v),
        Node::Item(Item::Table(_)) => Kind::Table,
        Node::Item(Item::ArrayOfTables(_)) => Kind::ArrayOfTables,
        Node::Item(Item::None) => return None,
        Node::Table(_) => Kind::TableInArray,
    })
}

/// The last key of a path: what the value is called.
fn last_key(path: &[Step]) -> &str {
    path.iter()
        .rev()
        .find_map(|s| match s {
            Step::Key(k) => Some(k.as_str()),
            Step::Index(_) => None,
        })
        .unwrap_or("")
}

/// The unit a quantity string is written in, if any: "431.8 mm" → "mm".
fn unit_of(text: &str) -> &str {
    let t = text.trim();
    let end = t
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(t.len());
    t[end..].trim()
}

/// The paths whose node is of one of `kinds`.
fn of_kind(doc: &DocumentMut, kinds: &[Kind]) -> Vec<Path> {
    let mut probe = doc.clone();
    mutate::paths(doc)
        .into_iter()
        .filter(|p| kind(&mut probe, p).is_some_and(|k| kinds.contains(&k)))
        .collect()
}

/// The paths of the numbers and quantities.
fn number_paths(doc: &DocumentMut) -> Vec<Path> {
    of_kind(doc, &[Kind::Number, Kind::Quantity])
}

/// A number written like the original: as a bare number, or as a string in the original's
/// unit ("1e300" → "1e300 mm").
fn like(doc: &mut DocumentMut, path: &[Step], number: &str) -> Value {
    match mutate::value_at(doc, path) {
        Some(Value::String(s)) => match unit_of(s.value()) {
            "" => Value::from(number),
            unit => Value::from(format!("{number} {unit}")),
        },
        _ => v(number),
    }
}

/// A path drawn from `paths`, or `None` (drawing nothing) if there is none.
fn pick_path(rng: &mut Rng, paths: &[Path]) -> Option<Path> {
    (!paths.is_empty()).then(|| rng.pick(paths).clone())
}

/// Replaces the value at a path drawn from `paths`, if there is one, by one drawn from
/// `values`; says so as the key, `between`, and the new value.
fn replace_by_one_of(
    doc: &mut DocumentMut,
    rng: &mut Rng,
    paths: &[Path],
    values: &[&str],
    between: &str,
) -> Option<String> {
    let path = pick_path(rng, paths)?;
    let new = *rng.pick(values);
    mutate::replace(doc, &path, v(new)).then(|| format!("{}{between}{new}", key_path(&path)))
}

/// A table, an inline table or the root, drawn.
fn pick_table(doc: &DocumentMut, rng: &mut Rng) -> Path {
    let mut paths = of_kind(doc, &[Kind::Table, Kind::TableInArray, Kind::InlineTable]);
    paths.push(Vec::new());
    rng.pick(&paths).clone()
}

/// Adds one of `entries`, drawn, to the table at `path`: the key and value, if it could.
fn insert_one_of<'a>(
    doc: &mut DocumentMut,
    rng: &mut Rng,
    path: &[Step],
    entries: &[(&'a str, &'a str)],
) -> Option<(&'a str, &'a str)> {
    let (key, value) = *rng.pick(entries);
    mutate::insert(doc, path, key, v(value)).then_some((key, value))
}

/// One structured mutation, applied to `doc` if it has a node it applies to; returns what it
/// did, for the file's header.
type Mutation = fn(&mut DocumentMut, &mut Rng) -> Option<String>;

fn wrong_type(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    replace_by_one_of(doc, rng, &mutate::paths(doc), &WRONG_TYPES, " = ")
}

/// Replaces a number or quantity by one of `numbers`, keeping its unit.
fn number_from(
    doc: &mut DocumentMut,
    rng: &mut Rng,
    numbers: &[&str],
    what: &str,
) -> Option<String> {
    let paths = number_paths(doc);
    let path = pick_path(rng, &paths)?;
    let number = *rng.pick(numbers);
    let new = like(doc, &path, number);
    let shown = new.to_string();
    mutate::replace(doc, &path, new)
        .then(|| format!("{}: {what} {}", key_path(&path), shown.trim()))
}

/// Numbers too large for the format's limits, or for floating point.
const HUGE: [&str; 8] = [
    "1e300",
    "-1e300",
    "1.7976931348623157e308",
    "0.001e300",
    "1e16",
    "9223372036854775807",
    "-9223372036854775808",
    "2e6",
];

/// Numbers too small for the format's limits, zeros and subnormals.
const TINY: [&str; 7] = [
    "1e-300",
    "5e-324",
    "1e-320",
    "0",
    "-0.0",
    "1e-16",
    "2.2250738585072014e-308",
];

/// Values that are not finite numbers, bare and as quantity strings.
const NON_FINITE: [&str; 8] = [
    "nan",
    "inf",
    "-inf",
    "+nan",
    "\"nan mm\"",
    "\"inf\"",
    "\"-inf deg\"",
    "\"1e999\"",
];

/// Values at the limits of `src/problem/limits.rs`, or just past them.
const AT_THE_LIMITS: [&str; 12] = [
    "\"1e-12 m\"",
    "\"1e6 m\"",
    "\"-1e6 m\"",
    "\"1e-15 rad\"",
    "\"3.141592653589793 rad\"",
    "\"180 deg\"",
    "\"1e6 rad\"",
    "1e9",
    "1e-9",
    "\"0 mm\"",
    "0",
    "100",
];

fn huge(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    number_from(doc, rng, &HUGE, "huge")
}

fn tiny(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    number_from(doc, rng, &TINY, "tiny")
}

fn non_finite(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    replace_by_one_of(doc, rng, &number_paths(doc), &NON_FINITE, ": not finite ")
}

/// Values at the limits of `src/problem/limits.rs`, or just past them: valid or not, the
/// figures computed from them must be finite.
fn at_the_limits(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    replace_by_one_of(doc, rng, &number_paths(doc), &AT_THE_LIMITS, " = ")
}

fn negative(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths = number_paths(doc);
    let path = pick_path(rng, &paths)?;
    let old = mutate::value_at(doc, &path)?.clone();
    let new = match &old {
        Value::Integer(i) => v(&i.value().wrapping_neg().to_string()),
        Value::Float(f) => v(&format!("{:?}", -f.value())),
        Value::String(s) => {
            let t = s.value().trim();
            let t = t
                .strip_prefix('-')
                .map_or_else(|| format!("-{t}"), str::to_string);
            v(&format!("{t:?}"))
        }
        _ => return None,
    };
    let shown = new.to_string();
    mutate::replace(doc, &path, new)
        .then(|| format!("{}: negated, {}", key_path(&path), shown.trim()))
}

fn long_array(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths = of_kind(doc, &[Kind::Array]);
    let path = pick_path(rng, &paths)?;
    let extra = 1 + rng.below(3);
    let junk = *rng.pick(&["\"banana\"", "true", "1e300", "0", "\"5 mm\"", "[1]"]);
    let Some(Value::Array(a)) = mutate::value_at(doc, &path) else {
        return None;
    };
    for _ in 0..extra {
        match (rng.chance(50), a.iter().last().cloned()) {
            (true, Some(last)) => a.push(last.decorated(" ", "")),
            _ => a.push(v(junk).decorated(" ", "")),
        }
    }
    Some(format!("{}: {extra} more element(s)", key_path(&path)))
}

fn short_array(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths = of_kind(doc, &[Kind::Array]);
    let path = pick_path(rng, &paths)?;
    let clear = rng.chance(30);
    let Some(Value::Array(a)) = mutate::value_at(doc, &path) else {
        return None;
    };
    if a.is_empty() {
        return None;
    }
    if clear {
        a.clear();
        return Some(format!("{}: emptied", key_path(&path)));
    }
    a.remove(a.len() - 1);
    Some(format!("{}: last element removed", key_path(&path)))
}

fn delete(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths = mutate::paths(doc);
    let path = rng.pick(&paths).clone();
    mutate::remove(doc, &path).then(|| format!("{}: removed", key_path(&path)))
}

fn unknown_key(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let path = pick_table(doc, rng);
    let key = *rng.pick(&[
        "colour",
        "Length",
        "límite",
        "x.y",
        "",
        " alpha",
        "target",
        "k",
        "\u{1F4A5}",
    ]);
    let value = *rng.pick(&["1", "\"0.1 mm\"", "true", "{ a = 1 }"]);
    mutate::insert(doc, &path, key, v(value))
        .then(|| format!("{}: key {key:?} = {value} added", key_path(&path)))
}

/// Keys of the format with plausible values.
const KNOWN_KEYS: [(&str, &str); 18] = [
    ("free_joint_resolution", "true"),
    ("target_orientation", "\"0.001 deg\""),
    ("target_repeatability", "\"0.01 mm\""),
    ("fixed", "[\"a2\", \"a2\"]"),
    ("joint", "\"prismatic\""),
    ("limits", "[\"10 deg\", \"20 deg\"]"),
    ("tool", "\"exact\""),
    ("joint_offset", "\"0.01 deg\""),
    ("joint_resolution_linear", "\"0.01 mm\""),
    ("distribution", "\"normal\""),
    ("k", "0.5"),
    ("measure", "\"rss\""),
    ("unit", "\"arcsec\""),
    ("model", "\"michael-siddall\""),
    ("count", "3"),
    ("seed", "9223372036854775807"),
    ("chain", "{ convention = \"standard\", links = [] }"),
    ("linear", "{ parameters = [], cases = [] }"),
];

/// Keys of the format with plausible values, added where they may or may not belong.
fn known_key(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let path = pick_table(doc, rng);
    let (key, value) = insert_one_of(doc, rng, &path, &KNOWN_KEYS)?;
    Some(format!("{}: key {key} = {value} added", key_path(&path)))
}

fn duplicate_table(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths = of_kind(doc, &[Kind::TableInArray]);
    let path = pick_path(rng, &paths)?;
    let (Step::Index(i), parent) = path.split_last()? else {
        return None;
    };
    let Some(Node::Item(Item::ArrayOfTables(a))) = mutate::node(doc, parent) else {
        return None;
    };
    let copy = a.get(*i)?.clone();
    a.push(copy);
    Some(format!("{}: copied to the end", key_path(&path)))
}

fn empty_string(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths = of_kind(doc, &[Kind::Quantity, Kind::Text]);
    replace_by_one_of(doc, rng, &paths, &["\"\"", "\"   \"", "\"\\t\""], " = ")
}

fn unicode(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths = of_kind(doc, &[Kind::Quantity, Kind::Text, Kind::Number]);
    let path = pick_path(rng, &paths)?;
    let new = *rng.pick(&[
        "\"\u{663} mm\"",
        "\"\u{FF11} mm\"",
        "\"0.1 \u{3BC}m\"",
        "\"0.1 \u{B5}m\"",
        "\"1 mm\u{202E}\"",
        "\"1\u{A0}mm\"",
        "\"1 m\u{301}m\"",
        "\"\u{1F4A5}\"",
        "\"1 mm\\u0000\"",
        "\"\u{FEFF}1 deg\"",
        "\"1e\u{2212}3 rad\"",
    ]);
    let value = v(new);
    let shown = format!("{:?}", value.as_str().unwrap_or_default());
    mutate::replace(doc, &path, value).then(|| format!("{} = {shown}", key_path(&path)))
}

fn deep(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths = mutate::paths(doc);
    let path = rng.pick(&paths).clone();
    let depth = *rng.pick(&[3, 20, 200]);
    let (text, what) = if rng.chance(50) {
        (
            format!("{}1{}", "[".repeat(depth), "]".repeat(depth)),
            "arrays",
        )
    } else {
        (
            format!("{}1{}", "{ a = ".repeat(depth), " }".repeat(depth)),
            "tables",
        )
    };
    // toml_edit refuses to parse past its own depth limit; such a value is written as text.
    let new: Value = text.parse().ok()?;
    mutate::replace(doc, &path, new)
        .then(|| format!("{}: {what} nested {depth} deep", key_path(&path)))
}

/// Counts and seeds out of range or of the wrong type.
const COUNTS: [&str; 8] = [
    "0",
    "-1",
    "1",
    "1000001",
    "9223372036854775807",
    "-9223372036854775808",
    "2.5",
    "\"10\"",
];

fn counts(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths: Vec<Path> = mutate::paths(doc)
        .into_iter()
        .filter(|p| matches!(last_key(p), "count" | "seed"))
        .collect();
    replace_by_one_of(doc, rng, &paths, &COUNTS, " = ")
}

/// Swaps the two values of a pair: limits and bounds reversed (or a planar arm's pose).
fn reverse_pair(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let mut pairs = Vec::new();
    for p in of_kind(doc, &[Kind::Array]) {
        if let Some(Value::Array(a)) = mutate::value_at(doc, &p)
            && a.len() == 2
        {
            pairs.push(p);
        }
    }
    let path = pick_path(rng, &pairs)?;
    let Some(Value::Array(a)) = mutate::value_at(doc, &path) else {
        return None;
    };
    let first = a.get(0)?.clone();
    let second = a.get(1)?.clone();
    a.replace(0, second.decorated("", ""));
    a.replace(1, first.decorated(" ", ""));
    Some(format!("{}: reversed", key_path(&path)))
}

/// Keywords of the format, in the wrong places or misspelt, and units.
const KEYWORD: [&str; 18] = [
    "\"modified\"",
    "\"standard\"",
    "\"Modified\"",
    "\"standard \"",
    "\"prismatic\"",
    "\"revolute\"",
    "\"worst_case\"",
    "\"rss\"",
    "\"paper\"",
    "\"normal\"",
    "\"reciprocal-power\"",
    "\"exponential\"",
    "\"michael-siddall\"",
    "\"angle\"",
    "\"length\"",
    "\"arcsec\"",
    "\"um\"",
    "\"furlong\"",
];

fn keyword(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths: Vec<Path> = of_kind(doc, &[Kind::Text])
        .into_iter()
        .filter(|p| {
            matches!(
                last_key(p),
                "convention"
                    | "joint"
                    | "measure"
                    | "distribution"
                    | "model"
                    | "dimension"
                    | "unit"
                    | "length"
                    | "angle"
            )
        })
        .collect();
    replace_by_one_of(doc, rng, &paths, &KEYWORD, " = ")
}

fn all_exact(doc: &mut DocumentMut, _rng: &mut Rng) -> Option<String> {
    let paths: Vec<Path> = mutate::paths(doc)
        .into_iter()
        .filter(|p| {
            matches!(p.first(), Some(Step::Key(k)) if k == "tolerances") && p.len() >= 2
                || last_key(p) == "tolerance"
        })
        .collect();
    let mut any = false;
    for path in paths {
        let mut probe = doc.clone();
        if matches!(
            kind(&mut probe, &path),
            Some(Kind::Quantity | Kind::Number | Kind::Text)
        ) {
            any |= mutate::replace(doc, &path, v("\"exact\""));
        }
    }
    any.then(|| "every tolerance = \"exact\"".to_string())
}

/// Coefficients, exponents, units and models of cost models at and past their limits.
const COST_EXTREMES: [(&str, &str); 16] = [
    ("k", "100"),
    ("k", "20"),
    ("k", "101"),
    ("k", "0.5"),
    ("a", "0"),
    ("a", "1e300"),
    ("b", "1e-300"),
    ("b", "1e300"),
    ("m", "1e-300"),
    ("m", "1e4"),
    ("m", "1e-4"),
    ("unit", "\"arcsec\""),
    ("unit", "\"m\""),
    ("unit", "\"um\""),
    ("model", "\"reciprocal-power\""),
    ("model", "\"michael-siddall\""),
];

fn cost_extremes(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths: Vec<Path> = of_kind(doc, &[Kind::InlineTable])
        .into_iter()
        .filter(|p| key_path(p).starts_with("allocation.cost"))
        .collect();
    let path = pick_path(rng, &paths)?;
    let (key, value) = insert_one_of(doc, rng, &path, &COST_EXTREMES)?;
    Some(format!("{}.{key} = {value}", key_path(&path)))
}

/// Scales a number or quantity, keeping its unit: mostly still a valid file, with other figures.
fn rescale(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths = number_paths(doc);
    let path = pick_path(rng, &paths)?;
    let factor = *rng.pick(&[1e-3, 0.1, 0.5, 2.0, 10.0, 1e3, 1e5, -1.0]);
    let old = mutate::value_at(doc, &path)?.clone();
    let new = match &old {
        Value::Integer(i) => Value::from(*i.value() as f64 * factor),
        Value::Float(f) => Value::from(f.value() * factor),
        Value::String(s) => {
            let text = s.value().trim();
            let unit = unit_of(text);
            let number: f64 = text[..text.len() - unit.len()].trim().parse().ok()?;
            Value::from(format!("{} {unit}", number * factor).trim().to_string())
        }
        _ => return None,
    };
    let shown = new.to_string();
    mutate::replace(doc, &path, new)
        .then(|| format!("{}: times {factor}, {}", key_path(&path), shown.trim()))
}

/// One tolerance made exact.
fn one_exact(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let paths: Vec<Path> = number_paths(doc)
        .into_iter()
        .filter(|p| key_path(p).starts_with("tolerances.") || last_key(p) == "tolerance")
        .collect();
    let path = pick_path(rng, &paths)?;
    mutate::replace(doc, &path, v("\"exact\"")).then(|| format!("{} = \"exact\"", key_path(&path)))
}

/// Targets and bounds at the limits, or a target that cannot be met, in an `[allocation]`.
fn allocation_extremes(doc: &mut DocumentMut, rng: &mut Rng) -> Option<String> {
    let allocation = vec![Step::Key("allocation".into())];
    mutate::node(doc, &allocation)?;
    let bounds = |class: &str| {
        vec![
            Step::Key("allocation".into()),
            Step::Key("bounds".into()),
            Step::Key(class.into()),
        ]
    };
    let (path, value) = match rng.below(4) {
        0 => (
            vec![Step::Key("allocation".into()), Step::Key("target".into())],
            *rng.pick(&[
                "\"1e-12 m\"",
                "\"1e6 m\"",
                "\"1e-6 mm\"",
                "\"0.0001 mm\"",
                "1e9",
            ]),
        ),
        1 => (
            bounds("length"),
            *rng.pick(&[
                "[\"1e-12 m\", \"1e6 m\"]",
                "[\"1e-9 mm\", \"2e-9 mm\"]",
                "[\"0.5 mm\", \"0.5000001 mm\"]",
                "[\"1e5 m\", \"1e6 m\"]",
            ]),
        ),
        2 => (
            bounds("angle"),
            *rng.pick(&[
                "[\"1e-15 rad\", \"3.141592653589793 rad\"]",
                "[\"1e-15 rad\", \"2e-15 rad\"]",
                "[\"90 deg\", \"180 deg\"]",
            ]),
        ),
        _ => {
            let (key, value) = *rng.pick(&[
                ("target_orientation", "\"1e-15 rad\""),
                ("target_orientation", "\"180 deg\""),
                ("target_repeatability", "\"1e-12 m\""),
                ("target_repeatability", "\"1 mm\""),
                ("measure", "\"rss\""),
                ("measure", "\"paper\""),
            ]);
            let mut path = allocation.clone();
            path.push(Step::Key(key.into()));
            if !mutate::replace(doc, &path, v(value)) {
                mutate::insert(doc, &allocation, key, v(value));
            }
            return Some(format!("allocation.{key} = {value}"));
        }
    };
    mutate::replace(doc, &path, v(value)).then(|| format!("{} = {value}", key_path(&path)))
}

/// Every mutation, with how often it is drawn (weights add to 100).
const MUTATIONS: [(Mutation, usize); 23] = [
    (wrong_type, 6),
    (huge, 6),
    (tiny, 5),
    (non_finite, 3),
    (negative, 4),
    (long_array, 5),
    (short_array, 4),
    (delete, 5),
    (unknown_key, 3),
    (known_key, 5),
    (duplicate_table, 3),
    (empty_string, 2),
    (unicode, 3),
    (deep, 2),
    (counts, 3),
    (reverse_pair, 3),
    (keyword, 5),
    (at_the_limits, 6),
    (all_exact, 2),
    (cost_extremes, 6),
    (rescale, 10),
    (allocation_extremes, 5),
    (one_exact, 4),
];

/// The mutations that mostly leave a file valid, with other figures: drawn for the extra
/// variants of the allocation problems, so the allocation sees extreme but valid input.
const VALID_LEANING: [(Mutation, usize); 7] = [
    (rescale, 25),
    (allocation_extremes, 25),
    (cost_extremes, 20),
    (at_the_limits, 10),
    (keyword, 5),
    (one_exact, 10),
    (duplicate_table, 5),
];

fn draw(rng: &mut Rng, from: &[(Mutation, usize)]) -> Mutation {
    let mut n = rng.below(100);
    for &(m, weight) in from {
        if n < weight {
            return m;
        }
        n -= weight;
    }
    from[0].0
}

/// The bundled file with random pose sets cut to [`MAX_POSES`], and a workspace region sampled
/// by [`WORKSPACE_SAMPLES`] task samples, coverage poses and search starts.
fn fewer_poses(doc: &mut DocumentMut) {
    if let Some(workspace) = doc.get_mut("workspace").and_then(Item::as_table_like_mut) {
        let few = || toml_edit::value(WORKSPACE_SAMPLES);
        if let Some(task) = workspace.get_mut("task").and_then(Item::as_table_like_mut) {
            task.insert("samples", few());
        }
        let mut coverage = toml_edit::Table::new();
        coverage.insert("samples", few());
        workspace.insert("coverage", Item::Table(coverage));
        let mut search = toml_edit::Table::new();
        search.insert("starts", few());
        search.insert("local_searches", toml_edit::value(2));
        workspace.insert("search", Item::Table(search));
    }
    let path = [
        Step::Key("poses".into()),
        Step::Key("random".into()),
        Step::Key("count".into()),
    ];
    if let Some(Value::Integer(n)) = mutate::value_at(doc, &path)
        && *n.value() > MAX_POSES
    {
        mutate::replace(doc, &path, v(&MAX_POSES.to_string()));
    }
}

/// Every hostile file, by name and text, in name order.
pub fn generate() -> Vec<(String, String)> {
    let mut rng = Rng(Xoshiro256PlusPlus::seed_from_u64(SEED));
    let mut out = Vec::new();
    for (stem, text) in mutate::bundled() {
        // A URDF problem names its URDF file relative to itself, which a variant written to
        // tests/hostile/ would not find; the URDF reader has its own tests of bad input.
        if text.contains("\nurdf = ") {
            continue;
        }
        let mut base: DocumentMut = text.parse().expect("a bundled file parses");
        fewer_poses(&mut base);
        let has_allocation = base.contains_key("allocation");
        let extra = if has_allocation {
            EXTRA_PER_ALLOCATION
        } else {
            0
        };
        for n in 0..PER_FILE + extra {
            let from: &[(Mutation, usize)] = if n < PER_FILE {
                &MUTATIONS
            } else {
                &VALID_LEANING
            };
            let mut doc = base.clone();
            let count = match rng.below(10) {
                0..=5 => 1,
                6..=8 => 2,
                _ => 3,
            };
            let mut done = Vec::new();
            // A mutation with nothing to apply to (no array in the file) draws again.
            while done.len() < count {
                if let Some(what) = draw(&mut rng, from)(&mut doc, &mut rng) {
                    done.push(what);
                }
            }
            let mut text = format!(
                "# Hostile variant {n} of problems/{stem}.toml, made by tests/hostile.rs (random poses cut to {MAX_POSES}, workspace samples to {WORKSPACE_SAMPLES}):\n"
            );
            for what in &done {
                text.push_str(&format!("# - {}\n", what.replace('\n', " ")));
            }
            text.push_str(&doc.to_string());
            // A table header written twice is a syntax error no document can hold: text, added
            // after the end of the document where it cannot land in a comment.
            if rng.chance(3) {
                let name = *rng.pick(&["tolerances", "units", "analysis", "chain"]);
                text.push_str(&format!("\n[{name}]\n"));
                text.insert_str(
                    text.find('\n').unwrap() + 1,
                    &format!("# - [{name}] written again at the end\n"),
                );
            }
            out.push((format!("{stem}_{n:02}.toml"), text));
        }
    }
    out.sort();
    out
}

#[test]
fn corpus_is_up_to_date() {
    let files = generate();
    let dir = corpus_dir();
    if std::env::var_os("TOLALLOC_WRITE_HOSTILE").is_some() {
        if dir.exists() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
        std::fs::create_dir_all(&dir).unwrap();
        for (name, text) in &files {
            std::fs::write(dir.join(name), text).unwrap();
        }
    }
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    on_disk.sort();
    let names: Vec<&String> = files.iter().map(|(n, _)| n).collect();
    assert_eq!(
        on_disk.iter().collect::<Vec<_>>(),
        names,
        "tests/hostile/ is not what the generator makes; see tests/hostile.rs to rewrite it"
    );
    for (name, text) in &files {
        let disk = std::fs::read_to_string(dir.join(name)).unwrap();
        assert!(
            disk == *text,
            "tests/hostile/{name} is not what the generator makes; see tests/hostile.rs to rewrite it"
        );
    }
    // Fourteen bundled files, eight of them with an [allocation].
    assert_eq!(files.len(), 14 * PER_FILE + 8 * EXTRA_PER_ALLOCATION);
}

/// Known failures in code past the parser, by file and what goes wrong. Each must still fail
/// (the test says when one is fixed, so its entry can go).
const KNOWN_FAILURES: &[(&str, &str)] = &[];

/// How one hostile file went.
#[derive(Debug)]
enum Outcome {
    /// An input error, as it should be.
    Rejected,
    /// It loaded, and every figure was finite.
    Clean,
    /// Something is wrong; the text says what.
    Failed(String),
}

/// Every figure of an allocation that should be a finite number.
fn allocation_non_finite(a: &Allocation) -> Vec<String> {
    let mut out = Vec::new();
    let mut check = |what: String, x: f64| {
        if !x.is_finite() {
            out.push(format!("{what} = {x}"));
        }
    };
    for t in &a.tolerances {
        check(format!("{} value", t.name), t.value);
        if let Some(c) = t.cost {
            check(format!("{} cost", t.name), c);
        }
        if let Some((lo, hi)) = t.bounds {
            check(format!("{} t_min", t.name), lo);
            check(format!("{} t_max", t.name), hi);
        }
        check(format!("{} dual_lower", t.name), t.dual_lower);
        check(format!("{} dual_upper", t.name), t.dual_upper);
    }
    for (what, x) in [
        ("total_cost", a.total_cost),
        ("marginal_cost", a.marginal_cost),
        ("marginal_cost_orientation", a.marginal_cost_orientation),
        ("marginal_cost_repeatability", a.marginal_cost_repeatability),
    ] {
        if let Some(x) = x {
            check(what.to_string(), x);
        }
    }
    if let Some(ach) = &a.achieved {
        check("achieved position".into(), ach.position.value);
        for (what, w) in [
            ("orientation", &ach.orientation),
            ("repeatability", &ach.repeatability),
        ] {
            if let Some(w) = w {
                check(format!("achieved {what}"), w.value);
            }
        }
    }
    for b in &a.binding {
        check(format!("binding {} value", b.pose), b.value);
        check(format!("binding {} dual", b.pose), b.dual);
    }
    out
}

/// What is wrong with an input error's message, if anything: it must start with the file name,
/// name the key (with its line) and speak of the file, not of Rust types.
fn message_faults(name: &str, e: &InputError) -> Option<String> {
    let shown = e.to_string();
    let mut wrong = Vec::new();
    if e.file != name || !shown.starts_with(&format!("{name}:")) {
        wrong.push("does not start with the file name");
    }
    if e.key.is_some() && e.line().is_none() {
        wrong.push("has a key but no line");
    }
    // Only a file with neither [chain] nor [linear] is wrong as a whole.
    if e.key.is_none()
        && !e.message.contains("[chain] section")
        && !e.message.contains("invalid TOML")
    {
        wrong.push("names no key");
    }
    if RUST_NAMES.iter().any(|w| shown.contains(w))
        || SERDE_WORDS.iter().any(|w| shown.to_lowercase().contains(w))
    {
        wrong.push("speaks of Rust types");
    }
    (!wrong.is_empty()).then(|| format!("the message {}: {shown}", wrong.join(", ")))
}

/// Runs one file through the library: parse, then analyse under every measure, then allocate.
/// A region found unusable only when it is sampled (a task region none of whose samples is
/// reachable) is refused by allocate as an input error, which must then name the file, line and
/// key like a parse error.
fn run(name: &str, text: &str) -> Outcome {
    let parsed = catch_unwind(|| Problem::from_toml_str(text, name));
    let p = match parsed {
        Err(_) => return Outcome::Failed("Problem::from_toml_str panicked".into()),
        Ok(Err(Error::Input(e))) => {
            return match message_faults(name, &e) {
                None => Outcome::Rejected,
                Some(why) => Outcome::Failed(why),
            };
        }
        Ok(Err(e)) => return Outcome::Failed(format!("not an input error: {e}")),
        Ok(Ok(p)) => p,
    };
    let mut failures = Vec::new();
    for measure in [Measure::Paper, Measure::WorstCase, Measure::Rss] {
        let settings = Settings {
            measure,
            distribution: p.analysis().distribution,
        };
        let reports = catch_unwind(AssertUnwindSafe(|| {
            let a = analyze(&p, &settings, PerCase::Keep);
            (
                to_text(&p, &a),
                to_csv(&p, &a),
                non_finite_fields(&to_json(&p, &a, None)),
            )
        }));
        match reports {
            Err(_) => failures.push(format!("analyze --measure {} panicked", measure.name())),
            Ok((text, csv, json)) => {
                for (what, report) in [("table", &text), ("csv", &csv)] {
                    if let Some(t) = non_finite_token(report) {
                        failures.push(format!(
                            "analyze --measure {} {what} prints {t}",
                            measure.name()
                        ));
                    }
                }
                if !json.is_empty() {
                    failures.push(format!(
                        "analyze --measure {} json: {}",
                        measure.name(),
                        json.join(", ")
                    ));
                }
            }
        }
    }
    if p.allocation().is_some() {
        let result = catch_unwind(AssertUnwindSafe(|| {
            let request = tolalloc::workflow::Request::default();
            tolalloc::workflow::allocate(&p, &request, Default::default()).map(|outcome| {
                let table = tolalloc::report::allocation::table(&p, &outcome);
                let csv = tolalloc::report::allocation::csv(&p, &outcome.allocation);
                let a = &outcome.allocation;
                (a.status.clone(), allocation_non_finite(a), table, csv)
            })
        }));
        match result {
            Err(_) => failures.push("allocate panicked".into()),
            Ok(Err(Error::Input(e)))
                if failures.is_empty()
                    && e.key.as_deref().is_some_and(|k| k.starts_with("workspace")) =>
            {
                return match message_faults(name, &e) {
                    None => Outcome::Rejected,
                    Some(why) => Outcome::Failed(format!("allocate: {why}")),
                };
            }
            Ok(Err(e)) => failures.push(format!("allocate refused a validated problem: {e}")),
            Ok(Ok((status, fields, table, csv))) => {
                // Infeasible is an answer; a solver that gives up on a valid problem is not.
                if let Status::SolverFailure(why) = status {
                    failures.push(format!("allocate: solver failure ({why})"));
                }
                if !fields.is_empty() {
                    failures.push(format!("allocate: {}", fields.join(", ")));
                }
                for (what, report) in [("table", &table), ("csv", &csv)] {
                    if let Some(t) = non_finite_token(report) {
                        failures.push(format!("allocate {what} prints {t}"));
                    }
                }
            }
        }
    }
    if failures.is_empty() {
        Outcome::Clean
    } else {
        Outcome::Failed(failures.join("; "))
    }
}

/// The hostile files, by name and text, in name order.
fn corpus() -> Vec<(String, String)> {
    mutate::files(CORPUS, |_| true, |p| p.file_name().unwrap())
}

#[test]
fn every_hostile_file_is_an_input_error_or_runs_cleanly() {
    let files = corpus();
    let outcomes: Vec<(String, Outcome)> = files
        .iter()
        .map(|(name, text)| (name.clone(), run(name, text)))
        .collect();
    let mut problems = Vec::new();
    for (name, _) in KNOWN_FAILURES {
        if !files.iter().any(|(n, _)| n == name) {
            problems.push(format!(
                "{name} is in KNOWN_FAILURES but not in tests/hostile/"
            ));
        }
    }
    let (mut rejected, mut clean) = (0, 0);
    for (name, outcome) in &outcomes {
        let known = KNOWN_FAILURES.iter().find(|(n, _)| n == name);
        match (outcome, known) {
            (Outcome::Rejected, None) => rejected += 1,
            (Outcome::Clean, None) => clean += 1,
            (Outcome::Failed(why), None) => problems.push(format!("{name}: {why}")),
            (Outcome::Failed(_), Some(_)) => {}
            (_, Some((_, what))) => problems.push(format!(
                "{name} is fixed ({what}): remove it from KNOWN_FAILURES"
            )),
        }
    }
    assert!(
        problems.is_empty(),
        "{} of {} files:\n{}",
        problems.len(),
        files.len(),
        problems.join("\n")
    );
    // Most mutations break the file; some must leave it loadable, so the analysis and the
    // allocation are exercised too.
    assert!(
        rejected > files.len() / 2,
        "{rejected} rejected, {clean} clean"
    );
    assert!(clean > 20, "{rejected} rejected, {clean} clean");
}

/// The exit code the binary should give `command` on a file, from the library's outcome.
fn expected_exit(command: &str, name: &str, text: &str) -> u8 {
    let p = match Problem::from_toml_str(text, name) {
        Err(e) => return e.exit_code(),
        Ok(p) => p,
    };
    match command {
        "analyze" => 0,
        _ => {
            match tolalloc::workflow::allocate(
                &p,
                &tolalloc::workflow::Request::default(),
                Default::default(),
            ) {
                Ok(outcome) => outcome.exit_code(),
                Err(e) => e.exit_code(),
            }
        }
    }
}

/// The real binary on a few files of each kind: the library's exit code, and no panic (101).
#[test]
fn the_binary_on_hostile_files() {
    let files = corpus();
    let mut runs = 0;
    // The first two variants of each bundled file, and the first extra one of an allocation.
    let picked = files.iter().filter(|(name, _)| {
        name.ends_with("_00.toml") || name.ends_with("_01.toml") || name.ends_with("_28.toml")
    });
    for (name, text) in picked {
        let commands: &[&str] = if text.contains("\n[allocation]") {
            &["analyze", "allocate"]
        } else {
            &["analyze"]
        };
        for command in commands {
            let out = crate::binary::tolalloc(&[command, &format!("tests/hostile/{name}")]);
            let stderr = String::from_utf8_lossy(&out.stderr);
            let code = out.status.code();
            assert!(
                code != Some(101) && !stderr.contains("panicked"),
                "tolalloc {command} tests/hostile/{name} panicked: {stderr}"
            );
            let want = expected_exit(command, &format!("tests/hostile/{name}"), text);
            assert_eq!(
                code,
                Some(i32::from(want)),
                "tolalloc {command} tests/hostile/{name}: {stderr}"
            );
            if want == 2 {
                assert!(
                    stderr.contains(&format!("tests/hostile/{name}:")),
                    "tolalloc {command} tests/hostile/{name}: {stderr}"
                );
            }
            runs += 1;
        }
    }
    // 14 files × 2 variants, 8 extra; analyze each, allocate the 8 × 3 with an [allocation].
    assert_eq!(runs, 14 * 2 + 8 + 8 * 3, "{runs} runs");
}
