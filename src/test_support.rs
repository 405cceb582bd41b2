//! Problems for the unit tests, built from data in code but made the one way a [`Problem`] is
//! made: written as a problem file and read back, so every test problem passes the rules of
//! the file format. Quantities are written in metres and radians with Rust's shortest
//! round-trip formatting, so the problem holds exactly the numbers given.

use crate::allocate::Targets;
use crate::cost::CostModel;
use crate::error_model::{Group, Robot, sources};
use crate::keyword::Keyword;
use crate::kinematics::{Chain, Convention, Frame, JointKind, Link};
use crate::measures::Measure;
use crate::problem::Problem;
use crate::units::Dimension;
use nalgebra::{DMatrix, Matrix6xX, Vector3};
use proptest::prelude::*;
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::fmt::Write;

/// The `[allocation]` of a test problem: one entry per source for `free`, `bounds` and `costs`
/// (ignored where the source is not free).
#[derive(Clone, Debug)]
pub(crate) struct Allocation {
    pub measure: Measure,
    pub targets: Targets,
    pub free: Vec<bool>,
    pub bounds: Vec<(f64, f64)>,
    pub costs: Vec<CostModel>,
}

impl Allocation {
    /// Every source free, worst case unless `measure` says otherwise.
    pub fn all_free(
        measure: Measure,
        target: f64,
        bounds: Vec<(f64, f64)>,
        costs: Vec<CostModel>,
    ) -> Self {
        Allocation {
            measure,
            targets: Targets {
                position: target,
                orientation: None,
                repeatability: None,
            },
            free: vec![true; costs.len()],
            bounds,
            costs,
        }
    }
}

/// `A + B / t` ([`CostModel::Reciprocal`]), one line where a struct literal takes four.
pub(crate) fn reciprocal(a: f64, b: f64) -> CostModel {
    CostModel::Reciprocal { a, b }
}

/// `A + B / tᵏ` ([`CostModel::ReciprocalPower`]).
pub(crate) fn reciprocal_power(a: f64, b: f64, k: f64) -> CostModel {
    CostModel::ReciprocalPower { a, b, k }
}

/// `A + B · e^(−M t)` ([`CostModel::Exponential`]).
pub(crate) fn exponential(a: f64, b: f64, m: f64) -> CostModel {
    CostModel::Exponential { a, b, m }
}

/// `A · t^(−k) · e^(−B t)` ([`CostModel::MichaelSiddall`]).
pub(crate) fn michael_siddall(a: f64, b: f64, k: f64) -> CostModel {
    CostModel::MichaelSiddall { a, b, k }
}

/// A random chain: 1 to 8 links, both kinds of joint, random twists, lengths, offsets, base and
/// tool.
pub(crate) fn random_chain(rng: &mut Xoshiro256PlusPlus, convention: Convention) -> Chain {
    let n = rng.random_range(1..=8);
    let links = (0..n)
        .map(|_| {
            let (al, a, d, th) = (
                rng.random_range(-3.2..3.2),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-3.2..3.2),
            );
            if rng.random_bool(0.2) {
                Link::prismatic(al, a, d, th)
            } else {
                Link::revolute(al, a, d, th)
            }
        })
        .collect();
    let mut chain = Chain::new(convention, links);
    let mut v = || {
        Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
    };
    chain.base = Frame::from_xyz_rpy(v() * 0.5, v() * 3.0);
    chain.tool = Frame::from_xyz_rpy(v() * 0.2, v() * 3.0);
    chain
}

fn unit(dim: Dimension) -> &'static str {
    match dim {
        Dimension::Length => "m",
        Dimension::Angle => "rad",
    }
}

fn quantity(value: f64, dim: Dimension) -> String {
    format!("\"{value:?} {}\"", unit(dim))
}

