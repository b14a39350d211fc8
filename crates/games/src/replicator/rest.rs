//! All rest points of the replicator dynamics (eq. 5.8): isolated points on
//! every face of the simplex and continua (segments, higher-dimensional
//! pieces), with Nash status, ESS / ES-set classification and Jacobian
//! eigenvalues.
//!
//! On the face spanned by a support `I`, the rest points in its relative
//! interior solve the linear system `sum x = 1`, `(A x)_i = (A x)_{i0}`
//! (`i` in `I`) with `x_i > 0`. Its solution set is an affine subspace; if it
//! is a point with positive coordinates, that is an isolated rest point; if
//! it has dimension `d >= 1` and meets the open face, its closure (a
//! polytope, whose vertices are enumerated exactly) is a continuum. A
//! continuum is split into its Nash part (where no strategy outside `I`
//! earns more, an affine condition) and the rest, as the thesis splits
//! `Phi^7` into `hat Phi^7` and `tilde Phi^7`; for segments every maximal
//! sub-segment of constant Nash status is reported.

use alloc::vec;
use alloc::vec::Vec;

use super::Replicator;
use super::linalg::{affine_dim, affine_solution, polytope_vertices};
use super::stability::{ConeData, tol_for};
use crate::GamesError;
use crate::bimatrix::Matrix;

/// Geometric kind of a set of rest points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RestKind {
    /// A single point.
    Point,
    /// A segment (reported by its two endpoints).
    Segment,
    /// A polytope of dimension >= 2 (reported by its vertices).
    Face,
}

impl RestKind {
    /// `"point"`, `"segment"` or `"face"`.
    pub fn as_str(&self) -> &'static str {
        match self {
            RestKind::Point => "point",
            RestKind::Segment => "segment",
            RestKind::Face => "face",
        }
    }
}

/// Evolutionary-stability class (Defs. 5.2.1, 5.2.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RestClass {
    /// An evolutionarily stable strategy (a point).
    Ess,
    /// An evolutionarily stable set (a closed continuum).
    EsSet,
    /// Neither.
    None,
}

impl RestClass {
    /// `"ESS"`, `"ES set"` or `"none"`.
    pub fn as_str(&self) -> &'static str {
        match self {
            RestClass::Ess => "ESS",
            RestClass::EsSet => "ES set",
            RestClass::None => "none",
        }
    }
}

/// A rest point or a closed piece of a continuum of rest points.
#[derive(Debug, Clone, PartialEq)]
pub struct RestSet {
    /// Point, segment or face.
    pub kind: RestKind,
    /// The support of the face whose relative interior contains the set's
    /// relative interior (0-based strategy indices).
    pub support: Vec<usize>,
    /// Vertices of the closed set (one for a point, two endpoints for a
    /// segment).
    pub vertices: Vec<Vec<f64>>,
    /// Whether every point of the set is a symmetric Nash equilibrium.
    pub nash: bool,
    /// ESS, ES set or neither.
    pub class: RestClass,
    /// Whether every point is neutrally stable (E(p, q) >= E(q, q) near p):
    /// Lyapunov stable under (5.8).
    pub neutrally_stable: bool,
    /// Stable (black circle in Fig. 5.2): a Nash equilibrium that is an ESS,
    /// an ES set, neutrally stable (for a set: at its relative interior), or
    /// a point whose Jacobian eigenvalues all have negative real part.
    pub stable: bool,
    /// Eigenvalues `(re, im)` of the Jacobian on the simplex's tangent space
    /// at the point (at the centroid for a continuum).
    pub eigenvalues: Vec<(f64, f64)>,
    /// For a piece of a continuum: the index (in the returned list) of the
    /// whole continuum it belongs to.
    pub parent: Option<usize>,
}

impl RestSet {
    /// Centroid of the vertices.
    pub fn centroid(&self) -> Vec<f64> {
        centroid(&self.vertices)
    }
}

