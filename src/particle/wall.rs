//! Rigid plane walls against spheres: the granular normal law of sphere–sphere contact
//! ([`crate::particle::granular`]) with the wall as a partner of infinite radius and mass, as
//! LAMMPS `fix wall/gran` (`hooke`/`hertz` with `history` styles, `fix_wall_gran.cpp`,
//! <https://docs.lammps.org/fix_wall_gran.html>) evaluates it:
//! - the wall through `point` with unit `normal` n̂ pointing into the free side; the centre
//!   distance d = (x − point)·n̂ and the overlap δ = R − d (contact while δ > 0);
//! - effective radius R* = R (R_wall → ∞) and effective mass m* = m;
//! - F_n = h (k_n δ − m* γ_n v_n) n̂, h = 1 (Hooke, k_n in N/m) or √(δ R) (Hertz, k_n in Pa),
//!   v_n = (v − v_wall)·n̂ the sphere's normal velocity relative to the wall (a wall translates
//!   rigidly at `velocity`, as a moving region of `fix wall/gran/region` does,
//!   `fix_wall_gran_region.cpp`; a quasi-static study moves it between equilibria at rest),
//!   clipped at ≥ 0 with `limit_damping`;
//! - elastic energy ψ(δ) = ½ k_n δ² (Hooke) or (2/5) k_n √R δ^{5/2} (Hertz), so that
//!   F_n = dψ/dδ, and normal stiffness dF_n/dδ = k_n or (3/2) k_n √(R δ).
//!
//! The walls are frictionless (no tangential history, no torque) and carry no cohesion: a platen
//! only pushes. LAMMPS uses the same k_n for the wall as for sphere pairs (not the stiffer
//! E* of a sphere on a rigid half-space), and so does this kernel.

use super::granular::{ContactLaw, NormalSpring};
use crate::math::vector::{dot, scale, Vec3};

/// A rigid plane wall: `point` on the plane, unit `normal` into the free side, the normal law
/// of its contacts (the spheres' `[particle.contact]` law) and its translation velocity (m/s:
/// each velocity-Verlet step moves `point` by Δt `velocity` before the forces are evaluated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    pub point: Vec3,
    pub normal: Vec3,
    pub law: ContactLaw,
    pub velocity: Vec3,
}

/// The two platens pressing spheres along `axis` (0, 1, 2), each touching the outermost sphere
/// surface (unloaded): the lower through the smallest x[axis] − R with normal +axis, the upper
/// through the largest x[axis] + R with normal −axis; at rest.
pub fn platens(position: &[Vec3], radius: &[f64], axis: usize, law: ContactLaw) -> [Wall; 2] {
    let (lower, upper) = position
        .iter()
        .zip(radius)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (x, r)| {
            (a.min(x[axis] - r), b.max(x[axis] + r))
        });
    let along = |s: f64| std::array::from_fn::<f64, 3, _>(|c| if c == axis { s } else { 0.0 });
    [(lower, 1.0), (upper, -1.0)].map(|(at, sign)| Wall {
        point: along(at),
        normal: along(sign),
        law,
        velocity: [0.0; 3],
    })
}

impl Wall {
    /// The overlap δ = R − (x − point)·n̂ of a sphere of radius R at x (≤ 0: apart).
    #[inline]
    pub fn overlap(&self, x: Vec3, radius: f64) -> f64 {
        radius - dot([0, 1, 2].map(|c| x[c] - self.point[c]), self.normal)
    }

    /// The force on a sphere of radius R and mass m at x with velocity v (N; zero when apart).
    /// `damped`: with the law's normal dashpot on the velocity relative to the wall (dynamic
    /// runs); quasi-static solves leave it out.
    #[inline]
    pub fn force(&self, x: Vec3, v: Vec3, radius: f64, mass: f64, damped: bool) -> Vec3 {
        let delta = self.overlap(x, radius);
        if delta <= 0.0 {
            return [0.0; 3];
        }
        let velocity = if damped {
            dot(v, self.normal) - dot(self.velocity, self.normal)
        } else {
            0.0
        };
        scale(
            self.normal,
            wall_normal_force(&self.law, radius, mass, delta, velocity),
        )
    }
}

/// The spring factor h: 1 (Hooke) or √(δ R) (Hertz).
#[inline]
fn spring_factor(law: &ContactLaw, radius: f64, delta: f64) -> f64 {
    match law.spring {
        NormalSpring::Hooke => 1.0,
        NormalSpring::Hertz => (delta * radius).sqrt(),
    }
}

/// Normal force magnitude F_n = h (k_n δ − m γ_n v_n) (N) of a sphere of radius R and mass m at
/// overlap δ > 0 moving at v_n along the wall normal (module doc); clipped at ≥ 0 with
/// `limit_damping`.
#[inline]
pub fn wall_normal_force(law: &ContactLaw, radius: f64, mass: f64, delta: f64, v_n: f64) -> f64 {
    let h = spring_factor(law, radius, delta);
    let f = h * (law.normal_stiffness * delta - mass * law.normal_damping * v_n);
    if law.limit_damping {
        f.max(0.0)
    } else {
        f
    }
}

