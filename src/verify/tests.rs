//! Tests of the Monte Carlo against the nonlinear worst case and the linear model.

use super::*;
use crate::error_model::{parameter_jacobian, perturb, source_count, sources};
use crate::kinematics::Chain;
use crate::kinematics::{Convention, Link, fk, puma560 as puma560_chain};
use crate::report::histogram_svg::histogram_svg;
use crate::report::monte_carlo::format_table;
use crate::test_support::ChainSpec;
use nalgebra::{Matrix3, Matrix6xX};

fn problem(chain: Chain, poses: Vec<Vec<f64>>, tolerances: Vec<Option<f64>>) -> Problem {
    ChainSpec {
        chain,
        poses,
        tolerances,
        allocation: None,
    }
    .problem()
}

/// The PUMA 560 in modified DH (Craig's table; the paper's Table 2), every static source and
/// joint resolution toleranced at 0.005 mm / 0.005 deg (the paper's section 4 starting values),
/// at four poses.
pub(crate) fn puma560() -> Problem {
    let chain = puma560_chain();
    let tolerances = sources(&chain)
        .iter()
        .map(|s| {
            Some(match s.dimension {
                crate::units::Dimension::Length => 0.005e-3,
                crate::units::Dimension::Angle => 0.005f64.to_radians(),
            })
        })
        .collect();
    let poses = vec![
        vec![0.0; 6],
        vec![0.3, -0.7, 0.4, 1.0, -0.5, 2.0],
        vec![-1.2, 0.4, -0.9, 0.2, 1.1, -0.4],
        vec![2.0, -1.5, 1.2, -2.2, 0.6, 0.9],
    ];
    problem(chain, poses, tolerances)
}

/// A planar 3R arm (standard DH, links 0.5, 0.4, 0.3 m) with `tolerances` on its three lengths
/// and three joint resolutions: 6 toleranced sources, 2⁶ = 64 vertices.
fn planar_3r(t_len: f64, t_ang: f64) -> Problem {
    let chain = Chain::new(
        Convention::Standard,
        vec![
            Link::revolute(0.0, 0.5, 0.0, 0.0),
            Link::revolute(0.0, 0.4, 0.0, 0.0),
            Link::revolute(0.0, 0.3, 0.0, 0.0),
        ],
    );
    let mut t = vec![None; source_count(3)];
    for j in 0..3 {
        t[4 * j + 1] = Some(t_len);
        t[4 * 3 + 3 + j] = Some(t_ang);
    }
    problem(chain, vec![vec![0.3, 0.9, -0.6], vec![1.0, -1.2, 2.0]], t)
}

fn chain_and_poses(p: &Problem) -> (&Chain, Vec<Vec<f64>>) {
    let poses = p.poses().unwrap();
    (
        p.chain().unwrap(),
        (0..poses.len()).map(|i| poses.q(i).to_vec()).collect(),
    )
}

/// The largest nonlinear position and orientation errors over the 2^S vertices of the box.
fn vertex_worst_case(p: &Problem, q: &[f64]) -> (f64, f64) {
    let (chain, _) = chain_and_poses(p);
    let toleranced: Vec<(usize, f64)> = p
        .tolerances()
        .iter()
        .enumerate()
        .filter_map(|(i, t)| t.map(|t| (i, t)))
        .collect();
    let nominal = fk(chain, q);
    let mut worst = (0.0f64, 0.0f64);
    for signs in 0u32..1 << toleranced.len() {
        let mut delta = vec![0.0; p.sources().len()];
        for (bit, &(i, t)) in toleranced.iter().enumerate() {
            delta[i] = if signs >> bit & 1 == 1 { t } else { -t };
        }
        let (c, qc) = perturb(chain, q, &delta);
        let actual = fk(&c, &qc);
        worst.0 = worst.0.max((actual.p - nominal.p).norm());
        worst.1 = worst.1.max(actual.rotation_error(&nominal).norm());
    }
    worst
}

