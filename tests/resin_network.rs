//! The resin-network generator (`[geometry] kind = "resin_network"`): a jammed frictionless
//! packing (packing fraction and contacts per particle in the jamming range), seed
//! reproducibility, bonds within the bonding radius (recomputed here by brute force, ⟨N⟩
//! growing with R_b) and the achieved porosity.

use fibermech::bridge::geometry::resin_network::{pairs_within, ResinNetworkSpec};
use fibermech::bridge::geometry::ParticleSet;
use fibermech::material::Material;
use fibermech::math::vector::{norm, sub};

/// Sphere diameter of the test networks (m).
const D: f64 = 5e-6;

fn phenolic() -> Material {
    Material::elastic("phenolic", 4.0e9, 1.5e9, 1250.0)
}

/// A 300-sphere network with `extra` keys (TOML lines).
fn spec(extra: &str) -> ResinNetworkSpec {
    let text = format!(
        "particles = 300\ndiameter = {D:e}\nmaterial = \"phenolic\"\npressure = 1e5\n\
         bonding_radius = {:e}\n{extra}",
        1.5 * D
    );
    toml::from_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

#[test]
fn the_packing_is_jammed_at_the_target_pressure_and_reproducible() {
    let s = spec("seed = 3");
    let (set, summary) = s.build(&phenolic()).unwrap();
    // Frictionless monodisperse spheres jam at random close packing, φ_J ≈ 0.64 (O'Hern et
    // al. 2003; finite N spreads it by about ±0.01), with the isostatic contact number 2d = 6
    // on the backbone, a little above at a finite pressure (Z − 6 ∝ (P/E*)^{1/3} for Hertz).
    assert!(
        (0.62..0.66).contains(&summary.packing_fraction),
        "{summary:?}"
    );
    assert!(
        (6.0..6.8).contains(&summary.contacts_per_backbone_particle),
        "{summary:?}"
    );
    assert!(summary.rattler_fraction < 0.05, "{summary:?}");
    assert!((0.5e5..=1e5).contains(&summary.pressure_pa), "{summary:?}");
    // Isotropic compression of a random packing: the pressure tensor is P times the identity
    // to within the sampling noise of 300 spheres.
    let tensor = summary.pressure_tensor_pa;
    for (a, row) in tensor.iter().enumerate() {
        for (b, p) in row.iter().enumerate() {
            let identity = if a == b { 1.0 } else { 0.0 };
            assert!(
                (p / summary.pressure_pa - identity).abs() < 0.25,
                "{summary:?}"
            );
        }
    }
    let trace = tensor[0][0] + tensor[1][1] + tensor[2][2];
    assert!((trace / 3.0 - summary.pressure_pa).abs() < 1e-9 * summary.pressure_pa);
    // The box holds the spheres at the reported packing fraction.
    let v = summary.box_length_m.iter().product::<f64>();
    let solid = 300.0 * std::f64::consts::PI * D.powi(3) / 6.0;
    assert!((solid / v - summary.packing_fraction).abs() < 1e-12);
    let (again, _) = s.build(&phenolic()).unwrap();
    assert_eq!(set, again, "the same seed gives the same network");
    let (other, _) = spec("seed = 4").build(&phenolic()).unwrap();
    assert_ne!(set.positions, other.positions);
}

/// Every pair (i < j) of `set` within `reach` by brute force over all pairs, minimum image.
fn brute_force_pairs(set: &ParticleSet, reach: f64) -> Vec<[usize; 2]> {
    let domain = set.domain();
    let n = set.positions.len();
    let mut pairs = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let r = domain.minimum_image(sub(set.positions[i], set.positions[j]));
            if norm(r) <= reach {
                pairs.push([i, j]);
            }
        }
    }
    pairs
}

#[test]
fn bonds_are_the_pairs_within_the_bonding_radius_and_grow_with_it() {
    let (set, summary) = spec("seed = 5").build(&phenolic()).unwrap();
    assert_eq!(set.bonds, brute_force_pairs(&set, 1.5 * D));
    let counts = set.bonds_per_particle();
    assert_eq!(summary.bond_histogram.iter().sum::<usize>(), 300);
    for (k, &n) in summary.bond_histogram.iter().enumerate() {
        assert_eq!(n, counts.iter().filter(|&&c| c == k).count());
    }
    assert!((summary.mean_bonds_per_particle - 2.0 * set.bonds.len() as f64 / 300.0).abs() < 1e-12);
    // Every touching pair is bonded: at least the contact number; seeds: 10–17 at R_b ≈ 1.5 D.
    assert!(
        (10.0..17.0).contains(&summary.mean_bonds_per_particle),
        "{summary:?}"
    );
    let mut last = 0.0;
    for ratio in [1.05, 1.2, 1.35, 1.5, 1.65] {
        let bonds = pairs_within(&set.positions, &set.domain(), ratio * D);
        assert_eq!(bonds, brute_force_pairs(&set, ratio * D));
        let mean = 2.0 * bonds.len() as f64 / 300.0;
        assert!(mean > last, "R_b = {ratio} D: ⟨N⟩ = {mean} after {last}");
        last = mean;
    }
}

