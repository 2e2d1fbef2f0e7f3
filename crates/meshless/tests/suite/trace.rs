//! The traversing-edge formulation with a discrete trace (thesis §4.3.4, eqs. 4.35–4.50)
//! through the library pipeline (`pde::run`, `study::convergence`): the patch test on the disk
//! for both boundary-condition sets, the Stokes error of Fig. 4.18, the convergence of
//! Fig. 4.20, the stabilisation of Fig. 4.21, and the refused inputs.

use meshless::pde::setup::{
    BallSetup, CorrectionName, CorrectionSetup, DomainSetup, FormulationName, MeshSetup,
    NodalGradientName, PoissonSetup, WeightName,
};
use meshless::pde::{run, PdeError, RunReport, Setup};
use meshless::progress::Silent;
use meshless::study::{convergence, log_log_slope, StudyReport};

/// The thesis's Poisson solution (4.10).
const SINE: &str = "sin(4*PI*x) * sin(8*PI*y)";
/// An affine solution for the patch test.
const AFFINE: &str = "1 + 2*x - 3*y";
const FULL: CorrectionSetup = CorrectionSetup::Named(CorrectionName::Full);
const NONE: CorrectionSetup = CorrectionSetup::Named(CorrectionName::None);
/// Fig. 4.17's right-hand set: Neumann everywhere except the 20° arc centred at angle 0,
/// `x − 0.5 ≥ 0.4 cos 10°` on the circle.
const ARC: &str = "x < 0.8939231012048832";

