//! Linear elasticity in the traversing-edge trace formulation (thesis §4.3.5, eqs. 4.51–4.56)
//! through the library pipeline: the patch test (Dirichlet everywhere on the disk; symmetry
//! planes plus tractions on the quarter plate with a hole), zero stress under a rigid-body
//! motion, the convergence on a manufactured displacement, the trace identity of the
//! condensation with normal/tangential splits, the plate with a hole (Figs 4.25–4.26) and its
//! reaction balance, and the refused inputs.

use meshless::pde::setup::{
    BallSetup, ConcentrationSetup, CorrectionName, CorrectionSetup, DomainSetup, ElasticitySetup,
    FormulationName, MeshSetup, NodalGradientName, PoissonSetup, WeightName,
};
use meshless::pde::{run, Constraint, PdeError, ProblemSetup, Setup, Solution};
use meshless::progress::Silent;
use meshless::study::convergence;

const FULL: CorrectionSetup = CorrectionSetup::Named(CorrectionName::Full);
const NONE: CorrectionSetup = CorrectionSetup::Named(CorrectionName::None);
/// An affine displacement: constant strain, with shear.
const AFFINE: [&str; 2] = ["0.1 + 0.2*x - 0.3*y", "-0.05 + 0.15*x + 0.25*y"];

fn disk() -> DomainSetup {
    DomainSetup {
        ball: Some(BallSetup {
            center: vec![0.5, 0.5],
            radius: 0.4,
        }),
        ..DomainSetup::default()
    }
}

/// The thesis's quarter plate `[0,1]² ∖ B(0, 0.2)`.
fn quarter_plate() -> DomainSetup {
    DomainSetup {
        corners: Some(vec![0.0, 0.0, 1.0, 1.0]),
        ball_holes: vec![BallSetup {
            center: vec![0.0, 0.0],
            radius: 0.2,
        }],
        ..DomainSetup::default()
    }
}

/// The trace formulation of the elasticity problem `problem` on `domain`: Halton cover, linear
/// DMLS (kernel weight), `correction`, Taylor `δ = 0.3`, 600 interior nodes.
fn trace(domain: DomainSetup, problem: ElasticitySetup, correction: CorrectionSetup) -> Setup {
    let mut setup = Setup::new(MeshSetup::cells_per_node(1.0), problem);
    setup.mesh = None;
    setup.domain = domain;
    setup.cloud.n = Some(600);
    let disc = &mut setup.discretisation;
    disc.formulation = FormulationName::Trace;
    disc.gradient = Some(NodalGradientName::Dmls);
    disc.weight = WeightName::Regular;
    disc.correction = Some(correction);
    disc.taylor_delta = Some(0.3);
    setup
}

fn affine() -> ElasticitySetup {
    ElasticitySetup::exact(1.0, 0.3, &AFFINE)
}

/// The symmetry planes `x = 0` and `y = 0` of the quarter plate as the Dirichlet part,
/// normal displacement only; tractions elsewhere.
fn with_symmetry_planes(mut problem: ElasticitySetup) -> ElasticitySetup {
    problem.constrain = Some(Constraint::Normal);
    problem.with_neumann("x * y > 0.000000001")
}

fn solve(setup: &Setup) -> Solution<2> {
    run::<2>(setup, &Silent).unwrap()
}

/// `max_k |u_k − u_ex,k| / max_k |u_ex,k|` over every node of `C` (interior and boundary).
fn nodal_error(solution: &Solution<2>) -> f64 {
    let exact = solution.exact.as_ref().unwrap();
    let scale = exact.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    let error = solution
        .values
        .iter()
        .zip(exact)
        .fold(0.0f64, |m, (u, e)| m.max((u - e).abs()));
    error / scale
}

