//! POGEMA 1.4's own placement of starts and goals on a given map for a seed (its
//! `generate_positions_and_targets_fast`), so that POGEMA's benchmark instances can be
//! made without POGEMA: the free cells in row order, shuffled by numpy's `default_rng`,
//! then walked once. A cell becomes a start while its component has two unclaimed
//! cells left; the next cell of that component in the walk is the goal of the most
//! recent start still waiting there. Maps that mark where starts and goals may go
//! (POGEMA's warehouse) are placed by [`pogema_marked_placement`] instead.

use super::numpy::Pcg64;
use super::placement::PlacementError;
use crate::distance::Components;
use crate::grid::Grid;
use crate::pos::Pos;

/// Starts and goals for `agents` agents on `grid`, exactly where POGEMA puts them with
/// `GridConfig(map=…, num_agents=agents, seed=seed)`.
pub fn pogema_placement(
    grid: &Grid,
    agents: usize,
    seed: u64,
) -> Result<(Vec<Pos>, Vec<Pos>), PlacementError> {
    let components = Components::new(grid);
    let mut unclaimed: Vec<usize> = (0..components.count() as u32)
        .map(|c| components.size(c))
        .collect();
    let mut order: Vec<Pos> = grid.free_cells().collect();
    Pcg64::from_seed(seed).shuffle(&mut order);

    let mut waiting: Vec<Vec<usize>> = vec![Vec::new(); unclaimed.len()];
    let mut starts = Vec::with_capacity(agents);
    let mut goals: Vec<Option<Pos>> = vec![None; agents];
    let mut done = 0;
    for p in order {
        let Some(c) = components.of(p).map(|c| c as usize) else {
            continue;
        };
        if let Some(agent) = waiting[c].pop() {
            goals[agent] = Some(p);
            done += 1;
            continue;
        }
        if starts.len() >= agents {
            if done >= agents {
                break;
            }
            continue;
        }
        if unclaimed[c] >= 2 {
            unclaimed[c] -= 2;
            waiting[c].push(starts.len());
            starts.push(p);
        }
    }
    let goals: Option<Vec<Pos>> = goals.into_iter().collect();
    match goals {
        Some(goals) if agents > 0 && starts.len() == agents => Ok((starts, goals)),
        _ => Err(PlacementError::TooManyAgents {
            agents,
            placed: starts.len(),
        }),
    }
}

/// POGEMA 1.4's random map for `GridConfig(height=…, width=…, density=…, seed=…)`
/// (its `generate_obstacles`): `default_rng(seed).binomial(1, density, (height, width))`,
/// a 1 an obstacle, drawn in row order.
pub fn pogema_random_grid(height: u16, width: u16, density: f64, seed: u64) -> Grid {
    let mut rng = Pcg64::from_seed(seed);
    let mut grid = Grid::open(width, height);
    for row in 0..height {
        for col in 0..width {
            if rng.binomial_one(density) == 1 {
                grid.set_blocked(Pos::new(row, col), true);
            }
        }
    }
    grid
}

/// The cells a POGEMA map lets starts and goals go on, where it marks them: `.` and
/// `@` take starts, `.` and `$` take goals, `!` neither; each list in row order, as
/// POGEMA's `str_map_to_list` collects them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Marks {
    pub starts: Vec<Pos>,
    pub goals: Vec<Pos>,
}

