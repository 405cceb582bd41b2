//! Choosing calibration poses: the subset of a candidate set that identifies the calibrated
//! sources best.
//!
//! Each candidate pose contributes its block `B_i` of measured rows of the calibrated columns
//! (scaled to unit norm over the whole candidate set, so that lengths and angles compare); a set
//! of poses has the information matrix `M = Σ B_iᵀ B_i`. With `r` the rank of the information
//! matrix of every candidate (combinations no candidate identifies are no pose's merit), the
//! criteria are
//!
//! * D-optimality: `Σ log λ_k` over the `r` largest eigenvalues of `M` (the log volume of the
//!   identified parameters' confidence ellipsoid, negated);
//! * the smallest singular value: `√λ_r`, the worst-identified combination.
//!
//! The selection is a greedy exchange (Fedorov's exchange, first improvement): start from the
//! greedy sequential choice, then swap a chosen pose for a candidate whenever that improves the
//! criterion, until no swap does or the pass limit is reached. It finds a local optimum, not
//! necessarily the global one; the report compares it with random subsets of the same size.

use nalgebra::{DMatrix, SymmetricEigen};
use rand::SeedableRng;
use rand::seq::index::sample;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Serialize;

/// Passes of the exchange at most.
const MAX_PASSES: usize = 20;

/// What the selection maximises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Criterion {
    /// `Σ log λ` over the identifiable eigenvalues of the information matrix.
    DOptimal,
    /// The smallest identifiable singular value.
    MinSingular,
}

crate::keyword::keywords!(Criterion "criterion": DOptimal "d-optimal", MinSingular "min-singular");

/// The observability of a set of poses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observability {
    /// `Σ log λ` over the identifiable eigenvalues (D-optimality).
    pub log_det: f64,
    /// The smallest identifiable singular value.
    pub smallest_singular_value: f64,
    /// Largest over smallest identifiable singular value.
    pub condition_number: f64,
}

/// A chosen set of poses.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    /// Indices into the candidates, ascending.
    pub chosen: Vec<usize>,
    /// Its observability.
    pub observability: Observability,
    /// Swaps made by the exchange.
    pub exchanges: usize,
    /// The rank the criteria count (identifiable combinations of the whole candidate set).
    pub rank: usize,
}

/// The candidates' blocks, column-scaled over the whole set.
pub struct Candidates {
    blocks: Vec<DMatrix<f64>>,
    rank: usize,
    columns: usize,
    /// The column norms over the candidates (the scaling).
    norms: Vec<f64>,
}

impl Candidates {
    /// From each candidate's block of measured rows of the calibrated columns (the same
    /// columns for all); `rank_tolerance` relative as in [`super::LinearCalibration`].
    ///
    /// # Panics
    /// If `blocks` is empty.
    pub fn new(mut blocks: Vec<DMatrix<f64>>, rank_tolerance: f64) -> Self {
        let c = blocks[0].ncols();
        let mut norms = vec![0.0f64; c];
        for b in &blocks {
            for (k, n) in norms.iter_mut().enumerate() {
                *n += b.column(k).norm_squared();
            }
        }
        // Columns zero to rounding stay zero (see `LinearCalibration::new`).
        let largest = norms.iter().copied().fold(0.0, f64::max);
        for n in &mut norms {
            if *n <= rank_tolerance * rank_tolerance * largest {
                *n = 0.0;
            }
        }
        for b in &mut blocks {
            for (k, n) in norms.iter().enumerate() {
                if *n > 0.0 {
                    b.column_mut(k).scale_mut(1.0 / n.sqrt());
                } else {
                    b.column_mut(k).fill(0.0);
                }
            }
        }
        let mut all = DMatrix::zeros(c, c);
        for b in &blocks {
            all += b.transpose() * b;
        }
        let eig = SymmetricEigen::new(all).eigenvalues;
        let max = eig.max();
        // Eigenvalues are squared singular values.
        let rank = eig
            .iter()
            .filter(|&&l| l > (rank_tolerance * rank_tolerance * max).max(0.0) && l > 0.0)
            .count();
        Candidates {
            blocks,
            rank,
            columns: c,
            norms: norms.iter().map(|n| n.sqrt()).collect(),
        }
    }

    /// Number of candidates.
    pub fn len(&self) -> usize {
        self.blocks.len()
    }

    /// True without candidates (never: [`Self::new`] needs one).
    pub fn is_empty(&self) -> bool {
        self.blocks.is_empty()
    }

