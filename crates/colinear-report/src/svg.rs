//! Small SVG helpers: a world-to-drawing transform, error ellipses,
//! arrows, scale bars. Drawing y grows downwards; world y (north, photo y)
//! grows upwards, so the transform flips it.

use maud::{html, Markup};

/// Maps a world rectangle onto a drawing of `width × height` pixels with
/// a margin, keeping the aspect ratio (one scale for x and y).
#[derive(Debug, Clone, Copy)]
pub struct Frame {
    x0: f64,
    y1: f64,
    scale: f64,
    margin: f64,
    /// Drawing width in px.
    pub width: f64,
    /// Drawing height in px.
    pub height: f64,
}

impl Frame {
    /// A frame showing `[xmin, xmax] × [ymin, ymax]` in at most `width` px.
    pub fn new(xmin: f64, xmax: f64, ymin: f64, ymax: f64, width: f64, margin: f64) -> Frame {
        let dx = (xmax - xmin).max(1e-9);
        let dy = (ymax - ymin).max(1e-9);
        let scale = (width - 2.0 * margin) / dx;
        let height = (dy * scale + 2.0 * margin).min(width * 1.4).max(80.0);
        let scale = scale.min((height - 2.0 * margin) / dy);
        Frame {
            x0: xmin,
            y1: ymax,
            scale,
            margin,
            width,
            height,
        }
    }

    /// Pixels per world unit.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Drawing coordinates of a world point.
    pub fn map(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.margin + (x - self.x0) * self.scale,
            self.margin + (self.y1 - y) * self.scale,
        )
    }
}

/// Semi-axes and orientation (radians, from world x towards world y) of
/// the ellipse of a 2×2 covariance `[[sxx, sxy], [sxy, syy]]`.
pub fn ellipse_axes(sxx: f64, sxy: f64, syy: f64) -> (f64, f64, f64) {
    let tr = 0.5 * (sxx + syy);
    let d = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    let (l1, l2) = ((tr + d).max(0.0), (tr - d).max(0.0));
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    (l1.sqrt(), l2.sqrt(), angle)
}

/// One decimal, as every drawing coordinate is written.
pub fn px(v: f64) -> String {
    format!("{v:.1}")
}

/// An ellipse element at world (x, y), axes exaggerated by `factor`.
pub fn ellipse(f: &Frame, x: f64, y: f64, cov: (f64, f64, f64), factor: f64, class: &str) -> Markup {
    let (a, b, angle) = ellipse_axes(cov.0, cov.1, cov.2);
    let (cx, cy) = f.map(x, y);
    let (rx, ry) = (a * factor * f.scale(), b * factor * f.scale());
    html! {
        @if rx.is_finite() && ry.is_finite() && rx > 0.05 {
            ellipse class=(class) cx=(px(cx)) cy=(px(cy)) rx=(format!("{rx:.2}")) ry=(format!("{ry:.2}"))
                transform=(format!("rotate({:.2} {cx:.1} {cy:.1})", -angle.to_degrees())) {}
        }
    }
}

/// A line with an arrow head from (x, y) along (dx, dy), drawing units.
pub fn arrow(x: f64, y: f64, dx: f64, dy: f64, class: &str) -> Markup {
    let len = dx.hypot(dy);
    if len.is_nan() || len <= 0.3 {
        return html! {};
    }
    let (ux, uy) = (dx / len, dy / len);
    let (hx, hy) = (x + dx, y + dy);
    let head = 4.0f64.min(0.4 * len);
    let (l1x, l1y) = (hx - head * (ux - 0.5 * uy), hy - head * (uy + 0.5 * ux));
    let (l2x, l2y) = (hx - head * (ux + 0.5 * uy), hy - head * (uy - 0.5 * ux));
    html! {
        path class=(class) d=(format!("M{x:.1},{y:.1} L{hx:.1},{hy:.1} M{l1x:.1},{l1y:.1} L{hx:.1},{hy:.1} L{l2x:.1},{l2y:.1}")) {}
    }
}

/// A "nice" round length near `target` (1, 2 or 5 × 10ⁿ).
pub fn nice(target: f64) -> f64 {
    if target.is_nan() || target <= 0.0 || !target.is_finite() {
        return 1.0;
    }
    let p = 10f64.powf(target.log10().floor());
    let m = target / p;
    let k = if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    k * p
}

/// A scale bar of `length` world units labelled `label`, at the drawing's
/// lower left.
pub fn scale_bar(f: &Frame, length: f64, label: &str) -> Markup {
    let w = length * f.scale();
    let (x, y) = (12.0, f.height - 12.0);
    html! {
        path class="bar" d=(format!("M{x:.1},{y:.1} h{w:.1} M{x:.1},{:.1} v8 M{:.1},{:.1} v8", y - 4.0, x + w, y - 4.0)) {}
        text class="small" x=(px(x)) y=(px(y - 7.0)) { (label) }
    }
}
