//! Built-in start scenes. The same [`SceneSpec`] and seed give the same
//! state, bit for bit, whichever engine then runs it.

use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{ParticleState, SimParams};
use crate::Error;

/// The built-in scenes.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    /// The paper's first animation: centres uniformly random in a cube
    /// above the ground, velocity (0, U[−1, 1], 0) m/s, so spheres move
    /// vertically and meet often. Spheres may start overlapping.
    Random,
    /// The paper's second animation: spheres laid out by workgroup, so the
    /// `workgroup_size` spheres of workgroup k sit together in one block
    /// (a small lattice, 2.2 r apart), blocks side by side on the ground;
    /// velocity (0, U[−1, 1], 0) m/s.
    Aligned,
    /// A jittered lattice that starts without overlaps: spacing 2.2 r,
    /// jitter U[−0.05 r, 0.05 r] per axis, lowest layer centred at
    /// y = h + 2 r, velocity (0, U[−1, 0], 0) m/s.
    Lattice,
    /// Spheres poured onto the ground over time, as LAMMPS `fix pour`:
    /// batches placed without overlaps in a region `pour_width` wide (the
    /// whole domain along periodic axes) 20 radii up, `pour_rate` a second;
    /// the engine grows batch by batch (`EngineKind::build_scene`; not
    /// `SceneSpec::build`, which makes a start all at once).
    Pour,
}

impl SceneKind {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SceneKind::Random => "random",
            SceneKind::Aligned => "aligned",
            SceneKind::Lattice => "lattice",
            SceneKind::Pour => "pour",
        }
    }
}

/// Volume fraction the `random` scene fills when no box size is given:
/// about a third of the spheres then overlap a neighbour at the start.
pub const DEFAULT_VOLUME_FRACTION: f32 = 0.05;

/// What to build: a scene kind, a sphere count, and for `random` an
/// optional box size. Radius, seed, ground height and workgroup size come
/// from [`SimParams`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneSpec {
    pub kind: SceneKind,
    /// Number of spheres N, at least 1.
    pub count: u32,
    /// Side of the `random` scene's cube, m. `None` sizes it so the spheres
    /// fill [`DEFAULT_VOLUME_FRACTION`] of it, so the density does not
    /// change with N. The paper kept the box fixed, so its colliding count
    /// grows with N; give a side to do the same. Ignored by other scenes.
    pub box_size: Option<f32>,
    /// Spheres along x, y (layers) and z for the `lattice` scene; `None`
    /// makes it as near a cube as N allows. When set, N must be at most
    /// their product (the lattice fills layer by layer from the ground).
    pub lattice: Option<[u32; 3]>,
    /// Radii drawn uniformly from [min, max] (a polydisperse scene);
    /// `None`: every sphere has `SimParams::radius`. Spacings and heights
    /// use the largest radius.
    pub radius_range: Option<(f32, f32)>,
    /// `pour`: spheres inserted per second. Default N per second.
    pub pour_rate: Option<f32>,
    /// `pour`: width (x and z) of the insertion region, m. Default 10
    /// largest diameters.
    pub pour_width: Option<f32>,
    /// The materials the spheres are drawn from, with their fractions and
    /// radii (each sphere's type, radius and mass); `None`: one material,
    /// `radius_range` or `SimParams::radius`.
    pub mixture: Option<super::Mixture>,
}

impl SceneSpec {
    pub fn new(kind: SceneKind, count: u32) -> Self {
        SceneSpec {
            kind,
            count,
            box_size: None,
            lattice: None,
            radius_range: None,
            pour_rate: None,
            pour_width: None,
            mixture: None,
        }
    }

    /// The smallest and largest radius of the scene's spheres.
    pub fn radius_bounds(&self, params: &SimParams) -> (f32, f32) {
        match (&self.mixture, self.radius_range) {
            (Some(m), _) => m.bounds(),
            (None, Some(range)) => range,
            (None, None) => (params.radius, params.radius),
        }
    }

