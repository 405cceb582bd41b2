//! Constraint generation: the rounds of an allocation, one [`Rounds::step`] each.
//!
//! A round builds the program over the cases chosen so far ([`super::build`]), solves it, and
//! re-evaluates every case at its solution. Violated cases are added for the next round. When
//! none is violated the solution is restored to exact feasibility and certified
//! ([`super::certificate`]); an uncertified one is polished on its active set
//! ([`super::polish`]) and, failing that, re-solved with the program scaled at it and with
//! more careful solver settings, keeping the best certified candidate. Each step ends at a
//! [`Checkpoint`]: go on, or how the allocation ends.

use super::build::{Built, Layout, build};
use super::certificate::{Certificate, certify};
use super::lagrangian::{Multiplier, Variable};
use super::presolve::Presolved;
use super::rows::{CaseValues, Evaluator};
use super::{AllocateOptions, SolverFailure, SolverStats, polish, scale};
use crate::conic::{ConicSolution, SolveStatus, SolverSettings};
use crate::error::Error;
use crate::measures::Measure;

/// Re-solves, scaled at the latest solution, before a result whose optimality the certificate
/// cannot confirm is reported as unverified.
const MAX_REFINEMENTS: usize = 4;

/// Where a step of constraint generation leaves the allocation.
pub(crate) enum Checkpoint {
    /// Solve again: cases were added, or the program rescaled for a better certificate.
    Continue,
    /// The rounds are over.
    End(End),
}

/// How constraint generation ended.
pub(crate) enum End {
    /// The solver proved the targets unreachable.
    Infeasible,
    /// The solver gave up on a program.
    Failed(SolverFailure),
    /// The round limit came with cases still violated: the last solution, not a feasible one.
    RoundLimit(Box<Candidate>, usize),
    /// Every case meets every target: the best certified solution.
    Converged(Box<Candidate>),
}

/// A solution of a round: tolerances, the measures there, the program and its multipliers.
pub(crate) struct Candidate {
    pub t: Vec<f64>,
    pub values: Vec<CaseValues>,
    pub built: Built,
    pub solution: ConicSolution,
    pub multipliers: Vec<Multiplier>,
    /// Set once the candidate meets every target.
    pub certificate: Option<Certificate>,
}

/// The state of constraint generation between steps.
pub(crate) struct Rounds<'p> {
    pre: &'p Presolved<'p>,
    options: &'p AllocateOptions,
    settings: SolverSettings,
    /// The variables, rescaled after every round at its solution.
    layout: Layout,
    in_program: Vec<bool>,
    /// Cases to add before the next solve.
    chosen: Vec<usize>,
    refinements: usize,
    /// The best certified solution of the final case set over the refinements.
    best: Option<Candidate>,
    stats: SolverStats,
}

impl<'p> Rounds<'p> {
    pub fn new(pre: &'p Presolved<'p>, options: &'p AllocateOptions) -> Self {
        let eval = &pre.eval;
        let in_program = vec![false; eval.count];
        let chosen = eval.worst_cases(
            &pre.mid_values,
            options.generation.initial_poses.max(1),
            &in_program,
        );
        // The first program is scaled at an estimate of the optimum, not at the middle of the
        // bounds, where a steep cost curve is decades away from its value at the optimum.
        let mut layout = Layout {
            free: pre.layout.free.clone(),
            t_const: pre.layout.t_const.clone(),
        };
        let worst_mid = eval.worst_cases(&pre.mid_values, 1, &in_program)[0];
        layout.rescale_vars(&scale::estimate(eval, &layout, worst_mid));
        Rounds {
            pre,
            options,
            settings: options.solver,
            layout,
            in_program,
            chosen,
            refinements: 0,
            best: None,
            stats: pre.stats(std::time::Instant::now()),
        }
    }

    /// The statistics of the rounds so far.
    pub fn into_stats(self) -> SolverStats {
        self.stats
    }

