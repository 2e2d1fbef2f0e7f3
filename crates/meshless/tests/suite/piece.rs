//! The `efg-gauss` system assembled by pieces ([`meshless::pde::piece`]): over partitions of
//! the cells and nodes (scattered and contiguous, 2-D and 3-D, with Dirichlet and Neumann
//! faces) the pieces' nodal weights, matrices, right-hand sides, nodal gradients and error sums
//! add up to the whole assembly's to round-off.

use meshless::pde::piece::{weights_from_sums, Piece, PieceErrorSums, PieceSampling};
use meshless::pde::run::{Builders, Discretisation, MeshBuilders};
use meshless::pde::{assemble, error_norms, ErrorNorms, ProblemSetup, Setup};
use meshless::progress::Silent;
use meshless::sparse::CsrMatrix;

const SQUARE: &str = r#"
[domain]
box = [0.0, 0.0, 1.0, 1.0]
[cloud]
kind = "halton"
n = 400
[smoothing]
factor = 3.5
[mesh]
builder = "structured"
cells_per_node = 1.0
[discretisation]
formulation = "efg-gauss"
stabilisation = 10.0
[problem]
exact = "sin(4*PI*x) * sin(8*PI*y)"
neumann = "y >= 0.5"
"#;

const CUBE: &str = r#"
[domain]
box = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
[cloud]
kind = "halton"
n = 500
[smoothing]
factor = 3.55
[mesh]
builder = "structured"
cells_per_node = 1.0
[discretisation]
formulation = "efg-gauss"
stabilisation = 10.0
[problem]
exact = "sin(PI*x) * sin(PI*y) * sin(PI*z)"
neumann = "z >= 0.5"
"#;

/// `max |a − b| / max |b|` over the entries of two matrices (patterns may differ by zeros).
fn matrix_difference(a: &CsrMatrix, b: &CsrMatrix) -> f64 {
    let d = a.linear_combination(1.0, b, -1.0);
    let max = |m: &CsrMatrix| {
        (0..m.n_rows())
            .flat_map(|i| m.row(i).1.to_vec())
            .fold(0.0f64, |x, v| x.max(v.abs()))
    };
    max(&d) / max(b)
}

fn vector_difference(a: &[f64], b: &[f64]) -> f64 {
    let diff = a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    diff / b.iter().fold(0.0f64, |m, y| m.max(y.abs()))
}

/// Sums the pieces of `owners(cells, nodes)` and compares them with the whole assembly.
fn pieces_sum_to_the_whole<const D: usize>(
    text: &str,
    pieces: usize,
    owners: &dyn Fn(usize, usize) -> (Vec<usize>, Vec<usize>),
) where
    Builders: MeshBuilders<D>,
{
    let setup: Setup = toml::from_str(text).unwrap();
    let disc = Discretisation::<D>::build(&setup, &Silent).unwrap();
    let ProblemSetup::Poisson(poisson) = &setup.problem else {
        unreachable!()
    };
    let (exact, problem) = poisson.parse::<D>().unwrap();
    let exact = exact.unwrap();
    let params = setup.discretisation.nitsche();
    let whole = assemble(&disc.sampling, &disc.points, disc.h, &problem, &params).unwrap();

    let n = disc.points.len();
    let (cell_owner, node_owner) = owners(disc.mesh.n_cells(), n);
    let disc_setup = &setup.discretisation;
    let samplings: Vec<PieceSampling<D>> = (0..pieces)
        .map(|p| {
            let piece = Piece::owned_by(&cell_owner, &node_owner, p);
            PieceSampling::new(
                &disc.mesh,
                &disc.points,
                disc.h,
                disc_setup.order,
                disc_setup.weight(),
                piece,
            )
            .unwrap()
        })
        .collect();
    let (mut volumes, mut masses) = (vec![0.0; n], vec![0.0; n]);
    for s in &samplings {
        let (v, m) = s.cell_sums();
        volumes.iter_mut().zip(&v).for_each(|(a, b)| *a += b);
        masses.iter_mut().zip(&m).for_each(|(a, b)| *a += b);
    }
    let weights = weights_from_sums(volumes, &masses, &disc.points).unwrap();
    let w = vector_difference(&weights, &whole.volumes);
    assert!(w < 1e-12, "nodal weights {w:.3e}");

    let mut matrix = CsrMatrix::from_rows(n, vec![Vec::new(); n]);
    let mut rhs = vec![0.0; n];
    for s in &samplings {
        let part = s.assemble(disc.h, &problem, &params, &weights).unwrap();
        assert_eq!(part.matrix.n_rows(), n);
        matrix = matrix.linear_combination(1.0, &part.matrix, 1.0);
        rhs.iter_mut().zip(&part.rhs).for_each(|(a, b)| *a += b);
    }
    let k = matrix_difference(&matrix, &whole.matrix);
    let b = vector_difference(&rhs, &whole.rhs);
    assert!(k < 1e-12, "{D}-D K by {pieces} pieces: {k:.3e}");
    assert!(b < 1e-12, "{D}-D b by {pieces} pieces: {b:.3e}");
    assert_eq!(matrix.nnz(), whole.matrix.nnz(), "the same pattern");

    // Error sums on a field that is not the solution (every term non-trivial).
    let u: Vec<f64> = disc.points.iter().map(|x| x.iter().sum::<f64>().sin()).collect();
    let mut gradient = vec![0.0; D * n];
    for s in &samplings {
        let part = s.nodal_gradient_part(&u);
        gradient.iter_mut().zip(&part).for_each(|(a, b)| *a += b);
    }
    let mut sums = PieceErrorSums::default();
    for s in &samplings {
        sums = sums + s.error_sums(&disc.points, &weights, &gradient, &u, exact.as_ref());
    }
    let by_pieces = ErrorNorms::from_sums(sums.l2_cloud, Some(sums.l2_mesh), sums.h1_cloud);
    let serial = error_norms(
        &disc.sampling,
        &whole.volumes,
        &whole.nodal_gradient,
        &disc.points,
        &u,
        exact.as_ref(),
    );
    for (a, e) in [
        (by_pieces.l2_cloud, serial.l2_cloud),
        (by_pieces.l2_mesh, serial.l2_mesh),
        (by_pieces.h1_cloud, serial.h1_cloud),
    ] {
        let (a, e) = (a.unwrap(), e.unwrap());
        assert!((a - e).abs() <= 1e-12 * e, "{a} against {e}");
    }
}