    /// Checks the count and box size.
    pub fn validate(&self) -> Result<(), Error> {
        if self.count == 0 {
            return Err(Error::invalid(
                "N = 0 spheres: give at least one sphere (-n 1 or more)",
            ));
        }
        if let Some(d) = self.lattice
            && (d.contains(&0)
                || u64::from(d[0]) * u64::from(d[1]) * u64::from(d[2]) < u64::from(self.count))
        {
            return Err(Error::invalid(format!(
                "a {}×{}×{} lattice holds fewer than N = {} spheres",
                d[0], d[1], d[2], self.count
            )));
        }
        if let Some((lo, hi)) = self.radius_range
            && !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi)
        {
            return Err(Error::invalid(format!(
                "radius range {lo},{hi} must be two positive lengths, the first no larger \
                 (--radius-range MIN,MAX)"
            )));
        }
        if let Some(side) = self.box_size
            && !(side.is_finite() && side > 0.0)
        {
            return Err(Error::invalid(format!(
                "box size = {side} must be a positive finite length in metres (--box)"
            )));
        }
        Ok(())
    }

    /// One line naming the scene: kind, N, seed, radius (and the `random`
    /// cube's side), where a run says it started from.
    pub fn describe(&self, params: &SimParams) -> String {
        let sizes = match (&self.mixture, self.radius_range) {
            (Some(m), _) => {
                let (lo, hi) = m.bounds();
                format!("{} materials, radii {lo}–{hi} m", m.types)
            }
            (None, Some((lo, hi))) => format!("radii {lo}–{hi} m"),
            (None, None) => format!("radius {} m", params.radius),
        };
        let mut line = format!(
            "{}, N = {}, seed {}, {sizes}",
            self.kind.name(),
            self.count,
            params.seed,
        );
        if self.kind == SceneKind::Random {
            line += &format!(", box {:.3} m", self.random_box_side(params));
        }
        line
    }

    /// Side of the `random` scene's cube for these parameters.
    pub fn random_box_side(&self, params: &SimParams) -> f32 {
        self.box_size.unwrap_or_else(|| {
            let sphere_volume = 4.0 / 3.0 * std::f32::consts::PI * params.radius.powi(3);
            (self.count as f32 * sphere_volume / DEFAULT_VOLUME_FRACTION).cbrt()
        })
    }

    /// The `pour` scene's insertion.
    pub fn pour(&self, params: &SimParams) -> super::pour::PourSpec {
        let range = self.radius_bounds(params);
        super::pour::PourSpec {
            mixture: self.mixture,
            ..super::pour::PourSpec::centred(
                self.count,
                self.pour_rate.unwrap_or(self.count as f32),
                self.pour_width.unwrap_or(20.0 * range.1),
                range,
                params,
            )
        }
    }

    /// Builds the start state. Fails only on invalid input.
    pub fn build(&self, params: &SimParams) -> Result<ParticleState, Error> {
        let mut b = self.builder(params)?;
        b.take(self.count as usize)
    }

    /// The start state a range of spheres at a time, in id order
    /// ([`SceneBuilder::take`]): the same spheres, bit for bit, as
    /// [`SceneSpec::build`], for a run over many processes whose rank 0
    /// sends each its range without ever holding the whole scene.
    pub fn builder(&self, params: &SimParams) -> Result<SceneBuilder, Error> {
        params.validate()?;
        self.validate()?;
        if self.kind == SceneKind::Pour {
            return Err(Error::invalid(
                "the pour scene inserts its spheres while it runs: build its engine with \
                 EngineKind::build_scene",
            ));
        }
        let n = self.count as usize;
        // Spacings and heights use the largest radius; each sphere draws
        // its own when the scene is polydisperse (only then, so the
        // monodisperse scenes keep their random sequence).
        let r = self.radius_bounds(params).1;
        let layout = match self.kind {
            SceneKind::Random => {
                let side = self.random_box_side(params);
                // Along a periodic axis the scene fills the domain.
                let width = |axis| params.period_of(axis).unwrap_or(side);
                Layout::Random {
                    side,
                    wx: width(0),
                    wz: width(2),
                }
            }
            SceneKind::Aligned => {
                let wg = params.workgroup_size as usize;
                let groups = n.div_ceil(wg);
                let per_side = cube_side(wg);
                let blocks_per_row = (groups as f32).sqrt().ceil() as usize;
                let spacing = 2.2 * r;
                // One block spacing and a gap of two spacings between blocks.
                let block_pitch = (per_side + 2) as f32 * spacing;
                Layout::Aligned {
                    wg,
                    per_side,
                    blocks_per_row,
                    spacing,
                    block_pitch,
                    origin: -0.5 * blocks_per_row as f32 * block_pitch,
                }
            }
            SceneKind::Pour => unreachable!("returned above"),
            SceneKind::Lattice => {
                let side = cube_side(n);
                let [mut nx, _, mut nz] = self.lattice.map_or([side; 3], |d| d.map(|v| v as usize));
                let mut spacing = Vec3::splat(2.2 * r);
                // Along a periodic axis the lattice tiles the domain: whole
                // columns, spaced evenly (at least 2.2 r) across it.
                for (axis, count) in [(0, &mut nx), (2, &mut nz)] {
                    if self.lattice.is_none()
                        && let Some(l) = params.period_of(axis)
                    {
                        *count = ((l / (2.2 * r)).floor() as usize).max(1);
                        spacing[axis] = l / *count as f32;
                    }
                }
                Layout::Lattice {
                    nx,
                    nz,
                    spacing,
                    ox: -0.5 * (nx - 1) as f32 * spacing.x,
                    oz: -0.5 * (nz - 1) as f32 * spacing.z,
                    jitter: 0.05 * r,
                }
            }
        };
        Ok(SceneBuilder {
            params: *params,
            rng: ChaCha8Rng::seed_from_u64(u64::from(params.seed)),
            r,
            range: self.radius_range,
            mixture: self.mixture,
            layout,
            next: 0,
            n,
        })
    }
}

