//! Breadth-first distances and connected components of a grid.

use crate::grid::Grid;
use crate::pos::Pos;
use std::collections::VecDeque;

/// Shortest-path distances (in moves) to one target cell: from every cell, or (a
/// bounded field) from the cells at most `radius` moves away, kept in the diamond of
/// cells that near, so that a field's memory follows the distances asked for and not
/// the map's size.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DistanceField {
    target: Pos,
    cells: Cells,
    /// Every cell this many moves away or nearer has its distance; farther ones read
    /// as unreachable (`u32::MAX`: the search reached every cell it could).
    radius: u32,
}

/// Where the distances are kept.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Cells {
    /// Every cell of the map, row-major.
    Whole { width: u16, dist: Vec<u32> },
    /// The cells within `radius` (Manhattan) of the target, row after row of the
    /// diamond, the far ones off the map included (they stay unreachable).
    Diamond { radius: u16, dist: Vec<u16> },
}

impl DistanceField {
    /// Unreachable cells, obstacles included, have this distance.
    pub const UNREACHABLE: u32 = u32::MAX;
    const FAR: u16 = u16::MAX;

    /// Distances to `target` by breadth-first search over the free cells.
    pub fn new(grid: &Grid, target: Pos) -> DistanceField {
        DistanceField::within(grid, target, u32::MAX)
    }

    /// The distances of the cells at most `radius` moves from `target` (all of them
    /// when the search runs out of cells first); a whole field where the diamond of
    /// that radius would hold half the map's cells or more.
    pub fn within(grid: &Grid, target: Pos, radius: u32) -> DistanceField {
        let cells = match whole_is_smaller(grid, radius) {
            true => Cells::Whole {
                width: grid.width(),
                dist: vec![Self::UNREACHABLE; grid.cells()],
            },
            false => Cells::Diamond {
                radius: radius as u16,
                dist: Vec::new(),
            },
        };
        let mut field = DistanceField {
            target,
            cells,
            radius: Self::UNREACHABLE,
        };
        if !grid.is_free(target) {
            return field;
        }
        match &mut field.cells {
            Cells::Whole { .. } => field.search(grid),
            Cells::Diamond { radius: r, dist } => {
                let (kept, cut) = diamond_search(grid, target, *r, None);
                *dist = kept.cells;
                if cut {
                    field.radius = radius;
                }
            }
        }
        field
    }

    /// Breadth-first from the target over the whole map.
    fn search(&mut self, grid: &Grid) {
        let mut queue = VecDeque::with_capacity(1 << 10);
        self.set(self.slot(self.target).expect("the target is held"), 0);
        queue.push_back((self.target, 0u32));
        while let Some((p, d)) = queue.pop_front() {
            for q in grid.neighbours(p) {
                let i = self.slot(q).expect("a cell of the map");
                if self.read(i).is_none() {
                    self.set(i, d + 1);
                    queue.push_back((q, d + 1));
                }
            }
        }
    }

    /// Where `p`'s distance is kept, `None` where it is not.
    #[inline]
    fn slot(&self, p: Pos) -> Option<usize> {
        match &self.cells {
            Cells::Whole { width, dist } => {
                let i = usize::from(p.row) * usize::from(*width) + usize::from(p.col);
                (p.col < *width && i < dist.len()).then_some(i)
            }
            Cells::Diamond { radius, .. } => {
                let r = i64::from(*radius);
                let dr = i64::from(p.row) - i64::from(self.target.row);
                let dc = i64::from(p.col) - i64::from(self.target.col);
                let half = r - dr.abs();
                if half < 0 || dc.abs() > half {
                    return None;
                }
                // Rows above the centre hold 1, 3, ..., rows below ..., 3, 1 cells.
                let i = dr + r;
                let row_start = match i <= r {
                    true => i * i,
                    false => {
                        let k = i - r;
                        (r + 1) * (r + 1) + (k - 1) * (2 * r + 1) - (k - 1) * k
                    }
                };
                Some((row_start + dc + half) as usize)
            }
        }
    }

