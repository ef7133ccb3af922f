//! The ESRI ASCII grid (`.asc`), the common exchange format of GIS tools, read as a
//! bathymetry: water depths in metres, positive down, on local metres (x east, y north).
//!
//! ```text
//! ncols        4
//! nrows        3
//! xllcorner    -20          (or xllcenter: the south-west cell's centre)
//! yllcorner    -15          (or yllcenter)
//! cellsize     10
//! NODATA_value -9999        (optional)
//! 12.0 12.5 13.0 13.4       the northernmost row first,
//! 14.1 14.0 15.2 16.0       one row a line,
//! 16.0 16.5 17.9 -9999      ncols numbers each
//! ```
//!
//! Pure: text in, a [`Bathymetry`] or a typed error naming the line and the reason out.
//! Header keys are case-insensitive and each may appear once; blank lines are skipped; a row
//! that is short or long, a number that does not read, a NaN or an infinity, too few or too
//! many rows are refused. A cell equal to `NODATA_value` is unknown. The grid is bounded
//! ([`MAX_CELLS`]), so a file cannot make the reader take unbounded memory.

use dcf::Vec2;

use crate::seabed::Bathymetry;

/// The most cells a grid may have (8 bytes each: 80 MB).
pub const MAX_CELLS: usize = 10_000_000;

/// Why a grid was refused, with the line (1-based) where that could be told.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AscError {
    #[error("line {line}: `{key}` needs {expected}, not `{value}`")]
    BadHeader {
        line: usize,
        key: &'static str,
        expected: &'static str,
        value: String,
    },
    #[error("line {line}: `{key}` given twice")]
    DuplicateHeader { line: usize, key: &'static str },
    #[error(
        "line {line}: `{word}` is not a header key of an ESRI ASCII grid (ncols, nrows, xllcorner or xllcenter, yllcorner or yllcenter, cellsize, NODATA_value)"
    )]
    UnknownHeader { line: usize, word: String },
    #[error(
        "the header has no `{0}` (an ESRI ASCII grid begins with ncols, nrows, xllcorner, yllcorner and cellsize)"
    )]
    MissingHeader(&'static str),
    #[error("{cols} x {rows} cells is more than the {MAX_CELLS} a grid may have")]
    TooLarge { cols: usize, rows: usize },
    #[error("line {line}: row {row} has {got} numbers, the header says ncols {cols}")]
    RowLength {
        line: usize,
        row: usize,
        got: usize,
        cols: usize,
    },
    #[error("line {line}, column {col}: `{text}` is not a number")]
    BadNumber {
        line: usize,
        col: usize,
        text: String,
    },
    #[error(
        "line {line}, column {col}: `{text}` is not a finite depth (write NODATA_value for an unknown cell)"
    )]
    NotFinite {
        line: usize,
        col: usize,
        text: String,
    },
    #[error("the grid has {got} rows, the header says nrows {rows}")]
    MissingRows { got: usize, rows: usize },
    #[error("line {line}: a row beyond the {rows} the header says")]
    ExtraRow { line: usize, rows: usize },
}

#[derive(Default)]
struct Header {
    cols: Option<usize>,
    rows: Option<usize>,
    x: Option<(f64, bool)>, // (value, is the centre)
    y: Option<(f64, bool)>,
    cell: Option<f64>,
    nodata: Option<f64>,
}

