//! Fallible allocation of the critics' buffers: a dimension too large for memory is a
//! [`LstdError::TooLarge`], never an abort or a wrapped-around length.

use faer::Mat;

use crate::LstdError;

/// `rows * cols` zeros, or [`LstdError::TooLarge`] when the product overflows or the
/// allocation fails; `what` and `dim` name the buffer in the error.
pub(crate) fn zeros(
    rows: usize,
    cols: usize,
    what: &'static str,
    dim: usize,
) -> Result<Vec<f64>, LstdError> {
    let too_large = LstdError::TooLarge { what, dim };
    let len = rows.checked_mul(cols).ok_or(too_large.clone())?;
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| too_large)?;
    v.resize(len, 0.0);
    Ok(v)
}

/// A `rows x cols` zero matrix, or [`LstdError::TooLarge`].
pub(crate) fn zero_matrix(
    rows: usize,
    cols: usize,
    what: &'static str,
    dim: usize,
) -> Result<Mat<f64>, LstdError> {
    let too_large = LstdError::TooLarge { what, dim };
    // faer allocates columns of rows padded for alignment: refuse anything whose plain size
    // already exceeds what an allocation may be (isize::MAX bytes).
    let bytes = rows
        .checked_mul(cols)
        .and_then(|n| n.checked_mul(std::mem::size_of::<f64>()))
        .ok_or(too_large.clone())?;
    if bytes > isize::MAX as usize / 2 {
        return Err(too_large);
    }
    let mut m = Mat::new();
    m.try_reserve(rows, cols).map_err(|_| too_large)?;
    m.resize_with(rows, cols, |_, _| 0.0);
    Ok(m)
}
