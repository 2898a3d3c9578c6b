//! Damage and failure of fibers in the line model: a cohesive (crack-band) softening law or a
//! brittle critical-force criterion, one scalar damage D ∈ [0, 1] per **segment**.
//!
//! Why per segment: the axial strain lives on the segment, and a segment with D = 1 separates its
//! two nodes, so the fiber splits into two pieces there. The segment's stretch stiffness E A and
//! the bending/twist stiffnesses of the (one or two) joints at its ends scale by (1 − D); a joint
//! between two segments takes the smaller integrity min(1 − D_a, 1 − D_b) (`BeamModel::integrity`).
//!
//! Equivalent strain of segment s (documented weights w_b, w_t; defaults 1 and ½):
//!
//!   ε_eq = √( ⟨ε + w_b ε_b⟩₊² + (w_t γ)² ),   ε_b = r |φ_b − φ_b⁰| / l̄,   γ = r |φ_t − φ_t⁰| / l̄,
//!
//! with ε = |e|/l₀ − 1 the segment's axial strain and ε_b, γ the larger surface bending strain and
//! surface shear strain of the joints at its two ends. With the defaults, ε + ε_b is the largest
//! fiber strain of the section (tension side) and γ/2 the principal strain of pure twist.
//!
//! Cohesive law (crack band). The history variable κ = max over time of ε_eq (κ ≥ ε₀); the stress
//! on the envelope is σ(κ) = E κ up to the onset strain ε₀ (strength σ₀ = E ε₀), then
//!
//!   bilinear:    σ = σ₀ (ε_f − κ)/(ε_f − ε₀),  ε_f = 2 G_f / (σ₀ l_e)
//!   exponential: σ = σ₀ exp(−(κ − ε₀)/ε_s),    ε_s = G_f / (σ₀ l_e) − ε₀/2
//!
//! so that the area under σ(ε_eq) times the band volume A l_e is G_f A whatever the segment length
//! l_e = l₀ (mesh objectivity). Damage D = 1 − σ(κ)/(E κ); unloading and reloading follow the
//! damaged secant (1 − D) E (no healing: κ never decreases). Both laws need ε_f > ε₀ (resp.
//! ε_s > 0), i.e. l_e < 2 E G_f / σ₀²; a longer segment is refused with the keys to change. The
//! exponential law is cut where σ has fallen to 10⁻⁶ σ₀. The dissipated energy of a segment is
//! A l_e g(κ), g(κ) = ∫₀^κ σ dε − ½ σ(κ) κ (the area of the law to κ minus the recoverable secant
//! energy); g = G_f / l_e at the cut.
//!
//! Critical-force law (brittle): a segment breaks (D: 0 → 1) when
//! B = max(N/N_c, |M_b|/M_bc, |M_t|/M_tc) ≥ 1, with N = E A ε its axial force and M_b, M_t the
//! largest bending and twisting moments of its end joints; its dissipation is the drop of the
//! elastic energy at fixed load through the cut and the re-equilibration (the stored energy the
//! break releases, which an energy balance W_ext − E_elastic also finds).
//!
//! Localization: a uniform bar has identical segments, and a softening law would then soften all of
//! them at once (dissipating N times G_f A). The physical solution localizes in one band, so each
//! fiber has at most one softening segment at a time: the first to pass onset (the largest
//! ε_eq/ε₀, ties to the lower index); the others stay elastic until it breaks.
//!
//! Stepping (`advance`): D is held fixed in each Newton solve and updated after convergence
//! (staggered). A step that takes a segment past onset (or B past 1) by more than a relative 10⁻⁴
//! is cut back to the onset by secant interpolation of the load factor, so the peak matches the
//! input strength. After each damage update the fixed-load equilibrium is re-solved until D stops
//! changing. A change of stiffness that Newton cannot absorb in one go is applied gradually (the
//! integrity is blended from old to new in halving sub-steps).
//!
//! Under displacement control a snap-back (the stored energy of the rest exceeds G_f A) makes the
//! fixed point unstable (the excess ε_eq − κ grows with κ, here by > 10 % per iteration): no
//! quasi-static path follows. Then,
//! and when Newton cannot reach the equilibrium after a change in two halvings, the break is
//! released dynamically at the fixed load ([`release`]: Newmark with mass-proportional
//! damping until the motion has decayed and the static residual converges); the history records
//! the load drop and the dynamic rows, and the damping's dissipation is reported
//! ([`Damage::damping_energy`]). Without release settings ([`advance_observed`] with `None`) the fixed point is iterated through to the
//! cut at fixed load instead (the quasi-static jump, whose released energy is then unaccounted).
//!
//! A cut segment takes no part in contact, and the pieces on either side of it are separate
//! fibers for contact (`Solver::cut_contact`).
//!
//! Broken segments keep a residual integrity of 10⁻⁸ ([`RESIDUAL_INTEGRITY`]): a piece that lost
//! its supports would otherwise be a rigid-body mode and make the tangent singular; the force it
//! transmits is 10⁻⁸ of an intact one.

pub mod law;
pub mod release;
pub mod state;
pub mod stepping;

pub use law::{BandTooLong, CohesiveLaw, FailureLaw, Softening};
pub use release::{ReleaseReport, ReleaseRow, ReleaseSettings};
pub use state::{
    Damage, DamageError, SegmentDrive, StrainWeights, ONSET_TOLERANCE, RESIDUAL_INTEGRITY,
};
pub use stepping::{advance, advance_observed, DamageStep};
