//! The TOML problem file: raw serde structs, then validation into a [`Problem`].
//!
//! The format is described key by key in `problems/README.md`. Reading goes in two steps:
//! `raw` mirrors the file (TOML types and key names only), then `validate` converts units to
//! SI, resolves source names and checks every rule. Each failure is an [`InputError`] with the
//! file, line, column and key path of the offending value.

mod calibration;
mod model;
mod raw;
mod region;
mod urdf_chain;
mod validate;

pub use calibration::CalibrationSpec;
pub use model::{
    Allocatable, AllocationSpec, AnalysisSettings, CoverageOptions, LinearCase, Model, PoseSet,
    Problem, Region, SourceSpec, TaskSpec, WorkspaceSpec,
};
pub use region::{DEFAULT_MAX_ROUNDS, DEFAULT_TASK_COVERAGE, DEFAULT_TOLERANCE};

use crate::error::{Error, InputError, Location};
use crate::units;
use std::path::Path;
use validate::Ctx;

impl Problem {
    /// Reads and validates a problem from TOML text; `file_name` is used in messages and, without
    /// a `name` key, for the problem's name (its stem).
    ///
    /// ```
    /// use tolalloc::Problem;
    /// let text = r#"
    /// [chain]
    /// convention = "standard"
    /// [[chain.links]]
    /// alpha = 0
    /// a = "500 mm"
    /// d = 0
    /// theta = 0
    /// [tolerances]
    /// length = "0.1 mm"
    /// angle = "0.01 deg"
    /// joint_resolution = "0.005 deg"
    /// "#;
    /// let p = Problem::from_toml_str(text, "one_link.toml").unwrap();
    /// assert_eq!(p.name(), "one_link");
    /// assert_eq!(p.tolerances()[p.source_index("a1").unwrap()], Some(1e-4));
    ///
    /// let err = Problem::from_toml_str("[chain]\nconvention = \"sideways\"\n", "bad.toml")
    ///     .unwrap_err();
    /// assert!(err.to_string().starts_with("bad.toml:2:14: chain.convention: "));
    /// ```
    pub fn from_toml_str(text: &str, file_name: &str) -> Result<Problem, Error> {
        let mut ctx = Ctx {
            text,
            file: file_name,
            units: units::DisplayUnits::default(),
        };
        let de = toml::Deserializer::parse(text).map_err(|e| syntax_error(&ctx, &e))?;
        let mut raw: raw::RawProblem =
            serde_path_to_error::deserialize(de).map_err(|e| serde_error(&ctx, &e))?;
        let workspace = raw.workspace.take();
        if let (Some(_), Some(c)) = (&workspace, &raw.calibration) {
            return Err(ctx.at(
                c.span(),
                "calibration",
                "a [calibration] is judged at the pose set; it cannot be combined with a [workspace] region yet (leave one of them out)",
            ));
        }
        let calibration = raw.calibration.take();
        let mut problem = validate::validate(raw, &mut ctx, urdf_chain::urdf_chain)?;
        if let Some(c) = &calibration {
            problem.calibration = Some(calibration::validate(&ctx, c, &problem)?);
        }
        if let Some(w) = &workspace {
            problem.workspace = Some(region::workspace(&ctx, w, &problem)?);
        }
        Ok(problem)
    }

    /// Reads and validates a problem file; the path is kept in [`Problem::path`].
    ///
    /// ```
    /// use tolalloc::Problem;
    /// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/puma560.toml");
    /// let p = Problem::from_path(path).unwrap();
    /// assert_eq!(p.name(), "PUMA 560");
    /// assert!(Problem::from_path("no/such/file.toml").is_err());
    /// ```
    pub fn from_path(path: impl AsRef<Path>) -> Result<Problem, Error> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|reason| Error::Io {
            path: path.to_path_buf(),
            reason,
        })?;
        let file = path.display().to_string();
        let text = String::from_utf8(bytes).map_err(|e| invalid_utf8(&file, e.as_bytes(), &e))?;
        Problem::from_toml_str_at(&text, path)
    }

    /// Validates `text` as the contents of the file at `path` (which is not read): messages
    /// name the path and [`Problem::path`] is it. A copy of a problem made elsewhere (a pickle)
    /// is rebuilt this way.
    pub fn from_toml_str_at(text: &str, path: impl AsRef<Path>) -> Result<Problem, Error> {
        let path = path.as_ref();
        let mut p = Problem::from_toml_str(text, &path.display().to_string())?;
        p.path = Some(path.to_path_buf());
        Ok(p)
    }
}

