//! The assembled beam model: fibers as nodes and segments, their elements (segment stretch,
//! joint rotation, clamp joints), the degree-of-freedom layout, and the state carried between
//! steps (positions, twist angles and the segments' reference directors).
//!
//! DOF layout, fiber by fiber (a fiber's DOFs are one contiguous block):
//! `[x₀ y₀ z₀ θ₀  x₁ y₁ z₁ θ₁ … x_n y_n z_n  ψ_start ψ_end]` — node positions (m), one twist
//! angle per segment (rad), and the twist angles of the two end clamps (rad; always constrained,
//! used only where a clamp joint holds the end).

use super::beam::{self, Frame, JointLaw, Reference};
use crate::material::{CircularSection, Material};
use crate::math::ad::{Dual2, Real};
use crate::math::vector::{norm, perpendicular, sub};
use std::ops::Range;

/// Which two frames a joint connects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointEnds {
    /// Consecutive segments (a, b) of one fiber.
    Segments(usize, usize),
    /// The start clamp of a fiber and its first segment.
    ClampStart(usize),
    /// The last segment of a fiber and its end clamp.
    ClampEnd(usize),
}

/// A joint: its frames, its law, and its Voronoi length l̄ (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joint {
    pub ends: JointEnds,
    pub law: JointLaw,
    pub voronoi_length: f64,
}

/// One segment between two consecutive nodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub nodes: [usize; 2],
    pub rest_length: f64,
    pub fiber: usize,
}

/// A fiber's index ranges, material and section.
#[derive(Clone, Debug, PartialEq)]
pub struct FiberBlock {
    pub nodes: Range<usize>,
    pub segments: Range<usize>,
    pub dofs: Range<usize>,
    pub material: Material,
    pub section: CircularSection,
    /// Joints of this fiber (interior, plus clamps once attached).
    pub joints: Vec<Joint>,
    /// Clamp frames: tangent and director at the start and end (fixed in space; the clamp DOF
    /// twists them about their tangent).
    pub clamp_refs: [Reference; 2],
}

/// The beam model of a fiber set.
#[derive(Clone, Debug, PartialEq)]
pub struct BeamModel {
    pub fibers: Vec<FiberBlock>,
    pub segments: Vec<Segment>,
    /// First DOF (x) of each node.
    pub node_dof: Vec<usize>,
    /// Twist DOF of each segment.
    pub twist_dof: Vec<usize>,
    /// Number of DOFs.
    pub dofs: usize,
    /// Integrity 1 − D of each segment (1 = intact; see `line::damage`): scales the segment's
    /// stretch energy, and a joint's energy by the smaller integrity of its segments.
    pub integrity: Vec<f64>,
}

/// Positions, twists and reference directors.
#[derive(Clone, Debug, PartialEq)]
pub struct BeamState {
    pub q: Vec<f64>,
    pub refs: Vec<Reference>,
}

/// One element's contribution: energy, its DOFs, gradient and Hessian (dense, local).
#[derive(Clone, Debug)]
pub struct ElementEval {
    pub energy: f64,
    pub dofs: [usize; 11],
    pub len: usize,
    pub grad: [f64; 11],
    pub hess: [[f64; 11]; 11],
}

/// Input → DOF map of a joint: each of the 8 inputs (eₐ, θₐ, e_b, θ_b) is a sum of ≤ 2 signed DOFs.
type InputMap = [[(usize, f64); 2]; 8];
const NONE: (usize, f64) = (usize::MAX, 0.0);

