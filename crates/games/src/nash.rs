//! Nash equilibria of bimatrix games, degenerate games included
//! (section 5.1.2; the snowdrift closed forms 5.2-5.4 are a test).
//!
//! Method: support enumeration in its polyhedral form (the "extreme
//! equilibrium enumeration" of Avis, Rosenberg, Savani and von Stengel,
//! 2010). After shifting payoffs to be positive, the best-response polytopes
//! are `P = {x >= 0 : B^T x <= 1}` and `Q = {y >= 0 : A y <= 1}`; every
//! vertex is found by making each `m`-subset (resp. `n`-subset) of the
//! constraints tight, so degenerate vertices (more tight constraints than
//! the dimension) are found too. A label is a tight constraint; a pair of
//! non-zero vertices `(x, y)` whose labels cover all `m + n` labels is an
//! *extreme equilibrium*. The set of all equilibria is the union of the
//! products `conv(X) x conv(Y)` over the maximal bicliques `(X, Y)` of the
//! bipartite graph of extreme equilibria (the *maximal Nash subsets*), and
//! its connected components are the connected components of that graph.
//! A game with a continuum of equilibria (e.g. the repeated game (5.7), where
//! ALLC and TFT are interchangeable against each other) therefore yields a
//! component with several extreme equilibria, not a list of points.

use alloc::vec::Vec;

use crate::GamesError;
use crate::bimatrix::Bimatrix;
use crate::replicator::linalg::polytope_vertices;

/// An extreme Nash equilibrium (a vertex of a maximal Nash subset).
#[derive(Debug, Clone, PartialEq)]
pub struct ExtremeEquilibrium {
    /// Row player's mixed strategy.
    pub x: Vec<f64>,
    /// Column player's mixed strategy.
    pub y: Vec<f64>,
    /// Expected payoffs (row, column).
    pub payoffs: (f64, f64),
}

/// A maximal Nash subset `conv(xs) x conv(ys)`: every pair of a point of
/// `conv(xs)` and a point of `conv(ys)` is an equilibrium.
#[derive(Debug, Clone, PartialEq)]
pub struct NashSubset {
    /// Vertices of the row player's convex set.
    pub xs: Vec<Vec<f64>>,
    /// Vertices of the column player's convex set.
    pub ys: Vec<Vec<f64>>,
}

/// A connected component of the set of Nash equilibria.
#[derive(Debug, Clone, PartialEq)]
pub struct NashComponent {
    /// Its extreme equilibria.
    pub extreme: Vec<ExtremeEquilibrium>,
    /// Its maximal Nash subsets (their union is the component); left empty
    /// for games whose column polytope has more than 63 vertices, or whose
    /// component has more than 20 row vertices (then only the first 20
    /// are combined).
    pub subsets: Vec<NashSubset>,
}

impl NashComponent {
    /// Whether the component is a single (isolated) equilibrium.
    pub fn is_isolated(&self) -> bool {
        self.extreme.len() == 1
    }
}

