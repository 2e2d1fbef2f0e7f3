//! Linear elasticity on the library pipeline (thesis §4.1.3, Nitsche form 4.8–4.9): the patch
//! test, rigid-body motions, symmetry of the assembled matrix, convergence on a manufactured
//! vector solution, and the set-up errors that name their key.

use meshless::pde::elasticity::{self, ElasticityProblem};
use meshless::pde::setup::{
    BallSetup, ConcentrationSetup, DomainSetup, ElasticitySetup, FormulationName, MeshBuilder,
    MeshSetup, PoissonSetup,
};
use meshless::pde::{
    run, AffineDisplacement, Constraint, Discretisation, GalerkinFlux, Material, PdeError, Plane,
    ProblemSetup, Setup, Solution,
};
use meshless::progress::Silent;
use meshless::study::convergence;
use meshless::Point;
use nalgebra::SMatrix;

const CUBE: [f64; 6] = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0];

/// A 2-D set-up of `problem` on `n` Halton nodes, two cells per node.
fn square(problem: ElasticitySetup, n: usize) -> Setup {
    let mut setup = Setup::new(MeshSetup::cells_per_node(2.0), problem);
    setup.cloud.n = Some(n);
    setup
}

/// A 3-D set-up of `problem` on `n` Halton nodes, one hexahedron per node, direct solver.
fn cube(problem: ElasticitySetup, n: usize) -> Setup {
    let mut setup = Setup::new(MeshSetup::cells_per_node(1.0), problem);
    setup.domain = DomainSetup::new_box(CUBE.to_vec());
    setup.cloud.n = Some(n);
    setup.solver.kind = Some(meshless::solve::SolverKind::Direct);
    setup
}

/// The largest `|σ_i − σ|` over the nodes, relative to `|σ|` (or absolute for `σ = 0`).
fn stress_defect<const D: usize>(solution: &Solution<D>, expected: &SMatrix<f64, D, D>) -> f64 {
    let stress = solution.stress.as_ref().expect("an elasticity run has stress");
    let scale = expected.norm().max(1.0);
    stress
        .stress
        .iter()
        .map(|s| (s - expected).norm() / scale)
        .fold(0.0, f64::max)
}

/// The patch test: an affine displacement (constant stress, tractions `σ n` on the Neumann
/// part) is reproduced to round-off by EFG Gauss-MLS (exactly consistent, eq. 4.20) in 2-D
/// (plane stress and plane strain) and 3-D, with both Nitsche fluxes.
#[test]
fn an_affine_displacement_is_reproduced_in_two_and_three_dimensions() {
    let exact = ["0.1 + 0.3*x - 0.2*y", "-0.2 + 0.5*x + 0.4*y"];
    for (plane, flux) in [
        (Plane::Stress, GalerkinFlux::OwnerCell),
        (Plane::Strain, GalerkinFlux::NodalReconstruction),
    ] {
        let mut problem = ElasticitySetup::exact(200.0, 0.3, &exact).with_neumann("y >= 0.5");
        problem.plane = Some(plane);
        let mut setup = square(problem, 300);
        setup.discretisation.flux = flux;
        let solution = run::<2>(&setup, &Silent).unwrap();
        let errors = solution.report.errors.unwrap();
        assert!(
            errors.l2_cloud.unwrap() < 1e-10
                && errors.h1_cloud.unwrap() < 1e-10
                && errors.l2_mesh.unwrap() < 1e-10,
            "{plane:?}, {flux:?}: {errors:?}"
        );
        let material = Material::new(200.0, 0.3, 2, plane).unwrap();
        let gradient = SMatrix::<f64, 2, 2>::new(0.3, 0.5, -0.2, 0.4);
        assert!(stress_defect(&solution, &material.stress(&gradient)) < 1e-9);
    }

    let exact = [
        "0.3*x - 0.2*y + 0.1*z",
        "0.5*x + 0.4*y - 0.3*z",
        "1 - 0.1*x + 0.2*z",
    ];
    let problem = ElasticitySetup::exact(1.0, 0.25, &exact).with_neumann("z >= 0.5");
    let solution = run::<3>(&cube(problem, 300), &Silent).unwrap();
    let errors = solution.report.errors.unwrap();
    assert!(
        errors.l2_cloud.unwrap() < 1e-10 && errors.h1_cloud.unwrap() < 1e-10,
        "{errors:?}"
    );
    assert_eq!(solution.values.len(), 3 * solution.report.n_nodes);
}

