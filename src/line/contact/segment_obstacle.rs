//! Rigid obstacles (cylinder, plane) against one beam segment: capstans, indenters, platens.
//!
//! The same penalty law and friction as fiber–fiber contact ([`crate::line::contact::segment_segment`],
//! [`crate::line::contact::friction`]), integrated along the segment x(s) = (1 − s) x0 + s x1 only
//! (one-sided, weight factor 1):
//! - **Cylinder** (axis through `point` along `axis`, radius R; infinite, or finite from `point`
//!   to `point + length · axis` with the same smooth C² end ramp as a fiber segment):
//!   g(s) = |(I − â âᵀ)(x(s) − point)| − (r + R); the fiber stays outside.
//! - **Plane** (through `point`, unit `normal` pointing into the free side):
//!   g(s) = (x(s) − point)·n̂ − r; linear in s, so the active interval and the split at g = 0 are
//!   exact.
//!
//! Energy Π = ∫ ψ(g) dℓ, force −∂Π/∂X and tangent ∂²Π/∂X² on the 6 node coordinates (x0, x1).
//! An obstacle moves by translation: pass its current and committed placements to friction.

use crate::line::contact::broad_phase::ContactSegment;
use crate::line::contact::friction::{
    return_mapping, FrictionHistory, FrictionKey, FrictionPoint, Partner,
};
use crate::line::contact::segment_segment::{
    side_points, Axis, ContactSettings, Need, QuadraturePoint, Side,
};
use crate::math::ad::{constant_nodes, seed_nodes, Dual1, Dual2, Real};
use crate::math::quadrature::gauss_rule;
use crate::math::vector::{dot, lerp, scale, sub, unit, values, Vec3};
use serde::{Deserialize, Serialize};

/// A rigid obstacle. Case-file form: `kind = "cylinder"` or `kind = "plane"` plus the fields.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Obstacle {
    Cylinder {
        /// A point on the axis (the start of a finite cylinder), m.
        point: [f64; 3],
        /// Axis direction (normalised internally).
        axis: [f64; 3],
        /// R, m.
        radius: f64,
        /// Length along `axis` from `point`, m; absent = infinite.
        #[serde(default)]
        length: Option<f64>,
    },
    Plane {
        /// A point of the plane, m.
        point: [f64; 3],
        /// Normal pointing into the free side (normalised internally).
        normal: [f64; 3],
    },
}

/// A bad `[[obstacle]]` entry; the message names the field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ObstacleError {
    #[error("obstacle.point: must be three finite numbers (m)")]
    Point,
    #[error("obstacle.axis: must be a nonzero finite vector")]
    Axis,
    #[error("obstacle.radius: must be > 0 (m)")]
    Radius,
    #[error("obstacle.length: must be > 0 (m), or omitted for an infinite cylinder")]
    Length,
    #[error("obstacle.normal: must be a nonzero finite vector")]
    Normal,
}

impl Obstacle {
    /// Checks the obstacle; the error names the field.
    pub fn validate(&self) -> Result<(), ObstacleError> {
        let finite = |v: &[f64; 3]| v.iter().all(|c| c.is_finite());
        let nonzero = |v: &[f64; 3]| finite(v) && dot(*v, *v) > 0.0;
        match self {
            Obstacle::Cylinder {
                point,
                axis,
                radius,
                length,
            } => {
                if !finite(point) {
                    return Err(ObstacleError::Point);
                }
                if !nonzero(axis) {
                    return Err(ObstacleError::Axis);
                }
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(ObstacleError::Radius);
                }
                if let Some(l) = length {
                    if !(l.is_finite() && *l > 0.0) {
                        return Err(ObstacleError::Length);
                    }
                }
            }
            Obstacle::Plane { point, normal } => {
                if !finite(point) {
                    return Err(ObstacleError::Point);
                }
                if !nonzero(normal) {
                    return Err(ObstacleError::Normal);
                }
            }
        }
        Ok(())
    }

    /// The reference point that moves with the obstacle, m.
    pub fn point(&self) -> [f64; 3] {
        match self {
            Obstacle::Cylinder { point, .. } | Obstacle::Plane { point, .. } => *point,
        }
    }

    /// The obstacle translated by `d` (m).
    pub fn translated(&self, d: [f64; 3]) -> Obstacle {
        let mut o = *self;
        match &mut o {
            Obstacle::Cylinder { point, .. } | Obstacle::Plane { point, .. } => {
                *point = std::array::from_fn(|c| point[c] + d[c]);
            }
        }
        o
    }
}

