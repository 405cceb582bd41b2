//! The targets over a whole workspace region, not only at the poses of the pose set.
//!
//! An allocation meets its targets at the poses of its program; its optimum sits on a few
//! binding poses, so a pose of the region a little worse than those breaks the design. This
//! module states and enforces the targets over the problem's `[workspace]` region:
//!
//! * [`survey`]: for given tolerances, the worst pose of the region for each target (a
//!   space-filling set of starts, the best refined by local ascent; [`crate::workspace`]), a
//!   statistical statement from independent uniform poses (with none above, the fraction of the
//!   region above is below `3/N` at 95 % confidence), and a certified upper bound where one was
//!   asked for (joint boxes only);
//! * [`allocate()`]: the exchange method. Allocate on the pose set; survey the region under the
//!   new tolerances; add every pose whose measure exceeds its target `T` by more than `T ε`
//!   (the worst pose, the other local maxima, the worst uniform sample) to the pose set, and
//!   allocate again, reusing constraint generation; until the survey finds none. Each round's
//!   maxima seed the next round's local searches, so a maximum that moved with the tolerances is
//!   found again.
//!
//! The result is optimal for the poses in the final program (its certificate says so), and meets
//! the targets over the region as far as the survey can tell: the statement says how far that is.

use crate::allocate::{self, AllocateOptions, Allocation, Status};
use crate::error::{Error, InputError};
use crate::error_model::Robot as Chain;
use crate::measures::Settings;
use crate::problem::{Problem, Region, WorkspaceSpec};
use crate::workspace::{
    Certificate, CoverageBound, Objective, Target, TaskImage, TaskSample, TaskSearch, Tolerances,
    UnreachablePose, WorkspaceError, WorstPose, certify, sample_coverage, task_image,
    worst_pose_in_task_region_seeded, worst_pose_seeded,
};

/// The region's figures for one target.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetSurvey {
    /// Which target.
    pub target: Target,
    /// The target value `T` (m or rad) the region was judged against; `None` in an analysis,
    /// where the statement's threshold is the worst value found.
    pub limit: Option<f64>,
    /// The worst pose found, the next local maxima, and what the search looked at.
    pub worst: WorstPose,
    /// The statement from independent uniform poses of the region: how many exceeded the
    /// threshold (`T (1 + ε)`, or the search's worst value), and the bound on the fraction above.
    pub coverage: CoverageBound,
    /// The certified upper bound, when `[workspace.certify]` asks for it.
    pub certificate: Option<Certificate>,
}

impl TargetSurvey {
    /// The largest value seen: the search's worst or a uniform sample above it.
    pub fn max_value(&self) -> f64 {
        self.worst.worst.value.max(self.coverage.max_value)
    }
}

/// What a task region's poses are: its image by the inverse kinematics (the search's starts),
/// and the uniform task samples of the statement.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskSummary {
    /// The image's samples.
    pub image: SampleSummary,
    /// The statement's samples (those unreachable are not counted in it).
    pub coverage: SampleSummary,
}

/// A set of task samples, each solved by the inverse kinematics.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleSummary {
    /// Task samples drawn.
    pub drawn: usize,
    /// Their joint-space poses: every solution in the configuration.
    pub solutions: usize,
    /// The samples the robot cannot reach in the configuration.
    pub unreachable: Vec<UnreachablePose>,
}

/// The region's figures for given tolerances.
#[derive(Clone, Debug, PartialEq)]
pub struct Survey {
    /// The measure.
    pub settings: Settings,
    /// One per target judged.
    pub targets: Vec<TargetSurvey>,
    /// For a task region, its image and its unreachable samples.
    pub task: Option<TaskSummary>,
}

/// One round of the exchange method.
#[derive(Clone, Debug, PartialEq)]
pub struct ExchangeRound {
    /// The allocation's cost over the poses of this round's program.
    pub cost: Option<f64>,
    /// Poses in the pose set this round (the file's and those added before).
    pub poses: usize,
    /// The region's largest measure / target under this round's tolerances; `None` when the
    /// round's allocation has no solution.
    pub worst_ratio: Option<f64>,
    /// Poses above `T (1 + ε)` added for the next round.
    pub added: usize,
}

/// An allocation over a workspace region.
#[derive(Clone, Debug)]
pub struct RegionAllocation {
    /// The last round's allocation, [`Status::Unverified`] when the region still has poses
    /// above target.
    pub allocation: Allocation,
    /// How the rounds went.
    pub region: RegionOutcome,
}

