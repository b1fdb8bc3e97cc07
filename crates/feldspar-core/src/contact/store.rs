//! The contact stores as the engine's model-independent passes see them.
//!
//! Each contact model keeps its contacts in a store of its own (flat vectors of properties and
//! state, [`crate::Engine`]'s fields), and its force law runs over that store in the force pass.
//! Everything else the engine does with contacts is the same for every model once a few facts
//! about each contact are known: its ends (the slot order, the incidence lists, the stresses),
//! its linearised springs (the critical time step and the stiffness matrix of
//! [`crate::stability`]), its strain energy (the energy ledger) and, for a bond that can fail,
//! the event it leaves. [`ContactStore`] is that list of facts, implemented by a read-only view
//! of each store ([`BondStore`], [`JointStore`], [`LinearStore`], [`WallStore`]), and the engine's
//! passes are written once over it (statically dispatched: the engine names its stores in slot
//! order in its `for_each_store!` macro, so no contact goes through a trait object).
//!
//! A new contact model therefore needs its law (a file in `contact/`), a view implementing
//! [`ContactStore`] here, its store's fields and `add_*` method in the engine, one line in
//! `for_each_store!` and one arm in the force pass (ARCHITECTURE.md, "Adding a contact model").

use super::linear::spring_energy;
use super::pbond::{contact_energy, BondClass, BondProps, BondState, BondStatus};
use super::sjoint::{joint_energy, JointProps, JointState};
use super::{LinearContact, WallContact};
use crate::events::BondModel;

/// What a contact's end 1 is, and where its normal spring points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Layout {
    /// End 1 is particle `i`; the normal spring lies along the centre line from end 1 to
    /// end 2, with lever arms from the centres to the contact point halfway across the gap.
    CentreLine {
        /// End 1.
        i: u32,
    },
    /// End 1 is particle `i`; the normal spring lies along a fixed normal (a smooth joint's
    /// n_j), the shear spring along its tangent; the lever arms are those of the centre line,
    /// or none when the contact sees the centres' translation alone
    /// ([`crate::contact::sjoint::JointKinematics::Centres`]).
    Fixed {
        /// End 1.
        i: u32,
        /// The unit normal.
        normal: [f64; 2],
        /// Whether the springs act at the contact point (with the centre line's lever arms).
        lever_arms: bool,
    },
    /// End 1 is wall `wall`; the normal spring points from its closest point to the particle.
    Wall {
        /// The wall.
        wall: u32,
    },
}

/// A contact's linearised springs: what the critical time step and the stiffness matrix need.
///
/// The critical time step adds max(k_n, k_s) to each end's translational stiffness and
/// k_s R^2 + k_b to its rotational one (docs/reference/contact-models.md, numerics); the
/// stiffness matrix puts k_n along the normal, k_s along the tangent and k_b on the relative
/// rotation (the [`crate::stability`] module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Springs {
    /// End 2 (the particle of a wall contact).
    pub j: u32,
    /// Normal stiffness (N/m).
    pub kn: f64,
    /// Shear stiffness (N/m).
    pub ks: f64,
    /// Bending stiffness on the relative rotation (N m/rad): a parallel bond's k_bar_n I.
    pub kb: f64,
    /// End 1 and the normal spring's direction.
    pub layout: Layout,
}

impl Springs {
    /// End 1 when it is a particle (`None` for a wall).
    pub fn i(&self) -> Option<u32> {
        match self.layout {
            Layout::CentreLine { i } | Layout::Fixed { i, .. } => Some(i),
            Layout::Wall { .. } => None,
        }
    }
}

/// The model-specific part of a failure event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Failure {
    /// The crack plane's normal when the model fixes it (a smooth joint's n_j); `None`: the
    /// centre line at failure.
    pub normal: Option<[f64; 2]>,
    /// The contact model.
    pub model: BondModel,
    /// The crack's size: the bond's diameter (m).
    pub size: f64,
    /// How it broke.
    pub status: BondStatus,
}