#[test]
fn pores_reach_the_porosity_within_one_percent() {
    let mut pores = Vec::new();
    for (porosity, pore) in [(0.01, 0.5), (0.1, 0.5), (0.1, 1.5)] {
        let extra = format!(
            "seed = 6\nporosity = {porosity}\npore_radius = {:e}",
            pore * D
        );
        let (set, summary) = spec(&extra).build(&phenolic()).unwrap();
        assert!(
            (summary.porosity - porosity).abs() <= 0.01 * porosity,
            "{porosity}: {summary:?}"
        );
        assert_eq!(set.positions.len(), summary.particles);
        assert_eq!(
            summary.particles,
            300 - (porosity * 300.0_f64).round() as usize
        );
        assert!(summary.pores >= 1);
        pores.push(summary.pores);
        assert_eq!(set.bonds, brute_force_pairs(&set, 1.5 * D));
    }
    // A pore of radius 1.5 D holds about 0.64 (3)³ ≈ 17 spheres, one of 0.5 D at most one
    // or two: the same porosity takes far fewer large pores.
    assert!(3 * pores[2] < pores[1], "{pores:?}");
}

/// The nearest periodic image of the separation `d` in the box of `set`, by brute force over the
/// lattice shifts n ∈ {−1, 0, 1}³ of its edge vectors (any box, triclinic included).
fn nearest_image(set: &ParticleSet, d: [f64; 3]) -> [f64; 3] {
    let domain = set.domain();
    let mut best = d;
    for n in 0..27 {
        let shift = domain.from_fractional([n % 3, (n / 3) % 3, n / 9].map(|k| k as f64 - 1.0));
        let e = sub(d, shift);
        if norm(e) < norm(best) {
            best = e;
        }
    }
    best
}

#[test]
fn a_triclinic_box_packs_and_bonds_like_an_orthogonal_one() {
    let (set, summary) = spec("seed = 8\ntilt_factors = [0.3, -0.2, 0.25]")
        .build(&phenolic())
        .unwrap();
    let l = summary.box_length_m[0];
    let tilt = summary.box_tilt_m.expect("a triclinic box");
    for (t, f) in tilt.iter().zip([0.3, -0.2, 0.25]) {
        assert!((t / l - f).abs() < 1e-12, "{tilt:?}");
    }
    assert_eq!(set.periodic_box.tilt, Some(tilt));
    // Jammed as in the cube (the box shape does not change random close packing), isotropic.
    assert!(
        (0.62..0.66).contains(&summary.packing_fraction),
        "{summary:?}"
    );
    assert!(
        (6.0..6.8).contains(&summary.contacts_per_backbone_particle),
        "{summary:?}"
    );
    for (a, row) in summary.pressure_tensor_pa.iter().enumerate() {
        for (b, p) in row.iter().enumerate() {
            let identity = if a == b { 1.0 } else { 0.0 };
            assert!(
                (p / summary.pressure_pa - identity).abs() < 0.25,
                "{summary:?}"
            );
        }
    }
    // The bonds are the pairs within R_b over all periodic images of the tilted cell.
    let n = set.positions.len();
    let mut brute = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            if norm(nearest_image(&set, sub(set.positions[i], set.positions[j]))) <= 1.5 * D {
                brute.push([i, j]);
            }
        }
    }
    assert_eq!(set.bonds, brute);
    assert!(
        (10.0..17.0).contains(&summary.mean_bonds_per_particle),
        "{summary:?}"
    );
    let e = spec("tilt_factors = [0.6, 0.0, 0.0]").check().unwrap_err();
    assert_eq!(e.field, "tilt_factors");
}

#[test]
fn bad_keys_are_named() {
    let e = spec("porosity = 0.1").check().unwrap_err();
    assert_eq!(e.field, "pore_radius");
    let e = spec("porosity = 1.2\npore_radius = 1e-6")
        .check()
        .unwrap_err();
    assert_eq!(e.field, "porosity");
    let e = spec("start_packing_fraction = 0.7").check().unwrap_err();
    assert_eq!(e.field, "start_packing_fraction");
    let mut s = spec("");
    s.bonding_radius = 0.5 * D;
    assert_eq!(s.check().unwrap_err().field, "bonding_radius");
    s.bonding_radius = f64::NAN;
    assert_eq!(s.check().unwrap_err().field, "bonding_radius");
    let mut s = spec("");
    s.particles = 10;
    assert_eq!(s.check().unwrap_err().field, "particles");
}

#[test]
fn the_network_does_not_depend_on_the_thread_count() {
    // 600 spheres: more than one chunk of the parallel loops (512).
    let s = ResinNetworkSpec {
        particles: 600,
        ..spec("seed = 7")
    };
    let build = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| s.build(&phenolic()).unwrap())
    };
    assert_eq!(build(1), build(2));
}