/// How a scene lays its spheres out ([`SceneSpec::builder`]).
#[derive(Clone, Debug)]
enum Layout {
    Random {
        side: f32,
        wx: f32,
        wz: f32,
    },
    Aligned {
        wg: usize,
        per_side: usize,
        blocks_per_row: usize,
        spacing: f32,
        block_pitch: f32,
        origin: f32,
    },
    Lattice {
        nx: usize,
        nz: usize,
        spacing: Vec3,
        ox: f32,
        oz: f32,
        jitter: f32,
    },
}

/// A scene being built a range of spheres at a time, in id order, from
/// one random stream ([`SceneSpec::builder`]).
#[derive(Clone, Debug)]
pub struct SceneBuilder {
    params: SimParams,
    rng: ChaCha8Rng,
    /// The largest radius, and the range each sphere draws from.
    r: f32,
    range: Option<(f32, f32)>,
    mixture: Option<super::Mixture>,
    layout: Layout,
    /// The next sphere's id, and the scene's count.
    next: usize,
    n: usize,
}

impl SceneBuilder {
    /// Spheres in the whole scene.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the scene has no sphere.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The smallest radius a sphere of the scene can have, and its mass
    /// (for the time-step check before the spheres exist).
    pub fn smallest(&self) -> (f32, f32) {
        if let Some(m) = &self.mixture {
            let r = m.bounds().0;
            let rho = m.density[..m.types as usize]
                .iter()
                .copied()
                .fold(f32::INFINITY, f32::min);
            return (rho * 4.0 / 3.0 * std::f32::consts::PI * r * r * r, r);
        }
        let r = self.range.map_or(self.r, |(lo, _)| lo);
        (self.params.mass_of(r), r)
    }