fn cost(model: &CostModel, dim: Dimension) -> String {
    let u = unit(dim);
    match *model {
        CostModel::Reciprocal { a, b } => {
            format!("{{ model = \"reciprocal\", a = {a:?}, b = {b:?}, unit = \"{u}\" }}")
        }
        CostModel::ReciprocalPower { a, b, k } => format!(
            "{{ model = \"reciprocal-power\", a = {a:?}, b = {b:?}, k = {k:?}, unit = \"{u}\" }}"
        ),
        CostModel::Exponential { a, b, m } => format!(
            "{{ model = \"exponential\", a = {a:?}, b = {b:?}, m = {m:?}, unit = \"{u}\" }}"
        ),
        CostModel::MichaelSiddall { a, b, k } => format!(
            "{{ model = \"michael-siddall\", a = {a:?}, b = {b:?}, k = {k:?}, unit = \"{u}\" }}"
        ),
    }
}

/// `[allocation]` for sources `names` of dimensions `dims`.
fn allocation(out: &mut String, a: &Allocation, names: &[String], dims: &[Dimension]) {
    let _ = writeln!(out, "\n[allocation]");
    let measure = a.measure.word();
    let _ = writeln!(out, "measure = \"{measure}\"");
    let _ = writeln!(
        out,
        "target = {}",
        quantity(a.targets.position, Dimension::Length)
    );
    if let Some(t) = a.targets.orientation {
        let _ = writeln!(
            out,
            "target_orientation = {}",
            quantity(t, Dimension::Angle)
        );
    }
    if let Some(t) = a.targets.repeatability {
        let _ = writeln!(
            out,
            "target_repeatability = {}",
            quantity(t, Dimension::Length)
        );
    }
    let fixed: Vec<String> = (0..names.len())
        .filter(|&i| !a.free[i])
        .map(|i| format!("\"{}\"", names[i]))
        .collect();
    let _ = writeln!(out, "fixed = [{}]", fixed.join(", "));
    let _ = writeln!(out, "[allocation.bounds.parameters]");
    for i in (0..names.len()).filter(|&i| a.free[i]) {
        let (lo, hi) = a.bounds[i];
        let _ = writeln!(
            out,
            "\"{}\" = [{}, {}]",
            names[i],
            quantity(lo, dims[i]),
            quantity(hi, dims[i])
        );
    }
    let _ = writeln!(out, "[allocation.cost.parameters]");
    for i in (0..names.len()).filter(|&i| a.free[i]) {
        let _ = writeln!(out, "\"{}\" = {}", names[i], cost(&a.costs[i], dims[i]));
    }
}

/// A linear model (requirements `requirement 1`, `requirement 2`, ... with rows `cases`) over
/// parameters `x1, x2, ...` of dimensions `dims`, as a problem file.
#[derive(Clone, Debug)]
pub(crate) struct LinearSpec {
    pub cases: Vec<DMatrix<f64>>,
    pub dims: Vec<Dimension>,
    /// One per parameter; a free one needs one (its value is replaced by the allocation).
    pub tolerances: Vec<Option<f64>>,
    pub allocation: Option<Allocation>,
}

impl LinearSpec {
    /// One requirement, every parameter free with its tolerance at the geometric mean of its
    /// bounds.
    pub fn one(rows: DMatrix<f64>, dims: &[Dimension], allocation: Allocation) -> Self {
        let tolerances = allocation
            .bounds
            .iter()
            .map(|&(lo, hi)| Some((lo * hi).sqrt()))
            .collect();
        LinearSpec {
            cases: vec![rows],
            dims: dims.to_vec(),
            tolerances,
            allocation: Some(allocation),
        }
    }

    /// The problem file.
    pub fn toml(&self) -> String {
        let names: Vec<String> = (1..=self.dims.len()).map(|i| format!("x{i}")).collect();
        let mut out = String::from(
            "name = \"linear\"\n[units]\nlength = \"m\"\nangle = \"rad\"\n\n[linear]\nparameters = [\n",
        );
        for ((name, &dim), t) in names.iter().zip(&self.dims).zip(&self.tolerances) {
            let dimension = dim.word();
            let tolerance = t.map_or("\"exact\"".to_string(), |t| quantity(t, dim));
            let _ = writeln!(
                out,
                "  {{ name = \"{name}\", dimension = \"{dimension}\", tolerance = {tolerance} }},"
            );
        }
        out.push_str("]\n");
        for (c, rows) in self.cases.iter().enumerate() {
            let _ = writeln!(
                out,
                "[[linear.cases]]\nname = \"requirement {}\"\nrows = [",
                c + 1
            );
            for r in rows.row_iter() {
                let cells: Vec<String> = r.iter().map(|x| format!("{x:?}")).collect();
                let _ = writeln!(out, "  [{}],", cells.join(", "));
            }
            out.push_str("]\n");
        }
        if let Some(a) = &self.allocation {
            allocation(&mut out, a, &names, &self.dims);
        }
        out
    }

