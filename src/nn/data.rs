//! Reading `dataset.csv` (header `tile_col,tile_row,x,y,beta_1,...,beta_n,fitness`) into
//! network inputs and targets. Every rejection names the file, the line, the column and the
//! value, so a broken generator run is found from the message alone.

use crate::error::Classified;
use std::path::Path;

/// Why a dataset cannot be used; all of these are bad input (exit code 2).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DataError {
    #[error("cannot read {file}: {reason}")]
    Io { file: String, reason: String },
    #[error("{file}: line 1: header `{found}` does not match `{expected}`: {why}")]
    Header {
        file: String,
        found: String,
        expected: String,
        why: String,
    },
    #[error("{file}: line {line}: {found} columns, but the header has {expected}")]
    Columns {
        file: String,
        line: u64,
        found: usize,
        expected: usize,
    },
    #[error("{file}: line {line}, column {column}: `{value}` is not a finite number")]
    Value {
        file: String,
        line: u64,
        column: String,
        value: String,
    },
    #[error("{file}: line {line}, column {column}: {} {rule}", crate::error::Num(*value))]
    Range {
        file: String,
        line: u64,
        column: String,
        value: f64,
        rule: String,
    },
    #[error(
        "{file}: line {line}, column {column}: `{value}` is not a tile index (an integer >= 0)"
    )]
    Tile {
        file: String,
        line: u64,
        column: String,
        value: String,
    },
    #[error("{file}: line {line}: not valid CSV: {reason}")]
    Csv {
        file: String,
        line: u64,
        reason: String,
    },
    #[error(
        "{file}: {rows} data rows, fewer than the {params} parameters of a 2-{hidden}-{outputs} \
         network; use more data or fewer hidden neurons"
    )]
    TooFewRows {
        file: String,
        rows: usize,
        params: usize,
        hidden: usize,
        outputs: usize,
    },
    #[error(
        "{file}: column {column} is constant ({}) over the rows used; it cannot be scaled \
         to [-1, 1]",
        crate::error::Num(*value)
    )]
    Constant {
        file: String,
        column: String,
        value: f64,
    },
}

/// Rows of a dataset: end points, joint angles (radians) and the tile each row was filed in.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// Where it was read from, for error messages.
    pub file: String,
    /// Number of joint angles per row (n).
    pub outputs: usize,
    pub tiles: Vec<[usize; 2]>,
    pub inputs: Vec<[f64; 2]>,
    /// Row-major, `outputs` per row.
    pub targets: Vec<f64>,
    pub fitness: Vec<f64>,
}

/// The header a dataset with `n` angles must have (one schema for writer and reader).
pub fn expected_header(n: usize) -> Vec<String> {
    crate::io::dataset_columns(n)
}

impl Dataset {
    pub fn read(path: &Path) -> Result<Self, DataError> {
        let file = path.display().to_string();
        let text = std::fs::read(path).map_err(|e| DataError::Io {
            file: file.clone(),
            reason: e.to_string(),
        })?;
        Self::parse(&text, &file)
    }

    /// Parses CSV text; `file` only names the source in errors.
    pub fn parse(text: &[u8], file: &str) -> Result<Self, DataError> {
        let mut reader = csv::ReaderBuilder::new().flexible(true).from_reader(text);
        let (header, outputs) = read_header(&mut reader, file)?;
        let mut data = Dataset::empty(file, outputs);
        let mut record = csv::StringRecord::new();
        while reader
            .read_record(&mut record)
            .map_err(|e| csv_error(e, file))?
        {
            let cells = Cells::new(&record, &header, file)?;
            data.push_record(&cells)?;
        }
        Ok(data)
    }

    /// No rows yet, `outputs` angles per row.
    fn empty(file: &str, outputs: usize) -> Self {
        Dataset {
            file: file.to_string(),
            outputs,
            tiles: vec![],
            inputs: vec![],
            targets: vec![],
            fitness: vec![],
        }
    }

    /// Appends one record, checking its cells column by column, left to right (so an
    /// error names the first bad cell).
    fn push_record(&mut self, cells: &Cells) -> Result<(), DataError> {
        const COORDINATE: &str = "is no end point (|x|, |y| at most 1e6)";
        const ANGLE: &str = "is no joint angle (radians in [-pi, pi])";
        self.tiles.push([cells.tile(0)?, cells.tile(1)?]);
        self.inputs.push([
            cells.within(2, 1e6, COORDINATE)?,
            cells.within(3, 1e6, COORDINATE)?,
        ]);
        for i in 0..self.outputs {
            self.targets
                .push(cells.within(4 + i, std::f64::consts::PI, ANGLE)?);
        }
        self.fitness.push(cells.number(4 + self.outputs)?);
        Ok(())
    }

