use super::*;
use crate::error_model::{self, Dimension, frames as frame_model};
use crate::kinematics::frames::{self, FrameChain, FrameJoint, Motion};
use crate::kinematics::{Chain, Frame, puma560};
use nalgebra::{Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn poses(dof: usize, count: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..count)
        .map(|_| (0..dof).map(|_| rng.random_range(-3.0..3.0)).collect())
        .collect()
}

/// The tolerances of problems/puma560.toml: 0.127 mm for lengths, 0.005° for angles.
fn puma_scales(dimensions: impl Iterator<Item = Dimension>) -> Vec<f64> {
    dimensions
        .map(|d| match d {
            Dimension::Length => 0.127e-3,
            Dimension::Angle => 0.005f64.to_radians(),
        })
        .collect()
}

fn index(names: &[String], name: &str) -> usize {
    names.iter().position(|n| n == name).unwrap()
}

/// Central-difference Jacobian columns of `sources` sources about `nominal`, from the
/// nonlinear kinematics: `perturbed(delta)` is the tool frame with the sources shifted by `delta`.
fn jacobian_by_differences(
    sources: usize,
    nominal: Frame,
    perturbed: impl Fn(&[f64]) -> Frame,
) -> Matrix6xX<f64> {
    let h = 1e-6;
    Matrix6xX::from_fn(sources, |r, c| {
        let mut delta = vec![0.0; sources];
        delta[c] = h;
        let tp = perturbed(&delta);
        delta[c] = -h;
        let tm = perturbed(&delta);
        let d = if r < 3 {
            tp.p - tm.p
        } else {
            tp.rotation_error(&nominal) - tm.rotation_error(&nominal)
        };
        d[r % 3] / (2.0 * h)
    })
}

/// [`jacobian_by_differences`] of the DH model.
fn dh_jacobian_by_differences(chain: &Chain, q: &[f64]) -> Matrix6xX<f64> {
    let sources = error_model::source_count(chain.dof());
    jacobian_by_differences(sources, crate::kinematics::fk(chain, q), |delta| {
        let (c, q) = error_model::perturb(chain, q, delta);
        crate::kinematics::fk(&c, &q)
    })
}

/// The rank by another route: Jacobians by central differences, and the eigenvalues of the
/// Gram matrix of the scaled columns, counted above 1e-10 of the largest (the differences'
/// errors, about 1e-9 of an entry, square to 1e-18; structurally distinct effects are far above).
fn rank_by_differences(jacobians: &[Matrix6xX<f64>], scales: &[f64]) -> usize {
    let p = scales.len();
    let mut a = DMatrix::zeros(6 * jacobians.len(), p);
    for (k, j) in jacobians.iter().enumerate() {
        for c in 0..p {
            for r in 0..6 {
                a[(6 * k + r, c)] = j[(r, c)] * scales[c];
            }
        }
    }
    let gram = a.transpose() * &a;
    let eigen = gram.symmetric_eigenvalues();
    let largest = eigen.max();
    eigen.iter().filter(|&&e| e > 1e-10 * largest).count()
}

/// Checks every reported dependency at poses the analysis did not see, with the analytic
/// Jacobian: each is a true identity of the model, not an accident of the pose set.
fn assert_dependencies_hold(
    id: &Identifiability,
    jacobian: impl Fn(&[f64]) -> Matrix6xX<f64>,
    fresh: &[Vec<f64>],
) {
    for q in fresh {
        let j = jacobian(q);
        for d in &id.dependencies {
            let mut combination = j.column(d.source).into_owned();
            for &(k, c) in &d.terms {
                combination -= j.column(k) * c;
            }
            assert!(
                combination.norm() <= 1e-9 * j.column(d.source).norm().max(1.0),
                "{} = {:?} fails at {q:?}: residual {}",
                id.names[d.source],
                d.terms
                    .iter()
                    .map(|&(k, c)| (&id.names[k], c))
                    .collect::<Vec<_>>(),
                combination.norm()
            );
        }
    }
}

