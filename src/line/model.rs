//! The assembled beam model: fibers as nodes and segments, their elements (segment stretch,
//! joint rotation, clamp joints), the degree-of-freedom layout, and the state carried between
//! steps (positions, twist angles and the segments' reference directors).
//!
//! DOF layout, fiber by fiber (a fiber's DOFs are one contiguous block):
//! `[x₀ y₀ z₀ θ₀  x₁ y₁ z₁ θ₁ … x_n y_n z_n  ψ_start ψ_end]` — node positions (m), one twist
//! angle per segment (rad), and the twist angles of the two end clamps (rad; always constrained,
//! used only where a clamp joint holds the end).

use super::beam::{self, FrameJet, JointJet, JointLaw, Reference};
use crate::material::{CircularSection, Material};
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

impl ElementEval {
    /// No element yet (a buffer that the element kernels fill).
    pub const EMPTY: ElementEval = ElementEval {
        energy: 0.0,
        dofs: [usize::MAX; 11],
        len: 0,
        grad: [0.0; 11],
        hess: [[0.0; 11]; 11],
    };
}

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
    fn stretch_element(
        &self,
        state: &BeamState,
        s: usize,
        block: &FiberBlock,
        out: &mut ElementEval,
    ) {
        let seg = &self.segments[s];
        let (energy, g, h) = beam::stretch(
            self.edge(state, s),
            seg.rest_length,
            self.integrity[s] * block.material.youngs_modulus * block.section.area(),
        );
        out.energy = energy;
        out.len = 6;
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
    }

    /// Writes the frame of segment s and its derivatives in (e, θ) into `out`.
    fn segment_frame_jet(&self, state: &BeamState, s: usize, second: bool, out: &mut FrameJet) {
        out.segment(
            self.edge(state, s),
            state.q[self.twist_dof[s]],
            &state.refs[s],
            second,
        );
    }

    /// DOFs [x_tail, θ, x_head] of segment s.
    fn segment_dofs(&self, s: usize) -> [usize; 7] {
        let [a, b] = self.segments[s].nodes;
        let (da, db) = (self.node_dof[a], self.node_dof[b]);
        [da, da + 1, da + 2, self.twist_dof[s], db, db + 1, db + 2]
    }

    /// The local DOFs of a joint and its inputs in terms of them.
    fn joint_dofs(&self, f: usize, joint: &Joint) -> JointDofs {
        let mut dofs = [usize::MAX; 11];
        let block = &self.fibers[f];
        let (len, terms) = match joint.ends {
            JointEnds::Segments(sa, sb) => {
                debug_assert_eq!(self.segments[sa].nodes[1], self.segments[sb].nodes[0]);
                let (a, b) = (self.segment_dofs(sa), self.segment_dofs(sb));
                dofs[..7].copy_from_slice(&a);
                dofs[7..11].copy_from_slice(&b[3..]);
                (11, &InputTerms::SEGMENTS)
            }
            JointEnds::ClampStart(_) => {
                dofs[..7].copy_from_slice(&self.segment_dofs(block.segments.start));
                dofs[7] = self.clamp_dof(f, 0);
                (8, &InputTerms::CLAMP_START)
            }
            JointEnds::ClampEnd(_) => {
                dofs[..7].copy_from_slice(&self.segment_dofs(block.segments.end - 1));
                dofs[7] = self.clamp_dof(f, 1);
                (8, &InputTerms::CLAMP_END)
            }
        };
        JointDofs { dofs, len, terms }
    }

    /// Joint element κ W_j(φ) with exact gradient and (with `tangent`) Hessian on its ≤ 11 DOFs,
    /// by the closed-form kernel [`beam::joint_jet`]; `frames` holds the fiber's segment frames.
    fn joint_element(
        &self,
        state: &BeamState,
        f: usize,
        joint: &Joint,
        frames: &mut FrameCache,
        tangent: bool,
        out: &mut ElementEval,
    ) {
        let block = &self.fibers[f];
        let (fa, fb) = match joint.ends {
            JointEnds::Segments(sa, sb) => {
                let ia = frames.fetch(self, state, sa, usize::MAX);
                let ib = frames.fetch(self, state, sb, sa);
                (&frames.segments[ia], &frames.segments[ib])
            }
            JointEnds::ClampStart(_) => {
                let s = frames.fetch(self, state, block.segments.start, usize::MAX);
                frames
                    .clamp
                    .clamp_frame(state.q[self.clamp_dof(f, 0)], &block.clamp_refs[0]);
                (&frames.clamp, &frames.segments[s])
            }
            JointEnds::ClampEnd(_) => {
                let s = frames.fetch(self, state, block.segments.end - 1, usize::MAX);
                frames
                    .clamp
                    .clamp_frame(state.q[self.clamp_dof(f, 1)], &block.clamp_refs[1]);
                (&frames.segments[s], &frames.clamp)
            }
        };
        let jet = beam::joint_jet(&joint.law, self.joint_integrity(f, joint), fa, fb, tangent);
        self.joint_dofs(f, joint).to_element(&jet, tangent, out);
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

    /// Calls `visit` with every element of fiber f in a fixed order: segment stretches, then
    /// joints; with `tangent`, the elements carry their Hessians (else only energy and gradient).
    pub fn for_each_element(
        &self,
        state: &BeamState,
        f: usize,
        tangent: bool,
        mut visit: impl FnMut(&ElementEval),
    ) {
        let block = &self.fibers[f];
        let mut element = ElementEval::EMPTY;
        for s in block.segments.clone() {
            self.stretch_element(state, s, block, &mut element);
            visit(&element);
        }
        let mut frames = FrameCache::new(tangent);
        for joint in &block.joints {
            self.joint_element(state, f, joint, &mut frames, tangent, &mut element);
            visit(&element);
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
            let map = self.joint_dofs(f, joint);
            visit(&map.dofs[..map.len]);
        }
    }
}

