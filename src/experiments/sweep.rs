//! What the benchmarks that sweep engines and sizes share: the GPU they
//! need, the sizes and
//! step counts of each workload (`bench fall`, `bench chute`, `bench
//! scale`), which runs are skipped and why, and their CSV files (written
//! with the `csv` crate).

use std::sync::Arc;

use super::chute::{ChuteRow, run_chute};
use super::fall::{FallModel, FallRow, fall_lattice, run_fall};
use super::report::Meta;
use crate::Error;
use crate::engines::EngineKind;
use crate::gpu::GpuContext;

/// A GPU context when one of `engines` needs it; none for CPU engines
/// only (a device would add about 70 MB to the peak memory measured).
pub fn gpu_for(engines: &[EngineKind]) -> Result<Option<Arc<GpuContext>>, Error> {
    if engines.iter().any(|e| e.needs_gpu()) {
        Ok(Some(Arc::new(GpuContext::new().map_err(|e| {
            Error::NoGpu(format!("a GPU engine was asked for: {e}"))
        })?)))
    } else {
        Ok(None)
    }
}

/// [`csv_text`] with where and when the rows ran as the last columns:
/// `device`, `cpu`, `date`, `commit` (the fall and chute CSVs).
pub(crate) fn csv_with_meta<I, R>(header: &[&str], rows: I, meta: &Meta) -> String
where
    I: IntoIterator<Item = R>,
    R: IntoIterator<Item = String>,
{
    let header: Vec<&str> = header
        .iter()
        .copied()
        .chain(["device", "cpu", "date", "commit"])
        .collect();
    let fields = [&meta.adapter, &meta.cpu, &meta.date, &meta.commit];
    csv_text(
        &header,
        rows.into_iter()
            .map(|r| r.into_iter().chain(fields.iter().map(|f| f.to_string()))),
    )
}

/// A CSV file's text: `header`, then one record a row, quoted where a
/// field needs it.
pub fn csv_text<I, R>(header: &[&str], rows: I) -> String
where
    I: IntoIterator<Item = R>,
    R: IntoIterator<Item = String>,
{
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).expect("writing to memory");
    for row in rows {
        w.write_record(row).expect("writing to memory");
    }
    String::from_utf8(w.into_inner().expect("writing to memory")).expect("UTF-8 fields")
}

/// Which engines and sizes a sweep runs, and whether it is the quick one
/// (for CI: about 4096 spheres, 8 warm-up and 32 timed steps).
#[derive(Clone, Debug)]
pub struct Sweep {
    pub engines: Vec<EngineKind>,
    /// `None`: the workload's standard sizes.
    pub sizes: Option<Vec<u32>>,
    pub quick: bool,
}

impl Sweep {
    fn sizes_or(&self, standard: &[u32]) -> Result<Vec<u32>, Error> {
        let sizes = match (&self.sizes, self.quick) {
            (Some(s), _) => s.clone(),
            (None, true) => vec![4096],
            (None, false) => standard.to_vec(),
        };
        if self.engines.is_empty() {
            return Err(Error::invalid(
                "--engines is empty: name at least one engine",
            ));
        }
        if sizes.is_empty() || sizes.contains(&0) {
            return Err(Error::invalid("--sizes must be sphere counts above 0"));
        }
        Ok(sizes)
    }
}

// --- bench fall and bench scale ---------------------------------------------

/// The standard sizes of `bench fall`.
pub const FALL_SIZES: [u32; 3] = [16384, 131072, 1048576];

/// Timed steps for N in the fall workload: 1024 / 512 / 256 for the three
/// standard sizes, the same bands between them.
pub fn fall_steps(n: u32) -> u32 {
    match n {
        0..=16384 => 1024,
        16385..=131072 => 512,
        _ => 256,
    }
}

/// `bench fall`: `sweep` under `model`.
#[derive(Clone, Debug)]
pub struct FallBench {
    pub sweep: Sweep,
    pub model: FallModel,
    /// Materials the spheres are of, in turn (1: the workload's one).
    pub types: u32,
}

impl FallBench {
    /// The sizes, each a power of two the lattice can take.
    pub fn sizes(&self) -> Result<Vec<u32>, Error> {
        let sizes = self.sweep.sizes_or(&FALL_SIZES)?;
        if let Some(n) = sizes.iter().find(|&&n| fall_lattice(n).is_none()) {
            return Err(Error::invalid(format!(
                "--sizes {n}: the fall workload takes powers of two ≥ 8"
            )));
        }
        Ok(sizes)
    }

    /// Warm-up and timed steps at `n`: 64 and [`fall_steps`]; 8 and 32
    /// when quick.
    pub fn schedule(&self, n: u32) -> (u32, u32) {
        if self.sweep.quick {
            (8, 32)
        } else {
            (64, fall_steps(n))
        }
    }

