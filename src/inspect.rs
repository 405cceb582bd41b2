//! A problem's chain at joint values the caller gives, not only at its pose set: the tool frame,
//! the 6 × S parameter Jacobian, the linearised error vector of the problem's tolerances, and
//! the inverse kinematics of a tool target, the worst pose of the tolerances. What a script needs to check a model against a CAD
//! assembly and to probe poses of its own.
//!
//! Every function takes many poses at once (joint values pose after pose, `dof` per pose, SI:
//! rad or m) and checks them first: the right count, every value finite. Joint limits are not
//! enforced, since checking a model outside its pose set is the point.

use crate::error::Error;
use crate::error_model::{JacobianWorkspace, Robot};
use crate::kinematics::Frame;
use crate::measures::{Measure, Settings};
use crate::problem::Problem;
use crate::workspace::{
    IkOptions, IkResult, JointBox, Objective, PoseTarget, SearchOptions, Target, Tolerances,
    WorkspaceError, WorstPose, solve_ik, worst_pose_seeded,
};
use nalgebra::Matrix6xX;

/// The robot of `problem` (either model), or an input error naming the `[linear]` model.
fn chain(problem: &Problem) -> Result<&Robot, Error> {
    problem.robot().ok_or_else(|| {
        let name = problem.name();
        let message =
            format!("problem {name:?} is a linear model; this needs a kinematic chain ([chain])");
        problem.input_error("linear", message)
    })
}

/// Number of joints of `problem`'s chain.
pub fn dof(problem: &Problem) -> Result<usize, Error> {
    Ok(chain(problem)?.dof())
}

/// `q` split into poses of `dof` joint values, each finite, or an argument error named `what`.
fn poses<'q>(problem: &Problem, q: &'q [f64], what: &str) -> Result<Vec<&'q [f64]>, Error> {
    let n = dof(problem)?;
    if !q.len().is_multiple_of(n) {
        return Err(Error::argument(
            what,
            format!(
                "expected {n} joint values per pose (the chain has {n} joints), found {} values",
                q.len()
            ),
        ));
    }
    let out: Vec<&[f64]> = q.chunks_exact(n).collect();
    for (i, pose) in out.iter().enumerate() {
        if let Some(j) = pose.iter().position(|v| !v.is_finite()) {
            return Err(Error::argument(
                what,
                format!(
                    "pose {}: joint {} is {}, expected a finite number",
                    i + 1,
                    j + 1,
                    pose[j]
                ),
            ));
        }
    }
    Ok(out)
}

/// The tool frame (base frame, m) at each pose of `q` (joint values pose after pose): of the
/// nominal robot, or with `deviation` (one error per source, SI, in source order) of that
/// as-built robot, exactly (not linearised).
///
/// ```
/// let problem = tolalloc::Problem::from_path("problems/puma560.toml").unwrap();
/// let frames = tolalloc::inspect::tool_frames(&problem, &[0.0; 12], None).unwrap();
/// assert_eq!(frames.len(), 2);
/// // At θ = 0 the PUMA's wrist centre is at (a2 + a3, d3, −d4), eq. (3) of the paper.
/// assert!((frames[0].p.x - 0.45212).abs() < 1e-12);
/// ```
pub fn tool_frames(
    problem: &Problem,
    q: &[f64],
    deviation: Option<&[f64]>,
) -> Result<Vec<Frame>, Error> {
    let c = chain(problem)?;
    let poses = poses(problem, q, "q")?;
    if let Some(delta) = deviation {
        if delta.len() != c.source_count() || delta.iter().any(|d| !d.is_finite()) {
            return Err(Error::argument(
                "deviation",
                format!(
                    "expected {} finite values, one per source, found {}",
                    c.source_count(),
                    delta.len()
                ),
            ));
        }
        return Ok(poses
            .into_iter()
            .map(|pose| c.as_built_fk(pose, delta))
            .collect());
    }
    Ok(poses.into_iter().map(|pose| c.fk(pose)).collect())
}

