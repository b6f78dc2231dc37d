//! One sphere's sum over its contacts: its force, torque and detection
//! flag from every sphere and boundary it touches, each contact's history
//! found in last step's table and written to this step's
//! ([`SphereContacts`]). Every CPU engine walks its candidates through
//! this; `src/gpu/contact.wgsl` mirrors it.

use glam::{Vec3, Vec4, Vec4Swizzles};

use super::contact::cohesion::holds;
use super::contact::energy::wall_work;
use super::contact::{
    Contact, History, Ledger, contact_force, contact_force_spent, moving_wall_contact,
    sphere_contact, wall_contact,
};
use super::geometry::{Placed, WallLoad};
use super::history::{GROUND, WALLS};
use super::{PairCoeffs, PairTable, SimParams};

/// A sphere's table from the previous step: its contacts' partner `ids`
/// and `hist` (two `vec4`s each), only the slots in use. Empty slices when
/// the run keeps no history.
#[derive(Clone, Copy, Debug)]
pub struct TableRead<'a> {
    pub ids: &'a [u32],
    pub hist: &'a [Vec4],
}

impl TableRead<'_> {
    /// Whether there was a contact with `partner`.
    #[inline]
    pub fn holds(&self, partner: u32) -> bool {
        self.ids.contains(&partner)
    }

    /// [`TableRead::find`] and what the contact's tangential spring held
    /// after the last step where the energy books are kept (the rolling
    /// entry's fourth component; 0 when it is new).
    #[inline]
    pub fn find_held(&self, partner: u32) -> (History, f32) {
        for (k, &id) in self.ids.iter().enumerate() {
            if id == partner {
                let h = History {
                    tangential: self.hist[2 * k].xyz(),
                    rolling: self.hist[2 * k + 1].xyz(),
                    twist: self.hist[2 * k].w,
                };
                return (h, self.hist[2 * k + 1].w);
            }
        }
        (History::default(), 0.0)
    }

    /// The history of the contact with `partner`, zero when it is new.
    #[inline]
    pub fn find(&self, partner: u32) -> History {
        for (k, &id) in self.ids.iter().enumerate() {
            if id == partner {
                return History {
                    tangential: self.hist[2 * k].xyz(),
                    rolling: self.hist[2 * k + 1].xyz(),
                    twist: self.hist[2 * k].w,
                };
            }
        }
        History::default()
    }
}

/// A sphere's table for this step, filled in contact order.
#[derive(Debug)]
pub struct TableWrite<'a> {
    pub ids: &'a mut [u32],
    pub hist: &'a mut [Vec4],
    /// Contacts pushed so far (may exceed the slots: overflow).
    pub count: u32,
    /// Where [`finish`](Self::finish) stores the slots in use (none for a
    /// writer that keeps nothing).
    pub used: Option<&'a mut u32>,
}

impl TableWrite<'_> {
    /// Stores `h` for `partner` in the next slot, if there is one.
    #[inline]
    pub fn push(&mut self, partner: u32, h: &History) {
        self.push_held(partner, h, 0.0);
    }

    /// [`TableWrite::push`] with what the contact's tangential spring holds
    /// ([`crate::sim::contact::Spent::held`]) in the rolling entry's fourth
    /// component (0 where no energy books are kept).
    #[inline]
    pub fn push_held(&mut self, partner: u32, h: &History, held: f32) {
        let k = self.count as usize;
        if k < self.ids.len() {
            self.ids[k] = partner;
            self.hist[2 * k] = h.tangential.extend(h.twist);
            self.hist[2 * k + 1] = h.rolling.extend(held);
        }
        self.count += 1;
    }

    /// Records how many slots hold contacts (the rest are ignored: nothing
    /// is written to them); returns the contact count.
    #[inline]
    pub fn finish(self) -> u32 {
        if let Some(used) = self.used {
            *used = self.count.min(self.ids.len() as u32);
        }
        self.count
    }
}

