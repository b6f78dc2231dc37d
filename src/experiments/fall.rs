//! `jostle bench fall` and `bench scale`: the standard DEM workload, a
//! jittered lattice falling onto the ground, timed per engine.

use std::sync::Arc;

use serde::Serialize;

use crate::Error;
use crate::engines::EngineKind;
use crate::gpu::GpuContext;
use crate::sim::{SceneKind, SceneSpec, SimParams};

/// The standard workload's parameters: r = 0.1 m, m = 1/64 kg, g = 9.81,
/// ground y = 0, open sides, dt = 1e-4 s, k = 8000 N/m, γn = 2 N·s/m while
/// closing, γt = 1 N·s/m capped by μ = 0.5.
pub fn fall_params() -> SimParams {
    let r = 0.1f32;
    SimParams {
        gravity: [0.0, -9.81, 0.0],
        dt: 1e-4,
        ground_height: 0.0,
        radius: r,
        seed: 2026,
        response: 1,
        stiffness: 8000.0,
        damping: 2.0,
        tangential_damping: 1.0,
        friction: 0.5,
        density: (1.0 / 64.0) / (4.0 / 3.0 * std::f32::consts::PI * r * r * r),
        wall_half_extent: 0.0,
        ..SimParams::default()
    }
}

/// The contact model `bench fall` times.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum FallModel {
    /// What the workload has always measured: hooke, viscous tangential,
    /// dashpot while closing (with rotation since spheres turn).
    Current,
    /// Hertz (E = 5 MPa, ν = 0.3, so dt = 1e-4 s stays under a fifth of the
    /// Rayleigh time) + Mindlin history + rolling resistance μr = 0.1 +
    /// rotation, restitution 0.5.
    Full,
}

impl FallModel {
    pub fn name(self) -> &'static str {
        match self {
            FallModel::Current => "current",
            FallModel::Full => "full",
        }
    }

    /// The workload's parameters under this model.
    pub fn params(self) -> SimParams {
        let p = fall_params();
        match self {
            FallModel::Current => p,
            FallModel::Full => {
                let mut p = SimParams {
                    normal_model: crate::sim::NormalModel::Hertz.code(),
                    youngs: 5e6,
                    poisson: 0.3,
                    tangential_model: crate::sim::TangentialModel::History.code(),
                    rolling_friction: 0.1,
                    damping_mode: crate::sim::DampingMode::NoTension.code(),
                    ..p
                };
                p.set_restitution_coeff(0.5).expect("0.5 is a restitution");
                p
            }
        }
    }
}

/// The lattice for N spheres: the workload's (32,16,32) for 16384,
/// (64,32,64) for 131072, (128,64,128) for 1048576; other powers of two
/// double x, then z, then y from (32,16,32) (or halve them below).
pub fn fall_lattice(n: u32) -> Option<[u32; 3]> {
    if !n.is_power_of_two() || n < 8 {
        return None;
    }
    let mut d = [32u32, 16, 32];
    let mut axis = 0;
    while d.iter().product::<u32>() < n {
        d[[0, 2, 1][axis % 3]] *= 2;
        axis += 1;
    }
    while d.iter().product::<u32>() > n {
        d[[1, 2, 0][axis % 3]] /= 2;
        axis += 1;
    }
    (d.iter().product::<u32>() == n).then_some(d)
}

/// One timed run.
#[derive(Clone, Debug, Serialize)]
pub struct FallRow {
    pub engine: &'static str,
    pub model: FallModel,
    pub n: u32,
    pub lattice: [u32; 3],
    pub warmup: u32,
    pub steps: u32,
    pub seconds: f64,
    pub steps_per_s: f64,
    pub particle_steps_per_s: f64,
    pub threads: usize,
    /// Materials the spheres are of, in turn (1: the workload's one).
    pub types: u32,
    /// Peak resident memory of the process so far (VmHWM), MB.
    pub peak_mb: Option<f64>,
    pub finite: bool,
    pub min_y: f32,
    pub mean_y: f32,
    /// `ok`, or why it could not run.
    pub status: String,
}

