//! Second-order forward automatic differentiation.
//!
//! A [`Dual<N, M>`] carries a value `v`, its gradient `g = ∂v/∂X` with respect to `N` independent
//! variables `X` and the Hessian `h = ∂²v/∂X²` of the first `M` of them (`M = N`: full second
//! order, [`Dual2`]; `M = 0`: gradient only, [`Dual1`]). Only the upper triangle `h[i][j]`,
//! j ≥ i, is computed ([`Dual::hessian`] mirrors it), half the work of a full square.
//! Every arithmetic operation applies the product / quotient / chain rule exactly, so an energy
//! written once with [`Real`] scalars yields the force `−g` and the consistent tangent `h`
//! without hand-derived formulas; the same generic code run with `f64` gives plain values.
//! Forces that are not gradients (friction) use the gradient part as their Jacobian.
//!
//! Chain rule of a scalar function `f(u)`: `g_f = f'(u) g_u`, `h_f = f'(u) h_u + f''(u) g_u g_uᵀ`;
//! product rule: `h_ab = a h_b + b h_a + g_a g_bᵀ + g_b g_aᵀ`.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The scalar interface shared by `f64` and [`Dual`].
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
    /// √u: f' = 1/(2√u), f'' = −1/(4 u^{3/2}).
    fn sqrt(self) -> Self {
        let r = self.val().sqrt();
        self.apply(r, 0.5 / r, -0.25 / (r * r * r))
    }
    /// 1/u: f' = −1/u², f'' = 2/u³.
    fn recip(self) -> Self {
        let r = 1.0 / self.val();
        self.apply(r, -r * r, 2.0 * r * r * r)
    }
    /// sin u: f' = cos u, f'' = −sin u.
    fn sin(self) -> Self {
        let (s, c) = self.val().sin_cos();
        self.apply(s, c, -s)
    }
    /// cos u: f' = −sin u, f'' = −cos u.
    fn cos(self) -> Self {
        let (s, c) = self.val().sin_cos();
        self.apply(c, -s, -c)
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
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn recip(self) -> Self {
        1.0 / self
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
}

/// A value with exact derivatives with respect to `N` variables: the gradient `g` and the
/// Hessian `h` of the first `M` variables (upper triangle `h[i][j]`, j ≥ i).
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

#[cfg(test)]
impl Dual2<8> {
    /// self += a b for a on inputs 0–3 and b on inputs 4–7 (a, b given in 4 inputs each): the
    /// Hessian gets the blocks b h_a, a h_b and the cross block g_a g_bᵀ only.
    pub fn add_disjoint_product(&mut self, a: &Dual2<4>, b: &Dual2<4>) {
        let (g, h) = (&mut self.g, &mut self.h);
        self.v += a.v * b.v;
        for i in 0..4 {
            g[i] += b.v * a.g[i];
            g[4 + i] += a.v * b.g[i];
            for j in i..4 {
                h[i][j] += b.v * a.h[i][j];
                h[4 + i][4 + j] += a.v * b.h[i][j];
            }
            for j in 0..4 {
                h[i][4 + j] += a.g[i] * b.g[j];
            }
        }
    }
}

impl<const N: usize, const M: usize> Real for Dual<N, M> {
    #[inline]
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
    #[inline]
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
    #[inline]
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
    /// a − b, component by component (bit-identical to a + (−b)).
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        self.v -= o.v;
        for i in 0..N {
            self.g[i] -= o.g[i];
        }
        for i in 0..M {
            for j in i..M {
                self.h[i][j] -= o.h[i][j];
            }
        }
        self
    }
}

impl<const N: usize, const M: usize> Neg for Dual<N, M> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self * -1.0
    }
}

impl<const N: usize, const M: usize> Mul for Dual<N, M> {
    type Output = Self;
    /// Product rule: `h_ab = a h_b + b h_a + g_a g_bᵀ + g_b g_aᵀ`.
    #[inline]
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
    #[inline]
    fn div(self, o: Self) -> Self {
        self * o.recip()
    }
}

