//! The final state as CSV: `x,y,z,r,vx,vy,vz,collided,omegax,omegay,omegaz`,
//! one sphere a row. Files from before rotation (without the three ω
//! columns) still read, with ω = 0.

use std::path::{Path, PathBuf};

use glam::Vec4;

use crate::Error;
use crate::sim::ParticleState;

/// The CSV header, in column order.
pub const HEADER: [&str; 11] = [
    "x", "y", "z", "r", "vx", "vy", "vz", "collided", "omegax", "omegay", "omegaz",
];

/// The columns before rotation was kept, still read.
const OLD_COLUMNS: usize = 8;

/// A CSV destination opened before the run: creating the temporary file up
/// front proves the folder is writable, so a bad path fails before any
/// simulation time is spent.
pub struct StateCsvWriter {
    path: PathBuf,
    temp: tempfile::NamedTempFile,
    /// The rows' writer, once the header is out (boxed: its buffer is
    /// large, and writers sit in enums of outputs).
    rows: Option<Box<csv::Writer<std::io::BufWriter<std::fs::File>>>>,
}

fn csv_error(path: &Path, e: csv::Error) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

impl StateCsvWriter {
    /// Prepares to write `path`. Fails if its folder does not exist or is
    /// not writable, or if `path` is a folder.
    pub fn create(path: impl Into<PathBuf>) -> Result<Self, Error> {
        let path: PathBuf = path.into();
        let temp = super::temp_beside(&path)?;
        Ok(StateCsvWriter {
            path,
            temp,
            rows: None,
        })
    }

    /// Where the file will be.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes `state` and renames the file into place.
    pub fn write(mut self, state: &ParticleState) -> Result<PathBuf, Error> {
        self.append(state)?;
        self.finish()
    }

    /// The rows' writer, the header written first.
    fn rows(&mut self) -> Result<&mut csv::Writer<std::io::BufWriter<std::fs::File>>, Error> {
        if self.rows.is_none() {
            let file = self
                .temp
                .as_file()
                .try_clone()
                .map_err(io_err(&self.path))?;
            let mut w = csv::Writer::from_writer(std::io::BufWriter::new(file));
            w.write_record(HEADER)
                .map_err(|e| csv_error(&self.path, e))?;
            self.rows = Some(Box::new(w));
        }
        Ok(self.rows.as_mut().expect("set above"))
    }

    /// Writes the rows of `state` after those written so far (a final
    /// state written a range of spheres at a time).
    pub fn append(&mut self, state: &ParticleState) -> Result<(), Error> {
        let path = self.path.clone();
        let w = self.rows()?;
        for i in 0..state.len() {
            let (p, v) = (state.positions[i], state.velocities[i]);
            let collided = if state.collided(i) { "1" } else { "0" };
            w.write_record([
                p.x.to_string(),
                p.y.to_string(),
                p.z.to_string(),
                p.w.to_string(),
                v.x.to_string(),
                v.y.to_string(),
                v.z.to_string(),
                collided.to_string(),
                state.omegas[i].x.to_string(),
                state.omegas[i].y.to_string(),
                state.omegas[i].z.to_string(),
            ])
            .map_err(|e| csv_error(&path, e))?;
        }
        Ok(())
    }

    /// Flushes the rows (the header alone if none were appended) and
    /// renames the file into place.
    pub fn finish(mut self) -> Result<PathBuf, Error> {
        self.rows()?;
        let w = *self.rows.take().expect("set by rows");
        let mut inner = w.into_inner().map_err(|e| Error::Io {
            path: self.path.clone(),
            source: std::io::Error::other(e.to_string()),
        })?;
        std::io::Write::flush(&mut inner).map_err(io_err(&self.path))?;
        drop(inner);
        super::persist(self.temp, &self.path)?;
        Ok(self.path)
    }
}

