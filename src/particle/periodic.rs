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
            tilt: None,
        }
    }

    /// A triclinic box periodic in all three directions: origin `lo`, edge vectors
    /// a = (L_x, 0, 0), b = (xy, L_y, 0), c = (xz, yz, L_z) from `length` and `tilt` = [xy, xz,
    /// yz] (m), LAMMPS's convention and its limits |xy| ≤ L_x/2, |xz| ≤ L_x/2, |yz| ≤ L_y/2 (a
    /// more tilted box is the same lattice as a less tilted one). The error names the tilt
    /// factor outside its limit.
    pub fn triclinic(lo: Vec3, length: Vec3, tilt: Vec3) -> Result<Domain, String> {
        let [xy, xz, yz] = tilt;
        for (name, value, edge) in [
            ("xy", xy, length[0]),
            ("xz", xz, length[0]),
            ("yz", yz, length[1]),
        ] {
            if !(value.is_finite() && value.abs() <= 0.5 * edge) {
                return Err(format!(
                    "tilt {name} = {value:e} m must be finite and at most half the box edge ({:e} m)",
                    0.5 * edge
                ));
            }
        }
        Ok(Domain {
            tilt: Some(tilt),
            ..Domain::periodic(lo, length)
        })
    }

    /// Volume of a box periodic in all three directions (m³); `None` if a direction is open.
    /// (A triclinic box has the volume L_x L_y L_z of its orthogonal parent.)
    pub fn volume(&self) -> Option<f64> {
        Some(self.length[0]? * self.length[1]? * self.length[2]?)
    }

    /// Widths of a fully periodic box: the distances between its opposite faces, V / |b × c|,
    /// V / |c × a|, V / |a × b| (m); the edge lengths of an orthogonal box. `None` if a
    /// direction is open.
    pub fn widths(&self) -> Option<Vec3> {
        let volume = self.volume()?;
        let [lx, ly, lz] = self.length.map(|l| l.expect("checked by volume"));
        let Some([xy, xz, yz]) = self.tilt else {
            return Some([lx, ly, lz]);
        };
        let (a, b, c) = ([lx, 0.0, 0.0], [xy, ly, 0.0], [xz, yz, lz]);
        Some([cross(b, c), cross(c, a), cross(a, b)].map(|n| volume / norm(n)))
    }

    /// Fractional coordinates u of a separation d = u_a a + u_b b + u_c c (edge vectors of a
    /// fully periodic box; d_k / L_k in an orthogonal one).
    pub fn fractional(&self, d: Vec3) -> Vec3 {
        let [lx, ly, lz] = self.length.map(|l| l.expect("a fully periodic box"));
        let [xy, xz, yz] = self.tilt.unwrap_or([0.0; 3]);
        let uz = d[2] / lz;
        let uy = (d[1] - yz * uz) / ly;
        [(d[0] - xy * uy - xz * uz) / lx, uy, uz]
    }

    /// The position `x` mapped into the box (the image inside it), m.
    pub fn wrap(&self, x: Vec3) -> Vec3 {
        if self.tilt.is_none() {
            return std::array::from_fn(|k| match self.length[k] {
                Some(l) => self.lo[k] + (x[k] - self.lo[k]).rem_euclid(l),
                None => x[k],
            });
        }
        let u = self.fractional(sub(x, self.lo)).map(|u| u.rem_euclid(1.0));
        add(self.lo, self.from_fractional(u))
    }

    /// The separation u_a a + u_b b + u_c c of fractional coordinates `u` (m).
    pub fn from_fractional(&self, u: Vec3) -> Vec3 {
        let [lx, ly, lz] = self.length.map(|l| l.expect("a fully periodic box"));
        let [xy, xz, yz] = self.tilt.unwrap_or([0.0; 3]);
        [
            lx * u[0] + xy * u[1] + xz * u[2],
            ly * u[1] + yz * u[2],
            lz * u[2],
        ]
    }

    /// Coordinates of `x` in the frame of the cell list: in an orthogonal box the position with
    /// its periodic coordinates wrapped; in a triclinic box lo + (w_k × fractional coordinate
    /// in [0, 1)) with w the widths, so that cells of edge ≥ the cutoff along each face normal
    /// hold every pair within the cutoff in neighbouring cells.
    pub(super) fn cell_coordinates(&self, x: Vec3) -> Vec3 {
        if self.tilt.is_none() {
            return self.wrap(x);
        }
        let w = self.widths().expect("a triclinic box is periodic");
        let u = self.fractional(sub(x, self.lo));
        std::array::from_fn(|k| self.lo[k] + w[k] * u[k].rem_euclid(1.0))
    }

    /// Period of each direction of the cell-list frame ([`Domain::cell_coordinates`]): the
    /// edge length, or the width in a triclinic box; `None` for an open direction.
    pub(super) fn cell_periods(&self) -> [Option<f64>; 3] {
        match self.tilt {
            None => self.length,
            Some(_) => self
                .widths()
                .expect("a triclinic box is periodic")
                .map(Some),
        }
    }

    /// The box deformed by the principal stretches `stretch` (λ_x, λ_y, λ_z) about `lo`: edge
    /// vectors a, b, c ← diag(λ) a, b, c, so L_k ← λ_k L_k, xy ← λ_x xy, xz ← λ_x xz,
    /// yz ← λ_y yz (open directions are left as they are).
    pub fn stretched(&self, stretch: Vec3) -> Domain {
        let [x, y, z] = stretch;
        self.deformed([[x, 0.0, 0.0], [0.0, y, 0.0], [0.0, 0.0, z]])
    }

    /// The box deformed affinely by the deformation gradient `f` about `lo`: edge vectors
    /// a, b, c ← F a, F b, F c. F must be upper triangular, as the edge vectors' matrix in
    /// LAMMPS's form (a = (L_x, 0, 0), b = (xy, L_y, 0), c = (xz, yz, L_z)), so that the
    /// deformed box is in that form again: L_x ← F_xx L_x, xy ← F_xx xy + F_xy L_y,
    /// L_y ← F_yy L_y, xz ← F_xx xz + F_xy yz + F_xz L_z, yz ← F_yy yz + F_yz L_z,
    /// L_z ← F_zz L_z. A shear (F_xy, F_xz or F_yz ≠ 0) makes an orthogonal box triclinic and
    /// needs a fully periodic box; open directions keep their (absent) period.
    pub fn deformed(&self, f: [Vec3; 3]) -> Domain {
        assert!(
            f[1][0] == 0.0 && f[2][0] == 0.0 && f[2][1] == 0.0,
            "the deformation gradient of a periodic box is upper triangular: {f:?}"
        );
        let shear = f[0][1] != 0.0 || f[0][2] != 0.0 || f[1][2] != 0.0;
        let length: [Option<f64>; 3] = std::array::from_fn(|k| self.length[k].map(|l| f[k][k] * l));
        let tilt = match (self.tilt, shear) {
            (None, false) => None,
            (tilt, _) => {
                let [_, ly, lz] = self.length.map(|l| l.expect("a sheared box is periodic"));
                let [xy, xz, yz] = tilt.unwrap_or([0.0; 3]);
                Some([
                    f[0][0] * xy + f[0][1] * ly,
                    f[0][0] * xz + f[0][1] * yz + f[0][2] * lz,
                    f[1][1] * yz + f[1][2] * lz,
                ])
            }
        };
        Domain {
            lo: self.lo,
            length,
            tilt,
        }
    }

    /// Whether the separation `r` (in minimum image) may be taken as a bond or contact of the
    /// box: its component along each periodic direction below 0.45 of the period and, in a
    /// triclinic box, its length below 0.45 of the smallest width (so that it is the nearest
    /// image; a margin below ½ for the strain of a test).
    pub fn fits(&self, r: Vec3) -> bool {
        let components = (0..3).all(|d| self.length[d].is_none_or(|l| r[d].abs() < 0.45 * l));
        components
            && match (self.tilt, self.widths()) {
                (Some(_), Some(w)) => norm(r) < 0.45 * w.into_iter().fold(f64::INFINITY, f64::min),
                _ => true,
            }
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
    /// every position x_k ← lo_k + λ_k (x_k − lo_k) and the box as [`Domain::stretched`] (open
    /// directions are left as they are).
    pub fn stretch_box(&mut self, stretch: Vec3) {
        let lo = self.domain.lo;
        let periodic = self.domain.length.map(|l| l.is_some());
        self.domain = self.domain.stretched(stretch);
        for x in &mut self.particles.position {
            for k in 0..3 {
                if periodic[k] {
                    x[k] = lo[k] + stretch[k] * (x[k] - lo[k]);
                }
            }
        }
    }

    /// Refuses a bond that does not fit the box ([`Domain::fits`]: a component along a periodic
    /// direction reaching 0.45 of that period, or in a triclinic box a length reaching 0.45 of
    /// its smallest width): its minimum image would be another pair. The error is the bond and
    /// its length (m).
    pub fn check_bonds_fit_box(&self) -> Result<(), (usize, f64)> {
        let p = &self.particles;
        for (k, pair) in self.bonds.pair.iter().enumerate() {
            let r = self
                .domain
                .minimum_image(sub(p.position[pair[0]], p.position[pair[1]]));
            if !self.domain.fits(r) {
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
        // The rest vectors in minimum image: the closing bond is length 1 too.
        let springs = (0..n).map(|i| ([i, (i + 1) % n], k)).collect::<Vec<_>>();
        spring_system(particles, domain, &springs)
    }

    /// Unbreakable central springs `(pair, stiffness)` at rest in the minimum image of `domain`.
    fn spring_system(
        particles: Particles,
        domain: Domain,
        springs: &[([usize; 2], f64)],
    ) -> ParticleSystem {
        let mut bonds = Bonds::default();
        for &(pair, k) in springs {
            let rest = sub(particles.position[pair[0]], particles.position[pair[1]]);
            let stiffness = RotationalStiffness {
                normal: k,
                shear: 0.0,
                twisting: 0.0,
                bending: 0.0,
            };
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

    /// A simple cubic spring lattice (spacing 1, n³ sites) in `domain`, bonded between the
    /// nearest images closer than `reach` (the neighbour list of the domain), a bond of rest
    /// length l getting the stiffness `k(l)`.
    fn cubic_lattice(
        n: usize,
        reach: f64,
        k: impl Fn(f64) -> f64,
        domain: Domain,
    ) -> ParticleSystem {
        let mut particles = Particles::default();
        for i in 0..n * n * n {
            let site = [i % n, (i / n) % n, i / (n * n)].map(|c| 0.5 + c as f64);
            particles.push(site, 0.4, 1.0, 0.1, 0);
        }
        let mut list = crate::particle::neighbor::NeighborList::new(reach);
        list.build(
            &particles.position,
            &vec![0.0; n * n * n],
            &domain,
            |_, _| false,
        );
        let springs: Vec<([usize; 2], f64)> = list
            .pairs
            .iter()
            .map(|&[i, j]| [i as usize, j as usize])
            .filter_map(|pair| {
                let rest = domain.minimum_image(sub(
                    particles.position[pair[0]],
                    particles.position[pair[1]],
                ));
                (norm(rest) < reach).then(|| (pair, k(norm(rest))))
            })
            .collect();
        spring_system(particles, domain, &springs)
    }

    /// A triclinic box whose tilts are whole lattice spacings holds the same periodic crystal as
    /// the orthogonal box: 3 bonds per site, and under a box stretch ε along x the same virial
    /// stress, σ_xx = k ε / a (one x bond of force k a ε per a³), the other components 0.
    #[test]
    fn a_tilted_box_of_lattice_tilts_holds_the_same_crystal() {
        let (n, k, strain) = (4, 3.0, 1e-3);
        let length = [n as f64; 3];
        for domain in [
            Domain::periodic([0.0; 3], length),
            Domain::triclinic([0.0; 3], length, [1.0, -2.0, 1.0]).unwrap(),
        ] {
            let mut sys = cubic_lattice(n, 1.01, |_| k, domain);
            assert_eq!(sys.bonds.len(), 3 * n * n * n, "{domain:?}");
            assert!(sys.check_bonds_fit_box().is_ok());
            sys.stretch_box([1.0 + strain, 1.0, 1.0]);
            sys.compute_forces(false);
            for f in &sys.particles.force {
                assert!(
                    norm(*f) < 1e-12,
                    "a uniform stretch leaves every site in balance: {f:?}"
                );
            }
            let sigma = sys.virial_stress().unwrap();
            assert!(
                (sigma[0][0] / (k * strain) - 1.0).abs() < 1e-12,
                "{domain:?}: {sigma:?}"
            );
            for (a, row) in sigma.iter().enumerate() {
                for (b, value) in row.iter().enumerate() {
                    if (a, b) != (0, 0) {
                        assert!(value.abs() < 1e-12 * k * strain, "{domain:?}: {sigma:?}");
                    }
                }
            }
        }
    }

    /// A simple cubic lattice of nearest-neighbour springs k₁ and face-diagonal springs k₂
    /// (spacing a = 1) has C₄₄ = k₂/a and (C₁₁ − C₁₂)/2 = (k₁ + k₂)/(2a) (energy of the affine
    /// bond extensions l n·ε·n). A simple shear F = I + γ e_a ⊗ e_b of the box (which tilts it,
    /// [`Domain::deformed`]) with the sites mapped affinely leaves every site in balance and gives
    /// σ_ab = C₄₄ γ in each plane; a pure shear (principal stretches) (C₁₁ − C₁₂)/2 · 2 ε.
    #[test]
    fn simple_shear_by_tilting_the_box_gives_c44_of_a_cubic_lattice() {
        let (n, k1, k2, gamma) = (4, 3.0, 1.7, 1e-6);
        let stiffness = |l: f64| if l < 1.2 { k1 } else { k2 };
        let reference = cubic_lattice(n, 1.5, stiffness, Domain::periodic([0.0; 3], [n as f64; 3]));
        assert_eq!(
            reference.bonds.len(),
            9 * n * n * n,
            "3 edge and 6 face-diagonal bonds per site"
        );
        let strained = |f: [Vec3; 3]| {
            let mut sys = reference.clone();
            let lo = sys.domain.lo;
            for x in &mut sys.particles.position {
                let d = sub(*x, lo);
                *x = std::array::from_fn(|r| lo[r] + (0..3).map(|c| f[r][c] * d[c]).sum::<f64>());
            }
            sys.domain = sys.domain.deformed(f);
            sys.compute_forces(false);
            for force in &sys.particles.force {
                assert!(norm(*force) < 1e-12, "{force:?}");
            }
            sys.virial_stress().unwrap()
        };
        for (a, b) in [(0, 1), (0, 2), (1, 2)] {
            let mut f = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
            f[a][b] = gamma;
            let sigma = strained(f);
            let c44 = 0.5 * (sigma[a][b] + sigma[b][a]) / gamma;
            assert!((c44 / k2 - 1.0).abs() < 1e-5, "plane {a}{b}: {c44} vs {k2}");
        }
        let eps = 0.5 * gamma;
        let sigma = strained([
            [1.0 + eps, 0.0, 0.0],
            [0.0, 1.0 - eps, 0.0],
            [0.0, 0.0, 1.0],
        ]);
        let pure = (sigma[0][0] - sigma[1][1]) / (2.0 * gamma);
        assert!((pure / (0.5 * (k1 + k2)) - 1.0).abs() < 1e-5, "{pure}");
        // The sheared box is triclinic, tilted by γ L_b.
        let mut f = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        f[1][2] = gamma;
        assert_eq!(
            reference.domain.deformed(f).tilt,
            Some([0.0, 0.0, gamma * n as f64])
        );
    }

    /// The box geometry of a triclinic box: widths V/|b × c|, …, fractional coordinates and the
    /// wrap into the box; tilts beyond half an edge refused.
    #[test]
    fn triclinic_box_geometry() {
        let domain = Domain::triclinic([1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [1.5, -2.0, 2.5]).unwrap();
        let (a, b, c) = ([4.0, 0.0, 0.0], [1.5, 5.0, 0.0], [-2.0, 2.5, 6.0]);
        let volume = dot(a, cross(b, c));
        assert!((domain.volume().unwrap() - volume).abs() < 1e-12);
        let w = domain.widths().unwrap();
        for (width, (e, [f, g])) in w.iter().zip([(a, [b, c]), (b, [c, a]), (c, [a, b])]) {
            // The distance between opposite faces: the projection of the edge on the face normal.
            let normal = cross(f, g);
            assert!((width - dot(e, normal).abs() / norm(normal)).abs() < 1e-12);
        }
        let x = [-7.3, 15.2, 20.9];
        let u = domain.fractional(sub(x, domain.lo));
        assert!(norm(sub(add(domain.lo, domain.from_fractional(u)), x)) < 1e-12);
        let inside = domain.wrap(x);
        let v = domain.fractional(sub(inside, domain.lo));
        assert!(v.iter().all(|v| (0.0..1.0).contains(v)), "{v:?}");
        let shift = sub(u, v);
        assert!(
            shift.iter().all(|s| (s - s.round()).abs() < 1e-12),
            "{shift:?}"
        );
        assert!(Domain::triclinic([0.0; 3], [4.0, 5.0, 6.0], [2.1, 0.0, 0.0]).is_err());
        assert!(Domain::triclinic([0.0; 3], [4.0, 5.0, 6.0], [0.0, 0.0, 2.6]).is_err());
        assert!(Domain::triclinic([0.0; 3], [4.0, 5.0, 6.0], [0.0, f64::NAN, 0.0]).is_err());
    }
}