/// The trace formulation on the disk `B((.5, .5), .4)` of Figs. 4.17–4.24: Halton cover,
/// linear DMLS with the regular (kernel) weight, Dirichlet everywhere unless `neumann`. (The
/// singular weight `((1 − q)/q)²` gives a boundary node that falls next to its owner an
/// unbounded weight: uncorrected Stokes errors near 10⁴ instead of 20 at 644 nodes, and a
/// correction whose round-off floor leaves the patch test at 1e-10.)
fn trace(exact: &str, correction: CorrectionSetup, neumann: Option<&str>) -> Setup {
    let mut setup = Setup::new(MeshSetup::cells_per_node(1.0), PoissonSetup::exact(exact));
    setup.mesh = None;
    setup.domain = DomainSetup {
        ball: Some(BallSetup {
            center: vec![0.5, 0.5],
            radius: 0.4,
        }),
        ..DomainSetup::default()
    };
    let disc = &mut setup.discretisation;
    disc.formulation = FormulationName::Trace;
    disc.gradient = Some(NodalGradientName::Dmls);
    disc.weight = WeightName::Regular;
    disc.correction = Some(correction);
    *setup.problem.neumann_mut() = neumann.map(String::from);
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

/// The trace formulation on `cover` (a CSV file of covering nodes) with support `h`.
fn on_file(cover: &[[f64; 2]], h: f64, neumann: Option<&str>) -> Setup {
    let path = std::env::temp_dir().join(format!("trace-cover-{}.csv", std::process::id()));
    let mut text = String::from("x,y\n");
    for p in cover {
        text.push_str(&format!("{},{}\n", p[0], p[1]));
    }
    std::fs::write(&path, text).unwrap();
    // Uncorrected: the correction system of a cover with an isolated node is singular.
    let mut setup = trace(AFFINE, NONE, neumann);
    setup.cloud.file = Some(path);
    setup.smoothing.factor = None;
    setup.smoothing.h = Some(h);
    setup
}

/// The patch test: corrected for (4.47), the trace formulation reproduces an affine solution
/// on the disk to round-off with Dirichlet data everywhere and with Neumann data everywhere
/// except the 20° arc, with or without the Taylor term (which vanishes on affine fields);
/// uncorrected, it does not. The RSPH1 gradient passes too.
#[test]
fn the_corrected_trace_formulation_passes_the_patch_test_and_the_uncorrected_does_not() {
    for gradient in [NodalGradientName::Dmls, NodalGradientName::Rsph1] {
        for neumann in [None, Some(ARC)] {
            for delta in [0.0, 0.3] {
                let mut setup = trace(AFFINE, FULL, neumann);
                setup.discretisation.gradient = Some(gradient);
                setup.cloud.n = Some(644);
                setup.discretisation.taylor_delta = Some(delta);
                let report = solve(&setup);
                let errors = report.errors.unwrap();
                eprintln!(
                    "{gradient:?} {neumann:?} δ = {delta}: {errors:?} {:?}",
                    report.stokes_error
                );
                assert!(
                    errors.l2_cloud.unwrap() <= 1e-10 && errors.h1_cloud.unwrap() <= 1e-10,
                    "{gradient:?}, {neumann:?}, δ = {delta}: {errors:?}"
                );
                assert!(report.stokes_error.unwrap() < 1e-8, "{report:?}");
                assert!(report.n_boundary_nodes.unwrap() > 100, "{report:?}");
            }
            let mut uncorrected = trace(AFFINE, NONE, neumann);
            uncorrected.discretisation.gradient = Some(gradient);
            uncorrected.cloud.n = Some(644);
            let report = solve(&uncorrected);
            assert!(l2(&report) > 1e-3, "{gradient:?} uncorrected: {report:?}");
            assert!(report.stokes_error.unwrap() > 1.0, "{report:?}");
        }
    }
}

/// The identities of the construction, on the operators and the condensed system directly:
/// boundary nodes have empty gradient rows and lie on the circle; after correction the
/// column sums are (4.47), `0` at interior nodes and `Γ_b` at boundary nodes, to round-off;
/// the boundary weights satisfy Prop. 2.3; the condensed field `P u + q` satisfies the
/// discrete trace (4.42) at the Neumann nodes and the Dirichlet datum at the others, for any
/// interior values.
#[test]
fn the_trace_operators_satisfy_compatibility_and_the_trace_identity() {
    use meshless::cloud::{CloudKind, PointCloud};
    use meshless::geometry::Domain;
    use meshless::kernel::Kernel;
    use meshless::neighbors::NeighborSearch;
    use meshless::ops::construction::GradientKind;
    use meshless::ops::correction::CorrectionParams;
    use meshless::pde::trace::{assemble_trace, TraceCloud, TraceOperators};
    use meshless::pde::weak::TaylorParams;
    use meshless::pde::{Affine, ExactSolution, PoissonProblem};
    use meshless::Point;

    let centre = Point::<2>::new(0.5, 0.5);
    let disk = Domain::new_ball(centre, 0.4).unwrap();
    let square = Domain::new_box(Point::<2>::new(0.0, 0.0), Point::<2>::new(1.0, 1.0)).unwrap();
    let cover = PointCloud::generate(&square, CloudKind::Halton { skip: 0 }, 1277).unwrap();
    let h = 0.055;
    let cloud = TraceCloud::new(&cover.points, &disk, h, NeighborSearch::default()).unwrap();
    // Fig. 4.17: 644 interior and 411 boundary nodes from a 1277-node Halton cover.
    eprintln!(
        "interior {} boundary {}",
        cloud.n_interior,
        cloud.n_boundary()
    );
    assert!(
        (cloud.n_interior as f64 - 644.0).abs() < 20.0,
        "{}",
        cloud.n_interior
    );
    let n = cloud.n_interior;
    for (k, x) in cloud.points[n..].iter().enumerate() {
        assert!(
            ((x - centre).norm() - 0.4).abs() < 1e-12,
            "boundary node {k} off ∂Ω"
        );
        assert!(cloud.graph.row(n + k).is_empty());
        assert!(cloud.graph.row(cloud.owners[k]).contains(&((n + k) as u32)));
    }
    let kind = GradientKind::Dmls {
        order: 1,
        singular: true,
    };
    let params = CorrectionParams::default();
    let ops = TraceOperators::new(cloud, &disk, h, kind, Kernel::default(), Some(&params)).unwrap();
    let volume: f64 = ops.volumes.iter().sum();
    assert!((volume - disk.measure()).abs() < 1e-12 * volume);
    let flux: Point<2> = ops.boundary.iter().sum();
    assert!(flux.norm() < 1e-12, "Σ Γ_b = {flux}");
    let sums = ops.gradient.column_sums();
    let scale = volume.sqrt();
    for (j, s) in sums.iter().enumerate() {
        let target = if j < n {
            Point::zeros()
        } else {
            ops.boundary[j - n]
        };
        assert!(
            (s - target).norm() < 1e-9 * scale,
            "column {j}: {s} vs {target}"
        );
    }

    let exact = Affine {
        slope: Point::<2>::new(2.0, -3.0),
        offset: 1.0,
    };
    let problem =
        PoissonProblem::manufactured(&exact, 1.0, |x: &Point<2>| x[0] < 0.8939231012048832);
    let system = assemble_trace(&ops, h, &problem, &TaylorParams::new(0.0)).unwrap();
    let interior: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
    let full = system.full_field(&interior);
    let gradients = system.gradient_of(&interior, &ops.volumes[..n]);
    let points = &ops.cloud.points;
    for (k, &i) in ops.cloud.owners.iter().enumerate() {
        let b = n + k;
        let expected = if system.dirichlet[k] {
            exact.value(&points[b])
        } else {
            full[i] + (points[b] - points[i]).dot(&gradients[i])
        };
        assert!(
            (full[b] - expected).abs() < 1e-10,
            "boundary node {b}: {} vs {expected}",
            full[b]
        );
    }
    assert!(system.dirichlet.contains(&true) && system.dirichlet.contains(&false));
}

/// Fig. 4.18: the Stokes error (4.50) of uncorrected DMLS on Halton clouds grows like h^-1
/// (asserted: slope −1 ± 0.2).
#[test]
fn fig_4_18_the_uncorrected_stokes_error_grows_like_inverse_h() {
    let setup = trace(SINE, NONE, None);
    let report = study(&setup, &[600, 1200, 2400, 4800, 9600]);
    let h: Vec<f64> = report.runs.iter().map(|r| r.h).collect();
    let stokes: Vec<f64> = report.runs.iter().map(|r| r.stokes_error.unwrap()).collect();
    let slope = log_log_slope(&h, &stokes).unwrap();
    eprintln!("Fig. 4.18: Stokes errors {stokes:?}, slope {slope}");
    assert!((slope + 1.0).abs() <= 0.2, "slope {slope}: {stokes:?}");
}

/// Fig. 4.20: corrected DMLS on the disk converges at second order for both
/// boundary-condition sets (asserted: L² rate ≥ 1.8); Fig. 4.21: the Taylor stabilisation
/// δ = 0.3 lowers the error (asserted at every size; factors printed).
#[test]
fn fig_4_20_and_4_21_corrected_dmls_converges_at_second_order_and_delta_helps() {
    for neumann in [None, Some(ARC)] {
        let mut setup = trace(SINE, FULL, neumann);
        setup.study = None;
        let report = convergence::<2>(
            &setup,
            Some(&[1200, 2400, 4800, 9600]),
            Some(&[0.0, 0.3]),
            &Silent,
        )
        .unwrap();
        let plain: Vec<f64> = report.runs_of(0.0).map(l2).collect();
        let stabilised: Vec<f64> = report.runs_of(0.3).map(l2).collect();
        let rate = report.series[0].rates.l2_cloud.unwrap();
        let factors: Vec<f64> = plain.iter().zip(&stabilised).map(|(p, s)| p / s).collect();
        eprintln!(
            "{neumann:?}: δ = 0 {plain:?} rate {rate}; δ = 0.3 {stabilised:?} rate {:?}; factors {factors:?}",
            report.series[1].rates.l2_cloud
        );
        assert!(rate >= 1.8, "{neumann:?}: L² rate {rate}, {plain:?}");
        assert!(factors.iter().all(|&f| f > 1.0), "{neumann:?}: {factors:?}");
    }
}

/// Pure Neumann (every boundary node Neumann): the trace of a constant is that constant, so
/// `Pᵀ K P` has the constants as its null space; the solve fixes them by `Σ_i V_i u_i = 0`
/// and reports it, the errors compare with the exact solution shifted the same way. The patch
/// test holds to round-off (the corrected weights make the discrete data compatible:
/// `Σ_b Γ_b = Σ_ij A_ij = 0`), and a smooth solution is approximated as with a Dirichlet part.
#[test]
fn a_pure_neumann_trace_problem_is_solved_with_zero_mean() {
    let mut patch = trace(AFFINE, FULL, Some("x < 2"));
    patch.cloud.n = Some(600);
    let report = solve(&patch);
    let mean = report.mean_constraint.expect("pure Neumann reports its constraint");
    assert_eq!(mean.constraint, "zero-mean");
    assert!(mean.data_defect < 1e-10, "{mean:?}");
    assert!(l2(&report) <= 1e-10, "{report:?}");

    let smooth = "sin(3*x) * cos(2*y)";
    let mut neumann = trace(smooth, FULL, Some("x < 2"));
    neumann.cloud.n = Some(2400);
    let mut dirichlet = trace(smooth, FULL, None);
    dirichlet.cloud.n = Some(2400);
    let (free, held) = (l2(&solve(&neumann)), l2(&solve(&dirichlet)));
    eprintln!("pure Neumann {free:e}, Dirichlet {held:e}");
    assert!(free < 5.0 * held && free < 1e-2, "{free} against {held}");
}

/// Bad input: an owner whose condensation system is singular, named with its position;
/// a boundary row or a mesh given to the trace formulation; elasticity.
#[test]
fn bad_input_is_refused_with_what_and_where() {
    // A lattice cover of spacing 0.02 with the interior nodes within h of (0.5, 0.895) removed
    // but that one: its neighbours are all outside the disk, so its gradient rests on its own
    // (Neumann) boundary nodes only.
    let lonely = [0.5, 0.895];
    let h = 0.05;
    let mut cover = vec![lonely];
    for a in 0..50 {
        for b in 0..50 {
            let p = [0.01 + 0.02 * a as f64, 0.01 + 0.02 * b as f64];
            let inside = ((p[0] - 0.5f64).powi(2) + (p[1] - 0.5f64).powi(2)).sqrt() < 0.4;
            let near = ((p[0] - lonely[0]).powi(2) + (p[1] - lonely[1]).powi(2)).sqrt() < h;
            if !(inside && near) {
                cover.push(p);
            }
        }
    }
    match run::<2>(&on_file(&cover, h, Some("y > 0.6")), &Silent) {
        Err(e @ PdeError::SingularCondensation { .. }) => {
            let PdeError::SingularCondensation { position, .. } = &e else {
                unreachable!()
            };
            assert_eq!(position, &lonely.to_vec());
            assert!(e.to_string().contains("0.895"), "{e}");
        }
        other => panic!("expected SingularCondensation, got {other:?}"),
    }
    // The same cloud with that part of the boundary Dirichlet solves.
    let report = run::<2>(&on_file(&cover, h, Some("y < 0.6")), &Silent)
        .unwrap()
        .report;
    assert!(l2(&report) < 0.5, "{report:?}");

    let mut row = trace(AFFINE, FULL, None);
    row.cloud.boundary_nodes = Some(40);
    let mut meshed = trace(AFFINE, FULL, None);
    meshed.mesh = Some(MeshSetup::cells_per_node(1.0));
    for (setup, key) in [(row, "cloud.boundary_nodes"), (meshed, "mesh")] {
        match run::<2>(&setup, &Silent) {
            Err(PdeError::InvalidSetup { key: k, .. }) => assert_eq!(k, key),
            other => panic!("expected {key} refused, got {other:?}"),
        }
    }
}

/// The contract examples `examples/study-trace-disk.toml` and `study-trace-disk-arc.toml`
/// (Fig. 4.20, both boundary-condition sets) at reduced size: they read, validate and converge
/// through `study::convergence` (the `meshless study FILE --json` path), reporting the trace
/// counts and a compatible Stokes error per run.
#[test]
fn the_trace_examples_run_at_reduced_size() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    for name in ["study-trace-disk.toml", "study-trace-disk-arc.toml"] {
        let text = std::fs::read_to_string(examples.join(name)).unwrap();
        let setup: Setup = toml::from_str(&text).unwrap();
        let report =
            convergence::<2>(&setup, Some(&[1200, 2400, 4800]), Some(&[0.0]), &Silent).unwrap();
        let rate = report.rates.l2_cloud.unwrap();
        assert!(rate > 1.5, "{name}: rate {rate}");
        for run in &report.runs {
            assert_eq!(run.formulation, FormulationName::Trace);
            assert!(run.n_boundary_nodes.unwrap() > 0 && run.n_interior == Some(run.n_nodes));
            assert!(run.stokes_error.unwrap() < 1e-8, "{name}: {run:?}");
        }
    }
}

