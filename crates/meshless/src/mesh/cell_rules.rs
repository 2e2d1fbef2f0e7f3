//! Polynomial quadrature on the cells and faces of a full-dimensional mesh: exact to degree 2
//! in every cell and to degree 3 on every face, the degrees the variationally consistent
//! gradient of order 1 needs ([`crate::ops::consistent`]: `∇φ p` and `φ ∇p` in a cell, `φ p n`
//! on a face, with `φ` quadratic and `p` linear).
//!
//! Every cell is split into simplices: a simplex cell is its own, any other cell is the cone
//! from its centroid `x_c` over the simplices of its faces; a face is a segment in 2-D, and in
//! 3-D a triangle or the fan from its centroid `x_F` over its edges. The simplex rules are
//! - segment: 2-point Gauss, `t = 1/2 ± 1/(2√3)`, weights 1/2 (degree 3);
//! - triangle in a cell: the points `(2/3, 1/6, 1/6)` (barycentric) and permutations, weights
//!   1/3 (degree 2);
//! - triangle on a face: Dunavant's 6-point rule (degree 4);
//! - tetrahedron: `(a, b, b, b)` and permutations, `a = (5 + 3√5)/20`, `b = (5 − √5)/20`,
//!   weights 1/4 (degree 2).
//!
//! The face points carry the weighted vector area `w_e n_e |F_e|` of their sub-simplex in the
//! orientation of `Γ(F)`; the cell `c` sees them with `o(F, c)`. Both cells of an interior face
//! use the same points, so face terms telescope; the cone and the fan share the face centroid,
//! so `Σ_q w_q ∇f(x_q) = Σ_{F∈∂c} o(F, c) Σ_e w_e f(x_e) n_e` holds to round-off for cubic `f`
//! (the divergence theorem on the split cell), whatever the cell shape.

use super::Mesh;
use crate::Point;
use rayon::prelude::*;

/// Quadrature points of every cell and every face of a mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct CellRules<const D: usize> {
    /// The cell points, cell by cell: those of cell `c` are `cell_offsets[c]..cell_offsets[c + 1]`.
    pub points: Vec<Point<D>>,
    /// Their weights (positive; they sum to the volume of the split cell).
    pub weights: Vec<f64>,
    /// Offsets of each cell's points (`n_cells + 1` entries).
    pub cell_offsets: Vec<usize>,
    /// The face points, face by face (all faces of the mesh).
    pub face_points: Vec<Point<D>>,
    /// `w_e n_e |F_e|` of each face point, in the orientation of `Γ(F)`.
    pub face_normals: Vec<Point<D>>,
    /// Offsets of each face's points (`n_faces + 1` entries).
    pub face_offsets: Vec<usize>,
}

/// A simplex rule: barycentric coordinates (first `k + 1` used for a `k`-simplex) and weights
/// as fractions of the simplex measure.
type SimplexRule = &'static [([f64; 4], f64)];

const SEGMENT_GAUSS: SimplexRule = &[
    (
        [0.788_675_134_594_812_9, 0.211_324_865_405_187_1, 0.0, 0.0],
        0.5,
    ),
    (
        [0.211_324_865_405_187_1, 0.788_675_134_594_812_9, 0.0, 0.0],
        0.5,
    ),
];

const TRIANGLE_DEGREE_2: SimplexRule = &[
    ([2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0, 0.0], 1.0 / 3.0),
    ([1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0, 0.0], 1.0 / 3.0),
    ([1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0, 0.0], 1.0 / 3.0),
];

const DUNAVANT_A: f64 = 0.108_103_018_168_070;
const DUNAVANT_B: f64 = 0.445_948_490_915_965;
const DUNAVANT_C: f64 = 0.816_847_572_980_459;
const DUNAVANT_D: f64 = 0.091_576_213_509_771;
const DUNAVANT_W1: f64 = 0.223_381_589_678_011;
const DUNAVANT_W2: f64 = 0.109_951_743_655_322;

const TRIANGLE_DEGREE_4: SimplexRule = &[
    ([DUNAVANT_A, DUNAVANT_B, DUNAVANT_B, 0.0], DUNAVANT_W1),
    ([DUNAVANT_B, DUNAVANT_A, DUNAVANT_B, 0.0], DUNAVANT_W1),
    ([DUNAVANT_B, DUNAVANT_B, DUNAVANT_A, 0.0], DUNAVANT_W1),
    ([DUNAVANT_C, DUNAVANT_D, DUNAVANT_D, 0.0], DUNAVANT_W2),
    ([DUNAVANT_D, DUNAVANT_C, DUNAVANT_D, 0.0], DUNAVANT_W2),
    ([DUNAVANT_D, DUNAVANT_D, DUNAVANT_C, 0.0], DUNAVANT_W2),
];

const TET_A: f64 = 0.585_410_196_624_968_5;
const TET_B: f64 = 0.138_196_601_125_010_5;