/// An infinitesimal rigid-body motion `u = b + W x` (`W` skew) has zero strain: the computed
/// stress vanishes to round-off, with traction-free data on the Neumann part.
#[test]
fn a_rigid_body_motion_gives_zero_stress() {
    let problem =
        ElasticitySetup::exact(1.0, 0.3, &["0.5 - 0.2*y", "-1 + 0.2*x"]).with_neumann("x >= 0.5");
    let solution = run::<2>(&square(problem, 300), &Silent).unwrap();
    assert!(solution.report.errors.unwrap().l2_cloud.unwrap() < 1e-10);
    assert!(stress_defect(&solution, &SMatrix::zeros()) < 1e-10);
    let stress = solution.stress.unwrap();
    assert!(stress.von_mises.iter().all(|&s| s < 1e-10));

    let problem = ElasticitySetup::exact(
        1.0,
        0.3,
        &["0.1 + 0.2*y - 0.1*z", "-0.2*x + 0.3*z", "0.1*x - 0.3*y"],
    )
    .with_neumann("y >= 0.5");
    let solution = run::<3>(&cube(problem, 300), &Silent).unwrap();
    assert!(stress_defect(&solution, &SMatrix::zeros()) < 1e-10);
}

/// The nodal Nitsche form with the classical SFEM operators (Def. 4.1) is compatible too and
/// passes the same patch test; one-point FMLS (4.21) satisfies the mixed Stokes condition only
/// asymptotically, so it reproduces the affine field only to quadrature accuracy.
#[test]
fn the_patch_test_with_the_other_formulations() {
    let exact = ["0.3*x - 0.2*y", "1 + 0.5*x + 0.4*y"];
    let problem = ElasticitySetup::exact(1.0, 0.3, &exact).with_neumann("y >= 0.5");
    let mut setup = square(problem, 300);
    setup.discretisation.formulation = FormulationName::NodalSfem;
    let errors = run::<2>(&setup, &Silent).unwrap().report.errors.unwrap();
    assert!(
        errors.l2_cloud.unwrap() < 1e-10 && errors.h1_cloud.unwrap() < 1e-10,
        "{errors:?}"
    );
    setup.discretisation.formulation = FormulationName::EfgFmls;
    let errors = run::<2>(&setup, &Silent).unwrap().report.errors.unwrap();
    // As for Poisson (tests/suite/poisson.rs): 2 % here, 10 % for the scalar patch test on the same
    // cloud and mesh; it falls with the cell size (Fig. 4.5).
    assert!(
        errors.l2_cloud.unwrap() > 1e-8 && errors.l2_cloud.unwrap() < 0.1,
        "FMLS: a quadrature error, not round-off: {errors:?}"
    );
}

/// The assembled matrix is symmetric (symmetric Nitsche, eqs. 4.8–4.9) for every formulation,
/// flux and with stabilisation, to `1e-12` relative to its largest entry.
#[test]
fn the_assembled_matrix_is_symmetric() {
    let mut setup = square(
        ElasticitySetup::exact(3.0, 0.2, &["x*y", "sin(x)"]).with_neumann("x >= 0.5"),
        300,
    );
    setup.discretisation.stabilisation = 5.0;
    // Built for a one-point form, the sampling also has what Gauss MLS and the nodal form use.
    setup.discretisation.formulation = FormulationName::EfgFmls;
    let disc = Discretisation::<2>::build(&setup, &Silent).unwrap();
    let exact = AffineDisplacement::<2> {
        matrix: SMatrix::<f64, 2, 2>::new(0.1, 0.2, 0.3, 0.4),
        offset: Point::<2>::new(1.0, 2.0),
    };
    let material = Material::new(3.0, 0.2, 2, Plane::Strain).unwrap();
    let problem = ElasticityProblem::manufactured(&exact, material, |x| x[0] >= 0.5);
    for formulation in [
        FormulationName::EfgGauss,
        FormulationName::EfgFmls,
        FormulationName::NodalSfem,
    ] {
        for flux in [GalerkinFlux::OwnerCell, GalerkinFlux::NodalReconstruction] {
            setup.discretisation.formulation = formulation;
            setup.discretisation.flux = flux;
            let system = elasticity::assemble(
                &disc.sampling,
                &disc.points,
                disc.h,
                &problem,
                &setup.discretisation.nitsche(),
            )
            .unwrap();
            assert_eq!(system.matrix.n_rows(), 2 * disc.points.len());
            assert_eq!(system.rhs.len(), 2 * disc.points.len());
            assert!(
                system.matrix.is_symmetric(1e-12),
                "{formulation:?}, {flux:?}"
            );
        }
    }
}