    /// One round: solve the program over the chosen cases, and decide what comes next.
    pub fn step(&mut self) -> Result<Checkpoint, Error> {
        let solved = match self.solve()? {
            Ok(solved) => solved,
            Err(end) => return Ok(Checkpoint::End(end)),
        };
        let eval = &self.pre.eval;
        let more: Vec<usize> = eval
            .worst_cases(
                &solved.values,
                self.options.generation.poses_per_round.max(1),
                &self.in_program,
            )
            .into_iter()
            .filter(|&c| self.pre.violated(eval.ratio(c, &solved.values[c])))
            .collect();
        // The next program is scaled at this solution, where its cost and tolerances are O(1).
        self.layout.rescale(&solved.t);
        if !more.is_empty() {
            if self.stats.rounds < self.options.generation.max_rounds {
                self.chosen = more;
                return Ok(Checkpoint::Continue);
            }
            return Ok(Checkpoint::End(End::RoundLimit(
                Box::new(solved),
                more.len(),
            )));
        }
        let candidate = self.certified(solved);
        let kept = match self.best.take() {
            Some(b) if relative_gap(&b) <= relative_gap(&candidate) => b,
            _ => candidate,
        };
        let passed = kept.certificate.as_ref().is_some_and(|c| c.passed);
        if !passed && self.refinements < MAX_REFINEMENTS {
            self.refinements += 1;
            self.stats.refinements = self.refinements;
            self.chosen.clear();
            self.best = Some(kept);
            return Ok(Checkpoint::Continue);
        }
        Ok(Checkpoint::End(End::Converged(Box::new(kept))))
    }

    /// Build and solve the program over the chosen cases (retrying a solve that failed with
    /// careful settings); its solution, or the checkpoint the allocation ends at.
    fn solve(&mut self) -> Result<Result<Candidate, End>, Error> {
        for &c in &self.chosen {
            self.in_program[c] = true;
        }
        let eval = &self.pre.eval;
        let cases: Vec<usize> = (0..eval.count).filter(|&c| self.in_program[c]).collect();
        let built = build(eval, &self.layout, &cases);
        let mut solution = solve_program(&built, &self.settings.careful(self.refinements))?;
        if matches!(solution.status, SolveStatus::Failed(_)) && self.refinements == 0 {
            self.stats.effort += solution.effort;
            solution = solve_program(&built, &self.settings.careful(1))?;
        }
        let stats = &mut self.stats;
        stats.rounds += 1;
        stats.effort += solution.effort;
        stats.poses_used = cases.len();
        stats.variables = built.program.variables();
        stats.rows = built.program.rows();
        match &solution.status {
            SolveStatus::Solved | SolveStatus::AlmostSolved => {}
            SolveStatus::PrimalInfeasible => return Ok(Err(End::Infeasible)),
            SolveStatus::DualInfeasible => {
                return Ok(Err(End::Failed(SolverFailure::Unbounded)));
            }
            SolveStatus::Failed(s) => {
                return Ok(Err(End::Failed(SolverFailure::Stopped(s.clone()))));
            }
        }
        let mut t = self.layout.t_const.clone();
        for v in &built.vars {
            t[v.source] = (v.sigma * solution.x[v.u]).clamp(v.bounds.0, v.bounds.1);
        }
        let values = eval.evaluate_all(&t);
        let multipliers = multipliers(&built, &solution);
        Ok(Ok(Candidate {
            t,
            values,
            built,
            solution,
            multipliers,
            certificate: None,
        }))
    }

    /// A solution that meets every target, made exactly feasible, certified, and polished when
    /// that certifies better.
    fn certified(&self, solved: Candidate) -> Candidate {
        let eval = &self.pre.eval;
        let vars = &self.pre.certified;
        let (t, values) = restore_feasibility(eval, &solved.built, solved.t, solved.values);
        let certificate = certify(
            eval,
            vars,
            &t,
            &solved.multipliers,
            eval.worst_ratio(&values),
        );
        let candidate = Candidate {
            t,
            values,
            certificate: Some(certificate),
            ..solved
        };
        if candidate.certificate.as_ref().is_some_and(|c| c.passed) {
            return candidate;
        }
        polished(eval, vars, candidate)
    }
}

fn solve_program(built: &Built, settings: &SolverSettings) -> Result<ConicSolution, Error> {
    crate::conic::solve(&built.program, settings).map_err(Error::Solver)
}

fn relative_gap(c: &Candidate) -> f64 {
    c.certificate
        .as_ref()
        .map_or(f64::INFINITY, |c| c.relative_gap)
}

