//! Directed neighbour graphs (section 4.2.1) in CSR form, and their analyses.
//!
//! Convention of the thesis: vertex i listens to the vertices of N_i, and
//! there is a directed edge (i, j) iff i is in N_j (information flows from
//! i to j). The CSR rows are the in-neighbour lists N_i, which is what the
//! dynamics (4.5) read. The Laplacian is `L = D - A` with `a_ij = 1` iff
//! `j in N_i`, so the linearization at E* is `-gamma L` (Theorem 4.2.4).

use alloc::vec;
use alloc::vec::Vec;

use crate::error::{FormationError, Result};
use crate::limits::{MAX_EDGES, check_vertices};

/// A directed neighbour graph G on vertices 0..n (CSR of the sets N_i).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Graph {
    offsets: Vec<u32>,
    neighbours: Vec<u32>,
    /// ELL copy for the simulators: width = max in-degree (<= [`ELL_MAX`]),
    /// row i = N_i padded with the sentinel index n.
    ell_width: usize,
    ell: Vec<u32>,
}

/// Largest in-degree stored in the padded (ELL) layout used by the
/// simulators; graphs of larger degree use the CSR rows.
pub const ELL_MAX: usize = 4;

impl Graph {
    /// From the neighbour sets N_i (0-based). Duplicates are merged; a
    /// self-loop or an index >= n is an error; n = 0 is [`FormationError::Empty`].
    pub fn from_neighbour_lists<L: AsRef<[usize]>>(lists: &[L]) -> Result<Self> {
        let n = lists.len();
        if n == 0 {
            return Err(FormationError::Empty);
        }
        check_vertices(n)?;
        let edges = lists
            .iter()
            .fold(0usize, |acc, l| acc.saturating_add(l.as_ref().len()));
        if edges > MAX_EDGES {
            return Err(FormationError::TooLarge {
                what: "graph edges",
                n: edges,
                limit: MAX_EDGES,
            });
        }
        let mut sorted: Vec<Vec<usize>> = Vec::with_capacity(n);
        for (i, l) in lists.iter().enumerate() {
            let mut v = l.as_ref().to_vec();
            for &j in &v {
                if j >= n {
                    return Err(FormationError::VertexOutOfRange { index: j, n });
                }
                if j == i {
                    return Err(FormationError::SelfLoop(i));
                }
            }
            v.sort_unstable();
            v.dedup();
            sorted.push(v);
        }
        Ok(Self::from_sorted_lists(&sorted))
    }

    /// From sorted, valid lists (internal).
    pub(crate) fn from_sorted_lists(lists: &[Vec<usize>]) -> Self {
        let mut offsets = Vec::with_capacity(lists.len() + 1);
        let mut neighbours = Vec::with_capacity(lists.iter().map(Vec::len).sum());
        offsets.push(0u32);
        for l in lists {
            neighbours.extend(l.iter().map(|&j| j as u32));
            offsets.push(neighbours.len() as u32);
        }
        let n = lists.len();
        let width = lists.iter().map(Vec::len).max().unwrap_or(0);
        let (ell_width, ell) = if width <= ELL_MAX {
            let mut ell = vec![n as u32; n * width];
            for (i, l) in lists.iter().enumerate() {
                for (k, &j) in l.iter().enumerate() {
                    ell[i * width + k] = j as u32;
                }
            }
            (width, ell)
        } else {
            (usize::MAX, Vec::new())
        };
        Self {
            offsets,
            neighbours,
            ell_width,
            ell,
        }
    }

    /// From directed edges (i, j) of G, i.e. i in N_j (0-based), on n vertices.
    pub fn from_edges(n: usize, edges: &[(usize, usize)]) -> Result<Self> {
        if n == 0 {
            return Err(FormationError::Empty);
        }
        check_vertices(n)?;
        let mut lists = vec![Vec::new(); n];
        for &(i, j) in edges {
            if i >= n || j >= n {
                return Err(FormationError::VertexOutOfRange { index: i.max(j), n });
            }
            lists[j].push(i);
        }
        Self::from_neighbour_lists(&lists)
    }