/// (a) The Monte Carlo maximum never exceeds the nonlinear worst case over the tolerance box.
///
/// For a linear error map `e(δ) = ‖Lδ‖` is convex, so its maximum over the box is at a vertex.
/// The kinematics are linear only to first order: `e(δ) = ‖Lδ + r(δ)‖` with a second-order
/// remainder `‖r(δ)‖ ≤ ½ Σₛₜ |δₛ||δₜ| ‖∂²p/∂xₛ∂xₜ‖`, so an interior point can beat the best vertex
/// by at most `2 max‖r‖`. For this arm the second derivatives are bounded by the reach `R`
/// (angle × angle) and by 1 (angle × length), lengths enter linearly: `max‖r‖ ≤ ½ R (Σ t_θ)² +
/// (Σ t_θ)(Σ t_a)`. With `t = 10 µm, 0.1 mrad` that margin is about 2 × 10⁻⁸ m against a worst
/// case near 10⁻⁴ m. The orientation of a planar arm is exactly linear in the joint angles.
#[test]
fn mc_maximum_is_within_the_vertex_worst_case() {
    let (t_len, t_ang) = (10e-6, 1e-4);
    let p = planar_3r(t_len, t_ang);
    let report = monte_carlo(&p, &MonteCarloOptions::new(20_000, 3)).unwrap();
    let (_, poses) = chain_and_poses(&p);
    let reach = 1.2;
    let margin = 2.0 * (0.5 * reach * (3.0 * t_ang).powi(2) + 3.0 * t_ang * 3.0 * t_len);
    for (q, pose) in poses.iter().zip(&report.poses) {
        let (pos, ori) = vertex_worst_case(&p, q);
        assert!(
            pose.position.max <= pos + margin,
            "{} > {pos} + {margin}",
            pose.position.max
        );
        assert!(
            pose.orientation.max <= ori * (1.0 + 1e-12),
            "{} > {ori}",
            pose.orientation.max
        );
        // The per-axis worst-case bound need not be reached by one vertex (each axis may want
        // different signs), but no vertex exceeds it by more than the remainder.
        assert!(pos <= pose.linear.position_worst_case + margin);
    }
    assert!(
        report.position.max
            <= report
                .poses
                .iter()
                .map(|p| p.position.max)
                .fold(0.0, f64::max)
    );
}

/// E‖e‖⁴ of the linear error `e = J_rows δ` with independent zero-mean sources of variance `σₛ²`
/// and fourth moment `m4ₛ`: with `C = J Σ Jᵀ` (rows of the chosen block),
/// `E[yₐ² y_b²] = C_aa C_bb + 2 C_ab² + Σₛ (m4ₛ − 3σₛ⁴) J_as² J_bs²` (Isserlis' theorem plus the
/// fourth cumulant of each source), summed over a, b.
fn linear_fourth_moment(j: &Matrix6xX<f64>, rows: usize, sigma: &[f64], m4: &[f64]) -> f64 {
    let block = j.rows(rows, 3);
    let mut c = Matrix3::zeros();
    for (s, &sd) in sigma.iter().enumerate() {
        let col = block.column(s);
        c += col * col.transpose() * sd * sd;
    }
    let mut e4 = 0.0;
    for a in 0..3 {
        for b in 0..3 {
            e4 += c[(a, a)] * c[(b, b)] + 2.0 * c[(a, b)] * c[(a, b)];
            for (s, (sd, m4)) in sigma.iter().zip(m4).enumerate() {
                let cumulant = m4 - 3.0 * sd.powi(4);
                e4 += cumulant * (block[(a, s)] * block[(b, s)]).powi(2);
            }
        }
    }
    e4
}

