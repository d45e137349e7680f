//! A uniform 2-D hash grid over detection points (x, y), cell side = the matching radius, so that every pair
//! closer than the radius lies in the same or in adjacent cells. Heights are compared exactly afterwards;
//! objects of interest stand on the ground, so a 3-D grid would only add empty cells.

use convcao_proto::Point3;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

pub(crate) type Cell = (i32, i32);

/// Points indexed by cell. `members` holds point indices grouped by cell, `cells` the range of each cell.
pub(crate) struct Grid {
    inv_cell: f64,
    cells: HashMap<Cell, (u32, u32), BuildHasherDefault<CellHasher>>,
    members: Vec<u32>,
}

impl Grid {
    /// Indexes `points` (by position in the slice) with cells of side `cell`.
    pub(crate) fn build<'a>(cell: f64, points: impl ExactSizeIterator<Item = &'a Point3>) -> Self {
        let inv_cell = 1.0 / cell;
        let mut keyed: Vec<(Cell, u32)> = points
            .enumerate()
            .map(|(i, p)| (cell_of(inv_cell, p), i as u32))
            .collect();
        keyed.sort_unstable();
        let mut cells = HashMap::with_capacity_and_hasher(keyed.len(), Default::default());
        let mut start = 0;
        while start < keyed.len() {
            let key = keyed[start].0;
            let end = start + keyed[start..].iter().take_while(|(k, _)| *k == key).count();
            cells.insert(key, (start as u32, end as u32));
            start = end;
        }
        Self {
            inv_cell,
            cells,
            members: keyed.into_iter().map(|(_, i)| i).collect(),
        }
    }

    pub(crate) fn cell_of(&self, p: &Point3) -> Cell {
        cell_of(self.inv_cell, p)
    }

    /// Indices of the points in `cell`.
    pub(crate) fn cell(&self, cell: Cell) -> &[u32] {
        match self.cells.get(&cell) {
            Some(&(a, b)) => &self.members[a as usize..b as usize],
            None => &[],
        }
    }

    /// Every occupied cell with its points, in no particular order.
    pub(crate) fn occupied(&self) -> impl Iterator<Item = (Cell, &[u32])> {
        self.cells
            .iter()
            .map(|(&c, &(a, b))| (c, &self.members[a as usize..b as usize]))
    }

    /// Indices of the points in the 3×3 block of cells around `p`: a superset of those within one cell side.
    pub(crate) fn around(&self, p: &Point3) -> impl Iterator<Item = u32> + '_ {
        let (cx, cy) = self.cell_of(p);
        (-1..=1).flat_map(move |dx| {
            (-1..=1).flat_map(move |dy| self.cell((cx + dx, cy + dy)).iter().copied())
        })
    }
}

fn cell_of(inv_cell: f64, p: &Point3) -> Cell {
    // Coordinates are validated to ±1e6 m and the cell side to ≥ 1 cm, so this fits an i32.
    (
        (p.x * inv_cell).floor() as i32,
        (p.y * inv_cell).floor() as i32,
    )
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
