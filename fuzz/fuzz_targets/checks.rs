#![allow(dead_code)] // each target uses a part of it
//! What both targets check of a loaded problem: analysis and allocation give finite figures.

use tolalloc::Problem;
use tolalloc::analysis::{PerCase, analyze};
use tolalloc::measures::{Measure, Settings};
use tolalloc::problem::Model;
use tolalloc::report::analysis::{to_json, to_text};
use tolalloc::workflow::Outcome;

/// The checks of the hostile corpus, shared with the tests.
#[path = "../../tests/finite.rs"]
mod finite;

/// Pose sets larger than this are only parsed: the analysis of a million poses takes minutes,
/// which libFuzzer would report as a hang.
pub const MAX_POSES: usize = 50;

/// Whether `p` is small enough to analyse within a fuzzing iteration.
pub fn small(p: &Problem) -> bool {
    match p.model() {
        // At most the sources of a 50-link DH chain (5 per link and 3 of the tool).
        Model::Chain { robot, poses } => poses.len() <= MAX_POSES && robot.source_count() <= 253,
        Model::Linear { cases } => cases.len() <= 50,
    }
}

/// Every float of a serialisable document is finite.
pub fn assert_finite_document<T: serde::Serialize>(doc: &T, what: &str) {
    let bad = finite::non_finite_fields(doc);
    assert!(bad.is_empty(), "{what}: {}", bad.join(", "));
}

/// No word of `text` is a non-finite number.
pub fn assert_finite_text(text: &str, what: &str) {
    if let Some(t) = finite::non_finite_token(text) {
        panic!("{what} prints {t}:\n{text}");
    }
}

/// Analyses `p` under every measure; every figure must be finite.
pub fn analyse(p: &Problem) {
    for measure in [Measure::Paper, Measure::WorstCase, Measure::Rss] {
        let settings = Settings {
            measure,
            distribution: p.analysis().distribution,
        };
        let a = analyze(p, &settings, PerCase::Keep);
        let what = format!("analyze --measure {}", measure.name());
        assert_finite_text(&to_text(p, &a), &what);
        assert_finite_document(&to_json(p, &a, None), &what);
    }
}

/// Every figure of an allocation is finite, in its table and its JSON.
pub fn assert_finite_allocation(p: &Problem, outcome: &Outcome) {
    let a = &outcome.allocation;
    let mut figures = vec![
        a.total_cost,
        a.marginal_cost,
        a.marginal_cost_orientation,
        a.marginal_cost_repeatability,
    ];
    for t in &a.tolerances {
        figures.extend([
            Some(t.value),
            t.cost,
            Some(t.dual_lower),
            Some(t.dual_upper),
        ]);
    }
    if let Some(ach) = &a.achieved {
        figures.push(Some(ach.position.value));
        figures.extend([&ach.orientation, &ach.repeatability].map(|w| w.as_ref().map(|w| w.value)));
    }
    for (i, x) in figures.into_iter().flatten().enumerate() {
        assert!(x.is_finite(), "allocation figure {i} is {x}: {a:?}");
    }
    assert_finite_text(
        &tolalloc::report::allocation::table(p, outcome),
        "allocate table",
    );
    assert_finite_document(
        &tolalloc::report::allocation::document(p, outcome),
        "allocate JSON",
    );
}