/// Checks pose by pose that the Monte Carlo mean square error equals the linear RSS² within five
/// standard errors. The mean of N independent copies of `‖e‖²` has standard error
/// `sqrt((E‖e‖⁴ − (E‖e‖²)²) / N)`, with both moments of the linear model computed exactly by
/// [`linear_fourth_moment`]. The nonlinear remainder shifts `E‖e‖²` by a relative O(t) ≈ 10⁻⁴
/// here, far below the band (≈ 5/√N ≈ 3 % of RSS²).
fn assert_rms_matches_rss(p: &Problem, report: &MonteCarloReport, fourth: impl Fn(f64) -> f64) {
    let (chain, poses) = chain_and_poses(p);
    let t: Vec<f64> = p.tolerances().iter().map(|t| t.unwrap_or(0.0)).collect();
    let sigma: Vec<f64> = t
        .iter()
        .map(|&t| report.draws.distribution.sigma(t))
        .collect();
    let m4: Vec<f64> = t.iter().map(|&t| fourth(t)).collect();
    let n = report.draws.samples as f64;
    for (q, pose) in poses.iter().zip(&report.poses) {
        let j = parameter_jacobian(chain, q);
        for (rows, stats, rss) in [
            (0, &pose.position, pose.linear.position_rss),
            (3, &pose.orientation, pose.linear.orientation_rss),
        ] {
            let e2 = rss * rss;
            let var = linear_fourth_moment(&j, rows, &sigma, &m4) - e2 * e2;
            let band = 5.0 * (var / n).sqrt();
            let ms = stats.rms * stats.rms;
            assert!(
                (ms - e2).abs() <= band,
                "{}: rms² {ms} vs rss² {e2} ± {band}",
                pose.name
            );
        }
    }
}

/// (b) Uniform sources: the Monte Carlo RMS matches the linear RSS (σ = t/√3, m4 = t⁴/5).
#[test]
fn uniform_rms_matches_linear_rss() {
    let p = puma560();
    let report = monte_carlo(&p, &MonteCarloOptions::new(20_000, 11)).unwrap();
    assert_rms_matches_rss(&p, &report, |t| t.powi(4) / 5.0);
    // The uniform RSS is below the worst case, and the samples never exceed it by more than the
    // second-order remainder (see the vertex test; here the tolerances are smaller still).
    assert!(report.linear.position_rss < report.linear.position_worst_case);
    assert!(report.position.max < report.linear.position_worst_case * (1.0 + 1e-3));
}

/// (d) Normal sources with t = kσ: RMS matches RSS with σ = t/k (m4 = 3σ⁴, no fourth cumulant).
#[test]
fn normal_rms_matches_linear_rss() {
    let p = puma560();
    let k = 3.0;
    let options = MonteCarloOptions::new(20_000, 5).with_distribution(Distribution::Normal { k });
    let report = monte_carlo(&p, &options).unwrap();
    assert_rms_matches_rss(&p, &report, |t| 3.0 * (t / k).powi(4));
    let uniform = monte_carlo(&p, &MonteCarloOptions::new(1, 5)).unwrap();
    // σ = t/3 against t/√3: the predictions differ by exactly √3 (ratio of the two σ).
    let ratio = uniform.linear.position_rss / report.linear.position_rss;
    assert!((ratio - 3f64.sqrt()).abs() < 1e-12, "{ratio}");
}

/// (c) The same seed gives bit-identical reports on one thread and on two, with several chunks
/// and a partial last chunk.
#[test]
fn same_seed_same_report_whatever_the_threads() {
    let p = planar_3r(10e-6, 1e-4);
    let options = MonteCarloOptions::new(3 * CHUNK + 17, 42).with_target_position(80e-6);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| monte_carlo(&p, &options).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two);
    // Several blocks of poses, several pieces in a batch.
    let many = planar_3r_poses(2 * BLOCK + 5);
    let run_many = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| monte_carlo(&many, &MonteCarloOptions::new(CHUNK + 1, 42)).unwrap())
    };
    assert_eq!(run_many(1), run_many(2));
    assert_eq!(one.draws.samples, 3 * CHUNK + 17);
    // And a different seed gives different robots.
    let other = monte_carlo(&p, &options.with_seed(43)).unwrap();
    assert_ne!(one.position.mean, other.position.mean);
}

/// The progress callback ends at the number of samples.
#[test]
fn progress_reaches_the_sample_count() {
    let p = planar_3r(10e-6, 1e-4);
    let last = AtomicU64::new(0);
    let progress = |n: u64| {
        last.fetch_max(n, Ordering::Relaxed);
    };
    let options = MonteCarloOptions::new(2 * CHUNK + 5, 1).with_watch(Watch {
        progress: Some(&progress),
        ..Watch::default()
    });
    monte_carlo(&p, &options).unwrap();
    assert_eq!(last.load(Ordering::Relaxed), 2 * CHUNK + 5);
}