const TETRAHEDRON_DEGREE_2: SimplexRule = &[
    ([TET_A, TET_B, TET_B, TET_B], 0.25),
    ([TET_B, TET_A, TET_B, TET_B], 0.25),
    ([TET_B, TET_B, TET_A, TET_B], 0.25),
    ([TET_B, TET_B, TET_B, TET_A], 0.25),
];

/// The rule on the cell simplices (degree 2) and on the face simplices (degree 3) of `D`.
///
/// # Panics
/// For `D` other than 2 and 3.
fn rules(d: usize) -> (SimplexRule, SimplexRule) {
    match d {
        2 => (TRIANGLE_DEGREE_2, SEGMENT_GAUSS),
        3 => (TETRAHEDRON_DEGREE_2, TRIANGLE_DEGREE_4),
        _ => panic!("cell rules are defined in 2-D and 3-D, not {d}-D"),
    }
}

/// `Σ_k λ_k v_k`.
fn barycentric<const D: usize>(vertices: &[Point<D>], lambda: &[f64; 4]) -> Point<D> {
    vertices.iter().zip(lambda).map(|(v, l)| v * *l).sum()
}

/// The measure of the `D`-simplex `vertices` (`D + 1` points).
fn simplex_volume<const D: usize>(vertices: &[Point<D>]) -> f64 {
    let arm = |k: usize| vertices[k + 1] - vertices[0];
    match D {
        2 => (arm(0)[0] * arm(1)[1] - arm(0)[1] * arm(1)[0]).abs() / 2.0,
        3 => {
            let v = |k: usize| nalgebra::Vector3::from_fn(|i, _| arm(k)[i]);
            v(0).cross(&v(1)).dot(&v(2)).abs() / 6.0
        }
        _ => unreachable!("checked by rules()"),
    }
}

/// The vector area of the `(D − 1)`-simplex `vertices` (`D` points), up to sign.
fn simplex_vector_area<const D: usize>(vertices: &[Point<D>]) -> Point<D> {
    match D {
        2 => {
            let t = vertices[1] - vertices[0];
            Point::from_fn(|i, _| if i == 0 { t[1] } else { -t[0] })
        }
        3 => {
            let a = nalgebra::Vector3::from_fn(|i, _| vertices[1][i] - vertices[0][i]);
            let b = nalgebra::Vector3::from_fn(|i, _| vertices[2][i] - vertices[0][i]);
            let n = a.cross(&b) / 2.0;
            Point::from_fn(|i, _| n[i])
        }
        _ => unreachable!("checked by rules()"),
    }
}

impl<const D: usize> CellRules<D> {
    /// The rules of `mesh` (module doc).
    ///
    /// # Panics
    /// If the mesh is not full-dimensional or `D` is not 2 or 3.
    pub fn new(mesh: &Mesh<D>) -> Self {
        assert_eq!(
            mesh.dimension(),
            D,
            "cell rules need a full-dimensional mesh"
        );
        let (cell_rule, face_rule) = rules(D);
        let faces: Vec<Vec<Vec<Point<D>>>> = (0..mesh.topology().n_faces())
            .into_par_iter()
            .map(|f| face_simplices(mesh, f))
            .collect();
        let face_data: Vec<Vec<(Point<D>, Point<D>)>> = faces
            .par_iter()
            .enumerate()
            .map(|(f, simplices)| {
                let reference = mesh.geometry().vector_area(f);
                let mut out = Vec::new();
                for s in simplices {
                    let mut area = simplex_vector_area(s);
                    if area.dot(&reference) < 0.0 {
                        area = -area;
                    }
                    for (lambda, w) in face_rule {
                        out.push((barycentric(s, lambda), area * *w));
                    }
                }
                out
            })
            .collect();
        let cell_data: Vec<Vec<(Point<D>, f64)>> = (0..mesh.n_cells())
            .into_par_iter()
            .map(|c| {
                let topology = mesh.topology();
                let vertices = topology.cell_vertices(c);
                let simplices: Vec<Vec<Point<D>>> = if vertices.len() == D + 1 {
                    vec![vertices.iter().map(|&v| mesh.vertices()[v]).collect()]
                } else {
                    let apex = mesh.geometry().centroid(D, c);
                    topology
                        .facets(D, c)
                        .flat_map(|(f, _)| faces[f].iter())
                        .map(|s| std::iter::once(apex).chain(s.iter().copied()).collect())
                        .collect()
                };
                let mut out = Vec::new();
                for s in &simplices {
                    let volume = simplex_volume(s);
                    for (lambda, w) in cell_rule {
                        out.push((barycentric(s, lambda), volume * *w));
                    }
                }
                out
            })
            .collect();
        let (points, weights, cell_offsets) = flatten(cell_data);
        let (face_points, face_normals, face_offsets) = flatten(face_data);
        CellRules {
            points,
            weights,
            cell_offsets,
            face_points,
            face_normals,
            face_offsets,
        }
    }

    /// The indices of the points of cell `c`.
    pub fn cell(&self, c: usize) -> std::ops::Range<usize> {
        self.cell_offsets[c]..self.cell_offsets[c + 1]
    }

    /// The indices of the points of face `f`.
    pub fn face(&self, f: usize) -> std::ops::Range<usize> {
        self.face_offsets[f]..self.face_offsets[f + 1]
    }
}

