//! Manufactured solutions: a field with its gradient and Laplacian, from which the source
//! `s = −κ Δu`, the Dirichlet data `u_D = u` and the Neumann flux `g = κ ∇u · n` follow; and a
//! displacement with its gradient and second derivatives, from which the body force
//! `f = −∇·σ(u)` and the traction `σ(u) n` of linear elasticity follow
//! ([`super::elasticity::Material`]).

use crate::Point;
use exmex::{
    literal_matcher_from_pattern, Differentiate, Express, FlatEx, FloatOpsFactory, MatchLiteral,
};

// exmex's default number literal, `^(\.?[0-9]+(\.[0-9]+)?)`, has no exponent, so `1e-9` did
// not parse; this one also takes `1e-9`, `2.5E+3` and `.5e2`.
literal_matcher_from_pattern!(
    NumberWithExponent,
    r"^(\.[0-9]+|[0-9]+(\.[0-9]+)?)([eE][+-]?[0-9]+)?"
);

/// A parsed expression of `f64`s with exmex's float operators.
type Expression = FlatEx<f64, FloatOpsFactory<f64>, NumberWithExponent>;
use nalgebra::SMatrix;

/// An exact solution `u` of a scalar problem.
pub trait ExactSolution<const D: usize>: Sync {
    /// `u(x)`.
    fn value(&self, x: &Point<D>) -> f64;
    /// `∇u(x)`.
    fn gradient(&self, x: &Point<D>) -> Point<D>;
    /// `Δu(x)`.
    fn laplacian(&self, x: &Point<D>) -> f64;
}

/// The affine field `u(x) = a · x + b`, reproduced exactly by a scheme that passes the patch
/// test (Prop. 4.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine<const D: usize> {
    /// The gradient `a`.
    pub slope: Point<D>,
    /// The value at the origin `b`.
    pub offset: f64,
}

impl<const D: usize> ExactSolution<D> for Affine<D> {
    fn value(&self, x: &Point<D>) -> f64 {
        self.slope.dot(x) + self.offset
    }
    fn gradient(&self, _: &Point<D>) -> Point<D> {
        self.slope
    }
    fn laplacian(&self, _: &Point<D>) -> f64 {
        0.0
    }
}

/// `u − c`: an exact solution with its constant fixed another way (the zero mean of a pure
/// Neumann problem, [`super::run::MeanConstraint`]).
#[derive(Clone, Copy)]
pub struct Shifted<'a, const D: usize> {
    /// `u`.
    pub exact: &'a dyn ExactSolution<D>,
    /// `c`.
    pub shift: f64,
}

impl<const D: usize> ExactSolution<D> for Shifted<'_, D> {
    fn value(&self, x: &Point<D>) -> f64 {
        self.exact.value(x) - self.shift
    }
    fn gradient(&self, x: &Point<D>) -> Point<D> {
        self.exact.gradient(x)
    }
    fn laplacian(&self, x: &Point<D>) -> f64 {
        self.exact.laplacian(x)
    }
}

/// The thesis's test field (4.10): `u(x) = Π_a sin(k_a x_a)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SineProduct<const D: usize> {
    /// The wave numbers `k_a` (thesis: `k = 2π (2, 4)`).
    pub wave_numbers: Point<D>,
}

impl<const D: usize> ExactSolution<D> for SineProduct<D> {
    fn value(&self, x: &Point<D>) -> f64 {
        (0..D).map(|a| (self.wave_numbers[a] * x[a]).sin()).product()
    }
    fn gradient(&self, x: &Point<D>) -> Point<D> {
        let k = &self.wave_numbers;
        Point::from_fn(|a, _| {
            (0..D)
                .map(|b| {
                    if a == b {
                        k[b] * (k[b] * x[b]).cos()
                    } else {
                        (k[b] * x[b]).sin()
                    }
                })
                .product()
        })
    }
    fn laplacian(&self, x: &Point<D>) -> f64 {
        -self.wave_numbers.norm_squared() * self.value(x)
    }
}

