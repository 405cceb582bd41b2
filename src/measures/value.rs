//! The three measures, linear and nonlinear, at one case and over a case set.

use super::nonlinear::{Nonlinear, PoseInput, PoseStream};
use super::{Case, Measure, Settings};
use crate::kinematics::Chain;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Cases per parallel chunk of [`evaluate`].
const CHUNK: usize = 256;

/// The chain cases of one chunk of [`evaluate`] as a [`PoseStream`].
struct CaseStream<'a, I: Iterator<Item = &'a Case>> {
    cases: I,
    out: Vec<(f64, f64)>,
}

impl<'a, I: Iterator<Item = &'a Case>> PoseStream for CaseStream<'a, I> {
    fn next_pose(&mut self) -> Option<PoseInput<'_>> {
        self.cases.next().map(PoseInput::of_case)
    }

    fn values(&mut self, values: &[(f64, f64)]) {
        self.out.push(values[0]);
    }
}

/// One error figure: tool position (m) and orientation (rad, `None` for linear models).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorValue {
    /// Position error (m).
    pub position: f64,
    /// Orientation error (rad).
    pub orientation: Option<f64>,
}

/// The linear-model value of `measure` for rows `rows` (m × S) and tolerances `t` (S, SI; 0 where
/// a source does not vary).
///
/// * paper: `‖R t‖` — all sources +t (or all −t), per-axis |error|, then the norm (eqs. 11-12);
/// * worst-case: `‖ |R| t ‖` — per axis `Σₛ |Rₐₛ| tₛ`, then the norm;
/// * rss: `√(Σₐ Σₛ Rₐₛ² σₛ²)` — the RMS radial error, σ from the distribution.
///
/// ```
/// use nalgebra::DMatrix;
/// use tolalloc::measures::{linear_error, Distribution, Measure, Settings};
/// // One output e = x₁ − x₂ with both tolerances 1: signs together cancel, independent signs add.
/// let rows = DMatrix::from_row_slice(1, 2, &[1.0, -1.0]);
/// let s = |measure| Settings { measure, distribution: Distribution::Uniform };
/// assert_eq!(linear_error(&s(Measure::Paper), &rows, &[1.0, 1.0]), 0.0);
/// assert_eq!(linear_error(&s(Measure::WorstCase), &rows, &[1.0, 1.0]), 2.0);
/// assert!((linear_error(&s(Measure::Rss), &rows, &[1.0, 1.0]) - (2.0f64 / 3.0).sqrt()).abs() < 1e-15);
/// ```
pub fn linear_error(settings: &Settings, rows: &DMatrix<f64>, t: &[f64]) -> f64 {
    debug_assert_eq!(rows.ncols(), t.len());
    if rows.nrows() == 3 {
        return linear_error_3(settings, rows.as_slice(), t);
    }
    linear_error_by_rows(settings, rows, t)
}

/// [`linear_error`] of any number of rows, one row after another.
fn linear_error_by_rows(settings: &Settings, rows: &DMatrix<f64>, t: &[f64]) -> f64 {
    let mut total = 0.0;
    for r in rows.row_iter() {
        let axis = match settings.measure {
            Measure::Paper => r.iter().zip(t).map(|(j, t)| j * t).sum::<f64>().powi(2),
            Measure::WorstCase => r
                .iter()
                .zip(t)
                .map(|(j, t)| j.abs() * t)
                .sum::<f64>()
                .powi(2),
            Measure::Rss => r
                .iter()
                .zip(t)
                .map(|(j, &t)| (j * settings.distribution.sigma(t)).powi(2))
                .sum::<f64>(),
        };
        total += axis;
    }
    total.sqrt()
}

/// [`linear_error`] of 3 rows stored column by column (a chain's position or orientation rows):
/// the same sums in the same order, so the same bits, with the three rows' sums side by side
/// instead of one after another.
fn linear_error_3(settings: &Settings, data: &[f64], t: &[f64]) -> f64 {
    // `Sum` of f64 starts from −0.0.
    let mut acc = [-0.0f64; 3];
    let columns = data.chunks_exact(3).zip(t);
    match settings.measure {
        Measure::Paper => {
            for (j, &t) in columns {
                for (a, &j) in acc.iter_mut().zip(j) {
                    *a += j * t;
                }
            }
            acc = acc.map(|a| a.powi(2));
        }
        Measure::WorstCase => {
            for (j, &t) in columns {
                for (a, &j) in acc.iter_mut().zip(j) {
                    *a += j.abs() * t;
                }
            }
            acc = acc.map(|a| a.powi(2));
        }
        Measure::Rss => {
            for (j, &t) in columns {
                let sigma = settings.distribution.sigma(t);
                for (a, &j) in acc.iter_mut().zip(j) {
                    *a += (j * sigma).powi(2);
                }
            }
        }
    }
    let mut total = 0.0;
    for a in acc {
        total += a;
    }
    total.sqrt()
}