/// Quadrature points of segment `x0 → x1` (radius r) against the obstacle. `s_a` is the
/// parameter on the segment, `s_b` the axial parameter on a cylinder (0 for a plane).
pub fn obstacle_points<T: Real>(
    x0: Vec3<T>,
    x1: Vec3<T>,
    radius: f64,
    obstacle: &Obstacle,
    settings: &ContactSettings,
    need: Need,
) -> Vec<QuadraturePoint<T>> {
    let law = settings.law();
    let rule = gauss_rule(settings.gauss_points);
    let mut out = Vec::new();
    match *obstacle {
        Obstacle::Cylinder {
            point,
            axis,
            radius: rc,
            length,
        } => {
            let a = unit(axis);
            let l = length.unwrap_or(1.0);
            let line = Axis {
                y0: point.map(T::cst),
                y1: std::array::from_fn(|c| T::cst(point[c] + l * a[c])),
                blended: length.is_some(),
            };
            side_points(
                Side::AOnB,
                x0,
                x1,
                &line,
                radius + rc,
                1.0,
                &law,
                &rule,
                need,
                &mut out,
            );
        }
        Obstacle::Plane { point, normal } => {
            let n = unit(normal).map(T::cst);
            let p = point.map(T::cst);
            let len = dot(sub(x1, x0), sub(x1, x0)).sqrt();
            // g(s) = g0 + g1 s.
            let g0 = dot(sub(x0, p), n) - radius;
            let g1 = dot(sub(x1, x0), n);
            let gb = law.regularisation_gap;
            let root = |g: f64| (-g0 + g) / g1;
            let (mut lo, mut hi) = (T::cst(0.0), T::cst(1.0));
            if g1.val() == 0.0 {
                if g0.val() >= gb {
                    return out;
                }
            } else if g1.val() > 0.0 {
                let r = root(gb);
                hi = if r.val() < hi.val() { r } else { hi };
            } else {
                let r = root(gb);
                lo = if r.val() > lo.val() { r } else { lo };
            }
            if hi.val() <= lo.val() {
                return out;
            }
            let mut breaks = vec![lo];
            if g1.val() != 0.0 {
                let r0 = root(0.0);
                if r0.val() > lo.val() && r0.val() < hi.val() {
                    breaks.push(r0);
                }
            }
            breaks.push(hi);
            for piece in breaks.windows(2) {
                let span = piece[1] - piece[0];
                for &(xi, omega) in rule.iter() {
                    let s = piece[0] + span * xi;
                    let gap = g0 + g1 * s;
                    out.push(QuadraturePoint {
                        side: Side::AOnB,
                        s_a: s,
                        s_b: T::cst(0.0),
                        gap,
                        normal: n,
                        weight: len * span * omega,
                        traction: law.traction_of(gap),
                        energy_density: law.energy_of(gap),
                    });
                }
            }
        }
    }
    out
}

/// Energy, force and tangent of one segment against an obstacle; DOF order (x0, x1) × (x, y, z).
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentResponse {
    /// Π, J.
    pub energy: f64,
    /// −∂Π/∂X, N.
    pub force: [f64; 6],
    /// ∂²Π/∂X², N/m.
    pub tangent: [[f64; 6]; 6],
}