/// The frame jets of a fiber's joints as they are visited in order: the two most recent segment
/// frames (consecutive joints share one) and a clamp frame.
struct FrameCache {
    segments: [FrameJet; 2],
    /// Segment held in each slot (`usize::MAX`: none).
    held: [usize; 2],
    clamp: FrameJet,
    /// Whether the jets carry second derivatives.
    second: bool,
}

impl FrameCache {
    /// An empty cache; `second`: the jets carry second derivatives.
    fn new(second: bool) -> FrameCache {
        FrameCache {
            segments: [FrameJet::ZERO; 2],
            held: [usize::MAX; 2],
            clamp: FrameJet::ZERO,
            second,
        }
    }

    /// Slot of segment s's frame, computed into the slot not holding segment `keep` if absent.
    fn fetch(&mut self, model: &BeamModel, state: &BeamState, s: usize, keep: usize) -> usize {
        if let Some(i) = self.held.iter().position(|&h| h == s) {
            return i;
        }
        let i = usize::from(self.held[0] == keep);
        model.segment_frame_jet(state, s, self.second, &mut self.segments[i]);
        self.held[i] = s;
        i
    }
}

/// How the local DOFs of a kind of joint enter its 8 inputs (eₐ, θₐ, e_b, θ_b): local DOF k
/// enters [(i₀, c₀), (i₁, c₁)] with signs c (c₁ = 0 where it enters one input), so
/// ∂/∂q_k = Σ c ∂/∂x_i.
struct InputTerms([[(usize, f64); 2]; 11]);

impl InputTerms {
    /// Consecutive segments: local DOFs [x₀, θₐ, x₁, θ_b, x₂].
    const SEGMENTS: InputTerms = InputTerms::NONE.segment_frame(0, 0).segment_frame(1, 4);
    /// Start clamp (frame a) and first segment: [x₀, θ, x₁, ψ_start].
    const CLAMP_START: InputTerms = InputTerms::NONE.clamp_frame(0, 7).segment_frame(1, 0);
    /// Last segment and end clamp (frame b): [x₀, θ, x₁, ψ_end].
    const CLAMP_END: InputTerms = InputTerms::NONE.segment_frame(0, 0).clamp_frame(1, 7);
    const NONE: InputTerms = InputTerms([[(0, 0.0); 2]; 11]);

    /// Frame `frame` (0 = a, 1 = b) on a segment whose DOFs [x_tail, θ, x_head] are local
    /// `at..at + 7`: e = x_head − x_tail, θ.
    const fn segment_frame(self, frame: usize, at: usize) -> InputTerms {
        let mut terms = self;
        let mut c = 0;
        while c < 3 {
            terms = terms
                .enter(at + c, 4 * frame + c, -1.0)
                .enter(at + 4 + c, 4 * frame + c, 1.0);
            c += 1;
        }
        terms.enter(at + 3, 4 * frame + 3, 1.0)
    }

