//! Reading `dataset.csv` (header `tile_col,tile_row,x,y,beta_1,...,beta_n,fitness`) into
//! network inputs and targets. Every rejection names the file, the line, the column and the
//! value, so a broken generator run is found from the message alone.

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
    #[error("{file}: line {line}, column {column}: {value} {rule}")]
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
         network; use more data or fewer hidden neurons (--hidden)"
    )]
    TooFewRows {
        file: String,
        rows: usize,
        params: usize,
        hidden: usize,
        outputs: usize,
    },
    #[error(
        "{file}: column {column} is constant ({value}) over the rows used; it cannot be scaled \
         to [-1, 1]"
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
        let file = file.to_string();
        let mut reader = csv::ReaderBuilder::new().flexible(true).from_reader(text);
        let csv_err = |e: csv::Error, file: &str| DataError::Csv {
            file: file.to_string(),
            line: e.position().map_or(1, |p| p.line()),
            reason: e.to_string(),
        };
        let header: Vec<String> = reader
            .headers()
            .map_err(|e| csv_err(e, &file))?
            .iter()
            .map(|s| s.trim().to_string())
            .collect();
        let outputs = check_header(&header).map_err(|why| DataError::Header {
            file: file.clone(),
            found: header.join(","),
            expected: "tile_col,tile_row,x,y,beta_1,...,beta_n,fitness".into(),
            why,
        })?;
        let mut data = Dataset {
            file: file.clone(),
            outputs,
            tiles: vec![],
            inputs: vec![],
            targets: vec![],
            fitness: vec![],
        };
        let mut record = csv::StringRecord::new();
        loop {
            match reader.read_record(&mut record) {
                Ok(false) => break,
                Ok(true) => {}
                Err(e) => return Err(csv_err(e, &file)),
            }
            let line = record.position().map_or(0, |p| p.line());
            if record.len() != header.len() {
                return Err(DataError::Columns {
                    file,
                    line,
                    found: record.len(),
                    expected: header.len(),
                });
            }
            let cell = |i: usize| record[i].trim();
            let tile = |i: usize| {
                cell(i).parse::<usize>().map_err(|_| DataError::Tile {
                    file: file.clone(),
                    line,
                    column: header[i].clone(),
                    value: cell(i).to_string(),
                })
            };
            let number = |i: usize| match cell(i).parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(DataError::Value {
                    file: file.clone(),
                    line,
                    column: header[i].clone(),
                    value: cell(i).to_string(),
                }),
            };
            let within = |i: usize, bound: f64, rule: &str| {
                let v = number(i)?;
                if v.abs() > bound {
                    return Err(DataError::Range {
                        file: file.clone(),
                        line,
                        column: header[i].clone(),
                        value: v,
                        rule: rule.into(),
                    });
                }
                Ok(v)
            };
            const COORDINATE: &str = "is no end point (|x|, |y| at most 1e6)";
            data.tiles.push([tile(0)?, tile(1)?]);
            data.inputs
                .push([within(2, 1e6, COORDINATE)?, within(3, 1e6, COORDINATE)?]);
            for i in 0..outputs {
                let angle = within(
                    4 + i,
                    std::f64::consts::PI,
                    "is no joint angle (radians in [-pi, pi])",
                );
                data.targets.push(angle?);
            }
            data.fitness.push(number(4 + outputs)?);
        }
        Ok(data)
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
    let mut d = Dataset {
        file: "synthetic".into(),
        outputs: n,
        tiles: vec![],
        inputs: vec![],
        targets: vec![],
        fitness: vec![],
    };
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
