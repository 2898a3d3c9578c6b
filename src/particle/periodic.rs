//! Periodic boxes: bonds across the box faces, the virial stress of the box and its affine
//! deformation.
//!
//! Positions are never wrapped: every pair vector (contact or bond) is taken in its minimum
//! image ([`Domain::minimum_image`], d_k −= L_k round(d_k/L_k)), so a bond or contact that
//! crosses a face acts between a particle and the nearest image of its partner. This holds while
//! every bond is shorter than half the box (checked by [`ParticleSystem::check_bonds_fit_box`]).
//! An affine deformation of the box maps every point, images included, by the same stretch,
//! which keeps the unwrapped positions consistent with the new periods.

use super::bond::BondEnd;
use super::neighbor::Domain;
use super::state::Kinematics;
use super::system::ParticleSystem;
use crate::math::vector::*;

/// The two ends of the bond `[a, b]`, end b at the periodic image of particle b nearest a
/// (x_b ← x_a − minimum_image(x_a − x_b)); in an open domain the positions as they are.
#[inline(always)]
pub fn bond_ends(kin: &Kinematics, domain: &Domain, [a, b]: [usize; 2]) -> (BondEnd, BondEnd) {
    let end_a = kin.end(a);
    let mut end_b = kin.end(b);
    end_b.x = sub(end_a.x, domain.minimum_image(sub(end_a.x, end_b.x)));
    (end_a, end_b)
}

impl Domain {
    /// A box periodic in all three directions, from `lo` with edge lengths `length` (m).
    pub fn periodic(lo: Vec3, length: Vec3) -> Domain {
        Domain {
            lo,
            length: length.map(Some),
        }
    }

    /// Volume of a box periodic in all three directions (m³); `None` if a direction is open.
    pub fn volume(&self) -> Option<f64> {
        Some(self.length[0]? * self.length[1]? * self.length[2]?)
    }
}

impl ParticleSystem {
    /// The virial (Cauchy) stress of a fully periodic box (Pa, tension positive):
    /// σ = −(1/V) [Σ_pairs r_ij ⊗ f_ij + Σ_i m_i v_i ⊗ v_i], r_ij = x_i − x_j in minimum
    /// image and f_ij the force of the pair on i, over the intact bonds (elastic + damping, as
    /// at the last force evaluation) and the contacts (Allen & Tildesley, *Computer Simulation
    /// of Liquids*, 2nd ed., 2017, §2.4; LAMMPS `compute pressure`, with the opposite sign).
    /// The bond torques make no contribution (point forces only), so σ is symmetric up to the
    /// bonds' shear couples. `None` unless the domain is periodic in x, y and z.
    pub fn virial_stress(&self) -> Option<[Vec3; 3]> {
        let volume = self.domain.volume()?;
        let p = &self.particles;
        let mut w = [[0.0; 3]; 3];
        let mut add_pair = |r: Vec3, f: Vec3| {
            for (a, row) in w.iter_mut().enumerate() {
                for (b, value) in row.iter_mut().enumerate() {
                    *value += r[a] * f[b];
                }
            }
        };
        for (k, pair) in self.bonds.pair.iter().enumerate() {
            if self.bonds.broken[k] {
                continue;
            }
            let r = self
                .domain
                .minimum_image(sub(p.position[pair[0]], p.position[pair[1]]));
            add_pair(r, self.bond_force_on_first(k));
        }
        if let Some(c) = &self.contacts {
            for (pair, loads) in c.list.pairs.iter().zip(self.contact_forces()) {
                let (i, j) = (pair[0] as usize, pair[1] as usize);
                let r = self.domain.minimum_image(sub(p.position[i], p.position[j]));
                add_pair(r, loads);
            }
        }
        for i in 0..p.len() {
            add_pair(scale(p.velocity[i], p.mass[i]), p.velocity[i]);
        }
        Some(w.map(|row| row.map(|v| -v / volume)))
    }

    /// Pressure P = −tr σ / 3 of a fully periodic box (Pa, compression positive).
    pub fn pressure(&self) -> Option<f64> {
        self.virial_stress()
            .map(|s| -(s[0][0] + s[1][1] + s[2][2]) / 3.0)
    }

    /// Deforms the periodic box affinely by the principal stretches `stretch` (λ_x, λ_y, λ_z):
    /// every position x_k ← lo_k + λ_k (x_k − lo_k) and every period L_k ← λ_k L_k (open
    /// directions are left as they are).
    pub fn stretch_box(&mut self, stretch: Vec3) {
        let lo = self.domain.lo;
        for k in 0..3 {
            if let Some(l) = self.domain.length[k] {
                self.domain.length[k] = Some(l * stretch[k]);
            }
        }
        let periodic = self.domain.length.map(|l| l.is_some());
        for x in &mut self.particles.position {
            for k in 0..3 {
                if periodic[k] {
                    x[k] = lo[k] + stretch[k] * (x[k] - lo[k]);
                }
            }
        }
    }

