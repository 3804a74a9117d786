//! Shortest-path heuristic planes (as DHC and DCC use): for each of the four moves,
//! the window cells from which that move brings an agent one step closer to its goal.
//!
//! They come from one distance field per goal, computed once ([`Descent::new`]), so a
//! step's planes cost one lookup per window cell. An agent's own cell, at the window's
//! centre, then says which of its moves lead home, even when its goal is far outside
//! the window and behind obstacles (where the paper's projected goal marker misleads).
//! Plane order follows the moves: up, down, left, right. Cells off the map, blocked or
//! cut off from the goal set no bit.

use dtzoo_mapf::{Action, DistanceField, Grid, Pos};
use serde::{Deserialize, Serialize};

/// Number of heuristic planes (one per move).
pub const HEURISTIC_PLANES: usize = 4;

/// What an observation holds: the paper's four planes; those and the four heuristic
/// ones; or those eight and the intent planes (the cost-to-go's values and what the
/// agents in view intend, [`super::write_intent`]). A variant chooses; the store keeps
/// the paper's planes and the others are derived when read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObsKind {
    #[default]
    Paper,
    Heuristic,
    Intent,
}

impl ObsKind {
    /// Planes per step.
    pub fn planes(self) -> usize {
        match self {
            ObsKind::Paper => super::PLANES,
            ObsKind::Heuristic => super::PLANES + HEURISTIC_PLANES,
            ObsKind::Intent => super::PLANES + HEURISTIC_PLANES + super::INTENT_PLANES,
        }
    }

    /// Whether the heuristic planes are part of it.
    pub fn has_heuristic(self) -> bool {
        self != ObsKind::Paper
    }

    /// Whether the intent planes are part of it (after the heuristic ones).
    pub fn has_intent(self) -> bool {
        self == ObsKind::Intent
    }

    /// The kind with `planes` planes per step.
    pub fn of_planes(planes: usize) -> Option<ObsKind> {
        [ObsKind::Paper, ObsKind::Heuristic, ObsKind::Intent]
            .into_iter()
            .find(|k| k.planes() == planes)
    }

    pub fn name(self) -> &'static str {
        match self {
            ObsKind::Paper => "paper",
            ObsKind::Heuristic => "heuristic",
            ObsKind::Intent => "intent",
        }
    }
}

/// For every cell of a map, which moves descend the distance field of one goal.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Descent {
    width: u16,
    height: u16,
    /// Bit m: move `Action::MOVES[m]` from this cell is one step closer.
    masks: Vec<u8>,
}

impl Descent {
    /// The descending moves of `grid` towards `goal`.
    pub fn new(grid: &Grid, goal: Pos) -> Descent {
        Descent::from_field(grid, &DistanceField::new(grid, goal))
    }

    /// The same, from a distance field already computed for the goal.
    pub fn from_field(grid: &Grid, field: &DistanceField) -> Descent {
        let mut masks = vec![0u8; grid.cells()];
        for p in grid.free_cells() {
            masks[grid.index(p)] = descending(grid, p, |q| field.get(q));
        }
        Descent {
            width: grid.width(),
            height: grid.height(),
            masks,
        }
    }

    /// The moves from `p` that bring an agent closer (bit m: `Action::MOVES[m]`).
    pub fn at(&self, p: Pos) -> u8 {
        if p.row >= self.height || p.col >= self.width {
            return 0;
        }
        self.masks[usize::from(p.row) * usize::from(self.width) + usize::from(p.col)]
    }

    /// The four planes of the F×F window around `pos` into `out` (4 × F rows, bit j of
    /// a row is column j), the window placed as [`super::Observer`] places it.
    pub fn write(&self, pos: Pos, size: usize, out: &mut [u64]) {
        write_window(pos, size, (self.height, self.width), out, |p| {
            self.masks[usize::from(p.row) * usize::from(self.width) + usize::from(p.col)]
        });
    }
}

/// The four planes of the F×F window around `pos` into `out`, as [`Descent::write`]
/// writes them, read from `field` cell by cell (no per-goal mask of the whole map).
pub fn write_descents(grid: &Grid, field: &DistanceField, pos: Pos, size: usize, out: &mut [u64]) {
    write_window(pos, size, (grid.height(), grid.width()), out, |p| {
        descending(grid, p, |q| field.get(q))
    });
}

/// The moves from `p` (bit m: `Action::MOVES[m]`) that lead one step closer by
/// `distance` (moves to the goal, `None` where it cannot be reached); none from the goal,
/// from an obstacle or from a cell cut off from it.
pub(super) fn descending(grid: &Grid, p: Pos, distance: impl Fn(Pos) -> Option<u32>) -> u8 {
    let Some(d) = distance(p).filter(|&d| d > 0) else {
        return 0;
    };
    let mut m = 0;
    for (k, a) in Action::MOVES.into_iter().enumerate() {
        if grid.step(p, a).and_then(&distance) == Some(d - 1) {
            m |= 1 << k;
        }
    }
    m
}

