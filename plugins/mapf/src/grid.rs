//! The 4-connected grid: obstacles as a bitset, any width and height.

use crate::pos::{Action, Pos};
use thiserror::Error;

/// Largest width or height accepted (positions are `u16`).
pub const MAX_SIDE: usize = u16::MAX as usize;

/// What is wrong with the rows of a map.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum GridError {
    #[error("the map has no rows")]
    Empty,
    #[error("row 0 is empty")]
    EmptyRow,
    #[error("row {row} has {len} cells, row 0 has {expected} (ragged map)")]
    Ragged {
        row: usize,
        len: usize,
        expected: usize,
    },
    #[error("row {row}, column {col}: unknown cell {ch:?} (free: . G S; obstacles: # @ T O W)")]
    BadCell { row: usize, col: usize, ch: char },
    #[error("the map is {width}x{height}; at most {MAX_SIDE} cells a side")]
    TooLarge { width: usize, height: usize },
}

/// A rectangular 4-connected grid. Cell `(row, col)` has index `row * width + col`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Grid {
    width: u16,
    height: u16,
    /// Bit `i` set: cell `i` is an obstacle.
    blocked: Vec<u64>,
}

impl Grid {
    /// A grid with no obstacles.
    pub fn open(width: u16, height: u16) -> Grid {
        let cells = usize::from(width) * usize::from(height);
        Grid {
            width,
            height,
            blocked: vec![0; cells.div_ceil(64)],
        }
    }

    /// Parses ASCII rows: `.` (and MovingAI's passable `G`, `S`) are free;
    /// `#`, `@`, `T`, `O`, `W` are obstacles.
    pub fn from_rows<S: AsRef<str>>(rows: &[S]) -> Result<Grid, GridError> {
        let first = rows.first().ok_or(GridError::Empty)?.as_ref();
        let width = first.chars().count();
        if width == 0 {
            return Err(GridError::EmptyRow);
        }
        if width > MAX_SIDE || rows.len() > MAX_SIDE {
            return Err(GridError::TooLarge {
                width,
                height: rows.len(),
            });
        }
        let mut grid = Grid::open(width as u16, rows.len() as u16);
        for (r, row) in rows.iter().enumerate() {
            let row = row.as_ref();
            let len = row.chars().count();
            if len != width {
                return Err(GridError::Ragged {
                    row: r,
                    len,
                    expected: width,
                });
            }
            for (c, ch) in row.chars().enumerate() {
                match ch {
                    '.' | 'G' | 'S' => {}
                    '#' | '@' | 'T' | 'O' | 'W' => {
                        grid.set_blocked(Pos::new(r as u16, c as u16), true)
                    }
                    _ => return Err(GridError::BadCell { row: r, col: c, ch }),
                }
            }
        }
        Ok(grid)
    }

    /// The map as rows of `.` and `#`.
    pub fn to_rows(&self) -> Vec<String> {
        (0..self.height)
            .map(|r| {
                (0..self.width)
                    .map(|c| {
                        if self.is_blocked(Pos::new(r, c)) {
                            '#'
                        } else {
                            '.'
                        }
                    })
                    .collect()
            })
            .collect()
    }

    pub fn width(&self) -> u16 {
        self.width
    }

    pub fn height(&self) -> u16 {
        self.height
    }

    /// Number of cells, free or not.
    pub fn cells(&self) -> usize {
        usize::from(self.width) * usize::from(self.height)
    }

    pub fn contains(&self, p: Pos) -> bool {
        p.row < self.height && p.col < self.width
    }

    /// Whether signed coordinates lie on the map.
    pub fn contains_signed(&self, row: i64, col: i64) -> bool {
        (0..i64::from(self.height)).contains(&row) && (0..i64::from(self.width)).contains(&col)
    }

    /// The index of `p`, which must be on the map.
    #[inline]
    pub fn index(&self, p: Pos) -> usize {
        debug_assert!(self.contains(p));
        usize::from(p.row) * usize::from(self.width) + usize::from(p.col)
    }

    /// The cell with index `i`.
    #[inline]
    pub fn pos(&self, i: usize) -> Pos {
        let w = usize::from(self.width);
        Pos::new((i / w) as u16, (i % w) as u16)
    }

    /// True for obstacles; cells off the map count as blocked.
    #[inline]
    pub fn is_blocked(&self, p: Pos) -> bool {
        !self.contains(p) || self.blocked_index(self.index(p))
    }

    #[inline]
    fn blocked_index(&self, i: usize) -> bool {
        self.blocked[i / 64] >> (i % 64) & 1 == 1
    }

    /// True for cells on the map without an obstacle.
    #[inline]
    pub fn is_free(&self, p: Pos) -> bool {
        !self.is_blocked(p)
    }

    pub fn set_blocked(&mut self, p: Pos, blocked: bool) {
        let i = self.index(p);
        if blocked {
            self.blocked[i / 64] |= 1 << (i % 64);
        } else {
            self.blocked[i / 64] &= !(1 << (i % 64));
        }
    }

    /// The free cell one `action` from `p`, or `None` when it is blocked or off the map.
    #[inline]
    pub fn step(&self, p: Pos, action: Action) -> Option<Pos> {
        p.step(action).filter(|&q| self.is_free(q))
    }

    /// The free 4-neighbours of `p`, in action order (up, down, left, right).
    pub fn neighbours(&self, p: Pos) -> impl Iterator<Item = Pos> + '_ {
        Action::MOVES
            .into_iter()
            .filter_map(move |a| self.step(p, a))
    }

    pub fn free_cells(&self) -> impl Iterator<Item = Pos> + '_ {
        (0..self.cells())
            .filter(|&i| !self.blocked_index(i))
            .map(|i| self.pos(i))
    }

    pub fn free_count(&self) -> usize {
        self.cells() - self.obstacle_count()
    }

    pub fn obstacle_count(&self) -> usize {
        self.blocked.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// The fraction of cells that are obstacles.
    pub fn density(&self) -> f64 {
        self.obstacle_count() as f64 / self.cells() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_non_square_maps() {
        let g = Grid::from_rows(&["..#", "#..", "...", ".@."]).unwrap();
        assert_eq!((g.width(), g.height()), (3, 4));
        assert!(g.is_blocked(Pos::new(0, 2)));
        assert!(g.is_blocked(Pos::new(1, 0)));
        assert!(g.is_blocked(Pos::new(3, 1)));
        assert!(g.is_blocked(Pos::new(4, 0)), "off the map is blocked");
        assert!(g.is_blocked(Pos::new(0, 3)), "off the map is blocked");
        assert_eq!(g.free_count(), 9);
        assert_eq!(g.to_rows(), vec!["..#", "#..", "...", ".#."]);
        assert_eq!(
            g.neighbours(Pos::new(1, 1)).collect::<Vec<_>>(),
            vec![Pos::new(0, 1), Pos::new(2, 1), Pos::new(1, 2)]
        );
    }

    #[test]
    fn rejects_bad_rows() {
        assert_eq!(Grid::from_rows::<&str>(&[]), Err(GridError::Empty));
        assert_eq!(
            Grid::from_rows(&["...", ".."]),
            Err(GridError::Ragged {
                row: 1,
                len: 2,
                expected: 3
            })
        );
        assert_eq!(
            Grid::from_rows(&["..x"]),
            Err(GridError::BadCell {
                row: 0,
                col: 2,
                ch: 'x'
            })
        );
    }

    #[test]
    fn index_and_pos_round_trip() {
        let g = Grid::open(7, 3);
        for i in 0..g.cells() {
            assert_eq!(g.index(g.pos(i)), i);
        }
    }
}
