//! Which error sources a pose set can tell apart: the rank of the stacked parameter Jacobians,
//! the dependent groups and a minimal independent set. Works for any model whose Jacobian is
//! 6 × P per pose: the DH model, the frame model, or anything else with named sources.
//!
//! The stacked matrix `A` has one 6-row block per pose, `[v; L·ω]`, so rotation rows become the
//! displacement of a point at distance `L` (the `length_scale`), and column `s` is multiplied by
//! the source's scale `tₛ` (its tolerance), so that every entry is the tool displacement, in
//! metres, of that source at its tolerance. Then:
//!
//! * **rank**: the number of singular values of `A` above `tolerance = rtol · σ_max`, with
//!   `rtol = max(rows, P) · ε` by default (ε the f64 machine epsilon): the threshold of LAPACK's
//!   and NumPy's `matrix_rank`, which counts effects that agree to rounding as equal.
//! * **independent** sources: chosen greedily in source order, a source kept if its column is
//!   farther than `tolerance` from the span of those kept before it (Gram–Schmidt, twice for
//!   accuracy). Earlier sources are preferred, so a joint resolution is reported as dependent on
//!   its joint offset, not the other way round.
//! * **dependencies**: each other source as a combination of independent ones,
//!   `Jₛ = Σ cₖ Jₖ`, coefficients in the sources' own units (1 mm of `d3` does what 1 mm of `d2`
//!   does), solved by least squares; an empty combination means the source has no effect.
//! * **groups**: sources linked by these dependencies, the connected components of the column
//!   matroid (the same for any choice of independent set, and the same as those of the null
//!   space). Sources in different groups are independent of each other; a group of `k` sources
//!   has `redundancy` of them too many.

use nalgebra::{DMatrix, DVector, Matrix6xX};

/// Settings of [`identifiability`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdentifiabilityOptions {
    /// The length (m) that turns a rotation into a displacement: rotation rows are multiplied by
    /// it. The chain's reach is a good choice.
    pub length_scale: f64,
    /// The singular-value threshold relative to the largest; `None` for `max(rows, P) · ε`.
    pub relative_tolerance: Option<f64>,
}

impl Default for IdentifiabilityOptions {
    fn default() -> Self {
        IdentifiabilityOptions {
            length_scale: 1.0,
            relative_tolerance: None,
        }
    }
}

/// One source's effect as a combination of independent sources' effects.
#[derive(Clone, Debug, PartialEq)]
pub struct Dependency {
    /// The dependent source (column index).
    pub source: usize,
    /// `(independent source, coefficient)`: `J_source = Σ coefficient · J_independent`, in the
    /// sources' own units. Empty if the source has no effect at any pose.
    pub terms: Vec<(usize, f64)>,
}

/// Sources whose effects are linked.
#[derive(Clone, Debug, PartialEq)]
pub struct DependentGroup {
    /// The sources (column indices), ascending.
    pub sources: Vec<usize>,
    /// How many of them are redundant: the group's size minus its rank.
    pub redundancy: usize,
}

/// What a pose set can identify.
#[derive(Clone, Debug, PartialEq)]
pub struct Identifiability {
    /// The source names, as given.
    pub names: Vec<String>,
    /// The absolute singular-value threshold used (m: a tool displacement at the tolerances).
    pub tolerance: f64,
    /// Singular values of the scaled stacked Jacobian, descending (P of them).
    pub singular_values: Vec<f64>,
    /// A minimal independent set (column indices), ascending.
    pub independent: Vec<usize>,
    /// Every other source as a combination of independent ones, in source order.
    pub dependencies: Vec<Dependency>,
    /// Linked sources, each group of at least two, or one that has no effect; by first source.
    pub groups: Vec<DependentGroup>,
    /// Per source, the scale its column was multiplied by.
    scales: Vec<f64>,
    /// An orthonormal basis of the null space of the scaled matrix (P × (P − rank)).
    null_space: DMatrix<f64>,
}

/// The singular values above `tolerance`.
fn rank_of(singular_values: &[f64], tolerance: f64) -> usize {
    singular_values.iter().filter(|&&s| s > tolerance).count()
}

