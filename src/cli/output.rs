//! Where `run` writes its spheres: the final state CSV, the final frame in
//! pieces, or frames in any other format ([`Output`]), and a run's state
//! as a frame ([`run_frame`]).

use std::path::PathBuf;

use jostle::Error;
use jostle::io::{
    Attribute, Commit, Format, Frame, StateCsvWriter, TrajectoryWriter, WriteOptions,
};
use jostle::sim::{ParticleState, SimParams};

use super::OutArgs;

/// `state` after `step` steps of a run under `params` as a frame: its
/// step, time and the run's cell (periodic axes, walls).
pub(super) fn run_frame(state: &ParticleState, step: u64, params: &SimParams) -> Frame {
    let time = step as f64 * f64::from(params.dt);
    let mut frame = Frame::from_state(state, Some(step as i64), Some(time));
    frame.set_run_box(params);
    frame
}

/// Where `run` writes: the final state as CSV (`.csv`), or frames in any
/// other format (the final one, or every `--save-every` steps).
pub(super) enum Output {
    Csv(StateCsvWriter),
    /// The final frame in pieces, one a process (`.pvtp`, `.pvtu`):
    /// written by [`Output::finish`] in one process, or by every process
    /// over MPI (`written` then).
    Pieces {
        path: PathBuf,
        written: bool,
    },
    Frames {
        writer: TrajectoryWriter,
        every: Option<u32>,
        /// The step of the last frame written.
        last: Option<u64>,
    },
}

impl Output {
    /// Whether `--out` is the state CSV (`.csv` without `--out-format`),
    /// which a run over MPI writes a range of spheres at a time.
    pub(super) fn is_state_csv(out: &OutArgs, format: Format) -> bool {
        format == Format::Csv && out.format.is_none()
    }

    /// The state CSV's rows of `state` after those written so far (nothing
    /// for the other outputs).
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub(super) fn append_rows(&mut self, state: &ParticleState) -> Result<(), Error> {
        match self {
            Output::Csv(w) => w.append(state),
            Output::Frames { .. } | Output::Pieces { .. } => Ok(()),
        }
    }

    pub(super) fn create(out: &OutArgs) -> Result<Self, Error> {
        // The folder first: its error says more than the format's.
        drop(jostle::io::temp_beside(&out.out)?);
        if out.format.is_none() && jostle::io::parallel_output(&out.out).is_some() {
            if out.save_every.is_some() {
                return Err(Error::invalid(format!(
                    "--save-every writes a trajectory, but {} is one frame in pieces: for a \
                     trajectory in pieces name it .pvd (each frame a .pvtp over one piece a \
                     process)",
                    out.out.display()
                )));
            }
            return Ok(Output::Pieces {
                path: out.out.clone(),
                written: false,
            });
        }
        let format = Format::for_output(&out.out, out.format)?;
        if let Some(0) = out.save_every {
            return Err(Error::invalid(
                "--save-every 0: give a number of steps, 1 or more",
            ));
        }
        if out.save_every.is_some() && !format.is_trajectory() {
            return Err(Error::invalid(format!(
                "--save-every writes a trajectory, but {} is a {} file, which holds one frame: \
                 name it .dump, .xyz or .pvd",
                out.out.display(),
                format.name()
            )));
        }
        if Self::is_state_csv(out, format) {
            return Ok(Output::Csv(StateCsvWriter::create(&out.out)?));
        }
        let writer = TrajectoryWriter::create(
            &out.out,
            Some(format),
            Commit::PerFrame,
            WriteOptions {
                dump_time: out.dump_time,
                ..WriteOptions::default()
            },
        )?;
        Ok(Output::Frames {
            writer,
            every: out.save_every,
            last: None,
        })
    }

    /// The format of the frames written, if `--out` is frames (not the
    /// state CSV, nor one frame in pieces).
    pub(super) fn frames_format(&self) -> Option<Format> {
        match self {
            Output::Frames { writer, .. } => Some(writer.format()),
            Output::Csv(_) | Output::Pieces { .. } => None,
        }
    }