    /// Frame `frame` on a clamp whose twist DOF is local `at` (its edge inputs are fixed).
    const fn clamp_frame(self, frame: usize, at: usize) -> InputTerms {
        self.enter(at, 4 * frame + 3, 1.0)
    }

    /// Local DOF k enters input i with sign c.
    const fn enter(mut self, k: usize, i: usize, c: f64) -> InputTerms {
        if self.0[k][0].1 == 0.0 {
            self.0[k] = [(i, c), (i, 0.0)];
        } else {
            self.0[k][1] = (i, c);
        }
        self
    }
}

/// A joint's local DOFs and how they enter its inputs.
struct JointDofs {
    dofs: [usize; 11],
    len: usize,
    terms: &'static InputTerms,
}

impl JointDofs {
    /// The element of a joint jet on these DOFs: g_k = Σ c g_i, H_kl = Σ c c′ H_ii′.
    fn to_element(&self, jet: &JointJet, tangent: bool, out: &mut ElementEval) {
        let n = self.len;
        out.energy = jet.energy;
        out.dofs = self.dofs;
        out.len = n;
        let terms = &self.terms.0;
        for (g, &[(i0, c0), (i1, c1)]) in out.grad.iter_mut().zip(&terms[..n]) {
            *g = c0 * jet.gradient[i0] + c1 * jet.gradient[i1];
        }
        if !tangent {
            return;
        }
        let h = &jet.hessian;
        for k in 0..n {
            let [(i0, c0), (i1, c1)] = terms[k];
            let (h0, h1) = (&h[i0], &h[i1]);
            for l in k..n {
                let [(j0, d0), (j1, d1)] = terms[l];
                let v = c0 * (d0 * h0[j0] + d1 * h0[j1]) + c1 * (d0 * h1[j0] + d1 * h1[j1]);
                out.hess[k][l] = v;
                out.hess[l][k] = v;
            }
        }
    }
}

/// Joint law of a section at Voronoi length l̄: k_t = G J / l̄, k_b = E I / l̄, zero rest angle.
fn joint_law(material: &Material, section: &CircularSection, lbar: f64) -> JointLaw {
    JointLaw {
        twist_stiffness: material.shear_modulus * section.polar_moment() / lbar,
        bend_stiffness: material.youngs_modulus * section.second_moment() / lbar,
        rest_angle: [0.0; 3],
    }
}

#[cfg(test)]
mod tests {
    //! The closed-form joint kernel against its AD oracle: the same energy differentiated by
    //! second-order forward AD over the 8 joint inputs (`Dual2<8>`, frames as `Dual2<4>`).
    use super::*;
    use crate::math::ad::{Dual2, Real};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    impl BeamModel {
        /// Joint element by AD (the oracle of `joint_element`).
        fn joint_element_ad(&self, state: &BeamState, f: usize, joint: &Joint) -> ElementEval {
            let block = &self.fibers[f];
            let segment = |s: usize| {
                let e = self.edge(state, s);
                let ev = [0, 1, 2].map(|c| Dual2::var(e[c], c));
                let theta = Dual2::var(state.q[self.twist_dof[s]], 3);
                beam::material_frame(ev, theta, &state.refs[s])
            };
            let clamp = |end: usize| {
                let r = block.clamp_refs[end];
                beam::material_frame(
                    r.t.map(Dual2::cst),
                    Dual2::var(state.q[self.clamp_dof(f, end)], 3),
                    &r,
                )
            };
            let (fa, fb) = match joint.ends {
                JointEnds::Segments(sa, sb) => (segment(sa), segment(sb)),
                JointEnds::ClampStart(_) => (clamp(0), segment(block.segments.start)),
                JointEnds::ClampEnd(_) => (segment(block.segments.end - 1), clamp(1)),
            };
            let phi = beam::unified_angle_disjoint(&fa, &fb);
            let w = joint.law.energy(&phi) * self.joint_integrity(f, joint);
            let jet = JointJet {
                energy: w.v,
                gradient: w.g,
                hessian: w.hessian(),
            };
            let mut out = ElementEval::EMPTY;
            self.joint_dofs(f, joint).to_element(&jet, true, &mut out);
            out
        }
    }