    #[inline]
    fn read(&self, i: usize) -> Option<u32> {
        match &self.cells {
            Cells::Whole { dist, .. } => Some(dist[i]).filter(|&d| d != Self::UNREACHABLE),
            Cells::Diamond { dist, .. } => Some(dist[i]).filter(|&d| d != Self::FAR).map(u32::from),
        }
    }

    fn set(&mut self, i: usize, d: u32) {
        match &mut self.cells {
            Cells::Whole { dist, .. } => dist[i] = d,
            Cells::Diamond { dist, .. } => dist[i] = d as u16,
        }
    }

    /// A bounded field of radius `least` or more whose distances hold at `at` and every
    /// cell `margin` moves farther from the target than `at` is: the search stops
    /// `margin` moves past `at` (a whole field where that would hold half the map).
    pub fn covering(grid: &Grid, target: Pos, at: Pos, margin: u32, least: u32) -> DistanceField {
        let apart = u32::from(target.row.abs_diff(at.row)) + u32::from(target.col.abs_diff(at.col));
        let mut square = (apart + apart / 2 + margin + 8).max(least);
        loop {
            if whole_is_smaller(grid, square) || !grid.is_free(target) {
                return DistanceField::new(grid, target);
            }
            let stop = Stop {
                at,
                margin: margin as u16,
                least: least as u16,
            };
            let (dist, cut) = diamond_search(grid, target, square as u16, Some(stop));
            let field = DistanceField {
                target,
                radius: if cut { dist.radius } else { Self::UNREACHABLE },
                cells: Cells::Diamond {
                    radius: dist.radius as u16,
                    dist: dist.cells,
                },
            };
            if field.covers(at, margin) {
                return field;
            }
            square = square.saturating_mul(2);
        }
    }

    /// Whether the distances of `at` and of every cell at most `margin` moves farther
    /// from the target are held (an unreachable `at` only in a whole field).
    pub fn covers(&self, at: Pos, margin: u32) -> bool {
        self.is_whole()
            || self
                .get(at)
                .is_some_and(|d| d.saturating_add(margin) <= self.radius)
    }

    /// Whether `p`'s distance is held (or, in a whole field, known unreachable).
    pub fn holds(&self, p: Pos) -> bool {
        self.is_whole() || self.get(p).is_some()
    }

    /// Whether the field holds the whole map's distances.
    pub fn is_whole(&self) -> bool {
        self.radius == Self::UNREACHABLE
    }

    /// The moves from the target within which every distance is held (`u32::MAX`: all).
    pub fn radius(&self) -> u32 {
        self.radius
    }

    /// Bytes the distances take.
    pub fn bytes(&self) -> usize {
        match &self.cells {
            Cells::Whole { dist, .. } => dist.len() * 4,
            Cells::Diamond { dist, .. } => dist.len() * 2,
        }
    }

    pub fn target(&self) -> Pos {
        self.target
    }

    /// Moves from `p` to the target, `None` when unreachable, off the map, or (in a
    /// bounded field) farther than its radius.
    #[inline]
    pub fn get(&self, p: Pos) -> Option<u32> {
        self.read(self.slot(p)?)
    }
}

/// Whether the diamond of `radius` would hold half the map's cells or more (or more
/// than 16-bit distances reach): a whole field is then the smaller.
fn whole_is_smaller(grid: &Grid, radius: u32) -> bool {
    let r = u64::from(radius);
    radius >= 1 << 15 || 2 * r * r + 2 * r + 1 >= grid.cells() as u64 / 2
}

/// Where a search near one cell may stop: `margin` moves past that cell's distance,
/// but not before `least`.
#[derive(Debug, Clone, Copy)]
struct Stop {
    at: Pos,
    margin: u16,
    least: u16,
}

/// A diamond's distances, row after row, and its radius.
struct Diamond {
    cells: Vec<u16>,
    radius: u32,
}

