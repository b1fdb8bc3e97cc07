//! # feldspar-core: the bonded-disk DEM engine
//!
//! The physics core of Feldspar: 2D disks of unit thickness (t = 1 m, as PFC2D), rigid wall
//! segments, and four contact models as Itasca's PFC defines them (see
//! `docs/reference/contact-models.md`):
//!
//! * [`contact::linear`]: linear contact with the deformability method, no tension, Coulomb
//!   friction;
//! * [`contact::pbond`]: linear parallel bond (linear part plus a cemented patch carrying force and
//!   bending moment, tensile then Mohr-Coulomb shear failure);
//! * [`contact::sjoint`]: smooth joint (planar interface with a fixed joint normal, bonded or
//!   frictional with dilation, gap-based normal law);
//! * [`contact::wall`]: particle-wall linear contact.
//!
//! The engine ([`Engine`]) keeps every piece of state in flat vectors of plain structs so that it
//! can be stepped fast and saved exactly (serde). One step is, in this fixed order:
//!
//! 1. **motion**: per particle, gather the contact forces of the last force pass in a fixed order,
//!    apply local damping, update velocity and position (velocity Verlet / leapfrog);
//! 2. **walls** move at their set velocities;
//! 3. **time** advances by `dt`;
//! 4. **neighbour search** if any particle moved more than half the Verlet skin (or a wall and
//!    the particles together more than the skin) since the last search;
//! 5. **force pass**: every contact computes its force into its own slot, in parallel; bond
//!    failures become [`BondBreak`] events, collected in contact order.
//!
//! The motion pass sums the slots itself, so a stepping loop ([`Engine::step_deferred`],
//! [`Engine::cycle`]) makes two parallel passes per step; [`Engine::step`] adds a third that
//! sums the new forces right away, for callers that read [`Particles::force`] between steps.
//!
//! Parallel work is split into fixed-size chunks and every reduction is summed chunk by chunk in
//! a fixed order (within a chunk of a step pass, in a few interleaved parts combined as a fixed
//! tree, so that the sums are not one long chain of dependent additions; the chunks' results in
//! chunk order), so the state after any number of steps, energy ledger included, is
//! bit-identical for any number of threads.
//! The two passes of a step start each thread on the same contiguous share of the particles and
//! of every contact store in every step, so that a share's data stays in its core's cache; a
//! thread that is done takes the last chunks of the others ([`team::team_chunks`]).
//! The core does no I/O.
#![warn(missing_docs)]

pub mod contact;
pub mod energy;
pub mod engine;
pub mod events;
pub mod grid;
mod lanes;
pub mod math;
pub mod measure;
pub mod particles;
pub mod reduce;
pub mod stability;
mod stress;
pub mod team;
pub mod walls;

pub use contact::pbond::BondMaterial;
pub use contact::sjoint::{JointKinematics, JointMaterial};
pub use contact::{
    BondClass, BondCoeffs, BondProps, BondState, BondStatus, JointProps, JointState, LinearContact,
    LinearMaterial, Slot, SlotForce, WallContact,
};
pub use energy::EnergyLedger;
pub use engine::{DampingVelocity, Engine, EngineError, Motion, Settings, TimestepMethod};
pub use events::{BondBreak, BondModel, FailureMode};
pub use measure::MemoryUse;
pub use particles::Particles;
pub use walls::Wall;

/// The instruction set the step's lane kernels run with on this processor, chosen at run time:
/// "avx512" (AVX-512 F, DQ and VL), "avx2" or "plain" (the baseline, SSE2 on x86-64). The
/// results are bit-identical with each.
pub fn vector_isa() -> &'static str {
    lanes::isa().name()
}
