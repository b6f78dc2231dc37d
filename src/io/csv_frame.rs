//! CSV with a header row (the `csv` crate): `x`, `y`, `z` required;
//! `radius` (or `r`), `vx vy vz` and any other columns optional. Lines
//! starting with `#` are comments. One frame per file.

use std::path::Path;

use super::frame::{Attribute, ColumnBuilder, Frame, Values, fmt_f64};
use super::text::{io_error, parse_error};
use crate::Error;

/// Reads a CSV frame from `path`.
pub fn read(path: &Path) -> Result<Frame, Error> {
    let file = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    read_from(path, std::io::BufReader::with_capacity(1 << 20, file))
}

/// Reads a CSV frame from `input` (`path` names it in errors).
pub fn read_from(path: &Path, input: impl std::io::Read) -> Result<Frame, Error> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(input);
    let csv_err = |e: csv::Error| {
        let line = e.position().map(|p| p.line());
        match e.kind() {
            csv::ErrorKind::Io(_) => parse_error(path, None, line, &e.to_string()),
            csv::ErrorKind::UnequalLengths {
                expected_len, len, ..
            } => parse_error(
                path,
                None,
                line,
                &format!("{len} values, but the header has {expected_len} columns"),
            ),
            _ => parse_error(path, None, line, &format!("not CSV text: {e}")),
        }
    };
    let headers: Vec<String> = reader
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(String::from)
        .collect();
    if headers.is_empty() || headers.iter().all(|h| h.is_empty()) {
        return Err(parse_error(
            path,
            None,
            Some(1),
            "no header row (expected e.g. x,y,z,radius)",
        ));
    }
    for (k, h) in headers.iter().enumerate() {
        if headers[..k].contains(h) {
            return Err(parse_error(
                path,
                None,
                Some(1),
                &format!("column {h:?} appears twice"),
            ));
        }
    }
    let mut builders: Vec<Option<ColumnBuilder>> = (0..headers.len()).map(|_| None).collect();
    let mut record = csv::StringRecord::new();
    while reader.read_record(&mut record).map_err(csv_err)? {
        let line = record.position().map(|p| p.line());
        for (k, field) in record.iter().enumerate() {
            let b = builders[k].get_or_insert_with(|| ColumnBuilder::new(&headers[k], field, 0));
            b.push(field)
                .map_err(|m| parse_error(path, None, line, &m))?;
        }
    }
    let columns: Vec<Attribute> = builders
        .into_iter()
        .zip(&headers)
        .map(|(b, name)| match b {
            Some(b) => b.finish(),
            None => Attribute {
                name: name.clone(),
                values: Values::Float(Vec::new()),
            },
        })
        .collect();
    let f = Frame::from_columns(columns).map_err(|m| parse_error(path, None, Some(1), &m))?;
    f.validate(&path.display().to_string())?;
    Ok(f)
}

/// Writes `frame` as CSV into `out`, columns as [`Frame::to_columns`]
/// orders them. The box and timestep are not kept (CSV has no place for
/// them).
pub fn write(frame: &Frame, out: impl std::io::Write) -> Result<(), std::io::Error> {
    let cols = frame.to_columns();
    let mut w = csv::Writer::from_writer(out);
    w.write_record(cols.iter().map(|c| c.name.as_str()))?;
    let mut row: Vec<String> = vec![String::new(); cols.len()];
    for i in 0..frame.len() {
        for (k, c) in cols.iter().enumerate() {
            row[k] = match &c.values {
                Values::Float(v) => fmt_f64(v[i]),
                v => v.text(i),
            };
        }
        w.write_record(&row)?;
    }
    w.flush()?;
    Ok(())
}
