//! Masked regions: the layout of the RK4 kernels ([`super::Rk4`],
//! [`super::AngleAdditionRk4`]) over the graph of eq. (4.4).
//!
//! Until round 5 (docs/performance.md) both kernels walked regions of one
//! neighbour pattern; on a diamond lattice every column was one, and the
//! nodes at the column ends (which lack a same-column neighbour) were
//! short irregular runs between them: each column cost a loop set-up, a
//! scalar remainder and two node-by-node rows. A masked region is a run
//! of nodes whose neighbour offsets are all among the region's offsets
//! `d[..m]`; a node without the k-th one has bit k of its mask clear and
//! the loop skips that term. On the diamond this makes the whole lattice
//! after the first column one region.
//!
//! The sums are the CSR rows' sums in row order (ascending neighbour, the
//! ascending offsets of `d`): a skipped term is no operation, so the
//! results are those of the row-by-row loop, bit for bit.

use alloc::vec;
use alloc::vec::Vec;

/// Most offsets of a region (the padded rows' widest, [`crate::graph::ELL_MAX`]).
pub(super) const MAX_OFFSETS: usize = crate::graph::ELL_MAX;

/// A run `start..end` of nodes whose neighbours are among `i + d[k]`,
/// `k < m` (ascending); every read `i + d[k]` of the run is a node.
/// `full`: every node of the run has all `m` (its masks are not read).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct MaskedRegion {
    pub(super) start: u32,
    pub(super) end: u32,
    pub(super) m: u8,
    pub(super) d: [i32; MAX_OFFSETS],
    pub(super) full: bool,
}

/// The masked regions covering `0..n` in order, and every node's mask
/// (bit k: the node has neighbour `i + d[k]` of its region).
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct MaskedPlan {
    pub(super) regions: Vec<MaskedRegion>,
    pub(super) masks: Vec<u8>,
}

/// The offsets of node i's CSR row, ascending; `None` if the row has more
/// than [`MAX_OFFSETS`] entries or is not strictly ascending.
fn row_offsets(offsets: &[u32], nbrs: &[u32], i: usize) -> Option<([i32; MAX_OFFSETS], usize)> {
    let row = &nbrs[offsets[i] as usize..offsets[i + 1] as usize];
    if row.len() > MAX_OFFSETS || row.windows(2).any(|w| w[0] >= w[1]) {
        return None;
    }
    let mut d = [0i32; MAX_OFFSETS];
    for (dk, &j) in d.iter_mut().zip(row) {
        *dk = (i64::from(j) - i as i64) as i32;
    }
    Some((d, row.len()))
}

/// The sorted union of two ascending offset lists, if it has at most
/// [`MAX_OFFSETS`] entries.
fn union(a: &[i32], b: &[i32]) -> Option<([i32; MAX_OFFSETS], usize)> {
    let mut out = [0i32; MAX_OFFSETS];
    let (mut i, mut j, mut m) = (0, 0, 0);
    while i < a.len() || j < b.len() {
        let v = match (a.get(i), b.get(j)) {
            (Some(&x), Some(&y)) if x == y => {
                i += 1;
                j += 1;
                x
            }
            (Some(&x), Some(&y)) if x < y => {
                i += 1;
                x
            }
            (Some(&x), None) => {
                i += 1;
                x
            }
            (_, Some(&y)) => {
                j += 1;
                y
            }
            (None, None) => unreachable!("the loop condition"),
        };
        if m == MAX_OFFSETS {
            return None;
        }
        out[m] = v;
        m += 1;
    }
    Some((out, m))
}

/// The masked plan of the CSR graph (`offsets`, `nbrs`; rows ascending,
/// as [`crate::graph::Graph`] keeps them). Greedy, front to back: a node
/// joins the current region if the union of the offsets is no longer
/// than the longer of the region's and the node's own (masking never adds
/// a term that no node needs) and every read of the grown run is a node.
/// Empty (the kernel then reads the CSR rows) when a row has more than
/// [`MAX_OFFSETS`] entries.
pub(super) fn masked_plan(offsets: &[u32], nbrs: &[u32]) -> MaskedPlan {
    let n = offsets.len().saturating_sub(1);
    let mut rows = Vec::with_capacity(n);
    for i in 0..n {
        match row_offsets(offsets, nbrs, i) {
            Some(r) => rows.push(r),
            None => return MaskedPlan::default(),
        }
    }
    let mut regions: Vec<MaskedRegion> = Vec::new();
    let mut i = 0;
    while i < n {
        let (mut d, mut m) = rows[i];
        let mut e = i + 1;
        while e < n {
            let (de, me) = rows[e];
            let Some((u, mu)) = union(&d[..m], &de[..me]) else {
                break;
            };
            if mu > m.max(me) {
                break;
            }
            // Reads i' + u[k] for i' in i..=e; u is ascending.
            if mu > 0
                && (i as i64 + i64::from(u[0]) < 0 || e as i64 + i64::from(u[mu - 1]) >= n as i64)
            {
                break;
            }
            (d, m) = (u, mu);
            e += 1;
        }
        regions.push(MaskedRegion {
            start: i as u32,
            end: e as u32,
            m: m as u8,
            d,
            full: false,
        });
        i = e;
    }
    let mut masks = vec![0u8; n];
    for r in &mut regions {
        let (start, end, m) = (r.start as usize, r.end as usize, r.m as usize);
        let all = (1u8 << m) - 1;
        let mut full = true;
        for i in start..end {
            let (o, mo) = rows[i];
            let mut bits = 0u8;
            for (k, dk) in r.d[..m].iter().enumerate() {
                if o[..mo].contains(dk) {
                    bits |= 1 << k;
                }
            }
            masks[i] = bits;
            full &= bits == all;
        }
        r.full = full;
    }
    MaskedPlan { regions, masks }
}

