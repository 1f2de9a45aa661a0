//! The small dense products of the block kernels, with the block sizes the
//! engine meets most (residuals of 2, points of 3, photos of 6, BAL
//! cameras of 9) as compile-time constants — Ceres' template
//! specialisations of its Schur eliminator. With the sizes known, each
//! product unrolls into straight vector code; any other size takes the
//! same loops with run-time bounds. Matrices are row-major slices.

/// `out (p × q) += aᵀ b` with a: m × p, b: m × q.
#[inline(always)]
fn atb_fixed<const M: usize, const P: usize, const Q: usize>(out: &mut [f64], a: &[f64], b: &[f64]) {
    let (out, a, b) = (&mut out[..P * Q], &a[..M * P], &b[..M * Q]);
    for x in 0..P {
        let mut row = [0.0f64; Q];
        for i in 0..M {
            let av = a[i * P + x];
            for y in 0..Q {
                row[y] += av * b[i * Q + y];
            }
        }
        for y in 0..Q {
            out[x * Q + y] += row[y];
        }
    }
}

fn atb_dynamic(out: &mut [f64], a: &[f64], b: &[f64], m: usize, p: usize, q: usize) {
    for i in 0..m {
        let ar = &a[i * p..(i + 1) * p];
        let br = &b[i * q..(i + 1) * q];
        for (x, &av) in ar.iter().enumerate() {
            for (o, &bv) in out[x * q..(x + 1) * q].iter_mut().zip(br) {
                *o += av * bv;
            }
        }
    }
}

/// `out (p × q) += aᵀ b`, a: m × p, b: m × q (row-major).
#[inline(always)]
pub(crate) fn add_atb(out: &mut [f64], a: &[f64], b: &[f64], m: usize, p: usize, q: usize) {
    macro_rules! sizes {
        ($(($m:literal, $p:literal, $q:literal)),*) => {
            match (m, p, q) {
                $(($m, $p, $q) => atb_fixed::<$m, $p, $q>(out, a, b),)*
                _ => atb_dynamic(out, a, b, m, p, q),
            }
        };
    }
    sizes!(
        (2, 3, 3),
        (2, 6, 3),
        (2, 9, 3),
        (2, 6, 6),
        (2, 9, 9),
        (2, 3, 6),
        (2, 3, 9),
        (3, 3, 3)
    )
}

#[inline(always)]
fn av_fixed<const M: usize, const P: usize>(out: &mut [f64], a: &[f64], v: &[f64]) {
    let (out, a, v) = (&mut out[..M], &a[..M * P], &v[..P]);
    for i in 0..M {
        let mut s = 0.0;
        for x in 0..P {
            s += a[i * P + x] * v[x];
        }
        out[i] -= s;
    }
}

/// `out (m) −= a v`, a: m × p (row-major).
#[inline(always)]
pub(crate) fn sub_av(out: &mut [f64], a: &[f64], v: &[f64], m: usize, p: usize) {
    match (m, p) {
        (2, 6) => av_fixed::<2, 6>(out, a, v),
        (2, 9) => av_fixed::<2, 9>(out, a, v),
        (2, 3) => av_fixed::<2, 3>(out, a, v),
        (3, 6) => av_fixed::<3, 6>(out, a, v),
        (3, 9) => av_fixed::<3, 9>(out, a, v),
        (3, 3) => av_fixed::<3, 3>(out, a, v),
        _ => {
            for i in 0..m {
                out[i] -= (0..p).map(|x| a[i * p + x] * v[x]).sum::<f64>();
            }
        }
    }
}

/// `diag (p) += Σᵢ a[i][x]²`, a: m × p: the diagonal of `aᵀa`.
#[inline(always)]
pub(crate) fn add_column_squares(diag: &mut [f64], a: &[f64], m: usize, p: usize) {
    let diag = &mut diag[..p];
    for i in 0..m {
        for (d, v) in diag.iter_mut().zip(&a[i * p..(i + 1) * p]) {
            *d += v * v;
        }
    }
}

/// `out (p × q) −= aᵀ b`, a: m × p, b: m × q (row-major): the Schur
/// update `S_ab −= T_a W_bᵀ` with T and W stored transposed (e × t), so
/// that the inner loop is an axpy over a contiguous row of b.
#[inline(always)]
pub(crate) fn sub_atb(out: &mut [f64], a: &[f64], b: &[f64], m: usize, p: usize, q: usize) {
    macro_rules! sizes {
        ($(($m:literal, $p:literal, $q:literal)),*) => {
            match (m, p, q) {
                $(($m, $p, $q) => atb_fixed_sub::<$m, $p, $q>(out, a, b),)*
                _ => {
                    for i in 0..m {
                        for x in 0..p {
                            let av = a[i * p + x];
                            for y in 0..q {
                                out[x * q + y] -= av * b[i * q + y];
                            }
                        }
                    }
                }
            }
        };
    }
    sizes!((3, 6, 6), (3, 9, 9), (3, 3, 3), (3, 6, 3), (3, 3, 6))
}