/// The patch test of the trace formulation (§4.3.5, check 1 of digest §(c)): corrected for
/// (4.47), an affine displacement is reproduced at every node to ≤ 1e-10 relative — on the
/// disk with the displacement prescribed everywhere, and on the quarter plate with the normal
/// displacement prescribed on the symmetry planes and tractions `σ n` elsewhere (the hole
/// included); uncorrected, it is not.
#[test]
fn the_corrected_trace_elasticity_passes_the_patch_test_and_the_uncorrected_does_not() {
    let cases = [
        ("disk, Dirichlet", disk(), affine()),
        (
            "plate, symmetry + traction",
            quarter_plate(),
            with_symmetry_planes(affine()),
        ),
    ];
    for (name, domain, problem) in cases {
        let corrected = solve(&trace(domain.clone(), problem.clone(), FULL));
        let e = nodal_error(&corrected);
        let errors = corrected.report.errors.unwrap();
        eprintln!("{name}: nodal {e:.3e}, {errors:?}");
        assert!(e <= 1e-10, "{name}: {e:e}");
        assert!(errors.h1_cloud.unwrap() <= 1e-10, "{name}: {errors:?}");
        let uncorrected = solve(&trace(domain, problem, NONE));
        let e = nodal_error(&uncorrected);
        eprintln!("{name}, uncorrected: nodal {e:.3e}");
        assert!(e > 1e-4, "{name}, uncorrected: {e:e}");
    }
}

/// The Stokes error (4.50) of the elastic trace system (`trace_elasticity::stokes_error`):
/// with the displacement prescribed on all of `∂C` it is the scalar one of the Poisson trace
/// system on the same cloud (its Gram is the scalar Gram ⊗ I); the full correction of (4.47)
/// makes it vanish, with symmetry planes too; uncorrected it is of order one (Fig. 4.18).
#[test]
fn the_elastic_trace_stokes_error_is_the_scalar_one_and_the_correction_removes_it() {
    for correction in [NONE, FULL] {
        let elastic = solve(&trace(disk(), affine(), correction)).report;
        let mut scalar = trace(disk(), affine(), correction);
        scalar.problem = PoissonSetup::exact("1 + x - y").into();
        let scalar = run::<2>(&scalar, &Silent).unwrap().report;
        let (e, s) = (elastic.stokes_error.unwrap(), scalar.stokes_error.unwrap());
        eprintln!("{correction:?}: elastic {e:.6e}, scalar {s:.6e}");
        assert!((e - s).abs() <= 1e-10 * s.max(1e-12), "{e:e} against {s:e}");
    }
    let uncorrected = solve(&trace(disk(), affine(), NONE)).report;
    assert!(uncorrected.stokes_error.unwrap() > 1e-2);
    let planes = with_symmetry_planes(affine());
    let corrected = solve(&trace(quarter_plate(), planes.clone(), FULL)).report;
    let uncorrected = solve(&trace(quarter_plate(), planes, NONE)).report;
    let (c, u) = (
        corrected.stokes_error.unwrap(),
        uncorrected.stokes_error.unwrap(),
    );
    eprintln!("plate, symmetry planes: corrected {c:.3e}, uncorrected {u:.3e}");
    assert!(c < 1e-9, "{c:e}");
    assert!(u > 1e-2, "{u:e}");
}

/// A rigid-body motion (translation and infinitesimal rotation) prescribed on the boundary
/// gives zero stress at every node.
#[test]
fn a_rigid_body_motion_gives_zero_stress() {
    let rigid = ElasticitySetup::exact(1.0, 0.3, &["0.3 - 0.2*(y - 0.5)", "-0.1 + 0.2*(x - 0.5)"]);
    let solution = solve(&trace(disk(), rigid, FULL));
    let stress = solution.stress.as_ref().unwrap();
    let worst = stress.stress.iter().fold(0.0f64, |m, s| m.max(s.norm()));
    // The stress of a unit strain is of order Y = 1.
    assert!(worst < 1e-10, "{worst:e}");
    assert!(nodal_error(&solution) < 1e-10);
}

