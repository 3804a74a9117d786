//! dtzoo-lacam: LaCAM* with PIBT as the configuration generator, guided by
//! space-utilisation paths (`scatter`) as in LaCAM3.
//!
//! Complete (it finds a plan whenever one exists, given time and memory) and anytime:
//! with a time limit it keeps improving the first plan until the limit, unless
//! `anytime` is off. Plans are returned with their standard sum of costs.

mod pibt;
mod refine;
mod scatter;
mod search;

use dtzoo_mapf::Clock;
use dtzoo_mapf::expert::require_static;
use dtzoo_mapf::generate::rng;
use dtzoo_mapf::graph::trim_trailing_waits;
use dtzoo_mapf::options::{Configure, OptionError, parse};
use dtzoo_mapf::rand_chacha::ChaCha8Rng;
use dtzoo_mapf::{
    Budget, CellGraph, Components, Expert, Guarantee, Instance, Pos, Problem, Solution, SolveError,
};
use refine::Refiner;
use scatter::Scatter;
use search::{NoPlan, Search};
use std::collections::BTreeMap;

/// How LaCAM runs.
#[derive(Debug, Clone, PartialEq)]
pub struct LacamConfig {
    /// Keep improving after the first plan until the time limit (LaCAM*).
    pub anytime: bool,
    /// PIBT's swap operation (LaCAM2/3): much better in corridors and mazes.
    pub swap: bool,
    /// Seed of the tie-breaking and constraint orders.
    pub seed: u64,
    /// Memory bound on the search, in bytes (roughly).
    pub memory_bytes: usize,
    /// Chance that a return to a known configuration restarts from the root instead.
    pub restart_rate: f64,
    /// After the first plan, improve it by large neighbourhood search (LaCAM3's refiner).
    pub lns: bool,
    /// With `lns`, the share of the improvement time LaCAM* keeps searching first.
    pub lacam_share: f64,
    /// Agents replanned together by LNS.
    pub neighbourhood: usize,
    /// Guide PIBT by space-utilisation paths (SUO, as LaCAM3): see `scatter`.
    pub scatter: bool,
}

impl Default for LacamConfig {
    fn default() -> Self {
        LacamConfig {
            anytime: true,
            swap: true,
            seed: 0,
            memory_bytes: 4 << 30,
            restart_rate: 0.001,
            lns: true,
            lacam_share: 0.1,
            neighbourhood: 8,
            scatter: true,
        }
    }
}

#[derive(Debug, Clone, Default)]
pub struct Lacam {
    pub config: LacamConfig,
}

impl Configure for LacamConfig {
    fn keys(&self) -> &'static str {
        if self.anytime {
            "seed=N, swap=BOOL, restart=P, scatter=BOOL, lns=BOOL, lacam_share=F, neighbourhood=N"
        } else {
            "seed=N, swap=BOOL, restart=P, scatter=BOOL"
        }
    }

    fn set(&mut self, key: &str, value: &str) -> Result<(), OptionError> {
        match key {
            "seed" => self.seed = parse(key, value)?,
            "swap" => self.swap = parse(key, value)?,
            "restart" => self.restart_rate = parse(key, value)?,
            "scatter" => self.scatter = parse(key, value)?,
            // What LaCAM* does after its first plan: for the anytime expert only.
            "lns" if self.anytime => self.lns = parse(key, value)?,
            "lacam_share" if self.anytime => self.lacam_share = parse(key, value)?,
            "neighbourhood" if self.anytime => self.neighbourhood = parse(key, value)?,
            _ => return Err(OptionError::Unknown(key.to_string())),
        }
        Ok(())
    }
}

impl Lacam {
    pub fn new(config: LacamConfig) -> Lacam {
        Lacam { config }
    }

    /// The first plan only (LaCAM without the anytime part).
    pub fn first_solution() -> Lacam {
        Lacam::new(LacamConfig {
            anytime: false,
            ..LacamConfig::default()
        })
    }
}