/// How an allocation over a workspace region went.
#[derive(Clone, Debug)]
pub struct RegionOutcome {
    /// The problem with the poses the rounds added (named `workspace 1`, ...): the allocation's
    /// cases, the check and the Monte Carlo are this problem's.
    pub problem: Problem,
    /// Every round, first to last.
    pub rounds: Vec<ExchangeRound>,
    /// The region's figures under the last round's tolerances; `None` when the last allocation
    /// has no solution.
    pub survey: Option<Survey>,
    /// The survey found no pose above `T (1 + ε)`.
    pub converged: bool,
    /// `ε`.
    pub tolerance: f64,
}

impl RegionOutcome {
    /// The cost of the first round: the allocation over the file's pose set alone.
    pub fn pose_set_cost(&self) -> Option<f64> {
        self.rounds.first().and_then(|r| r.cost)
    }
}

/// A region ready to search: a joint box, or a task region with its image and coverage sample
/// (which do not depend on the tolerances, so are made once).
enum Prepared<'a> {
    Joints(&'a crate::workspace::JointBox),
    Task {
        spec: &'a crate::problem::TaskSpec,
        image: TaskImage,
        sample: TaskSample,
    },
}

/// The chain and workspace of `problem`, or the error that it has none.
fn region_of(problem: &Problem) -> Result<(&Chain, &WorkspaceSpec), Error> {
    match (problem.robot(), problem.workspace()) {
        (Some(chain), Some(spec)) => Ok((chain, spec)),
        _ => Err(problem.input_error(
            "workspace",
            format!(
                "problem {:?} has no [workspace] section: give the region the targets must hold over",
                problem.name()
            ),
        )),
    }
}

/// A workspace computation that failed on the problem's region: an input error of its
/// `[workspace]` section.
fn region_error(problem: &Problem, e: WorkspaceError) -> Error {
    let spec = problem.workspace();
    let key = match spec.map(|w| &w.region) {
        Some(Region::Task(_)) => "workspace.task",
        _ => "workspace",
    };
    InputError {
        file: problem.file().to_string(),
        location: spec.map(|w| w.location),
        key: Some(key.to_string()),
        message: e.to_string(),
    }
    .into()
}

fn prepare<'a>(
    problem: &Problem,
    chain: &Chain,
    spec: &'a WorkspaceSpec,
) -> Result<Prepared<'a>, Error> {
    Ok(match &spec.region {
        Region::Joints(b) => Prepared::Joints(b),
        Region::Task(task) => {
            let image = task_image(chain, &task.region, &task.configuration, &task.image)
                .map_err(|e| region_error(problem, e))?;
            let sample = TaskSample::draw(
                chain,
                &task.region,
                &task.configuration,
                spec.coverage.samples,
                spec.coverage.seed,
                &task.image.ik,
            )
            .map_err(|e| region_error(problem, e))?;
            Prepared::Task {
                spec: task,
                image,
                sample,
            }
        }
    })
}

/// The region's figures for `tolerances` (one per source, SI; `None` is exact) under
/// `settings`, for each `(target, limit)`; `seeds` are refined by local ascent besides the best
/// starts; the certified bound only `with_certificate`.
#[allow(clippy::too_many_arguments)]
fn survey_prepared(
    problem: &Problem,
    chain: &Chain,
    spec: &WorkspaceSpec,
    prepared: &Prepared<'_>,
    tolerances: &[Option<f64>],
    settings: Settings,
    targets: &[(Target, Option<f64>)],
    seeds: &[Vec<f64>],
    with_certificate: bool,
) -> Result<Survey, Error> {
    let err = |e| region_error(problem, e);
    let tol = Tolerances::new(chain, tolerances).map_err(err)?;
    let mut out = Vec::with_capacity(targets.len());
    for &(target, limit) in targets {
        let objective = Objective::new(chain, settings, target, &tol).map_err(err)?;
        let worst = match prepared {
            Prepared::Joints(b) => worst_pose_seeded(chain, b, &objective, seeds, &spec.search),
            Prepared::Task {
                spec: task, image, ..
            } => worst_pose_in_task_region_seeded(
                chain,
                &TaskSearch {
                    region: &task.region,
                    configuration: &task.configuration,
                    image,
                    ik: &task.image.ik,
                },
                &objective,
                seeds,
                &spec.search,
            ),
        }
        .map_err(err)?;
        let threshold = limit.map_or(worst.worst.value, |t| t * (1.0 + spec.tolerance));
        let coverage = match prepared {
            Prepared::Joints(b) => sample_coverage(
                chain,
                b,
                &objective,
                threshold,
                spec.coverage.samples,
                spec.coverage.seed,
            )
            .map_err(err)?,
            Prepared::Task { sample, .. } => {
                sample
                    .coverage(chain, &objective, threshold)
                    .map_err(err)?
                    .reachable
            }
        };
        let certificate = match (prepared, &spec.certify) {
            (Prepared::Joints(b), Some(options)) if with_certificate => {
                Some(certify(chain, b, &objective, options).map_err(err)?)
            }
            _ => None,
        };
        out.push(TargetSurvey {
            target,
            limit,
            worst,
            coverage,
            certificate,
        });
    }
    let task = match prepared {
        Prepared::Joints(_) => None,
        Prepared::Task { image, sample, .. } => Some(TaskSummary {
            image: SampleSummary {
                drawn: image.samples,
                solutions: image.poses.len(),
                unreachable: image.unreachable.clone(),
            },
            coverage: SampleSummary {
                drawn: sample.drawn,
                solutions: sample.reached.iter().map(Vec::len).sum(),
                unreachable: sample.unreachable.clone(),
            },
        }),
    };
    Ok(Survey {
        settings,
        targets: out,
        task,
    })
}

