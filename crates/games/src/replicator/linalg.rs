//! Small dense linear algebra for the exact enumerations of chapter 5
//! (Gaussian elimination with partial pivoting, affine solution sets,
//! vertex enumeration of small polytopes, symmetric eigen-decomposition by
//! cyclic Jacobi). Sizes are tiny (n <= ~10), so clarity wins over speed.

use alloc::vec;
use alloc::vec::Vec;

/// Reduced row echelon form of `rows` (each of length `cols`), in place;
/// returns the pivot columns. Entries below `tol` in magnitude count as zero.
pub(crate) fn rref(rows: &mut [Vec<f64>], cols: usize, tol: f64) -> Vec<usize> {
    let mut pivots = Vec::new();
    let mut r = 0;
    for c in 0..cols {
        if r == rows.len() {
            break;
        }
        let (best, val) = (r..rows.len())
            .map(|i| (i, rows[i][c].abs()))
            .fold((r, -1.0), |acc, x| if x.1 > acc.1 { x } else { acc });
        if val <= tol {
            for row in rows.iter_mut().skip(r) {
                row[c] = 0.0;
            }
            continue;
        }
        rows.swap(r, best);
        let piv = rows[r][c];
        for v in rows[r].iter_mut() {
            *v /= piv;
        }
        let prow = rows[r].clone();
        for (i, row) in rows.iter_mut().enumerate() {
            if i != r {
                let f = row[c];
                if f != 0.0 {
                    for (v, p) in row.iter_mut().zip(&prow) {
                        *v -= f * p;
                    }
                }
            }
        }
        pivots.push(c);
        r += 1;
    }
    pivots
}

/// Solution set of `E x = e` (`E` given as rows of length `n`): `None` if
/// inconsistent, else a particular solution and a basis of the null space
/// (columns as vectors of length `n`).
pub(crate) fn affine_solution(
    e_rows: &[Vec<f64>],
    rhs: &[f64],
    n: usize,
    tol: f64,
) -> Option<(Vec<f64>, Vec<Vec<f64>>)> {
    let mut aug: Vec<Vec<f64>> = e_rows
        .iter()
        .zip(rhs)
        .map(|(r, &b)| {
            let mut v = r.clone();
            v.push(b);
            v
        })
        .collect();
    let pivots = rref(&mut aug, n + 1, tol);
    if pivots.last() == Some(&n) {
        return None;
    }
    let mut x0 = vec![0.0; n];
    for (r, &c) in pivots.iter().enumerate() {
        x0[c] = aug[r][n];
    }
    let free: Vec<usize> = (0..n).filter(|c| !pivots.contains(c)).collect();
    let mut basis = Vec::with_capacity(free.len());
    for &f in &free {
        let mut v = vec![0.0; n];
        v[f] = 1.0;
        for (r, &c) in pivots.iter().enumerate() {
            v[c] = -aug[r][f];
        }
        basis.push(v);
    }
    Some((x0, basis))
}

/// Solves the square system `a x = b` (row-major `n x n`); `None` if
/// singular to `tol`.
pub(crate) fn solve_square(a: &[f64], b: &[f64], n: usize, tol: f64) -> Option<Vec<f64>> {
    let mut m: Vec<f64> = a.to_vec();
    let mut x: Vec<f64> = b.to_vec();
    for c in 0..n {
        let (p, val) = (c..n)
            .map(|i| (i, m[i * n + c].abs()))
            .fold((c, -1.0), |acc, v| if v.1 > acc.1 { v } else { acc });
        if val <= tol {
            return None;
        }
        if p != c {
            for j in 0..n {
                m.swap(c * n + j, p * n + j);
            }
            x.swap(c, p);
        }
        for i in c + 1..n {
            let f = m[i * n + c] / m[c * n + c];
            if f != 0.0 {
                for j in c..n {
                    m[i * n + j] -= f * m[c * n + j];
                }
                x[i] -= f * x[c];
            }
        }
    }
    for c in (0..n).rev() {
        let mut s = x[c];
        for j in c + 1..n {
            s -= m[c * n + j] * x[j];
        }
        x[c] = s / m[c * n + c];
    }
    Some(x)
}

/// Determinant of a row-major `n x n` matrix (elimination with pivoting).
pub(crate) fn det(a: &[f64], n: usize) -> f64 {
    let mut m = a.to_vec();
    let mut d = 1.0;
    for c in 0..n {
        let (p, val) = (c..n)
            .map(|i| (i, m[i * n + c].abs()))
            .fold((c, -1.0), |acc, v| if v.1 > acc.1 { v } else { acc });
        if val == 0.0 {
            return 0.0;
        }
        if p != c {
            for j in 0..n {
                m.swap(c * n + j, p * n + j);
            }
            d = -d;
        }
        d *= m[c * n + c];
        for i in c + 1..n {
            let f = m[i * n + c] / m[c * n + c];
            for j in c..n {
                m[i * n + j] -= f * m[c * n + j];
            }
        }
    }
    d
}

