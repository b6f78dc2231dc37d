//! `jostle bench drum`: what walls cost (issue #32). The same dense bed
//! three ways, per particle-step on `cpu-grid`: in a periodic box on the
//! ground (the reference, as `bench chute`'s bed without the tilt), in a
//! rotating analytic drum, and in the same drum as a triangle mesh of
//! about 100 K triangles (smaller than a sphere: the mesh's hardest case).
//!
//! The bed is the chute's: a simple cubic packing pressed 1 % into its
//! neighbours (spacing 1.98 r), 2 % jitter, so every sphere has six
//! contacts from the first step; the chute's spheres (r = 0.05 m) and full
//! model. The drum (axis z) is [`DEPTH_LAYERS`] spacings deep and half full:
//! its radius follows N. It turns at a Froude number ω²R/g of 0.01 (the
//! rolling regime), so its contents flow; the mesh turns with it, which
//! makes `cpu-grid` rebuild its lists as the mesh's corners move (an
//! analytic drum turns in place and forces none).

use std::sync::Arc;

use glam::{Vec3, Vec4};
use rand::{Rng, SeedableRng};
use serde::Serialize;

use crate::Error;
use crate::engines::EngineKind;
use crate::sim::geometry::{Frustum, Motion, Rotation, Shape, Side, TriMesh, Wall, Walls};
use crate::sim::{PERIODIC_X, PERIODIC_Z, ParticleState, Physics, SimParams};

/// Layers along the drum's axis.
pub const DEPTH_LAYERS: u32 = 16;
/// The mesh's facets round the drum and rows along it (about 100 K
/// triangles with both ends).
pub const MESH_AROUND: usize = 1024;
pub const MESH_ALONG: usize = 48;
/// The drum's Froude number ω²R/g.
pub const FROUDE: f32 = 0.01;

/// The three ways of holding the bed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Holder {
    PeriodicBox,
    AnalyticDrum,
    MeshDrum,
}

impl Holder {
    pub const ALL: [Holder; 3] = [Holder::PeriodicBox, Holder::AnalyticDrum, Holder::MeshDrum];

    pub fn name(self) -> &'static str {
        match self {
            Holder::PeriodicBox => "periodic-box",
            Holder::AnalyticDrum => "analytic-drum",
            Holder::MeshDrum => "mesh-drum",
        }
    }
}

/// One timed run.
#[derive(Clone, Debug, Serialize)]
pub struct DrumRow {
    pub engine: &'static str,
    pub holder: &'static str,
    pub n: u32,
    pub triangles: usize,
    pub warmup: u32,
    pub steps: u32,
    pub seconds: f64,
    pub particle_steps_per_s: f64,
    /// Contacts per sphere at the end (walls and ground included).
    pub contacts_per_sphere: f64,
    /// Its cost per particle-step over the periodic box's (1 for the box).
    pub cost_vs_box: f64,
    pub status: String,
}

fn spacing() -> f32 {
    1.98 * chute_radius()
}

fn chute_radius() -> f32 {
    0.05
}

/// The drum's radius and depth for about `n` spheres (half full).
pub fn drum_size(n: u32) -> (f32, f32) {
    let s = spacing();
    let per_layer = f64::from(n.max(DEPTH_LAYERS)) / f64::from(DEPTH_LAYERS);
    let half_disc = per_layer * f64::from(s * s);
    let radius = (2.0 * half_disc / std::f64::consts::PI).sqrt() as f32 + s;
    // A tenth of a radius clear of each end.
    (radius, DEPTH_LAYERS as f32 * s + 0.2 * chute_radius())
}