/// The four planes of the F×F window around `pos` into `out` (4 × F rows, bit j of a
/// row is column j), placed as [`super::Observer`] places its window, from `mask`'s
/// moves at each cell of a `(height, width)` map inside the window.
pub fn write_window(
    pos: Pos,
    size: usize,
    (height, width): (u16, u16),
    out: &mut [u64],
    mask: impl Fn(Pos) -> u8,
) {
    assert_eq!(out.len(), HEURISTIC_PLANES * size, "4 × F rows");
    out.fill(0);
    let lo = -((size as i32 - 1) / 2);
    let (h, w) = (i32::from(height), i32::from(width));
    for r in 0..size {
        let row = i32::from(pos.row) + lo + r as i32;
        if !(0..h).contains(&row) {
            continue;
        }
        for c in 0..size {
            let col = i32::from(pos.col) + lo + c as i32;
            if !(0..w).contains(&col) {
                continue;
            }
            let m = mask(Pos::new(row as u16, col as u16));
            for k in 0..HEURISTIC_PLANES {
                out[k * size + r] |= u64::from(m >> k & 1) << c;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::rows_f32;

    fn draw(rows: &[u64], size: usize) -> Vec<String> {
        rows.iter()
            .map(|&r| {
                (0..size)
                    .map(|j| if r >> j & 1 == 1 { '#' } else { '.' })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn each_plane_marks_the_cells_its_move_descends_from() {
        // Goal at the right end of the corridor; the wall forces a detour below.
        let grid = Grid::from_rows(&["..#..", "....."]).unwrap();
        let d = Descent::new(&grid, Pos::new(0, 4));
        let mut out = vec![0u64; 4 * 3];
        d.write(Pos::new(0, 1), 3, &mut out);
        // Window rows −1..=1, cols 0..=2 of the map; only map rows 0 and 1 exist.
        let (up, down, left, right) = (&out[0..3], &out[3..6], &out[6..9], &out[9..12]);
        assert_eq!(draw(up, 3), ["...", "...", "..."]);
        // From (0,0) and (0,1) the way round goes down (right from (0,1) hits the wall).
        assert_eq!(draw(down, 3), ["...", "##.", "..."]);
        assert_eq!(draw(left, 3), ["...", "...", "..."]);
        // Along row 1 every cell leads right; (0,0) right to (0,1) also descends.
        assert_eq!(draw(right, 3), ["...", "#..", "###"]);
        assert_eq!(d.at(Pos::new(0, 4)), 0, "nothing descends from the goal");
        assert_eq!(d.at(Pos::new(0, 2)), 0, "nor from a wall");
    }

    #[test]
    fn every_free_cell_that_reaches_the_goal_has_a_descending_move() {
        let grid = Grid::from_rows(&[".#...", "...#.", "#.#..", "....#"]).unwrap();
        let goal = Pos::new(0, 4);
        let field = DistanceField::new(&grid, goal);
        let d = Descent::from_field(&grid, &field);
        for p in grid.free_cells() {
            match field.get(p) {
                Some(0) | None => assert_eq!(d.at(p), 0),
                Some(dist) => {
                    assert_ne!(d.at(p), 0, "{p:?}");
                    for (k, a) in Action::MOVES.into_iter().enumerate() {
                        let closer = grid.step(p, a).and_then(|q| field.get(q)) == Some(dist - 1);
                        assert_eq!(d.at(p) >> k & 1 == 1, closer);
                    }
                }
            }
        }
    }

    #[test]
    fn cut_off_cells_and_the_outside_set_nothing() {
        let grid = Grid::from_rows(&["..#.", "..#."]).unwrap();
        let d = Descent::new(&grid, Pos::new(0, 0));
        assert_eq!(d.at(Pos::new(0, 3)), 0);
        assert_eq!(d.at(Pos::new(9, 9)), 0);
        let mut out = vec![0u64; 4 * 10];
        d.write(Pos::new(1, 3), 10, &mut out);
        assert!(out.iter().enumerate().all(|(k, &r)| {
            // Only cells (0,1), (1,0), (1,1) of the map descend: up, left, both.
            r == 0 || k % 10 <= 5
        }));
        let floats = {
            let mut f = vec![0.0; 4 * 100];
            rows_f32(&out, 10, &mut f);
            f
        };
        assert_eq!(floats.iter().filter(|&&x| x == 1.0).count(), 4);
    }
}
