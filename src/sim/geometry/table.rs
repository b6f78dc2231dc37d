//! A wall moved by a table (`table = { file = "lid.csv" }`): its
//! displacement and its rotation angle at given times, read from a CSV
//! file whose header names the columns — `t` (s) and any of `x`, `y`, `z`
//! (the displacement, m) and `angle` (rad, about the table's `axis`
//! through its `point`). Between two rows the wall moves linearly (at the
//! segment's velocity); before the first row it stands where the first
//! puts it, after the last where the last puts it, still.

use std::path::Path;

use glam::{DVec3, Vec3};

/// A table of displacements and angles.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionTable {
    /// Strictly increasing times, s.
    pub times: Vec<f64>,
    /// The displacement at each time, m.
    pub offsets: Vec<DVec3>,
    /// The angle at each time (rad), when the file has an `angle` column.
    pub angles: Option<Vec<f64>>,
    /// The rotation's unit axis and a point on it.
    pub axis: Vec3,
    pub point: Vec3,
    /// Where it was read from, for messages.
    pub file: String,
}

/// Where a table puts a wall at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableAt {
    pub offset: DVec3,
    pub velocity: DVec3,
    pub angle: f64,
    /// dangle/dt, rad/s.
    pub rate: f64,
}

impl MotionTable {
    /// Reads `path` (see the module docs); `axis` and `point` place its
    /// rotation. Messages name the file and the line.
    pub fn read(path: &Path, axis: Vec3, point: Vec3) -> Result<Self, String> {
        let file = path.display().to_string();
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(|e| format!("cannot read the motion table {file}: {e}"))?;
        let header = reader
            .headers()
            .map_err(|e| format!("{file}: {e}"))?
            .clone();
        let col = |name: &str| header.iter().position(|h| h == name);
        if let Some(bad) = header
            .iter()
            .find(|h| !["t", "x", "y", "z", "angle"].contains(h))
        {
            return Err(format!(
                "{file}: unknown column {bad}: a motion table has t and any of x, y, z, angle"
            ));
        }
        let t = col("t").ok_or_else(|| format!("{file}: no column t (the time, s)"))?;
        let (cx, cy, cz, ca) = (col("x"), col("y"), col("z"), col("angle"));
        let mut table = MotionTable {
            times: Vec::new(),
            offsets: Vec::new(),
            angles: ca.map(|_| Vec::new()),
            axis,
            point,
            file: file.clone(),
        };
        for (k, record) in reader.records().enumerate() {
            let line = k + 2;
            let record = record.map_err(|e| format!("{file}, line {line}: {e}"))?;
            let value = |c: Option<usize>, name: &str| -> Result<f64, String> {
                let Some(c) = c else { return Ok(0.0) };
                let text = record.get(c).unwrap_or("");
                let v: f64 = text.parse().map_err(|_| {
                    format!("{file}, line {line}: {name} = {text:?} is not a number")
                })?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(format!(
                        "{file}, line {line}: {name} must be finite, not {v}"
                    ))
                }
            };
            let time = value(Some(t), "t")?;
            if let Some(&last) = table.times.last()
                && time <= last
            {
                return Err(format!(
                    "{file}, line {line}: t = {time} does not come after {last}: times must increase"
                ));
            }
            table.times.push(time);
            table.offsets.push(DVec3::new(
                value(cx, "x")?,
                value(cy, "y")?,
                value(cz, "z")?,
            ));
            if let Some(a) = &mut table.angles {
                a.push(value(ca, "angle")?);
            }
        }
        if table.times.len() < 2 {
            return Err(format!(
                "{file}: a motion table needs at least two rows, it has {}",
                table.times.len()
            ));
        }
        if !(axis.is_finite() && axis.length() > 1e-12) {
            return Err("table: the axis has zero length: give a direction".into());
        }
        if !point.is_finite() {
            return Err("table: point must be finite".into());
        }
        table.axis = axis.normalize();
        Ok(table)
    }

    /// Whether it moves the wall at all.
    pub fn moves(&self) -> bool {
        self.offsets.iter().any(|d| *d != self.offsets[0])
            || self
                .angles
                .as_ref()
                .is_some_and(|a| a.iter().any(|x| *x != a[0]))
    }

    /// The segment `t` falls in: rows k, k + 1, and how far along (0…1);
    /// `Err(row)` before the first row or after the last (held there).
    fn segment(&self, t: f64) -> Result<(usize, f64), usize> {
        let n = self.times.len();
        if t < self.times[0] {
            return Err(0);
        }
        if t >= self.times[n - 1] {
            return Err(n - 1);
        }
        let k = self.times.partition_point(|&s| s <= t) - 1;
        let f = (t - self.times[k]) / (self.times[k + 1] - self.times[k]);
        Ok((k, f))
    }

    /// Where the table puts the wall at time `t`.
    pub fn at(&self, t: f64) -> TableAt {
        let angle = |k: usize| self.angles.as_ref().map_or(0.0, |a| a[k]);
        match self.segment(t) {
            Err(k) => TableAt {
                offset: self.offsets[k],
                velocity: DVec3::ZERO,
                angle: angle(k),
                rate: 0.0,
            },
            Ok((k, f)) => {
                let dt = self.times[k + 1] - self.times[k];
                let (d0, d1) = (self.offsets[k], self.offsets[k + 1]);
                let (a0, a1) = (angle(k), angle(k + 1));
                TableAt {
                    offset: d0 + (d1 - d0) * f,
                    velocity: (d1 - d0) / dt,
                    angle: a0 + (a1 - a0) * f,
                    rate: (a1 - a0) / dt,
                }
            }
        }
    }

    /// The farthest the displacement got from its value at `t0`, and the
    /// largest turn from the angle at `t0`, over `t0..t1` (the rows between
    /// and the end: motion is linear between rows).
    pub fn travel(&self, t0: f64, t1: f64) -> (f64, f64) {
        let start = self.at(t0);
        let mut far: f64 = 0.0;
        let mut turn: f64 = 0.0;
        let mut look = |p: TableAt| {
            far = far.max((p.offset - start.offset).length());
            turn = turn.max((p.angle - start.angle).abs());
        };
        for (k, &s) in self.times.iter().enumerate() {
            if s > t0 && s < t1 {
                look(TableAt {
                    offset: self.offsets[k],
                    velocity: DVec3::ZERO,
                    angle: self.angles.as_ref().map_or(0.0, |a| a[k]),
                    rate: 0.0,
                });
            }
        }
        look(self.at(t1));
        (far, turn)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Result<MotionTable, String> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.csv");
        std::fs::write(&path, text).unwrap();
        MotionTable::read(&path, Vec3::Y, Vec3::ZERO)
    }

    #[test]
    fn a_table_is_linear_between_rows_and_held_beyond_them() {
        let m = table("t, y, angle\n0, 0, 0\n1, -0.5, 1\n3, -0.5, 3\n").unwrap();
        assert!(m.moves());
        let p = m.at(0.5);
        assert_eq!(p.offset, DVec3::new(0.0, -0.25, 0.0));
        assert_eq!(p.velocity, DVec3::new(0.0, -0.5, 0.0));
        assert_eq!((p.angle, p.rate), (0.5, 1.0));
        let p = m.at(2.0);
        assert_eq!(p.offset.y, -0.5);
        assert_eq!((p.angle, p.rate), (2.0, 1.0));
        // Held: before the first row and after the last.
        assert_eq!(m.at(-1.0).offset, DVec3::ZERO);
        assert_eq!(m.at(9.0).rate, 0.0);
        assert_eq!(m.at(9.0).angle, 3.0);
        // Travel over a span with a corner in it reaches the corner.
        let (far, turn) = m.travel(0.5, 2.0);
        assert!((far - 0.25).abs() < 1e-12 && (turn - 1.5).abs() < 1e-12);
    }

    #[test]
    fn bad_tables_name_the_file_and_the_line() {
        let e = table("t, y\n0, 0\n0, 1\n").unwrap_err();
        assert!(
            e.contains("line 3") && e.contains("times must increase"),
            "{e}"
        );
        let e = table("t, y\n0, 0\n1, up\n").unwrap_err();
        assert!(e.contains("line 3") && e.contains("not a number"), "{e}");
        let e = table("t, w\n0, 0\n1, 1\n").unwrap_err();
        assert!(e.contains("unknown column w"), "{e}");
        let e = table("y\n0\n1\n").unwrap_err();
        assert!(e.contains("no column t"), "{e}");
        let e = table("t, x\n0, 0\n").unwrap_err();
        assert!(e.contains("at least two rows"), "{e}");
        let e = table("t, x\n0, 0\n1, inf\n").unwrap_err();
        assert!(e.contains("finite"), "{e}");
        let e =
            MotionTable::read(Path::new("/nonexistent/m.csv"), Vec3::Y, Vec3::ZERO).unwrap_err();
        assert!(e.contains("cannot read the motion table"), "{e}");
    }
}
