//! Diamond formations and the neighbour rule (sections 4.2.1-4.2.2).
//!
//! Fish sit on a diamond lattice: column `c` (front = 0) and a lateral
//! position `y` in half-steps (left = smaller `y`). A fish is midway behind
//! two fish of the column ahead, so all fish share the parity of `y + c`.
//! Labels follow section 4.2.2: front to back, left to right (0-based
//! here, 1-based in user-facing output).

use alloc::vec::Vec;

use crate::error::{FormationError, Result};
use crate::graph::Graph;
use crate::limits::check_vertices;

/// The [`FormationError::OffLattice`] reason for a missing column.
const EMPTY_COLUMN: &str = "columns must be 0, 1, ..., m-1 with no empty column";

/// A lattice position: column (front = 0) and lateral half-steps (left < right).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Position {
    /// Column index, 0 at the front.
    pub column: usize,
    /// Lateral position in half-steps, increasing from left to right.
    pub lateral: i64,
}

/// Which fish of the column ahead a fish takes as neighbour. Section 4.2.1
/// uses [`NeighbourRule::FrontLeft`]; the others exist to show why that
/// choice matters (with both front fish, E* of eq. 4.8 is empty).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NeighbourRule {
    /// The front-left fish (column c-1, lateral y-1): section 4.2.1.
    #[default]
    FrontLeft,
    /// The front-right fish (column c-1, lateral y+1).
    FrontRight,
    /// Both front fish.
    BothFront,
}

/// A formation F: fish on the diamond lattice, labelled per section 4.2.2.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Formation {
    positions: Vec<Position>,
    column_starts: Vec<usize>,
}

impl Formation {
    /// A diamond with the given column lengths, front first, each column
    /// centred: lateral positions `-(l-1), -(l-3), ..., l-1`. Consecutive
    /// lengths must differ by an odd number so every fish is midway behind
    /// two lattice sites of the column ahead (e.g. `[2, 3, 4, 3, 2]`, Fig. 4.3).
    pub fn diamond(lengths: &[usize]) -> Result<Self> {
        if lengths.is_empty() || lengths.iter().all(|&l| l == 0) {
            return Err(FormationError::Empty);
        }
        if lengths.contains(&0) {
            return Err(FormationError::OffLattice(
                "a column of a diamond has no fish",
            ));
        }
        let n = lengths.iter().fold(0usize, |acc, &l| acc.saturating_add(l));
        check_vertices(n)?;
        if lengths.windows(2).any(|w| w[0] % 2 == w[1] % 2) {
            return Err(FormationError::OffLattice(
                "consecutive centred columns must differ in length by an odd number (e.g. 2,3,4,3,2); other shapes: Formation::from_positions",
            ));
        }
        let mut positions = Vec::with_capacity(n);
        for (c, &l) in lengths.iter().enumerate() {
            let l = l as i64;
            for k in 0..l {
                positions.push(Position {
                    column: c,
                    lateral: -(l - 1) + 2 * k,
                });
            }
        }
        Self::from_positions(&positions)
    }