/// Reads an ESRI ASCII grid.
pub fn parse_asc(text: &str) -> Result<Bathymetry, AscError> {
    let mut h = Header::default();
    let mut lines = text
        .split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r').trim()))
        .filter(|(_, l)| !l.is_empty())
        .peekable();
    // the header: the lines before the first that begins with a number (NaN and inf
    // included, so that a row of them is refused as such)
    while let Some(&(n, line)) = lines.peek() {
        if line
            .split_whitespace()
            .next()
            .is_some_and(|w| w.parse::<f64>().is_ok())
        {
            break;
        }
        lines.next();
        let mut words = line.split_whitespace();
        let word = words.next().unwrap_or_default();
        let value = words.collect::<Vec<_>>().join(" ");
        let key = word.to_ascii_lowercase();
        let dup = |k| AscError::DuplicateHeader { line: n, key: k };
        let count = |k: &'static str| -> Result<usize, AscError> {
            value
                .parse::<usize>()
                .ok()
                .filter(|v| *v > 0)
                .ok_or(AscError::BadHeader {
                    line: n,
                    key: k,
                    expected: "a whole number above 0",
                    value: value.clone(),
                })
        };
        let number = |k: &'static str| -> Result<f64, AscError> {
            value
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or(AscError::BadHeader {
                    line: n,
                    key: k,
                    expected: "a finite number",
                    value: value.clone(),
                })
        };
        match key.as_str() {
            "ncols" => {
                if h.cols.is_some() {
                    return Err(dup("ncols"));
                }
                h.cols = Some(count("ncols")?);
            }
            "nrows" => {
                if h.rows.is_some() {
                    return Err(dup("nrows"));
                }
                h.rows = Some(count("nrows")?);
            }
            "xllcorner" | "xllcenter" => {
                if h.x.is_some() {
                    return Err(dup("xllcorner"));
                }
                h.x = Some((number("xllcorner")?, key == "xllcenter"));
            }
            "yllcorner" | "yllcenter" => {
                if h.y.is_some() {
                    return Err(dup("yllcorner"));
                }
                h.y = Some((number("yllcorner")?, key == "yllcenter"));
            }
            "cellsize" => {
                if h.cell.is_some() {
                    return Err(dup("cellsize"));
                }
                let c = number("cellsize")?;
                if !(c > 0.0) {
                    return Err(AscError::BadHeader {
                        line: n,
                        key: "cellsize",
                        expected: "a size above 0",
                        value,
                    });
                }
                h.cell = Some(c);
            }
            "nodata_value" => {
                if h.nodata.is_some() {
                    return Err(dup("NODATA_value"));
                }
                h.nodata = Some(number("NODATA_value")?);
            }
            _ => {
                return Err(AscError::UnknownHeader {
                    line: n,
                    word: word.chars().take(40).collect(),
                });
            }
        }
    }
    let cols = h.cols.ok_or(AscError::MissingHeader("ncols"))?;
    let rows = h.rows.ok_or(AscError::MissingHeader("nrows"))?;
    let (x, x_centre) = h.x.ok_or(AscError::MissingHeader("xllcorner"))?;
    let (y, y_centre) = h.y.ok_or(AscError::MissingHeader("yllcorner"))?;
    let cell = h.cell.ok_or(AscError::MissingHeader("cellsize"))?;
    if cols.checked_mul(rows).is_none_or(|n| n > MAX_CELLS) {
        return Err(AscError::TooLarge { cols, rows });
    }
    // (never more than the text can hold: a header that promises millions of cells in a short
    // file costs nothing before its rows are found missing)
    let mut depths = Vec::with_capacity((cols * rows).min(text.len() / 2 + 1));
    let mut got = 0;
    for (n, line) in lines {
        if got == rows {
            return Err(AscError::ExtraRow { line: n, rows });
        }
        let mut k = 0;
        for word in line.split_whitespace() {
            k += 1;
            if k > cols {
                continue; // counted for the error below, not stored
            }
            let v: f64 = word.parse().map_err(|_| AscError::BadNumber {
                line: n,
                col: k,
                text: word.chars().take(40).collect(),
            })?;
            if !v.is_finite() {
                return Err(AscError::NotFinite {
                    line: n,
                    col: k,
                    text: word.chars().take(40).collect(),
                });
            }
            depths.push(if h.nodata == Some(v) { f64::NAN } else { v });
        }
        if k != cols {
            return Err(AscError::RowLength {
                line: n,
                row: got + 1,
                got: k,
                cols,
            });
        }
        got += 1;
    }
    if got < rows {
        return Err(AscError::MissingRows { got, rows });
    }
    let half = |centre: bool| if centre { 0.0 } else { cell / 2.0 };
    Ok(Bathymetry {
        cols,
        rows,
        cell,
        sw_centre: Vec2::new(x + half(x_centre), y + half(y_centre)),
        depths,
    })
}

