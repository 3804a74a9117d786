//! Starts and goals: distinct cells, each goal reachable from its agent's start.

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

/// Draws `agents` starts (distinct) and goals (distinct, never the agent's own start,
/// in the start's connected component), uniformly among the cells that qualify.
pub fn place_agents(
    grid: &Grid,
    agents: usize,
    rng: &mut impl Rng,
) -> Result<(Vec<Pos>, Vec<Pos>), PlacementError> {
    let components = Components::new(grid);
    let mut members: Vec<Vec<Pos>> = vec![Vec::new(); components.count()];
    let mut candidates: Vec<Pos> = grid.free_cells().collect();
    for &p in &candidates {
        if let Some(c) = components.of(p) {
            members[c as usize].push(p);
        }
    }
    candidates.shuffle(rng);
    let mut goal_taken = vec![false; grid.cells()];
    let (mut starts, mut goals) = (Vec::with_capacity(agents), Vec::with_capacity(agents));
    let mut options = Vec::new();
    for start in candidates {
        if starts.len() == agents {
            break;
        }
        let Some(component) = components.of(start) else {
            continue;
        };
        options.clear();
        options.extend(
            members[component as usize]
                .iter()
                .copied()
                .filter(|&g| g != start && !goal_taken[grid.index(g)]),
        );
        if options.is_empty() {
            continue;
        }
        let goal = options[rng.random_range(0..options.len() as u32) as usize];
        goal_taken[grid.index(goal)] = true;
        starts.push(start);
        goals.push(goal);
    }
    if starts.len() < agents {
        return Err(PlacementError::TooManyAgents {
            agents,
            placed: starts.len(),
        });
    }
    Ok((starts, goals))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::rng;

    #[test]
    fn fills_a_map_but_no_more() {
        let g = Grid::from_rows(&["...", "#.#"]).unwrap();
        let (s, goals) = place_agents(&g, 4, &mut rng(1, 1)).unwrap();
        assert_eq!(s.len(), 4);
        assert!(s.iter().zip(&goals).all(|(a, b)| a != b));
        assert!(matches!(
            place_agents(&g, 5, &mut rng(1, 1)),
            Err(PlacementError::TooManyAgents {
                agents: 5,
                placed: 4
            })
        ));
    }

    #[test]
    fn never_places_across_walls() {
        let g = Grid::from_rows(&[".#..", ".#..", "##.."]).unwrap();
        let c = Components::new(&g);
        for seed in 0..20 {
            let (s, goals) = place_agents(&g, 3, &mut rng(seed, 1)).unwrap();
            assert!(s.iter().zip(&goals).all(|(&a, &b)| c.connected(a, b)));
        }
    }
}