/// The linear values of one measure for several tolerance sets at chain cases (3 position and 3
/// orientation rows each), with the bits of [`linear_error`] and the shared sums computed once.
///
/// A set's sums run over its varied sources in source order: an exact source (`t = 0`) would
/// add a zero of either sign, which can only change the sign of a zero sum, and every sum is
/// squared. Where an earlier set's varied
/// sources, with the same tolerances, begin another's (the static sources begin the list of
/// every source, the joint resolutions coming last), the longer set's sums start from the
/// shorter one's and go on with the rest: the same additions in the same order.
pub(crate) struct LinearSets {
    measure: Measure,
    sets: Vec<LinearSet>,
    /// The sets in an order that computes each before those that continue it.
    order: Vec<usize>,
}

/// One set of [`LinearSets`].
struct LinearSet {
    /// The set whose sums this one continues (computed before it).
    from: Option<usize>,
    /// Its other varied sources with their weights (the tolerance, or for rss its standard
    /// deviation), in source order.
    rest: Vec<(usize, f64)>,
}

impl LinearSets {
    /// The measure of `settings` for tolerance vectors `sets` (source order, SI, 0 where a source
    /// does not vary).
    pub fn new(settings: &Settings, sets: &[&[f64]]) -> Self {
        let weight = |t: f64| match settings.measure {
            Measure::Rss => settings.distribution.sigma(t),
            Measure::Paper | Measure::WorstCase => t,
        };
        let varied: Vec<Vec<(usize, f64)>> = sets
            .iter()
            .map(|t| {
                t.iter()
                    .enumerate()
                    .filter(|&(_, &t)| t != 0.0)
                    .map(|(s, &t)| (s, t))
                    .collect()
            })
            .collect();
        let mut order: Vec<usize> = (0..sets.len()).collect();
        order.sort_by_key(|&k| varied[k].len());
        let sets = (0..sets.len())
            .map(|k| {
                let list = &varied[k];
                // The longest other set (fewer sources, or an earlier one of as many) it extends.
                let from = (0..varied.len())
                    .filter(|&m| {
                        m != k
                            && (varied[m].len() < list.len()
                                || (varied[m].len() == list.len() && m < k))
                            && !varied[m].is_empty()
                            && list.starts_with(&varied[m])
                    })
                    .max_by_key(|&m| varied[m].len());
                let skip = from.map_or(0, |m| varied[m].len());
                let rest = list[skip..].iter().map(|&(s, t)| (s, weight(t))).collect();
                LinearSet { from, rest }
            })
            .collect();
        LinearSets {
            measure: settings.measure,
            sets,
            order,
        }
    }

    /// The values of every set at a case with position and orientation rows `position` and
    /// `orientation` (3 × S each, column by column), into `out` (one per set).
    pub fn figures(&self, position: &[f64], orientation: &[f64], out: &mut [ErrorValue]) {
        // Per set the running sums of the 3 position and 3 orientation rows; `Sum` of f64 starts
        // from −0.0.
        let mut sums = [[-0.0f64; 6]; 8];
        let mut many = Vec::new();
        let sums: &mut [[f64; 6]] = if self.sets.len() <= sums.len() {
            &mut sums[..self.sets.len()]
        } else {
            many.resize(self.sets.len(), [-0.0f64; 6]);
            &mut many
        };
        for &k in &self.order {
            let LinearSet { from, rest } = &self.sets[k];
            let mut acc = from.map_or([-0.0f64; 6], |m| sums[m]);
            // The terms of `linear_error_3`.
            match self.measure {
                Measure::Paper => add(rest, position, orientation, &mut acc, |j, w| j * w),
                Measure::WorstCase => {
                    add(rest, position, orientation, &mut acc, |j, w| j.abs() * w)
                }
                Measure::Rss => add(rest, position, orientation, &mut acc, |j, w| {
                    (j * w).powi(2)
                }),
            }
            sums[k] = acc;
        }
        for (acc, out) in sums.iter().zip(out.iter_mut()) {
            let total = |rows: &[f64]| {
                let mut total = 0.0;
                for &a in rows {
                    total += match self.measure {
                        Measure::Paper | Measure::WorstCase => a.powi(2),
                        Measure::Rss => a,
                    };
                }
                total.sqrt()
            };
            *out = ErrorValue {
                position: total(&acc[..3]),
                orientation: Some(total(&acc[3..])),
            };
        }
    }
}

