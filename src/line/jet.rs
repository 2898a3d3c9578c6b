//! Second-order forward-mode dual numbers ("jets"): a value with its exact gradient and Hessian
//! with respect to N inputs. The beam's joint energy is written once as a scalar function and the
//! jets carry its first and second derivatives through the arithmetic exactly (chain rule at every
//! operation, no finite differences), giving the consistent tangent of the unified deformation
//! angle without hand-derived rotation Hessians.

use std::ops::{Add, Mul, Neg, Sub};

/// f with ∇f (N) and ∇²f (N×N, symmetric, stored full).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet<const N: usize> {
    pub v: f64,
    pub g: [f64; N],
    pub h: [[f64; N]; N],
}

impl<const N: usize> Jet<N> {
    /// A constant: zero derivatives.
    pub fn constant(v: f64) -> Self {
        Jet {
            v,
            g: [0.0; N],
            h: [[0.0; N]; N],
        }
    }

    /// The input variable number `i` with value `v`.
    pub fn variable(v: f64, i: usize) -> Self {
        let mut j = Self::constant(v);
        j.g[i] = 1.0;
        j
    }

    /// Re-expresses a jet in M inputs as one in N ≥ M inputs, its inputs at `offset..offset+M`.
    pub fn embed<const M: usize>(j: &Jet<M>, offset: usize) -> Self {
        let mut out = Self::constant(j.v);
        for a in 0..M {
            out.g[offset + a] = j.g[a];
            for b in 0..M {
                out.h[offset + a][offset + b] = j.h[a][b];
            }
        }
        out
    }

    /// Applies a scalar function φ given φ(v), φ'(v), φ''(v):
    /// ∇φ(f) = φ' ∇f, ∇²φ(f) = φ' ∇²f + φ'' ∇f ∇fᵀ.
    pub fn map(&self, f0: f64, f1: f64, f2: f64) -> Self {
        let mut out = Self::constant(f0);
        for a in 0..N {
            out.g[a] = f1 * self.g[a];
            for b in 0..N {
                out.h[a][b] = f1 * self.h[a][b] + f2 * self.g[a] * self.g[b];
            }
        }
        out
    }

    pub fn sqrt(&self) -> Self {
        let s = self.v.sqrt();
        self.map(s, 0.5 / s, -0.25 / (s * self.v))
    }

    pub fn recip(&self) -> Self {
        let r = 1.0 / self.v;
        self.map(r, -r * r, 2.0 * r * r * r)
    }

    pub fn sin(&self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.map(s, c, -s)
    }

    pub fn cos(&self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.map(c, -s, -c)
    }

    pub fn scale(&self, k: f64) -> Self {
        let mut out = *self;
        out.v *= k;
        for a in 0..N {
            out.g[a] *= k;
            for b in 0..N {
                out.h[a][b] *= k;
            }
        }
        out
    }

    /// The product of a jet in the first four of eight inputs and one in the last four: the
    /// Hessian has the blocks a·H_b, b·H_a and the cross terms ∇a ∇bᵀ only.
    pub fn disjoint_product(a: &Jet<4>, b: &Jet<4>) -> Jet<8> {
        let mut out = Jet::<8>::constant(0.0);
        out.add_disjoint_product(a, b);
        out
    }

    /// self += a b for a on inputs 0–3 and b on inputs 4–7 (see `disjoint_product`).
    pub fn add_disjoint_product(&mut self, a: &Jet<4>, b: &Jet<4>) {
        let (g, h) = (&mut self.g, &mut self.h);
        self.v += a.v * b.v;
        for i in 0..4 {
            g[i] += b.v * a.g[i];
            g[4 + i] += a.v * b.g[i];
            for j in 0..4 {
                h[i][j] += b.v * a.h[i][j];
                h[4 + i][4 + j] += a.v * b.h[i][j];
                let cross = a.g[i] * b.g[j];
                h[i][4 + j] += cross;
                h[4 + j][i] += cross;
            }
        }
    }

    pub fn add_const(&self, k: f64) -> Self {
        let mut out = *self;
        out.v += k;
        out
    }
}

impl<const N: usize> std::ops::AddAssign<&Jet<N>> for Jet<N> {
    fn add_assign(&mut self, o: &Jet<N>) {
        self.v += o.v;
        for a in 0..N {
            self.g[a] += o.g[a];
            for b in 0..N {
                self.h[a][b] += o.h[a][b];
            }
        }
    }
}

impl<const N: usize> Add for Jet<N> {
    type Output = Self;
    fn add(mut self, o: Self) -> Self {
        self += &o;
        self
    }
}