/// Sums the contacts of one sphere (its force, torque and whether it
/// touches another sphere), reading its history from `old` and writing it
/// to `new`. Every engine walks its candidates through this.
#[derive(Debug)]
pub struct SphereContacts<'a> {
    /// The run's pair coefficients; this sphere's row of them is
    /// `pairs.get(ty, ·)`.
    pub pairs: &'a PairTable,
    /// This sphere's type (its `omega.w`, clamped into the table).
    pub ty: u32,
    pub position: Vec4,
    pub velocity: Vec4,
    pub omega: Vec4,
    pub old: TableRead<'a>,
    pub new: TableWrite<'a>,
    pub force: Vec3,
    pub torque: Vec3,
    /// Whether it overlaps another sphere (detection's flag).
    pub hit: bool,
    /// Where this sphere's contacts go in the energy books, when they are
    /// kept: a sphere–sphere contact counts half (its partner computes the
    /// other half), a boundary or wall whole. Then call
    /// [`SphereContacts::close_books`] before [`SphereContacts::finish`].
    pub ledger: Option<&'a mut Ledger>,
}

impl<'a> SphereContacts<'a> {
    pub fn new(
        pairs: &'a PairTable,
        position: Vec4,
        velocity: Vec4,
        omega: Vec4,
        old: TableRead<'a>,
        new: TableWrite<'a>,
    ) -> Self {
        SphereContacts {
            pairs,
            ty: pairs.type_of(omega.w),
            position,
            velocity,
            omega,
            old,
            new,
            force: Vec3::ZERO,
            torque: Vec3::ZERO,
            hit: false,
            ledger: None,
        }
    }

    /// Adds contact `c` with `partner`, its history read and written;
    /// returns the force and torque it put on this sphere, and the couple
    /// of its rolling and twisting torques when the books are kept (zero
    /// otherwise). `share`: what of its spent energy goes in the books.
    #[inline]
    fn add(
        &mut self,
        partner: u32,
        c: &Contact,
        p: &SimParams,
        k: &PairCoeffs,
        share: f64,
    ) -> (Vec3, Vec3, Vec3) {
        if self.ledger.is_some() {
            return self.add_metered(partner, c, p, k, share);
        }
        let mut h = self.old.find(partner);
        let (f, t) = contact_force(c, p, k, &mut h);
        self.force += f;
        self.torque += t;
        self.new.push(partner, &h);
        (f, t, Vec3::ZERO)
    }

    /// [`SphereContacts::add`] keeping the books: out of line, so that the
    /// contacts of a run without them keep a short inlined path.
    #[inline(never)]
    fn add_metered(
        &mut self,
        partner: u32,
        c: &Contact,
        p: &SimParams,
        k: &PairCoeffs,
        share: f64,
    ) -> (Vec3, Vec3, Vec3) {
        let (mut h, held) = self.old.find_held(partner);
        let (f, t, couple, spent) = contact_force_spent(c, p, k, &mut h, held);
        if let Some(ledger) = &mut self.ledger {
            ledger.add(&spent, share);
        }
        self.new.push_held(partner, &h, spent.held);
        self.force += f;
        self.torque += t;
        (f, t, couple)
    }

    /// Whether a contact with `partner` in tension (δ < 0, only under JKR
    /// cohesion) holds ([`holds`]): out of line, off the hot path.
    #[cold]
    #[inline(never)]
    fn holds(&self, partner: u32, c: &Contact, p: &SimParams, k: &PairCoeffs) -> bool {
        holds(c, p, k, self.old.holds(partner))
    }

    /// Adds sphere `id` (not this sphere) if it overlaps, or holds on
    /// in tension under JKR.
    #[inline]
    pub fn add_sphere(&mut self, id: u32, pb: Vec4, vb: Vec4, wb: Vec4, p: &SimParams) {
        if let Some(c) = sphere_contact(self.position, self.velocity, self.omega, pb, vb, wb, p) {
            let k = *self.pairs.get(self.ty, self.pairs.type_of(wb.w));
            if c.overlap < 0.0 && !self.holds(id, &c, p, &k) {
                return;
            }
            // The detection flag: touching, not held in tension.
            self.hit |= c.overlap >= 0.0;
            self.add(id, &c, p, &k, 0.5);
        }
    }

    /// Adds the ground and, when set, the walls at |x| = |z| = L (not along
    /// a periodic axis).
    #[inline]
    pub fn add_boundaries(&mut self, p: &SimParams) {
        let (pos, v, w) = (self.position, self.velocity, self.omega);
        let k = *self.pairs.get(self.ty, self.pairs.wall_body());
        for_each_boundary(pos, p, |id, n, overlap| {
            let c = wall_contact(pos, v, w, n, overlap);
            if c.overlap < 0.0 && !self.holds(id, &c, p, &k) {
                return;
            }
            self.add(id, &c, p, &k, 1.0);
        });
    }

