//! Time series from a run's `observables.csv` and what the checks take from them: the steady value of a
//! relaxing quantity and the largest magnitude.

use std::path::Path;

use super::error::{Result, ValidateError};

/// One observables column against time.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Time in s.
    pub time: Vec<f64>,
    /// The values (the column's unit).
    pub value: Vec<f64>,
}

/// Reads the column `column` (name without the `[unit]`) and the time of an observables CSV written by
/// `hemobim run` (a `#` comment line, a header `name [unit],...`, rows of numbers).
pub fn read_column(path: &Path, column: &str) -> Result<Series> {
    let bad = |message: String| ValidateError::Observables {
        path: path.to_path_buf(),
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(path)
        .map_err(|e| bad(e.to_string()))?;
    let headers = reader.headers().map_err(|e| bad(e.to_string()))?.clone();
    let name_of = |h: &str| h.split(" [").next().unwrap_or(h).trim().to_string();
    let find = |want: &str| {
        headers
            .iter()
            .position(|h| name_of(h) == want)
            .ok_or_else(|| {
                bad(format!(
                    "no column {want:?}; the columns are {:?}",
                    headers.iter().map(name_of).collect::<Vec<_>>()
                ))
            })
    };
    let it = find("time")?;
    let ic = find(column)?;
    let mut s = Series {
        time: Vec::new(),
        value: Vec::new(),
    };
    for (row, record) in reader.records().enumerate() {
        let record = record.map_err(|e| bad(e.to_string()))?;
        let get = |i: usize| -> Result<f64> {
            record
                .get(i)
                .and_then(|x| x.trim().parse::<f64>().ok())
                .ok_or_else(|| bad(format!("row {}: column {i} is not a number", row + 1)))
        };
        s.time.push(get(it)?);
        s.value.push(get(ic)?);
    }
    if s.time.len() < 2 {
        return Err(bad(format!(
            "{} rows: a check needs at least 2",
            s.time.len()
        )));
    }
    Ok(s)
}

/// The steady value of a relaxing quantity and how steady it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Steady {
    /// Time-weighted (trapezoidal) mean over the last window `[t_end - w, t_end]`.
    pub value: f64,
    /// The mean over the window before, `[t_end - 2 w, t_end - w]`.
    pub previous: f64,
    /// `|value - previous| / |value|`: an estimate of how far the run still is from its steady state.
    pub drift: f64,
    /// The last value.
    pub last: f64,
}

/// Trapezoidal mean of `s` over `[a, b]`, with linear interpolation at the ends.
fn window_mean(s: &Series, a: f64, b: f64) -> f64 {
    let at = |t: f64| -> f64 {
        let i = s.time.partition_point(|&x| x < t);
        if i == 0 {
            return s.value[0];
        }
        if i >= s.time.len() {
            return s.value[s.time.len() - 1];
        }
        let (t0, t1) = (s.time[i - 1], s.time[i]);
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        s.value[i - 1] + w * (s.value[i] - s.value[i - 1])
    };
    let mut knots = vec![(a, at(a))];
    for (t, v) in s.time.iter().zip(&s.value) {
        if *t > a && *t < b {
            knots.push((*t, *v));
        }
    }
    knots.push((b, at(b)));
    let integral: f64 = knots
        .windows(2)
        .map(|p| 0.5 * (p[0].1 + p[1].1) * (p[1].0 - p[0].0))
        .sum();
    integral / (b - a)
}

/// The steady value of `s`: the mean over the last fraction `window` of its duration, against the mean
/// over the window before.
pub fn steady_value(s: &Series, window: f64) -> Steady {
    let t0 = s.time[0];
    let t1 = s.time[s.time.len() - 1];
    let w = window * (t1 - t0);
    let value = window_mean(s, t1 - w, t1);
    let previous = window_mean(s, t1 - 2.0 * w, t1 - w);
    Steady {
        value,
        previous,
        drift: (value - previous).abs() / value.abs().max(f64::MIN_POSITIVE),
        last: s.value[s.value.len() - 1],
    }
}

/// The largest `|x|` of a series.
pub fn max_abs(s: &Series) -> f64 {
    s.value.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

#[cfg(test)]
mod tests {
    use super::{Series, max_abs, steady_value};

    /// An exponential approach `D(t) = D_inf (1 - e^{-t/tau})` sampled unevenly.
    fn relaxing(t_end: f64, tau: f64, d_inf: f64) -> Series {
        let mut time = Vec::new();
        let mut t = 0.0;
        let mut k = 0;
        while t < t_end {
            time.push(t);
            t += 0.01 * (1.0 + 0.5 * ((k % 3) as f64));
            k += 1;
        }
        time.push(t_end);
        let value = time
            .iter()
            .map(|t| d_inf * (1.0 - (-t / tau).exp()))
            .collect();
        Series { time, value }
    }

    #[test]
    fn steady_value_of_an_exponential_approach() {
        // Over [T - w, T] the mean of D_inf (1 - e^{-t/tau}) is
        // D_inf (1 - (tau/w) e^{-T/tau} (e^{w/tau} - 1)); the trapezoid rule with steps <= 0.02 adds an
        // error below (dt^2/12) max|D''| = (4e-4/12) D_inf/tau^2 e^{-(T-w)/tau}.
        let (t_end, tau, d) = (10.0, 1.0, 0.3);
        let s = relaxing(t_end, tau, d);
        let st = steady_value(&s, 0.2);
        let w = 2.0;
        let exact = d * (1.0 - (tau / w) * (-t_end / tau).exp() * ((w / tau).exp() - 1.0));
        assert!((st.value - exact).abs() < 1e-6 * d, "{st:?} vs {exact}");
        // The two windows differ by D_inf (tau/w) e^{-T/tau} (e^{w/tau} - 1)^2, about 1.8e-4 relative here.
        assert!(st.drift < 1e-2);
        // A run stopped at T = 2 tau is far from steady, and the drift says so.
        let early = steady_value(&relaxing(2.0, tau, d), 0.2);
        assert!(early.drift > 0.05, "{early:?}");
    }

    #[test]
    fn max_abs_takes_the_magnitude() {
        let s = Series {
            time: vec![0.0, 1.0, 2.0],
            value: vec![1e-4, -3e-4, 2e-4],
        };
        assert_eq!(max_abs(&s), 3e-4);
    }
}
