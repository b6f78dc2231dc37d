//! `jostle bench plot`: any benchmark CSV as a plot — one column against
//! another, one line per series (the distinct values of the series
//! columns), the median of the repeated runs at each x joined by a line,
//! and the fastest and slowest run at each x drawn as circles beside it
//! (the x axis' label says so).

use std::path::Path;

use plotters::style::RGBColor;

use super::report::{Axes, PALETTE, Series, plot};

/// The report palette, then four more: a benchmark may have more lines.
const COLOURS: [RGBColor; 8] = [
    PALETTE[0],
    PALETTE[1],
    PALETTE[2],
    PALETTE[3],
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];
use crate::Error;

/// What to plot from a CSV ([`plot_csv`]).
#[derive(Clone, Debug)]
pub struct CsvPlot {
    /// Column on the x axis (numbers).
    pub x: String,
    /// Column on the y axis (numbers).
    pub y: String,
    /// Columns whose values, joined, name a line.
    pub series: Vec<String>,
    pub title: String,
    /// Log–log axes (else linear).
    pub log: bool,
}

/// One line of a [`CsvPlot`]: at each x (ascending), the median of its
/// runs' y, their smallest and largest, and how many there were.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotLine {
    pub name: String,
    pub points: Vec<(f64, Median)>,
}

/// The median, range and count of a set of runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Median {
    pub median: f64,
    pub min: f64,
    pub max: f64,
    pub runs: usize,
}

impl Median {
    /// Of `v` (not empty).
    fn of(mut v: Vec<f64>) -> Self {
        v.sort_by(f64::total_cmp);
        let m = v.len() / 2;
        let median = if v.len() % 2 == 1 {
            v[m]
        } else {
            0.5 * (v[m - 1] + v[m])
        };
        Median {
            median,
            min: v[0],
            max: v[v.len() - 1],
            runs: v.len(),
        }
    }
}

/// The lines of `what` in the CSV text `csv` (named `path` in errors), in
/// the order their series first appear.
pub fn plot_lines(csv: &str, path: &Path, what: &CsvPlot) -> Result<Vec<PlotLine>, Error> {
    let bad = |msg: String| Error::invalid(format!("{}: {msg}", path.display()));
    let mut reader = csv::Reader::from_reader(csv.as_bytes());
    let header = reader
        .headers()
        .map_err(|e| bad(format!("no header row ({e})")))?
        .clone();
    let column = |name: &str| {
        header.iter().position(|h| h == name).ok_or_else(|| {
            bad(format!(
                "no column `{name}` (it has: {})",
                header.iter().collect::<Vec<_>>().join(", ")
            ))
        })
    };
    let (x, y) = (column(&what.x)?, column(&what.y)?);
    let series = what
        .series
        .iter()
        .map(|s| column(s))
        .collect::<Result<Vec<_>, _>>()?;
    let mut order: Vec<String> = Vec::new();
    let mut runs: Vec<(usize, f64, f64)> = Vec::new();
    for (row, record) in reader.records().enumerate() {
        let line = row + 2;
        let record = record.map_err(|e| bad(format!("line {line}: {e}")))?;
        let number = |c: usize, name: &str| {
            let text = record.get(c).unwrap_or("");
            text.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("line {line}: `{name}` is `{text}`, not a number")))
        };
        let (vx, vy) = (number(x, &what.x)?, number(y, &what.y)?);
        let name = series
            .iter()
            .map(|&c| record.get(c).unwrap_or(""))
            .collect::<Vec<_>>()
            .join(", ");
        let k = order.iter().position(|n| *n == name).unwrap_or_else(|| {
            order.push(name);
            order.len() - 1
        });
        runs.push((k, vx, vy));
    }
    if runs.is_empty() {
        return Err(bad("no rows to plot".into()));
    }
    let mut lines: Vec<PlotLine> = order
        .into_iter()
        .map(|name| PlotLine {
            name,
            points: Vec::new(),
        })
        .collect();
    runs.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    for group in runs.chunk_by(|a, b| a.0 == b.0 && a.1 == b.1) {
        let (k, vx, _) = group[0];
        lines[k]
            .points
            .push((vx, Median::of(group.iter().map(|r| r.2).collect())));
    }
    Ok(lines)
}

