//! dtzoo-cbs: Conflict-Based Search (Sharon et al. 2015), optimal for the standard sum
//! of costs, with cardinal conflicts split first, bypassing (Boyarski et al. 2015), an
//! admissible heuristic (CG, Felner et al. 2018, or WDG, Li et al. 2019), and target,
//! rectangle and corridor reasoning (Li et al. 2020, 2019, 2020) and disjoint splitting
//! (Li et al. 2019), each behind its own option.
//!
//! - `constraint`: vertex, edge and target constraints as the low level indexes them.
//! - `low_level`: space-time A*, fewest conflicts among shortest paths.
//! - `mdd`: decision diagrams of shortest paths, for cardinality.
//! - `conflict`: finding and classifying conflicts.
//! - `heuristic`: the minimum vertex cover of the cardinal conflict graph.
//! - `wdg`: pairs' extra costs and their edge-weighted vertex cover.
//! - `rectangle`: rectangle conflicts and their barriers (4-connected grids).
//! - `corridor`: head-on conflicts in corridors and their range constraints.
//! - `search`: the constraint tree, and disjoint splitting.

mod conflict;
mod constraint;
mod corridor;
mod heuristic;
mod low_level;
mod mdd;
mod paths;
mod rectangle;
mod search;
mod wdg;

pub use heuristic::Heuristic;
pub use search::Options;

use dtzoo_mapf::expert::require_static;
use dtzoo_mapf::options::{Configure, OptionError, parse};
use dtzoo_mapf::{Budget, Expert, Guarantee, Instance, Problem, Solution, SolveError};
use search::Search;

#[derive(Debug, Clone)]
pub struct Cbs {
    pub options: Options,
}

impl Configure for Cbs {
    fn keys(&self) -> &'static str {
        "cardinal=BOOL, bypass=BOOL, heuristic=none|cg|wdg, target=BOOL, rectangle=BOOL, corridor=BOOL, disjoint=BOOL"
    }

    fn set(&mut self, key: &str, value: &str) -> Result<(), OptionError> {
        match key {
            "cardinal" => self.options.cardinal_first = parse(key, value)?,
            "bypass" => self.options.bypass = parse(key, value)?,
            "heuristic" => self.options.heuristic = parse(key, value)?,
            "target" => self.options.target = parse(key, value)?,
            "rectangle" => self.options.rectangle = parse(key, value)?,
            "corridor" => self.options.corridor = parse(key, value)?,
            "disjoint" => self.options.disjoint = parse(key, value)?,
            _ => return Err(OptionError::Unknown(key.to_string())),
        }
        Ok(())
    }
}

impl Default for Cbs {
    fn default() -> Self {
        Cbs {
            options: Options {
                cardinal_first: true,
                bypass: true,
                heuristic: Heuristic::Wdg,
                target: true,
                rectangle: true,
                corridor: true,
                disjoint: false,
            },
        }
    }
}

impl Expert for Cbs {
    fn name(&self) -> &str {
        "cbs"
    }

    fn description(&self) -> String {
        "CBS (Sharon 2015) with cardinal conflicts first, bypass, WDG, and target, rectangle and corridor reasoning: optimal sum of costs".into()
    }

    fn guarantee(&self) -> Guarantee {
        Guarantee::Optimal
    }