/// The bed in the drum for about `n` spheres: lattice sites in its lower
/// half, clear of its wall by a tenth of a radius, nearest the bottom
/// first; the drum's axis through (0, R, 0) along z.
pub fn drum_bed(n: u32, params: &SimParams) -> ParticleState {
    let r = chute_radius();
    let s = spacing();
    let (radius, _) = drum_size(n);
    let reach = radius - 1.1 * r;
    let k = (reach / s) as i32 + 1;
    let mut sites = Vec::new();
    for i in -k..=k {
        for j in -k..=0 {
            let (x, y) = (i as f32 * s, j as f32 * s);
            if x.hypot(y) < reach {
                sites.push((x, y));
            }
        }
    }
    sites.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.abs().total_cmp(&b.0.abs())));
    let per_layer = (n as usize)
        .div_ceil(DEPTH_LAYERS as usize)
        .min(sites.len());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2026);
    let mut state = ParticleState::default();
    for layer in 0..DEPTH_LAYERS {
        let z = (layer as f32 + 0.5 - 0.5 * DEPTH_LAYERS as f32) * s;
        for &(x, y) in &sites[..per_layer] {
            if state.len() == n as usize {
                break;
            }
            let jitter = Vec3::new(
                rng.random_range(-0.02..0.02),
                rng.random_range(-0.02..0.0),
                rng.random_range(-0.02..0.02),
            ) * r;
            let c = Vec3::new(x, y + radius, z) + jitter;
            state.positions.push(c.extend(r));
            state
                .velocities
                .push(Vec4::new(0.0, 0.0, 0.0, params.mass_of(r)));
            state.colours.push(Vec4::new(0.4, 0.55, 0.8, 0.0));
            state.omegas.push(Vec4::ZERO);
        }
    }
    state
}

/// The drum's wall (analytic or meshed), turning about its axis.
pub fn drum_wall(n: u32, mesh: bool) -> Result<Wall, Error> {
    let (radius, depth) = drum_size(n);
    let centre = Vec3::new(0.0, radius, 0.0);
    let omega = (FROUDE * 9.81 / radius).sqrt();
    let shape = if mesh {
        let tris = crate::sim::geometry::mesh_shapes::frustum(
            -0.5 * depth,
            0.5 * depth,
            radius,
            radius,
            MESH_AROUND,
            MESH_ALONG,
            true,
        );
        let moved: Vec<[Vec3; 3]> = tris.iter().map(|t| t.map(|v| v + centre)).collect();
        Shape::Mesh(Arc::new(TriMesh::new(&moved).map_err(Error::invalid)?))
    } else {
        Shape::Axisymmetric(Frustum {
            centre,
            axis: Vec3::Z,
            lo: -0.5 * depth,
            hi: 0.5 * depth,
            radius_lo: radius,
            radius_hi: radius,
            caps: true,
        })
    };
    Ok(Wall {
        name: "drum".into(),
        shape,
        side: Side::In,
        motion: Motion {
            rotation: Some(Rotation {
                point: centre,
                axis: Vec3::Z,
                omega,
            }),
            ..Motion::default()
        },
        material: None,
        torque_about: centre,
        body: 0,
        servo: None,
    })
}

/// The physics and bed of `holder` for about `n` spheres.
pub fn drum_setup(holder: Holder, n: u32) -> Result<(Physics, ParticleState, usize), Error> {
    let model = super::heap::heap_params(true);
    match holder {
        Holder::PeriodicBox => {
            let (start, side) = super::chute::chute_bed(n, 2026);
            let params = SimParams {
                periodic: PERIODIC_X | PERIODIC_Z,
                period: [side, side],
                seed: 2026,
                ..model
            };
            Ok((Physics::single(params), start, 0))
        }
        Holder::AnalyticDrum | Holder::MeshDrum => {
            let params = SimParams {
                seed: 2026,
                ..model
            };
            let wall = drum_wall(n, holder == Holder::MeshDrum)?;
            let triangles = match &wall.shape {
                Shape::Mesh(m) => m.triangles(),
                _ => 0,
            };
            let physics = Physics::single(params);
            let (walls, _) = Walls { list: vec![wall] }.with_bodies(physics.pairs.types);
            let start = drum_bed(n, &params);
            Ok((physics.with_walls(walls)?, start, triangles))
        }
    }
}