/// A scalar expression in the coordinates `x, y, z` (the first `D` of them), parsed by exmex.
#[derive(Debug, Clone)]
pub struct CoordinateExpression<const D: usize> {
    text: String,
    expression: Expression,
    /// For each variable of `expression` (in exmex's order), its coordinate index.
    coordinates: Vec<usize>,
}

const COORDINATE_NAMES: [&str; 3] = ["x", "y", "z"];

/// Stack size of the thread that differentiates an expression (reserved, not committed: only
/// the pages the recursion touches are used).
const DIFFERENTIATION_STACK: usize = 256 << 20;

impl<const D: usize> CoordinateExpression<D> {
    /// Parses `text`, whose variables must be among the first `D` of `x, y, z`; `PI`, `π` and
    /// `E` are constants.
    ///
    /// # Errors
    /// [`ExpressionError`] naming the expression and the problem.
    pub fn parse(text: &str) -> Result<Self, ExpressionError> {
        Self::from_flat(text, syntax(text)?)
    }

    fn from_flat(text: &str, expression: Expression) -> Result<Self, ExpressionError> {
        let coordinates = bind_variables(text, &expression, &COORDINATE_NAMES[..D])?;
        Ok(CoordinateExpression {
            text: text.to_string(),
            expression,
            coordinates,
        })
    }

    /// The source text.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The value at `x`.
    pub fn evaluate(&self, x: &Point<D>) -> f64 {
        let args: Vec<f64> = self.coordinates.iter().map(|&a| x[a]).collect();
        self.expression
            .eval(&args)
            .expect("the variables were checked at parse time")
    }

    /// The symbolic partial derivative `∂_a`, or `None` if the expression does not depend on
    /// coordinate `a`.
    ///
    /// # Errors
    /// [`ExpressionError::NotDifferentiable`] if exmex cannot differentiate an operator of the
    /// expression.
    pub fn partial(&self, a: usize) -> Result<Option<Self>, ExpressionError> {
        let Some(index) = self.coordinates.iter().position(|&c| c == a) else {
            return Ok(None);
        };
        // exmex differentiates by recursing over the expression tree, whose depth grows with
        // every derivative: a second derivative of a two-line expression overflowed a 2 MiB
        // thread stack (an abort, not an error). It runs on a thread of its own stack size,
        // whatever the caller's.
        let expression = &self.expression;
        let derivative = std::thread::scope(|scope| {
            std::thread::Builder::new()
                .stack_size(DIFFERENTIATION_STACK)
                .spawn_scoped(scope, || expression.clone().partial(index))
                .map(|worker| worker.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
        });
        let derivative = match derivative {
            Ok(derivative) => derivative,
            // No thread could be started: differentiate on the caller's stack.
            Err(_) => self.expression.clone().partial(index),
        }
        .map_err(|e| ExpressionError::NotDifferentiable {
            text: self.text.clone(),
            variable: COORDINATE_NAMES[a],
            message: e.to_string(),
        })?;
        let text = format!("d{}({})", COORDINATE_NAMES[a], self.text);
        Self::from_flat(&text, derivative).map(Some)
    }
}

/// Why an expression of problem data cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ExpressionError {
    /// The text is not an expression.
    #[error("cannot parse expression `{text}`: {message}")]
    Syntax { text: String, message: String },
    /// A variable outside the allowed coordinates (and normal components).
    #[error("expression `{text}` uses the unknown variable `{name}` (allowed: {allowed})")]
    UnknownVariable {
        text: String,
        name: String,
        allowed: String,
    },
    /// exmex cannot differentiate an operator of the expression.
    #[error("cannot differentiate `{text}` in {variable}: {message}")]
    NotDifferentiable {
        text: String,
        variable: &'static str,
        message: String,
    },
    /// A predicate without a comparison operator.
    #[error("predicate `{text}` has no comparison (<, <=, >, >=)")]
    NoComparison { text: String },
    /// A predicate with more than one comparison operator.
    #[error("predicate `{text}` has more than one comparison")]
    SeveralComparisons { text: String },
}

/// Parses `text` with exmex.
fn syntax(text: &str) -> Result<Expression, ExpressionError> {
    Expression::parse(text).map_err(|e| ExpressionError::Syntax {
        text: text.to_string(),
        message: e.to_string(),
    })
}

