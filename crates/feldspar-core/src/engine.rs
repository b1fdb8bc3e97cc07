//! The engine: state, building API and the step (order in the crate docs).

use crate::contact::pbond::{radius_reciprocal, BondClass, BondCoeffs, BondMaterial};
use crate::contact::sjoint::JointMaterial;
use crate::contact::store::{BondStore, ContactStore, JointStore, LinearStore, WallStore};
use crate::contact::{
    BondProps, BondState, BondStatus, JointProps, JointState, LinearContact, LinearMaterial, Pair,
    Slot, WallContact,
};
use crate::energy::EnergyLedger;
use crate::events::{BondBreak, BondModel, FailureMode};
use crate::grid::candidate_pairs;
use crate::lanes::{
    bond_chunk, isa, joint_chunk, linear_chunk, motion_chunk, resultant, Isa, MotionInput,
    FIXED_INC, FIXED_TRIP_MIN_PARTICLES,
};
use crate::math::*;
use crate::particles::{Particles, FIX_TRANSLATION};
use crate::reduce::{det_sum, CHUNK};
use crate::team::{chunk_range, members, step_chunks, team_chunks, Chunks, Claims, STEP_CHUNK};
use crate::walls::Wall;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Runs `$body` once for each contact store, in slot order (parallel bonds, smooth joints,
/// linear contacts, wall contacts), with `$s` bound to the store's [`ContactStore`] view and
/// `$first` to the slot of its first contact. This list and the force pass
/// ([`Engine::force_pass`]) are the only places that name every store.
macro_rules! for_each_store {
    ($engine:expr, |$s:ident, $first:ident| $body:block) => {{
        let engine: &Engine = $engine;
        let mut first = 0usize;
        for_each_store!(@one engine, first, bond_store, $s, $first, $body);
        for_each_store!(@one engine, first, joint_store, $s, $first, $body);
        for_each_store!(@one engine, first, linear_store, $s, $first, $body);
        for_each_store!(@one engine, first, wall_store, $s, $first, $body);
        let _ = first;
    }};
    (@one $engine:ident, $next:ident, $view:ident, $s:ident, $first:ident, $body:block) => {{
        let $s = $engine.$view();
        #[allow(unused_variables)]
        let $first = $next;
        $next += $s.len();
        $body
    }};
}
pub(crate) use for_each_store;

/// Numerical settings of the engine.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct Settings {
    /// Local damping coefficient alpha (PFC `damp`; fistPkg uses 0.7): F_d = -alpha |F| sign(v)
    /// per degree of freedom.
    pub damping: f64,
    /// Which velocity's sign the local damping force takes ([`DampingVelocity`]).
    pub damping_velocity: DampingVelocity,
    /// Safety factor on the critical time step.
    pub timestep_safety: f64,
    /// How the critical time step is found. `Settings::default()` keeps PFC's estimate, which
    /// the packing (genesis) uses; the job file's default (`numerics.timestep_method`) is
    /// [`TimestepMethod::Eigenvalue`].
    pub timestep_method: TimestepMethod,
    /// Verlet skin (m): pairs closer than R_i + R_j + skin are tracked; the search is redone when
    /// a particle has moved more than half of it.
    pub skin: f64,
    /// Inner skin (m) of the two-level list of linear contacts, or `None` to compute every
    /// candidate within [`Settings::skin`] in every step; a value >= `skin`, or not > 0,
    /// computes all as well. See [`Engine::sleeping_linear`].
    pub active_skin: Option<f64>,
    /// Time step to use instead of the automatic one (s).
    pub fixed_dt: Option<f64>,
    /// Largest allowed overlap as a fraction of the smaller radius before the run is stopped.
    pub max_overlap_ratio: f64,
    /// Accumulate friction and damping dissipation and boundary work.
    pub track_energy: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            damping: 0.7,
            damping_velocity: DampingVelocity::HalfStep,
            timestep_safety: 0.8,
            timestep_method: TimestepMethod::Pfc,
            skin: 5e-5,
            active_skin: None,
            fixed_dt: None,
            max_overlap_ratio: 0.5,
            track_energy: true,
        }
    }
}

/// The velocity whose sign sets the local damping force F_d = -alpha |F| sign(v) of a degree of
/// freedom in the step from t to t + dt (velocity Verlet, `v(t + dt/2) = v(t - dt/2) + (F +
/// F_d) dt / m`).
///
/// With [`DampingVelocity::HalfStep`] (PFC's form, docs/reference/contact-models.md, numerics) the
/// sign is
/// that of v(t - dt/2), half a step old. In the highest mode, which alternates its sign every
/// step, that velocity always opposes the force, so F_d adds alpha |F| to the restoring force:
/// the mode sees the stiffness (1 + alpha) K and the stable step shrinks to
/// 2 / sqrt((1 + alpha) lambda_max) (`stability.rs`, 1.30x below the undamped limit at alpha =
/// 0.7). [`DampingVelocity::Predicted`] takes the sign of the undamped prediction
/// v* = v(t - dt/2) + F dt / m of v(t + dt/2) instead, the time-centred choice: in the
/// alternating mode above half the undamped limit v* has the sign of F, so F_d opposes the
/// restoring force rather than adding to it, and the step is again the undamped limit
/// 2 / omega_max (the test `predicted_damping_keeps_the_undamped_limit`). For slow motion, where F dt / m is small
/// against v, the two signs agree, so a quasi-static test sees the same damping.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(
    rename_all = "snake_case",
    expecting = "one of \"half_step\" or \"predicted\""
)]
pub enum DampingVelocity {
    /// sign(v(t - dt/2)): PFC's local damping.
    #[default]
    HalfStep,
    /// sign(v(t - dt/2) + F dt / m), the undamped prediction of v(t + dt/2).
    Predicted,
}

/// How the engine finds the critical time step that `timestep_safety` multiplies.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(
    rename_all = "snake_case",
    expecting = "one of \"eigenvalue\" or \"pfc\""
)]
pub enum TimestepMethod {
    /// PFC's estimate min over particles of sqrt(m / k_t) and sqrt(I / k_r)
    /// ([`Engine::critical_timestep`], docs/reference/contact-models.md, numerics).
    #[default]
    Pfc,
    /// The stability limit of the integrator itself, 2 / sqrt((1 + alpha) lambda_max), from the
    /// largest eigenvalue of the linearised stiffness ([`Engine::stable_timestep`],
    /// `stability.rs`).
    Eigenvalue,
}

/// A numerical failure that stops a run, with where it happened and what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// A position, velocity or force is NaN or infinite.
    #[error("non-finite state at particle {particle} (step {step}, time {time:.6e} s): the run went numerically unstable; lower numerics.timestep_safety, check stiffnesses (emod, pb_emod, sj_kn) for extreme values, or lower the loading rate")]
    NonFinite {
        /// Particle index.
        particle: usize,
        /// Step.
        step: u64,
        /// Time (s).
        time: f64,
    },
    /// An overlap exceeded the allowed fraction of the radius.
    #[error("overlap of {ratio:.3} x radius between particles {i} and {j} (step {step}, time {time:.6e} s) exceeds the limit {limit}: lower the loading rate, raise the contact stiffness (emod), or lower numerics.timestep_safety")]
    ExcessiveOverlap {
        /// End 1.
        i: usize,
        /// End 2.
        j: usize,
        /// Overlap / min radius.
        ratio: f64,
        /// Limit in force.
        limit: f64,
        /// Step.
        step: u64,
        /// Time (s).
        time: f64,
    },
    /// The critical time step could not be computed (no mass or no stiffness).
    #[error("no valid time step: {0}")]
    NoTimestep(String),
}

/// Packed kinematics of one particle, mirrored from [`Particles`] right before every force
/// pass so that a contact reads each end from one place (one bounds check, two cache lines).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
pub(crate) struct Kin {
    pub(crate) x: [f64; 2],
    pub(crate) v: [f64; 2],
    pub(crate) w: f64,
    pub(crate) r: f64,
}

#[inline(always)]
pub(crate) fn kin_pair(k: &[Kin], i: u32, j: u32) -> Pair {
    let a = k[i as usize];
    let b = k[j as usize];
    Pair {
        x1: a.x,
        x2: b.x,
        v1: a.v,
        v2: b.v,
        w1: a.w,
        w2: b.w,
        r1: a.r,
        r2: b.r,
    }
}

/// Hint the cache to fetch both lines of `k` (a hint only: it changes no value).
#[inline(always)]
pub(crate) fn prefetch(k: &Kin) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = k as *const Kin as *const i8;
        // SAFETY: a prefetch never faults and has no effect on program state; `p` and the last
        // byte of `k` point into the same live reference.
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(p);
            _mm_prefetch::<_MM_HINT_T0>(p.add(std::mem::size_of::<Kin>() - 1));
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = k;
}

