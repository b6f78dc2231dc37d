//! `run --walls-out`: the walls of the case's `[[walls]]` as triangle
//! surfaces for ParaView, where they are at each saved frame — a `.pvd`
//! series (a `.vtp` a frame in the folder `NAME/` beside `NAME.pvd`, as
//! particle series are kept), or one `.vtp` of where they end. By default,
//! when the run has walls and `--out` writes frames, they go beside it as
//! `NAME-walls.pvd` (`NAME-walls.vtp` for a single frame); `none` writes
//! none. Every file is written atomically, the `.pvd` after each frame.

use std::path::{Path, PathBuf};

use glam::Vec3;
use jostle::Error;
use jostle::io::{Format, TrajectoryWriter};
use jostle::sim::geometry::{Servos, Surface};
use jostle::sim::{ParticleState, Physics};

use super::output::run_frame;

/// The surfaces written so far.
pub(super) struct WallSurfaces {
    path: PathBuf,
    /// A `.pvd` series (else one `.vtp`, rewritten at each frame: the last
    /// stays).
    series: bool,
    entries: Vec<(f64, String)>,
    last: Option<u64>,
}

impl WallSurfaces {
    /// Where the walls go, if anywhere: `asked` (`--walls-out`), else
    /// beside `out` when the run has walls and `out` is frames in `format`
    /// (a trajectory when `trajectory`). Makes sure the folder is writable.
    pub(super) fn create(
        asked: Option<&Path>,
        params: &Physics,
        out: &Path,
        format: Option<Format>,
        trajectory: bool,
    ) -> Result<Option<Self>, Error> {
        let path = match asked {
            Some(p) if p == Path::new("none") => return Ok(None),
            Some(p) => {
                if params.walls.is_empty() {
                    return Err(Error::invalid(
                        "--walls-out needs walls: the case file's [[walls]] has none",
                    ));
                }
                p.to_path_buf()
            }
            None if params.walls.is_empty() || format.is_none_or(|f| f == Format::Csv) => {
                return Ok(None);
            }
            None => {
                let stem = out.file_stem().unwrap_or_default().to_string_lossy();
                let ext = if trajectory { "pvd" } else { "vtp" };
                out.with_file_name(format!("{stem}-walls.{ext}"))
            }
        };
        let series = match path.extension().and_then(|e| e.to_str()) {
            Some("pvd") => true,
            Some("vtp") => false,
            _ => {
                return Err(Error::invalid(format!(
                    "--walls-out {}: name it .pvd (a surface a saved frame) or .vtp (where the \
                     walls end), or none",
                    path.display()
                )));
            }
        };
        drop(jostle::io::temp_beside(&path)?);
        Ok(Some(WallSurfaces {
            path,
            series,
            entries: Vec::new(),
            last: None,
        }))
    }

    pub(super) fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the walls after `step` steps of the run, where they are
    /// then (moved by `servos`, if any), planes and endless tubes cut to
    /// cover the run's cell or the spheres of `state` and the other walls.
    pub(super) fn frame(
        &mut self,
        state: &ParticleState,
        step: u64,
        params: &Physics,
        servos: Option<Servos>,
    ) -> Result<(), Error> {
        if self.last == Some(step) {
            return Ok(());
        }
        let time = params.time_of_run_step(step);
        let mut placed = params.walls.at(time);
        if let Some(s) = servos {
            s.apply(&mut placed);
        }
        let (lo, hi) = run_frame(state, step, params).box_or_bounds().bounds();
        let corner = |v: [f64; 3]| Vec3::from(v.map(|x| x as f32));
        let surface = Surface::of_walls(&placed, corner(lo), corner(hi));
        let mut bytes = Vec::new();
        jostle::io::vtk::write_surface_vtp(&surface, time, false, &mut bytes)
            .map_err(|e| jostle::io::text::io_error(&self.path, e))?;
        if self.series {
            let dir = TrajectoryWriter::series_dir(&self.path);
            std::fs::create_dir_all(&dir).map_err(|e| jostle::io::text::io_error(&dir, e))?;
            let stem = dir.file_name().unwrap_or_default().to_string_lossy();
            let name = format!("{stem}_{:06}.vtp", self.entries.len());
            jostle::io::write_atomic(&dir.join(&name), &bytes)?;
            self.entries.push((time, format!("{stem}/{name}")));
            let pvd = jostle::io::vtk::pvd_text(&self.entries);
            jostle::io::write_atomic(&self.path, pvd.as_bytes())?;
        } else {
            jostle::io::write_atomic(&self.path, &bytes)?;
        }
        self.last = Some(step);
        Ok(())
    }

    /// The summary's line.
    pub(super) fn print(&self) {
        match self.series {
            true => println!(
                "  walls        {} ({} surfaces, one a frame)",
                self.path.display(),
                self.entries.len()
            ),
            false => println!("  walls        {} (where they end)", self.path.display()),
        }
    }
}