/// Convergence on a manufactured displacement on the disk (the elasticity analogue of
/// Fig. 4.20, corrected DMLS, δ = 0.3): displacement L² rate ≥ 1.7 and discrete H¹ rate ≥ 0.9,
/// with the displacement prescribed everywhere and with tractions on the right half.
#[test]
fn the_corrected_trace_elasticity_converges_on_a_manufactured_displacement() {
    let exact = ["sin(PI*x) * cos(PI*y)", "x*y + sin(2*PI*x) * sin(PI*y)"];
    for neumann in [None, Some("x > 0.5")] {
        let mut problem = ElasticitySetup::exact(1.0, 0.3, &exact);
        problem.neumann = neumann.map(String::from);
        let setup = trace(disk(), problem, FULL);
        let report =
            convergence::<2>(&setup, Some(&[600, 1200, 2400, 4800]), None, &Silent).unwrap();
        for r in &report.runs {
            eprintln!("{neumann:?} n = {}: {:?}", r.n_nodes, r.errors.unwrap());
        }
        let rates = report.rates;
        eprintln!("{neumann:?}: {rates:?}");
        assert!(rates.l2_cloud.unwrap() >= 1.7, "{neumann:?}: {rates:?}");
        assert!(rates.h1_cloud.unwrap() >= 0.9, "{neumann:?}: {rates:?}");
        let finest = report.runs.last().unwrap().errors.unwrap();
        assert!(finest.l2_cloud.unwrap() < 2e-2, "{finest:?}");
    }
}

/// The plate with a hole (Figs 4.25–4.26) at the thesis's size, about 1235 interior nodes:
/// the far-field stress at `x = 1` is the applied `σ_xx = 1`, and the reaction of the
/// symmetry plane `x = 0` (`reaction_parts`) balances the applied traction, `∫_{x=0} σ n =
/// (−1, 0)` within 2 %, while the plane `y = 0` carries none.
#[test]
fn the_plate_with_a_hole_is_in_equilibrium() {
    let solution = plate(
        1235,
        Some(vec!["x <= 0.000000001".into(), "y <= 0.000000001".into()]),
    );
    let report = &solution.report;
    eprintln!("{:?}", report.mechanics);
    let stress = solution.stress.as_ref().unwrap();
    let (mut far, mut count) = (0.0, 0);
    for (x, s) in solution.points.iter().zip(&stress.stress) {
        if x[0] > 0.9 {
            far += s[(0, 0)];
            count += 1;
        }
    }
    let far = far / count as f64;
    assert!((far - 1.0).abs() < 0.03, "σ_xx near x = 1: {far}");
    let reactions = &report.mechanics.as_ref().unwrap().reactions;
    eprintln!("reactions of the symmetry planes x = 0, y = 0: {reactions:?}");
    let [x_plane, y_plane] = &reactions[..] else {
        panic!("{reactions:?}")
    };
    assert!((x_plane[0] + 1.0).abs() < 0.02, "{x_plane:?}");
    assert!(x_plane[1].abs() < 0.02, "{x_plane:?}");
    assert!(
        y_plane[0].abs() < 0.02 && y_plane[1].abs() < 0.02,
        "{y_plane:?}"
    );
}

/// `examples/plate-hole.toml` with `n` interior nodes.
fn plate(n: usize, reaction_parts: Option<Vec<String>>) -> Solution<2> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/plate-hole.toml"
    );
    let mut setup: Setup = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    setup.cloud.n = Some(n);
    if let ProblemSetup::Elasticity(e) = &mut setup.problem {
        e.reaction_parts = reaction_parts;
    }
    solve(&setup)
}

/// The point estimator of the peak stress ([`meshless::pde::point_stress`]) on the Kirsch
/// solution of the infinite plate put on the quarter plate with a hole
/// (`examples/study-plate-hole-kirsch.toml`: its tractions on the outer edges, symmetry
/// planes), where the exact `σ_xx(0, 0.2) = 3σ`: the cubic fit of the displacements over
/// 5 h lands within 6 % at the thesis's size and within 4 % from 2 500 nodes on (measured
/// 2.857, 3.099, 3.070: −4.8 %, +3.3 %, +2.3 %; +6.9 % and +1.2 % at 10 000 and 20 000, the
/// local error of the solution at the top of the hole, README "The plate with a hole"),
/// while the largest nodal σ₁ on the hole stays more than 5 % low on all three clouds
/// (measured 2.438, 2.762, 2.704).
#[test]
fn the_point_estimator_of_the_peak_stress_converges_on_kirsch() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/study-plate-hole-kirsch.toml"
    );
    let mut setup: Setup = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut concentration = |n: usize, estimator: ConcentrationSetup| -> f64 {
        setup.cloud.n = Some(n);
        let ProblemSetup::Elasticity(e) = &mut setup.problem else {
            unreachable!("an elasticity case")
        };
        e.stress_concentration = Some(Box::new(estimator));
        let mechanics = solve(&setup).report.mechanics.unwrap();
        mechanics.stress_concentration.unwrap()
    };
    for (n, band) in [(1235, 0.06), (2500, 0.04), (5000, 0.04)] {
        let point = concentration(n, ConcentrationSetup::point(&[0.0, 0.2], 1.0));
        let largest = concentration(n, ConcentrationSetup::at("x^2 + y^2 <= 0.0401", 1.0));
        eprintln!("{n}: point {point:.4}, largest nodal {largest:.4}");
        assert!((point / 3.0 - 1.0).abs() < band, "{n}: {point}");
        assert!(largest / 3.0 - 1.0 < -0.05, "{n}: {largest}");
    }
}