    /// Every engine at every size, each row given to `row` as it is done.
    pub fn run(
        &self,
        gpu: Option<&Arc<GpuContext>>,
        mut row: impl FnMut(&FallRow),
    ) -> Result<Vec<FallRow>, Error> {
        let mut rows = Vec::new();
        for n in self.sizes()? {
            for &engine in &self.sweep.engines {
                let (warmup, steps) = self.schedule(n);
                let r = run_fall(gpu, engine, n, warmup, steps, self.model, self.types)?;
                row(&r);
                rows.push(r);
            }
        }
        Ok(rows)
    }
}

impl FallRow {
    /// A row for a run that was not made, and why (`status`).
    pub fn skipped(engine: EngineKind, n: u32, status: String) -> FallRow {
        FallRow {
            engine: engine.name(),
            model: FallModel::Current,
            n,
            lattice: fall_lattice(n).unwrap_or([0; 3]),
            warmup: 0,
            steps: 0,
            seconds: 0.0,
            steps_per_s: 0.0,
            particle_steps_per_s: 0.0,
            threads: 0,
            types: 1,
            peak_mb: None,
            finite: true,
            min_y: 0.0,
            mean_y: 0.0,
            status,
        }
    }
}

/// `bench scale`: every engine on the fall workload from 16 K spheres up,
/// doubling; the O(N²) engines only up to `brute_max_n`.
#[derive(Clone, Copy, Debug)]
pub struct ScaleBench {
    /// 1024 and 2048 spheres, 16 timed steps (for CI).
    pub quick: bool,
    /// Largest N for cpu-seq and gpu-brute (default 32768).
    pub brute_max_n: u32,
    /// Largest N (default 1048576).
    pub max_n: u32,
}

impl ScaleBench {
    pub fn sizes(&self) -> Result<Vec<u32>, Error> {
        let sizes: Vec<u32> = if self.quick {
            vec![1024, 2048]
        } else {
            (14..=30)
                .map(|k| 1u32 << k)
                .filter(|&n| n <= self.max_n)
                .collect()
        };
        if sizes.is_empty() {
            return Err(Error::invalid(format!(
                "--max-n {} is under the smallest N, 16384",
                self.max_n
            )));
        }
        Ok(sizes)
    }

    /// Every engine at every size (`gpu` `None`: the GPU engines' rows say
    /// so); a run that fails or is skipped gets a row that says why.
    pub fn run(
        &self,
        gpu: Option<&Arc<GpuContext>>,
        mut row: impl FnMut(&FallRow),
    ) -> Result<Vec<FallRow>, Error> {
        let mut rows = Vec::new();
        for n in self.sizes()? {
            for engine in EngineKind::ALL {
                let brute = matches!(engine, EngineKind::CpuSeq | EngineKind::GpuBrute);
                // The O(N²) engines, and everything in --quick, get a short run.
                let (warmup, steps) = if self.quick || brute {
                    (4, 16)
                } else {
                    (16, fall_steps(n) / 4)
                };
                let r = if brute && n > self.brute_max_n {
                    FallRow::skipped(
                        engine,
                        n,
                        format!(
                            "skipped: O(N²) engine beyond --brute-max-n {}",
                            self.brute_max_n
                        ),
                    )
                } else if engine.needs_gpu() && gpu.is_none() {
                    FallRow::skipped(engine, n, "skipped: no GPU adapter".into())
                } else {
                    run_fall(gpu, engine, n, warmup, steps, FallModel::Current, 1)
                        .unwrap_or_else(|e| FallRow::skipped(engine, n, format!("failed: {e}")))
                };
                row(&r);
                rows.push(r);
            }
        }
        Ok(rows)
    }
}

/// The CSV of `bench fall` and `bench scale`.
pub fn fall_csv(rows: &[FallRow], meta: &Meta) -> String {
    let header = [
        "engine",
        "model",
        "types",
        "n",
        "lattice",
        "warmup",
        "steps",
        "seconds",
        "steps_per_s",
        "particle_steps_per_s",
        "threads",
        "peak_mb",
        "finite",
        "min_y",
        "mean_y",
        "status",
    ];
    csv_with_meta(
        &header,
        rows.iter().map(|r| {
            vec![
                r.engine.to_string(),
                r.model.name().to_string(),
                r.types.to_string(),
                r.n.to_string(),
                format!("{}x{}x{}", r.lattice[0], r.lattice[1], r.lattice[2]),
                r.warmup.to_string(),
                r.steps.to_string(),
                format!("{:.4}", r.seconds),
                format!("{:.3}", r.steps_per_s),
                format!("{:.4e}", r.particle_steps_per_s),
                r.threads.to_string(),
                r.peak_mb.map(|m| format!("{m:.1}")).unwrap_or_default(),
                r.finite.to_string(),
                format!("{:.5}", r.min_y),
                format!("{:.5}", r.mean_y),
                r.status.clone(),
            ]
        }),
        meta,
    )
}

