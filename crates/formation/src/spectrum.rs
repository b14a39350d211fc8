//! The Laplacian spectrum and the linearization of Theorem 4.2.4 (`std`).
//!
//! Theorem 4.2.4 linearizes (4.5) at a point of E* to `theta' = -L (theta -
//! theta*)` (with gain: `-gamma L`). The spectrum is computed sparsely: the
//! strongly connected components in topological order make L block lower
//! triangular (edges between components go one way), so the eigenvalues
//! of L are those of its diagonal blocks. A diamond's blocks are its
//! columns, symmetric tridiagonal (path Laplacian plus the front-left
//! in-degree), solved by implicit QL in O(l^2); other symmetric blocks use
//! nalgebra's symmetric eigensolver, non-symmetric ones its Schur form.

use nalgebra::DMatrix;

use crate::dynamics::PhaseModel;
use crate::error::{FormationError, Result};
use crate::graph::Graph;

/// Largest block (strongly connected component) solved densely.
pub const DENSE_LIMIT: usize = 4096;

/// An eigenvalue `re + i im`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eigenvalue {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

/// The dense Laplacian `L = D - A` (`a_ij = 1` iff j in N_i), n <= [`DENSE_LIMIT`].
pub fn laplacian_dense(graph: &Graph) -> Result<DMatrix<f64>> {
    let n = graph.len();
    if n > DENSE_LIMIT {
        return Err(FormationError::TooLarge {
            what: "dense Laplacian",
            n,
            limit: DENSE_LIMIT,
        });
    }
    let mut l = DMatrix::zeros(n, n);
    for i in 0..n {
        let (d, row) = graph.laplacian_row(i);
        l[(i, i)] = d;
        for (j, v) in row {
            l[(i, j)] += v;
        }
    }
    Ok(l)
}

/// Eigenvalues of a symmetric tridiagonal matrix (diagonal `d`, off-diagonal
/// `e[k]` between k and k+1) by the implicit QL method with Wilkinson shifts.
pub fn tridiagonal_eigenvalues(d: &[f64], e: &[f64]) -> Result<Vec<f64>> {
    let n = d.len();
    if e.len() + 1 != n && !(n == 0 && e.is_empty()) {
        return Err(FormationError::SizeMismatch {
            expected: n.saturating_sub(1),
            got: e.len(),
        });
    }
    let mut d = d.to_vec();
    let mut e: Vec<f64> = e.iter().copied().chain(core::iter::once(0.0)).collect();
    for l in 0..n {
        let mut iter = 0;
        loop {
            let mut m = l;
            while m + 1 < n {
                let dd = d[m].abs() + d[m + 1].abs();
                if e[m].abs() <= f64::EPSILON * dd {
                    break;
                }
                m += 1;
            }
            if m == l {
                break;
            }
            iter += 1;
            if iter > 100 {
                return Err(FormationError::Parameter {
                    name: "tridiagonal",
                    reason: "QL iteration did not converge",
                });
            }
            let mut g = (d[l + 1] - d[l]) / (2.0 * e[l]);
            let mut r = g.hypot(1.0);
            g = d[m] - d[l] + e[l] / (g + r.copysign(g));
            let (mut s, mut c, mut p) = (1.0, 1.0, 0.0);
            let mut i = m;
            let mut early = false;
            while i > l {
                i -= 1;
                let f = s * e[i];
                let b = c * e[i];
                r = f.hypot(g);
                e[i + 1] = r;
                if r == 0.0 {
                    d[i + 1] -= p;
                    e[m] = 0.0;
                    early = true;
                    break;
                }
                s = f / r;
                c = g / r;
                g = d[i + 1] - p;
                r = (d[i] - g) * s + 2.0 * c * b;
                p = s * r;
                d[i + 1] = g + p;
                g = c * r - b;
            }
            if early {
                continue;
            }
            d[l] -= p;
            e[l] = g;
            e[m] = 0.0;
        }
    }
    d.sort_by(f64::total_cmp);
    Ok(d)
}

/// The eigenvalues of L (with multiplicity), sorted by real then imaginary
/// part, via the block-triangular decomposition of the module doc. Errors
/// if a non-tridiagonal block exceeds [`DENSE_LIMIT`].
pub fn laplacian_spectrum(graph: &Graph) -> Result<Vec<Eigenvalue>> {
    let (comp, ncomp) = graph.strongly_connected_components();
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); ncomp];
    for (v, &c) in comp.iter().enumerate() {
        members[c].push(v);
    }
    let mut out = Vec::with_capacity(graph.len());
    let mut pos = vec![usize::MAX; graph.len()];
    for block in &members {
        let k = block.len();
        for (p, &v) in block.iter().enumerate() {
            pos[v] = p;
        }
        // Entries of the block: (row, col, value), plus full in-degrees.
        let mut symmetric = true;
        let mut tridiagonal = true;
        let mut diag = vec![0.0; k];
        let mut off: Vec<(usize, usize)> = Vec::new();
        for (p, &v) in block.iter().enumerate() {
            diag[p] = graph.neighbours(v).len() as f64;
            for j in graph.neighbours(v) {
                if comp[j] == comp[v] {
                    let q = pos[j];
                    off.push((p, q));
                    if p.abs_diff(q) != 1 {
                        tridiagonal = false;
                    }
                    if !graph.neighbours(j).any(|x| x == v) {
                        symmetric = false;
                    }
                }
            }
        }
        if symmetric && tridiagonal {
            let mut e = vec![0.0; k.saturating_sub(1)];
            for &(p, q) in &off {
                e[p.min(q)] = -1.0;
            }
            for x in tridiagonal_eigenvalues(&diag, &e)? {
                out.push(Eigenvalue { re: x, im: 0.0 });
            }
        } else {
            if k > DENSE_LIMIT {
                return Err(FormationError::TooLarge {
                    what: "strongly connected component for the dense eigensolver",
                    n: k,
                    limit: DENSE_LIMIT,
                });
            }
            let mut m = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(diag));
            for &(p, q) in &off {
                m[(p, q)] -= 1.0;
            }
            if symmetric {
                for x in m.symmetric_eigenvalues().iter() {
                    out.push(Eigenvalue { re: *x, im: 0.0 });
                }
            } else {
                for z in m.complex_eigenvalues().iter() {
                    out.push(Eigenvalue { re: z.re, im: z.im });
                }
            }
        }
    }
    out.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    Ok(out)
}