/// The tangential-only constraint: on the disk with the tangential displacement prescribed on
/// the right half (which fixes both translations and the rotation; on the plate's symmetry
/// planes it would leave the rotation about the corner free) and the normal traction as data,
/// the affine displacement is reproduced too.
#[test]
fn a_tangential_constraint_passes_the_patch_test() {
    let mut problem = affine().with_neumann("x < 0.5");
    problem.constrain = Some(Constraint::Tangential);
    let solution = solve(&trace(disk(), problem, FULL));
    let e = nodal_error(&solution);
    assert!(e <= 1e-10, "{e:e}");
}

fn key_of(setup: &Setup) -> String {
    match run::<2>(setup, &Silent) {
        Err(PdeError::InvalidSetup { key, .. }) | Err(PdeError::Expression { key, .. }) => key,
        Err(other) => panic!("expected an invalid set-up, got {other}"),
        Ok(_) => panic!("expected an invalid set-up, got a solution"),
    }
}

/// Bad input names its key: a stress concentration with efg-vc, a traction given in the prescribed direction of a Dirichlet part, a zero
/// nominal stress, disks cut out of something other than a 2-D box, overlapping disks.
#[test]
fn bad_trace_elasticity_input_names_its_key() {
    let mut nitsche = trace(quarter_plate(), with_symmetry_planes(affine()), FULL);
    nitsche.domain = DomainSetup::new_box(vec![0.0, 0.0, 1.0, 1.0]);
    nitsche.discretisation = Default::default();
    nitsche.mesh = Some(MeshSetup::cells_per_node(1.0));
    // The Nitsche formulations read `constrain` too (tests/suite/elasticity.rs).
    nitsche.validate().unwrap();
    let ProblemSetup::Elasticity(e) = &mut nitsche.problem else {
        unreachable!()
    };
    e.constrain = None;
    e.stress_concentration = Some(Box::new(ConcentrationSetup::at("x < 0.1", 1.0)));
    // The Nitsche formulations report it too; efg-vc, with its own assembly, does not.
    nitsche.validate().unwrap();
    nitsche.discretisation.formulation = FormulationName::EfgVc;
    assert_eq!(key_of(&nitsche), "problem.stress_concentration");

    // σ e_x on every part, x = 0 included, where the normal displacement is prescribed.
    let mut problem = with_symmetry_planes(ElasticitySetup {
        exact: None,
        body_force: Some(vec!["0".into(), "0".into()]),
        dirichlet_data: Some(vec!["0".into(), "0".into()]),
        neumann_data: Some(vec!["nx".into(), "0".into()]),
        ..affine()
    });
    let loaded = trace(quarter_plate(), problem.clone(), FULL);
    assert_eq!(key_of(&loaded), "problem.neumann_data");
    problem.stress_concentration = Some(Box::new(ConcentrationSetup::at("x < 0.1", 0.0)));
    let zero = trace(quarter_plate(), problem, FULL);
    assert_eq!(key_of(&zero), "problem.stress_concentration.nominal");
    // The point estimator's keys: exactly one of `at` and `point`, `D` coordinates, a
    // positive radius, a degree 1 … 3, fit parameters only with `point`, enough nodes.
    type Edit = fn(&mut ConcentrationSetup);
    let cases: [(&str, Edit); 7] = [
        ("problem.stress_concentration", |c| {
            c.at = Some("x < 0.1".into())
        }),
        ("problem.stress_concentration", |c| c.point = None),
        ("problem.stress_concentration.point", |c| {
            c.point = Some(vec![0.0])
        }),
        ("problem.stress_concentration.radius", |c| {
            c.radius = Some(0.0)
        }),
        ("problem.stress_concentration.order", |c| c.order = Some(4)),
        ("problem.stress_concentration.radius", |c| {
            c.radius = Some(0.3)
        }),
        ("problem.stress_concentration.order", |c| {
            c.point = None;
            c.at = Some("x < 0.1".into());
            c.order = Some(2);
        }),
    ];
    for (key, edit) in cases {
        let mut concentration = ConcentrationSetup::point(&[0.0, 0.2], 1.0);
        edit(&mut concentration);
        let mut valid = with_symmetry_planes(affine());
        valid.stress_concentration = Some(Box::new(concentration));
        assert_eq!(key_of(&trace(quarter_plate(), valid, FULL)), key);
    }

    let mut ball = trace(disk(), affine(), FULL);
    ball.domain.ball_holes = quarter_plate().ball_holes;
    assert_eq!(key_of(&ball), "domain.ball_holes");
    let mut overlapping = trace(quarter_plate(), affine(), FULL);
    overlapping.domain.ball_holes.push(BallSetup {
        center: vec![0.1, 0.1],
        radius: 0.2,
    });
    assert_eq!(key_of(&overlapping), "domain.ball_holes");

    // Crack faces exist for Poisson only: a cracked elasticity case is refused, not solved as
    // if the crack were absent.
    let mut cracked = trace(quarter_plate(), with_symmetry_planes(affine()), FULL);
    cracked.domain.cracks = vec![[0.5, 0.3, 0.5, 0.6]];
    assert_eq!(key_of(&cracked), "domain.cracks");
}

