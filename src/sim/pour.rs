//! Insertion, as LAMMPS `fix pour` does it: every so many steps a batch of
//! spheres is placed at random in an insertion region, none overlapping
//! another sphere (already there or just placed), falling from rest or at
//! a given velocity. What this module does is placement; the engine that
//! grows between batches is `engines::PouringEngine`.

use std::collections::HashMap;

use glam::{IVec3, Vec3, Vec4};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::geometry::Placed;
use super::{ParticleState, SimParams};
use crate::Error;

/// Where, how many and how fast spheres are inserted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PourSpec {
    /// Spheres to insert in all.
    pub total: u32,
    /// Spheres per second of simulated time.
    pub rate: f32,
    /// Lower and upper corners of the insertion region (sphere centres
    /// lie inside it, a radius in from its faces where it is wide enough).
    pub region: (Vec3, Vec3),
    /// Radii uniform in [min, max].
    pub radius_range: (f32, f32),
    /// Velocity the spheres start with.
    pub velocity: Vec3,
    /// The materials, fractions and radius distributions the spheres are
    /// drawn from (`radius_range` then holds their bounds); `None`: one
    /// material, radii uniform in `radius_range`.
    pub mixture: Option<super::Mixture>,
}

impl PourSpec {
    /// A pour onto the centre of the ground, as the built-in `pour` scene
    /// uses: a region `width` wide (x and z; the whole domain along a
    /// periodic axis), its bottom 20 largest radii above the ground and 10
    /// radii deep, `rate` spheres per second, from rest.
    pub fn centred(
        total: u32,
        rate: f32,
        width: f32,
        radius_range: (f32, f32),
        params: &SimParams,
    ) -> Self {
        let r = radius_range.1;
        let bottom = params.ground_height + 20.0 * r;
        let half = |axis| params.period_of(axis).map_or(0.5 * width, |l| 0.5 * l);
        let (hx, hz) = (half(0), half(2));
        PourSpec {
            total,
            rate,
            region: (
                Vec3::new(-hx, bottom, -hz),
                Vec3::new(hx, bottom + 10.0 * r, hz),
            ),
            radius_range,
            velocity: Vec3::ZERO,
            mixture: None,
        }
    }

