"""Reference solutions of the inextensible Euler-Bernoulli elastica, computed two independent ways.

Cantilever clamped at s = 0, dead transverse tip load F (fixed direction +y) at s = L.
theta(s) is the slope angle from the undeformed axis x, s normalised by L, alpha = F L^2 / EI.
Moment balance about the section at s: EI theta' = F (x_tip - x(s)), so

    theta'' = -alpha cos(theta),  theta(0) = 0,  theta'(1) = 0,
    x' = cos(theta),  y' = sin(theta).

1. scipy.integrate.solve_bvp on (theta, theta', x, y) with tol 1e-10 (continuation in alpha).
2. The elliptic-integral (quadrature) solution: with theta0 the tip angle, theta'^2 =
   2 alpha (sin theta0 - sin theta), so with u = sqrt(sin theta0 - sin theta)
       sqrt(alpha) = int_0^sqrt(sin theta0) sqrt(2) du / cos(theta),
       y_tip       = (1/sqrt(alpha)) int_0^sqrt(sin theta0) sqrt(2) sin(theta) du / cos(theta),
       x_tip       = sqrt(2 sin theta0 / alpha),
   theta0 found by brentq.

Three-point bending (span L, pinned + frictionless roller, central load F, beam of length L whose
roller end slides): by symmetry each half is a cantilever of length L/2 clamped at mid-span
(slope 0) and loaded at the support by the reaction F/2, perpendicular to the original axis
(frictionless roller). So alpha_half = (F/2)(L/2)^2/EI = F L^2/(8 EI), centre deflection
delta = (L/2) y_tip(alpha_half), roller travel = L (1 - x_tip(alpha_half)).

Run: python3 validation/reference/elastica.py   (needs numpy, scipy)
"""

import warnings

import numpy as np
from scipy.integrate import quad, solve_bvp
from scipy.optimize import brentq


def cantilever_bvp(alpha):
    s = np.linspace(0.0, 1.0, 2001)
    guess = np.zeros((4, s.size))
    guess[2] = s

    def bc(za, zb):
        return np.array([za[0], zb[1], za[2], za[3]])

    # Continuation in alpha from a small load for robustness.
    sol = None
    for a in np.linspace(min(alpha, 0.5), alpha, 8):
        alpha_step = a

        def rhs_a(s, z, a=alpha_step):
            th, k, x, y = z
            return np.vstack([k, -a * np.cos(th), np.cos(th), np.sin(th)])

        sol = solve_bvp(rhs_a, bc, s, guess, tol=1e-10, max_nodes=1000000, bc_tol=1e-13)
        assert sol.status == 0, sol.message
        s, guess = sol.x, sol.y
    th, k, x, y = sol.sol(1.0)
    return y, 1.0 - x, th


def cantilever_quadrature(alpha):
    def integrals(theta0):
        s0 = np.sin(theta0)
        um = np.sqrt(s0)

        def cos_th(u):
            return np.sqrt(1.0 - (s0 - u * u) ** 2)

        length = quad(lambda u: np.sqrt(2.0) / cos_th(u), 0.0, um, epsabs=1e-15, epsrel=1e-14, limit=500)[0]
        height = quad(lambda u: np.sqrt(2.0) * (s0 - u * u) / cos_th(u), 0.0, um, epsabs=1e-15, epsrel=1e-14, limit=500)[0]
        return length, height

    theta0 = brentq(lambda t: integrals(t)[0] - np.sqrt(alpha), 1e-9, np.pi / 2 - 1e-9, xtol=1e-15, rtol=1e-15)
    length, height = integrals(theta0)
    y = height / np.sqrt(alpha)
    x = np.sqrt(2.0 * np.sin(theta0) / alpha)
    return y, 1.0 - x, theta0


def three_point(deflection_ratio):
    """Force F L^2/EI, roller travel / L and support slope for a centre deflection delta/L."""
    a = brentq(lambda a: 0.5 * cantilever_quadrature(a)[0] - deflection_ratio, 1e-6, 200.0, xtol=1e-15, rtol=1e-15)
    y, short, th = cantilever_quadrature(a)
    return 8.0 * a, short, th


if __name__ == "__main__":
    # brentq probes tip angles near pi/2, where the quadrature is (harmlessly) stiff.
    warnings.simplefilter("ignore")
    np.seterr(divide="ignore")
    print("cantilever: alpha, delta_y/L, delta_x/L, tip angle (rad) -- bvp | quadrature | max diff")
    for alpha in [1.0, 2.0, 3.0, 5.0, 10.0]:
        b = cantilever_bvp(alpha)
        q = cantilever_quadrature(alpha)
        diff = max(abs(u - v) for u, v in zip(b, q))
        print(f"{alpha:5.1f}  {q[0]:.12f}  {q[1]:.12f}  {q[2]:.12f}   (bvp {b[0]:.12f} {b[1]:.12f} {b[2]:.12f})  diff {diff:.1e}")
    print("three-point: delta/L, F L^2/EI, roller travel/L, support angle (rad), linear 48 delta/L")
    for d in [0.05, 0.1, 0.2, 0.3]:
        f, short, th = three_point(d)
        print(f"{d:5.2f}  {f:.12f}  {short:.12f}  {th:.12f}  {48 * d:.3f}")