/// Adds `term(j, w)` of each source `(s, w)` of `sources` to the running sums `acc` of the 3
/// position rows (`acc[..3]`) and the 3 orientation rows (`acc[3..]`).
#[inline(always)]
fn add(
    sources: &[(usize, f64)],
    position: &[f64],
    orientation: &[f64],
    acc: &mut [f64; 6],
    term: impl Fn(f64, f64) -> f64,
) {
    for &(s, w) in sources {
        let (p, o) = (&position[3 * s..3 * s + 3], &orientation[3 * s..3 * s + 3]);
        for r in 0..3 {
            acc[r] += term(p[r], w);
            acc[3 + r] += term(o[r], w);
        }
    }
}

/// The nonlinear value of `measure` at one chain pose: the as-built chain's forward kinematics
/// instead of the Jacobian. Returns (position m, orientation rad).
///
/// * paper: the chain with every source at +t and at −t; per axis the larger |error|, then the norm;
/// * worst-case: per axis, the vertex of the tolerance box the linear model picks for that axis
///   (signs of that Jacobian row) and its mirror; the larger |error| on that axis, then the norm;
/// * rss: sigma points — each source alone at ±σ; the root of the summed mean squared errors
///   (exact for a linear model, and free of sampling noise).
///
/// Many poses are evaluated faster together, as [`evaluate`] does.
///
/// # Panics
/// If `case` has no joint values or no orientation rows (a linear case).
pub fn nonlinear_error(settings: &Settings, chain: &Chain, case: &Case, t: &[f64]) -> (f64, f64) {
    Nonlinear::new(settings, chain, &[t]).at(PoseInput::of_case(case))[0]
}

/// A measure at one case, linear and (for chains) nonlinear.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaseFigures {
    /// The linear model's value.
    pub linear: ErrorValue,
    /// The nonlinear model's value (chains only).
    pub nonlinear: Option<ErrorValue>,
}

/// A measure over a case set: every case, and the worst.
#[derive(Clone, Debug)]
pub struct SetFigures {
    /// Every case, in order.
    pub cases: Vec<CaseFigures>,
    /// Index of the case with the largest linear position error.
    pub worst: usize,
    /// Largest linear values over the set (position and orientation maximised separately).
    pub max_linear: ErrorValue,
    /// Largest nonlinear values over the set.
    pub max_nonlinear: Option<ErrorValue>,
}