/// Cells and nodes dealt round-robin: every piece is scattered over the whole domain.
fn scattered(pieces: usize) -> impl Fn(usize, usize) -> (Vec<usize>, Vec<usize>) {
    move |cells, nodes| {
        (
            (0..cells).map(|c| (c * 7) % pieces).collect(),
            (0..nodes).map(|i| (i * 5 + 1) % pieces).collect(),
        )
    }
}

/// Contiguous index ranges, cells and nodes cut differently (a piece may own nodes and no
/// cells near them).
fn contiguous(pieces: usize) -> impl Fn(usize, usize) -> (Vec<usize>, Vec<usize>) {
    move |cells, nodes| {
        (
            (0..cells).map(|c| c * pieces / cells).collect(),
            (0..nodes).map(|i| (pieces - 1) - i * pieces / nodes).collect(),
        )
    }
}

#[test]
fn two_d_pieces_sum_to_the_whole_system() {
    pieces_sum_to_the_whole::<2>(SQUARE, 1, &scattered(1));
    pieces_sum_to_the_whole::<2>(SQUARE, 3, &scattered(3));
    pieces_sum_to_the_whole::<2>(SQUARE, 4, &contiguous(4));
}

#[test]
fn three_d_pieces_sum_to_the_whole_system() {
    pieces_sum_to_the_whole::<3>(CUBE, 2, &contiguous(2));
    pieces_sum_to_the_whole::<3>(CUBE, 3, &scattered(3));
}

/// A piece with no cells and no nodes contributes nothing (and does not fail).
#[test]
fn an_empty_piece_adds_nothing() {
    let setup: Setup = toml::from_str(SQUARE).unwrap();
    let disc = Discretisation::<2>::build(&setup, &Silent).unwrap();
    let ProblemSetup::Poisson(poisson) = &setup.problem else {
        unreachable!()
    };
    let (_, problem) = poisson.parse::<2>().unwrap();
    let d = &setup.discretisation;
    let empty = PieceSampling::new(
        &disc.mesh,
        &disc.points,
        disc.h,
        d.order,
        d.weight(),
        Piece::default(),
    )
    .unwrap();
    let n = disc.points.len();
    let part = empty.assemble(disc.h, &problem, &d.nitsche(), &vec![1.0; n]).unwrap();
    assert_eq!(part.matrix.nnz(), 0);
    assert!(part.rhs.iter().all(|&b| b == 0.0));
    assert!(empty.cell_sums().0.iter().all(|&v| v == 0.0));
}

/// Another formulation is refused by name, not assembled wrongly.
#[test]
fn a_piece_refuses_another_formulation() {
    let mut setup: Setup = toml::from_str(SQUARE).unwrap();
    let disc = Discretisation::<2>::build(&setup, &Silent).unwrap();
    let ProblemSetup::Poisson(poisson) = &setup.problem else {
        unreachable!()
    };
    let (_, problem) = poisson.parse::<2>().unwrap();
    setup.discretisation.formulation = meshless::pde::FormulationName::EfgFmls;
    let d = &setup.discretisation;
    let n = disc.points.len();
    let whole = Piece {
        cells: (0..disc.mesh.n_cells()).collect(),
        nodes: (0..n).collect(),
    };
    let sampling =
        PieceSampling::new(&disc.mesh, &disc.points, disc.h, d.order, d.weight(), whole).unwrap();
    let error = sampling
        .assemble(disc.h, &problem, &d.nitsche(), &vec![1.0; n])
        .unwrap_err();
    assert!(error.to_string().contains("efg-gauss"), "{error}");
}
