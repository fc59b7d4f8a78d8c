//! `--features FILE.csv`: plain feature matrices (one frame per row, no header) split by `--lengths`.

use anyhow::{Context, Result, bail, ensure};
use nalgebra::DMatrix;
use std::path::Path;

/// Reads the rows of `path` and splits them into sequences of the given lengths (one sequence when
/// `lengths` is empty).
pub fn read_sequences(path: &Path, lengths: &[usize]) -> Result<Vec<DMatrix<f64>>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for (index, line) in text.lines().enumerate() {
        let line_number = index + 1;
        if line.trim().is_empty() {
            continue;
        }
        let row = line
            .split(',')
            .enumerate()
            .map(|(column, cell)| {
                let value: f64 = cell.trim().parse().map_err(|_| {
                    anyhow::anyhow!(
                        "{}: line {line_number}, column {}: expected a number, found `{}`",
                        path.display(),
                        column + 1,
                        cell.trim()
                    )
                })?;
                ensure!(
                    value.is_finite(),
                    "{}: line {line_number}, column {}: non-finite value",
                    path.display(),
                    column + 1
                );
                Ok(value)
            })
            .collect::<Result<Vec<f64>>>()?;
        if let Some(first) = rows.first()
            && first.len() != row.len()
        {
            bail!(
                "{}: line {line_number}: {} columns, but the first row has {}",
                path.display(),
                row.len(),
                first.len()
            );
        }
        rows.push(row);
    }
    ensure!(!rows.is_empty(), "{}: no rows", path.display());
    let lengths = if lengths.is_empty() {
        vec![rows.len()]
    } else {
        lengths.to_vec()
    };
    let total: usize = lengths.iter().sum();
    ensure!(
        total == rows.len(),
        "--lengths add up to {total} frames but {} has {} rows",
        path.display(),
        rows.len()
    );
    let width = rows[0].len();
    let mut start = 0;
    Ok(lengths
        .iter()
        .map(|&length| {
            let block = &rows[start..start + length];
            start += length;
            DMatrix::from_fn(length, width, |r, c| block[r][c])
        })
        .collect())
}