/// Per-chunk partial results of a parallel pass, reduced in chunk order.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ChunkAcc {
    pub(crate) dissipated: f64,
    pub(crate) broken: f64,
    pub(crate) max_val: f64,
    /// Motion pass: the largest squared displacement since the last refresh of the computed
    /// linear contacts.
    pub(crate) max_near: f64,
    pub(crate) flag: bool,
}

impl ChunkAcc {
    /// The accumulator of a force-pass chunk before any contact: nothing summed, no overlap
    /// seen (`max_val` = -inf).
    pub(crate) fn fresh() -> ChunkAcc {
        ChunkAcc {
            max_val: f64::NEG_INFINITY,
            ..Default::default()
        }
    }
}

/// The part of the particle state that callers may set between steps ([`Engine::motion_mut`]):
/// velocities, spins and fixities, which no cache of the engine depends on, with positions,
/// radii, masses and the resultants to read. The slices have one entry per particle and cannot change length.
#[derive(Debug)]
pub struct Motion<'a> {
    /// Velocities (m/s), half a step behind the positions.
    pub v: &'a mut [[f64; 2]],
    /// Spins, anticlockwise positive (rad/s).
    pub w: &'a mut [f64],
    /// Fixity bits ([`crate::particles::FIX_TRANSLATION`], [`crate::particles::FIX_ROTATION`]).
    pub fixity: &'a mut [u8],
    /// Resultant contact forces ([`Particles::force`]).
    pub force: &'a [[f64; 2]],
    /// Resultant contact moments ([`Particles::torque`]).
    pub torque: &'a [f64],
    /// Positions ([`Particles::x`]).
    pub x: &'a [[f64; 2]],
    /// Radii ([`Particles::r`]).
    pub r: &'a [f64],
    /// Masses ([`Particles::mass`]).
    pub mass: &'a [f64],
    /// Moments of inertia ([`Particles::inertia`]).
    pub inertia: &'a [f64],
}

/// The DEM model: particles, walls, contacts and their state, and the step.
///
/// Every field that matters for the future of a run is serialisable, so a saved engine resumes
/// bit-identically. Caches that are derived from the topology (the incidence lists) are rebuilt
/// after loading by [`Engine::restore_caches`].
///
/// # Invariants
///
/// The state is private: callers read it through accessors ([`Engine::particles`],
/// [`Engine::bonds`], [`Engine::linear`], [`Engine::settings`], ...) and change it only through
/// methods that keep these invariants:
///
/// 1. **Topology.** The slots and the incidence lists (each particle's slots, in slot order)
///    match the contact stores and the particles' order; the linear store holds the sleeping
///    candidates first, then the computed ones, each run in (i, j) order
///    ([`Engine::sleeping_linear`]). Only the engine edits the stores. A change of the
///    particles' order or number ([`Engine::sort_spatially`], [`Engine::retain_particles`])
///    clears the contact histories that index them and asks for a neighbour search;
///    [`Engine::clear_walls`] drops the wall contacts with the walls.
/// 2. **Time step.** [`Engine::dt`] comes from the masses, inertias, stiffnesses and settings of
///    the last neighbour search, so every edit of these ([`Engine::set_settings`] when a setting
///    changes, [`Engine::scale_inertia`], [`Engine::set_mass`], [`Engine::set_materials`],
///    [`Engine::set_radius`], adding a particle, wall, bond or joint) asks for a search, which
///    finds the step again.
/// 3. **Verlet lists.** No pair outside the candidate lists can touch before the next search:
///    particles and walls move only by the step; callers set velocities, spins and fixities
///    ([`Engine::motion_mut`]) and wall velocities ([`Engine::set_wall_velocity`]), never
///    positions. The one exception is [`Engine::scale_radii`] (grain scaling of the packing),
///    whose caller asks for a search ([`Engine::invalidate`]) before the radii have grown by a
///    fraction of the skin.
/// 4. **Damping.** Every step is damped with [`Settings::damping`], except
///    [`Engine::step_undamped`] (FIRE), which leaves the settings, and so the time step of a
///    neighbour search inside it, alone.
/// 5. **Energy.** After a step the ledger's boundary work is the sum of the walls' work;
///    [`Engine::reset_clock`] zeroes both together with the time and the step count.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Engine {
    /// The particles.
    pub(crate) particles: Particles,
    /// Linear contact materials referenced by [`Particles::material`].
    pub(crate) materials: Vec<LinearMaterial>,
    /// Rigid walls.
    pub(crate) walls: Vec<Wall>,
    /// Parallel-bonded contacts (intact, or broken since the last neighbour search).
    pub(crate) bonds: Vec<BondProps>,
    /// The classes that [`BondProps::class`] indexes.
    pub(crate) bond_classes: Vec<BondClass>,
    /// State of each parallel-bonded contact.
    pub(crate) bond_state: Vec<BondState>,
    /// Smooth-joint contacts (persistent).
    pub(crate) joints: Vec<JointProps>,
    /// State of each smooth-joint contact.
    pub(crate) joint_state: Vec<JointState>,
    /// Unbonded linear contacts and candidate pairs within the skin: the sleeping candidates
    /// first ([`Engine::sleeping_linear`] of them), then the computed ones, each run sorted by
    /// (i, j).
    pub(crate) linear: Vec<LinearContact>,
    /// Particle-wall contacts and candidates, sorted by (wall, particle).
    pub(crate) wall_contacts: Vec<WallContact>,
    /// Numerical settings.
    pub(crate) settings: Settings,
    /// Time (s).
    pub(crate) time: f64,
    /// Steps taken.
    pub(crate) step: u64,
    /// Current time step (s).
    pub(crate) dt: f64,
    /// Energy terms.
    pub(crate) energy: EnergyLedger,
    /// Number of neighbour searches done.
    pub(crate) rebuilds: u64,
    /// Number of refreshes of the sleeping linear candidates ([`Engine::sleeping_linear`]).
    pub(crate) linear_refreshes: u64,
    slots: Vec<Slot>,
    x_ref: Vec<[f64; 2]>,
    needs_rebuild: bool,
    #[serde(default)]
    force_chunks: usize,
    events: Vec<BondBreak>,
    /// Sleeping linear candidates at the front of [`Engine::linear`].
    linear_far: usize,
    /// Positions at the last refresh of the sleeping candidates.
    near_ref: Vec<[f64; 2]>,
    /// Smallest gap less reference gap of a sleeping candidate at `near_ref` (m); `f64::MAX`
    /// when none sleeps (finite, so that every serde format round-trips it).
    far_gap: f64,
    #[serde(skip)]
    inc_start: Vec<u32>,
    #[serde(skip)]
    inc: Vec<u32>,
    /// Number of slots when the incidence lists were built: every entry of `inc` is below it.
    #[serde(skip)]
    inc_slots: usize,
    #[serde(skip)]
    acc: Vec<ChunkAcc>,
    #[serde(skip)]
    kin: Vec<Kin>,
    /// The chunk claims of the passes ([`team_chunks`]), reused from pass to pass.
    #[serde(skip)]
    claims: Claims,
    /// Strain energy released by each bond (then each joint) that broke in the current force
    /// pass; written only on failure and read by the event collectors of the same pass.
    #[serde(skip)]
    break_energy: Vec<f64>,
}

impl Engine {
    /// An empty model.
    pub fn new(settings: Settings) -> Engine {
        Engine {
            particles: Particles::default(),
            materials: Vec::new(),
            walls: Vec::new(),
            bonds: Vec::new(),
            bond_classes: Vec::new(),
            bond_state: Vec::new(),
            joints: Vec::new(),
            joint_state: Vec::new(),
            linear: Vec::new(),
            wall_contacts: Vec::new(),
            settings,
            time: 0.0,
            step: 0,
            dt: 0.0,
            energy: EnergyLedger::default(),
            rebuilds: 0,
            linear_refreshes: 0,
            slots: Vec::new(),
            x_ref: Vec::new(),
            needs_rebuild: true,
            force_chunks: 0,
            events: Vec::new(),
            linear_far: 0,
            near_ref: Vec::new(),
            far_gap: f64::MAX,
            inc_start: Vec::new(),
            inc: Vec::new(),
            inc_slots: 0,
            acc: Vec::new(),
            kin: Vec::new(),
            claims: Claims::default(),
            break_energy: Vec::new(),
        }
    }