/// The construction is dimension-generic: on the ball `B((.5, .5, .5), .4)` the corrected
/// trace formulation passes the patch test (Dirichlet everywhere, and Neumann on `z > 0.5`)
/// and converges on a smooth solution (asserted: L² rate ≥ 1.6).
#[test]
fn the_trace_formulation_on_a_3d_ball_passes_the_patch_test_and_converges() {
    let ball = |exact: &str, neumann: Option<&str>| {
        let mut setup = trace(exact, FULL, neumann);
        setup.domain = DomainSetup {
            ball: Some(BallSetup {
                center: vec![0.5, 0.5, 0.5],
                radius: 0.4,
            }),
            ..DomainSetup::default()
        };
        setup
    };
    for neumann in [None, Some("z > 0.5")] {
        let mut setup = ball("1 + 2*x - 3*y + z", neumann);
        setup.cloud.n = Some(1000);
        // The 3-D default solver is CG: converge it to round-off.
        setup.solver.tolerance = 1e-14;
        let report = run::<3>(&setup, &Silent).unwrap().report;
        eprintln!(
            "3-D patch {neumann:?}: {:?} {:?} {:?}",
            report.errors, report.n_boundary_nodes, report.timings.total_s
        );
        assert!(l2(&report) <= 1e-10, "{neumann:?}: {report:?}");
    }
    let setup = ball("sin(3*x) * cos(2*y) * exp(z)", None);
    let report =
        convergence::<3>(&setup, Some(&[1000, 2000, 4000]), Some(&[0.0]), &Silent).unwrap();
    let rate = report.rates.l2_cloud.unwrap();
    let errors: Vec<f64> = report.runs.iter().map(l2).collect();
    let times: Vec<f64> = report.runs.iter().map(|r| r.timings.total_s).collect();
    eprintln!("3-D ball: {errors:?} rate {rate} times {times:?}");
    assert!(rate >= 1.6, "rate {rate}: {errors:?}");
}