/// Contact energy Π of a segment against an obstacle (J).
pub fn obstacle_energy<T: Real>(
    x: &[Vec3<T>],
    radius: f64,
    obstacle: &Obstacle,
    settings: &ContactSettings,
) -> T {
    obstacle_points(x[0], x[1], radius, obstacle, settings, Need::Energy)
        .iter()
        .fold(T::cst(0.0), |e, q| e + q.energy_density * q.weight)
}

/// Normal contact of segment `nodes = [x0, x1]` (radius m) with an obstacle; `None` if apart.
pub fn segment_obstacle_contact(
    nodes: &[[f64; 3]; 2],
    radius: f64,
    obstacle: &Obstacle,
    settings: &ContactSettings,
) -> Option<SegmentResponse> {
    let plain = constant_nodes::<f64>(nodes);
    if obstacle_points(plain[0], plain[1], radius, obstacle, settings, Need::Energy).is_empty() {
        return None;
    }
    let x = seed_nodes::<6, 6>(nodes);
    let e: Dual2<6> = obstacle_energy(&x, radius, obstacle, settings);
    Some(SegmentResponse {
        energy: e.v,
        force: e.g.map(|g| -g),
        tangent: e.hessian(),
    })
}

/// Energy and force of segment `nodes` against an obstacle without the tangent (gradient-only
/// AD over the 6 coordinates; bit-identical to [`segment_obstacle_contact`]); `None` if apart.
pub fn segment_obstacle_contact_force(
    nodes: &[[f64; 3]; 2],
    radius: f64,
    obstacle: &Obstacle,
    settings: &ContactSettings,
) -> Option<(f64, [f64; 6])> {
    let plain = constant_nodes::<f64>(nodes);
    if obstacle_points(plain[0], plain[1], radius, obstacle, settings, Need::Energy).is_empty() {
        return None;
    }
    let x = seed_nodes::<6, 0>(nodes);
    let e: Dual1<6> = obstacle_energy(&x, radius, obstacle, settings);
    Some((e.v, e.g.map(|g| -g)))
}

/// Friction of one segment against an obstacle; DOF order (x0, x1).
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentFriction {
    /// N.
    pub force: [f64; 6],
    /// −∂force/∂X, N/m (non-symmetric).
    pub tangent: [[f64; 6]; 6],
    /// ½ k_t |e|² W summed, J.
    pub stick_energy: f64,
    pub trial: Vec<(FrictionKey, FrictionPoint)>,
}

/// How far (m) from a committed friction point of a segment–obstacle pair a new quadrature point
/// may lie and still take its state: the fiber radius plus the cylinder's (or, for a plane, the
/// fiber's) radius.
pub fn friction_reach(segment: &ContactSegment, obstacle: &Obstacle) -> f64 {
    segment.radius
        + match obstacle {
            Obstacle::Cylinder { radius, .. } => *radius,
            Obstacle::Plane { .. } => segment.radius,
        }
}