/// For each variable of `expression` (in exmex's order), its index in `allowed`.
fn bind_variables(
    text: &str,
    expression: &Expression,
    allowed: &[&str],
) -> Result<Vec<usize>, ExpressionError> {
    expression
        .var_names()
        .iter()
        .map(|name| {
            allowed
                .iter()
                .position(|c| c == name)
                .ok_or_else(|| ExpressionError::UnknownVariable {
                    text: text.to_string(),
                    name: name.to_string(),
                    allowed: allowed.join(", "),
                })
        })
        .collect()
}

/// Boundary data `g(x, n)`: an expression in the coordinates `x, y, z` and the components
/// `nx, ny, nz` of the outward unit normal (the first `D` of each), e.g. a Neumann flux
/// `κ ∇u · n` written out as `nx*cos(x) + ny`.
#[derive(Debug, Clone)]
pub struct BoundaryExpression<const D: usize> {
    text: String,
    expression: Expression,
    /// For each variable of `expression`, its slot in `[x_0..x_D, n_0..n_D]`.
    slots: Vec<usize>,
}

const NORMAL_NAMES: [&str; 3] = ["nx", "ny", "nz"];

impl<const D: usize> BoundaryExpression<D> {
    /// Parses `text`, whose variables must be among the first `D` of `x, y, z` and of
    /// `nx, ny, nz`.
    ///
    /// # Errors
    /// [`ExpressionError`] naming the expression and the problem.
    pub fn parse(text: &str) -> Result<Self, ExpressionError> {
        let expression = syntax(text)?;
        let allowed: Vec<&str> = COORDINATE_NAMES[..D]
            .iter()
            .chain(&NORMAL_NAMES[..D])
            .copied()
            .collect();
        let slots = bind_variables(text, &expression, &allowed)?;
        Ok(BoundaryExpression {
            text: text.to_string(),
            expression,
            slots,
        })
    }

    /// The source text.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The value at `x` with outward unit normal `n`.
    pub fn evaluate(&self, x: &Point<D>, n: &Point<D>) -> f64 {
        let args: Vec<f64> = self
            .slots
            .iter()
            .map(|&s| if s < D { x[s] } else { n[s - D] })
            .collect();
        self.expression
            .eval(&args)
            .expect("the variables were checked at parse time")
    }
}

/// An exact solution given as an expression, with its gradient and Laplacian derived
/// symbolically.
#[derive(Debug, Clone)]
pub struct ExpressionSolution<const D: usize> {
    value: CoordinateExpression<D>,
    gradient: [Option<CoordinateExpression<D>>; D],
    second: [Option<CoordinateExpression<D>>; D],
}

impl<const D: usize> ExpressionSolution<D> {
    /// Parses `text` and differentiates it twice.
    ///
    /// # Errors
    /// As [`CoordinateExpression::parse`] and [`CoordinateExpression::partial`].
    pub fn parse(text: &str) -> Result<Self, ExpressionError> {
        let value = CoordinateExpression::parse(text)?;
        let mut gradient: [Option<CoordinateExpression<D>>; D] = std::array::from_fn(|_| None);
        let mut second: [Option<CoordinateExpression<D>>; D] = std::array::from_fn(|_| None);
        for a in 0..D {
            gradient[a] = value.partial(a)?;
            if let Some(g) = &gradient[a] {
                second[a] = g.partial(a)?;
            }
        }
        Ok(ExpressionSolution {
            value,
            gradient,
            second,
        })
    }

    /// The source text.
    pub fn text(&self) -> &str {
        self.value.text()
    }
}

impl<const D: usize> ExactSolution<D> for ExpressionSolution<D> {
    fn value(&self, x: &Point<D>) -> f64 {
        self.value.evaluate(x)
    }
    fn gradient(&self, x: &Point<D>) -> Point<D> {
        Point::from_fn(|a, _| self.gradient[a].as_ref().map_or(0.0, |g| g.evaluate(x)))
    }
    fn laplacian(&self, x: &Point<D>) -> f64 {
        self.second.iter().flatten().map(|g| g.evaluate(x)).sum()
    }
}