impl Expert for Lacam {
    fn name(&self) -> &str {
        if self.config.anytime {
            "lacam"
        } else {
            "lacam-first"
        }
    }

    fn description(&self) -> String {
        if self.config.anytime {
            "LaCAM* (Okumura 2023): PIBT-guided lazy search; first plan fast, then better ones until the time limit".into()
        } else {
            "LaCAM (Okumura 2023): PIBT-guided lazy search; returns its first plan".into()
        }
    }

    fn guarantee(&self) -> Guarantee {
        Guarantee::Complete
    }

    fn solve(&self, instance: &Instance, budget: &Budget) -> Result<Solution, SolveError> {
        let clock = budget.start();
        require_static(self.name(), instance)?;
        let problem = Problem::new(instance);
        let graph = &problem.graph;
        let n = instance.agents();
        let anytime = self.config.anytime && budget.is_limited();
        let mut rng = rng(self.config.seed, 11);
        let mut paths: Vec<Vec<Pos>> = vec![Vec::new(); n];
        let groups = groups_by_component(instance);
        let mut left = n;
        for (k, group) in groups.iter().enumerate() {
            let starts: Vec<u32> = group.iter().map(|&i| problem.starts[i]).collect();
            let goals: Vec<u32> = group.iter().map(|&i| problem.goals[i]).collect();
            let dist: Vec<Vec<u32>> = group.iter().map(|&i| problem.dist[i].clone()).collect();
            // Improvement time (and work) in proportion to the agents; the largest group
            // comes last and gets what is left.
            let refine = if k + 1 < groups.len() {
                clock.share(group.len() as f64 / left as f64)
            } else {
                clock.clone()
            };
            left -= group.len();
            // LaCAM* improves the plan for a part of the budget, LNS for the rest.
            let (search_until, patience) = if self.config.lns && refine.is_limited() {
                (
                    refine.share(self.config.lacam_share),
                    Some(refine.share(PATIENCE)),
                )
            } else {
                (refine.clone(), None)
            };
            // The paths take at most half the budget left, as LaCAM3's do.
            let scatter = self.config.scatter.then(|| {
                let until = clock.share(0.5);
                Scatter::new(graph, &dist, &starts, &goals, &until, &mut rng)
            });
            let lower_bound: u64 = starts
                .iter()
                .zip(&dist)
                .map(|(&s, d)| u64::from(d[s as usize]))
                .sum();
            let outcome = self.portfolio(
                graph,
                &dist,
                &starts,
                &goals,
                anytime,
                scatter.as_ref(),
                &clock,
                &search_until,
                patience.map(|p| (2 * lower_bound.max(1), p)),
                &mut rng,
            )?;
            let mut cells: Vec<Vec<u32>> = (0..group.len())
                .map(|slot| {
                    let mut path: Vec<u32> = outcome.configs.iter().map(|c| c[slot]).collect();
                    trim_trailing_waits(&mut path);
                    path
                })
                .collect();
            if anytime && self.config.lns {
                let refiner = Refiner {
                    graph,
                    dist: &dist,
                    starts: &starts,
                    goals: &goals,
                    neighbourhood: self.config.neighbourhood,
                };
                refiner.run(&mut cells, &refine, &mut rng);
            }
            for (&agent, path) in group.iter().zip(problem.positions(cells)) {
                paths[agent] = path;
            }
        }
        Ok(Solution::from_paths(self.name(), paths, instance.goals(), 0.0).with_clock(&clock))
    }
}

