//! Stress intensity factors of the centre-cracked plate (thesis §4.4, Figs 4.27–4.29) through
//! the library pipeline: `examples/crack-centre.toml` at a reduced size, and the refused
//! `[problem.sif]` inputs, each naming its key.

use meshless::fracture::FractureError;
use meshless::pde::sif::SifSetup;
use meshless::pde::{run, PdeError, ProblemSetup, Setup, Solution};
use meshless::progress::Silent;

/// `K/(σ√(πa))` of the centre crack at `a/b = 0.2` (eq. 4.58, Rooke–Cartwright).
const ROOKE_CARTWRIGHT: f64 = 1.0208;
/// The same for this square plate, boundary-fitted (`bench/peers/crack_centre.py`: NGSolve,
/// hp-refined P5, the theta method; the closed forms are for a strip long in the load
/// direction, which the same script reproduces, 1.0245).
const SQUARE_REFERENCE: f64 = 1.0554;

/// `examples/crack-centre.toml` with `n` interior nodes.
fn crack_centre(n: usize) -> Setup {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/crack-centre.toml"
    );
    let mut setup: Setup = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    setup.cloud.n = Some(n);
    setup
}

fn sif_of(setup: &mut Setup) -> &mut SifSetup {
    let ProblemSetup::Elasticity(e) = &mut setup.problem else {
        unreachable!("an elasticity case")
    };
    e.sif.as_mut().unwrap()
}

/// The theta method on the centre crack at about 5 000 interior nodes, the thesis's size
/// (Fig. 4.28, 4 900; Fig. 4.29, left column): the mean over the 36 pairs `(r₁, r₂)` is
/// within 2 % of 1.0208 (measured 1.0295), its relative standard deviation over the pairs is
/// below those of the order-1 and order-2 displacement extrapolations (0.48 % against 2.5 % and
/// 11 %), and under refinement it settles at the square plate's value: 10 000 and 20 000 nodes
/// agree within 1 % (1.0570, 1.0503), and the latter is within 1 % of the boundary-fitted
/// 1.0554 (README, "Stress intensity factors").
#[test]
fn the_theta_method_estimates_the_centre_crack_sif() {
    let sif_at = |n| {
        let solution: Solution<2> = run(&crack_centre(n), &Silent).unwrap();
        solution.report.mechanics.unwrap().sif.unwrap()
    };
    let sif = sif_at(5000);
    eprintln!("{sif:#?}");
    assert_eq!(sif.theta.pairs, 36);
    let error = sif.theta.mean / ROOKE_CARTWRIGHT - 1.0;
    assert!(error.abs() < 0.02, "theta: {:?}", sif.theta);
    assert!(sif.theta.rel_std < sif.lls1.rel_std, "{sif:?}");
    assert!(sif.theta.rel_std < sif.lls2.rel_std, "{sif:?}");
    let (fine, finer) = (sif_at(10000).theta.mean, sif_at(20000).theta.mean);
    assert!((fine / finer - 1.0).abs() < 0.01, "{fine} {finer}");
    assert!((finer / SQUARE_REFERENCE - 1.0).abs() < 0.01, "{finer}");
}

/// The least-norm correction of the 2 000-node cloud: its Cholesky refinement stagnates at
/// 1.9e-6 relative (the correction system is ill-conditioned there), and conjugate gradients
/// preconditioned by the same factor finish the solve; the theta estimate is then within 3 %
/// of the square plate's 1.0554.
#[test]
fn the_ill_conditioned_correction_of_the_2000_node_crack_cloud_is_solved() {
    let solution: Solution<2> = run(&crack_centre(2000), &Silent).unwrap();
    let theta = solution.report.mechanics.unwrap().sif.unwrap().theta.mean;
    eprintln!("theta at 2000 nodes: {theta}");
    assert!((theta / SQUARE_REFERENCE - 1.0).abs() < 0.03, "{theta}");
}

fn key_of(setup: &Setup) -> String {
    match run::<2>(setup, &Silent) {
        Err(PdeError::InvalidSetup { key, .. }) => key,
        Err(other) => panic!("expected an invalid set-up, got {other}"),
        Ok(_) => panic!("expected an invalid set-up, got a solution"),
    }
}

