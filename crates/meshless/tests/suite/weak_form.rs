//! The classical weak form with nodes on the boundary (thesis Def. 4.3, §4.3.1–4.3.2) through
//! the library pipeline (`pde::run`, `study::convergence`): patch test, the convergence of
//! Figs. 4.8, 4.10, 4.11 and 4.13 at small sizes, the Taylor stabilisation's identities, other
//! domains, and the refused inputs.

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::Domain;
use meshless::kernel::Kernel;
use meshless::neighbors::NeighborSearch;
use meshless::ops::construction::GradientKind;
use meshless::ops::pipeline::{
    build_operators, BoundaryRule, Construction, NodalVolumes, OperatorSetup,
};
use meshless::pde::setup::{
    BallSetup, ConcentrationSetup, CorrectionName, CorrectionSetup, DomainSetup, ElasticitySetup,
    FormulationName, MeshSetup, NodalGradientName, PoissonSetup, WeightName,
};
use meshless::pde::weak::{taylor_stabilisation, TaylorParams};
use meshless::pde::{run, PdeError, RunReport, Setup};
use meshless::progress::Silent;
use meshless::smoothing::SmoothingRule;
use meshless::study::{convergence, StudyReport};
use meshless::Point;

/// The thesis's Poisson solution (4.10).
const SINE: &str = "sin(4*PI*x) * sin(8*PI*y)";
/// An affine solution for the patch test (Prop. 4.2).
const AFFINE: &str = "1 + 2*x - 3*y";
const FULL: CorrectionSetup = CorrectionSetup::Named(CorrectionName::Full);
const NONE: CorrectionSetup = CorrectionSetup::Named(CorrectionName::None);

/// The weak form with boundary nodes on the unit square: Halton, Dirichlet everywhere, the
/// singular weight for DMLS.
fn weak(exact: &str, gradient: NodalGradientName, correction: CorrectionSetup) -> Setup {
    let mut setup = Setup::new(MeshSetup::cells_per_node(1.0), PoissonSetup::exact(exact));
    setup.mesh = None;
    let disc = &mut setup.discretisation;
    disc.formulation = FormulationName::WeakBoundaryNodes;
    disc.gradient = Some(gradient);
    disc.weight = WeightName::Singular;
    disc.correction = Some(correction);
    setup
}

fn l2(report: &RunReport) -> f64 {
    report.errors.unwrap().l2_cloud.unwrap()
}

fn solve(setup: &Setup) -> RunReport {
    run::<2>(setup, &Silent).unwrap().report
}

fn study(setup: &Setup, sizes: &[usize]) -> StudyReport {
    convergence::<2>(setup, Some(sizes), None, &Silent).unwrap()
}

fn invalid_key(result: Result<impl std::fmt::Debug, PdeError>) -> String {
    match result {
        Err(PdeError::InvalidSetup { key, .. }) => key,
        other => panic!("expected an invalid set-up, got {other:?}"),
    }
}

/// Prop. 4.2: with a linear gradient corrected for compatibility an affine solution is exact,
/// with Dirichlet data everywhere or a Neumann part, with or without the Taylor term (which
/// vanishes on affine fields); uncorrected, it is not.
#[test]
fn the_corrected_weak_form_passes_the_patch_test_and_the_uncorrected_does_not() {
    for gradient in [NodalGradientName::Dmls, NodalGradientName::Rsph1] {
        for neumann in [None, Some("y >= 0.5")] {
            for delta in [0.0, 0.05] {
                let mut setup = weak(AFFINE, gradient, FULL);
                setup.cloud.n = Some(900);
                *setup.problem.neumann_mut() = neumann.map(String::from);
                setup.discretisation.taylor_delta = Some(delta);
                let report = solve(&setup);
                let errors = report.errors.unwrap();
                assert!(
                    errors.l2_cloud.unwrap() < 1e-10 && errors.h1_cloud.unwrap() < 1e-10,
                    "{gradient:?}, {neumann:?}, δ = {delta}: {errors:?}"
                );
                assert!(report.stokes_error.unwrap() < 1e-9, "{report:?}");
                assert_eq!(errors.absolute.l2_mesh, None, "no mesh, no mesh error");
            }
        }
        let mut uncorrected = weak(AFFINE, gradient, NONE);
        uncorrected.cloud.n = Some(900);
        let report = solve(&uncorrected);
        assert!(l2(&report) > 1e-3, "{gradient:?} uncorrected: {report:?}");
        assert!(report.stokes_error.unwrap() > 1.0, "{report:?}");
    }
}