/// Which allocation documents [`Problem::with_tolerances_json`] accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Provenance {
    /// Only a solved allocation of this problem (or a document that names neither).
    Solved,
    /// Any document whose tolerances are valid for this problem.
    Any,
}

impl Problem {
    /// The same problem with the tolerances of the sources named in a JSON document
    /// `{"tolerances": [{"name": "a2", "value": 0.05, "unit": "mm"}, ...]}`, as written by
    /// `tolalloc allocate --format json`. Other keys are ignored; a missing `unit` means the
    /// problem's display unit of the source's dimension; `"value": null` makes the source exact.
    ///
    /// A document written by `allocate` also names its `status` and its `problem`: with
    /// [`Provenance::Solved`] it is refused unless the status is `solved` and the problem is this
    /// one (same name), since the tolerances of an unverified or infeasible allocation, or of
    /// another robot, are not a design to analyse. [`Provenance::Any`] accepts it anyway.
    ///
    /// ```
    /// use tolalloc::problem::Provenance;
    /// use tolalloc::Problem;
    /// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/puma560.toml");
    /// let p = Problem::from_path(path).unwrap();
    /// let json = r#"{"tolerances": [{"name": "a2", "value": 0.05, "unit": "mm", "cost": 1.5}]}"#;
    /// let q = p.with_tolerances_json(json, "alloc.json", Provenance::Solved).unwrap();
    /// let t = q.sources()[q.source_index("a2").unwrap()].tolerance().unwrap();
    /// assert!((t - 5e-5).abs() < 1e-18);
    /// let bad = r#"{"tolerances": [{"name": "a9", "value": 1}]}"#;
    /// assert!(p.with_tolerances_json(bad, "alloc.json", Provenance::Solved).is_err());
    /// ```
    pub fn with_tolerances_json(
        &self,
        json_text: &str,
        file_name: &str,
        provenance: Provenance,
    ) -> Result<Problem, Error> {
        let mut problem = self.clone();
        tolerances_json(&mut problem, json_text, file_name, provenance)?;
        Ok(problem)
    }
}

