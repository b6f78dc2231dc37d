//! LAMMPS text dumps (`dump custom` / `dump atom`), hand-written: there is
//! no maintained Rust crate for them.
//!
//! ```text
//! ITEM: TIMESTEP
//! 100
//! ITEM: NUMBER OF ATOMS
//! 2
//! ITEM: BOX BOUNDS pp pp pp          (or "xy xz yz pp pp pp", or "abc origin pp pp pp")
//! 0 10
//! 0 10
//! 0 10
//! ITEM: ATOMS id type x y z radius vx vy vz c_ke
//! 1 1 0.5 0.5 0.5 0.1 0 0 0 0
//! ...
//! ```
//!
//! Any column order; coordinates from `x y z`, else scaled `xs ys zs`
//! (mapped through the box), else unwrapped `xu yu zu`, else `xsu ysu zsu`
//! (so a periodic system stays in its box where the dump allows); the
//! radius from `radius` or half a `diameter`; every other column kept as
//! an attribute. Frames may also carry `ITEM: TIME` and `ITEM: UNITS`.

use std::io::BufRead;
use std::path::Path;

use super::frame::{
    Attribute, ColumnBuilder, Frame, SimBox, Values, fmt_f64, format_rows, parse_rows, push_field,
    word,
};
use super::text::{Lines, Scan, fields, parse_error, truncated as truncated_msg};
use crate::Error;

/// What a frame's header says.
struct Header {
    timestep: Option<i64>,
    time: Option<f64>,
    count: u64,
    bbox: Option<SimBox>,
    columns: Vec<String>,
}

/// Reads a frame's header; `Ok(Err(scan))` when the input ends first.
fn header<R: BufRead>(
    lines: &mut Lines<R>,
    path: &Path,
    frame: usize,
) -> Result<Result<Header, Scan>, Error> {
    let start = lines.line + 1;
    let err = |line: u64, msg: &str| parse_error(path, Some(frame), Some(line), msg);
    let mut h = Header {
        timestep: None,
        time: None,
        count: 0,
        bbox: None,
        columns: Vec::new(),
    };
    let mut have_count = false;
    // Skip blank lines before the frame; the end of input there is the end.
    let first = loop {
        match lines.next_line().map_err(|e| e.at(path, Some(frame)))? {
            None => return Ok(Err(Scan::End)),
            Some((_, l)) if l.trim().is_empty() => continue,
            Some((_, l)) => break l.trim().to_string(),
        }
    };
    let mut item = first;
    loop {
        let line_no = lines.line;
        let Some(rest) = item.strip_prefix("ITEM:") else {
            return Err(err(
                line_no,
                &format!("expected an `ITEM:` line (a LAMMPS dump frame header), found {item:?}"),
            ));
        };
        let rest = rest.trim();
        let value_line = |lines: &mut Lines<R>| -> Result<Option<String>, Error> {
            lines
                .next_line()
                .map(|l| l.map(|(_, s)| s.trim().to_string()))
                .map_err(|e| e.at(path, Some(frame)))
        };
        macro_rules! need {
            ($what:expr) => {
                match value_line(lines)? {
                    Some(v) => v,
                    None => {
                        return Ok(Err(Scan::Truncated(truncated_msg(
                            path, frame, start, $what,
                        ))));
                    }
                }
            };
        }
        if rest == "TIMESTEP" {
            let v = need!("the file ends inside its header");
            h.timestep = Some(
                v.parse()
                    .map_err(|_| err(lines.line, &format!("TIMESTEP is {v:?}, not an integer")))?,
            );
        } else if rest == "TIME" {
            let v = need!("the file ends inside its header");
            h.time = Some(
                v.parse()
                    .map_err(|_| err(lines.line, &format!("TIME is {v:?}, not a number")))?,
            );
        } else if rest == "NUMBER OF ATOMS" {
            let v = need!("the file ends inside its header");
            h.count = v.parse().map_err(|_| {
                err(
                    lines.line,
                    &format!("NUMBER OF ATOMS is {v:?}, not a non-negative integer"),
                )
            })?;
            have_count = true;
        } else if let Some(flags) = rest.strip_prefix("BOX BOUNDS") {
            let flags: Vec<&str> = fields(flags).collect();
            let general = flags.first() == Some(&"abc");
            let tilted = flags.first() == Some(&"xy");
            let pbc_flags: Vec<&str> = flags
                .iter()
                .copied()
                .filter(|f| !["xy", "xz", "yz", "abc", "origin"].contains(f))
                .collect();
            let mut pbc = [false; 3];
            for (d, f) in pbc_flags.iter().take(3).enumerate() {
                pbc[d] = f.starts_with('p');
            }
            let want = if general || tilted { 3 } else { 2 };
            let want = if general { 4 } else { want };
            let mut rows = [[0f64; 4]; 3];
            for row in &mut rows {
                let v = need!("the file ends inside its BOX BOUNDS");
                let nums: Vec<f64> = fields(&v)
                    .map(|f| f.parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| {
                        err(lines.line, &format!("BOX BOUNDS line {v:?} is not numbers"))
                    })?;
                if nums.len() < want {
                    return Err(err(
                        lines.line,
                        &format!(
                            "BOX BOUNDS line {v:?} has {} numbers, expected {want}",
                            nums.len()
                        ),
                    ));
                }
                row[..want].copy_from_slice(&nums[..want]);
            }
            h.bbox = Some(if general {
                SimBox {
                    origin: [rows[0][3], rows[1][3], rows[2][3]],
                    cell: rows.map(|r| [r[0], r[1], r[2]]),
                    pbc,
                }
            } else if tilted {
                let (xy, xz, yz) = (rows[0][2], rows[1][2], rows[2][2]);
                let xlo = rows[0][0] - 0f64.min(xy).min(xz).min(xy + xz);
                let xhi = rows[0][1] - 0f64.max(xy).max(xz).max(xy + xz);
                let ylo = rows[1][0] - 0f64.min(yz);
                let yhi = rows[1][1] - 0f64.max(yz);
                let (zlo, zhi) = (rows[2][0], rows[2][1]);
                SimBox {
                    origin: [xlo, ylo, zlo],
                    cell: [
                        [xhi - xlo, 0.0, 0.0],
                        [xy, yhi - ylo, 0.0],
                        [xz, yz, zhi - zlo],
                    ],
                    pbc,
                }
            } else {
                SimBox::orthogonal(
                    [rows[0][0], rows[1][0], rows[2][0]],
                    [rows[0][1], rows[1][1], rows[2][1]],
                    pbc,
                )
            });
        } else if let Some(cols) = rest.strip_prefix("ATOMS") {
            h.columns = fields(cols).map(String::from).collect();
            if !have_count {
                return Err(err(
                    lines.line,
                    "ITEM: ATOMS before ITEM: NUMBER OF ATOMS: the header needs the atom count",
                ));
            }
            if h.columns.is_empty() && h.count > 0 {
                return Err(err(
                    lines.line,
                    "ITEM: ATOMS names no columns (expected e.g. `ITEM: ATOMS id type x y z`)",
                ));
            }
            return Ok(Ok(h));
        } else {
            // An item jostle does not use (UNITS, say): skip its lines.
            loop {
                let v = need!("the file ends inside its header");
                if v.starts_with("ITEM:") {
                    item = v;
                    break;
                }
            }
            continue;
        }
        item = need!("the file ends inside its header");
    }
}