/// The same on a disk and on a polygon with a hole: the boundary row projected onto Prop. 2.3
/// makes the correction solvable on any domain.
#[test]
fn the_patch_test_holds_on_a_disk_and_on_a_polygon_with_a_hole() {
    let mut disk = weak(AFFINE, NodalGradientName::Dmls, FULL);
    disk.domain = DomainSetup {
        ball: Some(BallSetup {
            center: vec![0.5, 0.5],
            radius: 0.4,
        }),
        ..DomainSetup::default()
    };
    disk.cloud.n = Some(800);
    let mut holed = weak(AFFINE, NodalGradientName::Dmls, FULL);
    holed.domain = DomainSetup {
        polygon: Some(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
        holes: vec![vec![[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]]],
        ..DomainSetup::default()
    };
    holed.cloud.n = Some(900);
    // Neumann on the hole, Dirichlet on the outer square.
    *holed.problem.neumann_mut() = Some("(x - 0.5)^2 + (y - 0.5)^2 < 0.05".into());
    for setup in [disk, holed] {
        let report = solve(&setup);
        assert!(l2(&report) < 1e-10, "{:?}: {report:?}", setup.domain);
    }
}

/// The weak form of `weak` with the elasticity problem `problem` in place of Poisson.
fn weak_elastic(problem: ElasticitySetup, correction: CorrectionSetup, n: usize) -> Setup {
    let mut setup = weak(AFFINE, NodalGradientName::Dmls, correction);
    setup.problem = problem.into();
    setup.cloud.n = Some(n);
    setup
}

/// Elasticity in the corrected weak form with boundary nodes (issue 13, item 1): an affine
/// displacement (constant stress, tractions `σ n` on `y ≥ ½`) is reproduced to round-off,
/// stress included, with and without the Taylor term, and not without the correction; the
/// stress concentration of a constant stress is its principal value.
#[test]
fn elasticity_in_the_corrected_weak_form_passes_the_patch_test() {
    let exact = ["0.1 + 0.3*x - 0.2*y", "-0.2 + 0.5*x + 0.4*y"];
    for delta in [0.0, 0.3] {
        let mut problem = ElasticitySetup::exact(1.0, 0.3, &exact).with_neumann("y >= 0.5");
        problem.stress_concentration = Some(Box::new(ConcentrationSetup::at("x > 0.5", 1.0)));
        let mut setup = weak_elastic(problem, FULL, 900);
        setup.discretisation.taylor_delta = Some(delta);
        let solution = run::<2>(&setup, &Silent).unwrap();
        let errors = solution.report.errors.unwrap();
        assert!(
            errors.l2_cloud.unwrap() < 1e-10 && errors.h1_cloud.unwrap() < 1e-10,
            "δ = {delta}: {errors:?}"
        );
        let mechanics = solution.report.mechanics.as_ref().unwrap();
        // σ of ∇u = [[0.3, 0.5], [-0.2, 0.4]] (∂_k u_l) in plane stress, Y = 1, ν = 0.3.
        let material =
            meshless::pde::Material::new(1.0, 0.3, 2, meshless::pde::Plane::Stress).unwrap();
        let sigma = material.stress(&nalgebra::SMatrix::<f64, 2, 2>::new(0.3, 0.5, -0.2, 0.4));
        let sigma_1 = meshless::pde::elasticity::principal_stresses(&sigma)[0];
        let k = mechanics.stress_concentration.unwrap();
        assert!((k - sigma_1).abs() < 1e-9, "{k} against {sigma_1}");
        let stress = solution.stress.as_ref().unwrap();
        let worst = stress.stress.iter().fold(0.0f64, |m, s| m.max((s - sigma).norm()));
        assert!(worst < 1e-9, "δ = {delta}: stress off by {worst:e}");
    }
    let problem = ElasticitySetup::exact(1.0, 0.3, &exact).with_neumann("y >= 0.5");
    let uncorrected = run::<2>(&weak_elastic(problem, NONE, 900), &Silent).unwrap();
    let l2 = uncorrected.report.errors.unwrap().l2_cloud.unwrap();
    assert!(l2 > 1e-4, "uncorrected: {l2:e}");
}

/// The reactions of the weak form balance the applied loads exactly (`K` annihilates the
/// translations): a strip stretched by prescribed displacements on `x = 0` and `x = 1`,
/// traction-free elsewhere, no body force — the two reactions are equal and opposite to
/// round-off, the one on `x = 1` pulls (0.0103 for the strain 0.01 of a unit square); and a
/// manufactured displacement converges.
#[test]
fn elasticity_in_the_weak_form_balances_its_reactions_and_converges() {
    let texts = |t: [&str; 2]| Some(t.iter().map(|s| s.to_string()).collect());
    let stretch = ElasticitySetup {
        exact: None,
        body_force: texts(["0", "0"]),
        dirichlet_data: texts(["0.01 * x", "0"]),
        neumann_data: texts(["0", "0"]),
        neumann: Some("(x - 1e-9) min (1 - 1e-9 - x) > 0".into()),
        reaction_parts: Some(vec!["x < 0.5".into(), "x > 0.5".into()]),
        ..ElasticitySetup::exact(1.0, 0.3, &["0", "0"])
    };
    let report = run::<2>(&weak_elastic(stretch, FULL, 900), &Silent).unwrap().report;
    let reactions = &report.mechanics.as_ref().unwrap().reactions;
    let (left, right) = (&reactions[0], &reactions[1]);
    eprintln!("reactions: {left:?}, {right:?}");
    assert!(right[0] > 1e-3, "{reactions:?}");
    for a in 0..2 {
        assert!((left[a] + right[a]).abs() < 1e-12, "{reactions:?}");
    }

    // A smooth displacement, tractions on y ≥ ½: L² and H¹ errors fall at about h^0.9 over
    // 900 … 6 400 nodes (measured 0.94 and 0.90), as the scalar weak form does on a smooth
    // solution at these sizes (0.84 and 0.93 for u = 0.1 sin 2x cos y): the uniform volumes
    // `|Ω|/n` of the boundary-node cloud integrate to first order.
    let exact = ["0.1 * sin(2*x) * cos(y)", "0.1 * x * y * y"];
    let problem = ElasticitySetup::exact(1.0, 0.3, &exact).with_neumann("y >= 0.5");
    let report = study(&weak_elastic(problem, FULL, 900), &[900, 1600, 3600, 6400]);
    let errors: Vec<f64> = report
        .runs
        .iter()
        .map(|r| r.errors.unwrap().l2_cloud.unwrap())
        .collect();
    assert!(errors.windows(2).all(|e| e[1] < e[0]), "{errors:?}");
    let (l2, h1) = (
        report.rates.l2_cloud.unwrap(),
        report.rates.h1_cloud.unwrap(),
    );
    assert!(l2 >= 0.8 && h1 >= 0.8, "{:?}", report.rates);
}

/// Fig. 4.11: corrected RSPH1 and DMLS on Halton clouds converge at about h^1.8 (asserted
/// ≥ 1.6; measured 1.82 and 1.78 over 900…10 000 nodes).
#[test]
fn fig_4_11_corrected_rsph1_and_dmls_converge_at_second_order() {
    for gradient in [NodalGradientName::Dmls, NodalGradientName::Rsph1] {
        let report = study(&weak(SINE, gradient, FULL), &[900, 2500, 4900, 10000]);
        let rate = report.rates.l2_cloud.unwrap();
        assert!(rate >= 1.6, "{gradient:?}: L² rate {rate}");
        assert!(report.runs.iter().all(|r| r.stokes_error.unwrap() < 1e-8));
    }
}

/// Fig. 4.8: uncorrected DMLS without stabilisation on Halton clouds does not converge; the
/// error stays above 50 % (measured > 200 %) on the finer clouds.
#[test]
fn fig_4_8_uncorrected_dmls_without_stabilisation_stays_above_half() {
    let report = study(
        &weak(SINE, NodalGradientName::Dmls, NONE),
        &[2500, 4900, 10000],
    );
    for run in &report.runs {
        assert!(l2(run) > 0.5, "n = {}: {}", run.n_nodes, l2(run));
    }
}

/// Fig. 4.10: the Taylor stabilisation (4.33)–(4.34) repairs uncorrected RSPH1 on a
/// 2 500-node Halton cloud: the error falls from its unstabilised value to an optimum, then
/// rises towards 100 % as δ grows (measured 192 % at δ = 0, 22 % at δ = 0.3, 97 % at δ = 20;
/// the thesis's optimum is δ ≈ 0.1, its `h^d/V` ratio not being given).
#[test]
fn fig_4_10_the_taylor_stabilisation_has_an_optimal_delta() {
    let errors: Vec<f64> = [0.0, 0.3, 20.0]
        .iter()
        .map(|&delta| {
            let mut setup = weak(SINE, NodalGradientName::Rsph1, NONE);
            setup.discretisation.taylor_delta = Some(delta);
            l2(&solve(&setup))
        })
        .collect();
    assert!(errors[0] > 1.0, "{errors:?}");
    assert!(errors[1] < errors[0] / 4.0, "{errors:?}");
    assert!(errors[2] > 2.0 * errors[1] && errors[2] < 1.0, "{errors:?}");
}

/// Fig. 4.13: a partial correction stopped at a Stokes error of 0.5 gives the error of the
/// full correction to within 15 % (measured 0.2 %), at the same rate.
#[test]
fn fig_4_13_partial_correction_to_half_matches_the_full_correction() {
    let sizes = [900, 2500, 4900, 10000];
    let full = study(&weak(SINE, NodalGradientName::Dmls, FULL), &sizes);
    let partial = study(
        &weak(
            SINE,
            NodalGradientName::Dmls,
            CorrectionSetup::StokesTarget(0.5),
        ),
        &sizes,
    );
    for (f, p) in full.runs.iter().zip(&partial.runs) {
        assert!((p.stokes_error.unwrap() - 0.5).abs() < 1e-6, "{p:?}");
        let ratio = l2(p) / l2(f);
        assert!(
            (ratio - 1.0).abs() < 0.15,
            "n = {}: ratio {ratio}",
            p.n_nodes
        );
    }
    assert!(
        partial.rates.l2_cloud.unwrap() >= 1.6,
        "{:?}",
        partial.rates
    );
}

/// The Taylor term `S = Rᵀ W R` is symmetric, vanishes on affine fields for a linearly
/// consistent gradient (DMLS), and is positive on a non-affine one.
#[test]
fn the_taylor_stabilisation_is_symmetric_and_vanishes_on_affine_fields() {
    let domain = Domain::<2>::unit_box();
    let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, 400).unwrap();
    let setup = OperatorSetup {
        construction: Construction::Gradient(GradientKind::Dmls {
            order: 1,
            singular: true,
        }),
        kernel: Kernel::default(),
        volumes: NodalVolumes::Uniform,
        boundary: BoundaryRule::Row {
            nodes: None,
            project: true,
        },
        smoothing: SmoothingRule::Neighbours(4.0),
        search: NeighborSearch::default(),
        correction: None,
    };
    let (cloud, operators, report) = build_operators(&setup, cloud, &domain).unwrap();
    let s = taylor_stabilisation(
        &operators,
        &cloud.points,
        report.h,
        1.0,
        &TaylorParams::new(0.1),
    );
    assert!(s.is_symmetric(1e-12 * s.values().iter().fold(0.0f64, |m, v| m.max(v.abs()))));
    let affine: Vec<f64> = cloud.points.iter().map(|x| 1.0 + 2.0 * x[0] - 3.0 * x[1]).collect();
    let scale: f64 = s.values().iter().map(|v| v.abs()).sum::<f64>() / cloud.n_nodes() as f64;
    let residual = s.mul_vec(&affine).iter().fold(0.0f64, |m, r| m.max(r.abs()));
    assert!(
        residual < 1e-11 * scale,
        "S·affine = {residual:e} (scale {scale:e})"
    );
    let quadratic: Vec<f64> = cloud.points.iter().map(|x: &Point<2>| x.norm_squared()).collect();
    let energy: f64 = s.mul_vec(&quadratic).iter().zip(&quadratic).map(|(a, b)| a * b).sum();
    assert!(energy > 0.0, "{energy}");
}

