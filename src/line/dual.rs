//! Second-order forward automatic differentiation for the contact kernels.
//!
//! A [`Dual2<N>`] carries a value `v`, its gradient `g = ∂v/∂X` and Hessian `h = ∂²v/∂X²` with
//! respect to `N` independent variables `X` (for a segment pair: the 12 node coordinates).
//! Every arithmetic operation applies the product / quotient / chain rule exactly, so an energy
//! written once with [`Real`] scalars yields the force `−g` and the consistent tangent `h`
//! without hand-derived formulas; the same generic code run with `f64` gives plain values.
//! Friction forces (not a gradient) use the gradient part as the Jacobian.
//!
//! Chain rule of a scalar function `f(u)`: `g_f = f'(u) g_u`, `h_f = f'(u) h_u + f''(u) g_u g_uᵀ`.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The scalar interface shared by `f64` and [`Dual2`].
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant (zero derivatives).
    fn cst(v: f64) -> Self;
    /// The value, without derivatives.
    fn val(&self) -> f64;
    /// `f(self)` given `f(u)`, `f'(u)`, `f''(u)` at `u = self.val()`.
    fn apply(self, f: f64, df: f64, d2f: f64) -> Self;
    fn sqrt(self) -> Self {
        let r = self.val().sqrt();
        self.apply(r, 0.5 / r, -0.25 / (r * r * r))
    }
}

impl Real for f64 {
    fn cst(v: f64) -> Self {
        v
    }
    fn val(&self) -> f64 {
        *self
    }
    fn apply(self, f: f64, _df: f64, _d2f: f64) -> Self {
        f
    }
}

/// A value with exact derivatives with respect to `N` variables: the gradient `g` and the
/// Hessian `h` of the first `M` variables (`M = N`: full second order, `M = 0`: gradient only).
/// Only the upper triangle `h[i][j]`, j ≥ i, is computed; [`Dual::hessian`] mirrors it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize, const M: usize> {
    pub v: f64,
    pub g: [f64; N],
    pub h: [[f64; M]; M],
}

/// Value, gradient and Hessian (energies → force and tangent).
pub type Dual2<const N: usize> = Dual<N, N>;
/// Value and gradient only (forces that are not gradients → their Jacobian).
pub type Dual1<const N: usize> = Dual<N, 0>;

impl<const N: usize, const M: usize> Dual<N, M> {
    /// The full symmetric Hessian.
    pub fn hessian(&self) -> [[f64; M]; M] {
        std::array::from_fn(|i| std::array::from_fn(|j| self.h[i.min(j)][i.max(j)]))
    }

    /// The independent variable number `i` with value `v`.
    pub fn var(v: f64, i: usize) -> Self {
        let mut d = Self::cst(v);
        d.g[i] = 1.0;
        d
    }
}

impl<const N: usize, const M: usize> Real for Dual<N, M> {
    fn cst(v: f64) -> Self {
        Dual {
            v,
            g: [0.0; N],
            h: [[0.0; M]; M],
        }
    }
    fn val(&self) -> f64 {
        self.v
    }
    fn apply(self, f: f64, df: f64, d2f: f64) -> Self {
        let mut r = Self::cst(f);
        for i in 0..N {
            r.g[i] = df * self.g[i];
        }
        for i in 0..M {
            let gi = d2f * self.g[i];
            for j in i..M {
                r.h[i][j] = df * self.h[i][j] + gi * self.g[j];
            }
        }
        r
    }
}

impl<const N: usize, const M: usize> Add for Dual<N, M> {
    type Output = Self;
    fn add(mut self, o: Self) -> Self {
        self.v += o.v;
        for i in 0..N {
            self.g[i] += o.g[i];
        }
        for i in 0..M {
            for j in i..M {
                self.h[i][j] += o.h[i][j];
            }
        }
        self
    }
}

impl<const N: usize, const M: usize> Sub for Dual<N, M> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        self + (-o)
    }
}

impl<const N: usize, const M: usize> Neg for Dual<N, M> {
    type Output = Self;
    fn neg(self) -> Self {
        self * -1.0
    }
}

impl<const N: usize, const M: usize> Mul for Dual<N, M> {
    type Output = Self;
    /// Product rule: `h_ab = a h_b + b h_a + g_a g_bᵀ + g_b g_aᵀ`.
    fn mul(self, o: Self) -> Self {
        let mut r = Self::cst(self.v * o.v);
        for i in 0..N {
            r.g[i] = self.v * o.g[i] + o.v * self.g[i];
        }
        for i in 0..M {
            for j in i..M {
                r.h[i][j] = self.v * o.h[i][j]
                    + o.v * self.h[i][j]
                    + self.g[i] * o.g[j]
                    + o.g[i] * self.g[j];
            }
        }
        r
    }
}

impl<const N: usize, const M: usize> Div for Dual<N, M> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.v;
        self * o.apply(inv, -inv * inv, 2.0 * inv * inv * inv)
    }
}

impl<const N: usize, const M: usize> Add<f64> for Dual<N, M> {
    type Output = Self;
    fn add(mut self, c: f64) -> Self {
        self.v += c;
        self
    }
}

impl<const N: usize, const M: usize> Sub<f64> for Dual<N, M> {
    type Output = Self;
    fn sub(mut self, c: f64) -> Self {
        self.v -= c;
        self
    }
}