// --- bench chute -------------------------------------------------------------

/// The standard sizes of `bench chute` (about: the bed rounds to whole
/// columns).
pub const CHUTE_SIZES: [u32; 3] = [32768, 131072, 1048576];

/// The largest bed `cpu-seq` (O(N²)) is run on in `bench chute`.
pub const CHUTE_SEQ_MAX: u32 = 8192;

/// `bench chute`: `sweep`, `steps` timed steps after 32 warm-up ones.
#[derive(Clone, Debug)]
pub struct ChuteBench {
    pub sweep: Sweep,
    pub steps: u32,
    /// Materials the bed's spheres are of, in turn (1: the chute's one).
    pub types: u32,
}

/// One run of `bench chute`: its engine and size, and the row or why
/// there is none.
pub type ChuteResult = (EngineKind, u32, Result<ChuteRow, String>);

impl ChuteBench {
    pub fn sizes(&self) -> Result<Vec<u32>, Error> {
        if self.steps == 0 {
            return Err(Error::invalid("--steps 0: time at least one step"));
        }
        self.sweep.sizes_or(&CHUTE_SIZES)
    }

    /// Warm-up and timed steps: 32 and `steps`; 8 and 32 when quick.
    pub fn schedule(&self) -> (u32, u32) {
        if self.sweep.quick {
            (8, 32)
        } else {
            (32, self.steps)
        }
    }

    /// Writes the chute of the first size as a case file at `path` and
    /// its bed beside it (`<stem>-bed.csv`, the case's `init`): `jostle run
    /// path` runs what the bench times on its first engine, the warm-up
    /// and the timed steps in one, bit for bit. Returns the bed's path.
    pub fn write_case(&self, path: &std::path::Path) -> Result<std::path::PathBuf, Error> {
        let n = self.sizes()?[0];
        let (warmup, steps) = self.schedule();
        let (mut settings, frame) = super::chute::chute_case(n, self.types);
        let stem = path
            .file_stem()
            .map_or("chute".into(), |s| s.to_string_lossy().into_owned());
        let bed = path.with_file_name(format!("{stem}-bed.csv"));
        settings.run = crate::sim::settings::RunSection {
            engine: self.sweep.engines.first().map(|e| e.name().to_string()),
            steps: Some(warmup + steps),
            init: bed.file_name().map(Into::into),
            ..Default::default()
        };
        let mut bytes = Vec::new();
        crate::io::csv_frame::write(&frame, &mut bytes)
            .map_err(|e| Error::invalid(format!("the chute's bed: {e}")))?;
        crate::io::write_atomic(&bed, &bytes)?;
        crate::io::write_atomic(path, crate::sim::case::Case::to_toml(&settings)?.as_bytes())?;
        Ok(bed)
    }

    /// Every engine at every size; a run that is skipped (cpu-seq above
    /// [`CHUTE_SEQ_MAX`]) or fails gives the reason instead of a row.
    pub fn run(
        &self,
        gpu: Option<&Arc<GpuContext>>,
        mut row: impl FnMut(&ChuteResult),
    ) -> Result<Vec<ChuteResult>, Error> {
        let (warmup, steps) = self.schedule();
        let mut out = Vec::new();
        for n in self.sizes()? {
            for &engine in &self.sweep.engines {
                let r = if engine == EngineKind::CpuSeq && n > CHUTE_SEQ_MAX {
                    Err(format!("skipped: O(N²) above {CHUTE_SEQ_MAX} spheres"))
                } else {
                    run_chute(gpu, engine, n, warmup, steps, self.types).map_err(|e| e.to_string())
                };
                let r = (engine, n, r);
                row(&r);
                out.push(r);
            }
        }
        Ok(out)
    }
}

/// The CSV of `bench chute`.
pub fn chute_csv(results: &[ChuteResult], meta: &Meta) -> String {
    let header = [
        "engine",
        "n",
        "warmup",
        "steps",
        "seconds",
        "particle_steps_per_s",
        "colliding_fraction",
        "contacts_per_sphere",
        "mean_vx",
        "types",
        "status",
    ];
    csv_with_meta(
        &header,
        results.iter().map(|(engine, n, r)| match r {
            Ok(r) => vec![
                r.engine.to_string(),
                r.n.to_string(),
                r.warmup.to_string(),
                r.steps.to_string(),
                format!("{:.4}", r.seconds),
                format!("{:.4e}", r.particle_steps_per_s),
                format!("{:.4}", r.colliding_fraction),
                format!("{:.3}", r.contacts_per_sphere),
                format!("{:.5}", r.mean_vx),
                r.types.to_string(),
                r.status.clone(),
            ],
            Err(why) => {
                let mut f = vec![engine.name().to_string(), n.to_string()];
                f.extend(std::iter::repeat_n(String::new(), 8));
                f.push(why.clone());
                f
            }
        }),
        meta,
    )
}
