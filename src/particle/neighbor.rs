//! Contact candidates: a cell list with a Verlet skin. Pairs (i < j) closer than
//! R_i + R_j + skin are listed; the list is rebuilt when a particle has moved more than skin/2
//! since the last build, and the tangential history of surviving pairs is carried over.

use super::cpu::avx2_twin;
use super::system::MIN_CHUNK;
use crate::math::vector::*;
use rayon::prelude::*;

/// Periodic directions of the domain: `length[k] = Some(L)` wraps coordinate k with period L
/// starting at `lo[k]`. A triclinic box (`tilt = Some([xy, xz, yz])`, periodic in x, y and z;
/// [`Domain::triclinic`]) has LAMMPS's edge vectors a = (L_x, 0, 0), b = (xy, L_y, 0),
/// c = (xz, yz, L_z) (m).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Domain {
    pub lo: Vec3,
    pub length: [Option<f64>; 3],
    pub tilt: Option<Vec3>,
}

impl Domain {
    /// Minimum-image form of a separation vector: d_k −= L round(d_k/L). `round` is only
    /// called when |d_k/L| ≥ ½ (it is ±0 below; without SSE4.1 it is a software routine, 3 % of
    /// a bundle step when called for every pair). In a triclinic box the edge vectors c, b, a
    /// are taken off in that order, each by the multiple that brings component z, y, x into
    /// [−L/2, L/2] (LAMMPS `Domain::minimum_image`): the representative of d in the centred
    /// orthogonal box, the nearest image of every separation shorter than half the box's
    /// smallest width ([`Domain::widths`]).
    #[inline(always)]
    pub fn minimum_image(&self, mut d: Vec3) -> Vec3 {
        // z, y, x in turn; the tilts are read only when a period is taken off (zero in an
        // orthogonal box, whose components are reduced independently).
        if let Some(l) = self.length[2] {
            let q = d[2] / l;
            if q.abs() >= 0.5 {
                let n = q.round();
                let [_, xz, yz] = self.tilt.unwrap_or_default();
                d = [d[0] - n * xz, d[1] - n * yz, d[2] - n * l];
            }
        }
        if let Some(l) = self.length[1] {
            let q = d[1] / l;
            if q.abs() >= 0.5 {
                let n = q.round();
                let [xy, _, _] = self.tilt.unwrap_or_default();
                d = [d[0] - n * xy, d[1] - n * l, d[2]];
            }
        }
        if let Some(l) = self.length[0] {
            let q = d[0] / l;
            if q.abs() >= 0.5 {
                d[0] -= l * q.round();
            }
        }
        d
    }
}

/// Whether a particle moved from `x0` to `x` by more than √`limit` (minimum image).
#[inline(always)]
pub fn moved(x: Vec3, x0: Vec3, domain: &Domain, limit: f64) -> bool {
    let d = domain.minimum_image(sub(x, x0));
    dot(d, d) > limit
}

avx2_twin! {
/// Whether some particle moved from `x0` to `x` by more than √`limit`.
fn moved_beyond(x: &[Vec3], x0: &[Vec3], domain: &Domain, limit: f64) -> bool {
    x.iter().zip(x0).any(|(x, x0)| moved(*x, *x0, domain, limit))
}
}

/// Pairs of one neighbour list with their contact history, and for each particle the list of
/// pair slots it is part of (`incidence`, for the per-particle gather of forces).
#[derive(Debug, Clone, Default)]
pub struct NeighborList {
    pub skin: f64,
    pub pairs: Vec<[u32; 2]>,
    /// Tangential shear history ξ of each pair (m).
    pub shear: Vec<Vec3>,
    /// CSR: pair slots of particle i are `incidence[offsets[i]..offsets[i + 1]]`, each
    /// `2 · pair + side` (side 0: the particle is i of the pair, 1: j).
    pub offsets: Vec<usize>,
    pub incidence: Vec<u32>,
    built_at: Vec<Vec3>,
}

impl NeighborList {
    pub fn new(skin: f64) -> NeighborList {
        NeighborList {
            skin,
            ..NeighborList::default()
        }
    }

    /// Bytes held by the list (capacity).
    pub fn memory_bytes(&self) -> usize {
        self.pairs.capacity() * 8
            + self.shear.capacity() * 24
            + self.offsets.capacity() * 8
            + self.incidence.capacity() * 4
            + self.built_at.capacity() * 24
    }

    /// Whether any particle moved more than skin/2 since the last build.
    pub fn needs_rebuild(&self, positions: &[Vec3], domain: &Domain) -> bool {
        let Some((built_at, limit)) = self.built_at(positions.len()) else {
            return true;
        };
        positions
            .par_chunks(MIN_CHUNK)
            .zip(built_at.par_chunks(MIN_CHUNK))
            .any(|(x, x0)| moved_beyond(x, x0, domain, limit))
    }