/// A run whose cancel flag is set (here by its own progress callback, after the first chunk)
/// stops with `Interrupted` before simulating every robot; an unset flag changes nothing.
#[test]
fn a_cancelled_run_stops_early() {
    let p = planar_3r(10e-6, 1e-4);
    let cancel = AtomicBool::new(false);
    let last = AtomicU64::new(0);
    let progress = |n: u64| {
        last.fetch_max(n, Ordering::Relaxed);
        cancel.store(true, Ordering::Relaxed);
    };
    let samples = 400 * CHUNK;
    let options = MonteCarloOptions::new(samples, 1).with_watch(Watch {
        progress: Some(&progress),
        cancel: Some(&cancel),
    });
    assert!(matches!(monte_carlo(&p, &options), Err(Error::Interrupted)));
    assert!(last.load(Ordering::Relaxed) < samples);
    let unset = AtomicBool::new(false);
    let with_flag = MonteCarloOptions::new(CHUNK + 5, 1).with_watch(Watch {
        cancel: Some(&unset),
        ..Watch::default()
    });
    assert_eq!(
        monte_carlo(&p, &with_flag).unwrap(),
        monte_carlo(&p, &MonteCarloOptions::new(CHUNK + 5, 1)).unwrap()
    );
}

/// With every tolerance zero the as-built robots are the nominal one: errors are exactly zero
/// (the nominal pose comes from the same arithmetic) and every pair is within any target.
#[test]
fn exact_chain_has_no_error() {
    let p = planar_3r(1e-6, 1e-6);
    let p = p.with_tolerance_values(&vec![None; p.sources().len()]);
    let options = MonteCarloOptions::new(100, 1).with_target_position(1e-9);
    let report = monte_carlo(&p, &options).unwrap();
    assert_eq!(report.position.max, 0.0);
    assert_eq!(report.orientation.max, 0.0);
    assert_eq!(report.within_target, Some(1.0));
    assert_eq!(report.histogram.counts.iter().sum::<u64>(), 200);
}

/// The within-target fraction and the histogram count every (robot, pose) pair; targets at the
/// linear worst case are met by every robot of a uniform box (up to the second-order remainder,
/// which the 1 % slack covers) and a zero-width target by none.
#[test]
fn fractions_and_histogram_count_every_pair() {
    let p = planar_3r(10e-6, 1e-4);
    let base = monte_carlo(&p, &MonteCarloOptions::new(5000, 9)).unwrap();
    let generous = MonteCarloOptions::new(5000, 9)
        .with_target_position(base.linear.position_worst_case * 1.01)
        .with_target_orientation(base.linear.orientation_worst_case * 1.01);
    let report = monte_carlo(&p, &generous).unwrap();
    assert_eq!(report.within_target, Some(1.0));
    let tight = generous.with_target_position(1e-12);
    assert_eq!(monte_carlo(&p, &tight).unwrap().within_target, Some(0.0));
    let h = &report.histogram;
    assert_eq!(
        h.counts.iter().sum::<u64>() + h.overflow,
        report.evaluations
    );
    assert!(h.counts.len() <= PLOT_BINS);
    assert!(h.bin_width * h.counts.len() as f64 >= report.position.max);
    // Percentiles are ordered and bounded by the max.
    let s = report.position;
    assert!(s.p95 <= s.p99 && s.p99 <= s.p99_73 && s.p99_73 <= s.max);
    assert!(s.mean <= s.rms);
}

#[test]
fn bad_inputs_are_errors() {
    let p = planar_3r(10e-6, 1e-4);
    let o = MonteCarloOptions::new(10, 1);
    let argument = |options: &MonteCarloOptions| match monte_carlo(&p, options) {
        Err(Error::Argument { name, .. }) => name,
        other => panic!("{:?}", other.map(|r| r.draws.samples)),
    };
    assert_eq!(argument(&MonteCarloOptions::new(0, 1)), "samples");
    let normal = o.with_distribution(Distribution::Normal { k: 0.0 });
    assert_eq!(argument(&normal), "k");
    let target = o.with_target_position(-1.0);
    assert_eq!(argument(&target), "target_position");
}