#[inline(always)]
fn atb_fixed_sub<const M: usize, const P: usize, const Q: usize>(out: &mut [f64], a: &[f64], b: &[f64]) {
    let (out, a, b) = (&mut out[..P * Q], &a[..M * P], &b[..M * Q]);
    // Row x of out stays in registers while the M rows of b add into it.
    for x in 0..P {
        let mut row = [0.0f64; Q];
        for i in 0..M {
            let av = a[i * P + x];
            for y in 0..Q {
                row[y] += av * b[i * Q + y];
            }
        }
        for y in 0..Q {
            out[x * Q + y] -= row[y];
        }
    }
}

#[inline(always)]
fn mul_left_fixed<const E: usize, const T: usize>(out: &mut [f64], m: &[f64], a: &[f64]) {
    let (out, m, a) = (&mut out[..E * T], &m[..E * E], &a[..E * T]);
    for r in 0..E {
        let mut row = [0.0f64; T];
        for x in 0..E {
            let mv = m[r * E + x];
            for y in 0..T {
                row[y] += mv * a[x * T + y];
            }
        }
        out[r * T..(r + 1) * T].copy_from_slice(&row);
    }
}

/// `out (e × t) = m (e × e) · a (e × t)` (row-major): `Tᵀ = A⁻¹ Wᵀ`.
#[inline(always)]
pub(crate) fn mul_left(out: &mut [f64], m: &[f64], a: &[f64], e: usize, t: usize) {
    match (e, t) {
        (3, 6) => return mul_left_fixed::<3, 6>(out, m, a),
        (3, 9) => return mul_left_fixed::<3, 9>(out, m, a),
        (3, 3) => return mul_left_fixed::<3, 3>(out, m, a),
        _ => {}
    }
    for r in 0..e {
        let o = &mut out[r * t..(r + 1) * t];
        o.fill(0.0);
        for x in 0..e {
            let mv = m[r * e + x];
            for (ov, av) in o.iter_mut().zip(&a[x * t..(x + 1) * t]) {
                *ov += mv * av;
            }
        }
    }
}

#[inline(always)]
fn atv_fixed<const M: usize, const P: usize>(out: &mut [f64], a: &[f64], v: &[f64]) {
    let (out, a, v) = (&mut out[..P], &a[..M * P], &v[..M]);
    for i in 0..M {
        for x in 0..P {
            out[x] += a[i * P + x] * v[i];
        }
    }
}

/// `out (p) += aᵀ v`, a: m × p.
#[inline(always)]
pub(crate) fn add_atv(out: &mut [f64], a: &[f64], v: &[f64], m: usize, p: usize) {
    match (m, p) {
        (2, 3) => atv_fixed::<2, 3>(out, a, v),
        (2, 6) => atv_fixed::<2, 6>(out, a, v),
        (2, 9) => atv_fixed::<2, 9>(out, a, v),
        (3, 3) => atv_fixed::<3, 3>(out, a, v),
        (3, 6) => atv_fixed::<3, 6>(out, a, v),
        (3, 9) => atv_fixed::<3, 9>(out, a, v),
        _ => {
            for i in 0..m {
                for x in 0..p {
                    out[x] += a[i * p + x] * v[i];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pattern(n: usize, k: f64) -> Vec<f64> {
        (0..n).map(|i| ((i as f64 + 1.0) * k).sin()).collect()
    }

    #[test]
    fn fixed_sizes_equal_the_dynamic_loops() {
        for &(m, p, q) in &[
            (2, 3, 3),
            (2, 6, 3),
            (2, 9, 3),
            (2, 6, 6),
            (2, 9, 9),
            (2, 5, 7),
            (3, 3, 3),
        ] {
            let (a, b) = (pattern(m * p, 0.7), pattern(m * q, 1.3));
            let (mut x, mut y) = (pattern(p * q, 0.1), pattern(p * q, 0.1));
            add_atb(&mut x, &a, &b, m, p, q);
            atb_dynamic(&mut y, &a, &b, m, p, q);
            assert!(x.iter().zip(&y).all(|(u, v)| (u - v).abs() < 1e-14));
        }
        for &(m, p, q) in &[(3, 6, 6), (3, 9, 9), (3, 3, 3), (3, 6, 3), (2, 4, 7)] {
            let (a, b) = (pattern(m * p, 0.3), pattern(m * q, 0.9));
            let (mut x, mut y) = (pattern(p * q, 0.2), pattern(p * q, 0.2));
            sub_atb(&mut x, &a, &b, m, p, q);
            atb_dynamic(&mut y, &a, &b, m, p, q);
            let z = pattern(p * q, 0.2);
            // x = z − aᵀb, y = z + aᵀb.
            assert!(x
                .iter()
                .zip(&y)
                .zip(&z)
                .all(|((u, v), w)| (u + v - 2.0 * w).abs() < 1e-13));
        }
        for &(e, t) in &[(3, 6), (3, 9), (3, 3), (2, 5)] {
            let (m, a) = (pattern(e * e, 0.6), pattern(e * t, 1.1));
            let mut x = vec![0.0; e * t];
            mul_left(&mut x, &m, &a, e, t);
            for r in 0..e {
                for c in 0..t {
                    let want: f64 = (0..e).map(|k| m[r * e + k] * a[k * t + c]).sum();
                    assert!((x[r * t + c] - want).abs() < 1e-14);
                }
            }
        }
    }
}