/// Reads a file written by [`StateCsvWriter`]. Colours come back grey; the
/// collided flag is kept in `colour.w`.
pub fn read_state_csv(path: &Path) -> Result<ParticleState, Error> {
    let mut reader = csv::Reader::from_path(path).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    let headers = reader.headers().map_err(|e| bad_csv(path, 1, e))?.clone();
    let columns = headers.len();
    if headers.iter().ne(HEADER.iter().copied().take(columns))
        || (columns != HEADER.len() && columns != OLD_COLUMNS)
    {
        return Err(Error::invalid(format!(
            "{}: header is {:?}, expected {:?}",
            path.display(),
            headers.iter().collect::<Vec<_>>(),
            HEADER
        )));
    }
    let mut state = ParticleState::default();
    for (row, record) in reader.records().enumerate() {
        let line = row + 2;
        let record = record.map_err(|e| bad_csv(path, line, e))?;
        let mut values = [0f32; 11];
        if record.len() != columns {
            return Err(Error::invalid(format!(
                "{}:{line}: {} fields, the header has {columns}",
                path.display(),
                record.len()
            )));
        }
        for (k, field) in record.iter().enumerate() {
            values[k] = field.trim().parse().map_err(|_| {
                Error::invalid(format!(
                    "{}:{line}: column {} is {field:?}, not a number",
                    path.display(),
                    HEADER[k]
                ))
            })?;
        }
        let [x, y, z, r, vx, vy, vz, c, wx, wy, wz] = values;
        state.omegas.push(Vec4::new(wx, wy, wz, 0.0));
        state.positions.push(Vec4::new(x, y, z, r));
        state.velocities.push(Vec4::new(vx, vy, vz, 0.0));
        state.colours.push(Vec4::new(0.8, 0.8, 0.8, c));
    }
    Ok(state)
}

fn bad_csv(path: &Path, line: usize, e: csv::Error) -> Error {
    Error::invalid(format!("{}:{line}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_no_temp_left_behind() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        let state = ParticleState {
            positions: vec![
                Vec4::new(1.5, -2.25, 3.0e-7, 0.05),
                Vec4::new(0.1, 0.2, 0.3, 0.4),
            ],
            velocities: vec![
                Vec4::new(0.0, -1.0, 2.5, 0.0),
                Vec4::new(1.0, 2.0, 3.0, 0.0),
            ],
            colours: vec![Vec4::new(1.0, 0.0, 0.0, 1.0), Vec4::new(0.0, 1.0, 0.0, 0.0)],
            omegas: vec![Vec4::ZERO; 2],
        };
        let writer = StateCsvWriter::create(&path).unwrap();
        assert!(
            !path.exists(),
            "nothing at the destination before the write"
        );
        writer.write(&state).unwrap();
        let back = read_state_csv(&path).unwrap();
        assert_eq!(back.positions, state.positions);
        assert_eq!(back.velocities, state.velocities);
        assert_eq!(back.colliding_count(), 1);
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("s.csv")]);
    }

    #[test]
    fn rows_appended_in_pieces_make_the_file_written_whole() {
        let dir = tempfile::tempdir().unwrap();
        let state = ParticleState {
            positions: (0..5)
                .map(|i| Vec4::new(i as f32, 0.5, -1.0, 0.1))
                .collect(),
            velocities: (0..5)
                .map(|i| Vec4::new(0.0, -(i as f32), 0.0, 1.0))
                .collect(),
            colours: vec![Vec4::ZERO; 5],
            omegas: (0..5).map(|i| Vec4::new(0.0, 0.0, i as f32, 0.0)).collect(),
        };
        let whole = dir.path().join("whole.csv");
        StateCsvWriter::create(&whole)
            .unwrap()
            .write(&state)
            .unwrap();
        let pieces = dir.path().join("pieces.csv");
        let mut w = StateCsvWriter::create(&pieces).unwrap();
        for range in [0..2, 2..2, 2..5] {
            let ids: Vec<u32> = (range.start as u32..range.end as u32).collect();
            w.append(&state.gathered(&ids)).unwrap();
        }
        assert!(!pieces.exists(), "nothing in place before finish");
        w.finish().unwrap();
        assert_eq!(
            std::fs::read(&pieces).unwrap(),
            std::fs::read(&whole).unwrap()
        );
        // No rows at all: the header alone.
        let empty = dir.path().join("empty.csv");
        StateCsvWriter::create(&empty).unwrap().finish().unwrap();
        let text = std::fs::read_to_string(&empty).unwrap();
        assert_eq!(text.lines().count(), 1, "{text}");
    }

    #[test]
    fn unwritable_destinations_fail_up_front() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no/such/dir/s.csv");
        let e = StateCsvWriter::create(&missing).err().unwrap().to_string();
        assert!(e.contains("does not exist"), "{e}");
        let e = StateCsvWriter::create(dir.path())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("is a folder"), "{e}");
    }

    #[test]
    fn a_dropped_writer_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        drop(StateCsvWriter::create(dir.path().join("s.csv")).unwrap());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