/// Plots `what` from the CSV file `path` into `stem.png` and `stem.svg`
/// (atomically); returns the lines plotted.
pub fn plot_csv(path: &Path, what: &CsvPlot, stem: &Path) -> Result<Vec<PlotLine>, Error> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let lines = plot_lines(&text, path, what)?;
    let mut series: Vec<Series> = Vec::new();
    for (k, line) in lines.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        series.push((
            line.name.clone(),
            line.points.iter().map(|&(x, m)| (x, m.median)).collect(),
            colour,
            false,
        ));
        if line.points.iter().any(|(_, m)| m.runs > 1) {
            series.push((
                String::new(),
                line.points
                    .iter()
                    .flat_map(|&(x, m)| [(x, m.min), (x, m.max)])
                    .collect(),
                colour,
                true,
            ));
        }
    }
    let x_label = if lines
        .iter()
        .any(|l| l.points.iter().any(|(_, m)| m.runs > 1))
    {
        format!(
            "{} (lines: medians of the runs; circles: the fastest and slowest run)",
            what.x
        )
    } else {
        what.x.clone()
    };
    let axes = Axes {
        x_label: &x_label,
        y_label: &what.y,
        log: what.log,
    };
    plot(stem, &what.title, axes, &series)?;
    Ok(lines)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn what() -> CsvPlot {
        CsvPlot {
            x: "n".into(),
            y: "rate".into(),
            series: vec!["code".into(), "workers".into()],
            title: "t".into(),
            log: true,
        }
    }

    #[test]
    fn runs_become_medians_and_ranges_per_series() {
        let csv = "code,workers,n,rate\n\
                   a,2,3000,5\na,2,3000,1\na,2,3000,3\n\
                   b,2,3000,7\na,2,100,2\nb,2,3000,9\na,1,3000,4\n";
        let lines = plot_lines(csv, Path::new("x.csv"), &what()).unwrap();
        let names: Vec<&str> = lines.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["a, 2", "b, 2", "a, 1"]);
        let a = &lines[0].points;
        assert_eq!(a.len(), 2);
        assert_eq!(a[0].0, 100.0, "x ascending");
        let m = |median, min, max, runs| Median {
            median,
            min,
            max,
            runs,
        };
        assert_eq!(a[1], (3000.0, m(3.0, 1.0, 5.0, 3)));
        assert_eq!(lines[1].points, [(3000.0, m(8.0, 7.0, 9.0, 2))]);
    }

    #[test]
    fn negative_x_sort_below_positive() {
        let csv = "code,workers,n,rate\na,1,2,1\na,1,-3,1\na,1,0.5,1\na,1,-0.25,1\n";
        let w = CsvPlot {
            log: false,
            ..what()
        };
        let xs: Vec<f64> = plot_lines(csv, Path::new("x.csv"), &w).unwrap()[0]
            .points
            .iter()
            .map(|p| p.0)
            .collect();
        assert_eq!(xs, [-3.0, -0.25, 0.5, 2.0]);
    }

    #[test]
    fn a_missing_column_or_a_word_for_a_number_is_named() {
        let e = plot_lines("code,n\na,1\n", Path::new("x.csv"), &what())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("x.csv") && e.contains("`rate`") && e.contains("code, n"),
            "{e}"
        );
        let e = plot_lines(
            "code,workers,n,rate\na,1,3000,fast\n",
            Path::new("x.csv"),
            &what(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 2") && e.contains("`fast`"), "{e}");
        let e = plot_lines("code,workers,n,rate\n", Path::new("x.csv"), &what())
            .unwrap_err()
            .to_string();
        assert!(e.contains("no rows"), "{e}");
    }

    #[test]
    fn the_plot_is_written_as_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("b.csv");
        std::fs::write(
            &csv,
            "code,workers,n,rate\na,2,3000,5\na,2,3000,1\na,2,147000,3\n",
        )
        .unwrap();
        let stem = dir.path().join("b");
        plot_csv(&csv, &what(), &stem).unwrap();
        let png = image::open(stem.with_extension("png")).unwrap();
        assert_eq!((png.width(), png.height()), (900, 600));
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(svg.contains("a, 2") && svg.contains("fastest and slowest run"));
    }
}
