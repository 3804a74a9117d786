//! Starts and goals: distinct cells, each goal reachable from its agent's start.

use super::ranks::Ranks;
use crate::distance::Components;
use crate::grid::Grid;
use crate::instance::InstanceError;
use crate::pos::Pos;
use rand::Rng;
use rand::seq::SliceRandom;
use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum PlacementError {
    #[error(
        "cannot place {agents} agents: only {placed} fit (distinct starts and goals, each goal reachable)"
    )]
    TooManyAgents { agents: usize, placed: usize },
    #[error("{0}")]
    Invalid(InstanceError),
}

/// The map's components, its largest one (the lowest id among equals) and that one's
/// cells in map order.
fn largest_component(grid: &Grid) -> (Components, Option<u32>, Vec<Pos>) {
    let components = Components::new(grid);
    let largest =
        (0..components.count() as u32).max_by_key(|&c| (components.size(c), std::cmp::Reverse(c)));
    let cells: Vec<Pos> = grid
        .free_cells()
        .filter(|&p| largest.is_some() && components.of(p) == largest)
        .collect();
    (components, largest, cells)
}

/// Draws `agents` starts (distinct) and goals (distinct, never the agent's own start),
/// uniformly among the cells of the map's largest connected component: an agent shut
/// in a small pocket could never let another pass, so smaller components stay empty.
pub fn place_agents(
    grid: &Grid,
    agents: usize,
    rng: &mut impl Rng,
) -> Result<(Vec<Pos>, Vec<Pos>), PlacementError> {
    let (_, _, mut cells) = largest_component(grid);
    let placed = if cells.len() >= 2 {
        agents.min(cells.len() - 1)
    } else {
        0
    };
    if placed < agents {
        return Err(PlacementError::TooManyAgents { agents, placed });
    }
    cells.shuffle(rng);
    draw_goals(&cells, agents, rng)
}

/// As [`place_agents`], but each goal within Manhattan distance `within` of its start
/// (as MAPF-GPT-DDG places its million agents): an offset drawn uniformly in the
/// diamond until it lands on a free cell of the start's component that is no other
/// goal. Work and memory stay linear in agents plus cells at any map size.
pub fn place_agents_near(
    grid: &Grid,
    agents: usize,
    within: u16,
    rng: &mut impl Rng,
) -> Result<(Vec<Pos>, Vec<Pos>), PlacementError> {
    let (components, largest, mut cells) = largest_component(grid);
    if cells.len() < agents + 1 || within == 0 {
        return Err(PlacementError::TooManyAgents {
            agents,
            placed: agents.min(cells.len().saturating_sub(1)),
        });
    }
    cells.shuffle(rng);
    let starts = cells[..agents].to_vec();
    let mut taken = vec![false; grid.cells()];
    let mut goals = Vec::with_capacity(agents);
    let w = i64::from(within);
    for (i, &s) in starts.iter().enumerate() {
        let goal = (0..MAX_TRIES).find_map(|_| {
            let dr = rng.random_range(-w..=w);
            let reach = w - dr.abs();
            let dc = rng.random_range(-reach..=reach);
            let (r, c) = (i64::from(s.row) + dr, i64::from(s.col) + dc);
            if !grid.contains_signed(r, c) {
                return None;
            }
            let g = Pos::new(r as u16, c as u16);
            let open = g != s && !taken[grid.index(g)] && components.of(g) == largest;
            open.then_some(g)
        });
        let g = goal.ok_or(PlacementError::TooManyAgents { agents, placed: i })?;
        taken[grid.index(g)] = true;
        goals.push(g);
    }
    Ok((starts, goals))
}

/// Offsets drawn for one goal before a placement near the starts gives up.
const MAX_TRIES: usize = 10_000;