#[test]
fn puma560_dependencies() {
    let chain = puma560();
    let names: Vec<String> = error_model::sources(&chain)
        .into_iter()
        .map(|s| s.name)
        .collect();
    let scales = puma_scales(
        error_model::sources(&chain)
            .into_iter()
            .map(|s| s.dimension),
    );
    let jacobians: Vec<_> = poses(6, 40, 1)
        .iter()
        .map(|q| error_model::parameter_jacobian(&chain, q))
        .collect();
    let options = IdentifiabilityOptions {
        length_scale: 1.0,
        relative_tolerance: None,
    };
    let id = identifiability(&jacobians, &names, &scales, &options).unwrap();
    let at = |n: &str| index(&names, n);
    let terms_of = |n: &str| {
        id.dependency(at(n))
            .unwrap_or_else(|| panic!("{n} is independent"))
            .terms
            .clone()
    };
    let single = |n: &str, of: &str| {
        let terms = terms_of(n);
        assert_eq!(terms.len(), 1, "{n}: {terms:?}");
        assert_eq!(terms[0].0, at(of), "{n}");
        assert!((terms[0].1 - 1.0).abs() < 1e-9, "{n}: {terms:?}");
    };
    // A joint resolution enters exactly as its joint's zero offset (section 3.4 of the paper).
    for j in 1..=6 {
        single(&format!("q{j}"), &format!("theta{j}"));
        assert!(
            id.group_of(at(&format!("q{j}")))
                .unwrap()
                .sources
                .contains(&at(&format!("theta{j}")))
        );
    }
    // Axes 2 and 3 are parallel (α₂ = 0), so d2 and d3 both translate along that one direction.
    single("d3", "d2");
    // With no tool rotation the flange z is z₆: the tool's z offset is d6.
    single("tool_z", "d6");
    assert_eq!(id.rank(), id.independent.len());
    assert_eq!(id.rank() + id.dependencies.len(), names.len());
    assert_dependencies_hold(
        &id,
        |q| error_model::parameter_jacobian(&chain, q),
        &poses(6, 10, 99),
    );
    // The independent set is independent at fresh poses too.
    let fresh: Vec<_> = poses(6, 40, 98)
        .iter()
        .map(|q| error_model::parameter_jacobian(&chain, q).select_columns(&id.independent))
        .collect();
    let chosen: Vec<&String> = id.independent.iter().map(|&i| &names[i]).collect();
    let chosen_scales: Vec<f64> = id.independent.iter().map(|&i| scales[i]).collect();
    let again = identifiability(&fresh, &chosen, &chosen_scales, &options).unwrap();
    assert_eq!(again.rank(), id.independent.len());
    // And the rank agrees with the one found from central differences by another decomposition,
    // at the first 16 of the poses (96 rows for 33 sources: enough, and differences are slow).
    let by_differences: Vec<_> = poses(6, 16, 1)
        .iter()
        .map(|q| dh_jacobian_by_differences(&chain, q))
        .collect();
    assert_eq!(id.rank(), rank_by_differences(&by_differences, &scales));
}

/// A chain with oblique axes, a fixed joint between two moving ones and a prismatic joint.
fn oblique_chain() -> FrameChain {
    let axis = |x: f64, y: f64, z: f64| Unit::new_normalize(Vector3::new(x, y, z));
    let mut chain = FrameChain::new(
        "l0",
        vec![
            FrameJoint::new(
                "a",
                "l1",
                Vector3::new(0.1, -0.2, 0.3),
                Vector3::new(0.3, -0.2, 0.5),
                Motion::Revolute(axis(0.3, -0.5, 0.8)),
            ),
            FrameJoint::new(
                "mount",
                "l2",
                Vector3::new(0.4, 0.1, -0.1),
                Vector3::new(-0.7, 0.4, 1.1),
                Motion::Fixed,
            ),
            FrameJoint::new(
                "b",
                "l3",
                Vector3::new(-0.2, 0.3, 0.2),
                Vector3::new(0.2, 0.9, -0.4),
                Motion::Revolute(axis(-0.6, 0.4, 0.7)),
            ),
            FrameJoint::new(
                "slide",
                "l4",
                Vector3::new(0.25, 0.05, -0.3),
                Vector3::new(1.0, 0.1, 0.2),
                Motion::Prismatic(axis(0.5, 0.5, -0.7)),
            ),
            FrameJoint::new(
                "c",
                "l5",
                Vector3::new(0.1, 0.2, 0.15),
                Vector3::new(-0.3, 0.6, 0.9),
                Motion::Revolute(axis(0.2, 0.9, -0.4)),
            ),
        ],
    );
    chain.tool.p = Vector3::new(0.05, -0.02, 0.12);
    chain
}