/// The body of [`Problem::with_tolerances_json`]: `problem` changes only when every entry is
/// valid.
fn tolerances_json(
    problem: &mut Problem,
    json_text: &str,
    file_name: &str,
    provenance: Provenance,
) -> Result<(), Error> {
    let input = |location: Option<Location>, key: Option<String>, message| {
        Error::Input(InputError {
            file: file_name.to_string(),
            location,
            key,
            message,
        })
    };
    let start = Some(Location { line: 1, column: 1 });
    if json_text.trim().is_empty() {
        return Err(input(
            start,
            None,
            "empty file: expected a JSON document with a `tolerances` list".into(),
        ));
    }
    // serde_json's messages end in " at line L column C"; the location goes in its own fields.
    // Its column is 0 at the start of a line (nothing read on it yet); ours are 1-based.
    let located = |e: &serde_json::Error| {
        let m = e.to_string();
        let m = m.split(" at line ").next().unwrap_or_default().to_string();
        let location = Location {
            line: e.line().max(1),
            column: e.column().max(1),
        };
        (Some(location), m)
    };
    if !json_text.trim_start().starts_with(['{', '[']) {
        return Err(input(
            start,
            None,
            "not a JSON document: expected the JSON object `tolalloc allocate --format json` writes (a table or CSV report cannot be read back)".into(),
        ));
    }
    let mut de = serde_json::Deserializer::from_str(json_text);
    let raw: raw::RawTolerancesJson = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let mut key = e.path().to_string();
        let (location, m) = located(e.inner());
        let m = json_syntax_words(e.inner(), m, json_text);
        let (missing, message) = serde_message(&m, &JSON_WORDS);
        if let Some(field) = missing {
            key = match key.as_str() {
                "." => field,
                _ => format!("{key}.{field}"),
            };
        }
        input(location, (key != ".").then_some(key), message)
    })?;
    // Trailing text after the document is a mistake too.
    de.end().map_err(|e| {
        let (location, m) = located(&e);
        input(location, None, json_syntax_words(&e, m, json_text))
    })?;
    if provenance == Provenance::Solved {
        if let Some(status) = raw.status.as_deref().filter(|s| *s != "solved") {
            return Err(input(
                None,
                Some("status".into()),
                format!(
                    "the allocation is {status}, not solved: its tolerances are not a verified design (accept them anyway with --force, or force=True in Python)"
                ),
            ));
        }
        if let Some(name) = raw.problem.as_deref().filter(|n| *n != problem.name) {
            return Err(input(
                None,
                Some("problem".into()),
                format!(
                    "the allocation was made for problem {name:?}, not {:?} (accept it anyway with --force, or force=True in Python)",
                    problem.name
                ),
            ));
        }
    }
    let mut updates = Vec::with_capacity(raw.tolerances.len());
    for (i, t) in raw.tolerances.iter().enumerate() {
        let key = |k: &str| Some(format!("tolerances[{i}].{k}"));
        let Some(s) = problem.source_index(&t.name) else {
            let names: Vec<&str> = problem.sources.iter().map(|s| s.name()).collect();
            return Err(input(
                None,
                key("name"),
                format!(
                    "unknown source {:?}; expected one of this problem's sources: {}",
                    t.name,
                    names.join(", ")
                ),
            ));
        };
        if updates.iter().any(|&(u, _)| u == s) {
            return Err(input(
                None,
                key("name"),
                format!("{} is given twice", t.name),
            ));
        }
        let dim = problem.sources[s].dimension();
        let Some(value) = t.value else {
            updates.push((s, None));
            continue;
        };
        let unit = match &t.unit {
            Some(u) => match u.trim().parse::<units::Unit>() {
                Ok(unit) if unit.dimension() == dim => unit,
                _ => {
                    return Err(input(
                        None,
                        key("unit"),
                        format!(
                            "expected {} unit for {} ({}), found {u:?}",
                            units::article_name(dim),
                            t.name,
                            units::unit_list(dim)
                        ),
                    ));
                }
            },
            None => problem.units.unit(dim),
        };
        let si = value * unit.si();
        let (min, max) = crate::limits::tolerance(dim);
        if !(si.is_finite() && si > 0.0) {
            return Err(input(
                None,
                key("value"),
                format!(
                    "expected a positive tolerance for {}, found {}",
                    t.name,
                    raw::num(value)
                ),
            ));
        }
        if !(min..=max).contains(&si) {
            return Err(input(
                None,
                key("value"),
                format!(
                    "expected a tolerance for {} from {}, found {} {unit} {}",
                    t.name,
                    crate::limits::tolerance_text(dim),
                    raw::num(value),
                    crate::limits::BEYOND
                ),
            ));
        }
        updates.push((s, Some(si)));
    }
    for (s, t) in updates {
        problem.sources[s].tolerance = t;
    }
    Ok(())
}

/// Text that is not UTF-8, located at its first invalid byte.
fn invalid_utf8(file: &str, bytes: &[u8], e: &std::string::FromUtf8Error) -> Error {
    let at = e.utf8_error().valid_up_to();
    // Everything before `at` is valid, so it is text to guess the key in.
    let before = std::str::from_utf8(&bytes[..at]).unwrap_or_default();
    Error::Input(InputError {
        file: file.to_string(),
        location: Some(crate::error::utf8_location(bytes, at)),
        key: guess_key(before, at),
        message: crate::error::invalid_utf8_message(bytes[at], "a problem file"),
    })
}

/// serde_json's message `m` of a syntax error in words: which values JSON has where it says
/// `expected value` or `expected ident` (a `NaN` or `Infinity` named as such); other messages
/// as they are.
fn json_syntax_words(e: &serde_json::Error, m: String, text: &str) -> String {
    use serde_json::error::Category;
    if !matches!(e.classify(), Category::Syntax | Category::Eof) {
        return m;
    }
    // The token at the error: serde_json's column is 1-based in bytes of its line.
    let token = text
        .lines()
        .nth(e.line().saturating_sub(1))
        .and_then(|l| l.get(e.column().saturating_sub(1)..))
        .map(|rest| {
            rest.trim_start_matches(|c: char| c != '-' && !c.is_alphanumeric())
                .split(|c: char| !(c == '-' || c == '+' || c == '.' || c.is_alphanumeric()))
                .next()
                .unwrap_or_default()
        })
        .unwrap_or_default();
    let lower = token.trim_start_matches(['-', '+']).to_ascii_lowercase();
    let not_json = lower == "nan" || lower.starts_with("inf");
    match m.as_str() {
        _ if not_json => format!(
            "invalid JSON: found {token}, which is not a JSON number (a tolerance is a finite number, or null for an exact source)"
        ),
        "expected value" | "expected ident" => format!(
            "invalid JSON: expected a value (a number, a string in quotes, true, false, null, an array or an object){}",
            if token.is_empty() {
                String::new()
            } else {
                format!(", found {token}")
            }
        ),
        _ => format!("invalid JSON: {m}"),
    }
}