    /// The steps between saved frames, if frames are saved as the run goes.
    pub(super) fn every(&self) -> Option<u32> {
        match self {
            Output::Frames { every, .. } => *every,
            Output::Csv(_) | Output::Pieces { .. } => None,
        }
    }

    /// Writes `state` after `step` steps of a run under `params` as a
    /// trajectory frame.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub(super) fn frame(
        &mut self,
        state: &ParticleState,
        step: u64,
        params: &SimParams,
    ) -> Result<(), Error> {
        self.frame_with(state, step, params, Vec::new())
    }

    /// [`Output::frame`] with `extra` columns (`run --columns`).
    pub(super) fn frame_with(
        &mut self,
        state: &ParticleState,
        step: u64,
        params: &SimParams,
        extra: Vec<Attribute>,
    ) -> Result<(), Error> {
        if let Output::Frames { writer, last, .. } = self
            && *last != Some(step)
        {
            let mut frame = run_frame(state, step, params);
            frame.attributes.extend(extra);
            writer.write(&frame)?;
            *last = Some(step);
        }
        Ok(())
    }

    /// Rank 0 of a run over `pieces` processes: the frame after `step`
    /// steps, whose pieces the processes wrote, listed in the `.pvd`
    /// (`template`: rank 0's piece).
    #[cfg(feature = "mpi")]
    pub(super) fn pieces(
        &mut self,
        template: &Frame,
        pieces: usize,
        step: u64,
    ) -> Result<(), Error> {
        if let Output::Frames { writer, last, .. } = self
            && *last != Some(step)
        {
            writer.write_pieces(template, pieces)?;
            *last = Some(step);
        }
        Ok(())
    }

    /// Rank 0 of a run over several processes: the text trajectory frame
    /// after `step` steps, written by `write` (begun with rank 0's piece,
    /// the other pieces' rows appended).
    #[cfg(feature = "mpi")]
    pub(super) fn spread(
        &mut self,
        step: u64,
        write: impl FnOnce(&mut TrajectoryWriter) -> Result<(), Error>,
    ) -> Result<(), Error> {
        if let Output::Frames { writer, last, .. } = self
            && *last != Some(step)
        {
            write(writer)?;
            *last = Some(step);
        }
        Ok(())
    }

    /// Writes the final `state` (after `step` steps of a run under
    /// `params`) and closes the file.
    pub(super) fn finish(
        self,
        state: &ParticleState,
        step: u64,
        params: &SimParams,
    ) -> Result<PathBuf, Error> {
        self.finish_with(state, step, params, Vec::new())
    }

    /// [`Output::finish`] with `extra` columns in the last frame (`run
    /// --columns`).
    pub(super) fn finish_with(
        mut self,
        state: &ParticleState,
        step: u64,
        params: &SimParams,
        extra: Vec<Attribute>,
    ) -> Result<PathBuf, Error> {
        self.frame_with(state, step, params, extra.clone())?;
        match self {
            Output::Csv(w) => w.write(state),
            Output::Frames { writer, .. } => writer.finish(),
            Output::Pieces {
                path,
                written: true,
            } => Ok(path),
            Output::Pieces { path, .. } => {
                let mut frame = run_frame(state, step, params);
                frame.attributes.extend(extra);
                jostle::io::write_parallel_piece(&path, 0, &frame)?;
                jostle::io::write_parallel_file(&path, &frame, 1)?;
                Ok(path)
            }
        }
    }

    /// Rank 0 of a run over `pieces` processes: the final frame's
    /// parallel file over the pieces the processes wrote (`template`:
    /// rank 0's piece), when `--out` is one.
    #[cfg(feature = "mpi")]
    pub(super) fn parallel(&mut self, template: &Frame, pieces: usize) -> Result<(), Error> {
        if let Output::Pieces { path, written } = self {
            jostle::io::write_parallel_file(path, template, pieces)?;
            *written = true;
        }
        Ok(())
    }
}