/// The thick-walled sphere `B(0, 1) ∖ B(0, 1/2)` (`examples/lame-sphere.toml`): the corrected
/// trace elasticity passes the 3-D patch test with the hole under traction and the outer sphere
/// held, and on the Lamé solution under internal pressure its error falls under refinement
/// (asserted at small size: L² below 3 % at 4000 nodes and falling from 2000 at a rate ≥ 0.8 —
/// the Halton sequence makes single steps noisy; the example's study over 2000…32 000 nodes
/// gives h^1.76, README "Linear elasticity").
#[test]
fn the_thick_sphere_passes_the_patch_test_and_converges_to_lame() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let text = std::fs::read_to_string(examples.join("lame-sphere.toml")).unwrap();
    let lame: Setup = toml::from_str(&text).unwrap();
    let mut patch = lame.clone();
    let ProblemSetup::Elasticity(problem) = &mut patch.problem else {
        panic!("lame-sphere.toml is an elasticity case")
    };
    problem.exact = Some(
        [
            "1 + 0.1*x - 0.2*y + 0.3*z",
            "0.2*x + 0.1*z",
            "-0.1*y + 0.05*z",
        ]
        .map(String::from)
        .to_vec(),
    );
    patch.cloud.n = Some(1500);
    patch.solver.tolerance = 1e-14;
    let report = run::<3>(&patch, &Silent).unwrap().report;
    let errors = report.errors.unwrap();
    assert!(errors.l2_cloud.unwrap() < 1e-10, "{errors:?}");
    assert!(errors.h1_cloud.unwrap() < 1e-10, "{errors:?}");

    let study = convergence::<3>(&lame, Some(&[2000, 4000]), None, &Silent).unwrap();
    let l2: Vec<f64> = study
        .runs
        .iter()
        .map(|r| r.errors.unwrap().l2_cloud.unwrap())
        .collect();
    let rate = study.rates.l2_cloud.unwrap();
    eprintln!("Lamé sphere: {l2:?}, rate {rate}");
    assert!(l2[1] < 0.03 && rate >= 0.8, "{l2:?}, rate {rate}");
}