/// VmHWM of this process, MB (Linux).
pub fn peak_memory_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = s
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

/// Runs the workload for `n` spheres on `engine`: `warmup` steps, then
/// `steps` timed ones; the spheres of `types` materials in turn
/// ([`super::varied_materials`]; 1 the workload's one).
pub fn run_fall(
    gpu: Option<&Arc<GpuContext>>,
    engine: EngineKind,
    n: u32,
    warmup: u32,
    steps: u32,
    model: FallModel,
    types: u32,
) -> Result<FallRow, Error> {
    let lattice = fall_lattice(n).ok_or_else(|| {
        Error::invalid(format!(
            "N = {n}: the fall workload takes a power of two ≥ 8 (16384, 131072, 1048576, …)"
        ))
    })?;
    let params = model.params();
    engine.check(gpu.map(|g| g.as_ref()), &params, n)?;
    let spec = SceneSpec {
        lattice: Some(lattice),
        ..SceneSpec::new(SceneKind::Lattice, n)
    };
    let mut start = spec.build(&params)?;
    let physics = super::vary_materials(params, types, &mut start)?;
    let mut e = engine.build(gpu, &physics, &start)?;
    drop(start);
    e.run(warmup)?;
    let (seconds, _) = super::timed(steps, |k| e.run(k))?;
    let state = e.read_state()?;
    let finite = state.first_non_finite().is_none();
    let ys = state.positions.iter().map(|p| p.y);
    let min_y = ys.clone().fold(f32::INFINITY, f32::min);
    let mean_y = (ys.map(f64::from).sum::<f64>() / f64::from(n)) as f32;
    let steps_per_s = f64::from(steps) / seconds;
    Ok(FallRow {
        engine: engine.name(),
        model,
        n,
        lattice,
        warmup,
        steps,
        seconds,
        steps_per_s,
        particle_steps_per_s: steps_per_s * f64::from(n),
        threads: if engine.needs_gpu() {
            1
        } else if engine == EngineKind::CpuGrid {
            rayon::current_num_threads()
        } else {
            1
        },
        types: types.max(1),
        peak_mb: peak_memory_mb(),
        finite,
        min_y,
        mean_y,
        status: if finite {
            "ok".into()
        } else {
            "non-finite state".into()
        },
    })
}

/// `bench scale`'s plot: particle-steps per second against N, log–log,
/// one line per engine. Writes `stem.png` and `stem.svg`.
pub fn plot_scale(
    rows: &[FallRow],
    title_suffix: &str,
    stem: &std::path::Path,
) -> Result<(), Error> {
    let palette = super::report::PALETTE;
    let mut series: Vec<super::report::Series> = Vec::new();
    for (k, engine) in EngineKind::ALL.iter().enumerate() {
        let data: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.engine == engine.name() && r.status == "ok")
            .map(|r| (f64::from(r.n), r.particle_steps_per_s))
            .collect();
        if !data.is_empty() {
            series.push((
                engine.name().to_string(),
                data,
                palette[k % palette.len()],
                false,
            ));
        }
    }
    super::report::log_plot(
        stem,
        &format!("bench scale: particle-steps/s{title_suffix}"),
        "particle-steps per second",
        &series,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_workloads_lattices_are_the_issues() {
        assert_eq!(fall_lattice(16384), Some([32, 16, 32]));
        assert_eq!(fall_lattice(131072), Some([64, 32, 64]));
        assert_eq!(fall_lattice(1048576), Some([128, 64, 128]));
        assert_eq!(
            fall_lattice(32768).map(|d| d.iter().product::<u32>()),
            Some(32768)
        );
        assert_eq!(
            fall_lattice(4096).map(|d| d.iter().product::<u32>()),
            Some(4096)
        );
        assert_eq!(fall_lattice(1000), None);
        let m = fall_params().mass_of(0.1);
        assert!((m - 1.0 / 64.0).abs() < 1e-7, "{m}");
    }
}