    /// The problem, which must be valid.
    pub fn problem(&self) -> Problem {
        let text = self.toml();
        Problem::from_toml_str(&text, "linear.toml").unwrap_or_else(|e| panic!("{e}\n{text}"))
    }
}

fn frame(f: &Frame) -> String {
    let (r, p) = (f.r, f.p);
    let rpy = nalgebra::Rotation3::from_matrix_unchecked(r).euler_angles();
    format!(
        "{{ xyz = [{:?}, {:?}, {:?}], rpy = [{:?}, {:?}, {:?}] }}",
        p.x, p.y, p.z, rpy.0, rpy.1, rpy.2
    )
}

/// A chain at poses `poses` (listed: `pose 1`, `pose 2`, ...), one tolerance per source, as a
/// problem file.
#[derive(Clone, Debug)]
pub(crate) struct ChainSpec {
    pub chain: Chain,
    pub poses: Vec<Vec<f64>>,
    pub tolerances: Vec<Option<f64>>,
    pub allocation: Option<Allocation>,
}

impl ChainSpec {
    /// The problem file.
    pub fn toml(&self) -> String {
        let chain = &self.chain;
        let srcs = sources(chain);
        assert_eq!(
            self.tolerances.len(),
            srcs.len(),
            "one tolerance per source"
        );
        let mut out =
            String::from("name = \"chain\"\n[units]\nlength = \"m\"\nangle = \"rad\"\n\n[chain]\n");
        let convention = chain.convention.word();
        let _ = writeln!(out, "convention = \"{convention}\"");
        let _ = writeln!(out, "base = {}", frame(&chain.base));
        let _ = writeln!(out, "tool = {}", frame(&chain.tool));
        for link in &chain.links {
            let joint = link.joint.word();
            let _ = writeln!(
                out,
                "[[chain.links]]\nalpha = \"{:?} rad\"\na = \"{:?} m\"\nd = \"{:?} m\"\ntheta = \"{:?} rad\"\njoint = \"{joint}\"",
                link.alpha, link.a, link.d, link.theta
            );
            if let Some((lo, hi)) = link.limits {
                let dim = match link.joint {
                    JointKind::Revolute => Dimension::Angle,
                    JointKind::Prismatic => Dimension::Length,
                };
                let _ = writeln!(
                    out,
                    "limits = [{}, {}]",
                    quantity(lo, dim),
                    quantity(hi, dim)
                );
            }
        }
        out.push_str("\n[tolerances]\nlength = \"exact\"\nangle = \"exact\"\njoint_resolution = \"exact\"\njoint_resolution_linear = \"exact\"\ntool = \"exact\"\n[tolerances.parameters]\n");
        for (s, t) in srcs.iter().zip(&self.tolerances) {
            if let Some(t) = t {
                let _ = writeln!(out, "\"{}\" = {}", s.name, quantity(*t, s.dimension));
            }
        }
        out.push_str("\n[poses]\nlist = [\n");
        for q in &self.poses {
            let cells: Vec<String> = q
                .iter()
                .zip(&chain.links)
                .map(|(x, l)| match l.joint {
                    JointKind::Revolute => format!("\"{x:?} rad\""),
                    JointKind::Prismatic => format!("\"{x:?} m\""),
                })
                .collect();
            let _ = writeln!(out, "  [{}],", cells.join(", "));
        }
        out.push_str("]\n");
        if let Some(a) = &self.allocation {
            let names: Vec<String> = srcs.iter().map(|s| s.name.clone()).collect();
            let dims: Vec<Dimension> = srcs.iter().map(|s| s.dimension).collect();
            allocation(&mut out, a, &names, &dims);
            if (0..srcs.len()).any(|i| a.free[i] && srcs[i].group == Group::Joint) {
                out = out.replacen("fixed = [", "free_joint_resolution = true\nfixed = [", 1);
            }
        }
        out
    }