    /// The positions of the last build and the squared distance (skin/2)² a particle may move
    /// from them before the list is stale ([`moved`]); `None` if the list was not built for
    /// `n` particles.
    pub fn built_at(&self, n: usize) -> Option<(&[Vec3], f64)> {
        (self.built_at.len() == n).then(|| (&self.built_at[..], 0.25 * self.skin * self.skin))
    }

    /// Rebuilds the pair list; `excluded(i, j)` removes pairs that never interact by contact.
    pub fn build<F>(&mut self, positions: &[Vec3], radii: &[f64], domain: &Domain, excluded: F)
    where
        F: Fn(usize, usize) -> bool + Sync,
    {
        let n = positions.len();
        let r_max = radii.iter().cloned().fold(0.0, f64::max);
        let cutoff = 2.0 * r_max + self.skin;
        // Bounding box (periodic directions use their period).
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let wrapped: Vec<Vec3> = positions
            .iter()
            .map(|x| domain.cell_coordinates(*x))
            .collect();
        for w in &wrapped {
            for k in 0..3 {
                lo[k] = lo[k].min(w[k]);
                hi[k] = hi[k].max(w[k]);
            }
        }
        let mut dims = [1usize; 3];
        let mut cell = [cutoff; 3];
        let period = domain.cell_periods();
        for k in 0..3 {
            let span = match period[k] {
                Some(l) => {
                    lo[k] = domain.lo[k];
                    l
                }
                None => (hi[k] - lo[k]).max(0.0),
            };
            let m = ((span / cutoff).floor() as usize).clamp(1, 1 << 10);
            // A periodic direction needs ≥ 3 cells for the 27-cell stencil to be distinct.
            dims[k] = if period[k].is_some() && m < 3 { 1 } else { m };
            cell[k] = if dims[k] == 1 {
                span.max(cutoff)
            } else {
                span / dims[k] as f64
            };
        }
        let cell_of = |w: &Vec3| -> [usize; 3] {
            let mut c = [0usize; 3];
            for k in 0..3 {
                c[k] = (((w[k] - lo[k]) / cell[k]).floor().max(0.0) as usize).min(dims[k] - 1);
            }
            c
        };
        let flat = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
        let ncells = dims[0] * dims[1] * dims[2];
        let cells: Vec<[usize; 3]> = wrapped.iter().map(cell_of).collect();
        let mut start = vec![0usize; ncells + 1];
        for c in &cells {
            start[flat(*c) + 1] += 1;
        }
        for k in 0..ncells {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut members = vec![0u32; n];
        for (i, c) in cells.iter().enumerate() {
            let f = flat(*c);
            members[fill[f]] = i as u32;
            fill[f] += 1;
        }
        let stencil = |k: usize, c: usize| -> Vec<usize> {
            let periodic = period[k].is_some();
            let mut out = Vec::with_capacity(3);
            for d in [-1i64, 0, 1] {
                let m = c as i64 + d;
                let m = if periodic {
                    m.rem_euclid(dims[k] as i64)
                } else if m < 0 || m >= dims[k] as i64 {
                    continue;
                } else {
                    m
                };
                if !out.contains(&(m as usize)) {
                    out.push(m as usize);
                }
            }
            out
        };
        let skin = self.skin;
        let per_particle: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .map(|i| {
                let c = cells[i];
                let mut found = Vec::new();
                for cz in stencil(2, c[2]) {
                    for cy in stencil(1, c[1]) {
                        for cx in stencil(0, c[0]) {
                            let f = flat([cx, cy, cz]);
                            for &j in &members[start[f]..start[f + 1]] {
                                let j = j as usize;
                                if j <= i {
                                    continue;
                                }
                                let d = domain.minimum_image(sub(positions[i], positions[j]));
                                let reach = radii[i] + radii[j] + skin;
                                if dot(d, d) < reach * reach && !excluded(i, j) {
                                    found.push(j as u32);
                                }
                            }
                        }
                    }
                }
                found.sort_unstable();
                found
            })
            .collect();
        let mut pairs = Vec::with_capacity(per_particle.iter().map(Vec::len).sum());
        for (i, js) in per_particle.iter().enumerate() {
            pairs.extend(js.iter().map(|&j| [i as u32, j]));
        }
        // Carry the tangential history of pairs that stay in the list.
        let shear: Vec<Vec3> = pairs
            .par_iter()
            .map(|p| match self.pairs.binary_search(p) {
                Ok(k) => self.shear[k],
                Err(_) => [0.0; 3],
            })
            .collect();
        // Per-particle incidence (CSR), in pair order.
        let mut offsets = vec![0usize; n + 1];
        for p in &pairs {
            offsets[p[0] as usize + 1] += 1;
            offsets[p[1] as usize + 1] += 1;
        }
        for k in 0..n {
            offsets[k + 1] += offsets[k];
        }
        let mut fill = offsets.clone();
        let mut incidence = vec![0u32; 2 * pairs.len()];
        for (k, p) in pairs.iter().enumerate() {
            for side in 0..2 {
                let i = p[side] as usize;
                incidence[fill[i]] = (2 * k + side) as u32;
                fill[i] += 1;
            }
        }
        self.pairs = pairs;
        self.shear = shear;
        self.offsets = offsets;
        self.incidence = incidence;
        self.built_at = positions.to_vec();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn cell_list_finds_the_same_pairs_as_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 400;
        let x: Vec<Vec3> = (0..n)
            .map(|_| {
                [
                    rng.gen::<f64>() * 6.0,
                    rng.gen::<f64>() * 5.0,
                    rng.gen::<f64>() * 4.0,
                ]
            })
            .collect();
        let r: Vec<f64> = (0..n).map(|_| 0.2 + 0.1 * rng.gen::<f64>()).collect();
        for domain in [
            Domain::default(),
            Domain {
                lo: [0.0; 3],
                length: [None, Some(5.0), Some(4.0)],
                tilt: None,
            },
        ] {
            let mut list = NeighborList::new(0.1);
            list.build(&x, &r, &domain, |i, j| j == i + 1);
            let mut brute = Vec::new();
            for i in 0..n {
                for j in i + 2..n {
                    let d = domain.minimum_image(sub(x[i], x[j]));
                    if norm(d) < r[i] + r[j] + 0.1 {
                        brute.push([i as u32, j as u32]);
                    }
                }
            }
            assert_eq!(list.pairs, brute);
            assert!(!list.needs_rebuild(&x, &domain));
        }
    }

    /// The nearest image of d over the lattice shifts n ∈ {−2, …, 2}³ of the box (brute force).
    fn nearest_image(domain: &Domain, d: Vec3) -> Vec3 {
        let mut best = d;
        for n in (-2..=2).flat_map(|a| (-2..=2).flat_map(move |b| (-2..=2).map(move |c| [a, b, c])))
        {
            let shift = domain.from_fractional(n.map(|k| k as f64));
            let e = sub(d, shift);
            if dot(e, e) < dot(best, best) {
                best = e;
            }
        }
        best
    }

    /// In a triclinic box the minimum image is the nearest image of every separation shorter
    /// than half the smallest width, and the cell list (cells along the face normals) finds
    /// the pairs of a brute-force search over the images.
    #[test]
    fn triclinic_box_cell_list_and_minimum_image_match_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let domain =
            Domain::triclinic([0.5, -1.0, 2.0], [6.0, 5.0, 4.0], [2.9, -2.5, 2.4]).unwrap();
        let w = domain.widths().unwrap();
        let half_width = 0.5 * w.into_iter().fold(f64::INFINITY, f64::min);
        for _ in 0..2000 {
            let d: Vec3 = std::array::from_fn(|_| rng.gen_range(-9.0..9.0));
            let near = nearest_image(&domain, d);
            let m = domain.minimum_image(d);
            // The same lattice point: d − m is a lattice vector.
            let n = domain.fractional(sub(d, m));
            assert!(n.iter().all(|k| (k - k.round()).abs() < 1e-12), "{n:?}");
            if norm(near) < half_width {
                assert!(norm(sub(m, near)) < 1e-12, "{d:?}: {m:?} vs {near:?}");
            }
        }
        let n = 400;
        let x: Vec<Vec3> = (0..n)
            .map(|_| {
                let u: Vec3 = std::array::from_fn(|_| rng.gen_range(-0.5..1.5));
                add(domain.lo, domain.from_fractional(u))
            })
            .collect();
        let r: Vec<f64> = (0..n).map(|_| 0.2 + 0.1 * rng.gen::<f64>()).collect();
        let mut list = NeighborList::new(0.1);
        list.build(&x, &r, &domain, |i, j| j == i + 1);
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 2..n {
                if norm(nearest_image(&domain, sub(x[i], x[j]))) < r[i] + r[j] + 0.1 {
                    brute.push([i as u32, j as u32]);
                }
            }
        }
        assert!(brute.len() > 100, "{} pairs", brute.len());
        assert_eq!(list.pairs, brute);
    }
}