/// Convergence on a smooth manufactured displacement in 2-D, plane stress, tractions on the top
/// half: the EFG Gauss-MLS Nitsche rates of the Poisson test (Fig. 4.5) carry over to the
/// vector problem. Measured 2.03 (L²) and 1.37 (H¹) over 500–4000 nodes
/// (`examples/elasticity-square.toml`); here over three small clouds.
#[test]
fn a_manufactured_displacement_converges_in_two_dimensions() {
    let problem = ElasticitySetup::exact(
        1.0,
        0.3,
        &["sin(PI*x) * cos(PI*y)", "x*y + sin(2*PI*x) * sin(PI*y)"],
    )
    .with_neumann("y >= 0.5");
    let mut setup = Setup::new(MeshSetup::cells_per_node(2.5), problem);
    setup.smoothing.factor = Some(4.0);
    setup.discretisation.stabilisation = 10.0;
    let report = convergence::<2>(&setup, Some(&[300, 700, 1500]), None, &Silent).unwrap();
    let (l2, h1) = (
        report.rates.l2_cloud.unwrap(),
        report.rates.h1_cloud.unwrap(),
    );
    assert!(l2 >= 1.7, "L² rate {l2}");
    assert!(h1 >= 0.9, "H¹ rate {h1}");
    let finest = report.runs.last().unwrap().errors.unwrap();
    assert!(finest.l2_cloud.unwrap() < 5e-3, "{finest:?}");
}

fn key_of(setup: &Setup) -> String {
    match setup.validate() {
        Err(PdeError::InvalidSetup { key, .. }) | Err(PdeError::Expression { key, .. }) => key,
        other => panic!("expected an invalid set-up, got {other:?}"),
    }
}

/// Bad material values, arrays of the wrong length, a 2-D law in 3-D, unparsable or missing
/// data: each an error naming its key.
#[test]
fn bad_elasticity_setups_name_their_key() {
    let good = || ElasticitySetup::exact(1.0, 0.3, &["x", "y"]);
    let with = |change: fn(&mut ElasticitySetup)| {
        let mut problem = good();
        change(&mut problem);
        square(problem, 100)
    };
    square(good(), 100).validate().unwrap();
    assert_eq!(key_of(&with(|p| p.poisson = 0.5)), "problem.poisson");
    assert_eq!(key_of(&with(|p| p.poisson = -1.0)), "problem.poisson");
    assert_eq!(key_of(&with(|p| p.young = 0.0)), "problem.young");
    assert_eq!(key_of(&with(|p| p.young = -2.0)), "problem.young");
    assert_eq!(
        key_of(&with(|p| p.exact = Some(vec!["x".into(); 3]))),
        "problem.exact"
    );
    assert_eq!(
        key_of(&with(|p| p.exact = Some(vec!["x".into(), "sin(".into()]))),
        "problem.exact"
    );
    assert_eq!(
        key_of(&with(|p| p.body_force = Some(vec!["1".into()]))),
        "problem.body_force"
    );
    assert_eq!(
        key_of(&with(
            |p| p.neumann_data = Some(vec!["nx".into(), "ny".into()])
        )),
        "problem.neumann_data"
    );
    assert_eq!(
        key_of(&with(|p| {
            p.exact = None;
            p.dirichlet_data = Some(vec!["0".into(), "0".into()]);
        })),
        "problem.body_force"
    );
    let mut solid = cube(ElasticitySetup::exact(1.0, 0.3, &["x", "y", "z"]), 100);
    solid.validate().unwrap();
    if let ProblemSetup::Elasticity(p) = &mut solid.problem {
        p.plane = Some(Plane::Strain);
    }
    assert_eq!(key_of(&solid), "problem.plane");
}