/// Times `holder` for about `n` spheres on `engine` (`gpu` for a GPU
/// engine).
pub fn run_drum(
    engine: EngineKind,
    gpu: Option<&std::sync::Arc<crate::gpu::GpuContext>>,
    holder: Holder,
    n: u32,
    warmup: u32,
    steps: u32,
) -> Result<DrumRow, Error> {
    let (physics, start, triangles) = drum_setup(holder, n)?;
    let n = start.len() as u32;
    engine.check(gpu.map(|g| &**g), &physics, n)?;
    let mut e = engine.build(gpu, &physics, &start)?;
    drop(start);
    e.run(warmup)?;
    let (seconds, _) = super::timed(steps, |k| e.run(k))?;
    let held = e.read_history()?.occupied();
    let finite = e.read_state()?.first_non_finite().is_none();
    Ok(DrumRow {
        engine: engine.name(),
        holder: holder.name(),
        n,
        triangles,
        warmup,
        steps,
        seconds,
        particle_steps_per_s: f64::from(steps) * f64::from(n) / seconds,
        contacts_per_sphere: held as f64 / f64::from(n),
        cost_vs_box: f64::NAN,
        status: if finite {
            "ok".into()
        } else {
            "non-finite state".into()
        },
    })
}

/// Each row's cost per particle-step over its size's periodic box.
pub fn relative_costs(rows: &mut [DrumRow]) {
    let boxes: Vec<(u32, f64)> = rows
        .iter()
        .filter(|r| r.holder == Holder::PeriodicBox.name())
        .map(|r| (r.n, r.particle_steps_per_s))
        .collect();
    for r in rows.iter_mut() {
        // The box of the nearest size (the beds round N differently).
        if let Some(&(_, rate)) = boxes
            .iter()
            .min_by_key(|(m, _)| (i64::from(*m) - i64::from(r.n)).abs())
        {
            r.cost_vs_box = rate / r.particle_steps_per_s;
        }
    }
}

/// The rows as CSV, with the machine and commit.
pub fn drum_csv(rows: &[DrumRow], meta: &super::Meta) -> String {
    let header = [
        "engine",
        "holder",
        "n",
        "triangles",
        "warmup",
        "steps",
        "seconds",
        "particle_steps_per_s",
        "contacts_per_sphere",
        "cost_vs_box",
        "status",
    ];
    super::sweep::csv_with_meta(
        &header,
        rows.iter().map(|r| {
            vec![
                r.engine.to_string(),
                r.holder.to_string(),
                r.n.to_string(),
                r.triangles.to_string(),
                r.warmup.to_string(),
                r.steps.to_string(),
                format!("{:.4}", r.seconds),
                format!("{:.4e}", r.particle_steps_per_s),
                format!("{:.3}", r.contacts_per_sphere),
                format!("{:.3}", r.cost_vs_box),
                r.status.clone(),
            ]
        }),
        meta,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_drum_holds_its_bed_clear_of_its_wall_and_the_mesh_is_about_100k_triangles() {
        for n in [4096, 131_072] {
            let (physics, bed, _) = drum_setup(Holder::AnalyticDrum, n).unwrap();
            assert!((bed.len() as i64 - i64::from(n)).abs() <= i64::from(DEPTH_LAYERS));
            assert!(physics.walls.overlapping(&bed, 0.0).is_empty(), "n = {n}");
            let (radius, _) = drum_size(n);
            // Half full: nothing above the axis.
            assert!(bed.positions.iter().all(|p| p.y <= radius + 0.01));
        }
        let (_, _, triangles) = drum_setup(Holder::MeshDrum, 4096).unwrap();
        assert!((90_000..110_000).contains(&triangles), "{triangles}");
    }
}