/// An exact displacement `u: R^D → R^D` of an elasticity problem.
pub trait ExactDisplacement<const D: usize>: Sync {
    /// `u(x)`.
    fn displacement(&self, x: &Point<D>) -> Point<D>;
    /// The gradient `∇u(x)` with entry `(k, l) = ∂_k u_l` (thesis 4.51).
    fn gradient(&self, x: &Point<D>) -> SMatrix<f64, D, D>;
    /// The Hessian of each component: entry `(k, m)` of element `l` is `∂_k ∂_m u_l`.
    fn hessians(&self, x: &Point<D>) -> [SMatrix<f64, D, D>; D];
}

/// The affine displacement `u(x) = M x + b` (constant strain), reproduced exactly by a scheme
/// that passes the patch test; a skew `M` is an infinitesimal rigid-body motion (zero strain).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AffineDisplacement<const D: usize> {
    /// `M`, so that `∂_k u_l = M_lk`.
    pub matrix: SMatrix<f64, D, D>,
    /// `b = u(0)`.
    pub offset: Point<D>,
}

impl<const D: usize> ExactDisplacement<D> for AffineDisplacement<D> {
    fn displacement(&self, x: &Point<D>) -> Point<D> {
        self.matrix * x + self.offset
    }
    fn gradient(&self, _: &Point<D>) -> SMatrix<f64, D, D> {
        self.matrix.transpose()
    }
    fn hessians(&self, _: &Point<D>) -> [SMatrix<f64, D, D>; D] {
        [SMatrix::zeros(); D]
    }
}

/// An exact displacement given as one expression per component, with its first and second
/// derivatives derived symbolically (`None` where an expression does not depend on a
/// coordinate).
///
/// The expressions live on the heap (`Vec`): exmex expressions are large, and `D³` of them
/// inline overflow a thread's stack.
#[derive(Debug, Clone)]
pub struct DisplacementExpression<const D: usize> {
    components: Vec<CoordinateExpression<D>>,
    /// `first[D l + k] = ∂_k u_l`.
    first: Vec<Option<CoordinateExpression<D>>>,
    /// `second[D (D l + k) + m] = ∂_m ∂_k u_l`.
    second: Vec<Option<CoordinateExpression<D>>>,
}

impl<const D: usize> DisplacementExpression<D> {
    /// Parses the `D` component expressions and differentiates each twice.
    ///
    /// # Errors
    /// As [`CoordinateExpression::parse`] and [`CoordinateExpression::partial`].
    ///
    /// # Panics
    /// If `texts` does not hold `D` expressions (the set-up checks the count and names the key).
    #[track_caller]
    pub fn parse(texts: &[String]) -> Result<Self, ExpressionError> {
        assert_eq!(texts.len(), D, "{D} displacement components");
        let components = texts
            .iter()
            .map(|t| CoordinateExpression::parse(t))
            .collect::<Result<Vec<_>, _>>()?;
        let mut first = Vec::with_capacity(D * D);
        let mut second = Vec::with_capacity(D * D * D);
        for u_l in &components {
            for k in 0..D {
                let derivative = u_l.partial(k)?;
                for m in 0..D {
                    second.push(match &derivative {
                        Some(d) => d.partial(m)?,
                        None => None,
                    });
                }
                first.push(derivative);
            }
        }
        Ok(DisplacementExpression {
            components,
            first,
            second,
        })
    }
}

fn evaluated<const D: usize>(expression: &Option<CoordinateExpression<D>>, x: &Point<D>) -> f64 {
    expression.as_ref().map_or(0.0, |e| e.evaluate(x))
}

impl<const D: usize> ExactDisplacement<D> for DisplacementExpression<D> {
    fn displacement(&self, x: &Point<D>) -> Point<D> {
        Point::from_fn(|l, _| self.components[l].evaluate(x))
    }
    fn gradient(&self, x: &Point<D>) -> SMatrix<f64, D, D> {
        SMatrix::from_fn(|k, l| evaluated(&self.first[D * l + k], x))
    }
    fn hessians(&self, x: &Point<D>) -> [SMatrix<f64, D, D>; D] {
        std::array::from_fn(|l| {
            SMatrix::from_fn(|k, m| evaluated(&self.second[D * (D * l + k) + m], x))
        })
    }
}

