//! A pour over the processes: the schedule and random stream of
//! `sim::pour`, driven around a [`Distributed`] run.
//!
//! Rank 0 alone draws from the stream, as one process would: at each
//! insertion step every process sends it its own spheres near the region
//! ([`PourSpec::near`], the only ones `pour::insert` looks at), rank 0
//! places the batch among them, and the new spheres take the next global
//! ids and go to their owners ([`Distributed::insert_from_root`]). So a
//! pour over P processes inserts the spheres one process would, in the
//! same order with the same ids, wherever the spheres already there sit
//! the same.

use glam::Vec4;

use super::comm::{Comm, broadcast};
use super::engine::Distributed;
use super::local::Local;
use crate::Error;
use crate::sim::pour::PourSpec;
use crate::sim::{ParticleState, PourResume, SimParams, StepStats};

/// Where a pour over the processes stands (see the module docs). Every
/// process holds one; only rank 0's random stream is drawn from.
pub struct Pour {
    spec: PourSpec,
    params: SimParams,
    rng: rand_chacha::ChaCha8Rng,
    every: u32,
    steps_done: u64,
}

impl Pour {
    /// Goes on from `at` (a start's, after its first batch, or a
    /// checkpoint's).
    pub fn new(params: SimParams, at: &PourResume) -> Self {
        Pour {
            spec: at.spec,
            params,
            rng: at.rng(),
            every: at.spec.every(&params),
            steps_done: at.steps_done,
        }
    }

    /// Rank 0's `at` on every process. Collective.
    pub fn broadcast<C: Comm>(
        comm: &C,
        params: SimParams,
        at: Option<&PourResume>,
    ) -> Option<Self> {
        let bytes = broadcast(comm, at.map(to_bytes).unwrap_or_default());
        from_bytes(&bytes).map(|at| Pour::new(params, &at))
    }

    /// Where it stands, for a checkpoint (rank 0's is the one to keep).
    pub fn resume(&self) -> PourResume {
        PourResume::new(self.spec, self.steps_done, &self.rng)
    }

    /// Spheres to insert in all.
    pub fn total(&self) -> u32 {
        self.spec.total
    }

    /// Advances `engine` `steps` steps, inserting each batch as it falls
    /// due. Collective.
    pub fn run<C: Comm, L: Local>(
        &mut self,
        engine: &mut Distributed<C, L>,
        steps: u32,
    ) -> Result<Vec<StepStats>, Error> {
        let mut out = Vec::with_capacity(steps as usize);
        let mut left = steps;
        let every = u64::from(self.every);
        while left > 0 {
            let chunk = left.min(self.every - (self.steps_done % every) as u32);
            out.extend(engine.run(chunk)?);
            self.steps_done += u64::from(chunk);
            left -= chunk;
            if self.steps_done.is_multiple_of(every) {
                self.insert_due(engine)?;
            }
        }
        Ok(out)
    }

    /// The batch due, if any: the spheres near the region gathered to
    /// rank 0, placed among there, sent to their owners. Collective.
    fn insert_due<C: Comm, L: Local>(
        &mut self,
        engine: &mut Distributed<C, L>,
    ) -> Result<(), Error> {
        let due = self
            .spec
            .due(self.steps_done + u64::from(self.every), &self.params);
        if u64::from(due) <= engine.total() {
            return Ok(());
        }
        let near = engine.own_positions_where(|c| self.spec.near(c))?;
        let gathered = engine.comm().gather(bytemuck::cast_slice(&near));
        let new = gathered.map(|parts| {
            let positions: Vec<Vec4> = parts
                .iter()
                .flat_map(|b| bytemuck::pod_collect_to_vec::<u8, Vec4>(b))
                .collect();
            let n = positions.len();
            let mut state = ParticleState {
                positions,
                velocities: vec![Vec4::ZERO; n],
                colours: vec![Vec4::ZERO; n],
                omegas: vec![Vec4::ZERO; n],
            };
            let count = due - engine.total() as u32;
            crate::sim::pour::insert(&mut state, &self.spec, &self.params, count, &mut self.rng);
            let fresh: Vec<u32> = (n as u32..state.len() as u32).collect();
            state.gathered(&fresh)
        });
        engine.insert_from_root(new)?;
        Ok(())
    }
}

