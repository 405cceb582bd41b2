//! The validated problem: what every module past the parser may trust.
//!
//! A [`Problem`] is made only by reading a problem file ([`Problem::from_toml_str`],
//! [`Problem::from_path`]) or from another problem ([`Problem::with_tolerances_json`]), each of
//! which checks every rule of `problems/README.md`; its fields are private, so nothing downstream
//! checks it again. All quantities are SI (metres, radians). Sources are in the source order of
//! [`crate::error_model`] for chains, and in the file's parameter order for linear models.

use crate::cost::CostModel;
use crate::error::Error;
use crate::error_model::{JacobianWorkspace, Robot, Source};
use crate::kinematics::{Chain, JointKind};
use crate::measures::{Case, Distribution, Measure};
use crate::units::{Dimension, DisplayUnits};
use crate::workspace::{
    BoundOptions, Configuration, ImageOptions, JointBox, SearchOptions, TaskRegion,
};
use nalgebra::{DMatrix, Matrix6xX};
use std::path::{Path, PathBuf};

/// A validated problem.
#[derive(Clone, Debug)]
pub struct Problem {
    pub(super) name: String,
    pub(super) description: Option<String>,
    pub(super) citation: Option<String>,
    pub(super) file: String,
    pub(super) path: Option<PathBuf>,
    pub(super) units: DisplayUnits,
    pub(super) model: Model,
    pub(super) sources: Vec<SourceSpec>,
    pub(super) analysis: AnalysisSettings,
    pub(super) allocation: Option<AllocationSpec>,
    pub(super) workspace: Option<WorkspaceSpec>,
    pub(super) calibration: Option<super::CalibrationSpec>,
}

/// The `[workspace]` section: the region the targets must hold over, and how it is searched.
#[derive(Clone, Debug, PartialEq)]
pub struct WorkspaceSpec {
    /// The region.
    pub region: Region,
    /// `ε`: a pose is above a target `T` when its measure exceeds `T (1 + ε)`.
    pub tolerance: f64,
    /// Rounds of the exchange method at most.
    pub max_rounds: usize,
    /// The worst-pose search.
    pub search: SearchOptions,
    /// The statistical statement: uniform poses of the region.
    pub coverage: CoverageOptions,
    /// The certified bound (joint boxes only), if asked for.
    pub certify: Option<BoundOptions>,
    /// The line and column of the region's table in the problem file (`[workspace.task]`, or
    /// `[workspace]` for a joint box), for messages about the region found only when it is used.
    pub(crate) location: crate::error::Location,
}

/// A workspace region: a joint-space box, or a task-space region mapped to joint space.
#[derive(Clone, Debug, PartialEq)]
pub enum Region {
    /// Every joint within its range.
    Joints(JointBox),
    /// The tool within a task-space region, in a configuration.
    Task(TaskSpec),
}

/// A task-space region, the inverse-kinematics branches that count, and its sampling.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskSpec {
    /// The tool's point and orientation region.
    pub region: TaskRegion,
    /// The branches that count.
    pub configuration: Configuration,
    /// Task samples and the inverse kinematics that maps them to joint space.
    pub image: ImageOptions,
}

/// Uniform poses of a region for the statistical statement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CoverageOptions {
    /// How many.
    pub samples: usize,
    /// Their seed.
    pub seed: u64,
}

impl Default for CoverageOptions {
    /// 100,000 poses, seed 1: a fraction bound of 3e-5 when none is above the target.
    fn default() -> Self {
        CoverageOptions {
            samples: 100_000,
            seed: 1,
        }
    }
}

/// One error source of a problem: what it is, its tolerance, and how it is allocated.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceSpec {
    pub(super) source: Source,
    pub(super) tolerance: Option<f64>,
    pub(super) allocation: Option<Allocatable>,
}

/// How a free source is allocated: its bounds and its cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocatable {
    /// `(t_min, t_max)` (SI), `0 < t_min ≤ t_max`.
    pub bounds: (f64, f64),
    /// The cost of its tolerance.
    pub cost: CostModel,
}

impl SourceSpec {
    /// What the source perturbs, its name, group and dimension.
    pub fn source(&self) -> &Source {
        &self.source
    }

    /// Its name.
    pub fn name(&self) -> &str {
        &self.source.name
    }

    /// Length or angle.
    pub fn dimension(&self) -> Dimension {
        self.source.dimension
    }

    /// Its tolerance (SI, > 0), or `None` where the source is taken as exact.
    pub fn tolerance(&self) -> Option<f64> {
        self.tolerance
    }

    /// Its bounds and cost when it is free in the allocation; `None` when it is fixed at its
    /// tolerance (or exact), or when the problem has no allocation.
    pub fn allocation(&self) -> Option<&Allocatable> {
        self.allocation.as_ref()
    }