#[test]
fn a_dirichlet_part_that_selects_no_boundary_node_is_refused() {
    let mut setup = weak(AFFINE, NodalGradientName::Dmls, FULL);
    setup.cloud.n = Some(400);
    *setup.problem.neumann_mut() = Some("x > -1".into());
    match run::<2>(&setup, &Silent) {
        Err(PdeError::NoDirichletNode { boundary_nodes }) => assert!(boundary_nodes > 0),
        other => panic!("expected NoDirichletNode, got {other:?}"),
    }
}

#[test]
fn a_cloud_file_outside_the_domain_is_refused() {
    let path = std::env::temp_dir().join(format!("weak-outside-{}.csv", std::process::id()));
    std::fs::write(&path, "x,y\n0.5,0.5\n0.6,0.5\n0.99,0.99\n").unwrap();
    let mut setup = weak(AFFINE, NodalGradientName::Dmls, FULL);
    setup.domain = DomainSetup {
        ball: Some(BallSetup {
            center: vec![0.5, 0.5],
            radius: 0.4,
        }),
        ..DomainSetup::default()
    };
    setup.cloud.file = Some(path.clone());
    let result = run::<2>(&setup, &Silent);
    std::fs::remove_file(&path).ok();
    match result {
        Err(PdeError::Data(meshless::Error::NodeOutsideDomain { node, .. })) => {
            assert_eq!(node, 2)
        }
        other => panic!("expected NodeOutsideDomain, got {other:?}"),
    }
}

