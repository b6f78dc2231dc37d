//! Summaries of a run's per-step statistics.

use std::time::Duration;

use super::StepStats;

/// Min / mean / max of a series.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    pub min: f64,
    pub mean: f64,
    pub max: f64,
}

impl Spread {
    /// `None` for an empty series.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let mut count = 0usize;
        let (mut min, mut max, mut sum) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
        for v in values {
            count += 1;
            min = min.min(v);
            max = max.max(v);
            sum += v;
        }
        (count > 0).then(|| Spread {
            min,
            max,
            mean: sum / count as f64,
        })
    }
}

/// What a run reports: colliding spheres per step and median stage times.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    pub steps: usize,
    pub colliding: Spread,
    pub median_integrate: Duration,
    pub median_detect: Duration,
}

impl RunSummary {
    /// `None` when no step was run.
    pub fn of(stats: &[StepStats]) -> Option<Self> {
        Some(RunSummary {
            steps: stats.len(),
            colliding: Spread::of(stats.iter().map(|s| f64::from(s.colliding)))?,
            median_integrate: median(stats.iter().map(|s| s.integrate))?,
            median_detect: median(stats.iter().map(|s| s.detect))?,
        })
    }
}

/// The median (the lower middle for an even count).
pub fn median(values: impl IntoIterator<Item = Duration>) -> Option<Duration> {
    let mut v: Vec<Duration> = values.into_iter().collect();
    if v.is_empty() {
        return None;
    }
    let mid = (v.len() - 1) / 2;
    Some(*v.select_nth_unstable(mid).1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_and_median() {
        let s = Spread::of([3.0, 1.0, 2.0]).unwrap();
        assert_eq!((s.min, s.mean, s.max), (1.0, 2.0, 3.0));
        assert!(Spread::of([]).is_none());
        let ms = Duration::from_millis;
        assert_eq!(median([ms(5), ms(1), ms(3), ms(9)]), Some(ms(3)));
        assert_eq!(median([ms(7)]), Some(ms(7)));
    }
}