/// Bad `[problem.sif]` input names its key: a tip outside the domain or inside it (not on a
/// symmetry plane), a zero or non-tangent advance, a crack face that leaves the boundary, a
/// non-positive half length, a zero nominal stress, non-positive or unordered radii, a theta
/// half-disk that leaves the domain (across `y = 0`), the key in 3-D; an extrapolation interval without enough crack-face nodes is a typed failure.
#[test]
fn bad_sif_input_names_its_key() {
    type Edit = fn(&mut SifSetup);
    let cases: [(&str, Edit); 13] = [
        ("problem.sif.tip", |s| s.tip = vec![-0.1, 0.2]),
        ("problem.sif.tip", |s| s.tip = vec![0.5, 0.5]),
        ("problem.sif.tip", |s| s.tip = vec![0.0]),
        ("problem.sif.direction", |s| s.direction = vec![0.0, 0.0]),
        ("problem.sif.direction", |s| s.direction = vec![1.0, 1.0]),
        ("problem.sif.direction", |s| s.half_length = 0.5),
        ("problem.sif.half_length", |s| s.half_length = 0.0),
        ("problem.sif.nominal", |s| s.nominal = 0.0),
        ("problem.sif.r1", |s| s.r1 = Some(vec![-0.05, 0.06])),
        ("problem.sif.r1", |s| s.r1 = Some(vec![0.05, 0.13])),
        ("problem.sif.r2", |s| s.r2 = Some(vec![0.12, 0.25])),
        ("problem.sif.epsilon1", |s| s.epsilon1 = Some(vec![])),
        ("problem.sif.epsilon1", |s| s.epsilon2 = Some(vec![1.5])),
    ];
    for (key, edit) in cases {
        let mut setup = crack_centre(600);
        edit(sif_of(&mut setup));
        assert_eq!(key_of(&setup), key, "{:?}", sif_of(&mut setup));
    }
    // A tip on x = 1 whose crack face lies on the boundary but whose theta half-disk
    // (r₂ = 0.17) crosses y = 1.
    let mut edge = crack_centre(600);
    let sif = sif_of(&mut edge);
    sif.tip = vec![1.0, 0.9];
    sif.direction = vec![0.0, 1.0];
    sif.half_length = 0.1;
    assert_eq!(key_of(&edge), "problem.sif.r2");

    let mut solid = crack_centre(600);
    solid.domain.corners = Some(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
    let ProblemSetup::Elasticity(e) = &mut solid.problem else {
        unreachable!()
    };
    e.plane = None;
    e.body_force = Some(vec!["0".into(); 3]);
    e.dirichlet_data = Some(vec!["0".into(); 3]);
    e.neumann_data = Some(vec!["0".into(); 3]);
    match solid.validate() {
        Err(PdeError::InvalidSetup { key, .. }) => assert_eq!(key, "problem.sif"),
        other => panic!("{other:?}"),
    }

    let mut narrow = crack_centre(600);
    let sif = sif_of(&mut narrow);
    sif.epsilon1 = Some(vec![0.01]);
    sif.epsilon2 = Some(vec![0.02]);
    match run::<2>(&narrow, &Silent) {
        Err(PdeError::Fracture(FractureError::TooFewSamples { order: 0, .. })) => {}
        other => panic!(
            "expected too few samples, got {:?}",
            other.map(|s| s.report)
        ),
    }
}

/// The centre crack with the Nitsche formulation (`examples/crack-centre-nitsche.toml`, EFG
/// Gauss-MLS, the symmetry planes by the projected Nitsche terms, issue 13 scope 4): at about
/// 5 000 nodes the theta method is within 2 % of 1.0208 (measured 1.0374, 1.7 % below the
/// square's 1.0554) and its spread over the 36 pairs is below LLS-1's and LLS-2's (0.04 %
/// against 1.1 % and 1.7 %); the reaction of the symmetry planes balances the unit load to
/// round-off.
#[test]
fn the_theta_method_estimates_the_centre_crack_sif_with_nitsche() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/crack-centre-nitsche.toml"
    );
    let setup: Setup = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let solution: Solution<2> = run(&setup, &Silent).unwrap();
    let mechanics = solution.report.mechanics.unwrap();
    let sif = mechanics.sif.unwrap();
    eprintln!("{sif:#?}");
    assert_eq!(sif.theta.pairs, 36);
    assert!(
        (sif.theta.mean / ROOKE_CARTWRIGHT - 1.0).abs() < 0.02,
        "{:?}",
        sif.theta
    );
    assert!(
        (sif.theta.mean / SQUARE_REFERENCE - 1.0).abs() < 0.03,
        "{:?}",
        sif.theta
    );
    assert!(sif.theta.rel_std < sif.lls1.rel_std, "{sif:?}");
    assert!(sif.theta.rel_std < sif.lls2.rel_std, "{sif:?}");
    let reaction = &mechanics.reactions[0];
    assert!(
        (reaction[0] + 1.0).abs() < 1e-8 && reaction[1].abs() < 1e-8,
        "{reaction:?}"
    );
}
