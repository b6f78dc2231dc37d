//! XYZ and extended XYZ, hand-written (the Rust crates for it are
//! bindings to C or unmaintained).
//!
//! ```text
//! 2
//! Lattice="10 0 0 0 10 0 0 0 10" Properties=species:S:1:pos:R:3:radius:R:1:vel:R:3 Time=0.5 pbc="T T T"
//! Ar 0.5 0.5 0.5 0.1 0 0 0
//! Ar 1.5 0.5 0.5 0.1 0 0 0
//! ```
//!
//! A comment line without `Properties=` is plain XYZ: `species x y z`,
//! then any further columns as `col5`, `col6`, …. Multi-component
//! properties (`force:R:3`) become attributes `force[1]`, `force[2]`,
//! `force[3]`, and are grouped back when written.

use std::io::BufRead;
use std::path::Path;

use super::frame::{
    Attribute, ColumnBuilder, Frame, SimBox, Values, fmt_f64, format_rows, parse_rows, push_field,
    word,
};
use super::text::{Lines, Scan, fields, parse_error, truncated as truncated_msg};
use crate::Error;

/// Splits an extended XYZ comment line into `key=value` pairs; values may
/// be bare, `"quoted"` (with `\"` escapes) or `{braced}`. A bare key is a
/// flag (value `T`).
pub fn comment_pairs(line: &str) -> Result<Vec<(String, String)>, String> {
    let mut out = Vec::new();
    let mut chars = line.chars().peekable();
    loop {
        while chars.peek().is_some_and(|c| c.is_whitespace()) {
            chars.next();
        }
        if chars.peek().is_none() {
            return Ok(out);
        }
        let mut key = String::new();
        while let Some(&c) = chars.peek() {
            if c == '=' || c.is_whitespace() {
                break;
            }
            key.push(c);
            chars.next();
        }
        while chars.peek().is_some_and(|c| c.is_whitespace()) {
            chars.next();
        }
        if chars.peek() != Some(&'=') {
            out.push((key, "T".into()));
            continue;
        }
        chars.next();
        while chars.peek().is_some_and(|c| c.is_whitespace()) {
            chars.next();
        }
        let mut value = String::new();
        match chars.peek() {
            Some('"') => {
                chars.next();
                loop {
                    match chars.next() {
                        None => return Err(format!("unterminated quote in the value of {key}")),
                        Some('\\') => {
                            if let Some(c) = chars.next() {
                                value.push(c);
                            }
                        }
                        Some('"') => break,
                        Some(c) => value.push(c),
                    }
                }
            }
            Some('{') => {
                chars.next();
                loop {
                    match chars.next() {
                        None => return Err(format!("unterminated brace in the value of {key}")),
                        Some('}') => break,
                        Some(c) => value.push(c),
                    }
                }
            }
            _ => {
                while let Some(&c) = chars.peek() {
                    if c.is_whitespace() {
                        break;
                    }
                    value.push(c);
                    chars.next();
                }
            }
        }
        out.push((key, value));
    }
}

/// One entry of `Properties=`: name, type letter, component count.
#[derive(Clone, Debug, PartialEq)]
pub struct Property {
    pub name: String,
    pub kind: char,
    pub width: usize,
}

/// Parses `species:S:1:pos:R:3:...`.
pub fn parse_properties(s: &str) -> Result<Vec<Property>, String> {
    let parts: Vec<&str> = s.split(':').collect();
    if !parts.len().is_multiple_of(3) || parts.is_empty() {
        return Err(format!(
            "Properties={s:?} is not name:type:count triples (e.g. species:S:1:pos:R:3)"
        ));
    }
    parts
        .chunks(3)
        .map(|c| {
            let kind = match c[1] {
                "S" | "R" | "I" | "L" => c[1].chars().next().expect("one letter"),
                t => {
                    return Err(format!(
                        "property {} has type {t:?}: expected S, R, I or L",
                        c[0]
                    ));
                }
            };
            let width: usize = c[2]
                .parse()
                .ok()
                .filter(|w| (1..=64).contains(w))
                .ok_or_else(|| format!("property {} has count {:?}: expected 1…64", c[0], c[2]))?;
            Ok(Property {
                name: c[0].to_string(),
                kind,
                width,
            })
        })
        .collect()
}

/// The columns a property spreads over, as jostle names them.
fn column_names(p: &Property) -> Vec<String> {
    let canonical = match (p.name.as_str(), p.width) {
        ("pos" | "positions", 3) => Some(["x", "y", "z"]),
        ("vel" | "velo" | "velocities", 3) => Some(["vx", "vy", "vz"]),
        _ => None,
    };
    if let Some(c) = canonical {
        return c.map(String::from).to_vec();
    }
    let name = match p.name.as_str() {
        "radii" => "radius",
        n => n,
    };
    if p.width == 1 {
        vec![name.to_string()]
    } else {
        (1..=p.width).map(|k| format!("{name}[{k}]")).collect()
    }
}

