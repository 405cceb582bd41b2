//! A certified upper bound of a measure over a joint box: branch and bound with interval
//! enclosures of the parameter Jacobian.
//!
//! *Bound of one box* `B` with centre `c` and half-widths `r`, from the enclosure of `J` over `B`
//! ([`ChainModel::jacobian_enclosure`]) and of every `∂J/∂qₖ` derived from it
//! ([`super::jacobian_derivative_enclosure`]); the smaller of
//!
//! * the natural extension: every entry of `R` at its largest magnitude
//!   ([`Objective::squared_upper_bound`]), and
//! * the mean-value form `m²(c) + Σₖ |∂m²/∂qₖ|(B) · rₖ`, with `m²(c)` bounded through the
//!   enclosure of `J` at the point `c` (so its rounding is accounted for) and `∂m²/∂qₖ` enclosed
//!   over `B` ([`Objective::squared_derivative_enclosure`]). It holds by the mean-value theorem
//!   for the smooth measures, and by Lebourg's mean-value theorem with Clarke's generalised
//!   gradient for the worst-case measure, whose |·| the sign enclosure `[−1, 1]` covers. Near an
//!   interior maximum the gradient's enclosure shrinks to about 0, so this form is second order
//!   there while the natural one is first order,
//!
//! then the square root, rounded up. A box's bound is also never above its parent's.
//!
//! *Branching*: the open box with the largest bound is split in two across the joint of the
//! largest `rₖ · |∂m²/∂qₖ|(B)`: its width times the largest rate at which the measure can change
//! along it, the "angle × lever arm" of that joint in the measure's own terms (for a revolute
//! joint and a position target, the rate is the lever arm of the sources it carries times their
//! tolerances). Boxes whose bound is below the best value found are dropped: they cannot hold a
//! larger one.
//!
//! *Lower bounds*: a worst-pose search before the first box ([`super::worst_pose`]), the value at
//! the centre of every box bounded, and a local ascent from every centre that improves on the
//! best.
//!
//! *Stop*: when the largest open bound is within `gap` of the best value (`(U − L)/L ≤ gap`), or
//! at the box or time budget. The certificate is then `U = max(L, largest open bound)`: every pose
//! of the region is in an open box or in one dropped below `L`.

use super::WorkspaceError;
use super::ascent::{Ascent, BoxDomain};
use super::interval::Interval;
use super::measure::{Objective, Scratch};
use super::model::{ChainModel, MotionTable};
use super::region::JointBox;
use super::search::{SearchCoverage, SearchOptions, check_box, worst_pose};
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::time::{Duration, Instant};

/// Budgets and target of the branch and bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundOptions {
    /// Relative gap `(U − L)/L` at which to stop.
    pub gap: f64,
    /// Boxes to bound at most.
    pub max_boxes: usize,
    /// Wall-clock time at most.
    pub max_time: Duration,
    /// The worst-pose search that gives the first lower bound.
    pub search: SearchOptions,
}

impl Default for BoundOptions {
    /// A 1 % gap, at most a million boxes or 10 s, after the default worst-pose search.
    fn default() -> Self {
        BoundOptions {
            gap: 0.01,
            max_boxes: 1_000_000,
            max_time: Duration::from_secs(10),
            search: SearchOptions::default(),
        }
    }
}

/// Why the branch and bound stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoundStop {
    /// The gap was reached.
    GapReached,
    /// The box budget ran out first.
    BoxBudget,
    /// The time budget ran out first.
    TimeBudget,
}

/// The outcome of the branch and bound.
#[derive(Clone, Debug, PartialEq)]
pub struct Certificate {
    /// No pose of the region has a larger measure (m or rad), up to the linear model.
    pub upper_bound: f64,
    /// The largest value found at a pose.
    pub best_value: f64,
    /// That pose.
    pub best_pose: Vec<f64>,
    /// `(upper_bound − best_value) / best_value` (0 when both are 0).
    pub gap: f64,
    /// Boxes bounded.
    pub boxes: usize,
    /// Boxes still open at the end.
    pub open_boxes: usize,
    /// Wall-clock time, the first search included.
    pub elapsed: Duration,
    /// Why it stopped.
    pub stop: BoundStop,
    /// What the first worst-pose search looked at.
    pub search: SearchCoverage,
}

/// The bound of one box.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxBound {
    /// An upper bound of the measure over the box.
    pub upper: f64,
    /// The measure at the box's centre.
    pub centre_value: f64,
    /// The box's centre.
    pub centre: Vec<f64>,
    /// The joint to split the box across.
    pub split_joint: usize,
    /// The part of the box that can hold its maximum: the box, or a face of it where the measure
    /// is monotone along some joints.
    pub region: JointBox,
}