/// Reads past one frame without parsing its atoms (for the index).
pub fn skip_frame<R: BufRead>(
    lines: &mut Lines<R>,
    path: &Path,
    frame: usize,
) -> Result<Scan, Error> {
    let start = lines.line + 1;
    let h = match header(lines, path, frame)? {
        Ok(h) => h,
        Err(scan) => return Ok(scan),
    };
    let got = lines
        .skip_lines(h.count)
        .map_err(|e| e.at(path, Some(frame)))?;
    if got < h.count {
        return Ok(Scan::Truncated(truncated_msg(
            path,
            frame,
            start,
            &format!(
                "NUMBER OF ATOMS is {} but the file ends after {got}",
                h.count
            ),
        )));
    }
    Ok(Scan::Frame)
}

/// Reads one frame. `budget` is how many bytes are left in the file: an
/// atom count the file cannot hold is refused before anything is
/// allocated for it.
pub fn read_frame<R: BufRead>(
    lines: &mut Lines<R>,
    path: &Path,
    frame: usize,
    budget: u64,
) -> Result<Frame, Error> {
    let start = lines.line + 1;
    let h = match header(lines, path, frame)? {
        Ok(h) => h,
        Err(Scan::Truncated(msg)) => return Err(Error::invalid(msg)),
        Err(_) => {
            return Err(parse_error(
                path,
                Some(frame),
                Some(start),
                "no frame here (end of file)",
            ));
        }
    };
    let ncols = h.columns.len() as u64;
    if h.count.saturating_mul(2 * ncols) > budget {
        return Err(Error::invalid(truncated_msg(
            path,
            frame,
            start,
            &format!(
                "NUMBER OF ATOMS is {} but only {budget} bytes remain, too few for that many \
                 lines of {ncols} columns",
                h.count
            ),
        )));
    }
    let n = h.count;
    let first_atom_line = lines.line + 1;
    let (block, got) = lines.take_lines(n).map_err(|e| e.at(path, Some(frame)))?;
    if got < n {
        return Err(Error::invalid(truncated_msg(
            path,
            frame,
            start,
            &format!("NUMBER OF ATOMS is {n} but the file ends after {got}"),
        )));
    }
    // Each column's kind follows its value on the first atom line.
    let first = block
        .split(|c| *c == b'\n')
        .next()
        .map(|l| String::from_utf8_lossy(l).into_owned())
        .unwrap_or_default();
    let mut template: Vec<ColumnBuilder> = h
        .columns
        .iter()
        .map(|c| ColumnBuilder::new(c, "0", 0))
        .collect();
    for (k, f) in fields(&first).enumerate().take(template.len()) {
        template[k] = ColumnBuilder::new(&h.columns[k], f, 0);
    }
    let ncols = h.columns.len();
    let expected = format!("{ncols} values ({})", h.columns.join(" "));
    let row = |line: &str, cols: &mut [ColumnBuilder]| -> Result<(), String> {
        if line.starts_with("ITEM:") {
            return Err(format!(
                "found {line:?} where an atom line was expected: NUMBER OF ATOMS says {n}, more \
                 than the frame has, so the atom count is wrong"
            ));
        }
        let mut k = 0;
        for f in fields(line) {
            if k < ncols {
                cols[k].push(f)?;
            }
            k += 1;
        }
        if k != ncols {
            return Err(format!("expected {expected}, found {k}"));
        }
        Ok(())
    };
    let columns: Vec<Attribute> = parse_rows(&block, first_atom_line, &template, row)
        .map_err(|(line, m)| parse_error(path, Some(frame), Some(line), &m))?
        .into_iter()
        .map(ColumnBuilder::finish)
        .collect();
    let columns = choose_coordinates(columns, h.bbox.as_ref())
        .map_err(|m| parse_error(path, Some(frame), Some(start), &m))?;
    let mut f = Frame::from_columns(columns)
        .map_err(|m| parse_error(path, Some(frame), Some(start), &m))?;
    f.timestep = h.timestep;
    f.time = h.time;
    f.bbox = h.bbox;
    f.validate(&format!("{}: frame {frame}", path.display()))?;
    Ok(f)
}

