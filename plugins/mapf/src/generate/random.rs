//! POGEMA-style random maps: every cell an obstacle with probability `density`.

use crate::grid::Grid;
use crate::pos::Pos;
use rand::Rng;

pub fn random_grid(width: u16, height: u16, density: f64, rng: &mut impl Rng) -> Grid {
    let mut grid = Grid::open(width, height);
    for row in 0..height {
        for col in 0..width {
            if rng.random::<f64>() < density {
                grid.set_blocked(Pos::new(row, col), true);
            }
        }
    }
    grid
}