fn centroid(vs: &[Vec<f64>]) -> Vec<f64> {
    let n = vs[0].len();
    let mut c = vec![0.0; n];
    for v in vs {
        for (ci, vi) in c.iter_mut().zip(v) {
            *ci += vi / vs.len() as f64;
        }
    }
    c
}

/// A continuum in H-form on its face: used for tangent cones.
struct Piece {
    support: Vec<usize>,
    /// Rows `r` with `r . z = 0` on tangent directions (full length n).
    eq: Vec<Vec<f64>>,
    /// Rows `h` with `h . x <= h0` defining the Nash part (full length n).
    ineq: Vec<(Vec<f64>, f64)>,
}

impl Piece {
    fn tangent_contains(&self, p: &[f64], z: &[f64], eps: f64) -> bool {
        let n = p.len();
        let zn = z.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-300);
        let tol = 1e-7 * zn;
        for j in 0..n {
            if !self.support.contains(&j) && z[j].abs() > tol {
                return false;
            }
            if self.support.contains(&j) && p[j] <= eps && z[j] < -tol {
                return false;
            }
        }
        if z.iter().sum::<f64>().abs() > tol {
            return false;
        }
        let dot = |r: &[f64], v: &[f64]| -> f64 { r.iter().zip(v).map(|(a, b)| a * b).sum() };
        for r in &self.eq {
            if dot(r, z).abs() > tol * 10.0 {
                return false;
            }
        }
        for (h, h0) in &self.ineq {
            if dot(h, p) >= h0 - eps * 10.0 && dot(h, z) > tol * 10.0 {
                return false;
            }
        }
        true
    }
}

/// Classifies a closed polytope of rest points given by its vertices.
fn classify_set(a: &Matrix, vertices: &[Vec<f64>], piece: &Piece) -> (bool, bool, bool) {
    // Returns (nash, neutrally_stable, es_set).
    let nash = vertices
        .iter()
        .all(|v| super::stability::is_nash_symmetric(a, v));
    if !nash {
        return (false, false, false);
    }
    let eps = tol_for(a);
    let nv = vertices.len().min(12);
    let mut nss = true;
    let mut es = true;
    for mask in 1u32..(1u32 << nv) {
        let sub: Vec<Vec<f64>> = (0..nv)
            .filter(|i| mask & (1 << i) != 0)
            .map(|i| vertices[i].clone())
            .collect();
        let p = centroid(&sub);
        let Some(cd) = ConeData::new(a, &p) else {
            return (false, false, false);
        };
        if !cd.copositive(false) {
            nss = false;
            es = false;
            break;
        }
        if es {
            for z in cd.zero_set_generators() {
                if !piece.tangent_contains(&p, &z, eps) {
                    es = false;
                    break;
                }
            }
        }
    }
    (true, nss, es)
}

/// Every rest point and continuum of rest points of (5.8) for the square
/// matrix `a` (n <= 10), classified. Isolated points come first on each
/// face, faces in order of increasing size, then pieces of continua after
/// their parent.
pub fn rest_points(a: &Matrix) -> Result<Vec<RestSet>, GamesError> {
    a.require_square()?;
    let n = a.rows();
    if n > 10 {
        return Err(GamesError::InvalidParameter {
            name: "number of strategies",
            reason: "rest-point enumeration supports n <= 10",
        });
    }
    // The rest points and their classes are invariant under a positive
    // rescaling of A (it only rescales time in eq. 5.8), but the tolerances
    // below compare simplex coordinates with `1e-9 * max|a_ij|`. Divide A by
    // a power of two (exact in floating point) so that max|a_ij| < 2, and
    // scale the eigenvalues back at the end: without this, payoffs of order
    // 1e9 lose every interior rest point and 1e300 overflows.
    let factor = pow2_factor(a.scale());
    let scaled;
    let a = if factor > 1.0 {
        let data = a.data().iter().map(|v| v / factor).collect();
        scaled = Matrix::from_row_major(n, n, data)?;
        &scaled
    } else {
        a
    };
    let mut out = rest_points_normalized(a, n)?;
    if factor > 1.0 {
        for r in &mut out {
            for e in &mut r.eigenvalues {
                e.0 *= factor;
                e.1 *= factor;
            }
        }
    }
    Ok(out)
}