/// A disk with a hole (a 64-gon of radius 0.4 with a 32-gon hole of radius 0.15, both centred
/// at (.5, .5)): edges across the hole are severed into two boundary nodes, one per owner. The
/// patch test holds with Neumann data on the hole and Dirichlet data outside, and a smooth
/// solution converges (asserted: L² rate ≥ 1.6).
#[test]
fn the_trace_formulation_on_a_disk_with_a_hole_passes_the_patch_test_and_converges() {
    let circle = |radius: f64, sides: usize| -> Vec<[f64; 2]> {
        (0..sides)
            .map(|k| {
                let t = 2.0 * std::f64::consts::PI * k as f64 / sides as f64;
                [0.5 + radius * t.cos(), 0.5 + radius * t.sin()]
            })
            .collect()
    };
    let holed = |exact: &str| {
        let mut setup = trace(exact, FULL, Some("(x - 0.5)^2 + (y - 0.5)^2 < 0.04"));
        setup.domain = DomainSetup {
            polygon: Some(circle(0.4, 64)),
            holes: vec![circle(0.15, 32)],
            ..DomainSetup::default()
        };
        setup
    };
    let mut patch = holed(AFFINE);
    patch.cloud.n = Some(1200);
    let report = solve(&patch);
    assert!(l2(&report) <= 1e-10, "{report:?}");
    let report = study(&holed("sin(3*x) * cos(2*y)"), &[1200, 2400, 4800, 9600]);
    let errors: Vec<f64> = report.runs.iter().map(l2).collect();
    let rate = report.rates.l2_cloud.unwrap();
    eprintln!("disk with a hole: {errors:?} rate {rate}");
    assert!(rate >= 1.6, "rate {rate}: {errors:?}");
}