/// The stress concentration of a Nitsche run (`[problem.stress_concentration]`, read off the
/// nodal displacements `u_h(x_i)`): under an affine displacement both estimators — the largest
/// nodal principal stress where `at` holds, and the cubic fit at `point` — give the exact
/// constant `σ₁ / σ_nominal`, in 2-D and 3-D, for EFG and the nodal SFEM form.
#[test]
fn the_nitsche_stress_concentration_is_exact_under_an_affine_displacement() {
    let estimators = |point: Vec<f64>| {
        [
            ConcentrationSetup {
                at: Some("x >= 0.25".into()),
                point: None,
                radius: None,
                order: None,
                nominal: 0.5,
            },
            ConcentrationSetup {
                at: None,
                point: Some(point),
                radius: None,
                order: None,
                nominal: 0.5,
            },
        ]
    };
    let exact = ["0.1 + 0.3*x - 0.2*y", "-0.2 + 0.5*x + 0.4*y"];
    let material = Material::new(1.0, 0.3, 2, Plane::Stress).unwrap();
    let gradient = SMatrix::<f64, 2, 2>::new(0.3, 0.5, -0.2, 0.4);
    let sigma_1 = elasticity::principal_stresses(&material.stress(&gradient))[0];
    for formulation in [FormulationName::EfgGauss, FormulationName::NodalSfem] {
        for concentration in estimators(vec![0.5, 0.5]) {
            let mut problem = ElasticitySetup::exact(1.0, 0.3, &exact).with_neumann("y >= 0.5");
            problem.stress_concentration = Some(Box::new(concentration.clone()));
            let mut setup = square(problem, 400);
            setup.discretisation.formulation = formulation;
            let report = run::<2>(&setup, &Silent).unwrap().report;
            let k = report.mechanics.unwrap().stress_concentration.unwrap();
            let defect = (k - sigma_1 / 0.5).abs() / (sigma_1 / 0.5);
            eprintln!("{formulation:?}, {concentration:?}: {k} ({defect:.1e})");
            assert!(defect < 1e-9, "{formulation:?}, {concentration:?}: {k}");
        }
    }
    let exact = [
        "0.3*x - 0.2*y + 0.1*z",
        "0.5*x + 0.4*y - 0.3*z",
        "1 - 0.1*x + 0.2*z",
    ];
    let material = Material::new(1.0, 0.25, 3, Plane::Stress).unwrap();
    let gradient = SMatrix::<f64, 3, 3>::new(0.3, 0.5, -0.1, -0.2, 0.4, 0.0, 0.1, -0.3, 0.2);
    let sigma_1 = elasticity::principal_stresses(&material.stress(&gradient))[0];
    for concentration in estimators(vec![0.5, 0.5, 0.5]) {
        let mut problem = ElasticitySetup::exact(1.0, 0.25, &exact);
        problem.stress_concentration = Some(Box::new(concentration.clone()));
        let report = run::<3>(&cube(problem, 400), &Silent).unwrap().report;
        let k = report.mechanics.unwrap().stress_concentration.unwrap();
        assert!(
            (k - sigma_1 / 0.5).abs() < 1e-9 * (sigma_1 / 0.5),
            "3-D, {concentration:?}: {k} against {}",
            sigma_1 / 0.5
        );
    }
}