/// Breadth-first from `target`, expanding no cell `r` moves away (or, with `stop`,
/// none past its cell's distance and margin), in the square of side 2r + 1 around it;
/// the diamond of the radius it stopped at is then copied out. Whether a limit cut the
/// search short (else it reached every cell it could).
fn diamond_search(grid: &Grid, target: Pos, r: u16, stop: Option<Stop>) -> (Diamond, bool) {
    const FAR: u16 = DistanceField::FAR;
    let (r, s) = (usize::from(r), 2 * usize::from(r) + 1);
    let mut square = vec![FAR; s * s];
    let (top, left) = (
        i64::from(target.row) - r as i64,
        i64::from(target.col) - r as i64,
    );
    let free = |i: usize| {
        let (row, col) = (top + (i / s) as i64, left + (i % s) as i64);
        grid.contains_signed(row, col) && grid.is_free(Pos::new(row as u16, col as u16))
    };
    let watched = stop.and_then(|st| {
        let (row, col) = (i64::from(st.at.row) - top, i64::from(st.at.col) - left);
        let inside = (0..s as i64).contains(&row) && (0..s as i64).contains(&col);
        inside.then(|| row as usize * s + col as usize)
    });
    let centre = r * s + r;
    square[centre] = 0;
    let mut queue = vec![centre as u32];
    let (mut head, mut cut, mut limit) = (0, false, r);
    while let Some(&i) = queue.get(head) {
        head += 1;
        let i = i as usize;
        let d = usize::from(square[i]);
        if Some(i) == watched
            && let Some(st) = stop
        {
            limit = limit.min((d + usize::from(st.margin)).max(usize::from(st.least)));
        }
        if d >= limit {
            cut = true;
            continue;
        }
        // Cells nearer than r: their neighbours are inside the square.
        for j in [i - s, i + s, i - 1, i + 1] {
            if square[j] == FAR && free(j) {
                square[j] = (d + 1) as u16;
                queue.push(j as u32);
            }
        }
    }
    // The diamond of radius `limit`: every cell searched lies within it.
    let mut cells = Vec::with_capacity(2 * limit * limit + 2 * limit + 1);
    for row in r - limit..=r + limit {
        let half = limit - row.abs_diff(r);
        cells.extend_from_slice(&square[row * s + r - half..=row * s + r + half]);
    }
    let radius = limit as u32;
    (Diamond { cells, radius }, cut)
}

/// Labels of the connected components of the free cells.
#[derive(Debug, Clone)]
pub struct Components {
    width: u16,
    label: Vec<u32>,
    sizes: Vec<usize>,
}

impl Components {
    const NONE: u32 = u32::MAX;

    pub fn new(grid: &Grid) -> Components {
        let mut label = vec![Self::NONE; grid.cells()];
        let mut sizes = Vec::new();
        let mut queue = VecDeque::new();
        for start in grid.free_cells() {
            if label[grid.index(start)] != Self::NONE {
                continue;
            }
            let id = sizes.len() as u32;
            let mut size = 0;
            label[grid.index(start)] = id;
            queue.push_back(start);
            while let Some(p) = queue.pop_front() {
                size += 1;
                for q in grid.neighbours(p) {
                    let slot = &mut label[grid.index(q)];
                    if *slot == Self::NONE {
                        *slot = id;
                        queue.push_back(q);
                    }
                }
            }
            sizes.push(size);
        }
        Components {
            width: grid.width(),
            label,
            sizes,
        }
    }

    /// The component of a free cell, `None` for obstacles and cells off the map.
    pub fn of(&self, p: Pos) -> Option<u32> {
        if p.col >= self.width {
            return None;
        }
        let i = usize::from(p.row) * usize::from(self.width) + usize::from(p.col);
        self.label.get(i).copied().filter(|&l| l != Self::NONE)
    }

    /// Whether a path of free cells joins `a` and `b`.
    pub fn connected(&self, a: Pos, b: Pos) -> bool {
        matches!((self.of(a), self.of(b)), (Some(x), Some(y)) if x == y)
    }