/// Domains with spherical holes (issue 12): the unit box with a ball cut out of its centre in
/// 3-D, and the annulus in 2-D. Every edge into a hole gets a boundary node on the sphere
/// (normal into the hole); the corrected trace formulation passes the patch test with the
/// hole Neumann and the outer boundary Dirichlet, and converges on a smooth solution in 3-D
/// (asserted: L² rate ≥ 1.5 over 1000…4000 nodes).
#[test]
fn the_trace_formulation_on_domains_with_spherical_holes() {
    let holed = |exact: &str, corners: Vec<f64>, hole: (Vec<f64>, f64)| {
        let mut setup = trace(
            exact,
            FULL,
            Some("(x-0.5)^2 + (y-0.5)^2 + (z-0.5)^2 < 0.0625"),
        );
        setup.domain = DomainSetup {
            corners: Some(corners),
            ball_holes: vec![BallSetup {
                center: hole.0,
                radius: hole.1,
            }],
            ..DomainSetup::default()
        };
        setup
    };
    let cube = vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
    let centre = (vec![0.5, 0.5, 0.5], 0.2);
    let mut patch = holed("1 + 2*x - 3*y + z", cube.clone(), centre.clone());
    patch.cloud.n = Some(1000);
    patch.solver.tolerance = 1e-14;
    let report = run::<3>(&patch, &Silent).unwrap().report;
    assert!(l2(&report) <= 1e-10, "3-D patch: {report:?}");
    assert!(report.stokes_error.unwrap() < 1e-8, "{report:?}");

    let smooth = holed("sin(3*x) * cos(2*y) * exp(z)", cube, centre);
    let report =
        convergence::<3>(&smooth, Some(&[1000, 2000, 4000]), Some(&[0.0]), &Silent).unwrap();
    let errors: Vec<f64> = report.runs.iter().map(l2).collect();
    let rate = report.rates.l2_cloud.unwrap();
    eprintln!("3-D box with a hole: {errors:?} rate {rate}");
    assert!(rate >= 1.5, "rate {rate}: {errors:?}");

    // The annulus B((.5, .5), .4) ∖ B((.5, .5), .15): Neumann on the hole.
    let mut annulus = trace(AFFINE, FULL, Some("(x-0.5)^2 + (y-0.5)^2 < 0.04"));
    annulus.domain.ball_holes = vec![BallSetup {
        center: vec![0.5, 0.5],
        radius: 0.15,
    }];
    annulus.cloud.n = Some(800);
    assert!(l2(&solve(&annulus)) <= 1e-10);
}