    /// The particles (read only; see [`Engine::motion_mut`] for what callers may set).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// Linear contact materials referenced by [`Particles::material`].
    pub fn materials(&self) -> &[LinearMaterial] {
        &self.materials
    }

    /// Rigid walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// Parallel-bonded contacts (intact, or broken since the last neighbour search).
    pub fn bonds(&self) -> &[BondProps] {
        &self.bonds
    }

    /// The classes that [`BondProps::class`] indexes.
    pub fn bond_classes(&self) -> &[BondClass] {
        &self.bond_classes
    }

    /// State of each parallel-bonded contact, parallel to [`Engine::bonds`].
    pub fn bond_state(&self) -> &[BondState] {
        &self.bond_state
    }

    /// Smooth-joint contacts (persistent).
    pub fn joints(&self) -> &[JointProps] {
        &self.joints
    }

    /// State of each smooth-joint contact, parallel to [`Engine::joints`].
    pub fn joint_state(&self) -> &[JointState] {
        &self.joint_state
    }

    /// Unbonded linear contacts and candidate pairs within the skin: the sleeping candidates
    /// first ([`Engine::sleeping_linear`] of them), then the computed ones, each run sorted by
    /// (i, j); [`Engine::linear_in_order`] merges the two runs.
    pub fn linear(&self) -> &[LinearContact] {
        &self.linear
    }

    /// Particle-wall contacts and candidates, sorted by (wall, particle).
    pub fn wall_contacts(&self) -> &[WallContact] {
        &self.wall_contacts
    }

    /// Numerical settings ([`Engine::set_settings`] changes them).
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken since the start or the last [`Engine::reset_clock`].
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Current time step (s), found at the last neighbour search.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The energy ledger as the steps keep it (dissipation, boundary work), without the
    /// kinetic and strain snapshots that [`Engine::energy`] adds.
    pub fn ledger(&self) -> &EnergyLedger {
        &self.energy
    }

    /// Number of neighbour searches done.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Number of refreshes of the sleeping linear candidates ([`Engine::sleeping_linear`]).
    pub fn linear_refreshes(&self) -> u64 {
        self.linear_refreshes
    }

