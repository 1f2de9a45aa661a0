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
    /// cell centres; None outside the rectangle of the cell centres (the
    /// outer half-cell on every side: no height is extrapolated, west or
    /// east, north or south) or next to no-data.
    pub fn height(&self, x: f64, y: f64) -> Option<f64> {
        let fj = (x - self.x_ll) / self.cell - 0.5;
        let fi = (self.nrows as f64 - 0.5) - (y - self.y_ll) / self.cell;
        let inside = |f: f64, n: usize| f.is_finite() && f >= 0.0 && f <= (n as f64 - 1.0);
        if !(inside(fj, self.ncols) && inside(fi, self.nrows)) {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// 3 x 4 cells of 10 m from (100, 200): centres x 105..135, y 205..225.
    fn grid() -> GridDtm {
        GridDtm {
            ncols: 4,
            nrows: 3,
            x_ll: 100.0,
            y_ll: 200.0,
            cell: 10.0,
            heights: (0..12).map(|k| Some(k as f64)).collect(),
        }
    }

    /// #14 item 7: the four borders alike. Heights on the centres'
    /// rectangle, corners included; none in the outer half-cell of any
    /// side (east and south were extrapolated flat, west and north refused).
    #[test]
    fn every_border_and_corner_ends_at_the_cell_centres() {
        let g = grid();
        // Corners of the centres' rectangle: the corner cells' heights.
        assert_eq!(g.height(105.0, 225.0), Some(0.0)); // north-west
        assert_eq!(g.height(135.0, 225.0), Some(3.0)); // north-east
        assert_eq!(g.height(105.0, 205.0), Some(8.0)); // south-west
        assert_eq!(g.height(135.0, 205.0), Some(11.0)); // south-east
                                                        // Inside the outer half-cell of each side, and beyond each corner.
        for (x, y) in [
            (102.0, 215.0),
            (138.0, 215.0),
            (120.0, 228.0),
            (120.0, 202.0),
            (102.0, 228.0),
            (138.0, 228.0),
            (102.0, 202.0),
            (138.0, 202.0),
        ] {
            assert_eq!(g.height(x, y), None, "({x}, {y})");
        }
        // On each side's centre line, between its centres: interpolated.
        assert_eq!(g.height(120.0, 225.0), Some(1.5));
        assert_eq!(g.height(120.0, 205.0), Some(9.5));
        assert_eq!(g.height(105.0, 215.0), Some(4.0));
        assert_eq!(g.height(135.0, 215.0), Some(7.0));
    }
}