/// A half-space predicate `expression OP threshold` with `OP ∈ {<, <=, >, >=}`, e.g. `y >= 0.5`:
/// how case files name a part of the boundary.
#[derive(Debug, Clone)]
pub struct Predicate<const D: usize> {
    left: CoordinateExpression<D>,
    comparison: Comparison,
    right: CoordinateExpression<D>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Comparison {
    Less,
    LessOrEqual,
    Greater,
    GreaterOrEqual,
}

impl<const D: usize> Predicate<D> {
    /// Parses `left OP right` where both sides are coordinate expressions.
    ///
    /// # Errors
    /// [`ExpressionError`] if there is no single comparison or a side does not parse.
    pub fn parse(text: &str) -> Result<Self, ExpressionError> {
        let operators = [
            ("<=", Comparison::LessOrEqual),
            (">=", Comparison::GreaterOrEqual),
            ("<", Comparison::Less),
            (">", Comparison::Greater),
        ];
        let (position, symbol, comparison) = operators
            .iter()
            .find_map(|(symbol, c)| text.find(symbol).map(|p| (p, *symbol, *c)))
            .ok_or_else(|| ExpressionError::NoComparison {
                text: text.to_string(),
            })?;
        let (left, right) = (&text[..position], &text[position + symbol.len()..]);
        if right.contains(['<', '>']) {
            return Err(ExpressionError::SeveralComparisons {
                text: text.to_string(),
            });
        }
        Ok(Predicate {
            left: CoordinateExpression::parse(left.trim())?,
            comparison,
            right: CoordinateExpression::parse(right.trim())?,
        })
    }