    /// The rank the criteria count.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// The observability of other poses' blocks (unscaled, as given to [`Self::new`]) under
    /// the candidates' scaling, so that it compares with theirs.
    pub fn observability_of(&self, blocks: &[DMatrix<f64>]) -> Observability {
        let scaled: Vec<DMatrix<f64>> = blocks
            .iter()
            .map(|b| {
                let mut b = b.clone();
                for (k, &n) in self.norms.iter().enumerate() {
                    if n > 0.0 {
                        b.column_mut(k).scale_mut(1.0 / n);
                    } else {
                        b.column_mut(k).fill(0.0);
                    }
                }
                b
            })
            .collect();
        let other = Candidates {
            blocks: scaled,
            rank: self.rank,
            columns: self.columns,
            norms: self.norms.clone(),
        };
        other.observability(&(0..blocks.len()).collect::<Vec<_>>())
    }

    fn information(&self, chosen: &[usize]) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.columns, self.columns);
        for &i in chosen {
            let b = &self.blocks[i];
            m += b.transpose() * b;
        }
        m
    }

    /// The observability of the poses `chosen`.
    pub fn observability(&self, chosen: &[usize]) -> Observability {
        let mut eig: Vec<f64> = SymmetricEigen::new(self.information(chosen))
            .eigenvalues
            .iter()
            .copied()
            .collect();
        eig.sort_by(|a, b| b.total_cmp(a));
        let top = &eig[..self.rank];
        let floor = f64::MIN_POSITIVE;
        let smallest = top.last().copied().unwrap_or(0.0).max(0.0).sqrt();
        let largest = top.first().copied().unwrap_or(0.0).max(0.0).sqrt();
        Observability {
            log_det: top.iter().map(|&l| l.max(floor).ln()).sum(),
            smallest_singular_value: smallest,
            condition_number: if smallest > 0.0 {
                largest / smallest
            } else {
                f64::INFINITY
            },
        }
    }

    fn score(&self, chosen: &[usize], criterion: Criterion) -> f64 {
        let o = self.observability(chosen);
        match criterion {
            Criterion::DOptimal => o.log_det,
            Criterion::MinSingular => o.smallest_singular_value,
        }
    }

    /// `count` poses by greedy choice then exchange (see the module documentation).
    ///
    /// # Panics
    /// If `count` is 0 or more than the candidates.
    pub fn select(&self, count: usize, criterion: Criterion) -> Selection {
        assert!(count >= 1 && count <= self.len(), "1 ≤ count ≤ candidates");
        // Greedy: add the candidate that improves the criterion most; before the information
        // matrix has full rank, a regularised log det ranks the candidates.
        let mut chosen: Vec<usize> = Vec::with_capacity(count);
        let mut used = vec![false; self.len()];
        let ridge = 1e-12;
        while chosen.len() < count {
            let mut best = (f64::NEG_INFINITY, usize::MAX);
            for i in (0..self.len()).filter(|&i| !used[i]) {
                chosen.push(i);
                let mut m = self.information(&chosen);
                for k in 0..self.columns {
                    m[(k, k)] += ridge;
                }
                let v: f64 = SymmetricEigen::new(m)
                    .eigenvalues
                    .iter()
                    .map(|l| l.max(ridge).ln())
                    .sum();
                chosen.pop();
                if v > best.0 {
                    best = (v, i);
                }
            }
            used[best.1] = true;
            chosen.push(best.1);
        }
        let mut current = self.score(&chosen, criterion);
        let mut exchanges = 0;
        for _ in 0..MAX_PASSES {
            let mut improved = false;
            for slot in 0..count {
                for j in 0..self.len() {
                    if used[j] {
                        continue;
                    }
                    let old = chosen[slot];
                    chosen[slot] = j;
                    let v = self.score(&chosen, criterion);
                    if v > current + 1e-12 * current.abs() {
                        used[old] = false;
                        used[j] = true;
                        current = v;
                        exchanges += 1;
                        improved = true;
                    } else {
                        chosen[slot] = old;
                    }
                }
            }
            if !improved {
                break;
            }
        }
        chosen.sort_unstable();
        Selection {
            observability: self.observability(&chosen),
            chosen,
            exchanges,
            rank: self.rank,
        }
    }

    /// The observability of `trials` random subsets of `count` candidates (seeded): what choosing
    /// poses at random gives.
    pub fn random_observability(
        &self,
        count: usize,
        trials: usize,
        seed: u64,
    ) -> Vec<Observability> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        (0..trials)
            .map(|_| {
                let chosen = sample(&mut rng, self.len(), count).into_vec();
                self.observability(&chosen)
            })
            .collect()
    }
}