/// `ball_holes` in a case file: the centre's length must be the dimension, a hole must lie
/// strictly inside a 3-D box or a ball (only a 2-D box may be cut at its edges), holes may not
/// meet, and a polygon takes `holes`, not `ball_holes` — each refusal names its key.
#[test]
fn bad_ball_holes_name_their_key() {
    let key = |domain: DomainSetup, d: usize| {
        let result = if d == 2 {
            domain.domain::<2>().map(drop)
        } else {
            domain.domain::<3>().map(drop)
        };
        match result {
            Err(PdeError::InvalidSetup { key, .. }) => key,
            other => panic!("expected a refusal, got {other:?}"),
        }
    };
    let hole = |center: Vec<f64>, radius: f64| BallSetup { center, radius };
    let cube = |holes: Vec<BallSetup>| DomainSetup {
        corners: Some(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]),
        ball_holes: holes,
        ..DomainSetup::default()
    };
    assert_eq!(
        key(cube(vec![hole(vec![0.5, 0.5], 0.2)]), 3),
        "domain.ball_holes[0].center"
    );
    assert_eq!(
        key(cube(vec![hole(vec![0.0, 0.5, 0.5], 0.2)]), 3),
        "domain.ball_holes"
    );
    let two = vec![
        hole(vec![0.4, 0.5, 0.5], 0.15),
        hole(vec![0.6, 0.5, 0.5], 0.15),
    ];
    assert_eq!(key(cube(two), 3), "domain.ball_holes");
    assert!(cube(vec![hole(vec![0.5, 0.5, 0.5], 0.2)]).domain::<3>().is_ok());
    let polygon = DomainSetup {
        polygon: Some(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
        ball_holes: vec![hole(vec![0.2, 0.2], 0.05)],
        ..DomainSetup::default()
    };
    assert_eq!(key(polygon, 2), "domain.ball_holes");
    let ball = DomainSetup {
        ball: Some(hole(vec![0.0, 0.0, 0.0], 1.0)),
        ball_holes: vec![hole(vec![0.0, 0.0, 0.9], 0.2)],
        ..DomainSetup::default()
    };
    assert_eq!(key(ball, 3), "domain.ball_holes");
}

