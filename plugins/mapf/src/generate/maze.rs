//! Corridor mazes like POGEMA's Mazes maps: a random spanning tree of corridors (cells
//! at even coordinates, one-cell walls between them), then walls knocked out at random
//! until the share of wall cells reaches `density`, which opens loops and small rooms.

use crate::grid::Grid;
use crate::pos::Pos;
use rand::Rng;
use rand::seq::SliceRandom;

pub fn maze_grid(width: u16, height: u16, density: f64, rng: &mut impl Rng) -> Grid {
    let mut grid = Grid::open(width, height);
    // Corridor cells sit at even (row, col); everything else starts as wall.
    for row in 0..height {
        for col in 0..width {
            if row % 2 == 1 || col % 2 == 1 {
                grid.set_blocked(Pos::new(row, col), true);
            }
        }
    }
    carve_spanning_tree(&mut grid, rng);
    // A wall line on the far edge of an even side would only waste cells: open it.
    for row in 0..height {
        for col in 0..width {
            let far_row = height.is_multiple_of(2) && row == height - 1;
            let far_col = width.is_multiple_of(2) && col == width - 1;
            if far_row || far_col {
                grid.set_blocked(Pos::new(row, col), false);
            }
        }
    }
    braid(&mut grid, density, rng);
    grid
}

/// Randomised depth-first search over the corridor cells, opening the wall between
/// each cell and the neighbour it moves to.
fn carve_spanning_tree(grid: &mut Grid, rng: &mut impl Rng) {
    let (rows, cols) = (grid.height().div_ceil(2), grid.width().div_ceil(2));
    let mut seen = vec![false; usize::from(rows) * usize::from(cols)];
    let mut stack = vec![(0u16, 0u16)];
    seen[0] = true;
    while let Some(&(r, c)) = stack.last() {
        let mut next = [(0u16, 0u16); 4];
        let mut n = 0;
        for (dr, dc) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
            let (nr, nc) = (i32::from(r) + dr, i32::from(c) + dc);
            if (0..i32::from(rows)).contains(&nr) && (0..i32::from(cols)).contains(&nc) {
                let (nr, nc) = (nr as u16, nc as u16);
                if !seen[usize::from(nr) * usize::from(cols) + usize::from(nc)] {
                    next[n] = (nr, nc);
                    n += 1;
                }
            }
        }
        if n == 0 {
            stack.pop();
            continue;
        }
        let (nr, nc) = next[rng.random_range(0..n as u32) as usize];
        seen[usize::from(nr) * usize::from(cols) + usize::from(nc)] = true;
        grid.set_blocked(Pos::new(r + nr, c + nc), false); // the wall between: (2r+2nr)/2
        stack.push((nr, nc));
    }
}

/// Opens random walls until at most `density` of the cells are walls: first the wall
/// segments between two corridors (loops), then the pillars (rooms).
fn braid(grid: &mut Grid, density: f64, rng: &mut impl Rng) {
    let target = (density.clamp(0.0, 1.0) * grid.cells() as f64).floor() as usize;
    let (mut segments, mut pillars) = (Vec::new(), Vec::new());
    for p in (0..grid.cells())
        .map(|i| grid.pos(i))
        .filter(|&p| grid.is_blocked(p))
    {
        if p.row % 2 == 1 && p.col % 2 == 1 {
            pillars.push(p);
        } else {
            segments.push(p);
        }
    }
    segments.shuffle(rng);
    pillars.shuffle(rng);
    let mut walls = grid.obstacle_count();
    for p in segments.into_iter().chain(pillars) {
        if walls <= target {
            break;
        }
        grid.set_blocked(p, false);
        walls -= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distance::Components;
    use crate::generate::rng;

    #[test]
    fn mazes_are_connected_and_near_their_density() {
        for (w, h, d) in [
            (21, 21, 0.3),
            (20, 13, 0.25),
            (9, 30, 0.4),
            (2, 2, 0.0),
            (1, 7, 0.5),
        ] {
            let g = maze_grid(w, h, d, &mut rng(3, 0));
            assert_eq!(
                Components::new(&g).count(),
                1,
                "{w}x{h}: one corridor system"
            );
            let most = (d * g.cells() as f64).floor() as usize;
            assert!(
                g.obstacle_count() <= most,
                "{w}x{h}: {} walls, at most {most}",
                g.obstacle_count()
            );
        }
        let g = maze_grid(21, 21, 0.3, &mut rng(3, 0));
        assert!((g.density() - 0.3).abs() < 0.01, "{}", g.density());
    }
}