impl BeamModel {
    /// Builds the model; `fibers` are (points, material, section, initial twist in rad over the
    /// fiber).
    /// The initial configuration is the stress-free reference.
    pub fn new(
        fibers: &[(Vec<[f64; 3]>, Material, CircularSection, f64)],
    ) -> (BeamModel, BeamState) {
        let mut model = BeamModel {
            fibers: Vec::new(),
            segments: Vec::new(),
            node_dof: Vec::new(),
            twist_dof: Vec::new(),
            dofs: 0,
            integrity: Vec::new(),
        };
        let mut q = Vec::new();
        let mut refs = Vec::new();
        for (f, (points, material, section, twist)) in fibers.iter().enumerate() {
            let n_seg = points.len() - 1;
            let node0 = model.node_dof.len();
            let seg0 = model.segments.len();
            let dof0 = model.dofs;
            let mut arc = 0.0;
            let total: f64 = points.windows(2).map(|w| norm(sub(w[1], w[0]))).sum();
            let mut u_prev: Option<Reference> = None;
            for (k, p) in points.iter().enumerate() {
                model.node_dof.push(dof0 + 4 * k);
                q.extend_from_slice(p);
                if k < n_seg {
                    let e = sub(points[k + 1], *p);
                    let l0 = norm(e);
                    let t = e.map(|c| c / l0);
                    // Bishop (twist-free) frame along the centerline, then the initial twist.
                    let u = match u_prev {
                        None => perpendicular(t),
                        Some(r) => beam::transport_value(t, &r),
                    };
                    let reference = Reference { t, u };
                    u_prev = Some(reference);
                    refs.push(reference);
                    let theta = twist * (arc + 0.5 * l0) / total;
                    arc += l0;
                    model.twist_dof.push(dof0 + 4 * k + 3);
                    q.push(theta);
                    model.segments.push(Segment {
                        nodes: [node0 + k, node0 + k + 1],
                        rest_length: l0,
                        fiber: f,
                    });
                }
            }
            // Clamp DOFs: start at the twist of the first / last segment (frames coincide).
            q.push(q[model.twist_dof[seg0]]);
            q.push(q[model.twist_dof[seg0 + n_seg - 1]]);
            let dof_end = q.len();
            let clamp_refs = [refs[seg0], refs[seg0 + n_seg - 1]];
            model.dofs = dof_end;
            let mut block = FiberBlock {
                nodes: node0..node0 + points.len(),
                segments: seg0..seg0 + n_seg,
                dofs: dof0..dof_end,
                material: material.clone(),
                section: *section,
                joints: Vec::new(),
                clamp_refs,
            };
            for s in seg0 + 1..seg0 + n_seg {
                let lbar =
                    0.5 * (model.segments[s - 1].rest_length + model.segments[s].rest_length);
                block.joints.push(Joint {
                    ends: JointEnds::Segments(s - 1, s),
                    law: joint_law(material, section, lbar),
                    voronoi_length: lbar,
                });
            }
            model.fibers.push(block);
        }
        model.integrity = vec![1.0; model.segments.len()];
        let state = BeamState { q, refs };
        // Rest angles: the reference configuration is stress-free.
        for f in 0..model.fibers.len() {
            for j in 0..model.fibers[f].joints.len() {
                let joint = model.fibers[f].joints[j];
                model.fibers[f].joints[j].law.rest_angle = model.joint_angle(&state, f, &joint);
            }
        }
        (model, state)
    }

    /// Clamps the start (`at_start`) or end of fiber `f`: adds the joint between the clamp frame
    /// and the end segment, with Voronoi length l₀/2, so the clamp acts at the end node.
    /// (Fix the end node's position and the clamp DOF with constraints.)
    pub fn clamp(&mut self, state: &BeamState, f: usize, at_start: bool) {
        let block = &self.fibers[f];
        let s = if at_start {
            block.segments.start
        } else {
            block.segments.end - 1
        };
        let lbar = 0.5 * self.segments[s].rest_length;
        let ends = if at_start {
            JointEnds::ClampStart(f)
        } else {
            JointEnds::ClampEnd(f)
        };
        let mut joint = Joint {
            ends,
            law: joint_law(&block.material, &block.section, lbar),
            voronoi_length: lbar,
        };
        joint.law.rest_angle = self.joint_angle(state, f, &joint);
        self.fibers[f].joints.push(joint);
    }

    /// DOF of the start (0) or end (1) clamp twist of fiber f.
    pub fn clamp_dof(&self, f: usize, end: usize) -> usize {
        self.fibers[f].dofs.end - 2 + end
    }

