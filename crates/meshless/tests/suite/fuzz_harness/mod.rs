//! The fuzz harnesses: one function per target, each feeding arbitrary bytes to a reader of the
//! library and exercising what it returns. The fuzz targets in `fuzz/fuzz_targets/` include this
//! file by path, and `tests/suite/fuzz_corpus.rs` replays the checked-in corpus through the same
//! functions on stable, so a crash found once stays fixed.
//!
//! A harness may return errors freely; it must not panic, abort or hang. To add a target: a
//! function here, an entry in [`TARGETS`], a three-line file in `fuzz/fuzz_targets/`, a `[[bin]]`
//! in `fuzz/Cargo.toml` and a directory `tests/fuzz_corpus/<name>/`.

#![allow(dead_code)]

use meshless::mesh::gmsh::GmshMesh;
use meshless::pde::exact::{
    BoundaryExpression, CoordinateExpression, ExactSolution, ExpressionSolution, Predicate,
};
use meshless::pde::{ProblemSetup, Setup};
use meshless::Point;

/// A harness: feeds one input to a reader.
pub type Harness = fn(&[u8]);

/// Every target: its name (the corpus directory) and its harness.
pub const TARGETS: [(&str, Harness); 4] = [
    ("csv", csv),
    ("gmsh", gmsh),
    ("expression", expression),
    ("case", case),
];

/// `io::csv::parse` in 1, 2 and 3 dimensions.
pub fn csv(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = meshless::io::csv::parse::<1>(text, "fuzz.csv");
    if let Ok(cloud) = meshless::io::csv::parse::<2>(text, "fuzz.csv") {
        let again = meshless::io::csv::parse::<2>(&meshless::io::csv::to_string(&cloud), "again");
        assert_eq!(again.map(|c| c.points), Ok(cloud.points), "CSV round trip");
    }
    let _ = meshless::io::csv::parse::<3>(text, "fuzz.csv");
}

/// `GmshMesh::parse`, then the embedding in its own dimension and in `R^3`.
pub fn gmsh(data: &[u8]) {
    let Ok(parsed) = GmshMesh::parse(data) else {
        return;
    };
    if parsed.dimension() == 2 {
        let _ = parsed.clone().into_mesh::<2>();
    }
    let _ = parsed.into_mesh::<3>();
}

/// The expression parsers of `pde::exact`, each evaluated at a point.
pub fn expression(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let x = Point::<3>::new(0.25, -0.5, 2.0);
    if let Ok(u) = ExpressionSolution::<3>::parse(text) {
        let _ = (u.value(&x), u.gradient(&x), u.laplacian(&x));
    }
    if let Ok(u) = ExpressionSolution::<2>::parse(text) {
        let _ = u.value(&Point::<2>::new(0.1, 0.2));
    }
    if let Ok(f) = CoordinateExpression::<3>::parse(text) {
        let _ = f.evaluate(&x);
    }
    if let Ok(g) = BoundaryExpression::<3>::parse(text) {
        let _ = g.evaluate(&x, &Point::<3>::new(0.0, 0.6, 0.8));
    }
    if let Ok(p) = Predicate::<3>::parse(text) {
        let _ = p.holds(&x);
    }
}

/// A TOML case file read into the typed [`Setup`] (as `meshless solve` reads it), validated,
/// and its problem's expressions parsed in the set-up's dimension.
pub fn case(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(setup) = toml::from_str::<Setup>(text) else {
        return;
    };
    if setup.validate().is_err() {
        return;
    }
    let _ = serde_json::to_string(&setup);
    match (setup.dimension(), &setup.problem) {
        (2, ProblemSetup::Poisson(p)) => drop(p.parse::<2>()),
        (3, ProblemSetup::Poisson(p)) => drop(p.parse::<3>()),
        (2, ProblemSetup::Elasticity(e)) => drop(e.parse::<2>()),
        (3, ProblemSetup::Elasticity(e)) => drop(e.parse::<3>()),
        (d, _) => panic!("validate() accepted a {d}-D set-up"),
    }
}
