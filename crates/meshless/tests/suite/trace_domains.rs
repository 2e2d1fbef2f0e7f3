//! The trace formulation (thesis §4.3.4) on the domains beyond the disk: a cracked square
//! (Fig. 4.16: edges across the crack severed into two boundary nodes), and the inputs it
//! refuses with a named error (a disconnected cloud, a cover outside the domain, cracks where
//! they cannot be).

use meshless::cloud::{CloudKind, PointCloud};
use meshless::geometry::{Crack, Domain};
use meshless::kernel::Kernel;
use meshless::neighbors::NeighborSearch;
use meshless::ops::construction::GradientKind;
use meshless::ops::correction::CorrectionParams;
use meshless::pde::setup::{
    CorrectionName, CorrectionSetup, DomainSetup, FormulationName, MeshSetup, NodalGradientName,
    PoissonSetup, WeightName,
};
use meshless::pde::trace::{TraceCloud, TraceOperators};
use meshless::pde::{run, PdeError, RunReport, Setup};
use meshless::progress::Silent;
use meshless::study::convergence;
use meshless::{Error, Point};

const AFFINE: &str = "1 + 2*x - 3*y";
/// The edge crack of `examples/study-trace-crack.toml`.
const CRACK: [f64; 4] = [0.0, 0.5, 0.6, 0.5];

/// The corrected trace formulation (linear DMLS, kernel weight) on the unit square cut by
/// `CRACK`, Dirichlet on the outer boundary.
fn cracked(exact: &str) -> Setup {
    let mut setup = Setup::new(MeshSetup::cells_per_node(1.0), PoissonSetup::exact(exact));
    setup.mesh = None;
    setup.domain = DomainSetup {
        cracks: vec![CRACK],
        ..DomainSetup::new_box(vec![0.0, 0.0, 1.0, 1.0])
    };
    let disc = &mut setup.discretisation;
    disc.formulation = FormulationName::Trace;
    disc.gradient = Some(NodalGradientName::Dmls);
    disc.weight = WeightName::Regular;
    disc.correction = Some(CorrectionSetup::Named(CorrectionName::Full));
    setup
}

fn l2(report: &RunReport) -> f64 {
    report.errors.unwrap().l2_cloud.unwrap()
}

fn invalid_key(result: Result<impl std::fmt::Debug, PdeError>) -> String {
    match result {
        Err(PdeError::InvalidSetup { key, .. }) => key,
        other => panic!("expected an invalid set-up, got {other:?}"),
    }
}