    /// The next `count` spheres (fewer at the end of the scene).
    pub fn take(&mut self, count: usize) -> Result<ParticleState, Error> {
        let count = count.min(self.n - self.next);
        let mut state = ParticleState::default();
        for v in [
            &mut state.positions,
            &mut state.velocities,
            &mut state.colours,
            &mut state.omegas,
        ] {
            v.try_reserve_exact(count).map_err(|_| {
                Error::invalid(format!(
                    "N = {} spheres needs {} MB for its state, more memory than this machine \
                     can give: use a smaller -n",
                    self.n,
                    self.n as u64 * 64 / 1_000_000
                ))
            })?;
        }
        let (params, r, h) = (&self.params, self.r, self.params.ground_height);
        let (range, mixture) = (self.range, self.mixture);
        // A sphere's type, radius and mass: drawn from the mixture, or of
        // the one material (its radius drawn only when polydisperse, so
        // the monodisperse scenes keep their random sequence).
        let sphere = |rng: &mut ChaCha8Rng| -> (u32, f32, f32) {
            if let Some(m) = &mixture {
                return m.sample(rng);
            }
            let ri = match range {
                Some((lo, hi)) if hi > lo => rng.random_range(lo..=hi),
                Some((lo, _)) => lo,
                None => r,
            };
            (0, ri, params.mass_of(ri))
        };
        let colour = |ty: u32, own: Vec3| {
            if mixture.is_some() {
                type_colour(ty)
            } else {
                own
            }
        };
        let rng = &mut self.rng;
        for i in self.next..self.next + count {
            match self.layout {
                Layout::Random { side, wx, wz } => {
                    let c = Vec3::new(
                        rng.random_range(-0.5..0.5) * wx,
                        h + r + rng.random::<f32>() * side,
                        rng.random_range(-0.5..0.5) * wz,
                    );
                    let vy = rng.random_range(-1.0..1.0);
                    let (ty, ri, m) = sphere(rng);
                    let rgb = colour(ty, hue(i as f32 * GOLDEN));
                    state.push(c, ri, m, Vec3::new(0.0, vy, 0.0), rgb, ty);
                }
                Layout::Aligned {
                    wg,
                    per_side,
                    blocks_per_row,
                    spacing,
                    block_pitch,
                    origin,
                } => {
                    let (group, k) = (i / wg, i % wg);
                    let (bx, bz) = (group % blocks_per_row, group / blocks_per_row);
                    let (lx, ly, lz) = lattice_coords(k, per_side, per_side);
                    let c = Vec3::new(
                        origin + bx as f32 * block_pitch + lx as f32 * spacing,
                        h + 2.0 * r + ly as f32 * spacing,
                        origin + bz as f32 * block_pitch + lz as f32 * spacing,
                    );
                    let vy = rng.random_range(-1.0..1.0);
                    let (ty, ri, m) = sphere(rng);
                    let rgb = colour(ty, hue(group as f32 * GOLDEN));
                    state.push(c, ri, m, Vec3::new(0.0, vy, 0.0), rgb, ty);
                }
                Layout::Lattice {
                    nx,
                    nz,
                    spacing,
                    ox,
                    oz,
                    jitter,
                } => {
                    let (lx, ly, lz) = lattice_coords(i, nx, nz);
                    let mut c = Vec3::new(
                        ox + lx as f32 * spacing.x,
                        h + 2.0 * r + ly as f32 * spacing.y,
                        oz + lz as f32 * spacing.z,
                    );
                    c += Vec3::new(
                        rng.random_range(-jitter..=jitter),
                        rng.random_range(-jitter..=jitter),
                        rng.random_range(-jitter..=jitter),
                    );
                    let vy = rng.random_range(-1.0..=0.0);
                    let (ty, ri, m) = sphere(rng);
                    let rgb = colour(ty, hue(ly as f32 * GOLDEN));
                    state.push(c, ri, m, Vec3::new(0.0, vy, 0.0), rgb, ty);
                }
            }
        }
        self.next += count;
        Ok(state)
    }
}

impl ParticleState {
    fn push(&mut self, centre: Vec3, radius: f32, mass: f32, velocity: Vec3, rgb: Vec3, ty: u32) {
        self.positions.push(centre.extend(radius));
        self.velocities.push(velocity.extend(mass));
        self.colours.push(rgb.extend(0.0));
        self.omegas.push(glam::Vec4::new(0.0, 0.0, 0.0, ty as f32));
    }
}

/// The colour of a sphere of type `ty` in a mixture: one hue per type,
/// spread around the colour wheel.
pub fn type_colour(ty: u32) -> Vec3 {
    hue(ty as f32 * GOLDEN + 0.1)
}

/// Fractional part of the golden ratio: successive multiples spread hues
/// evenly around the colour wheel.
const GOLDEN: f32 = 0.618_034;

/// Smallest side s with s³ ≥ count.
fn cube_side(count: usize) -> usize {
    let mut s = (count as f64).cbrt().floor() as usize;
    while s * s * s < count {
        s += 1;
    }
    s.max(1)
}

/// Lattice coordinates of item `i`, filling x first, then z, then y (layer
/// by layer from the ground up).
fn lattice_coords(i: usize, nx: usize, nz: usize) -> (usize, usize, usize) {
    (i % nx, i / (nx * nz), (i / nx) % nz)
}

