//! Throughput benchmark: the periodic fiber bundle of the LAMMPS comparison run (LJ units: d = 1,
//! density 1, E = 10⁴, ν = 0.3; `bond_style bpm/rotational`,
//! <https://docs.lammps.org/bond_bpm_rotational.html>; `pair_style granular hertz/material`,
//! <https://docs.lammps.org/pair_granular.html>; `fix nve/bpm/sphere`, dt = 0.001, neighbour skin
//! 0.2 d): straight fibers along x of 50 beads at spacing d, lateral
//! spacing 0.99 d (periodic in y and z), so every bead starts with 4 lateral Hertz contacts.
//! Bonds: beam-equivalent bpm/rotational with smoothing and additive breaking (critical values
//! 0.5 k_r d, 0.5 k_r d, 0.5 k_t, 0.5 k_b; damping 1, 1, 0.1, 0.1, as in the LAMMPS input).
//! Contacts: `pair granular hertz/material 1e4 0.5 0.3 tangential mindlin NULL 1.0 0.5 damping
//! tsuji` — Hertz with Mindlin tangential stiffness (k_n = 4/3 E*, k_t = 8 G*, both times
//! √(δR*)), Tsuji damping with restitution 0.5, η_t = η_n, friction 0.5; only 1-2 neighbours
//! excluded. Velocities: Gaussian, T = 10⁻³.

use crate::particle::bond_rotational::{RotationalDamping, RotationalStiffness};
use crate::particle::granular::{tsuji_alpha, ContactLaw, Damping, NormalSpring};
use crate::particle::neighbor::{Domain, NeighborList};
use crate::particle::rupture::{CriticalLoads, RuptureCriterion};
use crate::particle::state::{Bonds, Particles};
use crate::particle::system::{BondLaw, Contacts, ParticleSystem, RuptureOptions};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::time::Instant;

/// What one benchmark run measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    pub particles: usize,
    pub bonds: usize,
    pub fibers: usize,
    pub steps: usize,
    pub threads: usize,
    /// Wall time of the time steps (s), setup excluded.
    pub seconds: f64,
    /// particles × steps / seconds.
    pub particle_steps_per_second: f64,
    /// Contacts with positive overlap at the start and at the end.
    pub contacts_initial: usize,
    pub contacts_final: usize,
    pub broken_bonds: usize,
    /// Translational kinetic energy per particle, ½ Σ m v² / N, at the start and the end
    /// (LAMMPS's thermo `ke` in LJ units).
    pub translational_ke_initial: f64,
    pub translational_ke_final: f64,
    /// Bytes held by the particle system's arrays (capacity), per particle.
    pub bytes_per_particle: f64,
    /// Peak resident memory of the whole process (bytes), from /proc/self/status, if known.
    pub peak_rss_bytes: Option<u64>,
}

/// Beads per fiber in the benchmark bundle.
pub const BEADS_PER_FIBER: usize = 50;