/// Reads the count line; `Ok(None)` at the end of input (blank lines only).
fn count_line<R: BufRead>(
    lines: &mut Lines<R>,
    path: &Path,
    frame: usize,
) -> Result<Option<u64>, Error> {
    loop {
        let Some((line_no, l)) = lines.next_line().map_err(|e| e.at(path, Some(frame)))? else {
            return Ok(None);
        };
        let t = l.trim();
        if t.is_empty() {
            continue;
        }
        return t.parse().map(Some).map_err(|_| {
            parse_error(
                path,
                Some(frame),
                Some(line_no),
                &format!(
                    "expected the atom count (the first line of an XYZ frame), found {:?}",
                    t.chars().take(80).collect::<String>()
                ),
            )
        });
    }
}

/// Reads past one frame (for the index).
pub fn skip_frame<R: BufRead>(
    lines: &mut Lines<R>,
    path: &Path,
    frame: usize,
) -> Result<Scan, Error> {
    let Some(n) = count_line(lines, path, frame)? else {
        return Ok(Scan::End);
    };
    let start = lines.line;
    let got = lines
        .skip_lines(n + 1)
        .map_err(|e| e.at(path, Some(frame)))?;
    if got < n + 1 {
        return Ok(Scan::Truncated(truncated_msg(
            path,
            frame,
            start,
            &format!(
                "its count line says {n} atoms but the file ends after {}",
                got.saturating_sub(1)
            ),
        )));
    }
    Ok(Scan::Frame)
}

