//! Gauss–Legendre quadrature on [0, 1].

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
}