/// Bounds the measure over the box `[lo, hi]`. `root_widths` breaks ties in the choice of the
/// split joint when the measure does not change along any joint.
pub fn box_bound<M: ChainModel>(
    model: &M,
    table: &MotionTable,
    objective: &Objective,
    region: &JointBox,
    root_widths: &[f64],
    scratch: &mut Scratch<M>,
) -> BoxBound {
    let (mut lo, mut hi) = (region.lo().to_vec(), region.hi().to_vec());
    let mut ij = model.jacobian_enclosure(&lo, &hi);
    let mut d2 = objective.squared_derivative_enclosure(table, &ij);
    // Monotonicity: where m² rises (falls) along a joint over the whole box, its maximum over the
    // box is on the upper (lower) face, and the box is replaced by that face.
    let mut reduced = false;
    for k in 0..lo.len() {
        if hi[k] > lo[k] {
            if d2[k].lo() > 0.0 {
                lo[k] = hi[k];
                reduced = true;
            } else if d2[k].hi() < 0.0 {
                hi[k] = lo[k];
                reduced = true;
            }
        }
    }
    if reduced {
        ij = model.jacobian_enclosure(&lo, &hi);
        d2 = objective.squared_derivative_enclosure(table, &ij);
    }
    let natural = objective.squared_upper_bound(&ij);
    let centre: Vec<f64> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * a + 0.5 * b).collect();
    let at_centre = objective.squared_upper_bound(&model.jacobian_enclosure(&centre, &centre));
    let mut mean_value = Interval::point(at_centre);
    let mut split_joint = None;
    let mut best_score = 0.0;
    for k in 0..lo.len() {
        let r = Interval::point(hi[k] - centre[k])
            .hull(Interval::point(centre[k] - lo[k]))
            .mag()
            .next_up();
        let term = Interval::point(d2[k].mag()) * Interval::point(r);
        mean_value = mean_value + term;
        if term.hi() > best_score {
            best_score = term.hi();
            split_joint = Some(k);
        }
    }
    let squared = natural.min(mean_value.hi());
    let upper = Interval::point(squared).sqrt().hi();
    let split_joint = split_joint.unwrap_or_else(|| {
        (0..lo.len())
            .max_by(|&a, &b| {
                let rel = |k: usize| {
                    if root_widths[k] > 0.0 {
                        (hi[k] - lo[k]) / root_widths[k]
                    } else {
                        0.0
                    }
                };
                rel(a).total_cmp(&rel(b))
            })
            .unwrap_or(0)
    });
    let centre_value = objective.value(model, &centre, scratch);
    BoxBound {
        upper,
        centre_value,
        centre,
        split_joint,
        region: JointBox::from_bounds(lo, hi),
    }
}

/// An open box, ordered by its bound.
struct OpenBox {
    region: JointBox,
    upper: f64,
    split_joint: usize,
}

impl PartialEq for OpenBox {
    fn eq(&self, other: &Self) -> bool {
        self.upper == other.upper
    }
}
impl Eq for OpenBox {}
impl PartialOrd for OpenBox {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for OpenBox {
    fn cmp(&self, other: &Self) -> Ordering {
        self.upper.total_cmp(&other.upper)
    }
}

/// Boxes split per round: enough to keep every core busy, few enough that the round's choice
/// stays close to best-first.
const BATCH: usize = 32;

enum Checkpoint {
    Continue,
    Stop(BoundStop),
}

/// The branch and bound in progress.
struct BranchAndBound<'a, M: ChainModel> {
    model: &'a M,
    objective: &'a Objective,
    root: &'a JointBox,
    root_widths: Vec<f64>,
    table: MotionTable,
    options: &'a BoundOptions,
    queue: BinaryHeap<OpenBox>,
    best_value: f64,
    best_pose: Vec<f64>,
    boxes: usize,
    started: Instant,
}

impl<'a, M: ChainModel> BranchAndBound<'a, M> {
    fn new(
        model: &'a M,
        objective: &'a Objective,
        root: &'a JointBox,
        options: &'a BoundOptions,
        best_value: f64,
        best_pose: Vec<f64>,
        started: Instant,
    ) -> Self {
        let mut bb = BranchAndBound {
            model,
            objective,
            root,
            root_widths: root.widths(),
            table: model.motions(),
            options,
            queue: BinaryHeap::new(),
            best_value,
            best_pose,
            boxes: 0,
            started,
        };
        let children = bb.bound_all(vec![(root.clone(), f64::INFINITY)]);
        bb.admit(children);
        bb
    }

    /// The certificate's bound now: every pose is in an open box or in one dropped below the
    /// best value.
    fn upper_bound(&self) -> f64 {
        self.queue
            .peek()
            .map_or(self.best_value, |b| b.upper.max(self.best_value))
    }

    fn gap(&self) -> f64 {
        let u = self.upper_bound();
        if u <= self.best_value {
            0.0
        } else if self.best_value > 0.0 {
            (u - self.best_value) / self.best_value
        } else {
            f64::INFINITY
        }
    }

    fn step(&mut self) -> Checkpoint {
        if self.gap() <= self.options.gap {
            return Checkpoint::Stop(BoundStop::GapReached);
        }
        if self.boxes >= self.options.max_boxes {
            return Checkpoint::Stop(BoundStop::BoxBudget);
        }
        if self.started.elapsed() >= self.options.max_time {
            return Checkpoint::Stop(BoundStop::TimeBudget);
        }
        let halves = self.split_best();
        let children = self.bound_all(halves);
        self.improve_lower_bound(&children);
        self.admit(children);
        Checkpoint::Continue
    }