    /// Refuses a bond whose component along a periodic direction reaches 0.45 of that period (a
    /// margin below ½ for the strain of a test): its
    /// minimum image would be another pair. The error is the bond and its length (m).
    pub fn check_bonds_fit_box(&self) -> Result<(), (usize, f64)> {
        let p = &self.particles;
        for (k, pair) in self.bonds.pair.iter().enumerate() {
            let r = self
                .domain
                .minimum_image(sub(p.position[pair[0]], p.position[pair[1]]));
            let too_long =
                (0..3).any(|d| self.domain.length[d].is_some_and(|l| r[d].abs() >= 0.45 * l));
            if too_long {
                return Err((k, norm(r)));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particle::bond_rotational::{RotationalDamping, RotationalStiffness};
    use crate::particle::rupture::CriticalLoads;
    use crate::particle::state::{Bonds, Particles};
    use crate::particle::system::BondLaw;

    /// A spring chain closed through the x faces of a periodic box: particles at x = 0.5, 1.5,
    /// …, (n − ½) with period n, each bonded to the next and the last to the first.
    fn ring(n: usize, k: f64) -> ParticleSystem {
        let mut particles = Particles::default();
        for i in 0..n {
            particles.push([0.5 + i as f64, 0.5, 0.5], 0.4, 1.0, 0.1, 0);
        }
        let domain = Domain::periodic([0.0; 3], [n as f64, 1.0, 1.0]);
        let mut bonds = Bonds::default();
        let stiffness = RotationalStiffness {
            normal: k,
            shear: 0.0,
            twisting: 0.0,
            bending: 0.0,
        };
        for i in 0..n {
            let pair = [i, (i + 1) % n];
            // The rest vector in minimum image: the closing bond is length 1 too.
            let rest = sub(particles.position[pair[0]], particles.position[pair[1]]);
            bonds.push_rest(
                pair,
                domain.minimum_image(rest),
                stiffness,
                RotationalDamping::default(),
                CriticalLoads::UNBREAKABLE,
            );
        }
        let mut sys = ParticleSystem::new(particles, bonds, BondLaw::Spring);
        sys.domain = domain;
        sys
    }

    #[test]
    fn a_bond_across_the_face_acts_on_the_nearest_image() {
        let mut sys = ring(4, 3.0);
        sys.compute_forces(false);
        for f in &sys.particles.force {
            assert!(norm(*f) < 1e-12, "the rest ring is unloaded: {f:?}");
        }
        // Moving particle 0 by +0.1 stretches the closing bond 3–0 and shortens 0–1.
        sys.particles.position[0][0] += 0.1;
        sys.compute_forces(false);
        let f0 = sys.particles.force[0][0];
        assert!((f0 + 2.0 * 3.0 * 0.1).abs() < 1e-12, "{f0}");
        assert!((sys.particles.force[3][0] - 3.0 * 0.1).abs() < 1e-12);
        assert_eq!(sys.check_bonds_fit_box(), Ok(()));
    }

    #[test]
    fn virial_stress_of_a_stretched_ring_is_its_tension_over_the_section() {
        // n springs of stiffness k in a box n × 1 × 1, stretched by λ: each carries
        // T = k (λ − 1), the box stress σ_xx = T / A = T (A = 1 m²); nothing else is loaded.
        let (n, k, lambda) = (5, 7.0, 1.02);
        let mut sys = ring(n, k);
        sys.stretch_box([lambda, 1.0, 1.0]);
        assert_eq!(sys.domain.length[0], Some(n as f64 * lambda));
        sys.compute_forces(false);
        for f in &sys.particles.force {
            assert!(norm(*f) < 1e-12, "affine stretch of a uniform ring: {f:?}");
        }
        let s = sys.virial_stress().unwrap();
        let tension = k * (lambda - 1.0);
        assert!((s[0][0] - tension).abs() < 1e-12 * tension, "{s:?}");
        for (a, b) in [(1, 1), (2, 2), (0, 1), (1, 2)] {
            assert!(s[a][b].abs() < 1e-15, "{s:?}");
        }
        assert!((sys.pressure().unwrap() + tension / 3.0).abs() < 1e-12);
        // A box open in one direction has no volume, so no stress.
        sys.domain.length[2] = None;
        assert_eq!(sys.virial_stress(), None);
    }

    #[test]
    fn a_bond_as_long_as_half_the_box_is_refused() {
        let mut sys = ring(4, 1.0);
        sys.domain.length[0] = Some(2.1);
        assert_eq!(sys.check_bonds_fit_box().map_err(|e| e.0), Err(0));
    }
}