/// POGEMA 1.4's `generate_from_possible_positions`: one `default_rng(seed)` shuffles the
/// start cells, then the goal cells; agent `i` gets the `i`-th of each. An agent's goal
/// may be its own start, as in POGEMA.
pub fn pogema_marked_placement(
    marks: &Marks,
    agents: usize,
    seed: u64,
) -> Result<(Vec<Pos>, Vec<Pos>), PlacementError> {
    let fit = marks.starts.len().min(marks.goals.len());
    if agents == 0 || agents > fit {
        return Err(PlacementError::TooManyAgents {
            agents,
            placed: fit,
        });
    }
    let mut rng = Pcg64::from_seed(seed);
    let mut starts = marks.starts.clone();
    let mut goals = marks.goals.clone();
    rng.shuffle(&mut starts);
    rng.shuffle(&mut goals);
    starts.truncate(agents);
    goals.truncate(agents);
    Ok((starts, goals))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distance::Components;

    /// POGEMA 1.4 on a map with marks (`pogema_export.py --placement-seeds 0:2`, 3
    /// agents): `.@$` rows `"@.$", ".#.", "$.@"`.
    #[test]
    fn marked_maps_are_placed_as_pogema_does() {
        let cells = |v: &[(u16, u16)]| v.iter().map(|&(r, c)| Pos::new(r, c)).collect();
        let marks = Marks {
            starts: cells(&[(0, 0), (0, 1), (1, 0), (1, 2), (2, 1), (2, 2)]),
            goals: cells(&[(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)]),
        };
        for (seed, starts, goals) in MARKED {
            let (s, g) = pogema_marked_placement(&marks, 3, seed).unwrap();
            assert_eq!(s, cells(&starts), "starts, seed {seed}");
            assert_eq!(g, cells(&goals), "goals, seed {seed}");
        }
        assert!(pogema_marked_placement(&marks, 7, 0).is_err());
        assert!(pogema_marked_placement(&marks, 0, 0).is_err());
    }

    /// POGEMA 1.4 (`pogema_v0(GridConfig(map=…, num_agents=4, seed=s, …))`, then
    /// `get_agents_xy` / `get_targets_xy` with `ignore_borders=True`) on this map.
    const MAP: [&str; 5] = ["..#..", ".#...", "...#.", "#....", "..#.."];

    #[test]
    fn places_as_pogema_does() {
        let grid = Grid::from_rows(&MAP).unwrap();
        for (seed, starts, goals) in POGEMA {
            let (s, g) = pogema_placement(&grid, 4, seed).unwrap();
            let cells = |v: &[Pos]| v.iter().map(|p| (p.row, p.col)).collect::<Vec<_>>();
            assert_eq!(cells(&s), starts, "starts, seed {seed}");
            assert_eq!(cells(&g), goals, "goals, seed {seed}");
        }
    }

    #[test]
    fn starts_and_goals_are_distinct_and_connected() {
        let grid = Grid::from_rows(&["...#....", ".#.#.##.", "...#....", "####.#.."]).unwrap();
        let comps = Components::new(&grid);
        for seed in 0..50 {
            let (s, g) = pogema_placement(&grid, 6, seed).unwrap();
            let mut all: Vec<Pos> = s.iter().chain(&g).copied().collect();
            all.sort_unstable();
            all.dedup();
            assert_eq!(all.len(), 12, "seed {seed}");
            assert!(s.iter().zip(&g).all(|(&a, &b)| comps.connected(a, b)));
        }
        assert!(matches!(
            pogema_placement(&grid, 12, 0),
            Err(PlacementError::TooManyAgents { agents: 12, .. })
        ));
    }

    type Three = [(u16, u16); 3];
    const MARKED: [(u64, Three, Three); 3] = [
        (0, [(1, 2), (1, 0), (2, 2)], [(2, 0), (2, 1), (0, 2)]),
        (1, [(2, 1), (0, 0), (1, 0)], [(1, 0), (1, 2), (2, 1)]),
        (5, [(0, 1), (2, 1), (1, 0)], [(2, 0), (0, 1), (0, 2)]),
    ];

    type Cells = [(u16, u16); 4];
    const POGEMA: [(u64, Cells, Cells); 4] = [
        (
            0,
            [(1, 0), (1, 3), (3, 2), (0, 4)],
            [(4, 4), (0, 3), (4, 0), (2, 4)],
        ),
        (
            1,
            [(0, 1), (4, 3), (1, 4), (3, 1)],
            [(2, 2), (4, 0), (2, 4), (4, 1)],
        ),
        (
            7,
            [(0, 4), (3, 1), (3, 3), (2, 2)],
            [(2, 0), (3, 2), (4, 0), (3, 4)],
        ),
        (
            42,
            [(3, 4), (3, 3), (3, 1), (1, 3)],
            [(2, 1), (1, 4), (2, 2), (4, 4)],
        ),
    ];
}