/// The slowest decay rate of the linearization `-gamma L` at E*: gamma
/// times the smallest real part among the eigenvalues of L with
/// |lambda| > 1e-9 (Theorem 4.2.4: all positive under a spanning tree).
/// `None` if every eigenvalue is zero.
pub fn slowest_rate(spectrum: &[Eigenvalue], gamma: f64) -> Option<f64> {
    spectrum
        .iter()
        .filter(|z| z.re.hypot(z.im) > 1e-9)
        .map(|z| z.re)
        .min_by(f64::total_cmp)
        .map(|re| gamma * re)
}

/// The Jacobian of eq. (4.4) at `theta`: `J_ii = gamma sum_j cos(theta_i -
/// theta_j)`, `J_ij = -gamma cos(theta_i - theta_j)` (j in N_i). At a point
/// of E* it equals `-gamma L` (Theorem 4.2.4).
pub fn jacobian(model: &PhaseModel, theta: &[f64]) -> Result<DMatrix<f64>> {
    model.check_phases(theta)?;
    let n = model.len();
    if n > DENSE_LIMIT {
        return Err(FormationError::TooLarge {
            what: "dense Jacobian",
            n,
            limit: DENSE_LIMIT,
        });
    }
    let g = model.law().gamma();
    let mut jm = DMatrix::zeros(n, n);
    for i in 0..n {
        for j in model.graph().neighbours(i) {
            let c = g * (theta[i] - theta[j]).cos();
            jm[(i, i)] += c;
            jm[(i, j)] -= c;
        }
    }
    Ok(jm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ql_matches_path_laplacian_closed_form() {
        // Path P_n: eigenvalues 2 - 2 cos(k pi / n), k = 0..n-1.
        let n = 50;
        let mut d = vec![2.0; n];
        d[0] = 1.0;
        d[n - 1] = 1.0;
        let ev = tridiagonal_eigenvalues(&d, &vec![-1.0; n - 1]).unwrap();
        let mut exact: Vec<f64> = (0..n)
            .map(|k| 2.0 - 2.0 * (k as f64 * core::f64::consts::PI / n as f64).cos())
            .collect();
        exact.sort_by(f64::total_cmp);
        for (a, b) in ev.iter().zip(&exact) {
            assert!((a - b).abs() < 1e-12, "{a} {b}");
        }
    }

    #[test]
    fn ql_matches_nalgebra() {
        let d: Vec<f64> = (0..30).map(|i| ((i * 7919) % 13) as f64 / 3.0).collect();
        let e: Vec<f64> = (0..29)
            .map(|i| ((i * 104729) % 11) as f64 / 5.0 - 1.0)
            .collect();
        let mut m = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d.clone()));
        for (k, &x) in e.iter().enumerate() {
            m[(k, k + 1)] = x;
            m[(k + 1, k)] = x;
        }
        let mut na: Vec<f64> = m.symmetric_eigenvalues().iter().copied().collect();
        na.sort_by(f64::total_cmp);
        let ql = tridiagonal_eigenvalues(&d, &e).unwrap();
        for (a, b) in ql.iter().zip(&na) {
            assert!((a - b).abs() < 1e-10);
        }
    }

    #[test]
    fn block_spectrum_equals_dense_spectrum() {
        // A non-symmetric strongly connected piece feeding a path.
        let g = Graph::from_edges(
            6,
            &[
                (0, 1),
                (1, 2),
                (2, 0),
                (2, 3),
                (3, 4),
                (4, 3),
                (4, 5),
                (5, 4),
                (0, 5),
            ],
        )
        .unwrap();
        let blocks = laplacian_spectrum(&g).unwrap();
        let dense = laplacian_dense(&g).unwrap().complex_eigenvalues();
        let mut d: Vec<(f64, f64)> = dense.iter().map(|z| (z.re, z.im)).collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        assert_eq!(blocks.len(), d.len());
        for (a, b) in blocks.iter().zip(&d) {
            assert!(
                (a.re - b.0).abs() < 1e-9 && (a.im - b.1).abs() < 1e-9,
                "{a:?} {b:?}"
            );
        }
        assert!(slowest_rate(&blocks, 2.0).unwrap() > 0.0);
    }
}