impl Lacam {
    /// LaCAM* and LaCAM take turns on fresh searches with growing shares of iterations
    /// until one finds a plan: LaCAM*'s returns to known configurations give much
    /// shorter first plans, while LaCAM's skipping gets out of corridor deadlocks that
    /// LaCAM* circles in (and vice versa on others). Both are complete, and the shares
    /// double every round, so the portfolio is complete too.
    #[allow(clippy::too_many_arguments)]
    fn portfolio(
        &self,
        graph: &CellGraph,
        dist: &[Vec<u32>],
        starts: &[u32],
        goals: &[u32],
        anytime: bool,
        scatter: Option<&Scatter>,
        clock: &Clock,
        refine: &Clock,
        patience: Option<(u64, Clock)>,
        rng: &mut ChaCha8Rng,
    ) -> Result<search::Outcome, SolveError> {
        let per_node = 16 * starts.len() + 160;
        let max_nodes = (self.config.memory_bytes / per_node).max(1000);
        for round in 0u32.. {
            let reinsert = round.is_multiple_of(2);
            let share = FIRST_SHARE << (round / 2).min(40);
            let mut search = Search::new(graph, dist, goals, self.config.swap, scatter, max_nodes)
                .with_restarts(self.config.restart_rate)
                .with_style(reinsert, share);
            if let Some((good_enough, clock)) = &patience {
                search = search.with_patience(*good_enough, clock.clone());
            }
            match search.run(starts, anytime, clock, refine, rng) {
                Ok(outcome) => return Ok(outcome),
                Err(NoPlan::Failed(e)) => return Err(e),
                Err(NoPlan::Slice) => continue,
            }
        }
        unreachable!("the rounds only end with a plan or a failure")
    }
}

/// With LNS on, the most of the improvement time LaCAM* may take while its plan costs
/// over twice the lower bound.
const PATIENCE: f64 = 0.6;

/// Iterations of the first round of [`Lacam::portfolio`].
const FIRST_SHARE: u64 = 20_000;

/// Agents in different connected components never meet: each group is its own problem.
/// Groups come smallest first.
fn groups_by_component(instance: &Instance) -> Vec<Vec<usize>> {
    let components = Components::new(instance.grid());
    let mut groups: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
    for (i, &s) in instance.starts().iter().enumerate() {
        groups
            .entry(components.of(s).expect("starts are free cells"))
            .or_default()
            .push(i);
    }
    let mut groups: Vec<Vec<usize>> = groups.into_values().collect();
    groups.sort_by_key(Vec::len);
    groups
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::generate::{self, GenSpec, MapKind};
    use dtzoo_mapf::{Grid, validate};

    #[test]
    fn solves_a_corridor_swap_with_a_pocket() {
        // Two agents must pass each other in a corridor with one side pocket.
        let grid = Grid::from_rows(&["#.###", ".....", "#####"]).unwrap();
        let inst = Instance::new(
            "c",
            grid,
            vec![Pos::new(1, 0), Pos::new(1, 4)],
            vec![Pos::new(1, 4), Pos::new(1, 0)],
            64,
        )
        .unwrap();
        for expert in [Lacam::default(), Lacam::first_solution()] {
            let s = expert.solve(&inst, &Budget::seconds(1.0)).unwrap();
            validate(&inst, &s).unwrap();
        }
    }

    #[test]
    fn knows_when_there_is_no_plan() {
        let grid = Grid::from_rows(&["..."]).unwrap();
        let inst = Instance::new(
            "x",
            grid,
            vec![Pos::new(0, 0), Pos::new(0, 2)],
            vec![Pos::new(0, 2), Pos::new(0, 0)],
            64,
        )
        .unwrap();
        let e = Lacam::default()
            .solve(&inst, &Budget::seconds(5.0))
            .unwrap_err();
        assert!(matches!(e, SolveError::Unsolvable(_)), "{e}");
    }

    #[test]
    fn solves_random_and_maze_instances() {
        for kind in [MapKind::Random, MapKind::Maze] {
            for seed in 0..10 {
                let spec = GenSpec {
                    kind,
                    width: 16,
                    height: 16,
                    density: 0.2,
                    agents: 24,
                    seed,
                    max_steps: 128,
                };
                let inst = generate::instance(&spec, "t").unwrap();
                let s = Lacam::first_solution()
                    .solve(&inst, &Budget::seconds(5.0))
                    .unwrap();
                validate(&inst, &s).unwrap();
                let better = Lacam::default()
                    .solve(&inst, &Budget::seconds(0.05))
                    .unwrap();
                validate(&inst, &better).unwrap();
            }
        }
    }
}