    /// A formation from explicit lattice positions (any order; labels are
    /// assigned front to back, left to right). Errors: empty, duplicates,
    /// mixed parity of `column + lateral` (off the lattice), or a column
    /// index with no fish between 0 and the last column.
    pub fn from_positions(positions: &[Position]) -> Result<Self> {
        if positions.is_empty() {
            return Err(FormationError::Empty);
        }
        check_vertices(positions.len())?;
        let mut p: Vec<Position> = positions.to_vec();
        p.sort();
        for w in p.windows(2) {
            if w[0] == w[1] {
                return Err(FormationError::DuplicatePosition {
                    column: w[0].column,
                    lateral: w[0].lateral,
                });
            }
        }
        let parity = (p[0].column as i64 + p[0].lateral).rem_euclid(2);
        if p.iter()
            .any(|q| (q.column as i64 + q.lateral).rem_euclid(2) != parity)
        {
            return Err(FormationError::OffLattice(
                "a fish is not midway behind two sites of the column ahead (parity of column + lateral differs)",
            ));
        }
        let last = p[p.len() - 1].column;
        // Every column 0..=last holds a fish, so there are at most as many
        // columns as fish (checked before allocating per column).
        if last >= p.len() {
            return Err(FormationError::OffLattice(EMPTY_COLUMN));
        }
        let mut column_starts = Vec::with_capacity(last + 2);
        let mut idx = 0;
        for c in 0..=last {
            if idx >= p.len() || p[idx].column != c {
                return Err(FormationError::OffLattice(EMPTY_COLUMN));
            }
            column_starts.push(idx);
            while idx < p.len() && p[idx].column == c {
                idx += 1;
            }
        }
        column_starts.push(p.len());
        Ok(Self {
            positions: p,
            column_starts,
        })
    }

    /// Number of fish n.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Always false: a formation has at least one fish.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Number of columns m.
    pub fn columns(&self) -> usize {
        self.column_starts.len() - 1
    }

    /// The column lengths l_1, ..., l_m.
    pub fn column_lengths(&self) -> Vec<usize> {
        self.column_starts.windows(2).map(|w| w[1] - w[0]).collect()
    }

    /// The positions in label order (label = index, 0-based).
    pub fn positions(&self) -> &[Position] {
        &self.positions
    }

    /// The column of every fish, in label order (the groups of the
    /// Lyapunov functions of section 4.2.2).
    pub fn column_of(&self) -> Vec<usize> {
        self.positions.iter().map(|p| p.column).collect()
    }

    /// The label (0-based) of the fish at `pos`, if any.
    pub fn label_of(&self, pos: Position) -> Option<usize> {
        if pos.column >= self.columns() {
            return None;
        }
        let (a, b) = (
            self.column_starts[pos.column],
            self.column_starts[pos.column + 1],
        );
        self.positions[a..b]
            .binary_search_by(|q| q.lateral.cmp(&pos.lateral))
            .ok()
            .map(|k| a + k)
    }

    /// The neighbour sets N_i of section 4.2.1 (0-based, ascending): the
    /// adjacent fish of the same column on both sides (lateral +-2) and
    /// the front-left fish of the column ahead.
    pub fn neighbour_lists(&self) -> Vec<Vec<usize>> {
        self.neighbour_lists_with(NeighbourRule::FrontLeft)
    }

    /// The neighbour sets under another rule of the column-ahead neighbour.
    pub fn neighbour_lists_with(&self, rule: NeighbourRule) -> Vec<Vec<usize>> {
        self.positions
            .iter()
            .map(|p| {
                let mut v = Vec::with_capacity(4);
                if p.column > 0 {
                    let ahead = |dy: i64| Position {
                        column: p.column - 1,
                        lateral: p.lateral + dy,
                    };
                    let fronts: &[i64] = match rule {
                        NeighbourRule::FrontLeft => &[-1],
                        NeighbourRule::FrontRight => &[1],
                        NeighbourRule::BothFront => &[-1, 1],
                    };
                    for &dy in fronts {
                        if let Some(j) = self.label_of(ahead(dy)) {
                            v.push(j);
                        }
                    }
                }
                for dy in [-2, 2] {
                    if let Some(j) = self.label_of(Position {
                        column: p.column,
                        lateral: p.lateral + dy,
                    }) {
                        v.push(j);
                    }
                }
                v.sort_unstable();
                v
            })
            .collect()
    }

    /// The graph G of section 4.2.1: edge (i, j) iff i in N_j.
    pub fn graph(&self) -> Graph {
        self.graph_with(NeighbourRule::FrontLeft)
    }

    /// The graph under another neighbour rule.
    pub fn graph_with(&self, rule: NeighbourRule) -> Graph {
        Graph::from_sorted_lists(&self.neighbour_lists_with(rule))
    }
}