    /// Number of free cells in component `id`.
    pub fn size(&self, id: u32) -> usize {
        self.sizes.get(id as usize).copied().unwrap_or(0)
    }

    pub fn count(&self) -> usize {
        self.sizes.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bounded fields agree with the whole one wherever they hold a distance, and
    /// hold every cell within their radius.
    #[test]
    fn bounded_fields_are_the_whole_field_near_the_target() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(5);
        let g = crate::generate::random_grid(40, 30, 0.3, &mut rng);
        for target in g.free_cells().step_by(37) {
            let whole = DistanceField::new(&g, target);
            for radius in [0, 1, 5, 17, 60] {
                let part = DistanceField::within(&g, target, radius);
                for p in g.free_cells() {
                    match whole.get(p) {
                        Some(d) if d <= radius => assert_eq!(part.get(p), Some(d)),
                        _ if part.is_whole() => assert_eq!(part.get(p), whole.get(p)),
                        _ => assert_eq!(part.get(p), None, "{p:?} beyond {radius}"),
                    }
                }
            }
            for at in g.free_cells().step_by(53) {
                let f = DistanceField::covering(&g, target, at, 10, 0);
                assert!(f.covers(at, 10));
                if let Some(d) = whole.get(at) {
                    assert_eq!(f.get(at), Some(d));
                }
            }
        }
    }

    /// On a map large enough for bounded fields, a covering field agrees with the
    /// whole one at its cell and wherever it holds a distance, and is smaller.
    #[test]
    fn covering_fields_hold_their_cell_and_margin() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(8);
        let g = crate::generate::random_grid(220, 160, 0.25, &mut rng);
        let free: Vec<Pos> = g.free_cells().collect();
        let mut closes = 0;
        for k in 0..40 {
            let (target, at) = (free[k * 613 % free.len()], free[k * 877 % free.len()]);
            let near = Pos::new(
                target.row.saturating_add(at.row % 9),
                target.col.saturating_add(at.col % 7),
            );
            let close = g.is_free(near) && k % 2 == 0;
            let at = if close { near } else { at };
            let whole = DistanceField::new(&g, target);
            let f = DistanceField::covering(&g, target, at, 12, 0);
            assert!(f.covers(at, 12));
            assert_eq!(f.get(at), whole.get(at), "{target:?} from {at:?}");
            for p in g.free_cells() {
                if let Some(d) = f.get(p) {
                    assert_eq!(whole.get(p), Some(d));
                } else if let Some(d) = whole.get(p) {
                    assert!(
                        !f.is_whole() && d > f.radius(),
                        "{p:?} at {d} within {}",
                        f.radius()
                    );
                }
            }
            if close {
                closes += 1;
                assert!(
                    !f.is_whole() && f.bytes() < whole.bytes() / 4,
                    "a near goal's field is small"
                );
            }
        }
        assert!(closes >= 10, "{closes} near goals");
    }

    #[test]
    fn distances_go_around_walls() {
        let g = Grid::from_rows(&["...", "##.", "..."]).unwrap();
        let d = DistanceField::new(&g, Pos::new(2, 0));
        assert_eq!(d.get(Pos::new(2, 0)), Some(0));
        assert_eq!(d.get(Pos::new(0, 0)), Some(6));
        assert_eq!(d.get(Pos::new(1, 0)), None);
        assert_eq!(d.get(Pos::new(9, 9)), None);
    }

    #[test]
    fn components_split_by_walls() {
        let g = Grid::from_rows(&["..#..", "..#..", "..#.."]).unwrap();
        let c = Components::new(&g);
        assert_eq!(c.count(), 2);
        assert!(c.connected(Pos::new(0, 0), Pos::new(2, 1)));
        assert!(!c.connected(Pos::new(0, 0), Pos::new(0, 3)));
        assert!(!c.connected(Pos::new(0, 2), Pos::new(0, 2)));
        assert_eq!(c.size(c.of(Pos::new(0, 4)).unwrap()), 6);
    }
}