impl<const N: usize, const M: usize> Mul<f64> for Dual<N, M> {
    type Output = Self;
    fn mul(mut self, c: f64) -> Self {
        self.v *= c;
        for i in 0..N {
            self.g[i] *= c;
        }
        for i in 0..M {
            for j in i..M {
                self.h[i][j] *= c;
            }
        }
        self
    }
}

impl<const N: usize, const M: usize> Div<f64> for Dual<N, M> {
    type Output = Self;
    fn div(self, c: f64) -> Self {
        self * (1.0 / c)
    }
}

/// A 3-vector of [`Real`] scalars.
pub type Vec3<T> = [T; 3];

pub fn add<T: Real>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub fn sub<T: Real>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub fn scale<T: Real>(a: Vec3<T>, s: T) -> Vec3<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub fn dot<T: Real>(a: Vec3<T>, b: Vec3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
/// `(1 − s) x0 + s x1`: the point at parameter `s` of the segment `x0 → x1`.
pub fn lerp<T: Real>(x0: Vec3<T>, x1: Vec3<T>, s: T) -> Vec3<T> {
    add(x0, scale(sub(x1, x0), s))
}
/// Plain-value copy of a vector.
pub fn values<T: Real>(a: Vec3<T>) -> [f64; 3] {
    [a[0].val(), a[1].val(), a[2].val()]
}

/// Node coordinates as independent variables: node `k`, component `c` is variable `3k + c`.
pub fn seed_nodes<const N: usize, const M: usize>(nodes: &[[f64; 3]]) -> Vec<Vec3<Dual<N, M>>> {
    nodes
        .iter()
        .enumerate()
        .map(|(k, x)| std::array::from_fn(|c| Dual::var(x[c], 3 * k + c)))
        .collect()
}

/// Node coordinates as constants (no derivatives).
pub fn constant_nodes<T: Real>(nodes: &[[f64; 3]]) -> Vec<Vec3<T>> {
    nodes.iter().map(|x| x.map(T::cst)).collect()
}

/// Largest rule kept by [`gauss_rule`].
const CACHED_RULES: usize = 32;

/// The `n`-point Gauss–Legendre rule on [0, 1], computed once per `n` (n ≤ 32 are cached; the
/// contact kernels ask for one at every pair evaluation).
pub fn gauss_rule(n: usize) -> std::borrow::Cow<'static, [(f64, f64)]> {
    static RULES: [std::sync::OnceLock<Vec<(f64, f64)>>; CACHED_RULES + 1] =
        [const { std::sync::OnceLock::new() }; CACHED_RULES + 1];
    match RULES.get(n) {
        Some(cell) => std::borrow::Cow::Borrowed(cell.get_or_init(|| gauss_legendre(n))),
        None => std::borrow::Cow::Owned(gauss_legendre(n)),
    }
}

/// Gauss–Legendre rule with `n` points on [0, 1]: (abscissa, weight), weights summing to 1.
/// Nodes are the roots of the Legendre polynomial P_n, found by Newton's method.
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut rule = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            // Recurrence (k+1) P_{k+1} = (2k+1) x P_k − k P_{k−1}.
            let (mut p0, mut p1) = (1.0, x);
            for k in 1..n {
                let p2 = ((2 * k + 1) as f64 * x * p1 - k as f64 * p0) / (k + 1) as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 { 1.0 } else { p1 };
            let pn1 = if n <= 1 { 1.0 } else { p0 };
            dp = n as f64 * (x * pn - pn1) / (x * x - 1.0);
            let dx = pn / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        rule.push((0.5 * (1.0 - x), 0.5 * w));
    }
    rule.sort_by(|a, b| a.0.total_cmp(&b.0));
    rule
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in 1..=20 {
            let rule = gauss_legendre(n);
            for p in 0..(2 * n) {
                let q: f64 = rule.iter().map(|(x, w)| w * x.powi(p as i32)).sum();
                assert!(
                    (q - 1.0 / (p as f64 + 1.0)).abs() < 1e-13,
                    "n={n} p={p} q={q}"
                );
            }
        }
    }

    #[test]
    fn dual_derivatives_match_analytic() {
        // f(x, y) = sqrt(x² y) / (x + y) at (1.3, 0.7)
        let (x, y) = (Dual2::<2>::var(1.3, 0), Dual2::<2>::var(0.7, 1));
        let f = (x * x * y).sqrt() / (x + y);
        let fv = |x: f64, y: f64| (x * x * y).sqrt() / (x + y);
        let e = 1e-4;
        let gx = (fv(1.3 + e, 0.7) - fv(1.3 - e, 0.7)) / (2.0 * e);
        let gy = (fv(1.3, 0.7 + e) - fv(1.3, 0.7 - e)) / (2.0 * e);
        let hxy = (fv(1.3 + e, 0.7 + e) - fv(1.3 + e, 0.7 - e) - fv(1.3 - e, 0.7 + e)
            + fv(1.3 - e, 0.7 - e))
            / (4.0 * e * e);
        assert!((f.v - fv(1.3, 0.7)).abs() < 1e-14);
        assert!((f.g[0] - gx).abs() < 1e-7 && (f.g[1] - gy).abs() < 1e-7);
        let h = f.hessian();
        assert!((h[0][1] - hxy).abs() < 1e-6 && (h[1][0] - hxy).abs() < 1e-6);
    }
}