/// A soft, fully saturated-enough colour for hue `t` (any real; only the
/// fractional part counts).
fn hue(t: f32) -> Vec3 {
    let t = t.rem_euclid(1.0);
    let k = Vec3::new(0.0, 2.0 / 3.0, 1.0 / 3.0);
    let p = ((Vec3::splat(t) + k).fract() * 6.0 - 3.0).abs();
    let rgb = (p - 1.0).clamp(Vec3::ZERO, Vec3::ONE);
    // Mix with white so colours stay light under shading.
    rgb * 0.7 + Vec3::splat(0.3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::physics::spheres_overlap;

    fn build(kind: SceneKind, n: u32) -> ParticleState {
        SceneSpec::new(kind, n)
            .build(&SimParams::default())
            .unwrap()
    }

    #[test]
    fn a_scene_built_in_ranges_is_the_scene_built_whole() {
        let params = SimParams::default();
        for kind in [SceneKind::Random, SceneKind::Aligned, SceneKind::Lattice] {
            for range in [None, Some((0.02, 0.05))] {
                let spec = SceneSpec {
                    radius_range: range,
                    ..SceneSpec::new(kind, 1000)
                };
                let whole = spec.build(&params).unwrap();
                let mut b = spec.builder(&params).unwrap();
                assert_eq!(b.len(), 1000);
                let mut parts = ParticleState::default();
                for count in [0, 1, 37, 500, 1000] {
                    let p = b.take(count).unwrap();
                    parts.positions.extend(p.positions);
                    parts.velocities.extend(p.velocities);
                    parts.colours.extend(p.colours);
                    parts.omegas.extend(p.omegas);
                }
                assert_eq!(parts, whole, "{kind:?}, radii {range:?}");
                assert_eq!(b.take(5).unwrap().len(), 0, "past the end");
                let (m, r) = b.smallest();
                assert!(whole.positions.iter().all(|p| p.w >= r), "{kind:?}");
                assert!(whole.velocities.iter().all(|v| v.w >= m), "{kind:?}");
            }
        }
    }

    #[test]
    fn every_scene_has_n_valid_spheres_above_the_ground() {
        for kind in [SceneKind::Random, SceneKind::Aligned, SceneKind::Lattice] {
            for n in [1, 7, 128, 1000] {
                let s = build(kind, n);
                assert_eq!(s.len(), n as usize);
                s.validate().unwrap();
                for p in &s.positions {
                    assert!(p.y - p.w >= 0.0, "{kind:?}: sphere below ground at {p}");
                }
                assert!(s.colours.iter().all(|c| c.w == 0.0));
            }
        }
    }

    #[test]
    fn same_seed_same_scene_other_seed_other_scene() {
        let a = build(SceneKind::Random, 500);
        assert_eq!(a, build(SceneKind::Random, 500));
        let other = SimParams {
            seed: 2,
            ..Default::default()
        };
        let b = SceneSpec::new(SceneKind::Random, 500)
            .build(&other)
            .unwrap();
        assert_ne!(a.positions, b.positions);
    }

    #[test]
    fn lattice_starts_without_overlaps() {
        let s = build(SceneKind::Lattice, 1000);
        for i in 0..s.len() {
            for j in i + 1..s.len() {
                assert!(!spheres_overlap(s.positions[i], s.positions[j]), "{i} {j}");
            }
        }
    }

    #[test]
    fn aligned_keeps_each_workgroup_in_its_own_block() {
        let params = SimParams {
            workgroup_size: 64,
            ..Default::default()
        };
        let s = SceneSpec::new(SceneKind::Aligned, 9 * 64)
            .build(&params)
            .unwrap();
        // Bounding boxes of the groups' centres, grown by the radius, are
        // pairwise disjoint.
        let bbox = |g: usize| {
            let ps = &s.positions[g * 64..(g + 1) * 64];
            let lo = ps.iter().fold(Vec3::INFINITY, |a, p| a.min(p.truncate())) - params.radius;
            let hi = ps
                .iter()
                .fold(Vec3::NEG_INFINITY, |a, p| a.max(p.truncate()))
                + params.radius;
            (lo, hi)
        };
        for a in 0..9 {
            for b in a + 1..9 {
                let ((alo, ahi), (blo, bhi)) = (bbox(a), bbox(b));
                let overlap = alo.cmple(bhi).all() && blo.cmple(ahi).all();
                assert!(!overlap, "groups {a} and {b} share space");
            }
        }
    }

    #[test]
    fn bad_specs_are_rejected() {
        let p = SimParams::default();
        let zero = SceneSpec::new(SceneKind::Random, 0).build(&p);
        assert!(zero.unwrap_err().to_string().contains("N = 0"));
        let bad_box = SceneSpec {
            box_size: Some(-1.0),
            ..SceneSpec::new(SceneKind::Random, 4)
        };
        assert!(
            bad_box
                .build(&p)
                .unwrap_err()
                .to_string()
                .contains("box size")
        );
    }
}