/// A TOML syntax error, located by its span, with the key guessed from the text around it.
fn syntax_error(ctx: &Ctx<'_>, e: &toml::de::Error) -> Error {
    let span = e.span();
    let key = span.as_ref().and_then(|s| guess_key(ctx.text, s.start));
    ctx.error(span, key, format!("invalid TOML: {}", e.message()))
}

/// A type error, unknown key or missing key found by serde, with the key path serde tracked.
fn serde_error(ctx: &Ctx<'_>, e: &serde_path_to_error::Error<toml::de::Error>) -> Error {
    use serde_path_to_error::Segment;
    let mut path = String::new();
    for seg in e.path().iter() {
        match seg {
            // `Spanned` and date-times are private structs; their field names are not the user's.
            Segment::Map { key } if key.starts_with("$__") => {}
            Segment::Seq { index } => path.push_str(&format!("[{index}]")),
            Segment::Map { key } | Segment::Enum { variant: key } => {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(key);
            }
            Segment::Unknown => {}
        }
    }
    let inner = e.inner();
    let span = inner.span();
    let (missing, mut message) = serde_message(inner.message(), &TOML_WORDS);
    if let Some(field) = missing {
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(&field);
    }
    // An unknown key of the top level has no table to name: the key is its own path (an empty
    // key written as `""`, as in TOML).
    if path.is_empty()
        && let Some(name) = between(&message, "unknown key `", "`")
    {
        path = if name.is_empty() {
            "\"\"".to_string()
        } else {
            name.to_string()
        };
    }
    // A date-time where a table is expected: the table's keys are the "unknown key" message's.
    let unknown_datetime = format!("unknown key `{}`, expected ", raw::DATETIME);
    if let Some(keys) = message.strip_prefix(&unknown_datetime) {
        let keys = keys.strip_prefix("one of ").unwrap_or(keys);
        message = format!("expected a table with keys {keys}, found a date-time");
    }
    // A date-time where anything else is expected is reported as a table: the text tells them
    // apart, since a date-time starts with a digit.
    let datetime_text = span
        .as_ref()
        .and_then(|s| ctx.text.get(s.clone()))
        .is_some_and(|t| t.starts_with(|c: char| c.is_ascii_digit()));
    if datetime_text && let Some(rest) = message.strip_suffix("found a table") {
        message = format!("{rest}found a date-time");
    }
    ctx.error(span, (!path.is_empty()).then_some(path), message)
}

/// serde's message about a TOML or JSON value in the file's words, and the name of a missing
/// key (which belongs in the key path).
///
/// serde speaks of Rust types: "invalid type: map, expected f64". The raw structs give their
/// own `expecting` words; what is left here is serde's names for the basic types.
fn serde_message(raw: &str, words: &Words) -> (Option<String>, String) {
    let expected_found = |rest: &str| match rest.rsplit_once(", expected ") {
        Some((found, expected)) => format!(
            "expected {}, found {}",
            words.expected(expected),
            words.found(found)
        ),
        None => raw.to_string(),
    };
    let message = if let Some(field) = between(raw, "missing field `", "`") {
        return (
            Some(field.to_string()),
            format!("missing required key `{field}`"),
        );
    } else if let Some(rest) = raw.strip_prefix("unknown field ") {
        format!("unknown key {rest}")
    } else if let Some(rest) = raw.strip_prefix("duplicate field ") {
        format!("duplicate key {rest}")
    } else if let Some(rest) = raw.strip_prefix("invalid type: ") {
        expected_found(rest)
    } else if let Some(rest) = raw.strip_prefix("invalid value: ") {
        expected_found(rest)
    } else if let Some(rest) = raw.strip_prefix("invalid length ") {
        match rest.split_once(", expected ") {
            Some((found, expected)) => {
                let s = if found == "1" { "" } else { "s" };
                format!(
                    "expected {}, found {found} value{s}",
                    words.expected(expected)
                )
            }
            None => raw.to_string(),
        }
    } else {
        raw.to_string()
    };
    (None, message)
}