/// Writes a grid as an ESRI ASCII file (corner registration, NODATA as -9999, or the first of
/// -10000, -10001, … that no cell holds), which [`parse_asc`] reads back to the same grid.
pub fn write_asc(g: &Bathymetry) -> String {
    use std::fmt::Write as _;
    let (lo, _) = g.extent();
    // whole numbers this small are exact, so one that no depth equals stays distinct from
    // every depth however large; of `n` depths, one of the first `n + 1` candidates is free
    let taken: std::collections::HashSet<u64> = g
        .depths
        .iter()
        .filter(|d| d.is_finite())
        .map(|d| d.to_bits())
        .collect();
    let nodata = (0..)
        .map(|k| -9999.0 - f64::from(k))
        .find(|v: &f64| !taken.contains(&v.to_bits()))
        .expect("a free NODATA value among the first n + 1");
    let mut s = format!(
        "ncols {}\nnrows {}\nxllcorner {}\nyllcorner {}\ncellsize {}\nNODATA_value {nodata}\n",
        g.cols, g.rows, lo.x, lo.y, g.cell
    );
    for r in 0..g.rows {
        for c in 0..g.cols {
            let v = g.at_cell(r, c);
            if c > 0 {
                s.push(' ');
            }
            if v.is_finite() {
                let _ = write!(s, "{v}");
            } else {
                let _ = write!(s, "{nodata}");
            }
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const GRID: &str = "ncols 3\nNROWS 2\nxllcorner 0\nyllcorner 0\ncellsize 10\nNODATA_value -9999\n10 20 -9999\r\n\n30 40 50\n";

    #[test]
    fn reads_a_grid_and_its_nodata() {
        let g = parse_asc(GRID).unwrap();
        assert_eq!((g.cols, g.rows, g.cell), (3, 2, 10.0));
        assert_eq!(g.sw_centre, Vec2::new(5.0, 5.0));
        assert_eq!(g.at_cell(1, 2), 50.0);
        assert!(g.at_cell(0, 2).is_nan());
        assert_eq!(g.depth_at(Vec2::new(5.0, 15.0)), Some(10.0));
        // centre registration
        let c = parse_asc(&GRID.replace("xllcorner 0", "xllcenter 5")).unwrap();
        assert_eq!(c.sw_centre, Vec2::new(5.0, 5.0));
        // written and read back
        assert_eq!(parse_asc(&write_asc(&g)).unwrap().extent(), g.extent());
        let back = parse_asc(&write_asc(&g)).unwrap();
        assert_eq!(back.depths[..2], g.depths[..2]);
        // a cell whose depth is -9999 (dry land that high) is not written as NODATA (the fuzz
        // target's find)
        let land = parse_asc(&GRID.replace("NODATA_value -9999", "NODATA_value -9998")).unwrap();
        assert_eq!(land.at_cell(0, 2), -9999.0);
        let again = parse_asc(&write_asc(&land)).unwrap();
        assert_eq!(again.at_cell(0, 2), -9999.0);
        // nor is a depth so large that one less is the same number, beside a cell of -9999
        // (the fuzz target's second find: NODATA was once taken one below the lowest depth)
        let huge = "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n-9999 -9.5e124\n";
        let g = parse_asc(huge).unwrap();
        let again = parse_asc(&write_asc(&g)).unwrap();
        assert_eq!(again.depths, vec![-9999.0, -9.5e124]);
        // and the first free candidate is taken
        let both = "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n-9999 -10000\n";
        let text = write_asc(&parse_asc(both).unwrap());
        assert!(text.contains("NODATA_value -10001\n"), "{text}");
    }

    #[test]
    fn a_malformed_grid_is_refused_with_its_line_and_reason() {
        let cases: &[(&str, &str)] = &[
            (
                "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 10\n1 2 3\n4 5\n",
                "line 7: row 2 has 2 numbers",
            ),
            (
                "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 10\n1 2 3 4\n4 5 6\n",
                "line 6: row 1 has 4 numbers",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 10\n1 x2\n",
                "line 6, column 2: `x2` is not a number",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 10\n1 NaN\n",
                "line 6, column 2: `NaN` is not a finite depth",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 10\ninf 2\n",
                "line 6, column 1: `inf` is not a finite depth",
            ),
            (
                "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 10\n1 2\n",
                "has 1 rows",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 10\n1 2\n3 4\n",
                "line 7: a row beyond",
            ),
            (
                "nrows 1\nxllcorner 0\nyllcorner 0\ncellsize 10\n1\n",
                "no `ncols`",
            ),
            ("ncols 0\n", "line 1: `ncols` needs a whole number above 0"),
            ("ncols 2\nncols 2\n", "line 2: `ncols` given twice"),
            (
                "ncols 1\ncellsize -1\n",
                "line 2: `cellsize` needs a size above 0",
            ),
            ("ncols 1\nbogus 3\n", "line 2: `bogus` is not a header key"),
            (
                "ncols 100000\nnrows 100000\nxllcorner 0\nyllcorner 0\ncellsize 1\n",
                "more than",
            ),
            ("", "no `ncols`"),
        ];
        for (text, want) in cases {
            let e = parse_asc(text).unwrap_err().to_string();
            assert!(e.contains(want), "{text:?}: {e}");
        }
    }
}