#[test]
fn frame_model_dependencies() {
    let chain = oblique_chain();
    let sources = frame_model::sources(&chain);
    let names: Vec<String> = sources.iter().map(|s| s.name.clone()).collect();
    let scales = puma_scales(sources.iter().map(|s| s.dimension));
    let jacobians: Vec<_> = poses(chain.dof(), 40, 2)
        .iter()
        .map(|q| frame_model::parameter_jacobian(&chain, q))
        .collect();
    let options = IdentifiabilityOptions {
        length_scale: chain.reach(),
        relative_tolerance: None,
    };
    let id = identifiability(&jacobians, &names, &scales, &options).unwrap();
    let at = |n: &str| index(&names, n);
    let combination = |terms: &[(&str, f64)]| {
        let mut c = vec![0.0; names.len()];
        for &(n, v) in terms {
            c[at(n)] += v;
        }
        c
    };
    // `v` over the components `comps` of joint `n`, less its offset.
    let offset_along = |n: &str, comps: [&str; 3], v: Vector3<f64>| {
        let mut c = combination(&[(&format!("{n}.offset"), -1.0)]);
        for (comp, x) in comps.into_iter().zip(v.iter()) {
            c[at(&format!("{n}.{comp}"))] += x;
        }
        c
    };
    for (j, joint) in chain.joints.iter().enumerate() {
        let n = &joint.name;
        let rotation = joint.origin.r;
        match joint.motion {
            // A revolute joint's small rotations about its own axis, (a_x, a_y, a_z) in the joint
            // frame, are its zero offset.
            Motion::Revolute(a) => {
                let c = offset_along(n, ["rx", "ry", "rz"], a.into_inner());
                assert!(
                    id.is_null_combination(&c),
                    "{n}: rotation about the axis is the offset"
                );
                let mut off = c.clone();
                off[at(&format!("{n}.rx"))] *= 1.01;
                assert!(
                    !id.is_null_combination(&off),
                    "{n}: a wrong combination is not null"
                );
            }
            // A prismatic joint's offset is a translation along its axis, R·a in the parent's
            // axes.
            Motion::Prismatic(a) => {
                let u = rotation * a.into_inner();
                let c = offset_along(n, ["x", "y", "z"], u);
                assert!(
                    id.is_null_combination(&c),
                    "{n}: its offset is a translation"
                );
            }
            // The next joint's translations along this joint's child axes are this joint's
            // translations along R's columns.
            Motion::Fixed => {
                let next = &chain.joints[j + 1].name;
                for (k, comp) in ["x", "y", "z"].into_iter().enumerate() {
                    let column = rotation.column(k);
                    let c = combination(&[
                        (&format!("{next}.{comp}"), 1.0),
                        (&format!("{n}.x"), -column[0]),
                        (&format!("{n}.y"), -column[1]),
                        (&format!("{n}.z"), -column[2]),
                    ]);
                    assert!(
                        id.is_null_combination(&c),
                        "{next}.{comp} through the fixed joint"
                    );
                }
            }
        }
        // A resolution is its offset; the offset comes first, so it is the resolution that is
        // reported dependent, with the offset's own expression where the offset is dependent too.
        if joint.motion.is_moving() {
            let (offset, resolution) = (at(&format!("{n}.offset")), at(&format!("{n}.resolution")));
            let c = combination(&[
                (&format!("{n}.resolution"), 1.0),
                (&format!("{n}.offset"), -1.0),
            ]);
            assert!(id.is_null_combination(&c));
            let res = &id.dependency(resolution).unwrap().terms;
            match id.dependency(offset) {
                None => {
                    assert_eq!(res.len(), 1);
                    assert_eq!(res[0].0, offset);
                    assert!((res[0].1 - 1.0).abs() < 1e-9);
                }
                Some(off) => {
                    assert_eq!(res.len(), off.terms.len());
                    for (r, o) in res.iter().zip(&off.terms) {
                        assert!(
                            r.0 == o.0 && (r.1 - o.1).abs() < 1e-9,
                            "{n}: {res:?} vs {:?}",
                            off.terms
                        );
                    }
                }
            }
            assert!(id.group_of(resolution).unwrap().sources.contains(&offset));
        }
    }
    assert_eq!(id.rank(), id.independent.len());
    // Everett, Driels & Mooring (1987): a complete, minimal model identified from full-pose
    // measurements has 4R + 2P + 6 parameters (R revolute, P prismatic joints), base and tool
    // included. The frame model is complete but for the tool's rotation about the two axes
    // perpendicular to the last (revolute) joint axis, which it has no source for (the rotation
    // about that axis is the joint's offset): 4·3 + 2·1 + 6 − 2 = 18.
    assert_eq!(id.rank(), 18);
    assert_dependencies_hold(
        &id,
        |q| frame_model::parameter_jacobian(&chain, q),
        &poses(chain.dof(), 10, 97),
    );
    let by_differences: Vec<_> = poses(chain.dof(), 16, 2)
        .iter()
        .map(|q| frame_jacobian_by_differences(&chain, q))
        .collect();
    assert_eq!(id.rank(), rank_by_differences(&by_differences, &scales));
}