    /// Takes up to [`BATCH`] of the boxes with the largest bounds that still matter (above the
    /// gap) and splits each across its joint; each half keeps its parent's bound as a cap.
    fn split_best(&mut self) -> Vec<(JointBox, f64)> {
        let threshold = self.best_value * (1.0 + self.options.gap);
        let mut halves = Vec::with_capacity(2 * BATCH);
        while halves.len() < 2 * BATCH {
            match self.queue.peek() {
                Some(b) if b.upper > threshold => {}
                _ => break,
            }
            let b = self.queue.pop().expect("peeked");
            let (left, right) = b.region.split(b.split_joint);
            halves.push((left, b.upper));
            halves.push((right, b.upper));
        }
        halves
    }

    /// Bounds boxes in parallel; each result is capped by its parent's bound.
    fn bound_all(&mut self, boxes: Vec<(JointBox, f64)>) -> Vec<(OpenBox, BoxBound)> {
        self.boxes += boxes.len();
        let (model, table, objective, widths) =
            (self.model, &self.table, self.objective, &self.root_widths);
        boxes
            .into_par_iter()
            .map_init(
                || Scratch::new(model),
                |scratch, (region, cap)| {
                    let bound = box_bound(model, table, objective, &region, widths, scratch);
                    let open = OpenBox {
                        upper: bound.upper.min(cap),
                        split_joint: bound.split_joint,
                        region: bound.region.clone(),
                    };
                    (open, bound)
                },
            )
            .collect()
    }

    /// The best centre of this round, refined by a local ascent if it beats the best value.
    fn improve_lower_bound(&mut self, children: &[(OpenBox, BoxBound)]) {
        let Some((_, best)) = children
            .iter()
            .max_by(|a, b| a.1.centre_value.total_cmp(&b.1.centre_value))
        else {
            return;
        };
        if best.centre_value <= self.best_value {
            return;
        }
        let domain = BoxDomain::new(self.root);
        let mut scratch = Scratch::new(self.model);
        let refined = Ascent::new(
            self.model,
            self.objective,
            &domain,
            &mut scratch,
            best.centre.clone(),
            self.options.search.max_iterations,
        )
        .run();
        self.best_value = refined.value;
        self.best_pose = refined.q;
    }

    /// Keeps the boxes that may still hold a value above the best.
    fn admit(&mut self, children: Vec<(OpenBox, BoxBound)>) {
        for (open, bound) in children {
            if bound.centre_value > self.best_value {
                self.best_value = bound.centre_value;
                self.best_pose = bound.centre;
            }
            if open.upper > self.best_value {
                self.queue.push(open);
            }
        }
    }

    fn finish(self, stop: BoundStop, search: SearchCoverage) -> Certificate {
        Certificate {
            upper_bound: self.upper_bound(),
            gap: self.gap(),
            best_value: self.best_value,
            best_pose: self.best_pose,
            boxes: self.boxes,
            open_boxes: self.queue.len(),
            elapsed: self.started.elapsed(),
            stop,
            search,
        }
    }
}

/// Certifies an upper bound of `objective` over the joint box `region` (see the module
/// documentation for the method and its constants).
///
/// ```
/// use tolalloc::kinematics::{Chain, Convention, Link};
/// use tolalloc::measures::{Distribution, Measure, Settings};
/// use tolalloc::workspace::{BoundOptions, JointBox, Objective, Target, Tolerances, certify};
/// let arm = Chain::new(Convention::Standard, vec![Link::revolute(0.0, 0.4, 0.0, 0.0); 2]);
/// let t = Tolerances::from_values(&arm, &[1e-5; 13]).unwrap();
/// let settings = Settings { measure: Measure::WorstCase, distribution: Distribution::Uniform };
/// let objective = Objective::new(&arm, settings, Target::Position, &t).unwrap();
/// let c = certify(&arm, &JointBox::full(&arm).unwrap(), &objective, &BoundOptions::default()).unwrap();
/// assert!(c.gap <= 0.01 && c.upper_bound >= c.best_value);
/// ```
pub fn certify<M: ChainModel>(
    model: &M,
    region: &JointBox,
    objective: &Objective,
    options: &BoundOptions,
) -> Result<Certificate, WorkspaceError> {
    check_box(model, region)?;
    objective.check(model)?;
    if !(options.gap.is_finite() && options.gap >= 0.0) {
        return Err(WorkspaceError::Option {
            name: "gap",
            requirement: "a finite non-negative number",
            found: options.gap.to_string(),
        });
    }
    let started = Instant::now();
    let seed = worst_pose(model, region, objective, &options.search)?;
    let mut bb = BranchAndBound::new(
        model,
        objective,
        region,
        options,
        seed.worst.value,
        seed.worst.q,
        started,
    );
    loop {
        if let Checkpoint::Stop(stop) = bb.step() {
            return Ok(bb.finish(stop, seed.coverage));
        }
    }
}