/// The quarter plate `[0,1]² ∖ B(0, 0.2)` as a polygon, the hole in `chords` chords.
fn polygonal_quarter_plate(chords: usize) -> DomainSetup {
    let mut outer = vec![[0.2, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    outer.extend((0..chords).map(|k| {
        let t = std::f64::consts::FRAC_PI_2 * (1.0 - k as f64 / chords as f64);
        [0.2 * t.cos(), 0.2 * t.sin()]
    }));
    DomainSetup {
        polygon: Some(outer),
        ..DomainSetup::default()
    }
}

/// The mesh formulations on a polygon with a hole (`[mesh] builder = "delaunay"`: the
/// constrained Delaunay triangulation keeps every edge, so the mesh covers the polygon):
/// EFG Gauss-MLS and the nodal SFEM form pass the patch test on the quarter plate with a
/// polygonal hole, symmetry planes on `x = 0`, `y = 0` and tractions `σ n` elsewhere, the
/// hole included; the domains no builder covers are refused naming `domain`.
#[test]
fn the_mesh_formulations_pass_the_patch_test_on_a_polygon_with_a_hole() {
    let exact = ["0.1 + 0.3*x - 0.2*y", "-0.2 + 0.5*x + 0.4*y"];
    let mut problem = ElasticitySetup::exact(1.0, 0.3, &exact).with_neumann("x * y > 1e-9");
    problem.constrain = Some(Constraint::Normal);
    let mut setup = square(problem, 600);
    setup.domain = polygonal_quarter_plate(12);
    setup.mesh.as_mut().unwrap().builder = MeshBuilder::Delaunay;
    for formulation in [FormulationName::EfgGauss, FormulationName::NodalSfem] {
        setup.discretisation.formulation = formulation;
        let errors = run::<2>(&setup, &Silent).unwrap().report.errors.unwrap();
        eprintln!("{formulation:?}: {errors:?}");
        assert!(
            errors.l2_cloud.unwrap() < 1e-10 && errors.h1_cloud.unwrap() < 1e-10,
            "{formulation:?}: {errors:?}"
        );
    }

    let refused = |edit: &dyn Fn(&mut Setup)| {
        let mut bad = setup.clone();
        edit(&mut bad);
        key_of(&bad)
    };
    let structured = |s: &mut Setup| s.mesh.as_mut().unwrap().builder = MeshBuilder::Structured;
    assert_eq!(refused(&structured), "domain");
    let file = |s: &mut Setup| s.mesh.as_mut().unwrap().file = Some("plate.msh".into());
    assert_eq!(refused(&file), "domain");
    let ball_holes = |s: &mut Setup| {
        s.domain = DomainSetup::new_box(vec![0.0, 0.0, 1.0, 1.0]);
        s.domain.ball_holes = vec![BallSetup {
            center: vec![0.5, 0.5],
            radius: 0.2,
        }];
    };
    assert_eq!(refused(&ball_holes), "domain");
}

/// Traction on the whole boundary leaves the rigid-body motions free: refused, not solved.
#[test]
fn a_pure_traction_problem_is_refused() {
    let problem = ElasticitySetup::exact(1.0, 0.3, &["x", "y"]).with_neumann("x > -1");
    let err = run::<2>(&square(problem, 200), &Silent).unwrap_err();
    assert!(matches!(err, PdeError::PureTraction { .. }), "{err}");
}

/// The `[problem]` table picks its schema by `kind` (Poisson when absent), refuses the keys of
/// the other kind, and round-trips.
#[test]
fn the_problem_kind_selects_the_schema() {
    let parse = |problem: &str| {
        serde_json::from_str::<Setup>(&format!(
            r#"{{"mesh": {{"cells_per_node": 2.0}}, "problem": {problem}}}"#
        ))
    };
    let elastic = parse(
        r#"{"kind": "elasticity", "young": 2, "poisson": 0.25, "plane": "strain",
            "exact": ["x", "0"], "neumann": "y >= 0.5"}"#,
    )
    .unwrap();
    let ProblemSetup::Elasticity(e) = &elastic.problem else {
        panic!("{elastic:?}")
    };
    assert_eq!((e.young, e.plane), (2.0, Some(Plane::Strain)));
    let back: Setup = serde_json::from_str(&serde_json::to_string(&elastic).unwrap()).unwrap();
    assert_eq!(back, elastic);
    let poisson = parse(r#"{"exact": "x*y"}"#).unwrap();
    assert_eq!(poisson.problem, PoissonSetup::exact("x*y").into());
    let wrong_key =
        parse(r#"{"kind": "elasticity", "young": 1, "poisson": 0.3, "diffusivity": 1}"#)
            .unwrap_err()
            .to_string();
    assert!(wrong_key.contains("diffusivity"), "{wrong_key}");
    let wrong_kind = parse(r#"{"kind": "plasticity"}"#).unwrap_err().to_string();
    assert!(wrong_kind.contains("plasticity"), "{wrong_kind}");
    assert!(parse(r#"{"young": 1, "poisson": 0.3}"#).is_err());
}

/// The rigid-body modes handed to AMG have zero strain under the nodal gradient (so they span
/// the kernel of the bulk stiffness), and AMG with them solves a 3-D case to the same errors
/// as the direct solver.
#[test]
fn amg_solves_elasticity_with_the_rigid_body_modes() {
    let exact = ["sin(PI*x) * z", "x * y", "0.1 * sin(PI*z)"];
    let mut setup = cube(
        ElasticitySetup::exact(1.0, 0.25, &exact).with_neumann("z >= 0.5"),
        400,
    );
    setup.discretisation.stabilisation = 10.0;
    let direct = run::<3>(&setup, &Silent).unwrap();
    setup.solver.kind = Some(meshless::solve::SolverKind::Amg);
    let amg = run::<3>(&setup, &Silent).unwrap();
    assert_eq!(amg.report.solver.kind, "amg");
    let (d, a) = (
        direct.report.errors.unwrap().l2_cloud.unwrap(),
        amg.report.errors.unwrap().l2_cloud.unwrap(),
    );
    assert!((d - a).abs() < 1e-6 * d, "direct {d}, amg {a}");

    let disc = Discretisation::<3>::build(&setup, &Silent).unwrap();
    let zero = AffineDisplacement::<3> {
        matrix: SMatrix::zeros(),
        offset: Point::<3>::zeros(),
    };
    let material = Material::new(1.0, 0.25, 3, Plane::Stress).unwrap();
    let problem = ElasticityProblem::manufactured(&zero, material, |x| x[2] >= 0.5);
    let system = elasticity::assemble(
        &disc.sampling,
        &disc.points,
        disc.h,
        &problem,
        &setup.discretisation.nitsche(),
    )
    .unwrap();
    let modes = elasticity::rigid_body_modes(&disc.points);
    assert_eq!(modes.len(), 6);
    for mode in &modes {
        let stress = elasticity::StressFields::at_nodes(&material, &system, mode);
        let largest = stress.stress.iter().map(|s| s.norm()).fold(0.0, f64::max);
        assert!(largest < 1e-10, "{largest}");
    }
}

/// The plane-stress uniaxial tension `u = (x, −ν y)` (`σ = e_x ⊗ e_x`, `Y = 1`) of the unit
/// square with symmetry planes on `x = 0` and `y = 0` (`constrain = "normal"`: `u·n = 0`, zero
/// tangential traction), the traction given as data: `e_x` on `x = 1`, zero elsewhere.
fn symmetry_planes(formulation: FormulationName) -> Setup {
    let mut problem =
        ElasticitySetup::exact(1.0, 0.3, &["x", "-0.3*y"]).with_neumann("x * y > 0.000000001");
    problem.body_force = Some(vec!["0".into(), "0".into()]);
    problem.dirichlet_data = Some(vec!["0".into(), "0".into()]);
    problem.neumann_data = Some(vec!["nx * ((signum(x - 0.5)) max 0)".into(), "0".into()]);
    problem.constrain = Some(Constraint::Normal);
    let mut setup = square(problem, 300);
    setup.discretisation.formulation = formulation;
    setup
}

/// The patch test with a normal-only (and a tangential-only) Dirichlet part: the Nitsche terms
/// projected by `P⊥ = n⊗n` (`P∥ = I − n⊗n`), the other part of the traction as data. With
/// EFG Gauss-MLS and the nodal SFEM form, the uniaxial tension on the quarter square with two
/// symmetry planes is reproduced to 1e-10 relative (displacement, gradient, nodal stress); so
/// is a general affine field with manufactured data, `normal` on `x = 0` and `y = 0` in 2-D,
/// `tangential` on all but `y = 1` in 2-D and `normal` on `x = 0`, `y = 0`, `z = 0` in 3-D.
#[test]
fn a_partial_dirichlet_part_passes_the_patch_test() {
    for formulation in [FormulationName::EfgGauss, FormulationName::NodalSfem] {
        let solution = run::<2>(&symmetry_planes(formulation), &Silent).unwrap();
        let errors = solution.report.errors.unwrap();
        assert!(
            errors.l2_cloud.unwrap() < 1e-10 && errors.h1_cloud.unwrap() < 1e-10,
            "{formulation:?}: {errors:?}"
        );
        let tension = SMatrix::<f64, 2, 2>::new(1.0, 0.0, 0.0, 0.0);
        assert!(stress_defect(&solution, &tension) < 1e-9);
    }

    let exact = ["0.1 + 0.3*x - 0.2*y", "-0.2 + 0.5*x + 0.4*y"];
    for (constraint, neumann) in [
        (Constraint::Normal, "x * y > 0.000000001"),
        (Constraint::Tangential, "y > 0.999999"),
    ] {
        let mut problem = ElasticitySetup::exact(1.0, 0.3, &exact).with_neumann(neumann);
        problem.constrain = Some(constraint);
        let errors = run::<2>(&square(problem, 300), &Silent)
            .unwrap()
            .report
            .errors
            .unwrap();
        assert!(
            errors.l2_cloud.unwrap() < 1e-10 && errors.h1_cloud.unwrap() < 1e-10,
            "{constraint:?}: {errors:?}"
        );
    }

    let exact = [
        "0.3*x - 0.2*y + 0.1*z",
        "0.5*x + 0.4*y - 0.3*z",
        "1 - 0.1*x + 0.2*z",
    ];
    let mut problem =
        ElasticitySetup::exact(1.0, 0.25, &exact).with_neumann("x * y * z > 0.000000001");
    problem.constrain = Some(Constraint::Normal);
    let errors = run::<3>(&cube(problem, 300), &Silent).unwrap().report.errors.unwrap();
    assert!(
        errors.l2_cloud.unwrap() < 1e-10 && errors.h1_cloud.unwrap() < 1e-10,
        "{errors:?}"
    );
}

/// A traction given as data on a Dirichlet part must vanish in the directions it prescribes
/// (there the traction is a reaction): `σ n` on every face with symmetry planes, and a
/// non-zero traction on a fully prescribed part, are refused naming `problem.neumann_data`.
#[test]
fn a_traction_on_a_prescribed_direction_is_refused() {
    let key = |setup: &Setup| match run::<2>(setup, &Silent) {
        Err(PdeError::InvalidSetup { key, .. }) => key,
        other => panic!(
            "expected a refused traction, got {:?}",
            other.map(|s| s.report)
        ),
    };
    let mut setup = symmetry_planes(FormulationName::EfgGauss);
    let ProblemSetup::Elasticity(e) = &mut setup.problem else {
        unreachable!()
    };
    e.neumann_data = Some(vec!["nx".into(), "0".into()]);
    assert_eq!(key(&setup), "problem.neumann_data");
    let ProblemSetup::Elasticity(e) = &mut setup.problem else {
        unreachable!()
    };
    e.constrain = None;
    e.neumann_data = Some(vec!["1".into(), "0".into()]);
    assert_eq!(key(&setup), "problem.neumann_data");
}

/// The Nitsche reactions `R_F = Π_F(σ_h Γ(F) − γ|Γ_F|(u_h − u_D))` of the Dirichlet faces
/// ([`elasticity::face_reactions`]): on the patch test with symmetry planes they are the exact
/// `∫ Π σ n` of each plane (`(−1, 0)` on `x = 0`, `0` on `y = 0`) to 1e-8; on a manufactured
/// displacement with a body force and tractions they balance the discrete loads, force and
/// moment about the origin, to 1e-8 of the loads (the rigid-body motions are in the discrete
/// space, thesis eq. 4.8 tested with them).
#[test]
fn the_reactions_balance_the_loads() {
    let reactions = |setup: &Setup| {
        let disc = Discretisation::<2>::build(setup, &Silent).unwrap();
        let ProblemSetup::Elasticity(e) = &setup.problem else {
            unreachable!()
        };
        let (_, problem) = e.parse::<2>().unwrap();
        let params = setup.discretisation.nitsche();
        let solver = setup.solver.params(2);
        let solved = meshless::pde::solve_sampled(
            &problem,
            &disc.sampling,
            &disc.points,
            disc.h,
            &params,
            &solver,
            &Silent,
        )
        .unwrap();
        let faces = elasticity::face_reactions(
            &disc.sampling,
            &disc.points,
            disc.h,
            &problem,
            &params,
            &solved.values,
        )
        .unwrap();
        (disc, problem, faces)
    };
    let sum = |faces: &[(Point<2>, Point<2>)], part: &dyn Fn(&Point<2>) -> bool| -> Point<2> {
        faces.iter().filter(|(x, _)| part(x)).map(|(_, r)| r).sum()
    };

    let (_, _, faces) = reactions(&symmetry_planes(FormulationName::EfgGauss));
    let plane_x = sum(&faces, &|x| x[0] < 1e-9);
    let plane_y = sum(&faces, &|x| x[1] < 1e-9);
    assert!(
        (plane_x - Point::<2>::new(-1.0, 0.0)).norm() < 1e-8,
        "{plane_x:?}"
    );
    assert!(plane_y.norm() < 1e-8, "{plane_y:?}");

    let problem =
        ElasticitySetup::exact(1.0, 0.3, &["sin(x) * y", "x^2 - cos(y)"]).with_neumann("x >= 0.5");
    let (disc, problem, faces) = reactions(&square(problem, 300));
    let cross = |x: &Point<2>, f: &Point<2>| x[0] * f[1] - x[1] * f[0];
    let (mut force, mut moment, mut scale) = (Point::<2>::zeros(), 0.0, 0.0);
    for (x, r) in &faces {
        force += r;
        moment += cross(x, r);
    }
    let sampling = &disc.sampling;
    for (x, v) in sampling.cell_centroids.iter().zip(&sampling.cell_volumes) {
        let f = (problem.body_force)(x) * *v;
        (force, moment, scale) = (force + f, moment + cross(x, &f), scale + f.norm());
    }
    for f in &sampling.boundary_faces {
        if (problem.is_neumann)(&f.centroid) {
            let area = f.vector_area.norm();
            let t = (problem.traction)(&f.centroid, &(f.vector_area / area)) * area;
            (force, moment, scale) = (force + t, moment + cross(&f.centroid, &t), scale + t.norm());
        }
    }
    assert!(scale > 0.1, "{scale}");
    assert!(
        force.norm() < 1e-8 * scale && moment.abs() < 1e-8 * scale,
        "{force:?} {moment}"
    );
}

/// `reaction_parts` splits the report's reaction by predicate: on the uniaxial patch test with
/// two symmetry planes the plane `x = 0` carries `∫ σ n = (−1, 0)` and `y = 0` nothing, as
/// the face sums of [`elasticity::face_reactions`] do. An empty list, a predicate that does not
/// parse and a part without a Dirichlet face are refused, naming the key.
#[test]
fn the_reactions_of_named_parts_are_reported() {
    let with_parts = |parts: &[&str]| {
        let mut setup = symmetry_planes(FormulationName::EfgGauss);
        let ProblemSetup::Elasticity(e) = &mut setup.problem else {
            unreachable!()
        };
        e.reaction_parts = Some(parts.iter().map(|p| p.to_string()).collect());
        setup
    };
    let solution = run::<2>(
        &with_parts(&["x <= 0.000000001", "y <= 0.000000001"]),
        &Silent,
    )
    .unwrap();
    let mechanics = solution.report.mechanics.unwrap();
    assert_eq!(
        mechanics.reaction_parts.as_deref(),
        Some(
            &[
                "x <= 0.000000001".to_string(),
                "y <= 0.000000001".to_string()
            ][..]
        )
    );
    let [x_plane, y_plane] = &mechanics.reactions[..] else {
        panic!("{:?}", mechanics.reactions)
    };
    assert!(
        (x_plane[0] + 1.0).abs() < 1e-8 && x_plane[1].abs() < 1e-8,
        "{x_plane:?}"
    );
    assert!(
        y_plane[0].abs() < 1e-8 && y_plane[1].abs() < 1e-8,
        "{y_plane:?}"
    );

    for parts in [&[][..], &["x <="][..], &["x >= 2"][..]] {
        match run::<2>(&with_parts(parts), &Silent) {
            Err(PdeError::InvalidSetup { key, .. }) | Err(PdeError::Expression { key, .. }) => {
                assert_eq!(key, "problem.reaction_parts", "{parts:?}")
            }
            Err(other) => panic!("{parts:?}: expected an invalid set-up, got {other}"),
            Ok(_) => panic!("{parts:?}: expected an invalid set-up, got a solution"),
        }
    }
}