/// Adjugate (transposed cofactor matrix) of a row-major `n x n` matrix.
pub(crate) fn adjugate(a: &[f64], n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![1.0];
    }
    let mut adj = vec![0.0; n * n];
    let mut minor = vec![0.0; (n - 1) * (n - 1)];
    for i in 0..n {
        for j in 0..n {
            let mut idx = 0;
            for r in (0..n).filter(|&r| r != i) {
                for c in (0..n).filter(|&c| c != j) {
                    minor[idx] = a[r * n + c];
                    idx += 1;
                }
            }
            let sign = if (i + j) % 2 == 0 { 1.0 } else { -1.0 };
            // adj[j][i] = cofactor(i, j)
            adj[j * n + i] = sign * det(&minor, n - 1);
        }
    }
    adj
}

/// Eigen-decomposition of a symmetric row-major `n x n` matrix by cyclic
/// Jacobi rotations: returns eigenvalues and eigenvectors (as vectors).
/// Accurate to a few ulps times the matrix norm for the sizes used here.
pub(crate) fn sym_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    let mut m = a.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i * n + j] * m[i * n + j])
            .sum();
        let norm: f64 = m.iter().map(|x| x * x).sum();
        if off <= 1e-30 * norm.max(1e-300) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = m[p * n + q];
                if apq.abs() < 1e-300 {
                    continue;
                }
                let app = m[p * n + p];
                let aqq = m[q * n + q];
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let mkp = m[k * n + p];
                    let mkq = m[k * n + q];
                    m[k * n + p] = c * mkp - s * mkq;
                    m[k * n + q] = s * mkp + c * mkq;
                }
                for k in 0..n {
                    let mpk = m[p * n + k];
                    let mqk = m[q * n + k];
                    m[p * n + k] = c * mpk - s * mqk;
                    m[q * n + k] = s * mpk + c * mqk;
                }
                for k in 0..n {
                    let vkp = v[k * n + p];
                    let vkq = v[k * n + q];
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let vals = (0..n).map(|i| m[i * n + i]).collect();
    let vecs = (0..n)
        .map(|j| (0..n).map(|i| v[i * n + j]).collect())
        .collect();
    (vals, vecs)
}

/// Calls `f` with every subset of `0..n` of size `k` (as a sorted index list).
pub(crate) fn for_each_subset(n: usize, k: usize, mut f: impl FnMut(&[usize])) {
    if k > n {
        return;
    }
    let mut idx: Vec<usize> = (0..k).collect();
    loop {
        f(&idx);
        let mut i = k;
        while i > 0 && idx[i - 1] == n - k + i - 1 {
            i -= 1;
        }
        if i == 0 {
            return;
        }
        idx[i - 1] += 1;
        for j in i..k {
            idx[j] = idx[j - 1] + 1;
        }
    }
}

/// Vertices of the bounded polytope `{t in R^d : c_i . t <= e_i}` by
/// enumerating all `d`-subsets of constraints made tight (exact for the
/// small sizes here; degenerate vertices are deduplicated). Each vertex is
/// returned with the bitmask of constraints tight at it (first 64).
pub(crate) fn polytope_vertices(
    cons: &[(Vec<f64>, f64)],
    d: usize,
    tol: f64,
) -> Vec<(Vec<f64>, u64)> {
    let mut out: Vec<(Vec<f64>, u64)> = Vec::new();
    let feasible = |t: &[f64]| {
        let mut mask = 0u64;
        for (i, (c, e)) in cons.iter().enumerate() {
            let v: f64 = c.iter().zip(t).map(|(a, b)| a * b).sum();
            if v > e + tol {
                return None;
            }
            if v >= e - tol && i < 64 {
                mask |= 1 << i;
            }
        }
        Some(mask)
    };
    if d == 0 {
        if let Some(mask) = feasible(&[]) {
            out.push((Vec::new(), mask));
        }
        return out;
    }
    let mut a = vec![0.0; d * d];
    let mut b = vec![0.0; d];
    for_each_subset(cons.len(), d, |sub| {
        for (r, &ci) in sub.iter().enumerate() {
            a[r * d..(r + 1) * d].copy_from_slice(&cons[ci].0);
            b[r] = cons[ci].1;
        }
        if let Some(t) = solve_square(&a, &b, d, 1e-12)
            && let Some(mask) = feasible(&t)
            && !out
                .iter()
                .any(|(u, _)| u.iter().zip(&t).all(|(x, y)| (x - y).abs() <= 1e3 * tol))
        {
            out.push((t, mask));
        }
    });
    out
}

/// Affine dimension of a point set.
pub(crate) fn affine_dim(points: &[Vec<f64>], tol: f64) -> usize {
    if points.len() <= 1 {
        return 0;
    }
    let n = points[0].len();
    let mut rows: Vec<Vec<f64>> = points[1..]
        .iter()
        .map(|p| p.iter().zip(&points[0]).map(|(a, b)| a - b).collect())
        .collect();
    rref(&mut rows, n, tol).len()
}