/// What the engine's model-independent passes need of a store of contacts (module docs).
pub(crate) trait ContactStore {
    /// Number of contacts (slots) in the store.
    fn len(&self) -> usize;

    /// (end 1, end 2) of contact `k` in slot order; end 1 of a wall contact is `u32::MAX`.
    fn ends(&self, k: usize) -> (u32, u32);

    /// Calls `f` with every contact's [`Springs`], in the order the time step sums them (slot
    /// order, except where the store says otherwise).
    fn for_each_springs(&self, f: impl FnMut(Springs));

    /// Strain energy of contact `k` (J).
    fn strain_energy(&self, k: usize) -> f64;

    /// Whether the store's parallel arrays (properties and states) have one entry per contact.
    fn consistent(&self) -> bool {
        true
    }

    /// Whether contact `k` indexes only what exists: two distinct particles below `particles`
    /// (a wall contact: a particle and a wall below `walls`), and whatever else the store
    /// indexes. A file that decodes can still break this; the loaders check it before any step.
    fn valid(&self, k: usize, particles: usize, _walls: usize) -> bool {
        let (i, j) = self.ends(k);
        (i as usize) < particles && (j as usize) < particles && i != j
    }

    /// Whether the store's contacts persist whatever the particles do (bonds and joints): the
    /// neighbour search then leaves their pairs out of the linear candidates.
    fn persistent(&self) -> bool {
        false
    }

    /// The failure of contact `k`, for stores whose contacts can fail.
    fn failure(&self, _k: usize) -> Option<Failure> {
        None
    }
}

/// The parallel bonds: properties, states, the bond classes and the particle radii that their
/// stiffnesses derive from ([`BondClass::coeffs`]).
pub(crate) struct BondStore<'a> {
    pub props: &'a [BondProps],
    pub state: &'a [BondState],
    pub classes: &'a [BondClass],
    pub radii: &'a [f64],
}

impl BondStore<'_> {
    fn coeffs(&self, k: usize) -> super::BondCoeffs {
        let b = &self.props[k];
        self.classes[b.class as usize].coeffs(
            b.rgap,
            b.q,
            self.radii[b.i as usize],
            self.radii[b.j as usize],
        )
    }
}

impl ContactStore for BondStore<'_> {
    fn len(&self) -> usize {
        self.props.len()
    }

    fn ends(&self, k: usize) -> (u32, u32) {
        (self.props[k].i, self.props[k].j)
    }

    /// An intact bond adds its bond springs to the linear ones (k_n + k_bar_n A, k_s + k_bar_s A,
    /// bending k_bar_n I); a broken one, still listed until the next search, has the linear
    /// springs alone.
    fn for_each_springs(&self, mut f: impl FnMut(Springs)) {
        for (k, (b, s)) in self.props.iter().zip(self.state).enumerate() {
            let c = self.coeffs(k);
            let (kn, ks, kb) = if s.status == BondStatus::Bonded {
                (c.kn + c.kbn_a, c.ks + c.kbs_a, c.kbn_i)
            } else {
                (c.kn, c.ks, 0.0)
            };
            f(Springs {
                j: b.j,
                kn,
                ks,
                kb,
                layout: Layout::CentreLine { i: b.i },
            });
        }
    }

    fn strain_energy(&self, k: usize) -> f64 {
        contact_energy(&self.coeffs(k), &self.state[k])
    }

    fn consistent(&self) -> bool {
        self.props.len() == self.state.len()
    }

    fn valid(&self, k: usize, particles: usize, _walls: usize) -> bool {
        let b = &self.props[k];
        (b.i as usize) < particles
            && (b.j as usize) < particles
            && b.i != b.j
            && (b.class as usize) < self.classes.len()
    }

    fn persistent(&self) -> bool {
        true
    }

    fn failure(&self, k: usize) -> Option<Failure> {
        Some(Failure {
            normal: None,
            model: BondModel::ParallelBond,
            size: 2.0 * self.coeffs(k).rbar,
            status: self.state[k].status,
        })
    }
}