/// Starts `cells[..agents]`; each goal drawn uniformly, in agent order, among the cells
/// (in `cells`' order) that are neither taken as a goal nor the agent's own start.
fn draw_goals(
    cells: &[Pos],
    agents: usize,
    rng: &mut impl Rng,
) -> Result<(Vec<Pos>, Vec<Pos>), PlacementError> {
    let starts: Vec<Pos> = cells[..agents].to_vec();
    // The untaken cells by their place in `cells`; start i sits at place i.
    let mut untaken = Ranks::full(cells.len());
    let mut taken = vec![false; cells.len()];
    let mut goals = Vec::with_capacity(agents);
    for (i, &start) in starts.iter().enumerate() {
        let start_free = !taken[i];
        let options = untaken.len() - usize::from(start_free);
        if options == 0 {
            // Only the agent's own start is left: trade goals with an earlier agent.
            let j = (0..i)
                .find(|&j| goals[j] != start)
                .ok_or(PlacementError::TooManyAgents { agents, placed: i })?;
            let traded = goals[j];
            goals[j] = start;
            goals.push(traded);
            continue;
        }
        let mut k = rng.random_range(0..options as u32) as usize;
        if start_free && k >= untaken.rank(i) {
            k += 1; // skip the agent's own start
        }
        let place = untaken.nth(k);
        untaken.remove(place);
        taken[place] = true;
        goals.push(cells[place]);
    }
    Ok((starts, goals))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::rng;

    #[test]
    fn fills_a_map_but_leaves_one_cell_free() {
        let g = Grid::from_rows(&["...", "#.#"]).unwrap();
        for seed in 0..20 {
            let (s, goals) = place_agents(&g, 3, &mut rng(seed, 1)).unwrap();
            assert_eq!(s.len(), 3);
            assert!(s.iter().zip(&goals).all(|(a, b)| a != b));
            let distinct: std::collections::HashSet<_> = goals.iter().collect();
            assert_eq!(distinct.len(), 3);
        }
        assert!(matches!(
            place_agents(&g, 4, &mut rng(1, 1)),
            Err(PlacementError::TooManyAgents {
                agents: 4,
                placed: 3
            })
        ));
    }

    /// The draw as first written (a pass over every cell per goal): the order-statistics
    /// tree must give the very same goals, or every recipe's data would change.
    fn draw_goals_by_scanning(cells: &[Pos], agents: usize, rng: &mut impl Rng) -> Vec<Pos> {
        let starts = &cells[..agents];
        let mut goals: Vec<Pos> = Vec::with_capacity(agents);
        let mut options = Vec::new();
        for (i, &start) in starts.iter().enumerate() {
            options.clear();
            options.extend(
                cells
                    .iter()
                    .copied()
                    .filter(|g| *g != start && !goals.contains(g)),
            );
            if options.is_empty() {
                let j = (0..i).find(|&j| goals[j] != start).unwrap();
                let traded = goals[j];
                goals[j] = start;
                goals.push(traded);
                continue;
            }
            goals.push(options[rng.random_range(0..options.len() as u32) as usize]);
        }
        goals
    }

    #[test]
    fn goals_are_drawn_as_by_a_scan_over_the_cells() {
        let g = Grid::from_rows(&[".....", "..#..", ".....", "#...."]).unwrap();
        let cells: Vec<Pos> = g.free_cells().collect();
        for agents in 1..cells.len() {
            for seed in 0..8 {
                let mut shuffled = cells.clone();
                shuffled.shuffle(&mut rng(seed, 1));
                let (starts, goals) = draw_goals(&shuffled, agents, &mut rng(seed, 2)).unwrap();
                let expected = draw_goals_by_scanning(&shuffled, agents, &mut rng(seed, 2));
                assert_eq!(starts, shuffled[..agents]);
                assert_eq!(goals, expected, "{agents} agents, seed {seed}");
            }
        }
    }

    #[test]
    fn goals_near_their_starts_stay_within_the_distance() {
        let g = crate::generate::random_grid(64, 48, 0.2, &mut rng(3, 0));
        let c = Components::new(&g);
        let (s, goals) = place_agents_near(&g, 300, 6, &mut rng(3, 1)).unwrap();
        let distinct: std::collections::HashSet<_> = goals.iter().collect();
        assert_eq!(distinct.len(), 300);
        for (a, b) in s.iter().zip(&goals) {
            assert_ne!(a, b);
            assert!(c.connected(*a, *b));
            let d = a.row.abs_diff(b.row) + a.col.abs_diff(b.col);
            assert!(d <= 6, "{a:?} -> {b:?}");
        }
        let again = place_agents_near(&g, 300, 6, &mut rng(3, 1)).unwrap();
        assert_eq!((s, goals), again);
    }

    #[test]
    fn uses_only_the_largest_component() {
        let g = Grid::from_rows(&[".#...", ".#...", "##..."]).unwrap();
        let c = Components::new(&g);
        let big = c.of(Pos::new(0, 2));
        for seed in 0..20 {
            let (s, goals) = place_agents(&g, 5, &mut rng(seed, 1)).unwrap();
            assert!(s.iter().chain(&goals).all(|&p| c.of(p) == big));
        }
    }
}