/// The benchmark bundle with about `particles` particles (whole fibers of 50 beads, on an
/// ny × nz lattice as square as possible), velocities from `seed`.
pub fn bundle(particles: usize, seed: u64) -> ParticleSystem {
    let (d, e, nu, mu, gap, t0) = (1.0, 1.0e4, 0.3, 0.5, 0.99, 1.0e-3);
    let restitution = 0.5;
    let fibers = (particles / BEADS_PER_FIBER).max(1);
    let ny = (fibers as f64).sqrt().ceil() as usize;
    let nz = fibers.div_ceil(ny);
    let r = 0.5 * d;
    let mass = PI / 6.0 * d * d * d;
    let inertia = 0.4 * mass * r * r;
    let mut p = Particles::default();
    let mut bonds = Bonds::default();
    let (area, second, polar) = (
        PI * d * d / 4.0,
        PI * d.powi(4) / 64.0,
        PI * d.powi(4) / 32.0,
    );
    let g = e / (2.0 * (1.0 + nu));
    let k = RotationalStiffness {
        normal: e * area / d,
        shear: 12.0 * e * second / d.powi(3),
        twisting: g * polar / d,
        bending: e * second / d,
    };
    let critical = CriticalLoads {
        normal_force: 0.5 * k.normal * d,
        shear_force: 0.5 * k.normal * d,
        bending_torque: 0.5 * k.bending,
        twisting_torque: 0.5 * k.twisting,
        temperature: f64::INFINITY,
    };
    let damping = RotationalDamping {
        normal: 1.0,
        sliding: 1.0,
        rolling: 0.1,
        twisting: 0.1,
    };
    let mut fiber = 0;
    'outer: for iz in 0..nz {
        for iy in 0..ny {
            if fiber == fibers {
                break 'outer;
            }
            let start = p.len();
            for ix in 0..BEADS_PER_FIBER {
                p.push(
                    [ix as f64 * d, iy as f64 * gap * d, iz as f64 * gap * d],
                    r,
                    mass,
                    inertia,
                    fiber,
                );
                if ix > 0 {
                    let i = start + ix;
                    bonds.push([i - 1, i], &p.position, k, damping, critical);
                }
            }
            fiber += 1;
        }
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let sigma = (t0 / mass).sqrt();
    let mut gauss = || {
        // Box–Muller.
        let (u1, u2): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    };
    let n = p.len();
    let mut mean = [0.0; 3];
    for v in p.velocity.iter_mut() {
        *v = [sigma * gauss(), sigma * gauss(), sigma * gauss()];
        for c in 0..3 {
            mean[c] += v[c] / n as f64;
        }
    }
    for v in p.velocity.iter_mut() {
        for c in 0..3 {
            v[c] -= mean[c]; // zero total momentum
        }
    }
    let mut sys = ParticleSystem::new(p, bonds, BondLaw::Rotational);
    sys.rupture = RuptureOptions {
        enabled: true,
        criterion: RuptureCriterion::Additive,
        smoothing: true,
    };
    let e_star = e / (2.0 * (1.0 - nu * nu));
    let g_star = g / (2.0 * (2.0 - nu));
    sys.contacts = Some(Contacts {
        law: ContactLaw {
            spring: NormalSpring::Hertz,
            normal_stiffness: 4.0 / 3.0 * e_star,
            tangential_stiffness: 8.0 * g_star,
            // `damping tsuji` with e = 0.5 (the deck's hertz/material damping coefficient),
            // tangential x_γt = 1.0, no limit_damping (the deck does not set it).
            normal_damping: tsuji_alpha(restitution),
            tangential_damping: 1.0,
            friction: mu,
            rolling_friction: 0.0,
            cohesion: 0.0,
            damping: Damping::Tsuji,
            limit_damping: false,
        },
        list: NeighborList::new(0.2 * d),
        chain_exclusion: 1,
    });
    sys.domain = Domain {
        lo: [0.0, -0.5 * gap * d, -0.5 * gap * d],
        length: [None, Some(ny as f64 * gap * d), Some(nz as f64 * gap * d)],
        tilt: None,
    };
    sys.dt = 0.001;
    sys
}

fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Runs the bundle benchmark on `threads` threads and reports particle-steps per second.
pub fn bench_bundle(particles: usize, steps: usize, threads: usize) -> BenchReport {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .expect("a thread pool");
    pool.install(|| {
        let mut sys = bundle(particles, 4928459);
        sys.setup();
        let contacts_initial = sys.active_contacts();
        let ke = |sys: &ParticleSystem| {
            let p = &sys.particles;
            (0..p.len())
                .map(|i| 0.5 * p.mass[i] * crate::math::vector::dot(p.velocity[i], p.velocity[i]))
                .sum::<f64>()
                / p.len() as f64
        };
        let translational_ke_initial = ke(&sys);
        let start = Instant::now();
        sys.run(steps);
        let seconds = start.elapsed().as_secs_f64();
        let n = sys.particles.len();
        BenchReport {
            particles: n,
            bonds: sys.bonds.len(),
            fibers: n / BEADS_PER_FIBER,
            steps,
            threads: threads.max(1),
            seconds,
            particle_steps_per_second: (n * steps) as f64 / seconds,
            contacts_initial,
            contacts_final: sys.active_contacts(),
            broken_bonds: sys.broken_log.len(),
            translational_ke_initial,
            translational_ke_final: ke(&sys),
            bytes_per_particle: sys.memory_bytes() as f64 / n as f64,
            peak_rss_bytes: peak_rss(),
        }
    })
}