/// Fig. 4.16: no edge of the clipped graph crosses the crack; the severed interior–interior
/// edges give boundary nodes in pairs — same position, opposite normals `±n_crack`, owners on
/// opposite sides, each normal pointing away from its owner; after correction the column sums
/// are (4.47) to round-off, and the boundary weights of the two faces each integrate the
/// crack's length.
#[test]
fn a_crack_severs_the_edges_across_it_into_twin_boundary_nodes() {
    let square = Domain::<2>::unit_box();
    let crack = Crack::new(
        0,
        Point::<2>::new(CRACK[0], CRACK[1]),
        Point::<2>::new(CRACK[2], CRACK[3]),
        &square,
    )
    .unwrap();
    let h = 0.06;
    let cover_box = Domain::new_box(Point::<2>::repeat(-h), Point::<2>::repeat(1.0 + h)).unwrap();
    let cover = PointCloud::generate(&cover_box, CloudKind::Halton { skip: 0 }, 1500).unwrap();
    let cloud = TraceCloud::with_cracks(
        &cover.points,
        &square,
        &[crack],
        h,
        NeighborSearch::default(),
    )
    .unwrap();
    let n = cloud.n_interior;
    let points = &cloud.points;
    for i in 0..n {
        for &j in cloud.graph.row(i).iter().filter(|&&j| (j as usize) < n) {
            assert!(
                crack.crossing(&points[i], &points[j as usize]).is_none(),
                "edge {i}–{j} crosses the crack"
            );
        }
    }
    let on_crack: Vec<usize> = (0..cloud.n_boundary()).filter(|&k| cloud.on_crack[k]).collect();
    assert!(on_crack.len() > 50, "{} crack nodes", on_crack.len());
    let mut twins = 0;
    for &k in &on_crack {
        let (x, normal, owner) = (points[n + k], cloud.normals[k], cloud.owners[k]);
        assert!((x[1] - 0.5).abs() < 1e-14 && (-1e-14..=0.6 + 1e-14).contains(&x[0]));
        assert!((normal.abs() - Point::<2>::new(0.0, 1.0)).norm() < 1e-15);
        // The normal points from the owner's side to the other.
        assert!(normal.dot(&(x - points[owner])) > 0.0, "crack node {k}");
        let twin = on_crack.iter().find(|&&m| {
            m != k && (points[n + m] - x).norm() < 1e-12 && cloud.normals[m] == -normal
        });
        if let Some(&m) = twin {
            twins += 1;
            assert!((points[cloud.owners[m]][1] - 0.5) * (points[owner][1] - 0.5) < 0.0);
        }
    }
    // Every crack crossing of an edge between two interior nodes has its twin; the others are
    // edges to cover nodes outside Ω that meet the crack first, near the mouth.
    assert!(
        twins as f64 > 0.9 * on_crack.len() as f64,
        "{twins} of {}",
        on_crack.len()
    );

    let kind = GradientKind::Dmls {
        order: 1,
        singular: false,
    };
    let params = CorrectionParams::default();
    let ops =
        TraceOperators::new(cloud, &square, h, kind, Kernel::default(), Some(&params)).unwrap();
    let sums = ops.gradient.column_sums();
    for (j, s) in sums.iter().enumerate() {
        let target = if j < n {
            Point::zeros()
        } else {
            ops.boundary[j - n]
        };
        assert!((s - target).norm() < 1e-9, "column {j}: {s} vs {target}");
    }
    for side in [1.0, -1.0] {
        let length: f64 = on_crack
            .iter()
            .filter(|&&k| ops.cloud.normals[k][1] == side)
            .map(|&k| ops.boundary[k].norm())
            .sum();
        assert!((length - 0.6).abs() < 0.02, "face {side}: {length}");
    }
}

/// The patch test on the cracked square: an affine solution is reproduced to round-off with
/// Neumann crack faces (the default, with the exact flux) and with part of them Dirichlet
/// (`crack_dirichlet`), with and without the Taylor term; uncorrected it is not.
#[test]
fn the_cracked_square_passes_the_patch_test() {
    for crack_dirichlet in [None, Some("x < 0.3")] {
        for delta in [0.0, 0.3] {
            let mut setup = cracked(AFFINE);
            setup.cloud.n = Some(1200);
            setup.discretisation.taylor_delta = Some(delta);
            if let meshless::pde::ProblemSetup::Poisson(p) = &mut setup.problem {
                p.crack_dirichlet = crack_dirichlet.map(String::from);
            }
            let report = run::<2>(&setup, &Silent).unwrap().report;
            let errors = report.errors.unwrap();
            assert!(
                errors.l2_cloud.unwrap() <= 1e-10 && errors.h1_cloud.unwrap() <= 1e-10,
                "{crack_dirichlet:?}, δ = {delta}: {errors:?}"
            );
            assert!(report.stokes_error.unwrap() < 1e-8, "{report:?}");
        }
    }
    let mut uncorrected = cracked(AFFINE);
    uncorrected.cloud.n = Some(1200);
    uncorrected.discretisation.correction = Some(CorrectionSetup::Named(CorrectionName::None));
    let report = run::<2>(&uncorrected, &Silent).unwrap().report;
    assert!(l2(&report) > 1e-3, "uncorrected: {report:?}");
}

/// The contract example `examples/study-trace-crack.toml` at reduced size: a solution with a
/// jump across the crack, smooth on each side, converges through `study::convergence` (the
/// `meshless study FILE --json` path) at an L² rate ≥ 1.6 (issue 12's acceptance), δ = 0.
#[test]
fn the_cracked_square_example_converges_on_a_solution_that_jumps() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/study-trace-crack.toml");
    let setup: Setup = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let report = convergence::<2>(
        &setup,
        Some(&[1200, 2400, 4800, 9600]),
        Some(&[0.0]),
        &Silent,
    )
    .unwrap();
    let errors: Vec<f64> = report.runs.iter().map(l2).collect();
    let rate = report.rates.l2_cloud.unwrap();
    eprintln!("cracked square: {errors:?} rate {rate}");
    assert!(rate >= 1.6, "rate {rate}: {errors:?}");
    assert!(errors[3] < 0.02, "{errors:?}");
    for run in &report.runs {
        assert!(run.stokes_error.unwrap() < 1e-8, "{run:?}");
    }
}

