//! The low level: space-time A* for one agent under its constraints. Among shortest
//! paths it returns one with the fewest conflicts with the other agents' paths.

use crate::constraint::Constraints;
use crate::paths::{ConflictTable, Path};
use dtzoo_mapf::hash::FastMap;
use dtzoo_mapf::{CellGraph, Clock, SolveError};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

struct State {
    cell: u32,
    parent: u32,
}

const NONE: u32 = u32::MAX;

/// A shortest path from `start` that ends on `goal` for good, under `constraints`;
/// `Ok(None)` when the constraints leave none.
/// (One A* loop over time-expanded cells; its state is local to the loop.)
pub fn plan(
    graph: &CellGraph,
    dist: &[u32],
    start: u32,
    goal: u32,
    constraints: &Constraints,
    table: &ConflictTable,
    clock: &Clock,
) -> Result<Option<Path>, SolveError> {
    // Past the last constraint, time no longer matters: states collapse to `steady`.
    let steady = constraints.last + 1;
    // It ends on its goal after its last constraint there and after its last visit
    // elsewhere, from which the goal is still its distance away.
    let visits = constraints.visits();
    let settle = constraints.last_on_goal.map_or(0, |t| t + 1);
    let elsewhere = || visits.iter().filter(|&&(_, c)| c != goal);
    let away = elsewhere().map(|&(t, _)| t).max().unwrap_or(0);
    let visited = elsewhere()
        .map(|&(t, c)| t + dist[c as usize])
        .max()
        .unwrap_or(0)
        .max(settle);
    let h = |cell: u32, t: u32| dist[cell as usize].max(visited.saturating_sub(t));
    // Distances to each cell it must visit, to drop states that cannot be there in time.
    let to_visit: Vec<Vec<u32>> = visits.iter().map(|&(_, c)| graph.distances_to(c)).collect();
    let in_time = |cell: u32, t: u32| {
        let next = visits.partition_point(|&(tv, _)| tv <= t);
        visits
            .get(next)
            .is_none_or(|&(tv, _)| to_visit[next][cell as usize] <= tv - t)
    };
    let mut states = vec![State {
        cell: start,
        parent: NONE,
    }];
    // (cell, time key) → (time, conflicts) of the best state seen.
    let mut best: FastMap<(u32, u32), (u32, u32)> = FastMap::default();
    best.insert((start, 0), (0, 0));
    let mut open = BinaryHeap::new();
    open.push(Reverse((h(start, 0), 0u32, Reverse(0u32), 0u32)));
    let mut expanded = 0u64;
    while let Some(Reverse((_, conflicts, Reverse(t), id))) = open.pop() {
        let cell = states[id as usize].cell;
        let key = (cell, t.min(steady));
        if best
            .get(&key)
            .is_some_and(|&(bt, bc)| (bt, bc) < (t, conflicts))
        {
            continue; // a better copy was expanded or is queued
        }
        if cell == goal && t >= settle && t >= away {
            let mut path = Vec::with_capacity(t as usize + 1);
            let mut at = id;
            while at != NONE {
                path.push(states[at as usize].cell);
                at = states[at as usize].parent;
            }
            path.reverse();
            return Ok(Some(path));
        }
        expanded += 1;
        if expanded.is_multiple_of(4096) && clock.timed_out() {
            return Err(clock.timeout());
        }
        let t2 = t + 1;
        for &to in graph.neighbours(cell).iter().chain(std::iter::once(&cell)) {
            if !constraints.allows(cell, to, t2) || !(visits.is_empty() || in_time(to, t2)) {
                continue;
            }
            let c2 = conflicts + table.conflicts(cell, to, t2);
            let key2 = (to, t2.min(steady));
            if best.get(&key2).is_some_and(|&old| old <= (t2, c2)) {
                continue;
            }
            best.insert(key2, (t2, c2));
            let id2 = states.len() as u32;
            states.push(State {
                cell: to,
                parent: id,
            });
            open.push(Reverse((t2 + h(to, t2), c2, Reverse(t2), id2)));
        }
    }
    Ok(None)
}
