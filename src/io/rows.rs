//! Particle columns as text rows, for the text formats (CSV, XYZ, LAMMPS
//! dumps): numbers written shortest-round-trip, fields quoted where text
//! needs it, rows formatted and parsed in parallel chunks (rayon), a
//! column's kind told from its values ([`ColumnBuilder`]).

use super::frame::{Attribute, Values, names};

/// Shortest text that reads back as the same `f64`: plain notation for
/// ordinary magnitudes, scientific beyond them (Rust's float formatting
/// is shortest-round-trip in both).
pub fn fmt_f64(x: f64) -> String {
    let mut s = String::new();
    push_f64(&mut s, x);
    s
}

/// Appends `x` as [`fmt_f64`] writes it, without allocating.
pub fn push_f64(s: &mut String, x: f64) {
    use std::fmt::Write;
    let a = x.abs();
    let _ = if a == 0.0 || (1e-5..1e16).contains(&a) {
        write!(s, "{x}")
    } else {
        write!(s, "{x:e}")
    };
}

/// A field white-space separated formats can hold: white space becomes
/// `_`, and an empty value `_`.
pub fn word(s: &str) -> String {
    let w: String = s
        .chars()
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect();
    if w.is_empty() { "_".into() } else { w }
}

/// Appends value `i` of `v` to a white-space separated row.
pub fn push_field(s: &mut String, v: &Values, i: usize) {
    use std::fmt::Write;
    match v {
        Values::Float(v) => push_f64(s, v[i]),
        Values::Int(v) => {
            let _ = write!(s, "{}", v[i]);
        }
        Values::Text(v) => s.push_str(&word(&v[i])),
    }
}

/// Formats rows `0..n` as text, chunks of rows in parallel (rayon): `row`
/// appends row `i`, newline included.
pub fn format_rows(n: usize, row: impl Fn(usize, &mut String) + Sync) -> Vec<u8> {
    use rayon::prelude::*;
    const CHUNK: usize = 8192;
    let parts: Vec<String> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut s = String::with_capacity(CHUNK * 64);
            for i in c * CHUNK..n.min((c + 1) * CHUNK) {
                row(i, &mut s);
            }
            s
        })
        .collect();
    let mut out = Vec::with_capacity(parts.iter().map(String::len).sum());
    for p in parts {
        out.extend_from_slice(p.as_bytes());
    }
    out
}

/// Parses text fields into a column. The kind follows the first value:
/// text if it is not a number, else integers, promoted to floats at the
/// first value that is not an integer (so a float column whose first
/// value happens to be `0` still reads). Positions, velocities and radii
/// are always floats.
#[derive(Debug)]
pub struct ColumnBuilder {
    pub name: String,
    pub values: Values,
}

impl ColumnBuilder {
    /// A column whose kind follows `first`, its first value.
    pub fn new(name: &str, first: &str, capacity: usize) -> Self {
        const COORDINATES: [&str; 9] = ["xu", "yu", "zu", "xs", "ys", "zs", "xsu", "ysu", "zsu"];
        let spatial = names::POSITION.contains(&name)
            || names::VELOCITY.contains(&name)
            || names::RADIUS_ALIASES.contains(&name)
            || COORDINATES.contains(&name)
            || name == names::DIAMETER;
        let values = if spatial {
            Values::Float(Vec::with_capacity(capacity))
        } else if first.parse::<i64>().is_ok() {
            Values::Int(Vec::with_capacity(capacity))
        } else if first.parse::<f64>().is_ok() {
            Values::Float(Vec::with_capacity(capacity))
        } else {
            Values::Text(Vec::with_capacity(capacity))
        };
        ColumnBuilder {
            name: name.into(),
            values,
        }
    }

    /// Appends one field; an error says what was expected.
    pub fn push(&mut self, field: &str) -> Result<(), String> {
        let not_number = || format!("column {} is {field:?}, not a number", self.name);
        match &mut self.values {
            Values::Float(v) => v.push(field.parse().map_err(|_| not_number())?),
            Values::Int(v) => match field.parse::<i64>() {
                Ok(x) => v.push(x),
                Err(_) => {
                    let x: f64 = field.parse().map_err(|_| not_number())?;
                    let mut f: Vec<f64> = v.iter().map(|i| *i as f64).collect();
                    f.push(x);
                    self.values = Values::Float(f);
                }
            },
            Values::Text(v) => v.push(field.to_string()),
        }
        Ok(())
    }

    /// An empty column of the same name and kind.
    pub fn empty_like(&self, capacity: usize) -> Self {
        ColumnBuilder {
            name: self.name.clone(),
            values: match &self.values {
                Values::Float(_) => Values::Float(Vec::with_capacity(capacity)),
                Values::Int(_) => Values::Int(Vec::with_capacity(capacity)),
                Values::Text(_) => Values::Text(Vec::with_capacity(capacity)),
            },
        }
    }