/// The accuracy of the problem's tolerances over its `[workspace]` region: position,
/// orientation and repeatability under `settings`, each the worst pose found with the
/// statement of how far the search looked.
pub fn survey(problem: &Problem, settings: Settings) -> Result<Survey, Error> {
    let (chain, spec) = region_of(problem)?;
    let prepared = prepare(problem, chain, spec)?;
    let targets = Target::ALL.map(|t| (t, None));
    survey_prepared(
        problem,
        chain,
        spec,
        &prepared,
        &problem.tolerances(),
        settings,
        &targets,
        &[],
        true,
    )
}

/// The targets of an allocation, as the region judges them.
fn judged(a: &Allocation) -> Vec<(Target, Option<f64>)> {
    let mut t = vec![(Target::Position, Some(a.targets.position))];
    if let Some(o) = a.targets.orientation {
        t.push((Target::Orientation, Some(o)));
    }
    if let Some(r) = a.targets.repeatability {
        t.push((Target::Repeatability, Some(r)));
    }
    t
}

/// The cheapest tolerances that meet the targets over the problem's `[workspace]` region, by
/// the exchange method (see the module docs). A solution whose region still has poses above
/// target when the rounds end is [`Status::Unverified`].
pub fn allocate(problem: &Problem, options: &AllocateOptions) -> Result<RegionAllocation, Error> {
    let (chain, spec) = region_of(problem)?;
    let prepared = prepare(problem, chain, spec)?;
    let mut current = problem.clone();
    let mut seeds: Vec<Vec<f64>> = Vec::new();
    let mut rounds = Vec::new();
    let (mut allocation, survey, converged) = loop {
        let allocation = allocate::solve(&current, options)?;
        let poses = current.case_count();
        if !allocation.status.has_solution() {
            rounds.push(ExchangeRound {
                cost: allocation.total_cost,
                poses,
                worst_ratio: None,
                added: 0,
            });
            break (allocation, None, false);
        }
        let survey_with = |certificate: bool| {
            survey_prepared(
                &current,
                chain,
                spec,
                &prepared,
                &allocation.tolerance_vector(),
                allocation.settings,
                &judged(&allocation),
                &seeds,
                certificate,
            )
        };
        let survey = survey_with(false)?;
        let mut found: Vec<Vec<f64>> = Vec::new();
        let mut worst_ratio: f64 = 0.0;
        for t in &survey.targets {
            let limit = t.limit.expect("an allocation's targets have values");
            let over = |v: f64| v > limit * (1.0 + spec.tolerance);
            worst_ratio = worst_ratio.max(t.max_value() / limit);
            for m in std::iter::once(&t.worst.worst).chain(&t.worst.others) {
                if over(m.value) {
                    found.push(m.q.clone());
                }
            }
            if over(t.coverage.max_value) && !t.coverage.max_pose.is_empty() {
                found.push(t.coverage.max_pose.clone());
            }
        }
        let converged = found.is_empty();
        let last = converged || rounds.len() + 1 >= spec.max_rounds;
        rounds.push(ExchangeRound {
            cost: allocation.total_cost,
            poses,
            worst_ratio: Some(worst_ratio),
            added: if last { 0 } else { found.len() },
        });
        if last {
            let survey = if spec.certify.is_some() {
                survey_with(true)?
            } else {
                survey
            };
            break (allocation, Some(survey), converged);
        }
        current = current.with_poses_added(&found);
        seeds.extend(found);
    };
    if allocation.status.has_solution() && !converged {
        allocation.status = Status::Unverified;
    }
    Ok(RegionAllocation {
        allocation,
        region: RegionOutcome {
            problem: current,
            rounds,
            survey,
            converged,
            tolerance: spec.tolerance,
        },
    })
}