/// Evaluate a measure at every case, linear and, for a chain when `nonlinear` is set, nonlinear.
///
/// # Panics
/// If `cases` is empty.
pub fn evaluate(
    settings: &Settings,
    chain: Option<&Chain>,
    cases: &[Case],
    t: &[f64],
    nonlinear: bool,
) -> SetFigures {
    assert!(!cases.is_empty(), "a case set has at least one case");
    let linear = |case: &Case| ErrorValue {
        position: linear_error(settings, &case.position, t),
        orientation: case
            .orientation
            .as_ref()
            .map(|o| linear_error(settings, o, t)),
    };
    let figures: Vec<CaseFigures> = match chain {
        Some(chain) if nonlinear => {
            let plan = Nonlinear::new(settings, chain, &[t]);
            cases
                .par_chunks(CHUNK)
                .flat_map_iter(|cases| {
                    let mut stream = CaseStream {
                        cases: cases.iter(),
                        out: Vec::with_capacity(cases.len()),
                    };
                    plan.run(&mut stream);
                    cases
                        .iter()
                        .zip(stream.out)
                        .map(move |(case, (position, orientation))| CaseFigures {
                            linear: linear(case),
                            nonlinear: Some(ErrorValue {
                                position,
                                orientation: Some(orientation),
                            }),
                        })
                })
                .collect()
        }
        _ => cases
            .par_iter()
            .map(|case| CaseFigures {
                linear: linear(case),
                nonlinear: None,
            })
            .collect(),
    };
    let worst = (0..figures.len())
        .max_by(|&a, &b| {
            figures[a]
                .linear
                .position
                .total_cmp(&figures[b].linear.position)
        })
        .unwrap_or(0);
    let max_of = |values: Vec<ErrorValue>| ErrorValue {
        position: values.iter().map(|v| v.position).fold(0.0, f64::max),
        orientation: values
            .iter()
            .map(|v| v.orientation)
            .try_fold(0.0f64, |m, o| o.map(|o| m.max(o))),
    };
    let max_linear = max_of(figures.iter().map(|f| f.linear).collect());
    let max_nonlinear = figures
        .iter()
        .map(|f| f.nonlinear)
        .collect::<Option<Vec<_>>>()
        .map(max_of);
    SetFigures {
        cases: figures,
        worst,
        max_linear,
        max_nonlinear,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measures::Distribution;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// A Jacobian entry or tolerance over eleven orders of magnitude, zeros of both signs among
    /// them.
    fn value(rng: &mut Xoshiro256PlusPlus) -> f64 {
        match rng.random_range(0..6) {
            0 => 0.0,
            1 => -0.0,
            _ => rng.random_range(-2.0..2.0) * 10f64.powi(rng.random_range(-8..3)),
        }
    }

    /// The three-row form gives the row-by-row bits, signed zeros and every measure included.
    #[test]
    fn three_rows_side_by_side_give_the_row_by_row_bits() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        for case in 0..500 {
            let s = rng.random_range(1..40);
            let rows = DMatrix::from_fn(3, s, |_, _| value(&mut rng));
            let t: Vec<f64> = (0..s).map(|_| value(&mut rng).abs()).collect();
            for measure in [Measure::Paper, Measure::WorstCase, Measure::Rss] {
                for distribution in [Distribution::Uniform, Distribution::Normal { k: 3.0 }] {
                    let settings = Settings {
                        measure,
                        distribution,
                    };
                    assert_eq!(
                        linear_error(&settings, &rows, &t).to_bits(),
                        linear_error_by_rows(&settings, &rows, &t).to_bits(),
                        "{case} {measure:?}"
                    );
                }
            }
        }
    }

    /// The sets evaluated together, sharing the sums of a set that begins another, give the bits
    /// of each set alone: the analysis's three sets (joint resolutions last, every source, the
    /// static sources), and sets of random sources that share nothing or begin one another.
    #[test]
    fn sets_together_give_the_bits_of_each_alone() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
        for case in 0..300usize {
            let s = rng.random_range(1..40);
            let position = DMatrix::from_fn(3, s, |_, _| value(&mut rng));
            let orientation = DMatrix::from_fn(3, s, |_, _| value(&mut rng));
            let t: Vec<f64> = (0..s).map(|_| value(&mut rng).abs()).collect();
            let last = rng.random_range(0..=s);
            let keep = |f: &dyn Fn(usize) -> bool| -> Vec<f64> {
                (0..s).map(|i| if f(i) { t[i] } else { 0.0 }).collect()
            };
            let cut = rng.random_range(0..=s);
            let sets = [
                keep(&|i| i >= last),
                t.clone(),
                keep(&|i| i < last),
                keep(&|i| i < cut),
                keep(&|_| case.is_multiple_of(2)),
                (0..s).map(|i| t[i] * 0.5).collect(),
            ];
            let refs: Vec<&[f64]> = sets.iter().map(|t| t.as_slice()).collect();
            for measure in [Measure::Paper, Measure::WorstCase, Measure::Rss] {
                let settings = Settings {
                    measure,
                    distribution: Distribution::Normal { k: 3.0 },
                };
                let together = LinearSets::new(&settings, &refs);
                let mut out = vec![
                    ErrorValue {
                        position: f64::NAN,
                        orientation: None,
                    };
                    sets.len()
                ];
                together.figures(position.as_slice(), orientation.as_slice(), &mut out);
                for (k, (t, v)) in sets.iter().zip(&out).enumerate() {
                    let alone = [&position, &orientation].map(|m| linear_error(&settings, m, t));
                    assert_eq!(
                        v.position.to_bits(),
                        alone[0].to_bits(),
                        "{case} {measure:?} {k}"
                    );
                    let o = v.orientation.expect("an orientation value");
                    assert_eq!(o.to_bits(), alone[1].to_bits(), "{case} {measure:?} {k}");
                }
            }
        }
    }
}