    /// Appends `other` (the same column, later rows), promoting integers to
    /// floats where one side holds floats.
    fn append(&mut self, other: ColumnBuilder) -> Result<(), String> {
        let a = std::mem::replace(&mut self.values, Values::Int(Vec::new()));
        self.values = match (a, other.values) {
            (Values::Float(mut x), Values::Float(y)) => {
                x.extend(y);
                Values::Float(x)
            }
            (Values::Int(mut x), Values::Int(y)) => {
                x.extend(y);
                Values::Int(x)
            }
            (Values::Float(mut x), Values::Int(y)) => {
                x.extend(y.into_iter().map(|v| v as f64));
                Values::Float(x)
            }
            (Values::Int(x), Values::Float(y)) => {
                let mut f: Vec<f64> = x.into_iter().map(|v| v as f64).collect();
                f.extend(y);
                Values::Float(f)
            }
            (Values::Text(mut x), Values::Text(y)) => {
                x.extend(y);
                Values::Text(x)
            }
            _ => return Err(format!("column {} mixes text and numbers", self.name)),
        };
        Ok(())
    }

    pub fn finish(self) -> Attribute {
        Attribute {
            name: self.name,
            values: self.values,
        }
    }
}

/// Lines per chunk [`parse_rows`] hands to one thread.
const ROWS_PER_CHUNK: usize = 16_384;

/// Parses a block of whole text lines (`\n`-terminated, the last one may
/// not be) into columns, chunks of lines in parallel (rayon). `template`
/// holds one empty column per field, of the kind each starts as; `row`
/// puts one line's fields into the columns or says what is wrong. An error
/// comes back with its line number (`first_line` is the block's first).
pub fn parse_rows<F>(
    block: &[u8],
    first_line: u64,
    template: &[ColumnBuilder],
    row: F,
) -> Result<Vec<ColumnBuilder>, (u64, String)>
where
    F: Fn(&str, &mut [ColumnBuilder]) -> Result<(), String> + Sync,
{
    use rayon::prelude::*;
    // Chunk boundaries: (first byte, end byte, first line number).
    let mut chunks = Vec::new();
    let (mut start, mut lines, mut chunk_line) = (0usize, 0usize, first_line);
    for i in memchr::memchr_iter(b'\n', block) {
        lines += 1;
        if lines % ROWS_PER_CHUNK == 0 {
            chunks.push((start, i + 1, chunk_line));
            start = i + 1;
            chunk_line = first_line + lines as u64;
        }
    }
    if start < block.len() {
        chunks.push((start, block.len(), chunk_line));
    }
    let parts: Vec<Result<Vec<ColumnBuilder>, (u64, String)>> = chunks
        .par_iter()
        .map(|&(a, b, line0)| {
            let mut cols: Vec<ColumnBuilder> = template
                .iter()
                .map(|t| t.empty_like(ROWS_PER_CHUNK))
                .collect();
            let body = &block[a..b];
            let body = body.strip_suffix(b"\n").unwrap_or(body);
            for (k, raw) in body.split(|c| *c == b'\n').enumerate() {
                let line_no = line0 + k as u64;
                let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
                let text = std::str::from_utf8(raw).map_err(|_| {
                    (
                        line_no,
                        "not text (invalid UTF-8): is this a binary file, or the wrong --format?"
                            .to_string(),
                    )
                })?;
                row(text, &mut cols).map_err(|m| (line_no, m))?;
            }
            Ok(cols)
        })
        .collect();
    let mut out: Vec<ColumnBuilder> = template.iter().map(|t| t.empty_like(0)).collect();
    for part in parts {
        for (o, c) in out.iter_mut().zip(part?) {
            o.append(c).map_err(|m| (first_line, m))?;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_parse_in_chunks_and_promote_across_them() {
        let n = ROWS_PER_CHUNK * 2 + 7;
        let text: String = (0..n)
            .map(|i| {
                if i == n - 1 {
                    format!("{i} 0.5\n")
                } else {
                    format!("{i} {}\n", i % 3)
                }
            })
            .collect();
        let template = [
            ColumnBuilder::new("id", "0", 0),
            ColumnBuilder::new("q", "0", 0),
        ];
        let row = |line: &str, cols: &mut [ColumnBuilder]| {
            for (c, f) in cols.iter_mut().zip(line.split_ascii_whitespace()) {
                c.push(f)?;
            }
            Ok(())
        };
        let cols = parse_rows(text.as_bytes(), 1, &template, row).unwrap();
        assert_eq!(cols[0].values, Values::Int((0..n as i64).collect()));
        let Values::Float(q) = &cols[1].values else {
            panic!("q should be promoted to floats");
        };
        assert_eq!(q.len(), n);
        assert_eq!((q[4], q[n - 1]), (1.0, 0.5));
        let bad = text.replacen(&format!("\n{} ", ROWS_PER_CHUNK + 3), "\nx ", 1);
        let e = parse_rows(bad.as_bytes(), 1, &template, row).unwrap_err();
        assert_eq!(e.0, ROWS_PER_CHUNK as u64 + 4, "{e:?}");
    }
}
