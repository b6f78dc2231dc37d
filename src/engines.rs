//! The engine registry: every engine by name, and how to build one. The
//! CLI, the tests and the benchmarks all go through here, so a new engine
//! is added in one place.

use std::sync::Arc;

use crate::Error;
use crate::cpu::{CpuGridEngine, CpuSeqEngine};
use crate::gpu::{GpuBruteEngine, GpuContext, GpuGridEngine};
use crate::sim::contact::ContactHistory;
use crate::sim::{Engine, ParticleState, SimParams};

/// The engines jostle has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum EngineKind {
    /// The paper's sequential version: one CPU thread, O(N²) double loop.
    /// The reference every other engine is checked against.
    CpuSeq,
    /// The paper's parallel version: compute shaders, brute-force detection
    /// tiled through workgroup shared memory.
    GpuBrute,
    /// A uniform grid on every CPU core (rayon): cost grows with N, not N².
    CpuGrid,
    /// A hashed uniform grid in compute shaders: counting sort by cell
    /// through a parallel prefix scan, particle data reordered by cell.
    GpuGrid,
}

impl EngineKind {
    /// Every engine, the reference first.
    pub const ALL: [EngineKind; 4] = [
        EngineKind::CpuSeq,
        EngineKind::GpuBrute,
        EngineKind::CpuGrid,
        EngineKind::GpuGrid,
    ];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            EngineKind::CpuSeq => "cpu-seq",
            EngineKind::GpuBrute => "gpu-brute",
            EngineKind::CpuGrid => "cpu-grid",
            EngineKind::GpuGrid => "gpu-grid",
        }
    }

    /// The best engine for this machine, and why when that needs saying:
    /// `gpu-grid` on a hardware GPU; `cpu-grid` with no adapter, or with
    /// only a software one (lavapipe runs compute shaders on the CPU,
    /// slower than native code).
    pub fn auto(gpu: Option<&GpuContext>) -> (EngineKind, Option<String>) {
        match gpu {
            Some(ctx) if !ctx.is_software() => (EngineKind::GpuGrid, None),
            Some(ctx) => (
                EngineKind::CpuGrid,
                Some(format!(
                    "the only adapter, {}, is a software rasterizer: compute shaders run on the \
                     CPU there, slower than native code, so auto chose cpu-grid (--engine \
                     gpu-grid or gpu-brute runs them anyway)",
                    ctx.info.name
                )),
            ),
            None => (EngineKind::CpuGrid, None),
        }
    }

    /// Whether the engine needs a GPU adapter.
    pub fn needs_gpu(self) -> bool {
        matches!(self, EngineKind::GpuBrute | EngineKind::GpuGrid)
    }

    /// Checks, before any state is built, that the engine can take N
    /// spheres with these parameters on this device.
    pub fn check(
        self,
        gpu: Option<&GpuContext>,
        params: &SimParams,
        count: u32,
    ) -> Result<(), Error> {
        params.validate()?;
        match (self.needs_gpu(), gpu) {
            (false, _) => Ok(()),
            (true, Some(ctx)) => crate::gpu::check_limits(ctx, count, params.workgroup_size),
            (true, None) => Err(no_gpu(self)),
        }
    }

    /// Builds the engine on `state`. GPU engines need `gpu`.
    pub fn build(
        self,
        gpu: Option<&Arc<GpuContext>>,
        params: SimParams,
        state: &ParticleState,
    ) -> Result<Box<dyn Engine>, Error> {
        self.build_with_history(gpu, params, state, None)
    }

    /// As [`EngineKind::build`], going on from `history` (what another
    /// engine's [`Engine::read_history`] gave, for the same spheres).
    pub fn build_with_history(
        self,
        gpu: Option<&Arc<GpuContext>>,
        params: SimParams,
        state: &ParticleState,
        history: Option<&ContactHistory>,
    ) -> Result<Box<dyn Engine>, Error> {
        Ok(match self {
            EngineKind::CpuSeq => {
                Box::new(CpuSeqEngine::with_history(params, state.clone(), history)?)
            }
            EngineKind::CpuGrid => {
                Box::new(CpuGridEngine::with_history(params, state.clone(), history)?)
            }
            EngineKind::GpuBrute => {
                let ctx = gpu.ok_or_else(|| no_gpu(self))?;
                Box::new(GpuBruteEngine::with_history(
                    ctx.clone(),
                    params,
                    state,
                    history,
                )?)
            }
            EngineKind::GpuGrid => {
                let ctx = gpu.ok_or_else(|| no_gpu(self))?;
                Box::new(GpuGridEngine::with_history(
                    ctx.clone(),
                    params,
                    state,
                    history,
                )?)
            }
        })
    }
}

fn no_gpu(kind: EngineKind) -> Error {
    Error::NoGpu(format!(
        "engine {} needs a GPU adapter and none was found: {}",
        kind.name(),
        crate::gpu::NO_ADAPTER_HELP
    ))
}