/// The `(D − 1)`-simplices of face `f`: the segment itself in 2-D; in 3-D the triangle, or the
/// fan from the face centroid over the edges.
fn face_simplices<const D: usize>(mesh: &Mesh<D>, f: usize) -> Vec<Vec<Point<D>>> {
    let topology = mesh.topology();
    let x = mesh.vertices();
    let edge = |e: usize| -> [Point<D>; 2] {
        let mut ends = topology.facets(1, e).map(|(v, _)| x[v]);
        [
            ends.next().expect("an edge has two ends"),
            ends.next().expect("an edge has two ends"),
        ]
    };
    if D == 2 {
        return vec![edge(f).to_vec()];
    }
    let edges: Vec<usize> = topology.facets(D - 1, f).map(|(e, _)| e).collect();
    if edges.len() == 3 {
        let mut corners: Vec<usize> = edges
            .iter()
            .flat_map(|&e| topology.facets(1, e).map(|(v, _)| v))
            .collect();
        corners.sort_unstable();
        corners.dedup();
        return vec![corners.iter().map(|&v| x[v]).collect()];
    }
    let centre = mesh.geometry().centroid(D - 1, f);
    edges
        .iter()
        .map(|&e| {
            let [a, b] = edge(e);
            vec![centre, a, b]
        })
        .collect()
}

fn flatten<A, B>(groups: Vec<Vec<(A, B)>>) -> (Vec<A>, Vec<B>, Vec<usize>) {
    let mut offsets = Vec::with_capacity(groups.len() + 1);
    offsets.push(0);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for group in groups {
        for (x, y) in group {
            a.push(x);
            b.push(y);
        }
        offsets.push(a.len());
    }
    (a, b, offsets)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::structured;

    fn cubic<const D: usize>(x: &Point<D>) -> (f64, Point<D>) {
        // f = x0³ + x0 x1² + x1 (+ x2 x0² in 3-D), a cubic with all kinds of terms.
        let mut f = x[0].powi(3) + x[0] * x[1] * x[1] + x[1];
        let mut g = Point::<D>::zeros();
        g[0] = 3.0 * x[0] * x[0] + x[1] * x[1];
        g[1] = 2.0 * x[0] * x[1] + 1.0;
        if D == 3 {
            f += x[2] * x[0] * x[0];
            g[0] += 2.0 * x[2] * x[0];
            g[2] = x[0] * x[0];
        }
        (f, g)
    }

    /// Degree 2 in the cells: `∫ x0² = 1/3`, `∫ x0 x1 = 1/4` on the unit box; degree 3 on
    /// the faces: the divergence theorem `Σ_q w_q ∂_a f = Σ_F o Σ_e f n_e` per cell for a cubic
    /// `f`, to round-off (relative 1e-13).
    fn check<const D: usize>(mesh: &Mesh<D>) {
        let rules = CellRules::new(mesh);
        let total: f64 = rules.weights.iter().sum();
        assert!((total - 1.0).abs() < 1e-13, "Σ w = {total}");
        let moment = |f: &dyn Fn(&Point<D>) -> f64| -> f64 {
            rules.points.iter().zip(&rules.weights).map(|(x, w)| w * f(x)).sum()
        };
        assert!((moment(&|x| x[0] * x[0]) - 1.0 / 3.0).abs() < 1e-13);
        assert!((moment(&|x| x[0] * x[1]) - 0.25).abs() < 1e-13);
        for c in 0..mesh.n_cells() {
            let mut volume = Point::<D>::zeros();
            for q in rules.cell(c) {
                volume += cubic(&rules.points[q]).1 * rules.weights[q];
            }
            let mut boundary = Point::<D>::zeros();
            for (f, o) in mesh.topology().facets(D, c) {
                for e in rules.face(f) {
                    boundary +=
                        rules.face_normals[e] * (f64::from(o) * cubic(&rules.face_points[e]).0);
                }
            }
            let scale = rules.cell(c).map(|q| rules.weights[q]).sum::<f64>();
            assert!(
                (volume - boundary).norm() < 1e-13 * scale,
                "cell {c}: {volume} vs {boundary}"
            );
        }
    }

    #[test]
    fn rules_are_exact_on_triangles_quadrilaterals_tetrahedra_and_jittered_hexahedra() {
        let (lower2, upper2) = (Point::<2>::zeros(), Point::<2>::new(1.0, 1.0));
        check(&structured::triangles(lower2, upper2, [3, 4], None).unwrap());
        check(&structured::quadrilaterals(lower2, upper2, [3, 2], None).unwrap());
        let (lower3, upper3) = (Point::<3>::zeros(), Point::<3>::new(1.0, 1.0, 1.0));
        check(&structured::tetrahedra(lower3, upper3, [2, 2, 2], None).unwrap());
        let jitter = structured::Jitter {
            amplitude: 0.2,
            seed: 3,
        };
        check(&structured::hexahedra(lower3, upper3, [2, 3, 2], Some(jitter)).unwrap());
    }
}