    /// The particle state that callers may set between steps without breaking an invariant:
    /// velocities, spins and fixities (mutable), with the resultant forces and moments to read.
    /// Positions, radii and masses change through the engine ([`Engine::set_radius`],
    /// [`Engine::set_mass`], ...), which knows what they invalidate.
    pub fn motion_mut(&mut self) -> Motion<'_> {
        let p = &mut self.particles;
        Motion {
            v: &mut p.v,
            w: &mut p.w,
            fixity: &mut p.fixity,
            force: &p.force,
            torque: &p.torque,
            x: &p.x,
            r: &p.r,
            mass: &p.mass,
            inertia: &p.inertia,
        }
    }

    /// Replace the numerical settings; when any of them changes, a neighbour search (and so a
    /// new time step and a new split of the linear store) is asked for.
    pub fn set_settings(&mut self, settings: Settings) {
        if settings != self.settings {
            self.settings = settings;
            self.needs_rebuild = true;
        }
    }

    /// Set the velocity of wall `k` (m/s); the step moves it and accounts for the skin.
    pub fn set_wall_velocity(&mut self, k: usize, velocity: [f64; 2]) {
        self.walls[k].velocity = velocity;
    }

    /// Remove every wall and its contacts, and ask for a neighbour search.
    pub fn clear_walls(&mut self) {
        self.walls.clear();
        self.wall_contacts.clear();
        self.needs_rebuild = true;
    }

    /// Multiply every particle's moment of inertia by `factor` (rotational inertia scaling) and
    /// ask for a neighbour search, since the critical time step depends on the inertias.
    pub fn scale_inertia(&mut self, factor: f64) {
        for i in self.particles.inertia.iter_mut() {
            *i *= factor;
        }
        self.needs_rebuild = true;
    }

    /// Set the mass of particle `i` (kg per metre of thickness) and its inertia m r^2 / 2, and
    /// ask for a neighbour search (time step).
    pub fn set_mass(&mut self, i: usize, mass: f64) {
        let r = self.particles.r[i];
        self.particles.mass[i] = mass;
        self.particles.inertia[i] = 0.5 * mass * r * r;
        self.needs_rebuild = true;
    }

    /// Replace the linear materials and give particle `i` material `of[i]`, its mass
    /// rho pi r^2 and inertia m r^2 / 2 from that material's density; asks for a neighbour
    /// search (stiffnesses and time step).
    ///
    /// # Panics
    ///
    /// If `of` does not have one entry per particle or names a material that `materials`
    /// lacks.
    pub fn set_materials(&mut self, materials: Vec<LinearMaterial>, of: &[u16]) {
        assert_eq!(of.len(), self.particles.len(), "one material per particle");
        assert!(
            of.iter().all(|&m| (m as usize) < materials.len()),
            "a particle's material is out of range"
        );
        self.materials = materials;
        let p = &mut self.particles;
        for (i, &m) in of.iter().enumerate() {
            p.material[i] = m;
            let rho = self.materials[m as usize].density;
            let r = p.r[i];
            p.mass[i] = rho * std::f64::consts::PI * r * r;
            p.inertia[i] = 0.5 * p.mass[i] * r * r;
        }
        self.needs_rebuild = true;
    }

    /// Set the radius of particle `i` keeping its density ([`Particles::set_radius`]) and ask
    /// for a neighbour search.
    pub fn set_radius(&mut self, i: usize, r: f64) {
        self.particles.set_radius(i, r);
        self.needs_rebuild = true;
    }

    /// Multiply every radius by `factor`, keeping the densities, and keep the contact lists,
    /// their stiffnesses and the time step: the grain scaling of a packing, which grows the
    /// radii by small factors between steps. The growth uses up the skin, so the caller asks
    /// for a neighbour search ([`Engine::invalidate`]) before the radii have grown by a
    /// fraction of [`Settings::skin`] (genesis does at a tenth), and bonds, which keep the
    /// radii of their installation, should not exist yet.
    pub fn scale_radii(&mut self, factor: f64) {
        for i in 0..self.particles.len() {
            let r = self.particles.r[i] * factor;
            self.particles.set_radius(i, r);
        }
    }

    /// Reorder the particles: new particle k is old particle `order[k]` (a permutation). The
    /// linear and wall contact histories, which index particles, are dropped and a neighbour
    /// search is asked for.
    ///
    /// # Panics
    ///
    /// If bonds or joints exist (their installation would be lost), or if `order` does not
    /// have one entry per particle.
    pub fn permute_particles(&mut self, order: &[u32]) {
        assert!(
            self.bonds.is_empty() && self.joints.is_empty(),
            "particles are reordered before any bond or joint is installed"
        );
        assert_eq!(order.len(), self.particles.len(), "one entry per particle");
        self.particles.permute(order);
        self.linear.clear();
        self.linear_far = 0;
        self.wall_contacts.clear();
        self.needs_rebuild = true;
    }

    /// Reorder the particles along a Morton (Z-order) curve so that neighbours in space are
    /// neighbours in memory (and in the contact stores, which the search builds in particle
    /// order): [`Engine::permute_particles`] with that order. Call it before installing bonds.
    ///
    /// # Panics
    ///
    /// If bonds or joints exist.
    pub fn sort_spatially(&mut self) {
        let p = &self.particles;
        let n = p.len();
        if n == 0 {
            return;
        }
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for q in &p.x {
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-300);
        let key = |q: &[f64; 2]| -> u64 {
            let xi = (((q[0] - lo[0]) / span) * 65535.0) as u64;
            let yi = (((q[1] - lo[1]) / span) * 65535.0) as u64;
            let mut k = 0u64;
            for b in 0..16 {
                k |= ((xi >> b) & 1) << (2 * b);
                k |= ((yi >> b) & 1) << (2 * b + 1);
            }
            k
        };
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_by_key(|&i| (key(&p.x[i as usize]), i));
        self.permute_particles(&order);
    }

    /// Keep only the particles for which `keep[i]` is true; every contact (bonds, joints,
    /// linear and wall histories) is removed, as their indices change, and a neighbour search
    /// is asked for. Returns the map old index -> new index (`u32::MAX` for removed ones).
    pub fn retain_particles(&mut self, keep: &[bool]) -> Vec<u32> {
        self.clear_contacts();
        self.particles.retain(keep)
    }

    /// Start the clock again: time, step count and energy ledger (and the walls' work, whose
    /// sum is the ledger's boundary work) to zero. The state itself is kept.
    pub fn reset_clock(&mut self) {
        self.time = 0.0;
        self.step = 0;
        self.energy = EnergyLedger::default();
        for w in &mut self.walls {
            w.work = 0.0;
        }
    }

    /// One step without local damping, whatever [`Settings::damping`] (FIRE's undamped
    /// motion); otherwise as [`Engine::step`], resultants included. The settings are not
    /// touched, so a neighbour search inside this step finds the time step of the damped
    /// engine.
    pub fn step_undamped(&mut self) -> Result<(), EngineError> {
        self.advance(0.0)?;
        self.sync_resultants();
        Ok(())
    }

    /// Add a linear contact material; returns its index for [`Particles::push`].
    pub fn add_material(&mut self, m: LinearMaterial) -> u16 {
        self.materials.push(m);
        self.needs_rebuild = true;
        (self.materials.len() - 1) as u16
    }

    /// Add a particle of radius `r` at `x` with material `mat` (density from the material).
    pub fn add_particle(&mut self, x: [f64; 2], r: f64, mat: u16) -> usize {
        self.needs_rebuild = true;
        let rho = self.materials[mat as usize].density;
        self.particles.push(x, r, rho, mat)
    }

    /// Add a wall; returns its index.
    pub fn add_wall(&mut self, w: Wall) -> usize {
        self.walls.push(w);
        self.needs_rebuild = true;
        self.walls.len() - 1
    }

    /// Linear stiffness (k_n, k_s, mu) of a ball-ball contact by the deformability method.
    pub fn linear_stiffness(&self, i: usize, j: usize) -> (f64, f64, f64) {
        let p = &self.particles;
        LinearMaterial::stiffness(
            &self.materials[p.material[i] as usize],
            &self.materials[p.material[j] as usize],
            p.r[i],
            p.r[j],
        )
    }

    /// Current contact gap g_c between particles i and j, rounded exactly as the force pass
    /// computes it (so a bond's reference gap cancels the initial overlap to the last bit).
    pub fn gap(&self, i: usize, j: usize) -> f64 {
        let p = &self.particles;
        norm(sub(p.x[j], p.x[i])) - (p.r[i] + p.r[j])
    }

    /// Install a parallel bond between `i` and `j` (fistPkg `_mpAssignPBbond`): if the disks
    /// overlap, the reference gap takes the current gap so the linear spring starts unloaded.
    pub fn add_bond(&mut self, i: usize, j: usize, m: &BondMaterial) -> usize {
        let p = &self.particles;
        let (emod, kratio, fric) = LinearMaterial::mixed(
            &self.materials[p.material[i] as usize],
            &self.materials[p.material[j] as usize],
        );
        let class = BondClass::new(emod, kratio, fric, m);
        let class = match self.bond_classes.iter().position(|c| *c == class) {
            Some(k) => k,
            None => {
                self.bond_classes.push(class);
                self.bond_classes.len() - 1
            }
        } as u32;
        let rgap = self.gap(i, j).min(0.0);
        let (a, b) = (i.min(j), i.max(j));
        self.bonds.push(BondProps {
            i: a as u32,
            j: b as u32,
            class,
            rgap,
            q: radius_reciprocal(p.r[i], p.r[j]),
        });
        self.bond_state.push(BondState::default());
        self.needs_rebuild = true;
        self.bonds.len() - 1
    }

    /// Force-law coefficients of bond `k` (from its class and the current radii).
    pub fn bond_coeffs(&self, k: usize) -> BondCoeffs {
        let b = &self.bonds[k];
        let r = &self.particles.r;
        self.bond_classes[b.class as usize].coeffs(b.rgap, b.q, r[b.i as usize], r[b.j as usize])
    }

    /// Install a smooth joint between `i` and `j` with joint normal `normal` (it is flipped to
    /// agree with the centre line). The joint starts from zero force; `carry_force` instead
    /// sets the joint gap so that its normal force equals `carry_force` (N, PFC `sj_setforce`).
    pub fn add_joint(
        &mut self,
        i: usize,
        j: usize,
        normal: [f64; 2],
        m: &JointMaterial,
        carry_force: f64,
    ) -> usize {
        let (a, b) = (i.min(j), i.max(j));
        let p = &self.particles;
        let d = sub(p.x[b], p.x[a]);
        let nc = [d[0] / norm(d), d[1] / norm(d)];
        let props = JointProps::new(a as u32, b as u32, p.r[a], p.r[b], nc, normal, m);
        let gap = if props.kn_a > 0.0 {
            -carry_force / props.kn_a
        } else {
            0.0
        };
        self.joints.push(props);
        self.joint_state.push(JointState {
            gap,
            fn_: carry_force,
            status: if m.bonded {
                BondStatus::Bonded
            } else {
                BondStatus::Unbonded
            },
            ..Default::default()
        });
        self.needs_rebuild = true;
        self.joints.len() - 1
    }

    /// Set the reference gap of bond `k` (m; the linear spring is unloaded at that gap, so a
    /// reference gap of 0 engages the overlap of the bonded disks) and ask for a neighbour
    /// search, after which the forces are computed again from the edited bond.
    pub fn set_bond_reference_gap(&mut self, k: usize, rgap: f64) {
        self.bonds[k].rgap = rgap;
        self.needs_rebuild = true;
    }

    /// Set the state of bond `k` (its forces and moment, e.g. a pre-stress that holds an
    /// overlap) and ask for a neighbour search, after which the forces are computed again.
    pub fn set_bond_state(&mut self, k: usize, state: BondState) {
        self.bond_state[k] = state;
        self.needs_rebuild = true;
    }

    /// Remove all bonds, joints and contact histories (e.g. before installing the final bonds).
    pub fn clear_contacts(&mut self) {
        self.bonds.clear();
        self.bond_classes.clear();
        self.bond_state.clear();
        self.joints.clear();
        self.joint_state.clear();
        self.linear.clear();
        self.linear_far = 0;
        self.wall_contacts.clear();
        self.needs_rebuild = true;
    }

    /// Ask for a neighbour search before the next step (after editing particles or contacts).
    pub fn invalidate(&mut self) {
        self.needs_rebuild = true;
    }

    /// Number of contacts of every kind: bonds, joints, linear candidates, wall candidates.
    pub fn contact_count(&self) -> usize {
        self.bonds.len() + self.joints.len() + self.linear.len() + self.wall_contacts.len()
    }

    /// Number of intact parallel bonds.
    pub fn intact_bonds(&self) -> usize {
        self.bond_state
            .iter()
            .filter(|s| s.status == BondStatus::Bonded)
            .count()
    }

    /// Number of intact smooth-joint bonds.
    pub fn intact_joints(&self) -> usize {
        self.joint_state
            .iter()
            .filter(|s| s.status == BondStatus::Bonded)
            .count()
    }

    /// Bond failures since the last call, in contact order within each step.
    pub fn take_events(&mut self) -> Vec<BondBreak> {
        std::mem::take(&mut self.events)
    }

    /// Rebuild the topology-derived caches after deserialising a saved engine.
    pub fn restore_caches(&mut self) {
        self.build_incidence();
    }

    /// Bring the model up to date (neighbour search, time step, forces) without moving it.
    pub fn prepare(&mut self) -> Result<(), EngineError> {
        if self.needs_rebuild || self.inc_start.len() != self.particles.len() + 1 {
            self.rebuild()?;
            // nothing has moved since the last force pass: refresh the forces with zero
            // displacement increments, or the current velocities would be counted twice
            self.force_pass(0.0, false);
            self.sync_resultants();
        }
        Ok(())
    }

    /// Take `n` steps (on rayon's pool, see [`crate::reduce::on_pool`]); afterwards
    /// [`Particles::force`] and [`Particles::torque`] hold the resultants of the new forces,
    /// as after [`Engine::step`].
    pub fn cycle(&mut self, n: u64) -> Result<(), EngineError> {
        crate::reduce::on_pool(|| {
            for _ in 0..n {
                self.step_deferred()?;
            }
            self.sync_resultants();
            Ok(())
        })
    }

    /// One step: motion, walls, time, neighbour search if needed, forces, and the resultant
    /// force and moment of every particle in [`Particles::force`] and [`Particles::torque`].
    pub fn step(&mut self) -> Result<(), EngineError> {
        self.step_deferred()?;
        self.sync_resultants();
        Ok(())
    }

    /// [`Engine::step`] without the last pass: the resultants of the new contact forces are
    /// summed by the next step's motion pass, which reads the contact forces anyway, so a
    /// stepping loop saves one pass over the particles per step. Until then
    /// [`Particles::force`] and [`Particles::torque`] hold the resultants that moved the
    /// particles in this step; [`Engine::sync_resultants`] brings them up to date. The motion
    /// is bit-identical to that of [`Engine::step`].
    pub fn step_deferred(&mut self) -> Result<(), EngineError> {
        self.advance(self.settings.damping)
    }

    /// [`Engine::step_deferred`] with the local damping coefficient `alpha`.
    fn advance(&mut self, alpha: f64) -> Result<(), EngineError> {
        self.prepare()?;
        let (max_disp, max_near) = self.motion_pass(alpha)?;
        let dt = self.dt;
        let track = self.settings.track_energy;
        let mut wall_move: f64 = 0.0;
        for w in &mut self.walls {
            let d = [w.velocity[0] * dt, w.velocity[1] * dt];
            if track {
                w.work -= 0.5 * dot(w.force, d);
            }
            w.p0 = [w.p0[0] + d[0], w.p0[1] + d[1]];
            w.p1 = [w.p1[0] + d[0], w.p1[1] + d[1]];
            w.moved += norm(d);
            wall_move = wall_move.max(w.moved);
        }
        self.time += dt;
        self.step += 1;
        let skin = self.settings.skin;
        if 2.0 * max_disp > skin || max_disp + wall_move > skin {
            self.rebuild()?;
        } else if self.linear_far > 0 {
            // unless no sleeping candidate can touch in this step (also when a loaded file
            // holds a reference of the wrong length, or a NaN), refresh the two runs
            let asleep = self.near_ref.len() == self.particles.len()
                && 2.0 * max_near + 1e-6 * skin < self.far_gap;
            if !asleep {
                self.refresh_linear();
            }
        }
        self.force_pass(dt, true);
        if track {
            for w in &mut self.walls {
                let d = [w.velocity[0] * dt, w.velocity[1] * dt];
                w.work -= 0.5 * dot(w.force, d);
            }
            self.energy.boundary_work = self.walls.iter().map(|w| w.work).sum();
        }
        self.check_overlap()
    }

    fn check_overlap(&self) -> Result<(), EngineError> {
        let limit = self.settings.max_overlap_ratio;
        // the force pass leaves max(overlap - limit * min radius) per chunk
        let worst = self.acc[..self.force_chunks]
            .iter()
            .map(|a| a.max_val)
            .fold(f64::NEG_INFINITY, f64::max);
        if worst <= 0.0 {
            return Ok(());
        }
        // locate it (rare path)
        let p = &self.particles;
        let ratio = |i: u32, j: u32, rgap: f64| {
            let (i, j) = (i as usize, j as usize);
            (rgap - (norm(sub(p.x[j], p.x[i])) - p.r[i] - p.r[j])) / p.r[i].min(p.r[j])
        };
        let mut best = (0, 0, 0.0);
        for c in &self.linear {
            let r = ratio(c.i, c.j, c.rgap);
            if r > best.2 {
                best = (c.i as usize, c.j as usize, r);
            }
        }
        for c in &self.bonds {
            let r = ratio(c.i, c.j, c.rgap);
            if r > best.2 {
                best = (c.i as usize, c.j as usize, r);
            }
        }
        for c in &self.wall_contacts {
            let r = (c.rgap
                - WallContact::gap(
                    &self.walls[c.wall as usize],
                    p.x[c.p as usize],
                    p.r[c.p as usize],
                ))
                / p.r[c.p as usize];
            if r > best.2 {
                best = (c.p as usize, c.p as usize, r);
            }
        }
        Err(EngineError::ExcessiveOverlap {
            i: best.0,
            j: best.1,
            ratio: best.2,
            limit,
            step: self.step,
            time: self.time,
        })
    }

    /// Motion pass: sum the contact forces on each particle in incidence order (its resultant,
    /// stored in [`Particles::force`] and [`Particles::torque`]), damp, integrate. Returns the
    /// largest displacement since the last neighbour search and since the last refresh of the
    /// sleeping linear candidates (0 when none sleeps).
    fn motion_pass(&mut self, alpha: f64) -> Result<(f64, f64), EngineError> {
        let dt = self.dt;
        let nchunk = step_chunks(self.particles.len());
        self.acc
            .resize(self.acc.len().max(nchunk), ChunkAcc::default());
        let x_ref = &self.x_ref;
        let sleeping = self.linear_far > 0 && self.near_ref.len() == self.particles.len();
        let x_near = sleeping.then_some(&self.near_ref[..]);
        let p = &mut self.particles;
        let acc = &mut self.acc[..nchunk];
        self.kin.resize(p.len(), Kin::default());
        let (mass, inertia, fixity, radius) = (&p.mass, &p.inertia, &p.fixity, &p.r);
        let (slots, inc_start, inc) = (&self.slots, &self.inc_start, &self.inc);
        let (x, v, w) = (
            Chunks::new(&mut p.x, STEP_CHUNK),
            Chunks::new(&mut p.v, STEP_CHUNK),
            Chunks::new(&mut p.w, STEP_CHUNK),
        );
        let (force, torque) = (
            Chunks::new(&mut p.force, STEP_CHUNK),
            Chunks::new(&mut p.torque, STEP_CHUNK),
        );
        let kin = Chunks::new(&mut self.kin, STEP_CHUNK);
        let chunk_acc = Chunks::new(acc, 1);
        let input = MotionInput {
            slots,
            inc_start,
            inc,
            mass,
            inertia,
            fixity,
            radius,
            x_ref,
            x_near,
            inc_slots: self.inc_slots,
            fixed_trip: isa() == Isa::Avx512 || x_ref.len() >= FIXED_TRIP_MIN_PARTICLES,
            predicted: self.settings.damping_velocity == DampingVelocity::Predicted,
            dt,
            alpha,
        };
        team_chunks(&mut self.claims, &[nchunk], members(), &|_, c| {
            // SAFETY: `team_chunks` runs each chunk `c` once, so no two members hold the same
            // chunk of any of these slices.
            unsafe {
                chunk_acc.get(c)[0] = motion_chunk(
                    c * STEP_CHUNK,
                    x.get(c),
                    v.get(c),
                    w.get(c),
                    force.get(c),
                    torque.get(c),
                    kin.get(c),
                    &input,
                );
            }
        });
        let acc = &self.acc[..nchunk];
        let mut max_d2: f64 = 0.0;
        let mut max_near: f64 = 0.0;
        for a in acc.iter() {
            if self.settings.track_energy {
                self.energy.damping += a.dissipated;
            }
            max_d2 = max_d2.max(a.max_val);
            max_near = max_near.max(a.max_near);
        }
        if acc.iter().any(|a| a.flag) {
            let p = &self.particles;
            let particle = (0..p.len())
                .find(|&i| {
                    !(p.x[i][0].is_finite()
                        && p.x[i][1].is_finite()
                        && p.v[i][0].is_finite()
                        && p.v[i][1].is_finite()
                        && p.w[i].is_finite())
                })
                .unwrap_or(0);
            return Err(EngineError::NonFinite {
                particle,
                step: self.step,
                time: self.time,
            });
        }
        Ok((max_d2.sqrt(), max_near.sqrt()))
    }

    /// Force pass: every contact writes its slot; bond failures become events. The relative
    /// displacement increments are the current velocities times `dt` (0 when nothing moved).
    ///
    /// `kin_fresh`: the motion pass has just written [`Kin`] (otherwise it is refreshed here).
    fn force_pass(&mut self, dt: f64, kin_fresh: bool) {
        // the sleeping linear candidates (the front of the store) are not computed
        let far = self.linear_far.min(self.linear.len());
        let (nb, nj, nl_all, nw) = (
            self.bonds.len(),
            self.joints.len(),
            self.linear.len(),
            self.wall_contacts.len(),
        );
        let nl = nl_all - far;
        let (cb, cj, cl, cw) = (
            step_chunks(nb),
            step_chunks(nj),
            step_chunks(nl),
            step_chunks(nw),
        );
        let total = cb + cj + cl + cw;
        self.force_chunks = total;
        if !kin_fresh || self.kin.len() != self.particles.len() {
            self.refresh_kin();
        }
        if self.acc.len() < total {
            self.acc.resize(total, ChunkAcc::default());
        }
        self.slots.resize(nb + nj + nl_all + nw, Slot::default());
        if self.break_energy.len() < nb + nj {
            self.break_energy.resize(nb + nj, 0.0);
        }
        let (brk_b, brk_j) = self.break_energy[..nb + nj].split_at_mut(nb);
        let p = &self.particles;
        let (acc_b, rest) = self.acc[..total].split_at_mut(cb);
        let (acc_j, rest) = rest.split_at_mut(cj);
        let (acc_l, acc_w) = rest.split_at_mut(cl);
        let (s_b, rest) = self.slots.split_at_mut(nb);
        let (s_j, rest) = rest.split_at_mut(nj);
        let (s_l, s_w) = rest.split_at_mut(nl_all);
        let s_l = &mut s_l[far..];
        let kin = &self.kin;
        let classes = &self.bond_classes;
        let limit = self.settings.max_overlap_ratio;
        let walls = &self.walls;
        let (bonds, joints) = (&self.bonds, &self.joints);
        /// A store's accumulators (one per chunk), states and slots, in chunks.
        #[allow(clippy::type_complexity)]
        fn chunked<'a, S>(
            a: &'a mut [ChunkAcc],
            s: &'a mut [S],
            o: &'a mut [Slot],
        ) -> (Chunks<'a, ChunkAcc>, Chunks<'a, S>, Chunks<'a, Slot>) {
            (
                Chunks::new(a, 1),
                Chunks::new(s, STEP_CHUNK),
                Chunks::new(o, STEP_CHUNK),
            )
        }
        let (acc_b, state_b, out_b) = chunked(acc_b, &mut self.bond_state[..], s_b);
        let brk_b = Chunks::new(brk_b, STEP_CHUNK);
        let (acc_j, state_j, out_j) = chunked(acc_j, &mut self.joint_state[..], s_j);
        let brk_j = Chunks::new(brk_j, STEP_CHUNK);
        let (acc_l, state_l, out_l) = chunked(acc_l, &mut self.linear[far..], s_l);
        let (acc_w, state_w, out_w) = chunked(acc_w, &mut self.wall_contacts[..], s_w);
        let part = |c: usize, n: usize| chunk_range(c, STEP_CHUNK, n);
        team_chunks(
            &mut self.claims,
            &[cb, cj, cl, cw],
            members(),
            &|store, c| {
                // SAFETY: `team_chunks` runs each chunk `c` of each store once, so no two members
                // hold the same chunk of any of these slices.
                unsafe {
                    match store {
                        0 => {
                            acc_b.get(c)[0] = bond_chunk(
                                &bonds[part(c, nb)],
                                state_b.get(c),
                                out_b.get(c),
                                brk_b.get(c),
                                kin,
                                classes,
                                dt,
                                limit,
                            )
                        }
                        1 => {
                            acc_j.get(c)[0] = joint_chunk(
                                &joints[part(c, nj)],
                                state_j.get(c),
                                out_j.get(c),
                                brk_j.get(c),
                                kin,
                                dt,
                            )
                        }
                        2 => {
                            acc_l.get(c)[0] =
                                linear_chunk(state_l.get(c), out_l.get(c), kin, dt, limit)
                        }
                        _ => {
                            let mut r = ChunkAcc::fresh();
                            for (wc, out) in state_w.get(c).iter_mut().zip(out_w.get(c)) {
                                let i = wc.p as usize;
                                let (slot, diss) = wc.step(
                                    &walls[wc.wall as usize],
                                    p.x[i],
                                    p.v[i],
                                    p.w[i],
                                    p.r[i],
                                    dt,
                                );
                                *out = slot.into();
                                r.dissipated += diss;
                                if wc.fn_ > 0.0 {
                                    r.max_val = r.max_val.max(wc.fn_ / wc.kn - limit * p.r[i]);
                                }
                            }
                            acc_w.get(c)[0] = r;
                        }
                    }
                }
            },
        );
        // sequential, ordered reductions
        let track = self.settings.track_energy;
        for a in &self.acc[..total] {
            if track {
                self.energy.friction += a.dissipated;
                self.energy.bond_break += a.broken;
            }
        }
        for w in &mut self.walls {
            w.force = [0.0; 2];
        }
        for (c, s) in self
            .wall_contacts
            .iter()
            .zip(&self.slots[nb + nj + nl_all..])
        {
            let w = &mut self.walls[c.wall as usize];
            let f = s.f();
            w.force[0] -= f[0];
            w.force[1] -= f[1];
        }
        if self.acc[..cb].iter().any(|a| a.flag) {
            let states = &mut self.bond_state;
            let broken = Self::broken_in_pass(&self.acc, 0, nb, |k| {
                std::mem::take(&mut states[k].just_broke)
            });
            let events = self.failure_events(&self.bond_store(), &broken, 0);
            self.events.extend(events);
        }
        if self.acc[cb..cb + cj].iter().any(|a| a.flag) {
            let states = &mut self.joint_state;
            let broken = Self::broken_in_pass(&self.acc, cb, nj, |k| {
                std::mem::take(&mut states[k].just_broke)
            });
            let events = self.failure_events(&self.joint_store(), &broken, nb);
            self.events.extend(events);
        }
    }

    /// Mirror positions, velocities, spins and radii into the packed [`Kin`] array.
    fn refresh_kin(&mut self) {
        let p = &self.particles;
        self.kin.resize(p.len(), Kin::default());
        self.kin
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, ks)| {
                for (k, out) in ks.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    *out = Kin {
                        x: p.x[i],
                        v: p.v[i],
                        w: p.w[i],
                        r: p.r[i],
                    };
                }
            });
    }

    /// Bring [`Particles::force`] and [`Particles::torque`] up to date after
    /// [`Engine::step_deferred`]: the resultant of the current contact forces on each particle,
    /// summed in incidence (slot) order, the same sums the next motion pass makes. Before the
    /// first force pass (no incidence lists yet) there is nothing to sum and it does nothing.
    pub fn sync_resultants(&mut self) {
        let slots = &self.slots;
        let inc_start = &self.inc_start;
        let inc = &self.inc;
        let p = &mut self.particles;
        if inc_start.len() != p.len() + 1 {
            return;
        }
        p.force
            .par_chunks_mut(CHUNK)
            .zip(p.torque.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (fs, ts))| {
                for k in 0..fs.len() {
                    let i = c * CHUNK + k;
                    (fs[k], ts[k]) = resultant::<false>(
                        slots,
                        &inc[inc_start[i] as usize..inc_start[i + 1] as usize],
                    );
                }
            });
    }

    /// Contacts of one store that broke in this force pass, in contact order: the store's
    /// chunks start at `first_chunk` in the accumulator, `broke(k)` reads and clears the flag.
    fn broken_in_pass(
        acc: &[ChunkAcc],
        first_chunk: usize,
        len: usize,
        mut broke: impl FnMut(usize) -> bool,
    ) -> Vec<usize> {
        let mut out = Vec::new();
        for c in 0..step_chunks(len) {
            if acc[first_chunk + c].flag {
                out.extend(chunk_range(c, STEP_CHUNK, len).filter(|&k| broke(k)));
            }
        }
        out
    }

    /// Event of a failed bond of `status` between `i` and `j`.
    #[allow(clippy::too_many_arguments)]
    fn event(
        &self,
        i: u32,
        j: u32,
        normal: Option<[f64; 2]>,
        status: BondStatus,
        model: BondModel,
        size: f64,
        energy: f64,
    ) -> BondBreak {
        let g = self.pair(i, j).geometry();
        BondBreak {
            step: self.step,
            time: self.time,
            position: g.xc,
            i,
            j,
            normal: normal.unwrap_or(g.n),
            mode: if status == BondStatus::BrokenTension {
                FailureMode::Tension
            } else {
                FailureMode::Shear
            },
            model,
            size,
            energy,
        }
    }

    /// The failure events of the contacts `broken` (in contact order) of `store`, whose break
    /// energies start at `first_slot` in the scratch (bonds, then joints).
    fn failure_events(
        &self,
        store: &impl ContactStore,
        broken: &[usize],
        first_slot: usize,
    ) -> Vec<BondBreak> {
        broken
            .iter()
            .filter_map(|&k| {
                let f = store.failure(k)?;
                let (i, j) = store.ends(k);
                Some(self.event(
                    i,
                    j,
                    f.normal,
                    f.status,
                    f.model,
                    f.size,
                    self.break_energy[first_slot + k],
                ))
            })
            .collect()
    }

    /// Kinematics of the pair (i, j).
    pub fn pair(&self, i: u32, j: u32) -> Pair {
        let p = &self.particles;
        let (i, j) = (i as usize, j as usize);
        Pair {
            x1: p.x[i],
            x2: p.x[j],
            v1: p.v[i],
            v2: p.v[j],
            w1: p.w[i],
            w2: p.w[j],
            r1: p.r[i],
            r2: p.r[j],
        }
    }

    /// Neighbour search: drop broken bonds into the linear list, find candidate pairs and wall
    /// candidates, carry over contact histories, rebuild the incidence lists and the time step.
    fn rebuild(&mut self) -> Result<(), EngineError> {
        self.rebuilds += 1;
        let n = self.particles.len();
        // 1. broken bonds leave the bond list; their linear part carries on.
        let mut carried: Vec<LinearContact> = Vec::new();
        if self
            .bond_state
            .iter()
            .any(|s| s.status != BondStatus::Bonded)
        {
            let mut keep_p = Vec::with_capacity(self.bonds.len());
            let mut keep_s = Vec::with_capacity(self.bonds.len());
            for (k, (p, s)) in self.bonds.iter().zip(&self.bond_state).enumerate() {
                if s.status == BondStatus::Bonded {
                    keep_p.push(*p);
                    keep_s.push(*s);
                } else {
                    let c = self.bond_coeffs(k);
                    carried.push(LinearContact {
                        i: p.i,
                        j: p.j,
                        kn: c.kn,
                        ks: c.ks,
                        fric: c.fric,
                        rgap: p.rgap,
                        fn_: s.lin_fn,
                        fs: s.lin_fs,
                    });
                }
            }
            self.bonds = keep_p;
            self.bond_state = keep_s;
        }
        carried.extend(self.linear.iter().copied());
        carried.sort_unstable_by_key(|c| (c.i, c.j));
        // 2. the partners of persistent contacts (bonds and joints) are excluded from the search.
        // (counted, then filled, straight from the stores: no list of pairs in between)
        let mut pstart = vec![0u32; n + 1];
        for_each_store!(self, |store, _first| {
            if store.persistent() {
                for k in 0..store.len() {
                    pstart[store.ends(k).0 as usize + 1] += 1;
                }
            }
        });
        for i in 0..n {
            pstart[i + 1] += pstart[i];
        }
        let mut fill = pstart.clone();
        let mut partners = vec![0u32; pstart[n] as usize];
        for_each_store!(self, |store, _first| {
            if store.persistent() {
                for k in 0..store.len() {
                    let (a, b) = store.ends(k);
                    partners[fill[a as usize] as usize] = b;
                    fill[a as usize] += 1;
                }
            }
        });
        let skin = self.settings.skin;
        let pairs = candidate_pairs(&self.particles.x, &self.particles.r, skin, |i, j| {
            partners[pstart[i as usize] as usize..pstart[i as usize + 1] as usize].contains(&j)
        });
        // 3. merge histories
        let mut linear = Vec::with_capacity(pairs.len());
        let mut k = 0;
        for &(i, j) in &pairs {
            while k < carried.len() && (carried[k].i, carried[k].j) < (i, j) {
                k += 1;
            }
            if k < carried.len() && (carried[k].i, carried[k].j) == (i, j) {
                linear.push(carried[k]);
            } else {
                let (kn, ks, fric) = self.linear_stiffness(i as usize, j as usize);
                linear.push(LinearContact {
                    i,
                    j,
                    kn,
                    ks,
                    fric,
                    rgap: 0.0,
                    fn_: 0.0,
                    fs: 0.0,
                });
            }
        }
        // one run in (i, j) order until the split below
        self.linear = linear;
        self.linear_far = 0;
        // 4. wall candidates
        let mut old = std::mem::take(&mut self.wall_contacts);
        old.sort_unstable_by_key(|c| (c.wall, c.p));
        let mut wc = Vec::new();
        let p = &self.particles;
        for (wi, w) in self.walls.iter().enumerate() {
            let near: Vec<u32> = (0..n as u32)
                .into_par_iter()
                .filter(|&i| WallContact::gap(w, p.x[i as usize], p.r[i as usize]) < skin)
                .collect();
            for i in near {
                let key = (wi as u32, i);
                match old.binary_search_by_key(&key, |c| (c.wall, c.p)) {
                    Ok(pos) => wc.push(old[pos]),
                    Err(_) => wc.push(WallContact::new(i, wi as u32, w, p.r[i as usize])),
                }
            }
        }
        self.wall_contacts = wc;
        for w in &mut self.walls {
            w.moved = 0.0;
        }
        self.x_ref.clone_from(&self.particles.x);
        if let Some(dt) = self.settings.fixed_dt {
            self.dt = dt;
        } else {
            let critical = match self.settings.timestep_method {
                TimestepMethod::Pfc => self.critical_timestep()?,
                TimestepMethod::Eigenvalue => match self.stable_timestep() {
                    Some(dt) => dt,
                    None => self.critical_timestep()?,
                },
            };
            self.dt = critical * self.settings.timestep_safety;
        }
        // after the time step, which sums over the linear contacts in (i, j) order
        self.partition_linear();
        self.build_incidence();
        self.needs_rebuild = false;
        Ok(())
    }

    /// Linear candidates that the force pass skips at present (the front of [`Engine::linear`]).
    ///
    /// **The two-level contact list.** The neighbour search tracks every unbonded pair closer than
    /// R_i + R_j + `skin` and runs again once a particle has moved skin/2, so that no pair outside
    /// the list can touch in between. Most of those candidates are open, and a test moves its
    /// particles little, so the search runs rarely and the open pairs cost a force evaluation in
    /// every step for nothing (on the paper-resolution UCS specimen 31,336 of 150,457 contacts at
    /// skin = 0.5 rmin). With [`Settings::active_skin`] = t the list is split at each search and
    /// each refresh: a candidate whose gap less its reference gap, m = g - g_r, is at least t, and
    /// which carries no force (F_n = F_s = 0), *sleeps*; the others are computed. Its gap can
    /// shrink by at most |u_i| + |u_j| <= 2 D, with D the largest displacement of any particle
    /// since the refresh (the motion pass measures it), and the linear law gives it no force while
    /// m > 0 (an inactive contact carries none and forgets its shear force, `contact/linear.rs`).
    /// So while 2 D < min m over the sleepers its force and state would be exactly zero, and
    /// skipping it changes nothing; before 2 D reaches that minimum the two runs are merged and
    /// split again at the current positions (`Engine::refresh_linear`).
    ///
    /// The result is exact: the computed run keeps the (i, j) order, so every particle sums the
    /// same non-zero forces in the same order (a sleeper's zero adds nothing, and an accumulator
    /// that starts at +0 never turns into -0), and the time step still counts every candidate, so
    /// the trajectories are bit-identical to computing all of them
    /// (`sleeping_candidates_change_no_trajectory` in `tests/determinism.rs`). Only the energy
    /// ledger's last bits move, because the linear contacts' friction sums are grouped by chunks of
    /// the computed run.
    pub fn sleeping_linear(&self) -> usize {
        self.linear_far.min(self.linear.len())
    }

    /// The linear contacts in (i, j) order whatever sleeps: the two runs of [`Engine::linear`]
    /// merged. The time step sums over them in this order, so that it does not depend on the
    /// split.
    pub fn linear_in_order(&self) -> impl Iterator<Item = &LinearContact> + '_ {
        self.linear_store().in_order()
    }

    /// Checks that every contact store is consistent and indexes only particles, walls and
    /// bond classes that exist ([`ContactStore::valid`]): what a decoded file must pass before
    /// the engine steps it, as the step indexes without bounds checks in its vector kernels.
    pub fn check_contacts(&self) -> Result<(), &'static str> {
        let (n, walls) = (self.particles.len(), self.walls.len());
        let mut result = Ok(());
        for_each_store!(self, |store, _first| {
            if result.is_ok() {
                if !store.consistent() {
                    result = Err("contact arrays of different lengths");
                } else if !(0..store.len()).all(|k| store.valid(k, n, walls)) {
                    result = Err("contact index out of range");
                }
            }
        });
        result
    }

    /// The parallel bonds as [`ContactStore`].
    pub(crate) fn bond_store(&self) -> BondStore<'_> {
        BondStore {
            props: &self.bonds,
            state: &self.bond_state,
            classes: &self.bond_classes,
            radii: &self.particles.r,
        }
    }

    /// The smooth joints as [`ContactStore`].
    pub(crate) fn joint_store(&self) -> JointStore<'_> {
        JointStore {
            props: &self.joints,
            state: &self.joint_state,
        }
    }

    /// The linear contacts and candidates as [`ContactStore`].
    pub(crate) fn linear_store(&self) -> LinearStore<'_> {
        LinearStore {
            contacts: &self.linear,
            sleeping: self.sleeping_linear(),
        }
    }

    /// The wall contacts as [`ContactStore`].
    pub(crate) fn wall_store(&self) -> WallStore<'_> {
        WallStore {
            contacts: &self.wall_contacts,
        }
    }

    /// Split [`Engine::linear`], given in (i, j) order, into the sleeping candidates (front) and
    /// the computed contacts (back), each in (i, j) order, at the current positions (see
    /// [`Engine::sleeping_linear`]). Does not rebuild the incidence lists.
    fn partition_linear(&mut self) {
        let t = match self.settings.active_skin {
            // t > 0: a new candidate that already overlaps has no force yet, and must not sleep
            Some(t) if t > 0.0 && t < self.settings.skin => t,
            _ => {
                self.linear_far = 0;
                self.far_gap = f64::MAX;
                self.near_ref.clear();
                return;
            }
        };
        let p = &self.particles;
        let mut far = Vec::with_capacity(self.linear.len());
        let mut near = Vec::with_capacity(self.linear.len());
        let mut far_gap = f64::MAX;
        for c in self.linear.drain(..) {
            let (i, j) = (c.i as usize, c.j as usize);
            let m = norm(sub(p.x[j], p.x[i])) - p.r[i] - p.r[j] - c.rgap;
            if c.fn_ == 0.0 && c.fs == 0.0 && m >= t {
                far_gap = far_gap.min(m);
                far.push(c);
            } else {
                near.push(c);
            }
        }
        self.linear_far = far.len();
        far.append(&mut near);
        self.linear = far;
        self.far_gap = far_gap;
        self.near_ref.clone_from(&p.x);
    }

    /// Merge the two runs of [`Engine::linear`] back into (i, j) order, split them again at the
    /// current positions and rebuild the incidence lists: the refresh of the two-level list
    /// ([`Engine::sleeping_linear`]), far cheaper than a neighbour search (no grid, no time step).
    fn refresh_linear(&mut self) {
        self.linear_refreshes += 1;
        let merged: Vec<LinearContact> = self.linear_in_order().copied().collect();
        self.linear = merged;
        self.partition_linear();
        self.build_incidence();
    }

    /// Incidence lists: for each particle the slots that act on it, in slot order.
    fn build_incidence(&mut self) {
        let n = self.particles.len();
        let mut start = vec![0u32; n + 1];
        let ends = self.contact_ends();
        // the slots of the sleeping linear candidates act on nobody (zero forces)
        let far_start = self.bonds.len() + self.joints.len();
        let far = far_start..far_start + self.linear_far.min(self.linear.len());
        for (s, &(a, b)) in ends.iter().enumerate() {
            if far.contains(&s) {
                continue;
            }
            if a != u32::MAX {
                start[a as usize + 1] += 1;
            }
            start[b as usize + 1] += 1;
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        // FIXED_INC entries of padding past the last list: the motion pass reads that many
        // for every particle (`lanes::fixed_trip_sums`); slot 0 is then read and unused
        let mut inc = vec![0u32; start[n] as usize + FIXED_INC];
        for (s, &(a, b)) in ends.iter().enumerate() {
            if far.contains(&s) {
                continue;
            }
            if a != u32::MAX {
                inc[fill[a as usize] as usize] = (s as u32) << 1;
                fill[a as usize] += 1;
            }
            inc[fill[b as usize] as usize] = ((s as u32) << 1) | 1;
            fill[b as usize] += 1;
        }
        self.inc_start = start;
        self.inc = inc;
        self.inc_slots = ends.len();
        self.slots.resize(self.contact_count(), Slot::default());
        self.slots[far].fill(Slot::default());
    }

    /// (end 1, end 2) of every slot in slot order; end 1 of a wall contact is `u32::MAX`.
    fn contact_ends(&self) -> Vec<(u32, u32)> {
        self.slot_ends().collect()
    }

    /// Critical time step: min over particles of sqrt(m / k_t) and sqrt(I / k_r), with k_t the
    /// sum over the particle's contacts of max(k_n, k_s) (linear plus bond or joint) and k_r the
    /// sum of k_s R^2 plus the bond bending stiffness k_bar_n I (docs/reference/contact-models.md,
    /// numerics).
    pub fn critical_timestep(&self) -> Result<f64, EngineError> {
        let n = self.particles.len();
        let p = &self.particles;
        let mut kt = vec![0.0; n];
        let mut kr = vec![0.0; n];
        let mut add = |i: u32, kn: f64, ks: f64, kb: f64| {
            let i = i as usize;
            kt[i] += kn.max(ks);
            kr[i] += ks * p.r[i] * p.r[i] + kb;
        };
        for_each_store!(self, |store, _first| {
            store.for_each_springs(|s| {
                if let Some(i) = s.i() {
                    add(i, s.kn, s.ks, s.kb);
                }
                add(s.j, s.kn, s.ks, s.kb);
            });
        });
        let mut dt = f64::INFINITY;
        for i in 0..n {
            if kt[i] > 0.0 {
                dt = dt.min((p.mass[i] / kt[i]).sqrt());
            }
            if kr[i] > 0.0 {
                dt = dt.min((p.inertia[i] / kr[i]).sqrt());
            }
        }
        if dt.is_finite() && dt > 0.0 {
            return Ok(dt);
        }
        // no contacts at all: use the stiffest possible contact of the smallest particle
        let emax = self.materials.iter().map(|m| m.emod).fold(0.0, f64::max);
        let mut dt = f64::INFINITY;
        for i in 0..n {
            if emax > 0.0 {
                dt = dt.min((p.mass[i] / (2.0 * emax)).sqrt());
            }
        }
        if dt.is_finite() && dt > 0.0 {
            Ok(dt)
        } else {
            Err(EngineError::NoTimestep(
                "no particle has mass and stiffness; set numerics.fixed_dt or add materials".into(),
            ))
        }
    }

    /// Kinetic energy sum(m v^2/2 + I w^2/2) (J).
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        det_sum(p.len(), |i| {
            0.5 * p.mass[i] * dot(p.v[i], p.v[i]) + 0.5 * p.inertia[i] * p.w[i] * p.w[i]
        })
    }

    /// Strain energy stored in all springs, bonds and joints (J).
    pub fn strain_energy(&self) -> f64 {
        let mut total = 0.0;
        for_each_store!(self, |store, _first| {
            total += det_sum(store.len(), |k| store.strain_energy(k));
        });
        total
    }

    /// The energy ledger with the kinetic and strain snapshots filled in.
    pub fn energy(&self) -> EnergyLedger {
        let mut e = self.energy;
        e.kinetic = self.kinetic_energy();
        e.strain = self.strain_energy();
        e
    }

    /// Ratio of the mean unbalanced force to the mean contact force over free particles (PFC's
    /// "average ratio"); 0 when no contact carries force.
    pub fn mean_force_ratio(&self) -> f64 {
        let p = &self.particles;
        let unbal = det_sum(p.len(), |i| {
            if p.fixity[i] & FIX_TRANSLATION == 0 {
                norm(p.force[i])
            } else {
                0.0
            }
        });
        let s = &self.slots;
        let contact = det_sum(s.len(), |k| norm(s[k].f()));
        let active = det_sum(s.len(), |k| if s[k].f() != [0.0; 2] { 1.0 } else { 0.0 });
        let free = det_sum(p.len(), |i| {
            if p.fixity[i] & FIX_TRANSLATION == 0 {
                1.0
            } else {
                0.0
            }
        });
        if contact == 0.0 || free == 0.0 {
            return 0.0;
        }
        (unbal / free) / (contact / active)
    }

    /// Force of the last force pass in slot order (bonds, joints, linear, walls); each [`Slot`]
    /// gives its force and moments with [`Slot::f`], [`Slot::t1`] and [`Slot::t2`].
    pub fn slots(&self) -> &[Slot] {
        &self.slots
    }

    /// A hash of every position, velocity, spin and contact force (FNV-1a over the bit patterns).
    pub fn state_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf29ce484222325;
        let mut eat = |v: f64| {
            for b in v.to_bits().to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x100000001b3);
            }
        };
        let p = &self.particles;
        for i in 0..p.len() {
            eat(p.x[i][0]);
            eat(p.x[i][1]);
            eat(p.v[i][0]);
            eat(p.v[i][1]);
            eat(p.w[i]);
        }
        for s in &self.slots {
            let f = s.f();
            eat(f[0]);
            eat(f[1]);
            eat(s.t1());
            eat(s.t2());
        }
        h
    }

    /// Number of contacts (slots) acting on each particle with a non-zero force.
    pub fn coordination(&self) -> Vec<u32> {
        let n = self.particles.len();
        let mut c = vec![0u32; n];
        for (s, (a, b)) in self.slots.iter().zip(self.contact_ends()) {
            if s.f() != [0.0; 2] {
                if a != u32::MAX {
                    c[a as usize] += 1;
                }
                c[b as usize] += 1;
            }
        }
        c
    }
}