    /// Position of node n.
    pub fn position(&self, state: &BeamState, n: usize) -> [f64; 3] {
        let d = self.node_dof[n];
        [state.q[d], state.q[d + 1], state.q[d + 2]]
    }

    fn edge(&self, state: &BeamState, s: usize) -> [f64; 3] {
        let [a, b] = self.segments[s].nodes;
        sub(self.position(state, b), self.position(state, a))
    }

    /// Axial strain ε = |e|/l₀ − 1 of segment s.
    pub fn strain(&self, state: &BeamState, s: usize) -> f64 {
        norm(self.edge(state, s)) / self.segments[s].rest_length - 1.0
    }

    /// Material frame of segment s (plain values).
    pub fn frame(&self, state: &BeamState, s: usize) -> [[f64; 3]; 3] {
        beam::frame_value(
            self.edge(state, s),
            state.q[self.twist_dof[s]],
            &state.refs[s],
        )
    }

    /// Frame of a clamp (end 0 = start, 1 = end) of fiber f.
    fn clamp_frame_value(&self, state: &BeamState, f: usize, end: usize) -> [[f64; 3]; 3] {
        let r = self.fibers[f].clamp_refs[end];
        beam::frame_value(r.t, state.q[self.clamp_dof(f, end)], &r)
    }

    /// The unified deformation angle φ of a joint (rad, material components: twist, bend, bend).
    pub fn joint_angle(&self, state: &BeamState, f: usize, joint: &Joint) -> [f64; 3] {
        let (a, b) = match joint.ends {
            JointEnds::Segments(sa, sb) => (self.frame(state, sa), self.frame(state, sb)),
            JointEnds::ClampStart(_) => (
                self.clamp_frame_value(state, f, 0),
                self.frame(state, self.fibers[f].segments.start),
            ),
            JointEnds::ClampEnd(_) => (
                self.frame(state, self.fibers[f].segments.end - 1),
                self.clamp_frame_value(state, f, 1),
            ),
        };
        beam::angle_value(&a, &b)
    }

    /// Stretch element of segment s: W = ½ E A l₀ ε² on the 6 position DOFs of its nodes.
    pub fn stretch_element(&self, state: &BeamState, s: usize, block: &FiberBlock) -> ElementEval {
        let seg = &self.segments[s];
        let (energy, g, h) = beam::stretch(
            self.edge(state, s),
            seg.rest_length,
            self.integrity[s] * block.material.youngs_modulus * block.section.area(),
        );
        let mut out = ElementEval {
            energy,
            dofs: [usize::MAX; 11],
            len: 6,
            grad: [0.0; 11],
            hess: [[0.0; 11]; 11],
        };
        for c in 0..3 {
            out.dofs[c] = self.node_dof[seg.nodes[0]] + c;
            out.dofs[3 + c] = self.node_dof[seg.nodes[1]] + c;
            out.grad[c] = -g[c];
            out.grad[3 + c] = g[c];
            for d in 0..3 {
                out.hess[c][d] = h[c][d];
                out.hess[3 + c][3 + d] = h[c][d];
                out.hess[c][3 + d] = -h[c][d];
                out.hess[3 + c][d] = -h[c][d];
            }
        }
        out
    }

    /// Frame of segment s as jets in its 4 inputs (e, θ).
    pub fn segment_frame_jet(&self, state: &BeamState, s: usize) -> Frame<Dual2<4>> {
        let e = self.edge(state, s);
        let ev = [0, 1, 2].map(|c| Dual2::var(e[c], c));
        let theta = Dual2::var(state.q[self.twist_dof[s]], 3);
        beam::material_frame(ev, theta, &state.refs[s])
    }

    /// Input map of a segment frame: e = x_b − x_a, θ.
    fn segment_inputs(&self, s: usize) -> [[(usize, f64); 2]; 4] {
        let [a, b] = self.segments[s].nodes;
        let (da, db) = (self.node_dof[a], self.node_dof[b]);
        [
            [(db, 1.0), (da, -1.0)],
            [(db + 1, 1.0), (da + 1, -1.0)],
            [(db + 2, 1.0), (da + 2, -1.0)],
            [(self.twist_dof[s], 1.0), NONE],
        ]
    }