/// The 6 × S parameter Jacobian (rows `[v; ω]` in the base frame, columns in the problem's
/// source order, SI) at each pose of `q`.
pub fn parameter_jacobians(problem: &Problem, q: &[f64]) -> Result<Vec<Matrix6xX<f64>>, Error> {
    let c = chain(problem)?;
    let mut ws = JacobianWorkspace::new();
    Ok(poses(problem, q, "q")?
        .into_iter()
        .map(|pose| {
            let mut j = Matrix6xX::zeros(c.source_count());
            c.parameter_jacobian_into(pose, &mut ws, &mut j);
            j
        })
        .collect())
}

/// The linearised tool error at each pose of `q` under the problem's tolerances, per axis
/// `[x, y, z, rx, ry, rz]` (m, rad), as `settings.measure` combines the sources on each axis:
///
/// * paper: `J t`, every source shifted by +t together (signed; all −t is its negative);
/// * worst-case: `|J| t`, the bound with independent signs;
/// * rss: `√(Σₛ Jₐₛ² σₛ²)`, the standard deviation of each axis, σ from `settings.distribution`.
///
/// The norm of the first three entries is the linear position figure of that measure (and of
/// the last three the orientation figure), as [`crate::measures::linear_error`] gives it.
pub fn error_vectors(
    problem: &Problem,
    q: &[f64],
    settings: &Settings,
) -> Result<Vec<[f64; 6]>, Error> {
    let t: Vec<f64> = problem
        .tolerances()
        .iter()
        .map(|t| t.unwrap_or(0.0))
        .collect();
    let sigma: Vec<f64> = t.iter().map(|&t| settings.distribution.sigma(t)).collect();
    Ok(parameter_jacobians(problem, q)?
        .iter()
        .map(|j| {
            let mut e = [0.0; 6];
            for (a, ea) in e.iter_mut().enumerate() {
                let row = j.row(a);
                *ea = match settings.measure {
                    Measure::Paper => row.iter().zip(&t).map(|(j, t)| j * t).sum(),
                    Measure::WorstCase => row.iter().zip(&t).map(|(j, t)| j.abs() * t).sum(),
                    Measure::Rss => row
                        .iter()
                        .zip(&sigma)
                        .map(|(j, s)| (j * s).powi(2))
                        .sum::<f64>()
                        .sqrt(),
                };
            }
            e
        })
        .collect())
}

/// Every distinct joint solution (within the joint limits) of each tool target, with the
/// closest approach where none is reached ([`crate::workspace::solve_ik`]).
pub fn inverse_kinematics(
    problem: &Problem,
    targets: &[PoseTarget],
    options: &IkOptions,
) -> Result<Vec<IkResult>, Error> {
    let c = chain(problem)?;
    for (i, target) in targets.iter().enumerate() {
        if !target.point.iter().all(|v| v.is_finite()) {
            return Err(Error::argument(
                "targets",
                format!("target {}: the tool point must be finite", i + 1),
            ));
        }
    }
    targets
        .iter()
        .map(|target| {
            solve_ik(c, target, options).map_err(|e| Error::argument("targets", e.to_string()))
        })
        .collect()
}