    /// Whether `x` satisfies the predicate.
    pub fn holds(&self, x: &Point<D>) -> bool {
        let (l, r) = (self.left.evaluate(x), self.right.evaluate(x));
        match self.comparison {
            Comparison::Less => l < r,
            Comparison::LessOrEqual => l <= r,
            Comparison::Greater => l > r,
            Comparison::GreaterOrEqual => l >= r,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A second derivative of a two-line expression (the cracked square's manufactured
    /// solution) needs more stack than a 2 MiB thread has; it is computed on a thread of its
    /// own, so it succeeds on a caller with a small stack.
    #[test]
    fn deep_derivatives_do_not_depend_on_the_callers_stack() {
        let text = "x + (1 + (y - 0.5)/sqrt((y - 0.5)^2)) * (0.6 - x + sqrt((0.6 - x)^2))^4";
        let parsed = std::thread::Builder::new()
            .stack_size(1 << 20)
            .spawn(move || {
                ExpressionSolution::<2>::parse(text)
                    .map(|s| s.laplacian(&Point::<2>::new(0.3, 0.7)))
            })
            .unwrap()
            .join()
            .unwrap();
        // u = x + 2 (2 (0.6 − x))⁴ above the crack: Δu = 2 · 16 · 12 (0.6 − x)².
        let expected = 2.0 * 16.0 * 12.0 * 0.3f64.powi(2);
        assert!((parsed.unwrap() - expected).abs() < 1e-9 * expected);
    }

    #[test]
    fn symbolic_derivatives_match_the_closed_form() {
        let parsed = ExpressionSolution::<2>::parse("sin(4*PI*x)*sin(8*PI*y)").unwrap();
        let tau = std::f64::consts::TAU;
        let exact = SineProduct {
            wave_numbers: Point::<2>::new(2.0 * tau, 4.0 * tau),
        };
        for x in [Point::<2>::new(0.1, 0.7), Point::<2>::new(0.33, 0.05)] {
            assert!((parsed.value(&x) - exact.value(&x)).abs() < 1e-12);
            assert!((parsed.gradient(&x) - exact.gradient(&x)).norm() < 1e-10);
            assert!((parsed.laplacian(&x) - exact.laplacian(&x)).abs() < 1e-8);
        }
        let only_y = ExpressionSolution::<2>::parse("y^2").unwrap();
        assert_eq!(
            only_y.gradient(&Point::<2>::new(3.0, 2.0)),
            Point::<2>::new(0.0, 4.0)
        );
        assert_eq!(only_y.laplacian(&Point::<2>::new(3.0, 2.0)), 2.0);
    }

    /// Finite-difference check of the symbolic first and second derivatives of a displacement.
    #[test]
    fn displacement_derivatives_match_finite_differences() {
        let texts = ["sin(x)*y^2".to_string(), "exp(x*y) + y".to_string()];
        let u = DisplacementExpression::<2>::parse(&texts).unwrap();
        let x = Point::<2>::new(0.3, 0.7);
        let eps = 1e-5;
        let shifted =
            |k: usize, s: f64| x + Point::<2>::from_fn(|a, _| if a == k { s } else { 0.0 });
        let g = u.gradient(&x);
        let h = u.hessians(&x);
        for k in 0..2 {
            let du = (u.displacement(&shifted(k, eps)) - u.displacement(&shifted(k, -eps)))
                / (2.0 * eps);
            let dg = (u.gradient(&shifted(k, eps)) - u.gradient(&shifted(k, -eps))) / (2.0 * eps);
            for l in 0..2 {
                assert!((du[l] - g[(k, l)]).abs() < 1e-8, "∂_{k} u_{l}");
                for m in 0..2 {
                    // dg(m, l) = ∂_k ∂_m u_l.
                    assert!((dg[(m, l)] - h[l][(k, m)]).abs() < 1e-7, "∂_{k}∂_{m} u_{l}");
                }
            }
        }
    }

    #[test]
    fn bad_expressions_and_predicates_are_errors() {
        assert!(ExpressionSolution::<2>::parse("sin(x").is_err());
        let unknown = ExpressionSolution::<2>::parse("x + z").unwrap_err().to_string();
        assert!(unknown.contains("`z`"), "{unknown}");
        assert!(Predicate::<2>::parse("y = 0.5").is_err());
        let flux = BoundaryExpression::<2>::parse("nx*x + 2*ny").unwrap();
        let (x, n) = (Point::<2>::new(3.0, 0.0), Point::<2>::new(0.6, 0.8));
        assert!((flux.evaluate(&x, &n) - (1.8 + 1.6)).abs() < 1e-14);
        let no_z = BoundaryExpression::<2>::parse("nz").unwrap_err().to_string();
        assert!(no_z.contains("`nz`") && no_z.contains("nx, ny"), "{no_z}");
        let p = Predicate::<2>::parse("y >= 0.5").unwrap();
        assert!(p.holds(&Point::<2>::new(0.0, 0.5)) && !p.holds(&Point::<2>::new(0.0, 0.4)));
    }

    /// Numbers may carry an exponent (`1e-9`, `2.5E+3`, `.5e1`), in expressions, in their
    /// derivatives and in predicates; `E` alone stays Euler's number and `2e` is no number.
    #[test]
    fn numbers_take_an_exponent() {
        let x = Point::<2>::new(0.5, 2.0);
        let u = ExpressionSolution::<2>::parse("2.5E+3 * x + .5e1 * y^2 - 1e-9").unwrap();
        assert!((u.value(&x) - (1250.0 + 20.0 - 1e-9)).abs() < 1e-9);
        assert!((u.gradient(&x)[0] - 2500.0).abs() < 1e-9);
        assert!((u.gradient(&x)[1] - 20.0).abs() < 1e-12);
        let e = ExpressionSolution::<2>::parse("E * x").unwrap();
        assert!((e.value(&x) - std::f64::consts::E / 2.0).abs() < 1e-15);
        let near = Predicate::<2>::parse("x <= 1e-9").unwrap();
        assert!(
            near.holds(&Point::<2>::new(1e-10, 0.0)) && !near.holds(&Point::<2>::new(1e-8, 0.0))
        );
        assert!(ExpressionSolution::<2>::parse("2e * x").is_err());
    }
}