    /// The problem, which must be valid.
    pub fn problem(&self) -> Problem {
        let text = self.toml();
        Problem::from_toml_str(&text, "chain.toml").unwrap_or_else(|e| panic!("{e}\n{text}"))
    }
}

/// An allocation with its check, as [`crate::workflow::allocate`] makes them; reads as the
/// allocation, with the check beside it.
pub(crate) struct Run {
    pub allocation: crate::allocate::Allocation,
    pub check: Option<crate::check::Check>,
}

impl std::ops::Deref for Run {
    type Target = crate::allocate::Allocation;
    fn deref(&self) -> &Self::Target {
        &self.allocation
    }
}

/// Allocate and check `problem` (no Monte Carlo).
pub(crate) fn allocate(
    problem: &Problem,
    options: &crate::allocate::AllocateOptions,
) -> Result<Run, crate::Error> {
    let request = crate::workflow::Request {
        options: options.clone(),
        ..Default::default()
    };
    let outcome = crate::workflow::allocate(problem, &request, Default::default())?;
    Ok(Run {
        allocation: outcome.allocation,
        check: outcome.check,
    })
}

/// Random DH chains of `links` links: both conventions, revolute and prismatic joints, random
/// base and tool (as [`crate::kinematics::frames::testing::frame`]); with a pose of joint values
/// in ±2.
pub(crate) fn dh_chain_and_pose(
    links: std::ops::Range<usize>,
) -> impl Strategy<Value = (Chain, Vec<f64>)> {
    use crate::kinematics::frames::testing::frame;
    let link = (
        -3.2..3.2f64,
        -1.0..1.0f64,
        -1.0..1.0f64,
        -3.2..3.2f64,
        any::<bool>(),
        -2.0..2.0f64,
    );
    (
        prop::collection::vec(link, links),
        any::<bool>(),
        frame(),
        frame(),
    )
        .prop_map(|(links, standard, base, tool)| {
            let q = links.iter().map(|l| l.5).collect();
            let links = links
                .into_iter()
                .map(|(al, a, d, th, prismatic, _)| {
                    if prismatic {
                        Link::prismatic(al, a, d, th)
                    } else {
                        Link::revolute(al, a, d, th)
                    }
                })
                .collect();
            let convention = if standard {
                Convention::Standard
            } else {
                Convention::Modified
            };
            let mut chain = Chain::new(convention, links);
            chain.base = base;
            chain.tool = tool;
            (chain, q)
        })
}

/// Asserts that the parameter Jacobian of `robot` at `q` is the derivative of its as-built
/// forward kinematics ([`Robot::as_built_fk`]), every column against central differences.
pub fn assert_jacobian_is_the_derivative(robot: &Robot, q: &[f64]) {
    let j = robot.parameter_jacobian(q);
    assert_columns_are_central_differences(&j, &robot.fk(q), |delta| robot.as_built_fk(q, delta));
}

/// Asserts that every column of the parameter Jacobian `j` is the central difference (step
/// 1e-6, tolerance 1e-7) of `as_built(δ)`, the tool frame of the robot with source errors δ,
/// about the `nominal` tool frame: position rows from the tool point, orientation rows from the
/// rotation error.
pub fn assert_columns_are_central_differences(
    j: &Matrix6xX<f64>,
    nominal: &Frame,
    as_built: impl Fn(&[f64]) -> Frame,
) {
    let h = 1e-6;
    for col in 0..j.ncols() {
        let mut delta = vec![0.0; j.ncols()];
        delta[col] = h;
        let tp = as_built(&delta);
        delta[col] = -h;
        let tm = as_built(&delta);
        let dv = (tp.p - tm.p) / (2.0 * h);
        let dw = (tp.rotation_error(nominal) - tm.rotation_error(nominal)) / (2.0 * h);
        let analytic = j.column(col);
        approx::assert_relative_eq!(analytic.fixed_rows::<3>(0).into_owned(), dv, epsilon = 1e-7);
        approx::assert_relative_eq!(analytic.fixed_rows::<3>(3).into_owned(), dw, epsilon = 1e-7);
    }
}
