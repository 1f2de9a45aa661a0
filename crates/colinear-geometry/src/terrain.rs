//! A terrain model on a regular grid (ESRI ASCII grid registration):
//! heights at cell centres, bilinear interpolation between them.

/// A regular grid of heights.
///
/// Cell (row i, column j), row 0 at the north, has its centre at
/// `(x_ll + (j + ½)·cell, y_ll + (nrows − i − ½)·cell)`; `x_ll, y_ll` is the
/// lower-left corner of the grid (ESRI `xllcorner`, `yllcorner`).
#[derive(Debug, Clone, PartialEq)]
pub struct GridDtm {
    /// Columns.
    pub ncols: usize,
    /// Rows.
    pub nrows: usize,
    /// Lower-left corner x.
    pub x_ll: f64,
    /// Lower-left corner y.
    pub y_ll: f64,
    /// Cell size (object units).
    pub cell: f64,
    /// Heights, row-major from the north; None where no data.
    pub heights: Vec<Option<f64>>,
}

impl GridDtm {
    /// Height at (x, y) by bilinear interpolation of the four surrounding
    /// cell centres; None outside the grid's centres or next to no-data.
    pub fn height(&self, x: f64, y: f64) -> Option<f64> {
        let fj = (x - self.x_ll) / self.cell - 0.5;
        let fi = (self.nrows as f64 - 0.5) - (y - self.y_ll) / self.cell;
        if !(fj.is_finite() && fi.is_finite()) || fj < 0.0 || fi < 0.0 {
            return None;
        }
        let (j0, i0) = (fj.floor() as usize, fi.floor() as usize);
        let (j1, i1) = ((j0 + 1).min(self.ncols - 1), (i0 + 1).min(self.nrows - 1));
        if j0 >= self.ncols || i0 >= self.nrows {
            return None;
        }
        let (tj, ti) = (fj - j0 as f64, fi - i0 as f64);
        let h = |i: usize, j: usize| self.heights.get(i * self.ncols + j).copied().flatten();
        let (a, b, c, d) = (h(i0, j0)?, h(i0, j1)?, h(i1, j0)?, h(i1, j1)?);
        Some((1.0 - ti) * ((1.0 - tj) * a + tj * b) + ti * ((1.0 - tj) * c + tj * d))
    }

    /// Mean of the heights with data.
    pub fn mean_height(&self) -> f64 {
        let v: Vec<f64> = self.heights.iter().flatten().copied().collect();
        if v.is_empty() {
            0.0
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    }

    /// The same grid raised by `dz`.
    pub fn shifted(&self, dz: f64) -> GridDtm {
        GridDtm {
            heights: self.heights.iter().map(|h| h.map(|v| v + dz)).collect(),
            ..self.clone()
        }
    }
}