/// A domain from a gmsh file (issue 12): `examples/study-trace-gmsh.toml` reads the boundary
/// of the netgen mesh `examples/meshes/bracket.msh` (an L-shaped bracket with a bolt hole) as
/// a polygon. The corrected trace formulation passes the patch test on it (hole Neumann,
/// outer boundary Dirichlet) and converges (asserted: L² rate ≥ 1.6 over 1200…4800 nodes).
#[test]
fn the_trace_formulation_on_a_gmsh_boundary_passes_the_patch_test_and_converges() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let text = std::fs::read_to_string(examples.join("study-trace-gmsh.toml")).unwrap();
    let mut setup: Setup = toml::from_str(&text).unwrap();
    setup.resolve_paths(&examples);
    let Ok(meshless::geometry::Domain::Polygon(polygon)) = setup.domain.domain::<2>() else {
        panic!("a gmsh boundary is a polygon");
    };
    assert_eq!(polygon.loops().len(), 2, "the outer loop and the bolt hole");
    let area = 3.0 - std::f64::consts::PI * 0.25f64.powi(2);
    assert!(
        (polygon.area() - area).abs() < 1e-3 * area,
        "{}",
        polygon.area()
    );
    let mut patch = setup.clone();
    let meshless::pde::ProblemSetup::Poisson(poisson) = &mut patch.problem else {
        panic!("the example is a Poisson problem");
    };
    poisson.exact = Some(AFFINE.into());
    patch.cloud.n = Some(1200);
    let report = solve(&patch);
    assert!(l2(&report) <= 1e-10, "{report:?}");
    let report =
        convergence::<2>(&setup, Some(&[1200, 2400, 4800]), Some(&[0.0]), &Silent).unwrap();
    let errors: Vec<f64> = report.runs.iter().map(l2).collect();
    let rate = report.rates.l2_cloud.unwrap();
    eprintln!("gmsh bracket: {errors:?} rate {rate}");
    assert!(rate >= 1.6, "rate {rate}: {errors:?}");
}

/// A bad gmsh domain names `domain.gmsh` and the file: a missing file, a 3-D mesh, and a
/// `gmsh` given with another shape names `domain`.
#[test]
fn bad_gmsh_domains_name_their_key_and_file() {
    let refusal = |domain: DomainSetup| match domain.domain::<2>() {
        Err(PdeError::InvalidSetup { key, message }) => (key, message),
        other => panic!("expected a refusal, got {other:?}"),
    };
    let gmsh = |file: std::path::PathBuf| DomainSetup {
        gmsh: Some(file),
        ..DomainSetup::default()
    };
    let (key, message) = refusal(gmsh("no-such-file.msh".into()));
    assert_eq!(key, "domain.gmsh");
    assert!(message.contains("no-such-file.msh"), "{message}");
    let corpus = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_corpus/gmsh");
    let (key, message) = refusal(gmsh(corpus.join("cube_and_tet.msh")));
    assert_eq!(key, "domain.gmsh");
    assert!(message.contains("3-D mesh"), "{message}");
    let mut both = gmsh(corpus.join("square.msh"));
    both.corners = Some(vec![0.0, 0.0, 1.0, 1.0]);
    assert_eq!(refusal(both).0, "domain");
    let square = gmsh(corpus.join("square.msh")).domain::<2>().unwrap();
    assert!((square.measure() - 1.0).abs() < 1e-15);
}
