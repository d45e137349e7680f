//! A uniform 2-D grid over detection points (x, y), cell side ≥ the matching radius, so that every pair closer
//! than the radius lies in the same or in adjacent cells. Heights are compared exactly afterwards; objects of
//! interest stand on the ground, so a 3-D grid would only add empty cells.
//!
//! Points are placed by counting sort. When the points' bounding box needs few enough cells (the normal case:
//! one city), the cells are a dense array and a lookup is an index; otherwise (points scattered over a huge
//! extent) occupied cells are found through a hash map.

use convcao_proto::Point3;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::ops::Range;

pub(crate) type Cell = (i32, i32);

/// Dense storage is used while it needs at most this many cells per point (plus a constant).
const DENSE_CELLS_PER_POINT: usize = 4;

/// Points indexed by cell: `members[start..end]` are the points of one cell.
pub(crate) struct Grid {
    inv_cell: f64,
    members: Vec<u32>,
    index: Index,
}

enum Index {
    /// Cells of the box [origin, origin + (nx, ny)), row-major; `starts` has nx·ny + 1 entries.
    Dense {
        origin: Cell,
        nx: i32,
        ny: i32,
        starts: Vec<u32>,
    },
    Sparse(HashMap<Cell, (u32, u32), BuildHasherDefault<CellHasher>>),
}

impl Grid {
    /// Indexes `points` (by position in the slice) with cells of side `cell`.
    pub(crate) fn build<'a>(cell: f64, points: impl ExactSizeIterator<Item = &'a Point3>) -> Self {
        let inv_cell = 1.0 / cell;
        let keys: Vec<Cell> = points.map(|p| cell_of(inv_cell, p)).collect();
        let (lo, hi) = keys.iter().fold(((i32::MAX, i32::MAX), (i32::MIN, i32::MIN)), |(lo, hi), c| {
            ((lo.0.min(c.0), lo.1.min(c.1)), (hi.0.max(c.0), hi.1.max(c.1)))
        });
        let span = |a: i32, b: i32| (b as i64 - a as i64 + 1).max(0) as usize;
        let (nx, ny) = (span(lo.0, hi.0), span(lo.1, hi.1));
        if !keys.is_empty() && nx.saturating_mul(ny) <= DENSE_CELLS_PER_POINT * keys.len() + 1024 {
            let slot = |c: &Cell| ((c.0 - lo.0) as usize) * ny + (c.1 - lo.1) as usize;
            let slots: Vec<usize> = keys.iter().map(slot).collect();
            let (starts, members) = counting_place(&slots, nx * ny);
            let index = Index::Dense { origin: lo, nx: nx as i32, ny: ny as i32, starts };
            return Self { inv_cell, members, index };
        }
        let mut cells: HashMap<Cell, (u32, u32), BuildHasherDefault<CellHasher>> =
            HashMap::with_capacity_and_hasher(keys.len(), Default::default());
        let slots: Vec<usize> = keys
            .iter()
            .map(|k| {
                let next = cells.len() as u32;
                cells.entry(*k).or_insert((next, 0)).0 as usize
            })
            .collect();
        let (starts, members) = counting_place(&slots, cells.len());
        for range in cells.values_mut() {
            let s = range.0 as usize;
            *range = (starts[s], starts[s + 1]);
        }
        Self { inv_cell, members, index: Index::Sparse(cells) }
    }

    /// Indices of the points in `cell`.
    pub(crate) fn cell(&self, cell: Cell) -> &[u32] {
        let range = match &self.index {
            Index::Dense { origin, nx, ny, starts } => {
                let (x, y) = (cell.0 as i64 - origin.0 as i64, cell.1 as i64 - origin.1 as i64);
                if x < 0 || y < 0 || x >= *nx as i64 || y >= *ny as i64 {
                    return &[];
                }
                let s = (x * *ny as i64 + y) as usize;
                (starts[s], starts[s + 1])
            }
            Index::Sparse(cells) => match cells.get(&cell) {
                Some(&r) => r,
                None => return &[],
            },
        };
        &self.members[range.0 as usize..range.1 as usize]
    }

    /// The point indices in grid order: every cell's points are contiguous.
    pub(crate) fn members(&self) -> &[u32] {
        &self.members
    }

    /// Calls `f(here, there)` for every occupied cell `here` with itself and with each of its occupied
    /// "forward" neighbours (+x−y, +x, +x+y, +y): every pair of adjacent cells exactly once. Cells are given as
    /// ranges of positions in [`Grid::members`].
    pub(crate) fn for_each_neighbourhood(&self, mut f: impl FnMut(Range<usize>, Range<usize>)) {
        const FORWARD: [(i32, i32); 4] = [(1, -1), (1, 0), (1, 1), (0, 1)];
        let range = |a: u32, b: u32| a as usize..b as usize;
        match &self.index {
            Index::Dense { nx, ny, starts, .. } => {
                let (nx, ny) = (*nx, *ny);
                let cell = |x: i32, y: i32| {
                    let s = (x * ny + y) as usize;
                    range(starts[s], starts[s + 1])
                };
                for x in 0..nx {
                    for y in 0..ny {
                        let here = cell(x, y);
                        if here.is_empty() {
                            continue;
                        }
                        f(here.clone(), here.clone());
                        for (dx, dy) in FORWARD {
                            let (u, v) = (x + dx, y + dy);
                            if u < nx && (0..ny).contains(&v) {
                                let there = cell(u, v);
                                if !there.is_empty() {
                                    f(here.clone(), there);
                                }
                            }
                        }
                    }
                }
            }
            Index::Sparse(cells) => {
                for (&(cx, cy), &(a, b)) in cells {
                    let here = range(a, b);
                    f(here.clone(), here.clone());
                    for (dx, dy) in FORWARD {
                        if let Some(&(c, d)) = cells.get(&(cx + dx, cy + dy)) {
                            f(here.clone(), range(c, d));
                        }
                    }
                }
            }
        }
    }

    /// Indices of the points in the 3×3 block of cells around `p`: a superset of those within one cell side.
    pub(crate) fn around(&self, p: &Point3) -> impl Iterator<Item = u32> + '_ {
        let (cx, cy) = cell_of(self.inv_cell, p);
        (-1..=1).flat_map(move |dx| (-1..=1).flat_map(move |dy| self.cell((cx + dx, cy + dy)).iter().copied()))
    }
}