/// What a file format calls a sequence and a map.
struct Words {
    list: &'static str,
    table: &'static str,
}

const TOML_WORDS: Words = Words {
    list: "list",
    table: "table",
};

const JSON_WORDS: Words = Words {
    list: "array",
    table: "object",
};

impl Words {
    /// Rust type names in serde's "expected ..." in words.
    fn expected<'a>(&self, expected: &'a str) -> std::borrow::Cow<'a, str> {
        match expected {
            "f64" | "f32" => "a number".into(),
            "i64" | "i32" => "an integer".into(),
            "u64" | "u32" | "usize" => "a non-negative integer".into(),
            "a boolean" => "true or false".into(),
            "a sequence" => article(self.list).into(),
            "a map" => article(self.table).into(),
            other => other.into(),
        }
    }

    /// serde's name of the value found, in words.
    fn found<'a>(&self, found: &'a str) -> std::borrow::Cow<'a, str> {
        // serde writes a float with every digit: 1e-300 as 0.000…0001.
        if let Some(x) = found
            .strip_prefix("floating point `")
            .and_then(|r| r.strip_suffix('`'))
            .and_then(|x| x.parse::<f64>().ok())
        {
            return format!("the number {}", raw::num(x)).into();
        }
        match found {
            "sequence" => article(self.list).into(),
            "map" => article(self.table).into(),
            "unit value" => "nothing".into(),
            other => other.into(),
        }
    }
}

/// "a list", "an object".
fn article(noun: &str) -> String {
    let a = if noun.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    };
    format!("{a} {noun}")
}

fn between<'a>(s: &'a str, start: &str, end: &str) -> Option<&'a str> {
    let rest = s.strip_prefix(start)?;
    rest.find(end).map(|i| &rest[..i])
}

/// The key a syntax error at byte `offset` most likely belongs to: the last `key =` at or
/// before the error, under the last table header before it (with the index of an array of
/// tables counted from the headers). A guess, because the text does not parse.
fn guess_key(text: &str, offset: usize) -> Option<String> {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    // Include the rest of the error's line, where the key usually is.
    let end = text[end..].find('\n').map_or(text.len(), |i| end + i);
    let mut header: Option<String> = None;
    let mut key: Option<String> = None;
    let mut arrays: Vec<(String, usize)> = Vec::new();
    for line in text[..end].lines() {
        let t = line.trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let name = name.trim().to_string();
            let count = match arrays.iter_mut().find(|(n, _)| *n == name) {
                Some((_, c)) => {
                    *c += 1;
                    *c
                }
                None => {
                    arrays.push((name.clone(), 0));
                    0
                }
            };
            header = Some(format!("{name}[{count}]"));
            key = None;
        } else if let Some(name) = t.strip_prefix('[').and_then(|r| r.split(']').next()) {
            header = Some(name.trim().to_string());
            key = None;
        } else if let Some((k, _)) = t.split_once('=') {
            let k = k.trim();
            if !k.is_empty()
                && k.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
            {
                key = Some(k.to_string());
            }
        }
    }
    match (header, key) {
        (Some(h), Some(k)) => Some(format!("{h}.{k}")),
        (h, k) => h.or(k),
    }
}

#[cfg(test)]
mod tests {
    use super::guess_key;

    #[test]
    fn syntax_errors_get_the_key_around_them() {
        let text =
            "[chain]\nconvention = \"x\"\n[[chain.links]]\na = 1\n[[chain.links]]\nalpha = [1,\n";
        assert_eq!(
            guess_key(text, text.len()).as_deref(),
            Some("chain.links[1].alpha")
        );
        assert_eq!(guess_key(text, 10).as_deref(), Some("chain.convention"));
        assert_eq!(guess_key("x = \"", 4).as_deref(), Some("x"));
        assert_eq!(guess_key("", 0), None);
    }
}