    /// Checks the numbers; the message names the value and the flag.
    pub fn validate(&self) -> Result<(), Error> {
        if self.total == 0 {
            return Err(Error::invalid("a pour of 0 spheres: give -n 1 or more"));
        }
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(Error::invalid(format!(
                "pour rate {} must be a positive number of spheres per second (--pour-rate)",
                self.rate
            )));
        }
        let (lo, hi) = self.region;
        if !(lo.is_finite() && hi.is_finite() && hi.cmpge(lo).all()) {
            return Err(Error::invalid(format!(
                "pour region {lo} to {hi} is not a box (--pour-width)"
            )));
        }
        let (a, b) = self.radius_range;
        if !(a.is_finite() && b.is_finite() && a > 0.0 && a <= b) {
            return Err(Error::invalid(format!(
                "pour radii {a},{b} must be positive, the first no larger (--radius-range)"
            )));
        }
        Ok(())
    }

    /// Checks the region can take a batch: the spheres of one batch fill
    /// at most 25 % of it (random insertion jams well before that); the
    /// message says the rate the region holds.
    pub fn check_capacity(&self, params: &SimParams) -> Result<(), Error> {
        let (lo, hi) = self.region;
        let volume = (hi - lo)
            .max(Vec3::splat(2.0 * self.radius_range.1))
            .element_product();
        let r = self.radius_range.1;
        let sphere = 4.0 / 3.0 * std::f32::consts::PI * r * r * r;
        let batch = self.rate * self.every(params) as f32 * params.dt;
        let holds = 0.25 * volume / sphere;
        if batch > holds.max(1.0) {
            let rate = holds / (self.every(params) as f32 * params.dt);
            return Err(Error::invalid(format!(
                "pour rate {} spheres/s inserts {batch:.0} spheres a batch, and the region \
                 ({:.3} × {:.3} × {:.3} m) takes about {holds:.0}: use --pour-rate {rate:.0} or \
                 less, or a wider --pour-width",
                self.rate,
                hi.x - lo.x,
                hi.y - lo.y,
                hi.z - lo.z
            )));
        }
        Ok(())
    }

    /// Steps between insertions: the time a sphere takes to fall from rest
    /// through the region's depth, so each batch finds the region clear
    /// (at least one step).
    pub fn every(&self, params: &SimParams) -> u32 {
        let depth = (self.region.1.y - self.region.0.y).max(2.0 * self.radius_range.1);
        let g = params.gravity().length().max(1e-3);
        let t = (2.0 * depth / g).sqrt();
        ((t / params.dt).round() as u32).max(1)
    }

    /// Spheres due by the end of `steps` steps (all of them at most).
    pub fn due(&self, steps: u64, params: &SimParams) -> u32 {
        let t = steps as f64 * f64::from(params.dt);
        ((f64::from(self.rate) * t).ceil() as u64).min(u64::from(self.total)) as u32
    }

    /// Whether a sphere centred at `c` can be in an inserted sphere's way:
    /// within two largest radii of the region. [`insert`] looks at these
    /// alone, so a caller may hand it only these (a run over MPI gathers
    /// them from every process).
    pub fn near(&self, c: Vec3) -> bool {
        let (lo, hi) = self.region;
        let margin = 2.0 * self.radius_range.1;
        c.cmpge(lo - margin).all() && c.cmple(hi + margin).all()
    }

    /// The first batch, as a pour starts: checks the spec, seeds the
    /// random stream from the run's seed and places the spheres due by
    /// the first insertion step (one at least) into an empty state.
    /// Returns them and the stream as it stands after them.
    pub fn first_batch(&self, params: &SimParams) -> Result<(ParticleState, ChaCha8Rng), Error> {
        self.first_batch_clear_of(params, &[])
    }

    /// [`PourSpec::first_batch`], no sphere overlapping `walls` (the
    /// run's walls of any shape at the start).
    pub fn first_batch_clear_of(
        &self,
        params: &SimParams,
        walls: &[Placed<'_>],
    ) -> Result<(ParticleState, ChaCha8Rng), Error> {
        use rand::SeedableRng;
        self.validate()?;
        self.check_capacity(params)?;
        let mut rng = ChaCha8Rng::seed_from_u64(u64::from(params.seed));
        let mut state = ParticleState::default();
        let first = self.due(u64::from(self.every(params)), params).max(1);
        insert_clear_of(&mut state, self, params, walls, first, &mut rng);
        if state.is_empty() {
            return Err(Error::invalid(format!(
                "no sphere fits the pour region {} to {}: widen it (--pour-width)",
                self.region.0, self.region.1
            )));
        }
        Ok((state, rng))
    }
}

/// Places up to `count` spheres in the region, none overlapping a sphere
/// of `state` or one placed before it (random positions, up to 100 tries
/// a sphere; the region's faces are inset by the radius where it is wide
/// enough). Returns how many it placed: fewer when the region is full.
pub fn insert(
    state: &mut ParticleState,
    spec: &PourSpec,
    params: &SimParams,
    count: u32,
    rng: &mut ChaCha8Rng,
) -> u32 {
    insert_clear_of(state, spec, params, &[], count, rng)
}