/// The smooth joints.
pub(crate) struct JointStore<'a> {
    pub props: &'a [JointProps],
    pub state: &'a [JointState],
}

impl ContactStore for JointStore<'_> {
    fn len(&self) -> usize {
        self.props.len()
    }

    fn ends(&self, k: usize) -> (u32, u32) {
        (self.props[k].i, self.props[k].j)
    }

    /// k_n A along n_j and k_s A along its tangent, bonded or not (a joint persists).
    fn for_each_springs(&self, mut f: impl FnMut(Springs)) {
        for jt in self.props {
            f(Springs {
                j: jt.j,
                kn: jt.kn_a,
                ks: jt.ks_a,
                kb: 0.0,
                layout: Layout::Fixed {
                    i: jt.i,
                    normal: jt.nj,
                    lever_arms: !jt.centres,
                },
            });
        }
    }

    fn strain_energy(&self, k: usize) -> f64 {
        joint_energy(&self.props[k], &self.state[k])
    }

    fn consistent(&self) -> bool {
        self.props.len() == self.state.len()
    }

    fn persistent(&self) -> bool {
        true
    }

    fn failure(&self, k: usize) -> Option<Failure> {
        let jt = &self.props[k];
        Some(Failure {
            normal: Some(jt.nj),
            model: BondModel::SmoothJoint,
            size: 2.0 * jt.radius,
            status: self.state[k].status,
        })
    }
}

/// The linear contacts and candidates: the first `sleeping` of them sleep (left out of the
/// force pass), each run in (i, j) order.
pub(crate) struct LinearStore<'a> {
    pub contacts: &'a [LinearContact],
    pub sleeping: usize,
}

impl<'a> LinearStore<'a> {
    /// The contacts in (i, j) order whatever sleeps: the two runs merged.
    pub fn in_order(&self) -> impl Iterator<Item = &'a LinearContact> + 'a {
        let (mut a, mut b) = self
            .contacts
            .split_at(self.sleeping.min(self.contacts.len()));
        std::iter::from_fn(move || {
            let take_a = match (a.first(), b.first()) {
                (Some(x), Some(y)) => (x.i, x.j) < (y.i, y.j),
                (Some(_), None) => true,
                (None, Some(_)) => false,
                (None, None) => return None,
            };
            let run = if take_a { &mut a } else { &mut b };
            let (first, rest) = run.split_first()?;
            *run = rest;
            Some(first)
        })
    }
}

impl ContactStore for LinearStore<'_> {
    fn len(&self) -> usize {
        self.contacts.len()
    }

    fn ends(&self, k: usize) -> (u32, u32) {
        (self.contacts[k].i, self.contacts[k].j)
    }

    /// In (i, j) order ([`LinearStore::in_order`]), so that the time step does not depend on
    /// which candidates sleep.
    fn for_each_springs(&self, mut f: impl FnMut(Springs)) {
        for c in self.in_order() {
            f(Springs {
                j: c.j,
                kn: c.kn,
                ks: c.ks,
                kb: 0.0,
                layout: Layout::CentreLine { i: c.i },
            });
        }
    }

    fn strain_energy(&self, k: usize) -> f64 {
        self.contacts[k].strain_energy()
    }
}

/// The particle-wall contacts and candidates.
pub(crate) struct WallStore<'a> {
    pub contacts: &'a [WallContact],
}

impl ContactStore for WallStore<'_> {
    fn len(&self) -> usize {
        self.contacts.len()
    }

    fn ends(&self, k: usize) -> (u32, u32) {
        (u32::MAX, self.contacts[k].p)
    }

    fn for_each_springs(&self, mut f: impl FnMut(Springs)) {
        for c in self.contacts {
            f(Springs {
                j: c.p,
                kn: c.kn,
                ks: c.ks,
                kb: 0.0,
                layout: Layout::Wall { wall: c.wall },
            });
        }
    }

    fn strain_energy(&self, k: usize) -> f64 {
        let c = &self.contacts[k];
        spring_energy(c.fn_, c.kn) + spring_energy(c.fs, c.ks)
    }

    fn valid(&self, k: usize, particles: usize, walls: usize) -> bool {
        let c = &self.contacts[k];
        (c.p as usize) < particles && (c.wall as usize) < walls
    }
}