/// The candidate polished on its active set ([`polish`]), when that certifies better.
fn polished(eval: &Evaluator, vars: &[Variable], candidate: Candidate) -> Candidate {
    let Some((t, multipliers)) = polish::polish(eval, vars, &candidate.t, &candidate.multipliers)
    else {
        return candidate;
    };
    let values = eval.evaluate_all(&t);
    let (t, values) = restore_feasibility(eval, &candidate.built, t, values);
    let certificate = certify(eval, vars, &t, &multipliers, eval.worst_ratio(&values));
    if certificate.relative_gap < relative_gap(&candidate) {
        Candidate {
            t,
            values,
            multipliers,
            certificate: Some(certificate),
            ..candidate
        }
    } else {
        candidate
    }
}

/// The solver meets the targets to its feasibility tolerance, a hair above them; with a steep
/// cost curve that hair is worth more than the certificate's tolerance. The free tolerances
/// above their lower bounds are scaled down together, by the largest factor θ ≤ 1 that makes
/// every case meet every target (a secant search), so that the reported cost is that of a
/// feasible design: an upper bound on the optimum. The worst-case and RSS measures grow with
/// every tolerance, so only the cases over a target need evaluating; the paper's measure does
/// not, and every case is.
fn restore_feasibility(
    eval: &Evaluator,
    built: &Built,
    t: Vec<f64>,
    mut values: Vec<CaseValues>,
) -> (Vec<f64>, Vec<CaseValues>) {
    let over: Vec<usize> = if eval.settings.measure == Measure::Paper {
        (0..values.len()).collect()
    } else {
        (0..values.len())
            .filter(|&c| eval.ratio(c, &values[c]) > 1.0)
            .collect()
    };
    // The worst ratio over the cases of `over`, their values in its order.
    let worst = |v: &[CaseValues]| {
        over.iter()
            .zip(v)
            .map(|(&c, v)| eval.ratio(c, v))
            .fold(0.0, f64::max)
    };
    if over.is_empty() || eval.worst_ratio(&values) <= 1.0 {
        return (t, values);
    }
    let mut buf = eval.buffer();
    let mut at = |theta: f64| -> (Vec<f64>, Vec<CaseValues>) {
        let mut scaled = t.clone();
        for v in &built.vars {
            scaled[v.source] = (theta * t[v.source]).max(v.bounds.0);
        }
        let joint = eval.joint_only(&scaled);
        let vals = over
            .iter()
            .map(|&c| eval.values(c, &mut buf, &scaled, &joint))
            .collect::<Vec<_>>();
        (scaled, vals)
    };
    // Secant on r(θ) − (1 − margin), from θ = 1 and θ = 1/r(1); r is affine in θ without fixed
    // parts, and nearly so with them, so a few steps reach it.
    let goal = 1.0 - 4.0 * f64::EPSILON;
    let (mut theta0, mut r0) = (1.0, eval.worst_ratio(&values));
    let mut theta1 = goal / r0;
    for _ in 0..8 {
        let (scaled, vals) = at(theta1);
        let r1 = worst(&vals);
        if r1 <= 1.0 {
            for (&c, v) in over.iter().zip(vals) {
                values[c] = v;
            }
            return (scaled, values);
        }
        let next = if r1 != r0 {
            theta1 + (goal - r1) * (theta1 - theta0) / (r1 - r0)
        } else {
            theta1 * goal / r1
        };
        (theta0, r0) = (theta1, r1);
        theta1 = next.clamp(0.0, theta1);
    }
    (t, values)
}

/// Every accuracy constraint of a solved program with its multiplier in cost per unit of
/// measure: the scaled cone `(1, e/T)` carries `z₀` on its constant 1, so `λ = C z₀ / T`.
fn multipliers(built: &Built, solution: &ConicSolution) -> Vec<Multiplier> {
    built
        .blocks
        .iter()
        .map(|b| Multiplier {
            case: b.case,
            kind: b.kind,
            target: b.target,
            // d(m/T)²/dm = 2/T at m = T.
            dual: if b.squared { 2.0 } else { 1.0 } * built.norm * solution.z[b.row] / b.target,
        })
        .collect()
}