impl<const N: usize> Sub for Jet<N> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        self + (-o)
    }
}

impl<const N: usize> Neg for Jet<N> {
    type Output = Self;
    fn neg(self) -> Self {
        self.scale(-1.0)
    }
}

impl<const N: usize> Mul for Jet<N> {
    type Output = Self;
    /// (fg)'' = f g'' + g f'' + f'g'ᵀ + g'f'ᵀ.
    fn mul(self, o: Self) -> Self {
        let mut out = Self::constant(self.v * o.v);
        for a in 0..N {
            out.g[a] = self.v * o.g[a] + o.v * self.g[a];
            for b in 0..N {
                out.h[a][b] = self.v * o.h[a][b]
                    + o.v * self.h[a][b]
                    + self.g[a] * o.g[b]
                    + o.g[a] * self.g[b];
            }
        }
        out
    }
}

/// A 3-vector of jets with the few operations the frames need.
#[derive(Clone, Copy, Debug)]
pub struct Vec3<const N: usize>(pub [Jet<N>; 3]);

impl<const N: usize> Vec3<N> {
    pub fn constant(v: [f64; 3]) -> Self {
        Vec3(v.map(Jet::constant))
    }
    pub fn dot(&self, o: &Self) -> Jet<N> {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    pub fn cross(&self, o: &Self) -> Self {
        let (a, b) = (&self.0, &o.0);
        Vec3([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    pub fn scale(&self, k: &Jet<N>) -> Self {
        Vec3(self.0.map(|c| c * *k))
    }
    /// self × v for a constant vector v.
    pub fn cross_const(&self, v: [f64; 3]) -> Self {
        let a = &self.0;
        Vec3([
            a[1].scale(v[2]) - a[2].scale(v[1]),
            a[2].scale(v[0]) - a[0].scale(v[2]),
            a[0].scale(v[1]) - a[1].scale(v[0]),
        ])
    }
    /// self · v for a constant vector v.
    pub fn dot_const(&self, v: [f64; 3]) -> Jet<N> {
        self.0[0].scale(v[0]) + self.0[1].scale(v[1]) + self.0[2].scale(v[2])
    }
    pub fn add(&self, o: &Self) -> Self {
        Vec3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
    pub fn sub(&self, o: &Self) -> Self {
        Vec3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
    pub fn embed<const M: usize>(v: &Vec3<M>, offset: usize) -> Self {
        Vec3(v.0.map(|c| Jet::embed(&c, offset)))
    }
    pub fn value(&self) -> [f64; 3] {
        self.0.map(|c| c.v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(x, y) = sin(x y) / sqrt(x² + y²) + cos(x)·x, derivatives against central differences.
    #[test]
    fn disjoint_product_equals_the_general_product() {
        let a = Jet::<4>::variable(0.3, 1).sin() * Jet::variable(1.2, 3);
        let b = Jet::<4>::variable(-0.7, 0).cos() * Jet::variable(0.4, 2).sqrt();
        let general = Jet::<8>::embed(&a, 0) * Jet::<8>::embed(&b, 4);
        assert_eq!(Jet::<8>::disjoint_product(&a, &b), general);
    }

    #[test]
    fn jet_derivatives_match_finite_differences() {
        let f = |x: Jet<2>, y: Jet<2>| (x * y).sin() * (x * x + y * y).sqrt().recip() + x.cos() * x;
        let fv = |x: f64, y: f64| (x * y).sin() / (x * x + y * y).sqrt() + x.cos() * x;
        let (x0, y0) = (0.7, -1.3);
        let j = f(Jet::variable(x0, 0), Jet::variable(y0, 1));
        let h = 1e-5;
        let gx = (fv(x0 + h, y0) - fv(x0 - h, y0)) / (2.0 * h);
        let gy = (fv(x0, y0 + h) - fv(x0, y0 - h)) / (2.0 * h);
        assert!((j.v - fv(x0, y0)).abs() < 1e-14);
        assert!((j.g[0] - gx).abs() < 1e-8 && (j.g[1] - gy).abs() < 1e-8);
        let hxy = (fv(x0 + h, y0 + h) - fv(x0 + h, y0 - h) - fv(x0 - h, y0 + h)
            + fv(x0 - h, y0 - h))
            / (4.0 * h * h);
        let hxx = (fv(x0 + h, y0) - 2.0 * fv(x0, y0) + fv(x0 - h, y0)) / (h * h);
        assert!((j.h[0][1] - hxy).abs() < 1e-5 && (j.h[1][0] - hxy).abs() < 1e-5);
        assert!((j.h[0][0] - hxx).abs() < 1e-4);
    }
}