    /// Frame of a clamp as jets in 4 inputs (only the twist input 3 varies).
    fn clamp_frame_jet(&self, state: &BeamState, f: usize, end: usize) -> Frame<Dual2<4>> {
        let r = self.fibers[f].clamp_refs[end];
        beam::material_frame(
            r.t.map(Dual2::cst),
            Dual2::var(state.q[self.clamp_dof(f, end)], 3),
            &r,
        )
    }

    fn clamp_inputs(&self, f: usize, end: usize) -> [[(usize, f64); 2]; 4] {
        [
            [NONE; 2],
            [NONE; 2],
            [NONE; 2],
            [(self.clamp_dof(f, end), 1.0), NONE],
        ]
    }

    /// The 8 inputs of a joint (frame a: 0–3, frame b: 4–7) as DOF combinations.
    fn joint_inputs(&self, f: usize, joint: &Joint) -> InputMap {
        let (ma, mb) = match joint.ends {
            JointEnds::Segments(sa, sb) => (self.segment_inputs(sa), self.segment_inputs(sb)),
            JointEnds::ClampStart(_) => (
                self.clamp_inputs(f, 0),
                self.segment_inputs(self.fibers[f].segments.start),
            ),
            JointEnds::ClampEnd(_) => (
                self.segment_inputs(self.fibers[f].segments.end - 1),
                self.clamp_inputs(f, 1),
            ),
        };
        let mut map: InputMap = [[NONE; 2]; 8];
        map[..4].copy_from_slice(&ma);
        map[4..].copy_from_slice(&mb);
        map
    }

    /// Joint element W_j(φ) with exact gradient and Hessian on its ≤ 11 DOFs; `frames` holds the
    /// jets of the fiber's segment frames (index s − first segment).
    fn joint_element(
        &self,
        state: &BeamState,
        f: usize,
        joint: &Joint,
        frames: &[Frame<Dual2<4>>],
    ) -> ElementEval {
        let s0 = self.fibers[f].segments.start;
        let clamp;
        let (fa, fb) = match joint.ends {
            JointEnds::Segments(sa, sb) => (&frames[sa - s0], &frames[sb - s0]),
            JointEnds::ClampStart(_) => {
                clamp = self.clamp_frame_jet(state, f, 0);
                (&clamp, &frames[0])
            }
            JointEnds::ClampEnd(_) => {
                clamp = self.clamp_frame_jet(state, f, 1);
                (&frames[frames.len() - 1], &clamp)
            }
        };
        let phi = beam::unified_angle_disjoint(fa, fb);
        let w = joint.law.energy(&phi) * self.joint_integrity(f, joint);
        scatter_inputs(&w, &self.joint_inputs(f, joint))
    }

    /// Segments whose frames a joint connects (one for a clamp joint).
    pub fn joint_segments(&self, f: usize, joint: &Joint) -> ([usize; 2], usize) {
        let block = &self.fibers[f];
        match joint.ends {
            JointEnds::Segments(a, b) => ([a, b], 2),
            JointEnds::ClampStart(_) => ([block.segments.start; 2], 1),
            JointEnds::ClampEnd(_) => ([block.segments.end - 1; 2], 1),
        }
    }

    /// Integrity of a joint: the smaller integrity of the segments it connects.
    pub fn joint_integrity(&self, f: usize, joint: &Joint) -> f64 {
        let (segs, _) = self.joint_segments(f, joint);
        self.integrity[segs[0]].min(self.integrity[segs[1]])
    }

    /// Per segment, the bending moment |(M_b1, M_b2)| and the twisting moment |M_t| (N·m) of the
    /// joint law at the segment's end joints, each scaled by the joint's integrity, the larger of
    /// the two ends: `[bending, twist]`, for output. M = K (φ − φ₀) ([`JointLaw::moment`]).
    pub fn segment_moments(&self, state: &BeamState) -> [Vec<f64>; 2] {
        let mut bending = vec![0.0f64; self.segments.len()];
        let mut twist = vec![0.0f64; self.segments.len()];
        for (f, block) in self.fibers.iter().enumerate() {
            for joint in &block.joints {
                let m = joint.law.moment(self.joint_angle(state, f, joint));
                let k = self.joint_integrity(f, joint);
                let (ends, count) = self.joint_segments(f, joint);
                for &s in &ends[..count] {
                    bending[s] = bending[s].max(k * m[1].hypot(m[2]));
                    twist[s] = twist[s].max(k * m[0].abs());
                }
            }
        }
        [bending, twist]
    }

