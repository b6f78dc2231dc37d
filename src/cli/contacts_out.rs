//! `run --contacts-out FILE --contacts-every K`: every contact with its
//! forces every K steps (`jostle::measure::contacts`) — a LAMMPS `dump
//! local` (`.dump`, every sample in one file, which OVITO reads as bonds),
//! a ParaView series (`.pvd`: a `.vtp` a sample in the folder `NAME/`), or
//! one `.vtp` of the last sample. The dump is written to a temporary file
//! beside FILE and put in place at the end of the run (and on an
//! interrupt); the series' files each atomically, the `.pvd` after each.

use std::io::Write;
use std::path::{Path, PathBuf};

use jostle::Error;
use jostle::io::TrajectoryWriter;
use jostle::measure::contacts::{contact_list, write_contacts_vtp, write_dump_local};
use jostle::sim::{Engine, Physics};

use super::output::run_frame;

enum Sink {
    Dump(std::io::BufWriter<tempfile::NamedTempFile>),
    Series(Vec<(f64, String)>),
    Last,
}

/// The contacts written so far.
pub(super) struct ContactsOut {
    path: PathBuf,
    sink: Sink,
    samples: usize,
    /// Contacts in the last sample.
    last: usize,
}

impl ContactsOut {
    /// Where the contacts go, by the extension of `path`; the folder is
    /// checked writable now.
    pub(super) fn create(path: &Path) -> Result<Self, Error> {
        let temp = jostle::io::temp_beside(path)?;
        let sink = match path.extension().and_then(|e| e.to_str()) {
            Some("dump") => Sink::Dump(std::io::BufWriter::new(temp)),
            Some("pvd") => Sink::Series(Vec::new()),
            Some("vtp") => Sink::Last,
            _ => {
                return Err(Error::invalid(format!(
                    "--contacts-out {}: name it .dump (a LAMMPS dump local of every sample, for \
                     OVITO), .pvd (a ParaView series of .vtp lines) or .vtp (the last sample)",
                    path.display()
                )));
            }
        };
        Ok(ContactsOut {
            path: path.to_path_buf(),
            sink,
            samples: 0,
            last: 0,
        })
    }

    /// Takes the contacts of step `step` of the run from `engine`.
    pub(super) fn sample(
        &mut self,
        engine: &mut dyn Engine,
        params: &Physics,
        step: u64,
    ) -> Result<(), Error> {
        let (state, history, walls) = jostle::measure::read_back(engine, params, step)?;
        let time = params.time_of_run_step(step);
        let records = contact_list(&state, &history, params, &walls);
        let io = |e| jostle::io::text::io_error(&self.path, e);
        match &mut self.sink {
            Sink::Dump(w) => {
                let b = run_frame(&state, step, params).box_or_bounds();
                let (lo, hi) = b.bounds();
                let flags = b.pbc.map(|p| if p { "pp" } else { "ff" });
                write_dump_local(w, step, &records, (lo, hi, flags)).map_err(io)?;
            }
            Sink::Series(entries) => {
                let mut bytes = Vec::new();
                write_contacts_vtp(&mut bytes, &state, &records).map_err(io)?;
                let dir = TrajectoryWriter::series_dir(&self.path);
                std::fs::create_dir_all(&dir).map_err(|e| jostle::io::text::io_error(&dir, e))?;
                let stem = dir.file_name().unwrap_or_default().to_string_lossy();
                let name = format!("{stem}_{:06}.vtp", entries.len());
                jostle::io::write_atomic(&dir.join(&name), &bytes)?;
                entries.push((time, format!("{stem}/{name}")));
                let pvd = jostle::io::vtk::pvd_text(entries);
                jostle::io::write_atomic(&self.path, pvd.as_bytes())?;
            }
            Sink::Last => {
                let mut bytes = Vec::new();
                write_contacts_vtp(&mut bytes, &state, &records).map_err(io)?;
                jostle::io::write_atomic(&self.path, &bytes)?;
            }
        }
        self.samples += 1;
        self.last = records.len();
        Ok(())
    }

    /// Puts the dump in place (the series and the `.vtp` are already).
    pub(super) fn finish(self) -> Result<(), Error> {
        if let Sink::Dump(w) = self.sink {
            let temp = w
                .into_inner()
                .map_err(|e| jostle::io::text::io_error(&self.path, e.into_error()))?;
            temp.as_file()
                .flush()
                .map_err(|e| jostle::io::text::io_error(&self.path, e))?;
            jostle::io::persist(temp, &self.path)?;
        }
        Ok(())
    }

    /// The summary's line.
    pub(super) fn summary(&self, every: u32) -> String {
        format!(
            "  contacts     {} ({} samples, every {every} steps; {} contacts in the last)",
            self.path.display(),
            self.samples,
            self.last
        )
    }
}