/// The plan's term masks as lane masks of a float type: `[k][i]` is `all`
/// (every bit set) if node i has its region's k-th neighbour, else `zero`
/// (+0.0); filled for the nodes of masked (not `full`) regions, empty
/// vectors for the k no masked region has (none at all without masked
/// regions). A term is masked by a bitwise and with it.
pub(super) fn lane_masks<T: Copy>(plan: &MaskedPlan, zero: T, all: T) -> [Vec<T>; MAX_OFFSETS] {
    let masked = plan.regions.iter().filter(|r| !r.full);
    let m = masked.clone().map(|r| usize::from(r.m)).max().unwrap_or(0);
    let n = plan.masks.len();
    core::array::from_fn(|k| {
        if k >= m {
            return Vec::new();
        }
        let mut w = vec![zero; n];
        for r in masked.clone() {
            let span = r.start as usize..r.end as usize;
            for (wi, &bits) in w[span.clone()].iter_mut().zip(&plan.masks[span]) {
                if bits & (1 << k) != 0 {
                    *wi = all;
                }
            }
        }
        w
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::Formation;
    use crate::graph::Graph;

    /// Every node's neighbours are exactly the masked entries of its
    /// region, every read is in range, and the regions tile 0..n.
    fn check(g: &Graph) -> MaskedPlan {
        let (offsets, nbrs) = g.csr();
        let p = masked_plan(offsets, nbrs);
        let n = g.len();
        let mut next = 0;
        for r in &p.regions {
            assert_eq!(r.start as usize, next);
            assert!(r.end > r.start);
            next = r.end as usize;
            let m = r.m as usize;
            for i in r.start as usize..r.end as usize {
                let mut expect = Vec::new();
                for (k, &dk) in r.d[..m].iter().enumerate() {
                    let j = i as i64 + i64::from(dk);
                    assert!((0..n as i64).contains(&j), "read {j} out of range");
                    if p.masks[i] & (1 << k) != 0 {
                        expect.push(j as usize);
                    }
                }
                let row: Vec<usize> = g.neighbours(i).collect();
                assert_eq!(row, expect, "node {i}");
                if r.full {
                    assert_eq!(p.masks[i], (1u8 << m) - 1);
                }
            }
        }
        assert_eq!(next, n);
        p
    }

    #[test]
    fn the_benchmark_diamond_is_a_few_regions() {
        let lengths: Vec<usize> = (0..100).map(|c| 99 + (c % 2)).collect();
        let g = Formation::diamond(&lengths).unwrap().graph();
        let p = check(&g);
        // The first column, its last fish, the rest but the last fish.
        assert!(p.regions.len() <= 6, "{:?}", p.regions);
        let biggest = p.regions.iter().map(|r| r.end - r.start).max().unwrap();
        assert!(biggest as usize > g.len() - 200);
    }

    #[test]
    fn small_and_irregular_graphs_are_covered() {
        for lengths in [&[1usize][..], &[2, 3, 4, 3, 2], &[5, 4, 5, 6, 5]] {
            check(&Formation::diamond(lengths).unwrap().graph());
        }
        let n = 700;
        let lists: Vec<Vec<usize>> = (0..n)
            .map(|i| {
                let mut l = Vec::new();
                if i % 97 != 0 {
                    l.push((i * 7 + 3) % n);
                    if (i / 13) % 3 != 0 {
                        l.push((i + 1) % n);
                    }
                }
                l.sort_unstable();
                l.dedup();
                l.retain(|&j| j != i);
                l
            })
            .collect();
        check(&Graph::from_neighbour_lists(&lists).unwrap());
    }

    #[test]
    fn rows_wider_than_four_give_no_plan() {
        let lists: Vec<Vec<usize>> = (0..6)
            .map(|i| (0..6).filter(|&j| j != i).collect())
            .collect();
        let g = Graph::from_neighbour_lists(&lists).unwrap();
        let (offsets, nbrs) = g.csr();
        assert!(masked_plan(offsets, nbrs).regions.is_empty());
    }

    #[test]
    fn union_merges_and_bounds() {
        assert_eq!(union(&[-1, 1], &[-100, 1]), Some(([-100, -1, 1, 0], 3)));
        assert_eq!(union(&[], &[]), Some(([0; 4], 0)));
        assert_eq!(union(&[1, 2, 3], &[4, 5]), None);
    }
}