/// Bad input, each with what and where: a cover with an isolated island of nodes (the
/// correction's system would be singular) → `DisconnectedCloud` naming a node of the island;
/// a cover file none of whose nodes is in the domain → `cloud.file`; a crack that leaves the
/// domain → `domain.cracks`; cracks with a formulation that has no crack faces →
/// `domain.cracks`; `crack_dirichlet` without cracks → `problem.crack_dirichlet`. (A cracked
/// domain with every boundary node Neumann is not bad input: it is solved with zero mean.)
#[test]
fn bad_input_on_cracked_and_covered_domains_is_named() {
    // A 0.04-spaced lattice on [0, 1]² with a 3 × 3 island around (0.5, 0.5) separated from
    // the rest by a moat wider than h = 0.05.
    let mut cover = Vec::new();
    for a in -2..28 {
        for b in -2..28 {
            let p = [0.02 + 0.04 * a as f64, 0.02 + 0.04 * b as f64];
            let far = (p[0] - 0.5f64).abs().max((p[1] - 0.5f64).abs());
            if !(0.05..0.16).contains(&far) {
                cover.push(p);
            }
        }
    }
    let path = std::env::temp_dir().join(format!("trace-island-{}.csv", std::process::id()));
    let text: String = std::iter::once("x,y\n".to_string())
        .chain(cover.iter().map(|p| format!("{},{}\n", p[0], p[1])))
        .collect();
    std::fs::write(&path, text).unwrap();
    let mut island = cracked(AFFINE);
    island.domain.cracks.clear();
    island.cloud.file = Some(path.clone());
    island.smoothing.factor = None;
    island.smoothing.h = Some(0.05);
    match run::<2>(&island, &Silent) {
        Err(e @ PdeError::Data(Error::DisconnectedCloud { .. })) => {
            let PdeError::Data(Error::DisconnectedCloud {
                position,
                size,
                components,
                ..
            }) = &e
            else {
                unreachable!()
            };
            assert_eq!((*size, *components), (9, 2), "{e}");
            assert!((position[0] - 0.5).abs() < 0.05 && (position[1] - 0.5).abs() < 0.05);
            assert!(e.to_string().contains("unconnected"), "{e}");
        }
        other => panic!("expected DisconnectedCloud, got {other:?}"),
    }

    let mut outside = island.clone();
    outside.domain = DomainSetup::new_box(vec![5.0, 5.0, 6.0, 6.0]);
    assert_eq!(invalid_key(run::<2>(&outside, &Silent)), "cloud.file");
    std::fs::remove_file(&path).ok();

    let mut leaving = cracked(AFFINE);
    leaving.domain.cracks = vec![[0.5, 0.5, 1.5, 0.5]];
    assert_eq!(invalid_key(run::<2>(&leaving, &Silent)), "domain.cracks");

    let mut weak = cracked(AFFINE);
    weak.discretisation.formulation = FormulationName::WeakBoundaryNodes;
    assert_eq!(invalid_key(weak.validate()), "domain.cracks");

    let mut stray = cracked(AFFINE);
    stray.domain.cracks.clear();
    if let meshless::pde::ProblemSetup::Poisson(p) = &mut stray.problem {
        p.crack_dirichlet = Some("x < 0.3".into());
    }
    assert_eq!(invalid_key(stray.validate()), "problem.crack_dirichlet");

    let mut free = cracked(AFFINE);
    free.cloud.n = Some(300);
    *free.problem.neumann_mut() = Some("x > -1".into());
    let report = run::<2>(&free, &Silent).unwrap().report;
    assert!(report.mean_constraint.is_some(), "{report:?}");
    let l2 = report.errors.unwrap().l2_cloud.unwrap();
    assert!(
        l2 <= 1e-10,
        "the patch test, pure Neumann with crack faces: {l2}"
    );
}