#[cfg(test)]
mod tests {
    use crate::contact::sjoint::{JointKinematics, JointMaterial};
    use crate::{BondMaterial, Engine, LinearMaterial, Settings, Wall};

    /// Three disks in a row on a wall: a bond between 0 and 1, a joint between 1 and 2.
    fn row() -> Engine {
        let mut e = Engine::new(Settings::default());
        let m = e.add_material(LinearMaterial {
            emod: 1e9,
            kratio: 2.0,
            fric: 0.5,
            density: 2600.0,
        });
        let r = 1e-3;
        for k in 0..3 {
            e.add_particle([2.0 * r * k as f64, r], r, m);
        }
        e.add_wall(Wall::new([-1.0, 0.0], [1.0, 0.0], 1e9));
        e.add_bond(
            0,
            1,
            &BondMaterial {
                pb_emod: 1e9,
                pb_kratio: 2.0,
                pb_ten: 1e6,
                pb_coh: 1e6,
                pb_fa: 30.0,
                pb_rmul: 1.0,
                pb_mcf: 1.0,
            },
        );
        e.add_joint(
            1,
            2,
            [1.0, 0.0],
            &JointMaterial {
                sj_kn: 1e12,
                sj_ks: 1e12,
                sj_fric: 0.5,
                sj_da: 0.0,
                sj_ten: 1e6,
                sj_coh: 1e6,
                sj_fa: 30.0,
                sj_rmul: 1.0,
                bonded: true,
                kinematics: JointKinematics::ContactPoint,
            },
            0.0,
        );
        e.prepare().unwrap();
        e
    }

    #[test]
    fn every_store_is_checked_for_its_indices() {
        let e = row();
        assert_eq!(e.check_contacts(), Ok(()));
        // the slot order names every store's contacts once: bond, joint, wall contacts
        let ends: Vec<(u32, u32)> = e.slot_ends().collect();
        assert_eq!(ends.len(), e.contact_count());
        assert_eq!(&ends[..2], &[(0, 1), (1, 2)]);
        assert!(ends[2..].iter().all(|&(a, _)| a == u32::MAX));

        let mut bad = e.clone();
        bad.bonds[0].j = 3;
        assert_eq!(bad.check_contacts(), Err("contact index out of range"));
        let mut bad = e.clone();
        bad.bonds[0].class = 1;
        assert_eq!(bad.check_contacts(), Err("contact index out of range"));
        let mut bad = e.clone();
        bad.joints[0].i = 2;
        assert_eq!(bad.check_contacts(), Err("contact index out of range"));
        let mut bad = e.clone();
        bad.joint_state.pop();
        assert_eq!(
            bad.check_contacts(),
            Err("contact arrays of different lengths")
        );
        let mut bad = e.clone();
        bad.wall_contacts[0].wall = 1;
        assert_eq!(bad.check_contacts(), Err("contact index out of range"));
    }

    /// The time step sums every store's springs: without the bond and the joint it is longer.
    #[test]
    fn the_time_step_sees_every_store() {
        let e = row();
        let all = e.critical_timestep().unwrap();
        let mut no_joint = e.clone();
        no_joint.joints.clear();
        no_joint.joint_state.clear();
        let mut no_bond = e.clone();
        no_bond.bonds.clear();
        no_bond.bond_state.clear();
        assert!(no_joint.critical_timestep().unwrap() > all);
        assert!(no_bond.critical_timestep().unwrap() > all);
        assert!(e.strain_energy() >= 0.0);
    }
}