/// [`insert`], no sphere placed where it would touch one of `walls` (the
/// run's walls of any shape at the insertion's time): a pour region that
/// reaches past a hopper's side fills only the part inside it.
pub fn insert_clear_of(
    state: &mut ParticleState,
    spec: &PourSpec,
    params: &SimParams,
    walls: &[Placed<'_>],
    count: u32,
    rng: &mut ChaCha8Rng,
) -> u32 {
    let cell = 2.0 * spec.radius_range.1;
    let key = |p: Vec3| (p / cell).floor().as_ivec3();
    // Only spheres near the region can be in the way.
    let (lo, hi) = spec.region;
    let mut grid: HashMap<IVec3, Vec<Vec4>> = HashMap::new();
    for p in &state.positions {
        let c = p.truncate();
        if spec.near(c) {
            grid.entry(key(c)).or_default().push(*p);
        }
    }
    let inset = |a: f32, b: f32, r: f32| {
        if b - a > 2.0 * r {
            (a + r, b - r)
        } else {
            (a, b)
        }
    };
    let mut placed = 0;
    'sphere: for _ in 0..count {
        let (ra, rb) = spec.radius_range;
        let (ty, r, mass) = match &spec.mixture {
            Some(m) => m.sample(rng),
            None => {
                let r = if rb > ra {
                    rng.random_range(ra..=rb)
                } else {
                    ra
                };
                (0, r, params.mass_of(r))
            }
        };
        for _ in 0..100 {
            let mut c = Vec3::ZERO;
            for axis in 0..3 {
                let (a, b) = inset(lo[axis], hi[axis], r);
                c[axis] = if b > a { rng.random_range(a..=b) } else { a };
            }
            let c = super::physics::wrap(c, params);
            if walls.iter().any(|w| w.near(c.extend(r), 0.0)) {
                continue;
            }
            let k = key(c);
            let clear = (-1..=1).all(|dx| {
                (-1..=1).all(|dy| {
                    (-1..=1).all(|dz| {
                        // Neighbour cells through the periodic boundary too.
                        let n = Vec3::new(dx as f32, dy as f32, dz as f32) * cell;
                        let nk = key(super::physics::wrap(c + n, params));
                        grid.get(&nk).is_none_or(|v| {
                            v.iter().all(|q| {
                                let d = super::physics::min_image(c - q.truncate(), params);
                                d.length() > r + q.w
                            })
                        })
                    })
                })
            });
            if clear {
                let p = c.extend(r);
                grid.entry(k).or_default().push(p);
                state.positions.push(p);
                state.velocities.push(spec.velocity.extend(mass));
                state.colours.push(match &spec.mixture {
                    Some(_) => super::scene::type_colour(ty).extend(0.0),
                    None => Vec4::new(0.85, 0.55, 0.25, 0.0),
                });
                state.omegas.push(Vec4::new(0.0, 0.0, 0.0, ty as f32));
                placed += 1;
                continue 'sphere;
            }
        }
        break;
    }
    placed
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn inserted_spheres_never_overlap_and_stay_in_the_region() {
        let params = SimParams::default();
        let spec = PourSpec::centred(400, 1000.0, 0.6, (0.02, 0.04), &params);
        let mut s = ParticleState::default();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let a = insert(&mut s, &spec, &params, 200, &mut rng);
        let b = insert(&mut s, &spec, &params, 200, &mut rng);
        assert!(a > 100 && b > 0, "{a} {b}");
        assert_eq!(s.len(), (a + b) as usize);
        for i in 0..s.len() {
            let p = s.positions[i];
            assert!(
                p.truncate().cmpge(spec.region.0).all() && p.truncate().cmple(spec.region.1).all()
            );
            for j in i + 1..s.len() {
                let q = s.positions[j];
                assert!((p - q).truncate().length() > p.w + q.w, "{i} {j} overlap");
            }
        }
        // A full region takes no more.
        let mut full = s.clone();
        let mut placed = 0;
        for _ in 0..50 {
            placed = insert(&mut full, &spec, &params, 500, &mut rng);
        }
        assert!(placed < 500);
        // Nor where a wall is: a ball through the middle of the region.
        let (lo, hi) = spec.region;
        let ball = super::super::geometry::WallSpec {
            shape: "sphere".into(),
            side: Some("out".into()),
            centre: Some((0.5 * (lo + hi)).into()),
            radius: Some(0.1),
            ..Default::default()
        };
        let walls = super::super::geometry::Walls {
            list: vec![ball.wall(0).unwrap()],
        };
        let placed_walls = walls.at(0.0);
        let mut clear = ParticleState::default();
        let n = insert_clear_of(&mut clear, &spec, &params, &placed_walls, 300, &mut rng);
        assert!(n > 100, "{n}");
        assert!(walls.overlapping(&clear, 0.0).is_empty());
        let centre = 0.5 * (lo + hi);
        for p in &clear.positions {
            assert!(
                (p.truncate() - centre).length() >= 0.1 + p.w,
                "{p} touches the ball"
            );
        }
    }
}