/// The JSON written pose by pose is the text of the whole document printed at once (keys in
/// alphabetical order at every level), with one pose and with many.
#[test]
fn streamed_json_is_the_documents_text() {
    use crate::report::monte_carlo::{document, json};
    for p in [puma560(), planar_3r_poses(3)] {
        let options = MonteCarloOptions::new(500, 4).with_target_position(0.05e-3);
        let report = monte_carlo(&p.single_case(0), &options).unwrap();
        let whole = monte_carlo(&p, &options).unwrap();
        for r in [&report, &whole] {
            let units = crate::units::DisplayUnits::default();
            assert_eq!(
                json(r, units),
                crate::report::json_text(&document(r, units))
            );
        }
    }
}

/// The report serialises, and the table and SVG mention what they should.
#[test]
fn table_json_and_svg_render() {
    let p = puma560();
    let options = MonteCarloOptions::new(2000, 1).with_target_position(0.05e-3);
    let report = monte_carlo(&p, &options).unwrap();
    let json = serde_json::to_string(&report).unwrap();
    assert!(json.contains("\"p99_73\""));
    let table = format_table(&report, Default::default());
    assert!(
        table.contains("all poses") && table.contains("within target"),
        "{table}"
    );
    let svg = histogram_svg(&report, Some(0.05e-3), crate::units::LengthUnit::Mm);
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("linear worst case") && svg.contains("target"));
}

/// The planar 3R arm of [`planar_3r`] at `count` poses spread over its joint space: several
/// blocks of poses.
fn planar_3r_poses(count: usize) -> Problem {
    let p = planar_3r(10e-6, 1e-4);
    let poses = (0..count)
        .map(|i| {
            let x = i as f64;
            vec![
                (0.37 * x).sin() * 3.0,
                (0.11 * x).cos() * 2.5,
                (0.07 * x).sin() * 3.1,
            ]
        })
        .collect();
    problem(p.chain().unwrap().clone(), poses, p.tolerances())
}

/// Every lane implementation gives the portable report, bit for bit, with two chunks (the last
/// partial, so is its last lane group) and three blocks of poses (the last partial).
#[test]
fn every_lane_type_gives_the_portable_report() {
    for p in [puma560(), planar_3r_poses(2 * BLOCK + 77)] {
        let (chain, poses) = (p.robot().unwrap(), p.poses().unwrap());
        let options = MonteCarloOptions::new(CHUNK + 3, 8).with_target_position(50e-6);
        let sim = Simulation::new(&p, chain, poses, &options).unwrap();
        let portable = sim.run(Isa::Portable, None, None).unwrap();
        for isa in Isa::vector_or_skip() {
            assert_eq!(sim.run(isa, None, None).unwrap(), portable, "{isa:?}");
        }
    }
}

/// A pose's statistics depend on the robots and the pose alone, not on the block or the batch it
/// is simulated in: pose by pose, the report of a many-block problem equals that of the pose
/// alone.
#[test]
fn pose_statistics_do_not_depend_on_the_blocks() {
    let p = planar_3r_poses(BLOCK + 10);
    let options = MonteCarloOptions::new(2 * CHUNK + 1, 4);
    let all = monte_carlo(&p, &options).unwrap();
    for k in [0, 1, BLOCK - 1, BLOCK, BLOCK + 9] {
        let alone = monte_carlo(&p.single_case(k), &options).unwrap();
        assert_eq!(alone.poses[0], all.poses[k], "pose {k}");
    }
}

#[test]
fn robot_counts_beyond_the_limit_are_refused() {
    let max = crate::limits::MAX_SAMPLES;
    assert!(super::check_samples(1).is_ok());
    assert!(super::check_samples(max).is_ok());
    for n in [0, max + 1, u64::MAX] {
        let e = super::check_samples(n).unwrap_err();
        assert_eq!(e.exit_code(), crate::EXIT_USAGE, "{e}");
        assert!(e.to_string().contains(&format!("found {n}")), "{e}");
    }
}