/// The largest power of two not above `scale` (1 for `scale <= 1`).
fn pow2_factor(scale: f64) -> f64 {
    let mut f = 1.0_f64;
    while f * 2.0 <= scale {
        f *= 2.0;
    }
    f
}

fn rest_points_normalized(a: &Matrix, n: usize) -> Result<Vec<RestSet>, GamesError> {
    let rep = Replicator::new(a.clone())?;
    let eps = tol_for(a);
    let mut out: Vec<RestSet> = Vec::new();
    let mut faces: Vec<u32> = (1u32..(1u32 << n)).collect();
    faces.sort_by_key(|m| (m.count_ones(), *m));
    for mask in faces {
        let sup: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
        let s = sup.len();
        let i0 = sup[0];
        let mut rows = vec![vec![1.0; s]];
        let mut rhs = vec![1.0];
        let mut eq_full: Vec<Vec<f64>> = Vec::new();
        for &i in &sup[1..] {
            rows.push(sup.iter().map(|&c| a.get(i, c) - a.get(i0, c)).collect());
            rhs.push(0.0);
            eq_full.push((0..n).map(|c| a.get(i, c) - a.get(i0, c)).collect());
        }
        let Some((x0, basis)) = affine_solution(&rows, &rhs, s, eps) else {
            continue;
        };
        let embed = |xs: &[f64]| {
            let mut x = vec![0.0; n];
            for (k, &i) in sup.iter().enumerate() {
                x[i] = xs[k].max(0.0);
            }
            x
        };
        let d = basis.len();
        if d == 0 {
            if x0.iter().all(|&v| v > eps) {
                let x = embed(&x0);
                let nash = super::stability::is_nash_symmetric(a, &x);
                let cd = ConeData::new(a, &x);
                let ess = cd.as_ref().is_some_and(|c| c.copositive(true));
                let nss = cd.as_ref().is_some_and(|c| c.copositive(false));
                let eig = rep.tangent_eigenvalues(&x);
                let hyper_stable = !eig.is_empty() && eig.iter().all(|e| e.0 < -eps);
                out.push(RestSet {
                    kind: RestKind::Point,
                    support: sup.clone(),
                    vertices: vec![x],
                    nash,
                    class: if ess { RestClass::Ess } else { RestClass::None },
                    neutrally_stable: nss,
                    stable: nash && (ess || nss || hyper_stable),
                    eigenvalues: eig,
                    parent: None,
                });
            }
            continue;
        }
        // Continuum: x = x0 + N t, t in R^d, with x >= 0.
        let xt = |t: &[f64]| -> Vec<f64> {
            (0..s)
                .map(|k| x0[k] + basis.iter().zip(t).map(|(b, tt)| b[k] * tt).sum::<f64>())
                .collect()
        };
        let mut cons: Vec<(Vec<f64>, f64)> = (0..s)
            .map(|k| (basis.iter().map(|b| -b[k]).collect(), x0[k]))
            .collect();
        let verts = polytope_vertices(&cons, d, 1e-12);
        if verts.is_empty() {
            continue;
        }
        let vx: Vec<Vec<f64>> = verts.iter().map(|(t, _)| embed(&xt(t))).collect();
        let c = centroid(&vx);
        if !sup.iter().all(|&i| c[i] > eps) {
            continue;
        }
        // g_j(x) = (A x)_j - (A x)_{i0} <= 0 for j outside the support.
        let g_rows: Vec<(Vec<f64>, f64)> = (0..n)
            .filter(|j| !sup.contains(j))
            .map(|j| ((0..n).map(|c| a.get(j, c) - a.get(i0, c)).collect(), 0.0))
            .collect();
        let whole = Piece {
            support: sup.clone(),
            eq: eq_full.clone(),
            ineq: Vec::new(),
        };
        let parent_idx = out.len();
        out.push(make_set(&rep, &vx, &whole, None));
        if out[parent_idx].nash {
            continue;
        }
        let nash_piece = Piece {
            support: sup.clone(),
            eq: eq_full.clone(),
            ineq: g_rows.clone(),
        };
        if d == 1 {
            // Split the segment at the zeros of every g_j.
            let (t_lo, t_hi) = verts
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |acc, v| {
                    (acc.0.min(v.0[0]), acc.1.max(v.0[0]))
                });
            let gval = |g: &(Vec<f64>, f64), t: f64| -> f64 {
                let x = embed(&xt(&[t]));
                g.0.iter().zip(&x).map(|(u, v)| u * v).sum::<f64>()
            };
            let mut cuts = vec![t_lo, t_hi];
            for g in &g_rows {
                let (g0, g1) = (gval(g, 0.0), gval(g, 1.0));
                let slope = g1 - g0;
                if slope.abs() > 1e-14 {
                    let tz = -g0 / slope;
                    if tz > t_lo + 1e-12 && tz < t_hi - 1e-12 {
                        cuts.push(tz);
                    }
                }
            }
            cuts.sort_by(f64::total_cmp);
            let mut pieces: Vec<(f64, f64, bool)> = Vec::new();
            for w in cuts.windows(2) {
                if w[1] - w[0] <= 1e-12 {
                    continue;
                }
                let mid = embed(&xt(&[(w[0] + w[1]) / 2.0]));
                let ne = super::stability::is_nash_symmetric(a, &mid);
                match pieces.last_mut() {
                    Some(last) if last.2 == ne => last.1 = w[1],
                    _ => pieces.push((w[0], w[1], ne)),
                }
            }
            if pieces.len() > 1 {
                for (lo, hi, ne) in pieces {
                    let vs = vec![embed(&xt(&[lo])), embed(&xt(&[hi]))];
                    let pc = if ne { &nash_piece } else { &whole };
                    out.push(make_set(&rep, &vs, pc, Some(parent_idx)));
                }
            }
        } else {
            cons.extend(g_rows.iter().map(|(g, _)| {
                let gx0: f64 = sup.iter().enumerate().map(|(k, &i)| g[i] * x0[k]).sum();
                (
                    basis
                        .iter()
                        .map(|b| sup.iter().enumerate().map(|(k, &i)| g[i] * b[k]).sum())
                        .collect(),
                    -gx0,
                )
            }));
            let nv = polytope_vertices(&cons, d, 1e-12);
            if !nv.is_empty() {
                let vs: Vec<Vec<f64>> = nv.iter().map(|(t, _)| embed(&xt(t))).collect();
                out.push(make_set(&rep, &vs, &nash_piece, Some(parent_idx)));
            }
        }
    }
    Ok(out)
}

