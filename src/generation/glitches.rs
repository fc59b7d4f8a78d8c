//! Capture glitches kept out of the mean cycle.
//!
//! A joint angle can leave its path for a few cycles of a capture: 39's right thumb twist flips by
//! about 180° in one frame, in 39_02 twice, and stays there for part of the walk. Fitted as it is,
//! such a cycle pulls the mean cycle and becomes one of the deviations every generated cycle mixes
//! in, so every generated walk twisted the thumb through over 100° a cycle where the real ones
//! without a flip move it by 10-23° a walk. A cycle's joint angle is a glitch when its RMS distance
//! from the cycles' median path is both [`GLITCH_RATIO`] times the channel's median distance and
//! [`GLITCH_MARGIN_DEG`] more than it; the channel's mean cycle is then fitted on its other cycles
//! alone, and the glitch cycles' values are replaced by it.

use super::metrics::quantile;
use super::phase::FourierSeries;

/// How many times the channel's median RMS distance a glitch is at least.
pub const GLITCH_RATIO: f64 = 4.0;
/// How many degrees above the channel's median RMS distance a glitch is at least.
pub const GLITCH_MARGIN_DEG: f64 = 10.0;
/// Cycles needed before any is called a glitch.
const MIN_CYCLES: usize = 3;
/// Phase bins of the cycles' median path, which the distances are measured from.
const BINS: usize = 16;

/// The mean cycle of `rows` (sample-major, the first `joints` values joint angles) at `phases`,
/// each sample in cycle `cycle_of[sample]` (equal ids are contiguous): a joint angle with glitches
/// is fitted on its other cycles alone, and its glitch cycles' values in `rows` are replaced by
/// the fitted mean. Returns the series and how many (cycle, joint angle) pairs were glitches.
pub fn fit_without_glitches(
    phases: &[f64],
    rows: &mut [Vec<f64>],
    cycle_of: &[i64],
    joints: usize,
    harmonics: usize,
) -> Option<(FourierSeries, usize)> {
    let mut series = FourierSeries::fit(phases, rows, harmonics)?;
    let cycles = contiguous_runs(cycle_of);
    if cycles.len() < MIN_CYCLES {
        return Some((series, 0));
    }
    let glitches = find_glitches(phases, rows, &cycles, joints);
    for c in 0..joints {
        let bad: Vec<usize> = glitches.iter().filter(|g| g.1 == c).map(|g| g.0).collect();
        if bad.is_empty() {
            continue;
        }
        let (mut clean_phases, mut clean_values) = (Vec::new(), Vec::new());
        for (cycle, &(start, end)) in cycles.iter().enumerate() {
            if !bad.contains(&cycle) {
                clean_phases.extend_from_slice(&phases[start..end]);
                clean_values.extend(rows[start..end].iter().map(|row| vec![row[c]]));
            }
        }
        let Some(mut clean) = FourierSeries::fit(&clean_phases, &clean_values, harmonics) else {
            continue;
        };
        series.coefficients[c] = clean.coefficients.swap_remove(0);
        for &cycle in &bad {
            let (start, end) = cycles[cycle];
            for t in start..end {
                rows[t][c] = series.eval_channel(c, phases[t]);
            }
        }
    }
    Some((series, glitches.len()))
}

/// `(start, end)` of each run of equal ids.
pub fn contiguous_runs(ids: &[i64]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut start = 0;
    for t in 1..=ids.len() {
        if t == ids.len() || ids[t] != ids[start] {
            runs.push((start, t));
            start = t;
        }
    }
    runs
}

fn bin_of(phase: f64) -> usize {
    ((phase.rem_euclid(1.0) * BINS as f64) as usize).min(BINS - 1)
}

/// `(cycle, channel)` of every glitch among the first `joints` channels.
fn find_glitches(
    phases: &[f64],
    rows: &[Vec<f64>],
    cycles: &[(usize, usize)],
    joints: usize,
) -> Vec<(usize, usize)> {
    (0..joints)
        .flat_map(|c| {
            let distances = distances_from_median_path(phases, rows, cycles, c);
            let median = quantile(&distances, 0.5);
            let bound = (GLITCH_RATIO * median).max(median + GLITCH_MARGIN_DEG);
            distances
                .into_iter()
                .enumerate()
                .filter(move |(_, d)| *d > bound)
                .map(move |(cycle, _)| (cycle, c))
        })
        .collect()
}

/// Each cycle's RMS distance in channel `c` from the median over the cycles of their mean in
/// each phase bin (a path no minority of cycles can pull).
fn distances_from_median_path(
    phases: &[f64],
    rows: &[Vec<f64>],
    cycles: &[(usize, usize)],
    c: usize,
) -> Vec<f64> {
    let bin_means: Vec<[Option<f64>; BINS]> = cycles
        .iter()
        .map(|&(start, end)| {
            let mut sums = [(0.0, 0usize); BINS];
            for t in start..end {
                let bin = &mut sums[bin_of(phases[t])];
                bin.0 += rows[t][c];
                bin.1 += 1;
            }
            sums.map(|(sum, n)| (n > 0).then(|| sum / n as f64))
        })
        .collect();
    let path: Vec<Option<f64>> = (0..BINS)
        .map(|b| {
            let values: Vec<f64> = bin_means.iter().filter_map(|m| m[b]).collect();
            (!values.is_empty()).then(|| quantile(&values, 0.5))
        })
        .collect();
    cycles
        .iter()
        .map(|&(start, end)| {
            let (mut sum, mut n) = (0.0, 0usize);
            for t in start..end {
                if let Some(centre) = path[bin_of(phases[t])] {
                    sum += (rows[t][c] - centre).powi(2);
                    n += 1;
                }
            }
            (sum / n.max(1) as f64).sqrt()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flipped_cycle_is_replaced_and_a_varied_one_kept() {
        // Five cycles of two channels; cycle 3 of channel 0 jumps by 360°, channel 1 varies by a
        // few degrees from cycle to cycle.
        let (mut phases, mut rows, mut cycle_of) = (Vec::new(), Vec::new(), Vec::new());
        for cycle in 0..5 {
            for t in 0..50 {
                let phase = t as f64 / 50.0;
                let wave = 20.0 * (std::f64::consts::TAU * phase).sin();
                let flip = if cycle == 3 { 360.0 } else { 0.0 };
                phases.push(phase);
                rows.push(vec![wave + flip, wave * (1.0 + 0.1 * cycle as f64)]);
                cycle_of.push(cycle);
            }
        }
        let (series, glitches) = fit_without_glitches(&phases, &mut rows, &cycle_of, 2, 3).unwrap();
        assert_eq!(glitches, 1);
        assert!(series.mean(0).abs() < 0.1, "{}", series.mean(0));
        assert!((series.eval(0.25)[0] - 20.0).abs() < 0.5);
        assert!((rows[3 * 50 + 10][0] - rows[10][0]).abs() < 0.5);
        assert!((series.eval(0.25)[1] - 24.0).abs() < 0.5);
    }
}