    /// From an n x n row-major adjacency matrix with `a[i*n + j] = 1` iff
    /// j in N_i (row i lists fish i's neighbours), entries 0 or 1.
    pub fn from_adjacency(n: usize, a: &[f64]) -> Result<Self> {
        if n == 0 {
            return Err(FormationError::Empty);
        }
        check_vertices(n)?;
        // n^2 fits a 64-bit usize below MAX_VERTICES, not a 32-bit one.
        let entries = n.checked_mul(n).ok_or(FormationError::TooLarge {
            what: "adjacency matrix entries",
            n: usize::MAX,
            limit: usize::MAX,
        })?;
        if a.len() != entries {
            return Err(FormationError::SizeMismatch {
                expected: entries,
                got: a.len(),
            });
        }
        let mut lists = vec![Vec::new(); n];
        for (i, list) in lists.iter_mut().enumerate() {
            for j in 0..n {
                let x = a[i * n + j];
                if x == 1.0 {
                    list.push(j);
                } else if x != 0.0 {
                    return Err(FormationError::Parameter {
                        name: "adjacency",
                        reason: "entries must be 0 or 1",
                    });
                }
            }
        }
        Self::from_neighbour_lists(&lists)
    }

    /// Number of vertices n.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Always false (a graph has at least one vertex).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of directed edges.
    pub fn edge_count(&self) -> usize {
        self.neighbours.len()
    }

