//! Quadrature rules: Gauss-Legendre on `[0, 1]` and symmetric rules on the reference triangle.
//!
//! Triangle points are given by their barycentric coordinates `(l0, l1, l2)`, weights sum to 1, so that
//! `int_T f dS ~ A_T sum_q w_q f(x(l_q))` for a flat triangle of area `A_T`.

/// A Gauss-Legendre rule on `[0, 1]`: nodes and weights (summing to 1), exact for polynomials of
/// degree `2 n - 1`.
#[derive(Clone, Debug)]
pub struct GaussLegendre {
    /// Nodes in `(0, 1)`, ascending.
    pub nodes: Vec<f64>,
    /// Weights, summing to 1.
    pub weights: Vec<f64>,
}

impl GaussLegendre {
    /// The `n`-point rule (`n >= 1`), nodes by Newton iteration on the Legendre recurrence
    /// (Abramowitz and Stegun 25.4.29), mapped from `[-1, 1]` to `[0, 1]`.
    pub fn new(n: usize) -> Self {
        let n = n.max(1);
        let mut nodes = vec![0.0; n];
        let mut weights = vec![0.0; n];
        for i in 0..n.div_ceil(2) {
            // Initial guess (Tricomi), then Newton on P_n.
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (p, d) = legendre(n, x);
                dp = d;
                let dx = p / d;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            let (_, d) = legendre(n, x);
            if d != 0.0 {
                dp = d;
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            // x is in descending order on [-1, 1]; map t = (1 - x)/2 ascending, weight w/2 on [0, 1].
            nodes[i] = 0.5 * (1.0 - x);
            nodes[n - 1 - i] = 0.5 * (1.0 + x);
            weights[i] = 0.5 * w;
            weights[n - 1 - i] = 0.5 * w;
        }
        Self { nodes, weights }
    }
}

/// Legendre polynomial `P_n(x)` and its derivative by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let mut p0 = 1.0;
    let mut p1 = x;
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let d = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

/// A symmetric quadrature rule on the reference triangle: barycentric points and weights summing to 1.
#[derive(Clone, Debug)]
pub struct TriangleRule {
    /// Barycentric coordinates of the points.
    pub points: Vec<[f64; 3]>,
    /// Weights (fractions of the triangle area), summing to 1.
    pub weights: Vec<f64>,
    /// Polynomial degree integrated exactly.
    pub degree: u32,
}

impl TriangleRule {
    /// Radon's 7-point rule (Stroud T2:5-1; Dunavant 1985 degree 5), exact for polynomials of degree 5.
    pub fn radon7() -> Self {
        let s15 = 15f64.sqrt();
        let a1 = (6.0 - s15) / 21.0;
        let a2 = (6.0 + s15) / 21.0;
        let w1 = (155.0 - s15) / 1200.0;
        let w2 = (155.0 + s15) / 1200.0;
        let b1 = 1.0 - 2.0 * a1;
        let b2 = 1.0 - 2.0 * a2;
        let third = 1.0 / 3.0;
        Self {
            points: vec![
                [third, third, third],
                [b1, a1, a1],
                [a1, b1, a1],
                [a1, a1, b1],
                [b2, a2, a2],
                [a2, b2, a2],
                [a2, a2, b2],
            ],
            weights: vec![0.225, w1, w1, w1, w2, w2, w2],
            degree: 5,
        }
    }

    /// A collapsed (Duffy) product rule with `n` Gauss-Legendre points per direction on the square,
    /// mapped by `l1 = s (1 - t)`, `l2 = s t` with Jacobian `2 s`: exact for polynomials of degree `2 n - 2`.
    pub fn collapsed(n: usize) -> Self {
        let g = GaussLegendre::new(n);
        let mut points = Vec::with_capacity(n * n);
        let mut weights = Vec::with_capacity(n * n);
        for (&s, &ws) in g.nodes.iter().zip(&g.weights) {
            for (&t, &wt) in g.nodes.iter().zip(&g.weights) {
                let l1 = s * (1.0 - t);
                let l2 = s * t;
                points.push([1.0 - l1 - l2, l1, l2]);
                weights.push(2.0 * s * ws * wt);
            }
        }
        Self {
            points,
            weights,
            degree: (2 * n - 2) as u32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact integral of `l1^a l2^b` over the reference triangle divided by its area:
    /// `2 a! b!/(a + b + 2)!`.
    fn monomial(a: u32, b: u32) -> f64 {
        let f = |k: u32| (1..=k).map(f64::from).product::<f64>();
        2.0 * f(a) * f(b) / f(a + b + 2)
    }

    #[test]
    fn gauss_legendre_is_exact_to_degree_2n_minus_1() {
        for n in 1..=20 {
            let g = GaussLegendre::new(n);
            for k in 0..(2 * n) {
                let q: f64 = g
                    .nodes
                    .iter()
                    .zip(&g.weights)
                    .map(|(x, w)| w * x.powi(k as i32))
                    .sum();
                assert!((q - 1.0 / (k as f64 + 1.0)).abs() < 1e-14, "n {n} k {k}");
            }
        }
    }

    #[test]
    fn triangle_rules_are_exact_to_their_degree() {
        for rule in [
            TriangleRule::radon7(),
            TriangleRule::collapsed(3),
            TriangleRule::collapsed(8),
        ] {
            for a in 0..=rule.degree {
                for b in 0..=(rule.degree - a) {
                    let q: f64 = rule
                        .points
                        .iter()
                        .zip(&rule.weights)
                        .map(|(p, w)| w * p[1].powi(a as i32) * p[2].powi(b as i32))
                        .sum();
                    assert!(
                        (q - monomial(a, b)).abs() < 1e-14,
                        "deg {} a {a} b {b}",
                        rule.degree
                    );
                }
            }
        }
    }
}