/// The bytes of a [`PourResume`] (little-endian, fixed layout).
fn to_bytes(p: &PourResume) -> Vec<u8> {
    let s = &p.spec;
    let mut out = Vec::with_capacity(128);
    out.extend_from_slice(&s.total.to_le_bytes());
    let floats = [
        s.rate,
        s.region.0.x,
        s.region.0.y,
        s.region.0.z,
        s.region.1.x,
        s.region.1.y,
        s.region.1.z,
        s.radius_range.0,
        s.radius_range.1,
        s.velocity.x,
        s.velocity.y,
        s.velocity.z,
    ];
    for f in floats {
        out.extend_from_slice(&f.to_le_bytes());
    }
    out.extend_from_slice(&p.steps_done.to_le_bytes());
    out.extend_from_slice(&p.rng_seed);
    out.extend_from_slice(&p.rng_stream.to_le_bytes());
    out.extend_from_slice(&p.rng_word_pos.to_le_bytes());
    // The mixture, if any, as JSON after the fixed part.
    if let Some(m) = &s.mixture {
        out.extend(serde_json::to_vec(m).expect("a mixture serializes"));
    }
    out
}

/// The [`PourResume`] of [`to_bytes`]; `None` for no bytes (no pour).
fn from_bytes(b: &[u8]) -> Option<PourResume> {
    if b.is_empty() {
        return None;
    }
    let mut at = 0;
    let mut take = |n: usize| {
        let s = &b[at..at + n];
        at += n;
        s
    };
    let total = u32::from_le_bytes(take(4).try_into().expect("4 bytes"));
    let mut f = [0f32; 12];
    for v in &mut f {
        *v = f32::from_le_bytes(take(4).try_into().expect("4 bytes"));
    }
    let steps_done = u64::from_le_bytes(take(8).try_into().expect("8 bytes"));
    let rng_seed: [u8; 32] = take(32).try_into().expect("32 bytes");
    let rng_stream = u64::from_le_bytes(take(8).try_into().expect("8 bytes"));
    let rng_word_pos = u128::from_le_bytes(take(16).try_into().expect("16 bytes"));
    let rest = &b[at..];
    let mixture =
        (!rest.is_empty()).then(|| serde_json::from_slice(rest).expect("rank 0 sent a mixture"));
    let v = |i: usize| glam::Vec3::new(f[i], f[i + 1], f[i + 2]);
    Some(PourResume {
        spec: PourSpec {
            total,
            rate: f[0],
            region: (v(1), v(4)),
            radius_range: (f[7], f[8]),
            velocity: v(9),
            mixture,
        },
        steps_done,
        rng_seed,
        rng_stream,
        rng_word_pos,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn a_pour_resume_survives_its_bytes() {
        let params = SimParams::default();
        let spec = PourSpec::centred(500, 800.0, 0.4, (0.01, 0.02), &params);
        let (_, mut rng) = spec.first_batch(&params).unwrap();
        let _: u32 = rng.random();
        let at = PourResume::new(spec, 1234, &rng);
        assert_eq!(from_bytes(&to_bytes(&at)), Some(at));
        assert_eq!(from_bytes(&[]), None);
        // A mixture travels with it, every number exact.
        use crate::sim::RadiusDistribution as D;
        let parts = [
            (
                0.3,
                D::Normal {
                    mean: 0.013,
                    std: 0.0011,
                }
                .radii(),
                2500.0,
            ),
            (
                0.7,
                D::LogNormal {
                    median: 0.017,
                    sigma: 0.1,
                }
                .radii(),
                1234.5,
            ),
        ];
        let mixed = PourResume {
            spec: PourSpec {
                mixture: Some(crate::sim::Mixture::new(&parts, Default::default()).unwrap()),
                ..spec
            },
            ..at
        };
        assert_eq!(from_bytes(&to_bytes(&mixed)), Some(mixed));
    }
}