    /// N_i (0-based, ascending). Panics only if `i >= n` (use [`Graph::len`]).
    pub fn neighbours(&self, i: usize) -> impl ExactSizeIterator<Item = usize> + '_ {
        let (a, b) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
        self.neighbours[a..b].iter().map(|&j| j as usize)
    }

    /// All neighbour sets (0-based).
    pub fn neighbour_lists(&self) -> Vec<Vec<usize>> {
        (0..self.len())
            .map(|i| self.neighbours(i).collect())
            .collect()
    }

    /// CSR arrays (offsets of length n + 1, concatenated N_i).
    pub fn csr(&self) -> (&[u32], &[u32]) {
        (&self.offsets, &self.neighbours)
    }

    /// The padded neighbour rows (width, indices; the sentinel index is n),
    /// if the maximal in-degree is at most [`ELL_MAX`].
    pub fn ell(&self) -> Option<(usize, &[u32])> {
        (self.ell_width <= ELL_MAX).then_some((self.ell_width, &self.ell[..]))
    }

    /// The directed edges (i, j) of G (i in N_j), sorted by j then i.
    pub fn edges(&self) -> Vec<(usize, usize)> {
        let mut e = Vec::with_capacity(self.edge_count());
        for j in 0..self.len() {
            for i in self.neighbours(j) {
                e.push((i, j));
            }
        }
        e
    }

    /// Out-adjacency in CSR: for each i the j with i in N_j.
    fn out_csr(&self) -> (Vec<u32>, Vec<u32>) {
        let n = self.len();
        let mut deg = vec![0u32; n + 1];
        for &i in &self.neighbours {
            deg[i as usize + 1] += 1;
        }
        for k in 0..n {
            deg[k + 1] += deg[k];
        }
        let mut fill = deg.clone();
        let mut out = vec![0u32; self.neighbours.len()];
        for j in 0..n {
            for i in self.neighbours(j) {
                out[fill[i] as usize] = j as u32;
                fill[i] += 1;
            }
        }
        (deg, out)
    }

    /// Strongly connected components (iterative Tarjan) following the edges
    /// (i, j). Returns the component of every vertex, numbered in
    /// topological order of the condensation (information flows from lower
    /// to higher numbers), and the number of components.
    pub fn strongly_connected_components(&self) -> (Vec<usize>, usize) {
        let n = self.len();
        let (off, out) = self.out_csr();
        const UNSEEN: usize = usize::MAX;
        let mut index = vec![UNSEEN; n];
        let mut low = vec![0usize; n];
        let mut on_stack = vec![false; n];
        let mut stack = Vec::new();
        let mut comp = vec![UNSEEN; n];
        let mut ncomp = 0;
        let mut next = 0;
        let mut call: Vec<(usize, usize)> = Vec::new();
        for root in 0..n {
            if index[root] != UNSEEN {
                continue;
            }
            call.push((root, off[root] as usize));
            index[root] = next;
            low[root] = next;
            next += 1;
            stack.push(root);
            on_stack[root] = true;
            while let Some(&mut (v, ref mut e)) = call.last_mut() {
                if *e < off[v + 1] as usize {
                    let w = out[*e] as usize;
                    *e += 1;
                    if index[w] == UNSEEN {
                        index[w] = next;
                        low[w] = next;
                        next += 1;
                        stack.push(w);
                        on_stack[w] = true;
                        call.push((w, off[w] as usize));
                    } else if on_stack[w] {
                        low[v] = low[v].min(index[w]);
                    }
                } else {
                    call.pop();
                    if let Some(&(u, _)) = call.last() {
                        low[u] = low[u].min(low[v]);
                    }
                    if low[v] == index[v] {
                        while let Some(w) = stack.pop() {
                            on_stack[w] = false;
                            comp[w] = ncomp;
                            if w == v {
                                break;
                            }
                        }
                        ncomp += 1;
                    }
                }
            }
        }
        // Tarjan emits components in reverse topological order.
        for c in comp.iter_mut() {
            *c = ncomp - 1 - *c;
        }
        (comp, ncomp)
    }

    /// The root set: vertices that can reach every other vertex along the
    /// edges (i, j). Non-empty iff G contains a spanning tree (the
    /// hypothesis of Theorems 4.2.4-4.2.5); it is then the unique source
    /// component of the condensation. Ascending, 0-based.
    pub fn root_set(&self) -> Vec<usize> {
        let (comp, ncomp) = self.strongly_connected_components();
        let mut has_in = vec![false; ncomp];
        for j in 0..self.len() {
            for i in self.neighbours(j) {
                if comp[i] != comp[j] {
                    has_in[comp[j]] = true;
                }
            }
        }
        let sources: Vec<usize> = (0..ncomp).filter(|&c| !has_in[c]).collect();
        if sources.len() != 1 {
            return Vec::new();
        }
        (0..self.len()).filter(|&v| comp[v] == sources[0]).collect()
    }

    /// Whether G contains a spanning tree (some vertex reaches all others).
    pub fn has_spanning_tree(&self) -> bool {
        !self.root_set().is_empty()
    }

    /// Whether G is connected in the thesis's sense (section 4.2.1: every
    /// vertex reaches every other), i.e. strongly connected.
    pub fn is_connected(&self) -> bool {
        self.strongly_connected_components().1 == 1
    }

    /// Whether the underlying undirected graph is connected.
    pub fn is_weakly_connected(&self) -> bool {
        self.components_undirected().1 == 1
    }

    fn components_undirected(&self) -> (Vec<usize>, usize) {
        let n = self.len();
        let (off, out) = self.out_csr();
        let mut comp = vec![usize::MAX; n];
        let mut nc = 0;
        let mut queue = Vec::new();
        for s in 0..n {
            if comp[s] != usize::MAX {
                continue;
            }
            comp[s] = nc;
            queue.push(s);
            while let Some(v) = queue.pop() {
                let outs = out[off[v] as usize..off[v + 1] as usize]
                    .iter()
                    .map(|&w| w as usize);
                for w in self.neighbours(v).chain(outs) {
                    if comp[w] == usize::MAX {
                        comp[w] = nc;
                        queue.push(w);
                    }
                }
            }
            nc += 1;
        }
        (comp, nc)
    }

    /// A consistent two-colouring sigma (0/1 per vertex) of the undirected
    /// graph, if one exists: then `theta_i = c + pi sigma_i` lies in E* of
    /// eq. (4.8), and E* is non-empty iff such a colouring exists. Each
    /// weak component's lowest vertex gets colour 0.
    pub fn two_colouring(&self) -> Option<Vec<u8>> {
        let n = self.len();
        let (off, out) = self.out_csr();
        let mut col = vec![u8::MAX; n];
        let mut queue = Vec::new();
        for s in 0..n {
            if col[s] != u8::MAX {
                continue;
            }
            col[s] = 0;
            queue.push(s);
            while let Some(v) = queue.pop() {
                let outs = out[off[v] as usize..off[v + 1] as usize]
                    .iter()
                    .map(|&w| w as usize);
                for w in self.neighbours(v).chain(outs) {
                    if col[w] == u8::MAX {
                        col[w] = 1 - col[v];
                        queue.push(w);
                    } else if col[w] == col[v] {
                        return None;
                    }
                }
            }
        }
        Some(col)
    }

    /// Whether the antiphase set E* of eq. (4.8) is non-empty.
    pub fn antiphase_set_nonempty(&self) -> bool {
        self.two_colouring().is_some()
    }

    /// A point of E*: `theta*_i = base + pi sigma_i` for the two-colouring
    /// sigma, or [`FormationError::NoAntiphaseState`].
    pub fn antiphase_point(&self, base: f64) -> Result<Vec<f64>> {
        let col = self
            .two_colouring()
            .ok_or(FormationError::NoAntiphaseState)?;
        Ok(col
            .iter()
            .map(|&c| base + core::f64::consts::PI * f64::from(c))
            .collect())
    }

    /// The Laplacian L = D - A in CSR form: per row i the diagonal |N_i|
    /// and -1 at each j in N_i (Theorem 4.2.4).
    pub fn laplacian_row(&self, i: usize) -> (f64, impl Iterator<Item = (usize, f64)> + '_) {
        (
            self.neighbours(i).len() as f64,
            self.neighbours(i).map(|j| (j, -1.0)),
        )
    }

    /// The subgraph induced by `vertices` (ascending or not), relabelled
    /// 0..k in the given order; edges to outside vertices are dropped.
    pub fn induced(&self, vertices: &[usize]) -> Result<Self> {
        let mut map = vec![usize::MAX; self.len()];
        for (k, &v) in vertices.iter().enumerate() {
            if v >= self.len() {
                return Err(FormationError::VertexOutOfRange {
                    index: v,
                    n: self.len(),
                });
            }
            map[v] = k;
        }
        let lists: Vec<Vec<usize>> = vertices
            .iter()
            .map(|&v| {
                self.neighbours(v)
                    .filter(|&j| map[j] != usize::MAX)
                    .map(|j| map[j])
                    .collect()
            })
            .collect();
        Self::from_neighbour_lists(&lists)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constructors_agree_and_validate() {
        let g1 = Graph::from_neighbour_lists(&[vec![1], vec![0, 2], vec![]]).unwrap();
        let g2 = Graph::from_edges(3, &[(1, 0), (0, 1), (2, 1)]).unwrap();
        let a = [0., 1., 0., 1., 0., 1., 0., 0., 0.];
        let g3 = Graph::from_adjacency(3, &a).unwrap();
        assert_eq!(g1, g2);
        assert_eq!(g1, g3);
        assert_eq!(g1.edges(), vec![(1, 0), (0, 1), (2, 1)]);
        assert!(matches!(
            Graph::from_neighbour_lists::<Vec<usize>>(&[]),
            Err(FormationError::Empty)
        ));
        assert!(matches!(
            Graph::from_neighbour_lists(&[vec![0]]),
            Err(FormationError::SelfLoop(0))
        ));
        assert!(Graph::from_neighbour_lists(&[vec![5]]).is_err());
        assert!(Graph::from_edges(2, &[(0, 2)]).is_err());
        assert!(Graph::from_adjacency(2, &[0.0; 3]).is_err());
        assert!(Graph::from_adjacency(2, &[0.0, 0.5, 0.0, 0.0]).is_err());
        assert!(Graph::from_adjacency(2, &[0.0, f64::NAN, 0.0, 0.0]).is_err());
    }

    #[test]
    fn scc_roots_and_colouring() {
        // 0 <-> 1 -> 2 -> 3 -> 2 : root set {0, 1}.
        let g = Graph::from_edges(4, &[(0, 1), (1, 0), (1, 2), (2, 3), (3, 2)]).unwrap();
        let (comp, nc) = g.strongly_connected_components();
        assert_eq!(nc, 2);
        assert!(comp[0] == comp[1] && comp[2] == comp[3] && comp[0] < comp[2]);
        assert_eq!(g.root_set(), vec![0, 1]);
        assert!(g.has_spanning_tree() && !g.is_connected() && g.is_weakly_connected());
        assert_eq!(g.two_colouring(), Some(vec![0, 1, 0, 1]));
        // Two sources: no spanning tree.
        let g = Graph::from_edges(3, &[(0, 2), (1, 2)]).unwrap();
        assert!(g.root_set().is_empty());
        // Odd cycle: E* empty.
        let g = Graph::from_edges(3, &[(0, 1), (1, 2), (2, 0)]).unwrap();
        assert!(g.is_connected() && g.two_colouring().is_none());
        assert!(matches!(
            g.antiphase_point(0.0),
            Err(FormationError::NoAntiphaseState)
        ));
        // Disconnected pieces.
        let g = Graph::from_neighbour_lists(&[vec![], vec![]]).unwrap();
        assert!(!g.has_spanning_tree() && !g.is_weakly_connected());
    }

    #[test]
    fn long_path_scc_no_recursion_overflow() {
        let n = 200_000;
        let lists: Vec<Vec<usize>> = (0..n)
            .map(|i| {
                let mut v = Vec::new();
                if i > 0 {
                    v.push(i - 1);
                }
                if i + 1 < n {
                    v.push(i + 1);
                }
                v
            })
            .collect();
        let g = Graph::from_neighbour_lists(&lists).unwrap();
        assert!(g.is_connected());
        assert_eq!(g.root_set().len(), n);
    }
}
