//! The compact form of a rollout inside the page: columns of numbers quantised to 16-bit
//! integers (`value = offset + scale * q`), each column stored as the differences of
//! consecutive integers (wrapping, so any sequence survives), little-endian, all columns one
//! after the other, compressed with zlib's deflate and written as base64. The page inflates it
//! with the browser's own `DecompressionStream("deflate")`.
//!
//! Uncompressed a frame costs two bytes per column (38 columns: 76 bytes), so a 13,000-step
//! rollout can never exceed 0.99 MB before compression and 1.32 MB as base64; the differences
//! of a smoothly moving body compress to a fraction of that (`docs/replay.md` has the figures).

use std::io::Write;

use anyhow::{Context, Result, bail, ensure};
use base64::Engine;
use base64::engine::general_purpose::STANDARD;
use flate2::Compression;
use flate2::write::ZlibEncoder;
use serde::Serialize;

/// How one column's numbers map to integers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Column {
    /// The column's name, as the page looks it up.
    pub name: String,
    /// The value of q = 0.
    pub offset: f64,
    /// The value of one unit of q; a value is stored to within half of it.
    pub scale: f64,
}

impl Column {
    /// A column `name` with `offset` and `scale`.
    pub fn new(name: impl Into<String>, offset: f64, scale: f64) -> Self {
        Self {
            name: name.into(),
            offset,
            scale,
        }
    }
}

/// Columns of numbers in compact form.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Encoded {
    /// The columns, in storage order.
    pub columns: Vec<Column>,
    /// Values per column.
    pub rows: usize,
    /// base64 of the deflated differences.
    pub data: String,
}

/// Encodes `values[j]`, the values of column `j`, every column with the same number of rows.
/// A value that is not finite or does not fit the column's 16-bit range is an error that
/// names the column and the row.
pub fn encode(columns: &[Column], values: &[Vec<f64>]) -> Result<Encoded> {
    ensure!(
        columns.len() == values.len(),
        "{} columns described, {} given",
        columns.len(),
        values.len()
    );
    let rows = values.first().map_or(0, Vec::len);
    let mut bytes = Vec::with_capacity(2 * rows * columns.len());
    for (c, v) in columns.iter().zip(values) {
        ensure!(
            v.len() == rows,
            "column {} has {} rows, the first column {rows}",
            c.name,
            v.len()
        );
        let mut previous: i16 = 0;
        for (row, &x) in v.iter().enumerate() {
            let q = ((x - c.offset) / c.scale).round();
            if !(q.is_finite() && (f64::from(i16::MIN)..=f64::from(i16::MAX)).contains(&q)) {
                bail!(
                    "{} = {x} at row {row} does not fit the replay's range {} +- {}",
                    c.name,
                    c.offset,
                    c.scale * f64::from(i16::MAX)
                );
            }
            let q = q as i16;
            bytes.extend_from_slice(&q.wrapping_sub(previous).to_le_bytes());
            previous = q;
        }
    }
    let mut z = ZlibEncoder::new(Vec::new(), Compression::best());
    z.write_all(&bytes).context("compressing the replay")?;
    let deflated = z.finish().context("compressing the replay")?;
    Ok(Encoded {
        columns: columns.to_vec(),
        rows,
        data: STANDARD.encode(deflated),
    })
}

/// The values back, as the page computes them (the inverse of [`encode`] up to quantisation);
/// the reference the tests hold the format to.
#[cfg(test)]
pub fn decode(e: &Encoded) -> Result<Vec<Vec<f64>>> {
    use flate2::read::ZlibDecoder;
    use std::io::Read;
    let deflated = STANDARD
        .decode(&e.data)
        .context("replay data is not base64")?;
    let mut bytes = Vec::new();
    ZlibDecoder::new(deflated.as_slice())
        .read_to_end(&mut bytes)
        .context("replay data does not inflate")?;
    ensure!(
        bytes.len() == 2 * e.rows * e.columns.len(),
        "replay data has {} bytes, expected {}",
        bytes.len(),
        2 * e.rows * e.columns.len()
    );
    let mut chunks = bytes.chunks_exact(2);
    Ok(e.columns
        .iter()
        .map(|c| {
            let mut q: i16 = 0;
            (0..e.rows)
                .map(|_| {
                    let pair = chunks.next().map_or([0, 0], |p| [p[0], p[1]]);
                    q = q.wrapping_add(i16::from_le_bytes(pair));
                    c.offset + c.scale * f64::from(q)
                })
                .collect()
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn values_round_trip_to_within_half_a_unit(
            xs in proptest::collection::vec(-7.5f64..8.5, 1..300),
            ys in proptest::collection::vec(-3.2f64..3.2, 300),
        ) {
            let ys = &ys[..xs.len()];
            let columns = [Column::new("x", 0.5, 2.5e-4), Column::new("angle", 0.0, 1e-4)];
            let e = encode(&columns, &[xs.clone(), ys.to_vec()]).unwrap();
            let back = decode(&e).unwrap();
            prop_assert_eq!(back[0].len(), xs.len());
            for (a, b) in xs.iter().zip(&back[0]) {
                prop_assert!((a - b).abs() <= 0.5 * 2.5e-4 + 1e-12, "{} vs {}", a, b);
            }
            for (a, b) in ys.iter().zip(&back[1]) {
                prop_assert!((a - b).abs() <= 0.5e-4 + 1e-12, "{} vs {}", a, b);
            }
        }
    }

    #[test]
    fn integers_and_jumps_across_the_whole_range_survive_exactly() {
        // Differences of the extremes overflow 16 bits; the wrapping sum undoes them.
        let v = vec![32767.0, -32768.0, 0.0, 32767.0, 1.0, -32768.0, 7.0];
        let e = encode(&[Column::new("flags", 0.0, 1.0)], std::slice::from_ref(&v)).unwrap();
        assert_eq!(decode(&e).unwrap()[0], v);
    }

    #[test]
    fn a_value_out_of_range_names_its_column_and_row() {
        let c = [Column::new("x3", 0.0, 2.5e-4)];
        let err = encode(&c, &[vec![0.0, 1.0, 9.0]]).unwrap_err().to_string();
        assert!(err.contains("x3") && err.contains("row 2"), "{err}");
        let err = encode(&c, &[vec![f64::NAN]]).unwrap_err().to_string();
        assert!(err.contains("x3") && err.contains("row 0"), "{err}");
        let two = [Column::new("a", 0.0, 1.0), Column::new("b", 0.0, 1.0)];
        assert!(encode(&two, &[vec![1.0, 2.0], vec![1.0]]).is_err());
    }
}