impl<const N: usize, const M: usize> Add<f64> for Dual<N, M> {
    type Output = Self;
    #[inline]
    fn add(mut self, c: f64) -> Self {
        self.v += c;
        self
    }
}

impl<const N: usize, const M: usize> Sub<f64> for Dual<N, M> {
    type Output = Self;
    #[inline]
    fn sub(mut self, c: f64) -> Self {
        self.v -= c;
        self
    }
}

impl<const N: usize, const M: usize> Mul<f64> for Dual<N, M> {
    type Output = Self;
    #[inline]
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
    #[inline]
    fn div(self, c: f64) -> Self {
        self * (1.0 / c)
    }
}

/// Node coordinates as independent variables: node `k`, component `c` is variable `3k + c`.
pub fn seed_nodes<const N: usize, const M: usize>(nodes: &[[f64; 3]]) -> Vec<[Dual<N, M>; 3]> {
    nodes
        .iter()
        .enumerate()
        .map(|(k, x)| std::array::from_fn(|c| Dual::var(x[c], 3 * k + c)))
        .collect()
}

/// Node coordinates as constants (no derivatives).
pub fn constant_nodes<T: Real>(nodes: &[[f64; 3]]) -> Vec<[T; 3]> {
    nodes.iter().map(|x| x.map(T::cst)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// f(x, y) = sin(x y) / sqrt(x² + y²) + cos(x)·x, derivatives against central differences.
    #[test]
    fn trigonometric_derivatives_match_finite_differences() {
        let f =
            |x: Dual2<2>, y: Dual2<2>| (x * y).sin() * (x * x + y * y).sqrt().recip() + x.cos() * x;
        let fv = |x: f64, y: f64| (x * y).sin() / (x * x + y * y).sqrt() + x.cos() * x;
        let (x0, y0) = (0.7, -1.3);
        let j = f(Dual2::var(x0, 0), Dual2::var(y0, 1));
        let h = 1e-5;
        let gx = (fv(x0 + h, y0) - fv(x0 - h, y0)) / (2.0 * h);
        let gy = (fv(x0, y0 + h) - fv(x0, y0 - h)) / (2.0 * h);
        assert!((j.v - fv(x0, y0)).abs() < 1e-14);
        assert!((j.g[0] - gx).abs() < 1e-8 && (j.g[1] - gy).abs() < 1e-8);
        let hxy = (fv(x0 + h, y0 + h) - fv(x0 + h, y0 - h) - fv(x0 - h, y0 + h)
            + fv(x0 - h, y0 - h))
            / (4.0 * h * h);
        let hxx = (fv(x0 + h, y0) - 2.0 * fv(x0, y0) + fv(x0 - h, y0)) / (h * h);
        let hess = j.hessian();
        assert!((hess[0][1] - hxy).abs() < 1e-5 && (hess[1][0] - hxy).abs() < 1e-5);
        assert!((hess[0][0] - hxx).abs() < 1e-4);
    }

    #[test]
    fn disjoint_product_equals_the_general_product() {
        let a = Dual2::<4>::var(0.3, 1).sin() * Dual2::var(1.2, 3);
        let b = Dual2::<4>::var(-0.7, 0).cos() * Dual2::var(0.4, 2).sqrt();
        let embed = |d: &Dual2<4>, offset: usize| {
            let mut out = Dual2::<8>::cst(d.v);
            for i in 0..4 {
                out.g[offset + i] = d.g[i];
                for j in i..4 {
                    out.h[offset + i][offset + j] = d.h[i][j];
                }
            }
            out
        };
        let general = embed(&a, 0) * embed(&b, 4);
        let mut disjoint = Dual2::<8>::cst(0.0);
        disjoint.add_disjoint_product(&a, &b);
        assert_eq!(disjoint, general);
    }
}