/// All Nash equilibria of a bimatrix game, as connected components.
///
/// Exact up to a relative tolerance of `1e-9` of the largest payoff on
/// tight constraints; the number of linear systems solved is
/// `C(m+n, m) + C(m+n, n)`, so it is meant for small games (m, n <= 8).
pub fn equilibria(game: &Bimatrix) -> Result<Vec<NashComponent>, GamesError> {
    let (m, n) = (game.rows(), game.cols());
    if m + n > 20 {
        return Err(GamesError::InvalidParameter {
            name: "game size",
            reason: "enumeration supports m + n <= 20 strategies",
        });
    }
    // Equilibria are invariant under a positive rescaling of each player's
    // payoffs, but the tolerance below compares vertex coordinates (of order
    // 1 / payoff) with `1e-9 * payoff`: divide each matrix by a power of two
    // (exact) so that its largest entry is below 2. Payoffs of the result
    // are computed from the original `game`.
    let normalized = |mat: &crate::bimatrix::Matrix| {
        let mut f = 1.0_f64;
        while f * 2.0 <= mat.scale() {
            f *= 2.0;
        }
        let data = mat.data().iter().map(|v| v / f).collect();
        crate::bimatrix::Matrix::from_row_major(mat.rows(), mat.cols(), data)
    };
    let (a_n, b_n) = (normalized(game.a())?, normalized(game.b())?);
    let (a, b) = (&a_n, &b_n);
    let shift = |mat: &crate::bimatrix::Matrix| {
        let min = mat.data().iter().cloned().fold(f64::INFINITY, f64::min);
        1.0 - min
    };
    let (sa, sb) = (shift(a), shift(b));
    let tol = 1e-9 * a.scale().max(b.scale()).max(sa.abs()).max(sb.abs());
    // P: x in R^m, labels 0..m (x_i = 0), m..m+n ((B^T x)_j = 1).
    let mut pc: Vec<(Vec<f64>, f64)> = Vec::with_capacity(m + n);
    for i in 0..m {
        let mut r = alloc::vec![0.0; m];
        r[i] = -1.0;
        pc.push((r, 0.0));
    }
    for j in 0..n {
        pc.push(((0..m).map(|i| b.get(i, j) + sb).collect(), 1.0));
    }
    // Q: y in R^n, labels 0..m ((A y)_i = 1), m..m+n (y_j = 0).
    let mut qc: Vec<(Vec<f64>, f64)> = Vec::with_capacity(m + n);
    for i in 0..m {
        qc.push(((0..n).map(|j| a.get(i, j) + sa).collect(), 1.0));
    }
    for j in 0..n {
        let mut r = alloc::vec![0.0; n];
        r[j] = -1.0;
        qc.push((r, 0.0));
    }
    let nonzero = |v: &(Vec<f64>, u64)| v.0.iter().any(|&t| t > tol);
    let pv: Vec<(Vec<f64>, u64)> = polytope_vertices(&pc, m, tol)
        .into_iter()
        .filter(nonzero)
        .collect();
    let qv: Vec<(Vec<f64>, u64)> = polytope_vertices(&qc, n, tol)
        .into_iter()
        .filter(nonzero)
        .collect();
    let all: u64 = if m + n == 64 {
        u64::MAX
    } else {
        (1u64 << (m + n)) - 1
    };
    let normalize = |v: &[f64]| {
        let s: f64 = v.iter().sum();
        v.iter().map(|x| (x / s).max(0.0)).collect::<Vec<f64>>()
    };
    let xs: Vec<Vec<f64>> = pv.iter().map(|v| normalize(&v.0)).collect();
    let ys: Vec<Vec<f64>> = qv.iter().map(|v| normalize(&v.0)).collect();
    // Edges of the bipartite graph of extreme equilibria.
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for (i, (_, lx)) in pv.iter().enumerate() {
        for (j, (_, ly)) in qv.iter().enumerate() {
            if lx | ly == all {
                edges.push((i, j));
            }
        }
    }
    // Union-find over x-vertices (0..px) and y-vertices (px..).
    let px = pv.len();
    let mut parent: Vec<usize> = (0..px + qv.len()).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for &(i, j) in &edges {
        let (ri, rj) = (find(&mut parent, i), find(&mut parent, px + j));
        if ri != rj {
            parent[ri] = rj;
        }
    }
    let mut roots: Vec<usize> = Vec::new();
    let mut comps: Vec<NashComponent> = Vec::new();
    for &(i, j) in &edges {
        let r = find(&mut parent, i);
        let idx = match roots.iter().position(|&q| q == r) {
            Some(p) => p,
            None => {
                roots.push(r);
                comps.push(NashComponent {
                    extreme: Vec::new(),
                    subsets: Vec::new(),
                });
                roots.len() - 1
            }
        };
        let (x, y) = (xs[i].clone(), ys[j].clone());
        let payoffs = game.payoffs(&x, &y);
        comps[idx]
            .extreme
            .push(ExtremeEquilibrium { x, y, payoffs });
    }
    // Maximal bicliques per component (brute force over x-vertex subsets;
    // skipped, leaving `subsets` empty, for games with more than 63
    // column-player vertices).
    if qv.len() > 63 {
        return Ok(comps);
    }
    for (ci, &r) in roots.iter().enumerate() {
        let xi: Vec<usize> = (0..px).filter(|&i| find(&mut parent, i) == r).collect();
        let nbr = |i: usize| -> u64 {
            edges
                .iter()
                .filter(|e| e.0 == i)
                .fold(0u64, |acc, e| acc | (1u64 << e.1))
        };
        let nx = xi.len().min(20);
        let mut found: Vec<(u64, u64)> = Vec::new();
        for mask in 1u64..(1u64 << nx) {
            let mut ymask = u64::MAX;
            for (bit, &i) in xi.iter().enumerate().take(nx) {
                if mask & (1 << bit) != 0 {
                    ymask &= nbr(i);
                }
            }
            if ymask == 0 {
                continue;
            }
            // Closure: all x adjacent to every y of ymask.
            let mut closed = 0u64;
            for (bit, &i) in xi.iter().enumerate().take(nx) {
                if nbr(i) & ymask == ymask {
                    closed |= 1 << bit;
                }
            }
            if closed == mask && !found.contains(&(mask, ymask)) {
                found.push((mask, ymask));
            }
        }
        for (mask, ymask) in found {
            let sx = xi
                .iter()
                .enumerate()
                .filter(|(bit, _)| mask & (1 << bit) != 0)
                .map(|(_, &i)| xs[i].clone())
                .collect();
            let sy = (0..qv.len())
                .filter(|j| ymask & (1 << j) != 0)
                .map(|j| ys[j].clone())
                .collect();
            comps[ci].subsets.push(NashSubset { xs: sx, ys: sy });
        }
    }
    Ok(comps)
}

/// Whether `(x, y)` is a Nash equilibrium of `game` to tolerance `tol`
/// (no pure deviation gains more than `tol`).
pub fn is_nash(game: &Bimatrix, x: &[f64], y: &[f64], tol: f64) -> bool {
    let ay = game.a().mul_vec(y);
    let bx = game.b().transpose().mul_vec(x);
    let (u, v) = game.payoffs(x, y);
    ay.iter().all(|&p| p <= u + tol) && bx.iter().all(|&p| p <= v + tol)
}