#[test]
fn bad_domains_and_weak_form_keys_name_their_key() {
    let base = || weak(AFFINE, NodalGradientName::Dmls, FULL);
    let square = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    // A crack leaving the domain, a crack crossing a hole, cracks (not yet in the weak form).
    let mut s = base();
    s.domain.cracks = vec![[0.5, 0.5, 1.5, 0.5]];
    assert_eq!(invalid_key(s.validate()), "domain.cracks");
    let mut s = base();
    s.domain = DomainSetup {
        polygon: Some(square.clone()),
        holes: vec![vec![[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]]],
        cracks: vec![[0.2, 0.5, 0.8, 0.5]],
        ..DomainSetup::default()
    };
    match s.domain.domain::<2>() {
        Err(PdeError::InvalidSetup { key, message }) => {
            assert_eq!(key, "domain.cracks");
            assert!(message.contains("crosses"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    let mut s = base();
    s.domain.cracks = vec![[0.0, 0.5, 0.5, 0.5]];
    s.domain.domain::<2>().expect("an edge crack lies in the domain");
    assert_eq!(invalid_key(s.validate()), "domain.cracks");
    // Exactly one shape; holes need a polygon; a bad ball.
    let mut s = base();
    s.domain.polygon = Some(square.clone());
    s.domain.corners = Some(vec![0.0, 0.0, 1.0, 1.0]);
    assert_eq!(invalid_key(s.validate()), "domain");
    let mut s = base();
    s.domain.holes = vec![square.clone()];
    assert_eq!(invalid_key(s.validate()), "domain.holes");
    let mut s = base();
    s.domain = DomainSetup {
        ball: Some(BallSetup {
            center: vec![0.5, 0.5],
            radius: -1.0,
        }),
        ..DomainSetup::default()
    };
    assert_eq!(invalid_key(s.validate()), "domain.ball.radius");
    let mut s = base();
    s.domain = DomainSetup {
        polygon: Some(vec![[0.0, 0.0], [1.0, 0.0]]),
        ..DomainSetup::default()
    };
    assert_eq!(invalid_key(s.validate()), "domain.polygon");
    // The weak form's keys: ranges, and only with the weak form.
    let mut s = base();
    s.discretisation.correction = Some(CorrectionSetup::StokesTarget(-0.5));
    assert_eq!(invalid_key(s.validate()), "discretisation.correction");
    let mut s = base();
    s.discretisation.taylor_alpha = Some(0.0);
    assert_eq!(invalid_key(s.validate()), "discretisation.taylor_alpha");
    let mut s = base();
    s.discretisation.taylor_delta = Some(-1.0);
    assert_eq!(invalid_key(s.validate()), "discretisation.taylor_delta");
    let mut s = base();
    s.discretisation.stabilisation = 2.0;
    assert_eq!(invalid_key(s.validate()), "discretisation.stabilisation");
    let mut s = base();
    s.mesh = Some(MeshSetup::cells_per_node(1.0));
    assert_eq!(invalid_key(s.validate()), "mesh");
    let mut s = base();
    s.cloud.boundary_nodes = Some(0);
    assert_eq!(invalid_key(s.validate()), "cloud.boundary_nodes");
    let mut s = Setup::new(MeshSetup::cells_per_node(1.0), PoissonSetup::exact(AFFINE));
    s.discretisation.gradient = Some(NodalGradientName::Rsph1);
    assert_eq!(invalid_key(s.validate()), "discretisation.gradient");
    s.discretisation.gradient = None;
    s.domain.ball = Some(BallSetup {
        center: vec![0.5, 0.5],
        radius: 0.4,
    });
    assert_eq!(invalid_key(s.validate()), "domain");
    s.domain.ball = None;
    s.mesh = None;
    assert_eq!(invalid_key(s.validate()), "mesh");
    // A mesh formulation does not silently ignore cracks either.
    s.mesh = Some(MeshSetup::cells_per_node(1.0));
    s.domain.cracks = vec![[0.2, 0.5, 0.6, 0.5]];
    assert_eq!(invalid_key(s.validate()), "domain.cracks");
}

/// Plain SPH is not linearly consistent, so it cannot be corrected: a typed error.
#[test]
fn correcting_a_gradient_that_is_not_linearly_consistent_is_an_error() {
    let mut setup = weak(AFFINE, NodalGradientName::Sph, FULL);
    setup.cloud.n = Some(400);
    match run::<2>(&setup, &Silent) {
        Err(PdeError::Data(meshless::Error::NotLinearlyConsistent { .. })) => {}
        other => panic!("expected NotLinearlyConsistent, got {other:?}"),
    }
}