    /// A variable of the allocation.
    pub fn is_free(&self) -> bool {
        self.allocation.is_some()
    }
}

/// The model of a problem.
// One per problem, so the size difference between the variants costs nothing worth a Box.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Model {
    /// A serial kinematic chain and the poses it is judged at.
    Chain {
        /// The chain: DH or URDF frames.
        robot: Robot,
        /// The pose set (at least one pose), every pose within the joint limits.
        poses: PoseSet,
    },
    /// Named parameters and sensitivity rows given directly (assembly stack-ups).
    Linear {
        /// The requirements, each a set of sensitivity rows over the parameters.
        cases: Vec<LinearCase>,
    },
}

/// The poses of a chain: joint values in one flat array, and names generated where the file
/// numbers them (`pose 3`, `random 17`), so that a million poses cost their joint values only.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseSet {
    dof: usize,
    q: Vec<f64>,
    /// Poses from `[poses] list`, first, named `pose 1`, `pose 2`, ...
    listed: usize,
    /// Poses from `[poses.named]`, next, by their names.
    named: Vec<String>,
    /// Poses from `[poses.random]`, next, named `random 1`, ...; the poses after them were added
    /// by a workspace search, named `workspace 1`, ...
    random: usize,
}

impl PoseSet {
    /// An empty set of poses of `dof` joints.
    pub(super) fn new(dof: usize) -> Self {
        PoseSet {
            dof,
            q: Vec::new(),
            listed: 0,
            named: Vec::new(),
            random: 0,
        }
    }

    /// Adds a pose of `[poses] list`; listed poses come before every other.
    pub(super) fn push_listed(&mut self, q: &[f64]) {
        debug_assert!(self.named.is_empty() && self.len() == self.listed);
        self.q.extend_from_slice(q);
        self.listed += 1;
    }

    /// Adds a named pose; named poses come after the listed ones and before the random ones.
    pub(super) fn push_named(&mut self, name: String, q: &[f64]) {
        debug_assert_eq!(self.len(), self.listed + self.named.len());
        self.q.extend_from_slice(q);
        self.named.push(name);
    }

    /// Adds a random pose; random poses come after the listed and named ones.
    pub(super) fn push_random(&mut self, q: &[f64]) {
        debug_assert_eq!(self.len(), self.listed + self.named.len() + self.random);
        self.q.extend_from_slice(q);
        self.random += 1;
    }

    /// Adds a pose a workspace search found; these come last.
    fn push_found(&mut self, q: &[f64]) {
        debug_assert_eq!(q.len(), self.dof);
        self.q.extend_from_slice(q);
    }

    /// How many poses a workspace search added.
    pub fn found(&self) -> usize {
        self.len() - self.listed - self.named.len() - self.random
    }

    /// Number of poses.
    pub fn len(&self) -> usize {
        self.q.len() / self.dof.max(1)
    }

    /// True when there is no pose (never, in a validated problem).
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Joint values of pose `i` (rad for revolute, m for prismatic joints).
    pub fn q(&self, i: usize) -> &[f64] {
        &self.q[i * self.dof..(i + 1) * self.dof]
    }

    /// The name of pose `i` for reports: `pose 3`, the configuration's name, `random 17`.
    pub fn name(&self, i: usize) -> String {
        if i < self.listed {
            format!("pose {}", i + 1)
        } else if i < self.listed + self.named.len() {
            self.named[i - self.listed].clone()
        } else if i < self.listed + self.named.len() + self.random {
            format!("random {}", i - self.listed - self.named.len() + 1)
        } else {
            format!(
                "workspace {}",
                i - self.listed - self.named.len() - self.random + 1
            )
        }
    }

    /// A set of one pose, pose `i` of this one under its own name.
    pub(crate) fn single(&self, i: usize) -> PoseSet {
        PoseSet {
            dof: self.dof,
            q: self.q(i).to_vec(),
            listed: 0,
            named: vec![self.name(i)],
            random: 0,
        }
    }
}

/// One requirement of a linear model: output errors `e = S · δx` with `S` an m × P matrix.
///
/// Plays the role a pose plays for a chain: its rows are the "position" rows (one per output, in
/// metres per unit parameter error) and the accuracy measures treat them as the axes of a point.
#[derive(Clone, Debug)]
pub struct LinearCase {
    /// Its name.
    pub name: String,
    /// Sensitivity rows (m × P), SI per SI.
    pub rows: DMatrix<f64>,
}

/// Defaults of the analysis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalysisSettings {
    /// The measure `analyze` uses when none is given on the command line.
    pub measure: Measure,
    /// The distribution the RSS measure assumes.
    pub distribution: Distribution,
}