/// Bad input to [`identifiability`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IdentifiabilityError {
    /// No Jacobian given.
    #[error("no poses: identifiability needs at least one parameter Jacobian")]
    NoPoses,
    /// Jacobians of different widths, or names or scales of the wrong count.
    #[error("{what} has {found} entries or columns, but the first Jacobian has {expected} columns")]
    Count {
        /// What has the wrong size.
        what: String,
        /// Its size.
        found: usize,
        /// The number of sources.
        expected: usize,
    },
    /// A scale that is not positive and finite.
    #[error("the scale of source \"{name}\" is {value}; scales must be positive and finite")]
    Scale {
        /// The source.
        name: String,
        /// Its scale.
        value: f64,
    },
    /// A length scale that is not positive and finite.
    #[error("the length scale is {0}; it must be positive and finite")]
    LengthScale(f64),
    /// A Jacobian entry that is NaN or infinite.
    #[error("the Jacobian of pose {pose} has a non-finite entry in the column of \"{name}\"")]
    NonFinite {
        /// 0-based pose index.
        pose: usize,
        /// The source.
        name: String,
    },
}

/// Identifiability of sources `names`, scaled by `scales` (SI, e.g. their tolerances), from their
/// parameter Jacobians at a pose set (each 6 × P, rows `[v; ω]`). See the module documentation.
///
/// ```
/// use tolalloc::error_model::{identifiability::*, parameter_jacobian, sources};
/// use tolalloc::kinematics::puma560;
/// let chain = puma560();
/// let names: Vec<String> = sources(&chain).into_iter().map(|s| s.name).collect();
/// let poses = [[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], [-0.5, 1.0, -0.2, 0.3, -1.0, 2.0], [1.0, -0.3, 0.8, -1.2, 0.4, 0.1]];
/// let jacobians: Vec<_> = poses.iter().map(|q| parameter_jacobian(&chain, q)).collect();
/// let id = identifiability(&jacobians, &names, &vec![1e-4; names.len()], &Default::default()).unwrap();
/// // Joint resolution q1 does exactly what the joint offset theta1 does.
/// let q1 = names.iter().position(|n| n == "q1").unwrap();
/// let dep = id.dependencies.iter().find(|d| d.source == q1).unwrap();
/// assert_eq!(id.names[dep.terms[0].0], "theta1");
/// ```
pub fn identifiability<S: AsRef<str>>(
    jacobians: &[Matrix6xX<f64>],
    names: &[S],
    scales: &[f64],
    options: &IdentifiabilityOptions,
) -> Result<Identifiability, IdentifiabilityError> {
    let first = jacobians.first().ok_or(IdentifiabilityError::NoPoses)?;
    let p = first.ncols();
    let names: Vec<String> = names.iter().map(|n| n.as_ref().to_string()).collect();
    let counts = [
        ("the list of names".to_string(), names.len()),
        ("the list of scales".to_string(), scales.len()),
    ];
    let widths = jacobians
        .iter()
        .enumerate()
        .map(|(k, j)| (format!("the Jacobian of pose {k}"), j.ncols()));
    if let Some((what, found)) = counts.into_iter().chain(widths).find(|&(_, n)| n != p) {
        return Err(IdentifiabilityError::Count {
            what,
            found,
            expected: p,
        });
    }
    if let Some((s, &value)) = scales
        .iter()
        .enumerate()
        .find(|&(_, &v)| !(v.is_finite() && v > 0.0))
    {
        return Err(IdentifiabilityError::Scale {
            name: names[s].clone(),
            value,
        });
    }
    let length = options.length_scale;
    if !(length.is_finite() && length > 0.0) {
        return Err(IdentifiabilityError::LengthScale(length));
    }

    // The scaled stacked matrix, padded with zero rows to at least P rows so that the SVD's V
    // is square and holds the whole null space.
    let rows = (6 * jacobians.len()).max(p);
    let mut a = DMatrix::zeros(rows, p);
    for (k, j) in jacobians.iter().enumerate() {
        for c in 0..p {
            for r in 0..6 {
                let value = j[(r, c)];
                if !value.is_finite() {
                    return Err(IdentifiabilityError::NonFinite {
                        pose: k,
                        name: names[c].clone(),
                    });
                }
                let row_scale = if r < 3 { 1.0 } else { length };
                a[(6 * k + r, c)] = value * row_scale * scales[c];
            }
        }
    }

    let svd = a.clone().svd(false, true);
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
    let singular_values: Vec<f64> = order.iter().map(|&i| svd.singular_values[i]).collect();
    let largest = singular_values.first().copied().unwrap_or(0.0);
    let relative = options
        .relative_tolerance
        .unwrap_or(rows.max(p) as f64 * f64::EPSILON);
    let tolerance = relative * largest;
    let rank = rank_of(&singular_values, tolerance);
    let v_t = svd.v_t.expect("requested");
    let null_rows: Vec<usize> = order[rank..].to_vec();
    let null_space = DMatrix::from_fn(p, null_rows.len(), |r, c| v_t[(null_rows[c], r)]);

    // Greedy independent set in source order, by Gram–Schmidt on the scaled columns.
    let mut basis: Vec<DVector<f64>> = Vec::new();
    let mut independent = Vec::new();
    for c in 0..p {
        let mut residual = a.column(c).into_owned();
        for _ in 0..2 {
            for b in &basis {
                let along = b.dot(&residual);
                residual.axpy(-along, b, 1.0);
            }
        }
        let norm = residual.norm();
        if norm > tolerance {
            basis.push(residual / norm);
            independent.push(c);
        }
    }

    // Each dependent source from the independent columns, by least squares.
    let chosen = a.select_columns(&independent);
    let solver = chosen.clone().svd(true, true);
    let mut dependencies = Vec::new();
    for c in (0..p).filter(|c| independent.binary_search(c).is_err()) {
        let column = a.column(c).into_owned();
        let terms = if column.norm() <= tolerance || independent.is_empty() {
            Vec::new()
        } else {
            let y = solver
                .solve(&column, f64::EPSILON)
                .expect("U and V were computed");
            // In scaled units the coefficients are O(1) where the effects are comparable; drop
            // those that only carry rounding.
            let biggest = y.amax();
            independent
                .iter()
                .zip(y.iter())
                .filter(|&(_, &yk)| yk.abs() > 1e-9 * biggest.max(1.0))
                .map(|(&k, &yk)| (k, yk * scales[k] / scales[c]))
                .collect()
        };
        dependencies.push(Dependency { source: c, terms });
    }

    let groups = groups(p, &dependencies, &independent);
    Ok(Identifiability {
        names,
        tolerance,
        singular_values,
        independent,
        dependencies,
        groups,
        scales: scales.to_vec(),
        null_space,
    })
}