    /// Adds the walls of any shape (`[[walls]]`, placed at this step's
    /// time), adding each contact's reaction to its wall's entry of
    /// `loads` (one per wall; none: not wanted). The torque on a wall is
    /// minus the change of the sphere's angular momentum about the wall's
    /// `torque_about` point, (x − c) × f + τ.
    #[inline]
    pub fn add_walls<'w>(
        &mut self,
        walls: impl IntoIterator<Item = &'w Placed<'w>>,
        p: &SimParams,
        mut loads: Option<&mut [WallLoad]>,
    ) {
        let (pos, v, w) = (self.position, self.velocity, self.omega);
        let near = -p.cohesion_reach;
        for placed in walls {
            let k = *self.pairs.get(self.ty, placed.wall.body);
            placed.touches(pos, near, |id, t| {
                let moving = (placed.pose.velocity_at(t.point), placed.pose.spin);
                let c = moving_wall_contact(pos, v, w, t.normal, t.overlap, moving);
                if c.overlap < 0.0 && !self.holds(id, &c, p, &k) {
                    return;
                }
                let (f, tq, couple) = self.add(id, &c, p, &k, 1.0);
                if let Some(ledger) = &mut self.ledger {
                    ledger.walls += wall_work(f, couple, moving, p.dt);
                }
                if let Some(loads) = loads.as_deref_mut() {
                    let l = &mut loads[placed.index as usize];
                    let (f, tq) = (f.as_dvec3(), tq.as_dvec3());
                    let arm = pos.xyz().as_dvec3() - placed.wall.torque_about.as_dvec3();
                    l.force -= f;
                    l.torque -= arm.cross(f) + tq;
                    l.contacts += 1;
                }
            });
        }
    }

    /// Adds to the energy books (where they are kept) the contacts of last
    /// step's table that opened ([`Ledger::opened`]: half of a sphere's,
    /// whose partner counts the other half; a wall's whole). Before
    /// [`SphereContacts::finish`]; out of line (only runs with books kept).
    #[inline(never)]
    pub fn close_books(&mut self) {
        let Some(ledger) = self.ledger.as_deref_mut() else {
            return;
        };
        let written = &self.new.ids[..(self.new.count as usize).min(self.new.ids.len())];
        for (k, id) in self.old.ids.iter().enumerate() {
            if !written.contains(id) {
                let share = if *id <= super::history::MAX_SPHERE_ID {
                    0.5
                } else {
                    1.0
                };
                ledger.opened(self.old.hist[2 * k + 1].w, share);
            }
        }
    }

    /// Force, torque, sphere–sphere flag, and the number of contacts
    /// (overflow when above the table's slots).
    pub fn finish(self) -> (Vec3, Vec3, bool, u32) {
        let count = self.new.finish();
        (self.force, self.torque, self.hit, count)
    }
}

/// Calls `f(id, normal, overlap)` for each boundary a sphere at `pos`
/// overlaps, or lies within the cohesion reach of (overlap < 0): the
/// ground and, when set, the walls at |x| = |z| = L (not along a periodic
/// axis); normals point into the sphere.
#[inline]
pub fn for_each_boundary(pos: Vec4, p: &SimParams, mut f: impl FnMut(u32, Vec3, f32)) {
    let r = pos.w;
    let near = -p.cohesion_reach;
    let ground = r - (pos.y - p.ground_height);
    if ground > near {
        f(GROUND, Vec3::Y, ground);
    }
    let l = p.wall_half_extent;
    if l > 0.0 {
        let walls = [
            (-Vec3::X, r - (l - pos.x)),
            (Vec3::X, r - (pos.x + l)),
            (-Vec3::Z, r - (l - pos.z)),
            (Vec3::Z, r - (pos.z + l)),
        ];
        for (k, (n, overlap)) in walls.into_iter().enumerate() {
            let axis = if k < 2 { 0 } else { 2 };
            if overlap > near && p.period_of(axis).is_none() {
                f(WALLS[k], n, overlap);
            }
        }
    }
}

/// Whether a sphere at `pos` overlaps the ground or a wall
/// ([`for_each_boundary`]).
#[inline]
pub fn touches_boundary(pos: Vec4, p: &SimParams) -> bool {
    let mut any = false;
    for_each_boundary(pos, p, |_, _, _| any = true);
    any
}

/// A writer that keeps nothing (runs without history): it only counts.
pub fn no_table<'a>() -> TableWrite<'a> {
    TableWrite {
        ids: &mut [],
        hist: &mut [],
        count: 0,
        used: None,
    }
}
