//! Particle files in and out: LAMMPS dumps, (extended) XYZ, PLY, VTK
//! (legacy, XML, `.pvd` series) and CSV, as [`Frame`]s; trajectories
//! indexed once and read frame by frame ([`Trajectory`]); frames written
//! one at a time ([`TrajectoryWriter`]); text trajectories also indexed
//! and read from byte ranges, for sources that are not files (a browser's
//! `File`: [`chunks`]).
//!
//! Every single-frame output is written to a temporary file in the
//! destination's folder and renamed into place, so a reader never sees a
//! half-written file and a failed run leaves nothing behind.

pub mod checkpoint;
pub mod chunks;
pub mod csv_frame;
mod csv_state;
pub mod format;
pub mod frame;
pub mod lammps;
pub mod mesh_file;
pub mod ply;
pub mod rows;
pub mod sim_box;
pub mod text;
pub mod trajectory;
pub mod vtk;
pub mod xyz;

pub use checkpoint::{Checkpoint, CheckpointHead, CheckpointReader, CheckpointWriter};
pub use csv_state::{StateCsvWriter, read_state_csv};
pub use format::Format;
pub use frame::{Attribute, Frame, SimBox, Values};
pub use trajectory::{
    Commit, Trajectory, TrajectoryWriter, WriteOptions, parallel_output, parallel_piece_path,
    read_frame, write_parallel_file, write_parallel_piece,
};

use std::path::{Path, PathBuf};

use crate::Error;

/// The folder `path` is in (`.` for a bare file name).
pub fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A temporary file in `path`'s folder, to be renamed onto `path` when
/// complete. Fails, naming the problem, when `path` is a folder, its folder
/// does not exist, or the folder is not writable: so a command can check
/// its outputs before doing any work.
pub fn temp_beside(path: &Path) -> Result<tempfile::NamedTempFile, Error> {
    if path.is_dir() {
        return Err(Error::invalid(format!(
            "output path {} is a folder: give a file name, e.g. {}",
            path.display(),
            path.join("out").display()
        )));
    }
    let dir = folder_of(path);
    if !dir.is_dir() {
        return Err(Error::invalid(format!(
            "cannot write {}: folder {} does not exist (create it, or choose another output)",
            path.display(),
            dir.display()
        )));
    }
    let mut builder = tempfile::Builder::new();
    builder.prefix(".jostle-").suffix(".tmp");
    // Created as `File::create` would (0666 less the umask), not tempfile's
    // private 0600: the renamed output is an ordinary file others may read.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    builder.tempfile_in(&dir).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            source.kind(),
            format!("cannot write in folder {}: {source}", dir.display()),
        ),
    })
}

/// Writes `bytes` to `path` atomically: into a temporary file beside it,
/// renamed over it once complete, so a reader never sees half a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    use std::io::Write as _;
    let mut temp = temp_beside(path)?;
    temp.as_file_mut()
        .write_all(bytes)
        .map_err(|e| text::io_error(path, e))?;
    persist(temp, path)
}

/// Moves a finished temporary file onto `path` (atomic on one file system).
pub fn persist(temp: tempfile::NamedTempFile, path: &Path) -> Result<(), Error> {
    temp.as_file()
        .sync_all()
        .map_err(|e| text::io_error(path, e))?;
    temp.persist(path)
        .map_err(|e| text::io_error(path, e.error))?;
    Ok(())
}