/// Reads one frame; `budget` is the bytes left in the file (an atom count
/// it cannot hold is refused before allocating).
pub fn read_frame<R: BufRead>(
    lines: &mut Lines<R>,
    path: &Path,
    frame: usize,
    budget: u64,
) -> Result<Frame, Error> {
    let Some(count) = count_line(lines, path, frame)? else {
        return Err(parse_error(
            path,
            Some(frame),
            Some(lines.line),
            "no frame here (end of file)",
        ));
    };
    let start = lines.line;
    if count.saturating_mul(8) > budget {
        return Err(Error::invalid(truncated_msg(
            path,
            frame,
            start,
            &format!("its count line says {count} atoms but only {budget} bytes remain"),
        )));
    }
    let n = count as usize;
    let err = |line: u64, msg: &str| parse_error(path, Some(frame), Some(line), msg);
    let comment = lines
        .next_line()
        .map_err(|e| e.at(path, Some(frame)))?
        .ok_or_else(|| {
            Error::invalid(truncated_msg(
                path,
                frame,
                start,
                "the file ends before its comment line",
            ))
        })?
        .1
        .to_string();
    let comment_line = lines.line;
    // A plain XYZ comment is free text; an extended one must parse.
    let pairs = match comment_pairs(&comment) {
        Ok(p) => p,
        Err(m) if comment.contains("Properties=") => {
            return Err(err(
                comment_line,
                &format!("extended XYZ comment line: {m}"),
            ));
        }
        Err(_) => Vec::new(),
    };
    let get = |k: &str| {
        pairs
            .iter()
            .find(|(key, _)| key.eq_ignore_ascii_case(k))
            .map(|(_, v)| v.as_str())
    };
    let extended = get("Properties").is_some();
    let props = match get("Properties") {
        Some(p) => parse_properties(p).map_err(|m| err(comment_line, &m))?,
        None => vec![
            Property {
                name: "species".into(),
                kind: 'S',
                width: 1,
            },
            Property {
                name: "pos".into(),
                kind: 'R',
                width: 3,
            },
        ],
    };
    let names: Vec<(String, char)> = props
        .iter()
        .flat_map(|p| column_names(p).into_iter().map(move |n| (n, p.kind)))
        .collect();
    let mut template: Vec<ColumnBuilder> = names
        .iter()
        .map(|(name, kind)| ColumnBuilder {
            name: name.clone(),
            values: match kind {
                'S' => Values::Text(Vec::new()),
                'I' | 'L' => Values::Int(Vec::new()),
                _ => Values::Float(Vec::new()),
            },
        })
        .collect();
    let declared = template.len();
    let first_atom_line = lines.line + 1;
    let (block, got) = lines
        .take_lines(count)
        .map_err(|e| e.at(path, Some(frame)))?;
    if got < count {
        return Err(Error::invalid(truncated_msg(
            path,
            frame,
            start,
            &format!("its count line says {n} atoms but the file ends after {got}"),
        )));
    }
    // Plain XYZ: columns past `species x y z` are named by position, their
    // kind set by the first atom line.
    if !extended {
        let first = block
            .split(|c| *c == b'\n')
            .next()
            .map(|l| String::from_utf8_lossy(l).into_owned())
            .unwrap_or_default();
        for (k, f) in fields(&first).enumerate().skip(declared) {
            template.push(ColumnBuilder::new(&format!("col{}", k + 1), f, 0));
        }
    }
    let logical: Vec<bool> = names.iter().map(|(_, kind)| *kind == 'L').collect();
    let all_names = template
        .iter()
        .map(|b| b.name.as_str())
        .collect::<Vec<_>>()
        .join(" ");
    let ncols = template.len();
    let row = |line: &str, cols: &mut [ColumnBuilder]| -> Result<(), String> {
        let mut k = 0;
        for f in fields(line) {
            if k >= ncols {
                return Err(if extended {
                    format!("more values than Properties= declares ({ncols} columns)")
                } else {
                    format!("more than the {ncols} columns of the frame's first atom line")
                });
            }
            if logical.get(k) == Some(&true) {
                let v = match f {
                    "T" | "True" | "true" | "1" => 1,
                    "F" | "False" | "false" | "0" => 0,
                    _ => return Err(format!("column {} is {f:?}, not T or F", cols[k].name)),
                };
                if let Values::Int(vals) = &mut cols[k].values {
                    vals.push(v);
                }
            } else {
                cols[k].push(f)?;
            }
            k += 1;
        }
        if k < ncols {
            return Err(format!("expected {ncols} values ({all_names}), found {k}"));
        }
        Ok(())
    };
    let columns: Vec<Attribute> = parse_rows(&block, first_atom_line, &template, row)
        .map_err(|(line, m)| err(line, &m))?
        .into_iter()
        .map(ColumnBuilder::finish)
        .collect();
    let mut f = Frame::from_columns(columns).map_err(|m| err(comment_line, &m))?;
    if let Some(l) = get("Lattice") {
        let v: Vec<f64> = fields(l)
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|_| err(comment_line, &format!("Lattice={l:?} is not numbers")))?;
        if v.len() != 9 {
            return Err(err(
                comment_line,
                &format!(
                    "Lattice has {} numbers, expected 9 (three cell vectors)",
                    v.len()
                ),
            ));
        }
        let origin = match get("Origin") {
            Some(o) => {
                let o: Vec<f64> = fields(o)
                    .map(str::parse)
                    .collect::<Result<_, _>>()
                    .map_err(|_| err(comment_line, &format!("Origin={o:?} is not numbers")))?;
                <[f64; 3]>::try_from(o.as_slice())
                    .map_err(|_| err(comment_line, "Origin needs three numbers"))?
            }
            None => [0.0; 3],
        };
        let mut pbc = [true; 3];
        if let Some(p) = get("pbc") {
            let flags: Vec<bool> = fields(p)
                .map(|t| matches!(t, "T" | "True" | "true" | "1"))
                .collect();
            if flags.len() == 3 {
                pbc.copy_from_slice(&flags);
            }
        }
        f.bbox = Some(SimBox {
            origin,
            cell: [[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]],
            pbc,
        });
    }
    let number = |key: &str| -> Result<Option<f64>, Error> {
        get(key)
            .map(|t| {
                t.parse::<f64>()
                    .map_err(|_| err(comment_line, &format!("{key}={t:?} is not a number")))
            })
            .transpose()
    };
    f.time = number("Time")?;
    f.timestep = match get("Timestep").or(get("step")) {
        Some(t) => Some(
            t.parse()
                .map_err(|_| err(comment_line, &format!("Timestep={t:?} is not an integer")))?,
        ),
        None => None,
    };
    f.validate(&format!("{}: frame {frame}", path.display()))?;
    Ok(f)
}

/// A property name extended XYZ readers accept.
fn ident(s: &str) -> String {
    let mut w: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if w.is_empty() || w.starts_with(|c: char| c.is_ascii_digit()) {
        w.insert(0, '_');
    }
    w
}

/// Appends one frame in extended XYZ to `out`. The first column is always
/// `species`, so plain XYZ readers see `species x y z`: the frame's own
/// `species` where it has one, else `X`, the placeholder symbol ASE and
/// OVITO take for "no element" (ASE refuses a number there). A `type`
/// column is written as a column of its own (`type:I:1`).
pub fn write_frame(frame: &Frame, out: &mut Vec<u8>) -> Result<(), Error> {
    write_frame_as(frame, frame.len(), out)
}