/// Renames the coordinate columns the frame takes its positions from to
/// `x y z`: plain, else scaled (mapped through the box), else unwrapped,
/// else scaled unwrapped. The others stay as attributes.
fn choose_coordinates(
    mut columns: Vec<Attribute>,
    bbox: Option<&SimBox>,
) -> Result<Vec<Attribute>, String> {
    let find = |cols: &[Attribute], n: &str| cols.iter().position(|c| c.name == n);
    let sets: [([&str; 3], bool); 4] = [
        (["x", "y", "z"], false),
        (["xs", "ys", "zs"], true),
        (["xu", "yu", "zu"], false),
        (["xsu", "ysu", "zsu"], true),
    ];
    for (set, scaled) in sets {
        let Some(idx) = set
            .iter()
            .map(|n| find(&columns, n))
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        if set[0] == "x" {
            return Ok(columns);
        }
        if !scaled {
            for (d, k) in idx.into_iter().enumerate() {
                columns[k].name = ["x", "y", "z"][d].into();
            }
            return Ok(columns);
        }
        let get = |k: usize| -> Result<Vec<f64>, String> {
            match &columns[k].values {
                Values::Float(v) => Ok(v.clone()),
                Values::Int(v) => Ok(v.iter().map(|x| *x as f64).collect()),
                Values::Text(_) => Err(format!("column {} is not numeric", columns[k].name)),
            }
        };
        let mut xyz = [get(idx[0])?, get(idx[1])?, get(idx[2])?];
        let b = bbox.ok_or("scaled coordinates (xs ys zs) need a BOX BOUNDS item")?;
        for i in 0..xyz[0].len() {
            let s = [xyz[0][i], xyz[1][i], xyz[2][i]];
            for (d, column) in xyz.iter_mut().enumerate() {
                column[i] =
                    b.origin[d] + s[0] * b.cell[0][d] + s[1] * b.cell[1][d] + s[2] * b.cell[2][d];
            }
        }
        let mut remove = idx;
        remove.sort_unstable();
        for k in remove.into_iter().rev() {
            columns.remove(k);
        }
        for (d, v) in xyz.into_iter().enumerate() {
            columns.push(Attribute {
                name: ["x", "y", "z"][d].into(),
                values: Values::Float(v),
            });
        }
        return Ok(columns);
    }
    Ok(columns)
}