/// Connected components of the dependencies (union–find), those of two or more sources or of a
/// source with no effect.
fn groups(p: usize, dependencies: &[Dependency], independent: &[usize]) -> Vec<DependentGroup> {
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut parent: Vec<usize> = (0..p).collect();
    for d in dependencies {
        for &(k, _) in &d.terms {
            let (a, b) = (root(&mut parent, d.source), root(&mut parent, k));
            parent[a.max(b)] = a.min(b);
        }
    }
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); p];
    for s in 0..p {
        let r = root(&mut parent, s);
        members[r].push(s);
    }
    members
        .into_iter()
        .filter(|m| m.len() > 1 || (m.len() == 1 && independent.binary_search(&m[0]).is_err()))
        .map(|sources| {
            let redundancy = sources
                .iter()
                .filter(|s| independent.binary_search(s).is_err())
                .count();
            DependentGroup {
                sources,
                redundancy,
            }
        })
        .collect()
}

impl Identifiability {
    /// Rank of the scaled stacked Jacobian: its singular values above [`Self::tolerance`].
    pub fn rank(&self) -> usize {
        rank_of(&self.singular_values, self.tolerance)
    }

    /// True if the combination `Σ coefficients[s] · J_s` (sources' own units, one coefficient per
    /// source) has no effect at any of the poses: it lies in the null space, to a relative 1e-8.
    pub fn is_null_combination(&self, coefficients: &[f64]) -> bool {
        if coefficients.len() != self.scales.len() {
            return false;
        }
        let x = DVector::from_iterator(
            coefficients.len(),
            coefficients.iter().zip(&self.scales).map(|(c, s)| c / s),
        );
        let norm = x.norm();
        if norm == 0.0 {
            return true;
        }
        let projected = &self.null_space * (self.null_space.transpose() * &x);
        (x - projected).norm() <= 1e-8 * norm
    }

    /// The dependency of source `source`, if it is not independent.
    pub fn dependency(&self, source: usize) -> Option<&Dependency> {
        self.dependencies.iter().find(|d| d.source == source)
    }

    /// The group holding `source`, if it is in one.
    pub fn group_of(&self, source: usize) -> Option<&DependentGroup> {
        self.groups.iter().find(|g| g.sources.contains(&source))
    }
}

#[cfg(test)]
mod tests;