/// [`write_frame`] with the count line of a larger frame of `count`
/// particles, of which `frame` holds the first rows (a run over several
/// processes writes one frame so).
pub fn write_frame_as(frame: &Frame, count: usize, out: &mut Vec<u8>) -> Result<(), Error> {
    use std::fmt::Write;
    let n = frame.len();
    let cols = frame.to_columns();
    // Group columns into properties: x y z → pos, vx vy vz → vel,
    // name[1..k] → name:k.
    struct Group<'a> {
        name: String,
        kind: char,
        cols: Vec<&'a Attribute>,
    }
    let mut groups: Vec<Group> = Vec::new();
    let species = frame.attribute("species");
    let kind_of = |v: &Values| match v {
        Values::Float(_) => 'R',
        Values::Int(_) => 'I',
        Values::Text(_) => 'S',
    };
    let mut k = 0;
    while k < cols.len() {
        let c = &cols[k];
        let name = c.name.as_str();
        if name == "species" {
            k += 1;
            continue;
        }
        let follows = |a: &str, b: &str| {
            cols.get(k + 1).map(|c| c.name.as_str()) == Some(a)
                && cols.get(k + 2).map(|c| c.name.as_str()) == Some(b)
        };
        let special = match name {
            "x" if follows("y", "z") => Some("pos"),
            "vx" if follows("vy", "vz") => Some("velo"),
            _ => None,
        };
        if let Some(p) = special {
            groups.push(Group {
                name: p.into(),
                kind: 'R',
                cols: cols[k..k + 3].iter().collect(),
            });
            k += 3;
            continue;
        }
        if let Some(base) = name.strip_suffix("[1]") {
            let mut j = k + 1;
            while j < cols.len()
                && cols[j].name == format!("{base}[{}]", j - k + 1)
                && kind_of(&cols[j].values) == kind_of(&c.values)
            {
                j += 1;
            }
            if j - k > 1 {
                groups.push(Group {
                    name: ident(base),
                    kind: kind_of(&c.values),
                    cols: cols[k..j].iter().collect(),
                });
                k = j;
                continue;
            }
        }
        groups.push(Group {
            name: ident(name),
            kind: kind_of(&c.values),
            cols: vec![c],
        });
        k += 1;
    }
    let mut s = String::with_capacity(1024);
    let _ = writeln!(s, "{count}");
    let mut comment = Vec::new();
    if let Some(b) = &frame.bbox {
        let v: Vec<String> = b.cell.iter().flatten().map(|x| fmt_f64(*x)).collect();
        comment.push(format!("Lattice=\"{}\"", v.join(" ")));
        if b.origin != [0.0; 3] {
            let o: Vec<String> = b.origin.iter().map(|x| fmt_f64(*x)).collect();
            comment.push(format!("Origin=\"{}\"", o.join(" ")));
        }
        let p: Vec<&str> = b.pbc.iter().map(|p| if *p { "T" } else { "F" }).collect();
        comment.push(format!("pbc=\"{}\"", p.join(" ")));
    }
    let mut props = vec!["species:S:1".to_string()];
    props.extend(
        groups
            .iter()
            .map(|g| format!("{}:{}:{}", g.name, g.kind, g.cols.len())),
    );
    comment.push(format!("Properties={}", props.join(":")));
    if let Some(t) = frame.time {
        comment.push(format!("Time={}", fmt_f64(t)));
    }
    if let Some(t) = frame.timestep {
        comment.push(format!("Timestep={t}"));
    }
    let _ = writeln!(s, "{}", comment.join(" "));
    out.extend_from_slice(s.as_bytes());
    let rows = format_rows(n, |i, s| {
        match species {
            Some(v) => s.push_str(&word(&v.text(i))),
            None => s.push('X'),
        }
        for g in &groups {
            for c in &g.cols {
                s.push(' ');
                push_field(s, &c.values, i);
            }
        }
        s.push('\n');
    });
    out.extend_from_slice(&rows);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comment_lines_split_into_pairs() {
        let p = comment_pairs(r#"Lattice="1 0 0 0 1 0 0 0 1" Properties=species:S:1:pos:R:3 a={x y} q="say \"hi\"" flag"#)
            .unwrap();
        assert_eq!(p[0], ("Lattice".into(), "1 0 0 0 1 0 0 0 1".into()));
        assert_eq!(p[1].1, "species:S:1:pos:R:3");
        assert_eq!(p[2].1, "x y");
        assert_eq!(p[3].1, "say \"hi\"");
        assert_eq!(p[4], ("flag".into(), "T".into()));
        assert!(comment_pairs("a=\"open").is_err());
    }

    #[test]
    fn properties_parse_and_name_columns() {
        let p = parse_properties("species:S:1:pos:R:3:force:R:3:id:I:1").unwrap();
        assert_eq!(column_names(&p[1]), ["x", "y", "z"]);
        assert_eq!(column_names(&p[2]), ["force[1]", "force[2]", "force[3]"]);
        assert!(parse_properties("pos:R").is_err());
        assert!(parse_properties("pos:Q:3").is_err());
        assert!(parse_properties("pos:R:100000000").is_err());
    }
}