/// The worst pose of the problem's tolerances for `target` under `settings` over the joint box
/// of its limits (a turn for a revolute joint without limits): the best of `options.starts`
/// space-filling starts and of `seeds` (poses to refine, such as a script's own candidates),
/// refined by local ascent ([`crate::workspace::worst_pose_seeded`]).
pub fn worst_pose(
    problem: &Problem,
    settings: Settings,
    target: Target,
    seeds: &[f64],
    options: &SearchOptions,
) -> Result<WorstPose, Error> {
    let c = chain(problem)?;
    let seeds: Vec<Vec<f64>> = poses(problem, seeds, "seeds")?
        .into_iter()
        .map(<[f64]>::to_vec)
        .collect();
    let workspace = |e: WorkspaceError| Error::argument("worst_pose", e.to_string());
    let tolerances = Tolerances::new(c, &problem.tolerances()).map_err(workspace)?;
    let objective = Objective::new(c, settings, target, &tolerances).map_err(workspace)?;
    let region = JointBox::full(c).map_err(workspace)?;
    worst_pose_seeded(c, &region, &objective, &seeds, options).map_err(workspace)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measures::{Distribution, linear_error};
    use nalgebra::DMatrix;

    fn puma() -> Problem {
        Problem::from_path(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/problems/puma560.toml"
        ))
        .unwrap()
    }

    /// The norm of each error vector's position and orientation parts is the linear measure
    /// the analysis computes from the same rows, for all three measures.
    #[test]
    fn error_vectors_have_the_measures_as_norms() {
        let p = puma();
        let q = [
            0.3, -0.7, 0.4, 1.1, -0.6, 0.2, -1.0, 0.5, 0.1, 0.0, 0.9, -2.0,
        ];
        let t: Vec<f64> = p.tolerances().iter().map(|t| t.unwrap_or(0.0)).collect();
        for measure in [Measure::Paper, Measure::WorstCase, Measure::Rss] {
            let settings = Settings {
                measure,
                distribution: Distribution::Normal { k: 3.0 },
            };
            let vectors = error_vectors(&p, &q, &settings).unwrap();
            for (e, j) in vectors.iter().zip(parameter_jacobians(&p, &q).unwrap()) {
                for (part, from) in [(&e[..3], 0), (&e[3..], 3)] {
                    let rows = DMatrix::from_fn(3, j.ncols(), |r, c| j[(from + r, c)]);
                    let norm = part.iter().map(|v| v * v).sum::<f64>().sqrt();
                    let expected = linear_error(&settings, &rows, &t);
                    assert!((norm - expected).abs() <= 1e-12 * expected, "{measure:?}");
                }
            }
        }
    }

    /// A small deviation of one source moves the exact tool frame by its Jacobian column
    /// (central differences, second-order error).
    #[test]
    fn as_built_frames_move_by_the_jacobian_columns() {
        let p = puma();
        let q = [0.2, -0.4, 0.9, 0.3, 0.8, -0.5];
        let j = &parameter_jacobians(&p, &q).unwrap()[0];
        let h = 1e-6;
        for s in 0..j.ncols() {
            let mut delta = vec![0.0; j.ncols()];
            delta[s] = h;
            let plus = tool_frames(&p, &q, Some(&delta)).unwrap()[0];
            delta[s] = -h;
            let minus = tool_frames(&p, &q, Some(&delta)).unwrap()[0];
            let dp = (plus.p - minus.p) / (2.0 * h);
            let dr = plus.rotation_error(&minus) / (2.0 * h);
            for a in 0..3 {
                assert!((dp[a] - j[(a, s)]).abs() < 1e-7, "source {s} axis {a}");
                assert!((dr[a] - j[(3 + a, s)]).abs() < 1e-7, "source {s} axis r{a}");
            }
        }
    }

    #[test]
    fn bad_poses_are_argument_errors() {
        let p = puma();
        let message = |q: &[f64]| match tool_frames(&p, q, None) {
            Err(Error::Argument { name, message }) => format!("{name}: {message}"),
            other => panic!("{other:?}"),
        };
        assert!(message(&[0.0; 7]).contains("expected 6 joint values per pose"));
        assert!(message(&[0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0]).contains("pose 1: joint 3"));
        let wrong = tool_frames(&p, &[0.0; 6], Some(&[0.0; 3]));
        assert!(matches!(wrong, Err(Error::Argument { .. })));
    }

    /// A problem judged at other poses analyses as a file listing them.
    #[test]
    fn with_poses_is_the_file_with_that_pose_list() {
        let p = puma();
        let q = [0.1, -0.2, 0.3, 0.4, -0.5, 0.6];
        let moved = p.with_poses(&q, "poses").unwrap();
        assert_eq!(moved.case_count(), 1);
        assert_eq!(moved.poses().unwrap().q(0), &q);
        assert_eq!(moved.case_name(0), "pose 1");
        let err = p.with_poses(&[0.0; 5], "poses").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("poses: expected at least one pose of 6"),
            "{err}"
        );
        let ur5 =
            Problem::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/ur5.toml")).unwrap();
        let outside = [0.0, 0.0, 0.0, 0.0, 7.0, 0.0];
        let err = ur5.with_poses(&outside, "poses").unwrap_err().to_string();
        assert!(
            err.contains("pose 1: joint 5: ")
                && err.contains("outside the joint limits [-360, 360] deg"),
            "{err}"
        );
    }
}