/// [`jacobian_by_differences`] of the frame model.
fn frame_jacobian_by_differences(chain: &FrameChain, q: &[f64]) -> Matrix6xX<f64> {
    let sources = frame_model::source_count(chain);
    jacobian_by_differences(sources, frames::fk(chain, q), |delta| {
        let (c, q) = frame_model::perturb(chain, q, delta);
        frames::fk(&c, &q)
    })
}

/// Closed form: two equal columns at different scales, one zero column, one independent.
#[test]
fn duplicated_and_dead_columns() {
    let mut j = Matrix6xX::zeros(4);
    let u = [1.0, 2.0, 0.0, 0.0, 0.0, 3.0];
    let w = [0.0, 1.0, 0.0, 0.5, 0.0, 0.0];
    for r in 0..6 {
        j[(r, 0)] = u[r];
        j[(r, 1)] = u[r];
        j[(r, 3)] = w[r];
    }
    let id = identifiability(
        &[j],
        &["a", "b", "dead", "c"],
        &[2.0, 1.0, 1.0, 1.0],
        &Default::default(),
    )
    .unwrap();
    assert_eq!(id.rank(), 2);
    assert_eq!(id.independent, vec![0, 3]);
    // b's effect is a's, unit for unit, whatever the scales.
    assert_eq!(id.dependency(1).unwrap().terms.len(), 1);
    assert!((id.dependency(1).unwrap().terms[0].1 - 1.0).abs() < 1e-14);
    assert!(id.dependency(2).unwrap().terms.is_empty());
    assert_eq!(
        id.groups,
        vec![
            DependentGroup {
                sources: vec![0, 1],
                redundancy: 1
            },
            DependentGroup {
                sources: vec![2],
                redundancy: 1
            },
        ]
    );
    assert!(id.is_null_combination(&[1.0, -1.0, 0.0, 0.0]));
    assert!(id.is_null_combination(&[0.0, 0.0, 5.0, 0.0]));
    assert!(!id.is_null_combination(&[1.0, 0.0, 0.0, 0.0]));
    // Singular values of [2u, u, 0, w] (scaled): 0 and 0 below the tolerance, two above.
    assert_eq!(id.singular_values.len(), 4);
    assert!(id.singular_values[2] <= id.tolerance && id.singular_values[1] > id.tolerance);
}

#[test]
fn bad_input_is_an_error() {
    let j = Matrix6xX::<f64>::zeros(2);
    let opts = IdentifiabilityOptions::default();
    assert_eq!(
        identifiability::<&str>(&[], &[], &[], &opts),
        Err(IdentifiabilityError::NoPoses)
    );
    assert!(matches!(
        identifiability(std::slice::from_ref(&j), &["a"], &[1.0, 1.0], &opts),
        Err(IdentifiabilityError::Count {
            found: 1,
            expected: 2,
            ..
        })
    ));
    assert!(matches!(
        identifiability(
            &[j.clone(), Matrix6xX::zeros(3)],
            &["a", "b"],
            &[1.0, 1.0],
            &opts
        ),
        Err(IdentifiabilityError::Count { found: 3, .. })
    ));
    assert!(matches!(
        identifiability(std::slice::from_ref(&j), &["a", "b"], &[1.0, 0.0], &opts),
        Err(IdentifiabilityError::Scale { ref name, .. }) if name == "b"
    ));
    let mut nan = j.clone();
    nan[(4, 1)] = f64::NAN;
    assert!(matches!(
        identifiability(&[j.clone(), nan], &["a", "b"], &[1.0, 1.0], &opts),
        Err(IdentifiabilityError::NonFinite { pose: 1, ref name }) if name == "b"
    ));
    let bad = IdentifiabilityOptions {
        length_scale: -1.0,
        ..opts
    };
    assert!(matches!(
        identifiability(&[j], &["a", "b"], &[1.0, 1.0], &bad),
        Err(IdentifiabilityError::LengthScale(_))
    ));
}