fn make_set(rep: &Replicator, vs: &[Vec<f64>], piece: &Piece, parent: Option<usize>) -> RestSet {
    let a = rep.matrix();
    let eps = tol_for(a);
    let dim = affine_dim(vs, 1e-9);
    let kind = match dim {
        0 => RestKind::Point,
        1 => RestKind::Segment,
        _ => RestKind::Face,
    };
    let vertices: Vec<Vec<f64>> = if dim == 0 {
        vec![vs[0].clone()]
    } else {
        vs.to_vec()
    };
    let (nash, nss, es) = classify_set(a, &vertices, piece);
    let class = if es {
        if dim == 0 {
            RestClass::Ess
        } else {
            RestClass::EsSet
        }
    } else {
        RestClass::None
    };
    let c = centroid(&vertices);
    let eig = rep.tangent_eigenvalues(&c);
    // Lyapunov stability of the relative interior (Fig. 5.2's markers).
    let relint_nss = nash && super::stability::is_nss(a, &c);
    let mut out = RestSet {
        kind,
        support: piece.support.clone(),
        vertices,
        nash,
        class,
        neutrally_stable: nss,
        stable: nash && (es || nss || relint_nss),
        eigenvalues: eig,
        parent,
    };
    for v in out.vertices.iter_mut() {
        for x in v.iter_mut() {
            if x.abs() <= eps {
                *x = 0.0;
            }
        }
    }
    out
}