    pub fn rows(&self) -> usize {
        self.inputs.len()
    }

    /// The angles of row `r`.
    pub fn target(&self, r: usize) -> &[f64] {
        &self.targets[r * self.outputs..(r + 1) * self.outputs]
    }

    /// The rows at `indices`, in that order.
    pub fn subset(&self, indices: &[usize]) -> Self {
        Dataset {
            file: self.file.clone(),
            outputs: self.outputs,
            tiles: indices.iter().map(|&r| self.tiles[r]).collect(),
            inputs: indices.iter().map(|&r| self.inputs[r]).collect(),
            targets: indices
                .iter()
                .flat_map(|&r| self.target(r).iter().copied())
                .collect(),
            fitness: indices.iter().map(|&r| self.fitness[r]).collect(),
        }
    }

    /// Every end point inside `area` (the scenario's working area): a row beyond it is from
    /// another scenario or a broken file. Line numbers count the header as line 1.
    pub fn check_area(&self, x: [f64; 2], y: [f64; 2]) -> Result<(), DataError> {
        for (r, p) in self.inputs.iter().enumerate() {
            for (column, v, range) in [("x", p[0], x), ("y", p[1], y)] {
                if v < range[0] || v > range[1] {
                    return Err(DataError::Range {
                        file: self.file.clone(),
                        line: r as u64 + 2,
                        column: column.into(),
                        value: v,
                        rule: format!(
                            "lies outside the scenario's working area, {column} in {range:?}"
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// A 2-`hidden`-n network fitted by least squares needs at least as many rows as
    /// parameters; fewer is refused rather than left to overfit silently.
    pub fn check_capacity(&self, hidden: usize) -> Result<(), DataError> {
        let params = super::Mlp::param_count(hidden, self.outputs);
        if self.rows() < params {
            return Err(DataError::TooFewRows {
                file: self.file.clone(),
                rows: self.rows(),
                params,
                hidden,
                outputs: self.outputs,
            });
        }
        Ok(())
    }
}

/// A smooth redundant-arm dataset for benches, tests and method comparisons, standing in
/// for the generator's output: poses beta_1 = u, beta_i = v (1 + 0.3 sin(i + u)) for
/// (u, v) uniform in [0.2, 2.0] x [0.1, 0.6] (an injective, smooth family), end points by
/// [`crate::arm::end_point`], kept if inside the paper's working area [-90, 90] x [20, 120]
/// and filed in its tiles of side 10.
pub fn synthetic(rows: usize, links: &[f64], seed: u64) -> Dataset {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
    let n = links.len();
    let mut d = Dataset::empty("synthetic", n);
    while d.rows() < rows {
        let u: f64 = rng.random_range(0.2..2.0);
        let v: f64 = rng.random_range(0.1..0.6);
        let beta: Vec<f64> = (1..=n)
            .map(|i| {
                if i == 1 {
                    u
                } else {
                    v * (1.0 + 0.3 * (i as f64 + u).sin())
                }
            })
            .collect();
        let [x, y] = crate::arm::end_point(links, &beta);
        if !(-90.0..90.0).contains(&x) || !(20.0..120.0).contains(&y) {
            continue;
        }
        d.tiles
            .push([((x + 90.0) / 10.0) as usize, ((y - 20.0) / 10.0) as usize]);
        d.inputs.push([x, y]);
        d.fitness.push(-beta.iter().map(|b| b * b).sum::<f64>());
        d.targets.extend(beta);
    }
    d
}

/// A CSV error at its line (1 where the reader gives none).
fn csv_error(e: csv::Error, file: &str) -> DataError {
    DataError::Csv {
        file: file.to_string(),
        line: e.position().map_or(1, |p| p.line()),
        reason: e.to_string(),
    }
}

/// The header's column names, trimmed, and its number of angle columns, once they are
/// those of [`expected_header`].
fn read_header(
    reader: &mut csv::Reader<&[u8]>,
    file: &str,
) -> Result<(Vec<String>, usize), DataError> {
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| csv_error(e, file))?
        .iter()
        .map(|s| s.trim().to_string())
        .collect();
    let outputs = check_header(&header).map_err(|why| DataError::Header {
        file: file.to_string(),
        found: header.join(","),
        expected: "tile_col,tile_row,x,y,beta_1,...,beta_n,fitness".into(),
        why,
    })?;
    Ok((header, outputs))
}

/// One record with what its errors name: the file, the line and the header.
struct Cells<'a> {
    record: &'a csv::StringRecord,
    header: &'a [String],
    file: &'a str,
    line: u64,
}

impl<'a> Cells<'a> {
    /// The record, once it has as many cells as the header has columns.
    fn new(
        record: &'a csv::StringRecord,
        header: &'a [String],
        file: &'a str,
    ) -> Result<Self, DataError> {
        let line = record.position().map_or(0, |p| p.line());
        if record.len() != header.len() {
            return Err(DataError::Columns {
                file: file.to_string(),
                line,
                found: record.len(),
                expected: header.len(),
            });
        }
        Ok(Self {
            record,
            header,
            file,
            line,
        })
    }

    fn cell(&self, i: usize) -> &str {
        self.record[i].trim()
    }

    /// Cell `i` as a tile index.
    fn tile(&self, i: usize) -> Result<usize, DataError> {
        self.cell(i).parse::<usize>().map_err(|_| DataError::Tile {
            file: self.file.to_string(),
            line: self.line,
            column: self.header[i].clone(),
            value: self.cell(i).to_string(),
        })
    }

    /// Cell `i` as a finite number.
    fn number(&self, i: usize) -> Result<f64, DataError> {
        match self.cell(i).parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(DataError::Value {
                file: self.file.to_string(),
                line: self.line,
                column: self.header[i].clone(),
                value: self.cell(i).to_string(),
            }),
        }
    }

    /// Cell `i` as a number of magnitude at most `bound`; `rule` says what it is otherwise.
    fn within(&self, i: usize, bound: f64, rule: &str) -> Result<f64, DataError> {
        let v = self.number(i)?;
        if v.abs() > bound {
            return Err(DataError::Range {
                file: self.file.to_string(),
                line: self.line,
                column: self.header[i].clone(),
                value: v,
                rule: rule.into(),
            });
        }
        Ok(v)
    }
}

/// The number of angle columns, or why the header is wrong.
fn check_header(h: &[String]) -> Result<usize, String> {
    if h.len() < 6 {
        return Err(format!(
            "{} columns, at least 6 are needed (one angle)",
            h.len()
        ));
    }
    let n = h.len() - 5;
    let expected = expected_header(n);
    match h.iter().zip(&expected).position(|(a, b)| a != b) {
        None => Ok(n),
        Some(i) => Err(format!(
            "column {} is `{}`, expected `{}`",
            i + 1,
            h[i],
            expected[i]
        )),
    }
}

impl Classified for DataError {
    /// A dataset that cannot be read or does not fit.
    fn is_bad_input(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "tile_col,tile_row,x,y,beta_1,beta_2,fitness\n\
                        0,1,1.5,2.5,0.1,0.2,-3\n\
                        2,3,-1.0,4.0,0.3,-0.4,-1\n";

    #[test]
    fn reads_rows_and_infers_n() {
        let d = Dataset::parse(GOOD.as_bytes(), "t.csv").unwrap();
        assert_eq!(d.outputs, 2);
        assert_eq!(d.rows(), 2);
        assert_eq!(d.tiles, vec![[0, 1], [2, 3]]);
        assert_eq!(d.inputs[1], [-1.0, 4.0]);
        assert_eq!(d.target(1), &[0.3, -0.4]);
        assert_eq!(d.fitness, vec![-3.0, -1.0]);
    }

    #[test]
    fn header_out_of_order_names_the_column() {
        let text = "tile_col,tile_row,x,y,beta_2,beta_1,fitness\n0,0,1,1,0,0,0\n";
        let e = Dataset::parse(text.as_bytes(), "t.csv").unwrap_err();
        assert!(
            matches!(&e, DataError::Header { why, .. } if why.contains("column 5")),
            "{e}"
        );
    }

    #[test]
    fn value_error_names_line_column_and_value() {
        let text = "tile_col,tile_row,x,y,beta_1,fitness\n0,0,1,1,0,0\n0,0,1,abc,0,0\n";
        let e = Dataset::parse(text.as_bytes(), "t.csv").unwrap_err();
        assert_eq!(
            e,
            DataError::Value {
                file: "t.csv".into(),
                line: 3,
                column: "y".into(),
                value: "abc".into()
            }
        );
    }

    #[test]
    fn negative_tile_is_refused() {
        let text = "tile_col,tile_row,x,y,beta_1,fitness\n-1,0,1,1,0,0\n";
        let e = Dataset::parse(text.as_bytes(), "t.csv").unwrap_err();
        assert!(matches!(e, DataError::Tile { line: 2, .. }), "{e}");
    }
}