    /// Calls `visit` with every element of fiber f in a fixed order: segment stretches, then joints.
    pub fn for_each_element(
        &self,
        state: &BeamState,
        f: usize,
        mut visit: impl FnMut(&ElementEval),
    ) {
        let block = &self.fibers[f];
        for s in block.segments.clone() {
            visit(&self.stretch_element(state, s, block));
        }
        let frames: Vec<Frame<Dual2<4>>> = block
            .segments
            .clone()
            .map(|s| self.segment_frame_jet(state, s))
            .collect();
        for joint in &block.joints {
            visit(&self.joint_element(state, f, joint, &frames));
        }
    }

    /// Calls `visit` with the DOF list of every element of fiber f, in `for_each_element` order.
    pub fn for_each_element_dofs(&self, f: usize, mut visit: impl FnMut(&[usize])) {
        let block = &self.fibers[f];
        for s in block.segments.clone() {
            let [a, b] = self.segments[s].nodes;
            let (da, db) = (self.node_dof[a], self.node_dof[b]);
            visit(&[da, da + 1, da + 2, db, db + 1, db + 2]);
        }
        for joint in &block.joints {
            let (dofs, len) = local_dofs(&self.joint_inputs(f, joint));
            visit(&dofs[..len]);
        }
    }
}

/// Distinct DOFs of a joint in first-occurrence order, and the local index of each (input, term).
fn local_dofs_and_index(map: &InputMap) -> ([usize; 11], usize, [[usize; 2]; 8]) {
    let mut dofs = [usize::MAX; 11];
    let mut len = 0;
    let mut local = [[usize::MAX; 2]; 8];
    for i in 0..8 {
        for t in 0..2 {
            let (dof, _) = map[i][t];
            if dof == usize::MAX {
                continue;
            }
            local[i][t] = match dofs[..len].iter().position(|&d| d == dof) {
                Some(k) => k,
                None => {
                    dofs[len] = dof;
                    len += 1;
                    len - 1
                }
            };
        }
    }
    (dofs, len, local)
}

fn local_dofs(map: &InputMap) -> ([usize; 11], usize) {
    let (dofs, len, _) = local_dofs_and_index(map);
    (dofs, len)
}

/// Maps a jet over the 8 joint inputs onto the element DOFs: g_d = Σ cᵢ gᵢ, H = Bᵀ H B.
fn scatter_inputs(w: &Dual2<8>, map: &InputMap) -> ElementEval {
    let (dofs, len, local) = local_dofs_and_index(map);
    let h = w.hessian();
    let mut out = ElementEval {
        energy: w.v,
        dofs,
        len,
        grad: [0.0; 11],
        hess: [[0.0; 11]; 11],
    };
    for i in 0..8 {
        for t in 0..2 {
            let (ki, ci) = (local[i][t], map[i][t].1);
            if ki == usize::MAX {
                continue;
            }
            out.grad[ki] += ci * w.g[i];
            for j in 0..8 {
                for u in 0..2 {
                    let (kj, cj) = (local[j][u], map[j][u].1);
                    if kj != usize::MAX {
                        out.hess[ki][kj] += ci * cj * h[i][j];
                    }
                }
            }
        }
    }
    out
}

/// Joint law of a section at Voronoi length l̄: k_t = G J / l̄, k_b = E I / l̄, zero rest angle.
fn joint_law(material: &Material, section: &CircularSection, lbar: f64) -> JointLaw {
    JointLaw {
        twist_stiffness: material.shear_modulus * section.polar_moment() / lbar,
        bend_stiffness: material.youngs_modulus * section.second_moment() / lbar,
        rest_angle: [0.0; 3],
    }
}