    fn solve(&self, instance: &Instance, budget: &Budget) -> Result<Solution, SolveError> {
        let clock = budget.start();
        require_static(self.name(), instance)?;
        let problem = Problem::new(instance);
        let mut search = Search::new(
            &problem.graph,
            &problem.dist,
            &problem.starts,
            &problem.goals,
            self.options,
        );
        let paths = search.run(&clock)?;
        Ok(problem
            .solution(self.name(), paths.iter().map(|p| p.to_vec()), 0.0)
            .with_clock(&clock))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::{Grid, Pos, validate};

    fn inst(rows: &[&str], starts: &[(u16, u16)], goals: &[(u16, u16)]) -> Instance {
        let p = |v: &[(u16, u16)]| v.iter().map(|&(r, c)| Pos::new(r, c)).collect();
        Instance::new("t", Grid::from_rows(rows).unwrap(), p(starts), p(goals), 64).unwrap()
    }

    #[test]
    fn optimal_on_small_cases() {
        // Head-on in a corridor with pockets: every variant finds the same optimum.
        let i = inst(&["..#..", "....."], &[(1, 0), (1, 4)], &[(1, 4), (1, 0)]);
        let mut socs = Vec::new();
        // (cardinal first, bypass, heuristic, the four levers, disjoint alone)
        let plain = |cardinal_first, bypass, heuristic, levers: bool, disjoint: bool| Options {
            cardinal_first,
            bypass,
            heuristic,
            target: levers,
            rectangle: levers,
            corridor: levers,
            disjoint: levers || disjoint,
        };
        for options in [
            plain(true, true, Heuristic::Cg, false, false),
            plain(true, true, Heuristic::Wdg, true, true),
            plain(false, false, Heuristic::None, false, false),
            plain(true, false, Heuristic::None, false, false),
            plain(false, false, Heuristic::None, false, true),
        ] {
            let s = Cbs { options }.solve(&i, &Budget::seconds(5.0)).unwrap();
            validate(&i, &s).unwrap();
            socs.push(s.soc);
        }
        assert!(socs.iter().all(|&s| s == socs[0]), "{socs:?}");
        // Agent 0 must leave its goal into the pocket below and come back: 3 + 3.
        let i = inst(&["....", "#.##"], &[(0, 1), (0, 3)], &[(0, 1), (0, 0)]);
        let s = Cbs::default().solve(&i, &Budget::seconds(5.0)).unwrap();
        validate(&i, &s).unwrap();
        assert_eq!(s.soc, 6);
    }

    /// Nodes generated and sum of costs of CBS with `options` on `i`.
    fn nodes_and_soc(i: &Instance, options: Options) -> (u64, u64) {
        let problem = Problem::new(i);
        let (g, d) = (&problem.graph, &problem.dist);
        let mut search = Search::new(g, d, &problem.starts, &problem.goals, options);
        let clock = Budget::seconds(5.0).start();
        let paths = search.run(&clock).unwrap();
        (
            search.generated,
            paths.iter().map(|p| p.len() as u64 - 1).sum(),
        )
    }

    /// Nodes generated with one lever off and on (the other three off), each without
    /// a heuristic and with CG; every run must find the optimum `soc`. Asserts that the
    /// lever cuts the tree at least fourfold under both (the counts: 16 -> 1 for target
    /// reasoning, 6,144 -> 2 for rectangles, 1,022 -> 2 for the corridor, no heuristic).
    fn lever_cuts_the_tree(i: &Instance, soc: u64, lever: fn(&mut Options, bool)) {
        let mut runs = [0; 4];
        let settings = [(false, Heuristic::None), (false, Heuristic::Cg)];
        let settings = settings.into_iter().chain(settings.map(|(_, h)| (true, h)));
        for (run, (on, heuristic)) in runs.iter_mut().zip(settings) {
            let mut options = Options {
                heuristic,
                target: false,
                rectangle: false,
                corridor: false,
                disjoint: false,
                ..Cbs::default().options
            };
            lever(&mut options, on);
            let s = Cbs { options }.solve(i, &Budget::seconds(20.0)).unwrap();
            validate(i, &s).unwrap();
            let (nodes, found) = nodes_and_soc(i, options);
            assert_eq!((s.soc, found), (soc, soc), "{options:?}");
            *run = nodes;
        }
        let [off_none, off_cg, on_none, on_cg] = runs;
        assert!(on_none * 4 <= off_none, "{runs:?} (off, on: none, CG)");
        assert!(on_cg * 4 <= off_cg, "{runs:?} (off, on: none, CG)");
    }

    #[test]
    fn target_reasoning_cuts_the_tree_where_an_agent_must_arrive_late() {
        // Agent 0 waits in the pocket below column 8 and reaches its goal (0, 10) only
        // after agent 1 has passed on its way to the corridor's end: 0 takes 11 steps
        // instead of 3, 1 its 14. Without target reasoning CBS pushes 0's arrival (or
        // 1's passage) back one step per split.
        let i = inst(
            &["...............", "########.######"],
            &[(1, 8), (0, 0)],
            &[(0, 10), (0, 14)],
        );
        lever_cuts_the_tree(&i, 25, |o, on| o.target = on);
    }

    #[test]
    fn a_goal_settled_early_is_kept_from_every_agent_at_once() {
        // Agent 0 waits in the pocket above (1, 7), its goal, while agents 1 to 6 pass
        // along row 1 or 2 to the far end; the optimum is 62. Where a split settles
        // agent 0 early, every agent is kept off its goal and replanned in that one
        // child: 12 nodes with no heuristic. Keeping only the pair's other agent off
        // took 32, one more split for each agent that passes there later.
        let (k, top, lane) = (6, "#######.#######", "...............");
        let starts: Vec<(u16, u16)> = std::iter::once((0, 7))
            .chain((0..k).map(|j| (1, j)))
            .collect();
        let goals: Vec<(u16, u16)> = std::iter::once((1, 7))
            .chain((0..k).map(|j| (1, 14 - (k - 1 - j))))
            .collect();
        let i = inst(&[top, lane, lane], &starts, &goals);
        let options = Options {
            heuristic: Heuristic::None,
            ..Cbs::default().options
        };
        let s = Cbs { options }.solve(&i, &Budget::seconds(5.0)).unwrap();
        validate(&i, &s).unwrap();
        let (nodes, soc) = nodes_and_soc(&i, options);
        assert_eq!((s.soc, soc), (62, 62));
        assert!(nodes <= 16, "{nodes} nodes");
    }

    #[test]
    fn rectangle_reasoning_splits_once_where_every_pair_of_shortest_paths_collides() {
        // On an open 8x8 grid agent 0 crosses columns 1..6 within rows 1..6 and agent 1
        // crosses rows 1..6 within columns 1..6: whatever shortest paths they take, they
        // meet, so one of them must wait once (SoC 12 + 12 + 1). Vertex splits only
        // move the meeting; one pair of barriers ends it.
        let i = inst(&["........"; 8], &[(1, 0), (0, 1)], &[(6, 7), (7, 6)]);
        lever_cuts_the_tree(&i, 25, |o, on| o.rectangle = on);
    }

    #[test]
    fn corridor_reasoning_lets_one_agent_wait_for_the_whole_corridor() {
        // Two rooms joined by a corridor of 7 cells, the agents swapping sides: one
        // must wait in its room until the other has crossed (29 in all). Vertex and
        // edge splits push the meeting one step along the corridor at a time; one
        // range split ends it.
        let i = inst(
            &["..#######..", "...........", "..#######.."],
            &[(1, 0), (1, 10)],
            &[(1, 10), (1, 0)],
        );
        lever_cuts_the_tree(&i, 29, |o, on| o.corridor = on);
    }

    #[test]
    fn budget_ends_cleanly() {
        let i = inst(&["..."], &[(0, 0), (0, 2)], &[(0, 2), (0, 0)]);
        let e = Cbs::default()
            .solve(
                &i,
                &Budget {
                    time_limit: Some(std::time::Duration::from_millis(200)),
                    node_limit: Some(1000),
                    work_limit: None,
                },
            )
            .unwrap_err();
        assert!(e.is_budget(), "{e}");
    }
}