/// Appends one frame in dump format to `out`. Frames without `id` and
/// `type` get 1…N and 1; frames without a box get their spheres' bounds;
/// `index` is the timestep used when the frame has none. With `time`, a
/// frame that has a time starts with `ITEM: TIME`, where LAMMPS puts it
/// under `dump_modify time yes`; off by default
/// ([`WriteOptions::dump_time`](super::WriteOptions::dump_time)) because
/// MDAnalysis cannot read dumps with that item.
pub fn write_frame(
    frame: &Frame,
    index: usize,
    time: bool,
    out: &mut Vec<u8>,
) -> Result<(), Error> {
    write_frame_as(frame, index, time, frame.len(), None, out)
}

/// [`write_frame`] with the header of a larger frame: `count` atoms in
/// `bounds` (the data's own bounds when `None`), of which `frame` holds
/// the first rows (a run over several processes writes one frame so).
pub fn write_frame_as(
    frame: &Frame,
    index: usize,
    time: bool,
    count: usize,
    bounds: Option<SimBox>,
    out: &mut Vec<u8>,
) -> Result<(), Error> {
    use std::fmt::Write;
    let n = frame.len();
    // id and type lead, as LAMMPS writes them; made up when missing.
    let mut cols: Vec<Attribute> = frame
        .to_columns()
        .into_iter()
        .filter(|c| c.name != "id" && c.name != "type")
        .collect();
    let lead = |name: &str, made: Values| Attribute {
        name: name.into(),
        values: frame.attribute(name).cloned().unwrap_or(made),
    };
    cols.insert(0, lead("type", Values::Int(vec![1; n])));
    cols.insert(0, lead("id", Values::Int((1..=n as i64).collect())));
    let mut s = String::with_capacity(1024);
    if let Some(t) = frame.time.filter(|_| time) {
        let _ = writeln!(s, "ITEM: TIME\n{}", fmt_f64(t));
    }
    let b = bounds.unwrap_or_else(|| frame.box_or_bounds());
    let pbc: Vec<&str> = b.pbc.iter().map(|p| if *p { "pp" } else { "ff" }).collect();
    let _ = writeln!(
        s,
        "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{count}",
        frame.timestep.unwrap_or(index as i64)
    );
    let o = b.origin;
    let c = b.cell;
    if b.is_orthogonal() {
        let _ = writeln!(s, "ITEM: BOX BOUNDS {}", pbc.join(" "));
        for d in 0..3 {
            let _ = writeln!(s, "{} {}", fmt_f64(o[d]), fmt_f64(o[d] + c[d][d]));
        }
    } else if b.is_lammps_form() {
        let (xy, xz, yz) = (c[1][0], c[2][0], c[2][1]);
        let (xlo, xhi) = (o[0], o[0] + c[0][0]);
        let (ylo, yhi) = (o[1], o[1] + c[1][1]);
        let (zlo, zhi) = (o[2], o[2] + c[2][2]);
        let _ = writeln!(s, "ITEM: BOX BOUNDS xy xz yz {}", pbc.join(" "));
        let rows = [
            (
                xlo + 0f64.min(xy).min(xz).min(xy + xz),
                xhi + 0f64.max(xy).max(xz).max(xy + xz),
                xy,
            ),
            (ylo + 0f64.min(yz), yhi + 0f64.max(yz), xz),
            (zlo, zhi, yz),
        ];
        for (lo, hi, t) in rows {
            let _ = writeln!(s, "{} {} {}", fmt_f64(lo), fmt_f64(hi), fmt_f64(t));
        }
    } else {
        let _ = writeln!(s, "ITEM: BOX BOUNDS abc origin {}", pbc.join(" "));
        for d in 0..3 {
            let _ = writeln!(
                s,
                "{} {} {} {}",
                fmt_f64(c[d][0]),
                fmt_f64(c[d][1]),
                fmt_f64(c[d][2]),
                fmt_f64(o[d])
            );
        }
    }
    let names: Vec<String> = cols.iter().map(|c| word(&c.name)).collect();
    let _ = writeln!(s, "ITEM: ATOMS {}", names.join(" "));
    out.extend_from_slice(s.as_bytes());
    let rows = format_rows(n, |i, s| {
        for (k, col) in cols.iter().enumerate() {
            if k > 0 {
                s.push(' ');
            }
            push_field(s, &col.values, i);
        }
        s.push('\n');
    });
    out.extend_from_slice(&rows);
    Ok(())
}