    /// A polyline of `n` segments of length ≈ 1 with random bends of up to `bend`.
    fn random_fiber(rng: &mut ChaCha8Rng, n: usize, bend: f64) -> Vec<[f64; 3]> {
        let mut p = [0.0; 3];
        let mut pts = vec![p];
        for _ in 0..n {
            let step = [
                1.0 + rng.gen_range(-0.3..0.3),
                rng.gen_range(-bend..=bend),
                rng.gen_range(-bend..=bend),
            ];
            p = [p[0] + step[0], p[1] + step[1], p[2] + step[2]];
            pts.push(p);
        }
        pts
    }

    /// Energy, gradient and Hessian of every joint element (interior and clamp joints) agree
    /// with the AD oracle to 1e-10 of the largest entry, on random curved, twisted and clamped
    /// fibers deformed by random displacements, twists, clamp rotations and damage, from nearly
    /// straight (the series branch of f(c)) to strongly bent (|φ| beyond 1 rad).
    #[test]
    fn joint_kernel_matches_the_ad_oracle() {
        let material = crate::material::Material::elastic("test", 200.0, 70.0, 1.0);
        let section = CircularSection { radius: 0.1 };
        let mut largest_angle: f64 = 0.0;
        let mut smallest_angle = f64::INFINITY;
        for seed in 0..40 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (bend, shake) =
                [(0.0, 1e-4), (0.05, 0.02), (0.5, 0.15), (1.0, 0.5)][seed as usize % 4];
            let fibers = vec![
                (
                    random_fiber(&mut rng, 6, bend),
                    material.clone(),
                    section,
                    2.0 * bend,
                ),
                (
                    random_fiber(&mut rng, 3, bend),
                    material.clone(),
                    section,
                    -3.0 * bend,
                ),
            ];
            let (mut model, mut state) = BeamModel::new(&fibers);
            model.clamp(&state, 0, true);
            model.clamp(&state, 0, false);
            model.clamp(&state, 1, false);
            for q in state.q.iter_mut() {
                *q += rng.gen_range(-shake..shake);
            }
            for k in model.integrity.iter_mut() {
                *k = rng.gen_range(0.3..1.0);
            }
            for f in 0..model.fibers.len() {
                let mut frames = FrameCache::new(true);
                for joint in &model.fibers[f].joints {
                    let angle = norm(model.joint_angle(&state, f, joint));
                    largest_angle = largest_angle.max(angle);
                    smallest_angle = smallest_angle.min(angle);
                    let mut kernel = model.joint_element_ad(&state, f, joint);
                    model.joint_element(&state, f, joint, &mut frames, true, &mut kernel);
                    let oracle = model.joint_element_ad(&state, f, joint);
                    assert_eq!(kernel.dofs, oracle.dofs);
                    let n = oracle.len;
                    let largest =
                        |v: &mut dyn Iterator<Item = f64>| v.fold(0.0f64, |m, x| m.max(x.abs()));
                    let g_scale = largest(&mut oracle.grad[..n].iter().copied());
                    let h_scale =
                        largest(&mut oracle.hess[..n].iter().flat_map(|r| r[..n].to_vec()));
                    let g_err = largest(&mut (0..n).map(|a| kernel.grad[a] - oracle.grad[a]));
                    let h_err = largest(
                        &mut (0..n)
                            .flat_map(|a| (0..n).map(move |b| (a, b)))
                            .map(|(a, b)| kernel.hess[a][b] - oracle.hess[a][b]),
                    );
                    let e_err = (kernel.energy - oracle.energy).abs();
                    assert!(
                        e_err <= 1e-10 * oracle.energy.abs(),
                        "seed {seed}: energy {e_err:e}"
                    );
                    assert!(
                        g_err <= 1e-10 * g_scale,
                        "seed {seed}: gradient {g_err:e} of {g_scale:e}"
                    );
                    assert!(
                        h_err <= 1e-10 * h_scale,
                        "seed {seed}: Hessian {h_err:e} of {h_scale:e}"
                    );
                }
            }
        }
        assert!(
            smallest_angle < 1e-3 && largest_angle > 1.0,
            "{smallest_angle} {largest_angle}"
        );
    }
}