/// Elastic energy ψ(δ) (J) of a sphere of radius R at overlap δ: ½ k_n δ² (Hooke) or
/// (2/5) k_n √R δ^{5/2} (Hertz); 0 when apart.
pub fn wall_energy(law: &ContactLaw, radius: f64, delta: f64) -> f64 {
    if delta <= 0.0 {
        return 0.0;
    }
    match law.spring {
        NormalSpring::Hooke => 0.5 * law.normal_stiffness * delta * delta,
        NormalSpring::Hertz => 0.4 * law.normal_stiffness * radius.sqrt() * delta.powf(2.5),
    }
}

/// Normal stiffness dF_n/dδ (N/m) of the elastic law: k_n (Hooke) or (3/2) k_n √(R δ) (Hertz);
/// 0 when apart.
pub fn wall_stiffness(law: &ContactLaw, radius: f64, delta: f64) -> f64 {
    if delta <= 0.0 {
        return 0.0;
    }
    match law.spring {
        NormalSpring::Hooke => law.normal_stiffness,
        NormalSpring::Hertz => 1.5 * law.normal_stiffness * (radius * delta).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particle::granular::Damping;

    fn law(spring: NormalSpring) -> ContactLaw {
        ContactLaw {
            spring,
            normal_stiffness: match spring {
                NormalSpring::Hooke => 2e4,
                NormalSpring::Hertz => 1.2e11,
            },
            tangential_stiffness: 0.0,
            normal_damping: 0.0,
            tangential_damping: 0.0,
            friction: 0.0,
            rolling_friction: 0.0,
            cohesion: 0.0,
            damping: Damping::Silbert,
            limit_damping: true,
        }
    }

    /// F_n = dψ/dδ and k = dF_n/dδ by central differences, for both springs, on a wall with an
    /// oblique normal (the force on the sphere is −∂ψ/∂x = F_n n̂).
    #[test]
    fn force_is_the_energy_gradient_and_stiffness_its_derivative() {
        let radius = 2.6e-6;
        let n = {
            let v = [0.3, -0.4, 0.866];
            let l = dot(v, v).sqrt();
            v.map(|c| c / l)
        };
        for spring in [NormalSpring::Hooke, NormalSpring::Hertz] {
            let wall = Wall {
                point: [1e-6, 2e-6, -3e-6],
                normal: n,
                law: law(spring),
                velocity: [0.0; 3],
            };
            for depth in [1e-9, 5e-8, 2e-7] {
                // A sphere centre at distance R − δ from the plane.
                let x = [0, 1, 2].map(|c| wall.point[c] + (radius - depth) * n[c]);
                let f = wall.force(x, [0.0; 3], radius, 1e-12, false);
                for c in 0..3 {
                    let h = 1e-4 * depth;
                    let energy = |s: f64| {
                        let mut y = x;
                        y[c] += s;
                        wall_energy(&wall.law, radius, wall.overlap(y, radius))
                    };
                    let fd = -(energy(h) - energy(-h)) / (2.0 * h);
                    assert!(
                        (f[c] - fd).abs() <= 1e-6 * dot(f, f).sqrt(),
                        "{spring:?} δ {depth}: F[{c}] {} vs −dψ/dx {fd}",
                        f[c]
                    );
                }
                let h = 1e-5 * depth;
                let fd = (wall_normal_force(&wall.law, radius, 1.0, depth + h, 0.0)
                    - wall_normal_force(&wall.law, radius, 1.0, depth - h, 0.0))
                    / (2.0 * h);
                let k = wall_stiffness(&wall.law, radius, depth);
                assert!((k / fd - 1.0).abs() < 1e-8, "{spring:?}: k {k} vs {fd}");
            }
            // Apart: no force, energy or stiffness.
            let x = [0, 1, 2].map(|c| wall.point[c] + 1.01 * radius * n[c]);
            assert_eq!(wall.force(x, [0.0; 3], radius, 1.0, true), [0.0; 3]);
            assert_eq!(wall_energy(&wall.law, radius, wall.overlap(x, radius)), 0.0);
        }
    }

    /// The Hertz wall law by hand: k_n δ √(δ R), and the Silbert dashpot h m γ_n v_n against an
    /// approaching sphere, clipped at 0 for a fast-receding one.
    #[test]
    fn hertz_wall_force_by_hand() {
        let mut l = law(NormalSpring::Hertz);
        l.normal_damping = 3e5;
        let (r, m, delta): (f64, f64, f64) = (2.6e-6, 4e-14, 4e-8);
        let h = (delta * r).sqrt();
        let elastic = 1.2e11 * delta * h;
        assert!((wall_normal_force(&l, r, m, delta, 0.0) / elastic - 1.0).abs() < 1e-14);
        let v = -0.02; // approaching: v·n̂ < 0
        let damped = elastic - h * m * 3e5 * v;
        assert!((wall_normal_force(&l, r, m, delta, v) / damped - 1.0).abs() < 1e-14);
        assert_eq!(wall_normal_force(&l, r, m, delta, 1e12), 0.0);
        // A moving wall: the dashpot acts on the velocity relative to it (a sphere moving with
        // the wall feels only the spring; one at rest is approached at the wall's speed).
        let wall = Wall {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
            law: l,
            velocity: [0.0, 0.0, 0.02],
        };
        let x = [0.0, 0.0, r - delta];
        let f = |v: f64| wall.force(x, [0.0, 0.0, v], r, m, true)[2];
        assert!((f(0.02) / elastic - 1.0).abs() < 1e-14);
        assert!((f(0.0) / damped - 1.0).abs() < 1e-14);
    }
}