impl Default for AnalysisSettings {
    fn default() -> Self {
        AnalysisSettings {
            measure: Measure::Paper,
            distribution: Distribution::Uniform,
        }
    }
}

/// The `[allocation]` section's measure and targets; each free source's bounds and cost are in
/// its [`SourceSpec`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AllocationSpec {
    /// The measure the targets are stated in (default worst-case).
    pub measure: Measure,
    /// Position accuracy target (m), at every pose.
    pub target_position: f64,
    /// Orientation accuracy target (rad), if any.
    pub target_orientation: Option<f64>,
    /// Repeatability target (m), if any.
    pub target_repeatability: Option<f64>,
}

impl Problem {
    /// Short name (the file's `name`, else its stem).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Free text from the file.
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }

    /// Where the numbers come from (the file's `source`, a citation).
    pub fn citation(&self) -> Option<&str> {
        self.citation.as_deref()
    }

    /// What stands for the problem's file in messages: the name it was read under.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// An input error at `key` of this problem's file (no line: the problem as a whole does not
    /// serve the caller, for a part it lacks or a model it is not).
    pub(crate) fn input_error(&self, key: &str, message: impl Into<String>) -> Error {
        crate::error::InputError::at_key(&self.file, key, message).into()
    }

    /// The file it was read from, if it was read from a file.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// Units for display and for unitless quantities in the file.
    pub fn units(&self) -> DisplayUnits {
        self.units
    }

    /// The model: a kinematic chain with poses, or a linear sensitivity model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The DH chain, for a chain problem of the DH model.
    pub fn chain(&self) -> Option<&Chain> {
        self.robot().and_then(Robot::dh)
    }

    /// The chain of either model, for a chain problem.
    pub fn robot(&self) -> Option<&Robot> {
        match &self.model {
            Model::Chain { robot, .. } => Some(robot),
            Model::Linear { .. } => None,
        }
    }

    /// The poses, for a chain problem.
    pub fn poses(&self) -> Option<&PoseSet> {
        match &self.model {
            Model::Chain { poses, .. } => Some(poses),
            Model::Linear { .. } => None,
        }
    }

    /// The error sources, in source order.
    pub fn sources(&self) -> &[SourceSpec] {
        &self.sources
    }

    /// Every source's tolerance, in source order (`None` where exact).
    pub fn tolerances(&self) -> Vec<Option<f64>> {
        self.sources.iter().map(|s| s.tolerance).collect()
    }

    /// The index of the source called `name`.
    pub fn source_index(&self, name: &str) -> Option<usize> {
        self.sources.iter().position(|s| s.name() == name)
    }

    /// Defaults of `analyze`.
    pub fn analysis(&self) -> AnalysisSettings {
        self.analysis
    }

    /// The `[allocation]` section's measure and targets, if the file has one.
    pub fn allocation(&self) -> Option<&AllocationSpec> {
        self.allocation.as_ref()
    }

    /// Number of cases: poses of a chain, requirements of a linear model (at least one).
    pub fn case_count(&self) -> usize {
        match &self.model {
            Model::Chain { poses, .. } => poses.len(),
            Model::Linear { cases } => cases.len(),
        }
    }

    /// The name of case `i`.
    pub fn case_name(&self, i: usize) -> String {
        match &self.model {
            Model::Chain { poses, .. } => poses.name(i),
            Model::Linear { cases } => cases[i].name.clone(),
        }
    }

    /// The linear error model at case `i`: the position and orientation rows of the parameter
    /// Jacobian at pose `i` of a chain (the residual Jacobian after calibration when the problem
    /// has a `[calibration]`, [`crate::calibration`]), or the rows of requirement `i` of a linear
    /// model.
    ///
    /// # Panics
    /// If `i` is out of range.
    pub fn case(&self, i: usize, ws: &mut JacobianWorkspace) -> Case {
        match &self.model {
            Model::Chain { robot, poses } => {
                let q = poses.q(i);
                let mut j = Matrix6xX::zeros(robot.source_count());
                robot.parameter_jacobian_into(q, ws, &mut j);
                if let Some(c) = &self.calibration {
                    c.linear().residual_into(&mut j, &mut Vec::new());
                }
                let rows = |from: usize| DMatrix::from_fn(3, j.ncols(), |r, c| j[(from + r, c)]);
                Case {
                    q: Some(q.to_vec()),
                    position: rows(0),
                    orientation: Some(rows(3)),
                }
            }
            Model::Linear { cases } => Case {
                q: None,
                position: cases[i].rows.clone(),
                orientation: None,
            },
        }
    }

    /// The dimension of the joint variable of joint `j` of the chain (angle for revolute,
    /// length for prismatic joints).
    pub fn joint_dimension(&self, j: usize) -> Dimension {
        match self.robot().map(|r| r.joint_kind(j)) {
            Some(JointKind::Prismatic) => Dimension::Length,
            _ => Dimension::Angle,
        }
    }

    /// The same problem with other tolerances (already checked against this problem's rules by
    /// the caller: one per source, each `None` or positive and finite).
    pub(crate) fn with_tolerance_values(&self, tolerances: &[Option<f64>]) -> Problem {
        debug_assert_eq!(tolerances.len(), self.sources.len());
        let mut p = self.clone();
        for (s, &t) in p.sources.iter_mut().zip(tolerances) {
            debug_assert!(t.is_none_or(|t| t > 0.0 && t.is_finite()));
            s.tolerance = t;
        }
        p
    }

    /// The same problem judged at the poses `q` instead of its pose set (joint values pose after
    /// pose, rad or m), named `pose 1`, `pose 2`, ... as a `[poses] list`. Every pose needs one
    /// finite value per joint, within the joint limits; anything else is an argument error named
    /// `what` that says which pose and joint.
    pub fn with_poses(&self, q: &[f64], what: &str) -> Result<Problem, Error> {
        let Model::Chain { robot, .. } = &self.model else {
            return Err(Error::argument(
                what,
                format!("problem {:?} is a linear model without poses", self.name),
            ));
        };
        let n = robot.dof();
        if q.is_empty() || !q.len().is_multiple_of(n) {
            return Err(Error::argument(
                what,
                format!(
                    "expected at least one pose of {n} joint values (the chain has {n} joints), \
                     found {} values",
                    q.len()
                ),
            ));
        }
        let mut poses = PoseSet::new(n);
        for (i, pose) in q.chunks_exact(n).enumerate() {
            for (j, &v) in pose.iter().enumerate() {
                let bad = if !v.is_finite() {
                    Some("is not a finite number".to_string())
                } else {
                    robot
                        .joint_limits(j)
                        .filter(|&(lo, hi)| !(lo..=hi).contains(&v))
                        .map(|(lo, hi)| {
                            let unit = self.units.unit(self.joint_dimension(j)).si();
                            format!(
                                "{} is outside the joint limits [{}, {}] {}",
                                v / unit,
                                lo / unit,
                                hi / unit,
                                self.units.symbol(self.joint_dimension(j))
                            )
                        })
                };
                if let Some(why) = bad {
                    return Err(Error::argument(
                        what,
                        format!("pose {}: joint {}: {why}", i + 1, j + 1),
                    ));
                }
            }
            poses.push_listed(pose);
        }
        let mut p = self.clone();
        p.model = Model::Chain {
            robot: robot.clone(),
            poses,
        };
        Ok(p)
    }

    /// The same problem with `found` (poses of the chain, within its limits) added to its pose
    /// set, named `workspace 1`, ...
    pub(crate) fn with_poses_added(&self, found: &[Vec<f64>]) -> Problem {
        let mut p = self.clone();
        if let Model::Chain { poses, .. } = &mut p.model {
            for q in found {
                poses.push_found(q);
            }
        }
        p
    }

    /// The `[workspace]` section, if the file has one (chains only).
    pub fn workspace(&self) -> Option<&WorkspaceSpec> {
        self.workspace.as_ref()
    }

    /// The same problem judged at case `i` alone, without its allocation.
    pub(crate) fn single_case(&self, i: usize) -> Problem {
        let model = match &self.model {
            Model::Chain { robot, poses } => Model::Chain {
                robot: robot.clone(),
                poses: poses.single(i),
            },
            Model::Linear { cases } => Model::Linear {
                cases: vec![cases[i].clone()],
            },
        };
        Problem {
            name: self.name.clone(),
            description: self.description.clone(),
            citation: self.citation.clone(),
            file: self.file.clone(),
            path: self.path.clone(),
            units: self.units,
            model,
            sources: self
                .sources
                .iter()
                .map(|s| SourceSpec {
                    allocation: None,
                    ..s.clone()
                })
                .collect(),
            analysis: self.analysis,
            allocation: None,
            workspace: None,
            calibration: self.calibration.clone(),
        }
    }

    /// The `[calibration]` section, if the file has one (chains only).
    pub fn calibration(&self) -> Option<&super::CalibrationSpec> {
        self.calibration.as_ref()
    }

    /// The residual-Jacobian transform of the calibration, for row buffers.
    pub(crate) fn jacobian_transform(
        &self,
    ) -> Option<std::sync::Arc<dyn crate::measures::JacobianTransform>> {
        self.calibration.as_ref().map(|c| {
            let arc: std::sync::Arc<dyn crate::measures::JacobianTransform> = c.linear_arc();
            arc
        })
    }

    /// The same problem without its calibration: the robot as built, uncompensated.
    pub fn uncalibrated(&self) -> Problem {
        Problem {
            calibration: None,
            ..self.clone()
        }
    }
}