/// Counting sort of point indices by slot: `starts` (slots + 1 entries) and the points grouped by slot.
fn counting_place(slots: &[usize], n_slots: usize) -> (Vec<u32>, Vec<u32>) {
    let mut starts = vec![0u32; n_slots + 1];
    for &s in slots {
        starts[s + 1] += 1;
    }
    for i in 0..n_slots {
        starts[i + 1] += starts[i];
    }
    let mut fill = starts.clone();
    let mut members = vec![0u32; slots.len()];
    for (i, &s) in slots.iter().enumerate() {
        members[fill[s] as usize] = i as u32;
        fill[s] += 1;
    }
    (starts, members)
}

fn cell_of(inv_cell: f64, p: &Point3) -> Cell {
    // Coordinates are validated to ±1e6 m and the cell side to ≥ 1 cm, so this fits an i32.
    ((p.x * inv_cell).floor() as i32, (p.y * inv_cell).floor() as i32)
}

/// FxHash-style multiply-rotate hasher: cell keys are small integers, SipHash would dominate the query cost.
#[derive(Default)]
pub(crate) struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }

    fn write_i32(&mut self, v: i32) {
        self.write_u64(v as u32 as u64);
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dense and sparse storage find the same neighbours.
    #[test]
    fn dense_and_sparse_agree() {
        let near: Vec<Point3> = (0..50).map(|i| Point3::new((i * 7 % 23) as f64, (i * 5 % 17) as f64, 0.0)).collect();
        let mut far = near.clone();
        far.push(Point3::new(900_000.0, -900_000.0, 0.0));
        let (dense, sparse) = (Grid::build(2.5, near.iter()), Grid::build(2.5, far.iter()));
        assert!(matches!(dense.index, Index::Dense { .. }) && matches!(sparse.index, Index::Sparse(_)));
        for p in &near {
            let mut a: Vec<u32> = dense.around(p).collect();
            let mut b: Vec<u32> = sparse.around(p).collect();
            a.sort_unstable();
            b.sort_unstable();
            assert_eq!(a, b);
            assert!(a.iter().all(|&i| (i as usize) < near.len()));
        }
        let pairs = |g: &Grid| {
            let mut n = 0;
            g.for_each_neighbourhood(|a, b| n += if a == b { a.len() * (a.len() - 1) / 2 } else { a.len() * b.len() });
            n
        };
        assert_eq!(pairs(&dense), pairs(&sparse), "the far point has no neighbours");
        let mut calls = 0;
        Grid::build(2.5, [].iter()).for_each_neighbourhood(|_, _| calls += 1);
        assert_eq!(calls, 0);
    }
}