/// Friction of `segment` (current nodes `x`, committed `x_n`) against obstacle number
/// `obstacle_id`, currently at `obstacle` and at `obstacle_n` at the last commit.
#[allow(clippy::too_many_arguments)]
pub fn segment_obstacle_friction(
    x: &[[f64; 3]; 2],
    x_n: &[[f64; 3]; 2],
    segment: &ContactSegment,
    obstacle: &Obstacle,
    obstacle_n: &Obstacle,
    obstacle_id: usize,
    history: &FrictionHistory,
    settings: &ContactSettings,
) -> Option<SegmentFriction> {
    let plain = constant_nodes::<f64>(x);
    if settings.mu_static == 0.0
        || obstacle_points(
            plain[0],
            plain[1],
            segment.radius,
            obstacle,
            settings,
            Need::Energy,
        )
        .is_empty()
    {
        return None;
    }
    let xd = seed_nodes::<6, 0>(x);
    let xn = constant_nodes(x_n);
    let moved = sub(obstacle.point(), obstacle_n.point()).map(Dual1::<6>::cst);
    let reach = friction_reach(segment, obstacle);
    let key = (segment.fiber, Partner::Obstacle(obstacle_id));
    let mut force = [Dual1::<6>::cst(0.0); 6];
    let mut stick_energy = 0.0;
    let mut trial = Vec::new();
    for q in obstacle_points(xd[0], xd[1], segment.radius, obstacle, settings, Need::All) {
        let s = q.s_a;
        let on_fiber = lerp(xd[0], xd[1], s);
        let du = sub(sub(on_fiber, lerp(xn[0], xn[1], s)), moved);
        let sigma = segment.index as f64 + s.val();
        let committed = history.lookup(key, sigma, values(on_fiber), reach);
        let (e, sliding) = return_mapping(committed, q.normal, du, q.traction, settings);
        let f = scale(e, q.weight * (-settings.stick_stiffness));
        for c in 0..3 {
            force[c] = force[c] - f[c] * (s - 1.0);
            force[3 + c] = force[3 + c] + f[c] * s;
        }
        let ev = values(e);
        stick_energy += 0.5 * settings.stick_stiffness * dot(ev, ev) * q.weight.val();
        trial.push((
            key,
            FrictionPoint {
                sigma,
                position: values(on_fiber),
                elastic_slip: ev,
                sliding,
            },
        ));
    }
    Some(SegmentFriction {
        force: force.map(|f| f.v),
        tangent: std::array::from_fn(|i| force[i].g.map(|g| -g)),
        stick_energy,
        trial,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::line::contact::friction::history_from_trial;

    fn settings() -> ContactSettings {
        crate::line::contact::segment_segment::tests::friction_settings()
    }

    fn obstacles() -> Vec<Obstacle> {
        vec![
            Obstacle::Cylinder {
                point: [0.1, -2.0, -0.5],
                axis: [0.1, 1.0, 0.05],
                radius: 0.5,
                length: None,
            },
            Obstacle::Cylinder {
                point: [0.05, -0.3, -0.5],
                axis: [0.0, 1.0, 0.0],
                radius: 0.5,
                length: Some(0.45),
            },
            Obstacle::Plane {
                point: [0.0, 0.0, 0.0],
                normal: [0.05, -0.1, 1.0],
            },
        ]
    }

    fn unflat(x: &[f64; 6]) -> [[f64; 3]; 2] {
        [[x[0], x[1], x[2]], [x[3], x[4], x[5]]]
    }

    #[test]
    fn obstacle_tangents_match_finite_differences() {
        let s = settings();
        let r = 0.1;
        for (k, ob) in obstacles().iter().enumerate() {
            for tilt in [0.0f64, 0.07, 0.5, 1.3] {
                let nodes = [
                    [-0.5 * tilt.cos(), -0.5 * tilt.sin(), 0.092],
                    [0.5 * tilt.cos(), 0.5 * tilt.sin(), 0.089],
                ];
                let res = segment_obstacle_contact(&nodes, r, ob, &s).expect("in contact");
                let x: [f64; 6] = std::array::from_fn(|i| nodes[i / 3][i % 3]);
                let h = 1e-6;
                let fmax = res.force.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let kmax = res
                    .tangent
                    .iter()
                    .flatten()
                    .fold(0.0f64, |m, v| m.max(v.abs()));
                for i in 0..6 {
                    let (mut xp, mut xm) = (x, x);
                    xp[i] += h;
                    xm[i] -= h;
                    let en = |x: &[f64; 6]| {
                        obstacle_energy(&constant_nodes::<f64>(&unflat(x)), r, ob, &s)
                    };
                    let fd = -(en(&xp) - en(&xm)) / (2.0 * h);
                    assert!(
                        (fd - res.force[i]).abs() < 1e-6 * fmax,
                        "obstacle {k} tilt {tilt}"
                    );
                    let fp = segment_obstacle_contact(&unflat(&xp), r, ob, &s)
                        .unwrap()
                        .force;
                    let fm = segment_obstacle_contact(&unflat(&xm), r, ob, &s)
                        .unwrap()
                        .force;
                    for j in 0..6 {
                        let fd = -(fp[j] - fm[j]) / (2.0 * h);
                        assert!(
                            (fd - res.tangent[j][i]).abs() < 1e-5 * kmax,
                            "obstacle {k} tilt {tilt} K[{j}][{i}]: {fd} vs {}",
                            res.tangent[j][i]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn tilted_segment_on_a_platen_carries_the_exact_integral() {
        // g(s) = g0 + g1 s  ⇒  ∫ p dℓ = L (ψ(g0) − ψ(g0 + g1)) / g1 (exact).
        let s = settings();
        let law = s.law();
        let plane = Obstacle::Plane {
            point: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        };
        let (r, len) = (0.1, 2.0);
        for (z0, z1) in [(0.09, 0.09), (0.07, 0.115), (0.05, 0.2), (0.11, 0.13)] {
            let nodes = [
                [0.0, 0.0, z0],
                [(len * len - (z1 - z0) * (z1 - z0)).sqrt(), 0.0, z1],
            ];
            let f = segment_obstacle_contact(&nodes, r, &plane, &s)
                .map_or(0.0, |res| res.force[2] + res.force[5]);
            let (g0, g1) = (z0 - r, z1 - z0);
            let exact = if g1 == 0.0 {
                law.traction(g0).0 * len
            } else {
                len * (law.energy(g0) - law.energy(g0 + g1)) / g1
            };
            assert!(
                (f - exact).abs() <= 1e-9 * exact.abs().max(1e-12),
                "{z0},{z1}: {f} vs {exact}"
            );
        }
    }

    #[test]
    fn segment_along_a_cylinder_carries_the_line_load() {
        let s = settings();
        let cyl = Obstacle::Cylinder {
            point: [0.0, 0.0, -0.5],
            axis: [1.0, 0.0, 0.0],
            radius: 0.5,
            length: None,
        };
        let depth = 0.01;
        let nodes = [[-0.7, 0.0, 0.1 - depth], [0.7, 0.0, 0.1 - depth]];
        let res = segment_obstacle_contact(&nodes, 0.1, &cyl, &s).unwrap();
        let expected = s.law().traction(-depth).0 * 1.4;
        assert!(((res.force[2] + res.force[5]) - expected).abs() < 1e-10 * expected);
    }

    #[test]
    fn friction_on_an_obstacle_has_a_consistent_tangent_and_slides_at_mu_p() {
        let s = settings();
        let seg = ContactSegment {
            nodes: [0, 1],
            radius: 0.1,
            fiber: 0,
            index: 0,
            piece: 0,
        };
        for ob in obstacles() {
            let at = |dx: f64, dy: f64| [[-0.5 + dx, dy, 0.09], [0.5 + dx, 0.2 + dy, 0.088]];
            let ob_n = ob.translated([0.0, 0.0, 0.0]);
            let first = segment_obstacle_friction(
                &at(1e-6, 0.0),
                &at(0.0, 0.0),
                &seg,
                &ob,
                &ob_n,
                0,
                &FrictionHistory::default(),
                &s,
            )
            .unwrap();
            let h = history_from_trial(first.trial);
            for (dx, dy) in [(3e-6, 1e-6), (0.01, 0.02)] {
                let x = at(dx, dy);
                let xn = at(1e-6, 0.0);
                let res = segment_obstacle_friction(&x, &xn, &seg, &ob, &ob_n, 0, &h, &s).unwrap();
                let kmax = res
                    .tangent
                    .iter()
                    .flatten()
                    .fold(0.0f64, |m, v| m.max(v.abs()));
                // Much smaller than the elastic slip (~1e-6 m): slip directions e/|e| vary on that scale.
                let step = 1e-8;
                for i in 0..6 {
                    let (mut xp, mut xm) = (x, x);
                    xp[i / 3][i % 3] += step;
                    xm[i / 3][i % 3] -= step;
                    let fp = segment_obstacle_friction(&xp, &xn, &seg, &ob, &ob_n, 0, &h, &s)
                        .unwrap()
                        .force;
                    let fm = segment_obstacle_friction(&xm, &xn, &seg, &ob, &ob_n, 0, &h, &s)
                        .unwrap()
                        .force;
                    for j in 0..6 {
                        let fd = -(fp[j] - fm[j]) / (2.0 * step);
                        assert!(
                            (fd - res.tangent[j][i]).abs() < 1e-5 * kmax,
                            "{ob:?} {dx}: K[{j}][{i}] {fd} vs {} (max {kmax})",
                            res.tangent[j][i]
                        );
                    }
                }
                if dx > 1e-3 {
                    // Full slip: |friction| = μ Σ p W at every point; the total tangential force
                    // equals μ Σ p W when all points slide in the same direction (planar case).
                    let pts = obstacle_points(
                        constant_nodes::<f64>(&x)[0],
                        constant_nodes::<f64>(&x)[1],
                        0.1,
                        &ob,
                        &s,
                        Need::All,
                    );
                    assert!(res.trial.iter().all(|(_, p)| p.sliding));
                    if let Obstacle::Plane { .. } = ob {
                        let mu_p: f64 = pts
                            .iter()
                            .map(|q| s.mu_kinetic * q.traction * q.weight)
                            .sum();
                        let n = unit([0.05, -0.1, 1.0]);
                        let f: [f64; 3] = std::array::from_fn(|c| res.force[c] + res.force[3 + c]);
                        let ft = sub(f, scale(n, dot(n, f)));
                        assert!((dot(ft, ft).sqrt() - mu_p).abs() < 1e-9 * mu_p);
                    }
                }
            }
        }
    }

    #[test]
    fn moving_platen_drags_a_sticking_segment() {
        // The platen translates tangentially by d with the segment fixed: the friction force on
        // the segment points along the platen's motion (opposes the relative slip).
        let s = settings();
        let seg = ContactSegment {
            nodes: [0, 1],
            radius: 0.1,
            fiber: 0,
            index: 0,
            piece: 0,
        };
        let plane = Obstacle::Plane {
            point: [0.0, 0.0, 0.0],
            normal: [0.0, 0.0, 1.0],
        };
        let x = [[-0.5, 0.0, 0.09], [0.5, 0.0, 0.09]];
        let moved = plane.translated([1e-6, 0.0, 0.0]);
        let r = segment_obstacle_friction(
            &x,
            &x,
            &seg,
            &moved,
            &plane,
            0,
            &FrictionHistory::default(),
            &s,
        )
        .unwrap();
        let fx = r.force[0] + r.force[3];
        let expected = s.stick_stiffness * 1e-6 * 1.0;
        assert!(
            (fx - expected).abs() < 1e-9 * expected,
            "{fx} vs {expected}"
        );
    }

    #[test]
    fn invalid_obstacles_are_rejected() {
        let bad = Obstacle::Cylinder {
            point: [0.0; 3],
            axis: [0.0; 3],
            radius: 1.0,
            length: None,
        };
        assert!(bad.validate().unwrap_err().to_string().contains("axis"));
        let parsed: Result<Obstacle, _> = toml::from_str(
            "kind = \"plane\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nradius = 1.0",
        );
        assert!(parsed.is_err());
        let ok: Obstacle = toml::from_str(
            "kind = \"cylinder\"\npoint = [0.0, 0.0, 0.0]\naxis = [0.0, 0.0, 1.0]\nradius = 1.0",
        )
        .unwrap();
        assert!(ok.validate().is_ok());
    }
}
