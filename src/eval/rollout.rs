//! Episodes of DT agents: a wave of episodes of one agent count plays in lockstep as
//! one batch (each agent one lane of the policy); waves run in parallel across cores.

use super::policy::{Choice, DetourRule, DtPolicy, Seen, is_crowded};
use super::shield::{Pibt, Ranked, Ranking, Shield, blended_ranking, distance_ranking, ranking};
use crate::acting::{Clock, Target, Window, shortest_path_target};
use crate::env::{
    Descent, Detour, EpisodeMetrics, HEURISTIC_PLANES, ObsKind, Observations, Observer, OnTarget,
    Resting, RewardScheme, StepEvent, World,
};
use crate::llm::{Query, Steer, Takeover, Tally};
use crate::model::{ACTIONS, DecisionTransformer, ModelConfig};
use burn::tensor::Device;
use dtzoo_mapf::distance::DistanceField;
use dtzoo_mapf::{Action, Instance, Pos};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::HashMap;

/// How the agents act, as the rollout reads it (from [`crate::acting::Acting`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rules {
    pub target: Target,
    /// Added to every shortest-path return-to-go target of an agent off its goal
    /// (`auto`'s start, `replan`'s every step, a detour's way, a new goal's).
    pub target_offset: f32,
    pub window: Window,
    pub clock: Clock,
    pub choice: Choice,
    /// What the chosen joint action passes through before it is played.
    pub shield: Shield,
    /// Where a shielded agent's ranking of its actions comes from.
    pub shield_ranking: Ranked,
    /// Seeds the sampling (with `choice.temperature`); episode i uses seed + i.
    pub seed: u64,
    /// Episodes played together as one batch (of the same agent count).
    pub wave: usize,
    /// When a [`Steer`] (an LLM, the oracle) takes over from the DT.
    pub takeover: Takeover,
}

impl Rules {
    /// The rules of `acting`, `wave` episodes played together.
    pub fn new(acting: &crate::acting::Acting, wave: usize) -> Rules {
        let a = acting;
        Rules {
            target: a.target.target,
            target_offset: a.target.target_offset,
            window: a.history.window,
            clock: a.history.clock,
            choice: Choice {
                mask_walls: a.masks.mask_walls,
                temperature: a.sample.temperature(),
                unstick_after: a.unstick.unstick_after.get(),
                unstick_temperature: a.unstick.unstick_temperature.max(1e-3),
                yield_after: a.yielding.yield_after.get(),
                back_off_after: a.back_off.back_off_after.get(),
                detour: a.detour.detour_after.get().map(|after| DetourRule {
                    after,
                    penalty: a.detour.detour_penalty,
                    narrow: a.detour.detour_narrow.get(),
                    memory: a.detour.detour_memory.get(),
                }),
            },
            shield: a.shield.shield,
            shield_ranking: a.shield.shield_ranking,
            seed: a.seed,
            wave: wave.max(1),
            takeover: a.takeover.takeover(),
        }
    }
}

impl Default for Rules {
    fn default() -> Self {
        Rules {
            target: Target::ShortestPath,
            target_offset: 0.0,
            window: Window::default(),
            clock: Clock::default(),
            choice: Choice::default(),
            shield: Shield::None,
            shield_ranking: Ranked::Policy,
            seed: 0,
            wave: 8,
            takeover: Takeover {
                after: None,
                steps: 5,
            },
        }
    }
}

/// One agent at the end of an episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AgentOutcome {
    /// On its goal at the end.
    pub solved: bool,
    /// The step (counting the first as 1) from which it stayed on its goal, or the
    /// episode's length.
    pub solve_time: u64,
    /// Shortest-path distance from its start to its (first) goal.
    pub start_distance: Option<u32>,
    /// Shortest-path distance from where it ended to its (last) goal.
    pub final_distance: Option<u32>,
    /// Its moves cancelled by other agents.
    pub collisions: u32,
}

/// One played episode: its metrics, each agent's outcome and every joint action.
#[derive(Debug, Clone, Serialize)]
pub struct Episode {
    /// The instance's index in the suite.
    pub index: usize,
    pub instance: String,
    pub agents: usize,
    #[serde(flatten)]
    pub metrics: EpisodeMetrics,
    #[serde(skip)]
    pub outcomes: Vec<AgentOutcome>,
    /// `actions[t * agents + i]`: agent i's action index at step t.
    #[serde(skip)]
    pub actions: Vec<u8>,
    /// The LLM's part (zero without one).
    #[serde(skip)]
    pub llm: Tally,
    /// Steps at which the LLM (or the oracle) chose the actions.
    #[serde(skip)]
    pub steered: Vec<u32>,
}

/// One running episode of a wave.
struct Play<'a> {
    index: usize,
    instance: &'a Instance,
    world: World,
    observer: Observer,
    obs: Observations,
    /// The heuristic planes (4 × F rows per agent) when the model reads them.
    heuristic: Vec<u64>,
    /// Per goal: which moves lead to it (heuristic planes).
    descents: HashMap<Pos, Descent>,
    events: Vec<StepEvent>,
    joint: Vec<Action>,
    actions: Vec<u8>,
    collisions: Vec<u32>,
    fields: HashMap<Pos, DistanceField>,
    rng: ChaCha8Rng,
    /// Steps the steerer still acts for; whether the static take-over happened.
    steer_left: u32,
    took_over: bool,
    llm: Tally,
    steered: Vec<u32>,
    /// Per agent: its closest distance to its current goal so far, and the steps
    /// since it last came closer (for `Choice::unstick_after`).
    best: Vec<u32>,
    stalled: Vec<u32>,
    /// Per agent: the steps in a row it has been crowded on its goal (for
    /// `Choice::yield_after`).
    crowded: Vec<u32>,
    /// Per agent: the steps in a row its most likely move has led into an agent (for
    /// `Choice::back_off_after`).
    blocked: Vec<u32>,
    /// The way round for agents that have stalled (for `Choice::detour`), and each
    /// agent's distance along it at this step.
    detour: Option<Detour>,
    detoured: Vec<Option<u32>>,
    /// What stalled agents remember of agents at rest (for `DetourRule::memory`).
    resting: Option<Resting>,
    /// The goals before the last step, and which of them it changed.
    last_goals: Vec<Pos>,
    new_goal: Vec<bool>,
    /// With [`Shield::Pibt`]: the shield, and each agent's ranking of its actions.
    pibt: Option<Pibt>,
    rankings: Vec<Ranking>,
}

impl Play<'_> {
    /// Updates each agent's stall count after a step.
    fn track_progress(&mut self) {
        for i in 0..self.instance.agents() {
            let (p, g) = (self.world.positions()[i], self.world.goals()[i]);
            let d = self.distance(g, p).unwrap_or(u32::MAX);
            if self.new_goal[i] || d < self.best[i] || d == 0 {
                self.best[i] = d;
                self.stalled[i] = 0;
                if let Some(r) = self.resting.as_mut() {
                    r.forget(i);
                }
            } else {
                self.stalled[i] += 1;
            }
        }
    }

    /// Writes every agent's heuristic planes for the current positions and goals.
    fn write_heuristic(&mut self, size: usize) {
        let h = HEURISTIC_PLANES * size;
        let grid = self.instance.grid();
        for i in 0..self.instance.agents() {
            let (p, g) = (self.world.positions()[i], self.world.goals()[i]);
            if !self.descents.contains_key(&g) {
                let field = self
                    .fields
                    .entry(g)
                    .or_insert_with(|| DistanceField::new(grid, g));
                self.descents.insert(g, Descent::from_field(grid, field));
            }
            self.descents[&g].write(p, size, &mut self.heuristic[i * h..(i + 1) * h]);
        }
    }

    /// For each agent off its goal that has not come closer to it for `after` steps:
    /// its cheapest way with the agents it sees (and remembers, [`Resting`]) in the way
    /// ([`Detour`]) into its heuristic planes (where the model reads them) and its
    /// cost into `detoured`.
    fn write_detours(&mut self, size: usize, after: u32) {
        let h = HEURISTIC_PLANES * size;
        self.detoured.fill(None);
        let Some(detour) = self.detour.as_mut() else {
            return;
        };
        let positions = self.world.positions();
        for i in 0..self.instance.agents() {
            let (p, g) = (positions[i], self.world.goals()[i]);
            if p == g || self.stalled[i] < after {
                continue;
            }
            let remembered = match self.resting.as_mut() {
                Some(r) => {
                    r.look(i, positions, size);
                    r.cells(i)
                }
                None => &[],
            };
            let Some(d) = detour.plan(g, p, positions, remembered, size) else {
                continue;
            };
            if !self.heuristic.is_empty() {
                detour.write(p, size, &mut self.heuristic[i * h..(i + 1) * h]);
            }
            self.detoured[i] = Some(d);
        }
    }

    /// Agent i's ranking of its actions for the shield, from its logits `l` and the
    /// action it chose as `ranked` says.
    fn rank(&mut self, i: usize, l: &[f32], ranked: Ranked) -> Ranking {
        let (at, goal) = (self.world.positions()[i], self.world.goals()[i]);
        self.distance(goal, at);
        let field = &self.fields[&goal];
        let dist = |c: Pos| field.get(c).unwrap_or(u32::MAX / 2);
        let grid = self.instance.grid();
        match ranked {
            Ranked::Policy => ranking(self.joint[i], l),
            Ranked::Distance => {
                let noise = std::array::from_fn(|_| self.rng.random::<f32>());
                distance_ranking(grid, at, dist, noise)
            }
            Ranked::Blend(w) => blended_ranking(grid, at, dist, l, w),
        }
    }

    fn distance(&mut self, goal: Pos, from: Pos) -> Option<u32> {
        let grid = self.instance.grid();
        self.fields
            .entry(goal)
            .or_insert_with(|| DistanceField::new(grid, goal))
            .get(from)
    }

    fn finish(mut self) -> Episode {
        let metrics = self.world.metrics();
        let n = self.instance.agents();
        let ep_length = u64::from(metrics.ep_length);
        let outcomes = (0..n)
            .map(|i| {
                let (p, g) = (self.world.positions()[i], self.world.goals()[i]);
                let start = self.instance.starts()[i];
                let first_goal = self.instance.goals()[i];
                let solve_time = self.world.solve_time(i).unwrap_or(ep_length);
                AgentOutcome {
                    solved: p == g,
                    solve_time,
                    start_distance: self.distance(first_goal, start),
                    final_distance: self.distance(g, p),
                    collisions: self.collisions[i],
                }
            })
            .collect();
        Episode {
            index: self.index,
            instance: self.instance.name().to_string(),
            agents: n,
            metrics,
            outcomes,
            actions: self.actions,
            llm: self.llm,
            steered: self.steered,
        }
    }
}

/// Plays `wave` (indices into the suite and their instances, all of one agent count
/// for a full batch, though any mix works) to the end with `policy`, and `steer` taking
/// over when `acting.takeover` says.
pub fn play_wave(
    wave: &[(usize, &Instance)],
    policy: &mut DtPolicy,
    acting: &Rules,
    obs_size: usize,
    steer: Option<&dyn Steer>,
) -> Result<Vec<Episode>, String> {
    let mut plays = Vec::with_capacity(wave.len());
    let mut targets = Vec::new();
    for &(index, instance) in wave {
        let n = instance.agents();
        let observer = Observer::new(instance.grid(), obs_size).map_err(|e| e.to_string())?;
        targets.extend(acting.target.for_instance(instance, acting.target_offset));
        plays.push(Play {
            index,
            instance,
            world: World::new(instance, OnTarget::Nothing),
            observer,
            obs: Observations::new(n, obs_size),
            heuristic: match policy.observation() {
                ObsKind::Paper => Vec::new(),
                ObsKind::Heuristic => vec![0; n * HEURISTIC_PLANES * obs_size],
            },
            descents: HashMap::new(),
            events: vec![StepEvent::default(); n],
            joint: vec![Action::Wait; n],
            actions: Vec::with_capacity(n * instance.max_steps() as usize),
            collisions: vec![0; n],
            fields: HashMap::new(),
            rng: ChaCha8Rng::seed_from_u64(acting.seed.wrapping_add(index as u64)),
            steer_left: 0,
            took_over: false,
            llm: Tally::default(),
            steered: Vec::new(),
            best: vec![u32::MAX; n],
            stalled: vec![0; n],
            crowded: vec![0; n],
            blocked: vec![0; n],
            detour: acting
                .choice
                .detour
                .map(|d| Detour::new(instance.grid(), d.penalty, d.narrow)),
            detoured: vec![None; n],
            resting: acting
                .choice
                .detour
                .and_then(|d| d.memory)
                .map(|k| Resting::new(instance.starts(), k)),
            last_goals: instance.goals().to_vec(),
            new_goal: vec![false; n],
            pibt: match acting.shield {
                Shield::None => None,
                Shield::Pibt { swap, away } => Some(Pibt::new(instance.grid(), n, swap, away)),
            },
            rankings: vec![Action::ALL; n],
        });
    }
    policy.reset(&targets);
    let mut done = Vec::with_capacity(wave.len());
    let mut events = Vec::new();
    while !plays.is_empty() {
        if acting.target == Target::Replan {
            let mut lane = 0;
            for p in &mut plays {
                for i in 0..p.instance.agents() {
                    let (pos, goal) = (p.world.positions()[i], p.world.goals()[i]);
                    policy.set_return(
                        lane,
                        shortest_path_target(p.distance(goal, pos), acting.target_offset),
                    );
                    lane += 1;
                }
            }
        }
        let mut lane = 0;
        for p in &mut plays {
            p.observer.observe_all(&p.world, &mut p.obs);
            if !p.heuristic.is_empty() {
                p.write_heuristic(obs_size);
            }
            if let Some(rule) = acting.choice.detour {
                p.write_detours(obs_size, rule.after);
                if acting.target == Target::Replan {
                    for (i, d) in p.detoured.iter().enumerate() {
                        if let Some(d) = *d {
                            policy.set_return(
                                lane + i,
                                shortest_path_target(Some(d), acting.target_offset),
                            );
                        }
                    }
                }
            }
            lane += p.instance.agents();
        }
        let views: Vec<Seen<'_>> = plays
            .iter()
            .map(|p| Seen {
                planes: &p.obs,
                heuristic: &p.heuristic,
            })
            .collect();
        let logits = policy.logits(&views);
        let mut lane = 0;
        let mut joint = Vec::with_capacity(policy.lanes());
        for p in &mut plays {
            for i in 0..p.instance.agents() {
                let l = &logits[lane * ACTIONS..(lane + 1) * ACTIONS];
                let view = p.obs.agent(i);
                if acting.choice.yield_after.is_some() {
                    p.crowded[i] = if is_crowded(&view) {
                        p.crowded[i] + 1
                    } else {
                        0
                    };
                }
                if acting.choice.back_off_after.is_some() {
                    p.blocked[i] = if acting.choice.is_blocked(l, &view) {
                        p.blocked[i] + 1
                    } else {
                        0
                    };
                }
                p.joint[i] = if acting.choice.yields(p.crowded[i]) {
                    p.crowded[i] = 0;
                    acting.choice.pick_aside(l, &view, &mut p.rng)
                } else if acting.choice.backs_off(p.blocked[i]) && p.rng.random::<bool>() {
                    p.blocked[i] = 0;
                    acting.choice.pick_aside(l, &view, &mut p.rng)
                } else {
                    acting
                        .choice
                        .for_stalled(p.stalled[i])
                        .pick(l, &view, &mut p.rng)
                };
                if p.pibt.is_some() {
                    p.rankings[i] = p.rank(i, l, acting.shield_ranking);
                }
                lane += 1;
            }
        }
        if let Some(steer) = steer {
            take_over(&mut plays, steer, &acting.takeover)?;
        }
        for p in &mut plays {
            // The steerer's steps are played as it chose them.
            let steered = p.steered.last() == Some(&p.world.steps());
            if p.pibt.is_none() || steered {
                continue;
            }
            // `Play::rank` made every agent's goal field this step.
            let (fields, goals) = (&p.fields, p.world.goals());
            let dist = |i: usize, c: Pos| fields[&goals[i]].get(c).unwrap_or(u32::MAX / 2);
            if let Some(pibt) = p.pibt.as_mut() {
                pibt.resolve(
                    p.instance.grid(),
                    p.world.positions(),
                    goals,
                    &p.rankings,
                    &dist,
                    &mut p.joint,
                );
            }
        }
        for p in &plays {
            joint.extend_from_slice(&p.joint);
        }
        policy.record(&joint);
        events.clear();
        let mut keep = Vec::with_capacity(policy.lanes());
        let mut new_goals = Vec::new();
        let mut lane = 0;
        for p in &mut plays {
            let n = p.instance.agents();
            let over = p
                .world
                .step(&p.joint, &mut p.events)
                .map_err(|e| e.to_string())?;
            p.actions.extend(p.joint.iter().map(|a| a.index()));
            for (c, e) in p.collisions.iter_mut().zip(&p.events) {
                *c += u32::from(e.cancel().is_some_and(crate::env::Cancel::is_collision));
            }
            events.extend_from_slice(&p.events);
            keep.extend(std::iter::repeat_n(!over, n));
            let mut changed = false;
            for i in 0..n {
                let (pos, goal) = (p.world.positions()[i], p.world.goals()[i]);
                p.new_goal[i] = goal != p.last_goals[i];
                if p.new_goal[i] {
                    p.last_goals[i] = goal;
                    changed = true;
                    new_goals.push((
                        lane + i,
                        shortest_path_target(p.distance(goal, pos), acting.target_offset),
                    ));
                }
            }
            if acting.choice.unstick_after.is_some() || acting.choice.detour.is_some() {
                p.track_progress();
            }
            if let Some(r) = p.resting.as_mut() {
                r.track(p.world.positions());
            }
            // Dynamic mode: the steerer acts from each goal change.
            if changed && steer.is_some() {
                p.steer_left = acting.takeover.steps;
            }
            lane += n;
        }
        policy.observe(&events);
        // A new goal: a shortest-path target restarts at what the new path earns.
        if acting.target == Target::ShortestPath {
            for (lane, value) in new_goals {
                policy.set_return(lane, value);
            }
        }
        policy.retain(&keep);
        let (running, over): (Vec<_>, Vec<_>) = plays.into_iter().partition(|p| !p.world.is_done());
        done.extend(over.into_iter().map(Play::finish));
        plays = running;
    }
    done.sort_by_key(|e| e.index);
    Ok(done)
}

/// Lets `steer` choose the joint actions of the episodes whose turn it is (the DT's
/// stand where it gives none).
fn take_over(plays: &mut [Play<'_>], steer: &dyn Steer, takeover: &Takeover) -> Result<(), String> {
    for p in plays.iter_mut() {
        let static_episode = p.instance.goal_changes().is_empty();
        let at = takeover.static_step(p.instance.max_steps());
        if static_episode && !p.took_over && p.world.steps() == at {
            p.took_over = true;
            let off_goal = p
                .world
                .positions()
                .iter()
                .zip(p.world.goals())
                .any(|(a, b)| a != b);
            if off_goal {
                p.steer_left = takeover.steps;
            }
        }
    }
    let asking: Vec<usize> = (0..plays.len())
        .filter(|&i| plays[i].steer_left > 0)
        .collect();
    if asking.is_empty() {
        return Ok(());
    }
    let queries: Vec<Query<'_>> = asking
        .iter()
        .map(|&i| Query {
            grid: plays[i].instance.grid(),
            positions: plays[i].world.positions(),
            goals: plays[i].world.goals(),
            step: plays[i].world.steps(),
        })
        .collect();
    let answers = steer.steer(&queries).map_err(|e| e.to_string())?;
    for (&i, answer) in asking.iter().zip(answers) {
        let p = &mut plays[i];
        for (slot, a) in p.joint.iter_mut().zip(&answer.actions) {
            if let Some(a) = a {
                *slot = *a;
            }
        }
        p.llm.add(&answer.tally);
        p.steered.push(p.world.steps());
        p.steer_left -= 1;
    }
    Ok(())
}

/// Plays the instances of `suite` at `todo` (indices): waves of `acting.wave` episodes
/// of one agent count, one worker per core (rayon's thread count) taking the longest
/// waves first, each worker with its own copy of the model; `on_wave` gets each wave's
/// episodes as it ends (to store them). The result is in suite order and does not
/// depend on the number of threads.
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    suite: &[Instance],
    todo: &[usize],
    model: &DecisionTransformer,
    device: &Device,
    config: &ModelConfig,
    scheme: RewardScheme,
    acting: &Rules,
    steer: Option<&dyn Steer>,
    on_wave: &(dyn Fn(&[Episode]) -> Result<(), String> + Sync),
) -> Result<Vec<Episode>, String> {
    let mut by_agents: Vec<(usize, &Instance)> = todo
        .iter()
        .filter_map(|&i| suite.get(i).map(|inst| (i, inst)))
        .collect();
    by_agents.sort_by_key(|&(i, inst)| (inst.agents(), i));
    // Waves never mix agent counts: a wave's episodes are alike in length.
    let mut waves: Vec<&[(usize, &Instance)]> = Vec::new();
    let mut rest = &by_agents[..];
    while let Some(&(_, first)) = rest.first() {
        let same = rest
            .iter()
            .take(acting.wave.max(1))
            .take_while(|(_, i)| i.agents() == first.agents())
            .count();
        let (wave, tail) = rest.split_at(same);
        waves.push(wave);
        rest = tail;
    }
    // Longest first from one queue: the last waves to start are the shortest, so no
    // core idles long at the end (a wave's work ~ agents × budget).
    waves.sort_by_key(|w| {
        std::cmp::Reverse(
            w.iter()
                .map(|(_, i)| i.agents() * i.max_steps() as usize)
                .sum::<usize>(),
        )
    });
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::with_capacity(waves.len()));
    let workers = rayon::current_num_threads().clamp(1, waves.len().max(1));
    // Workers are rayon tasks: the backend's own parallel kernels then share the same
    // threads instead of oversubscribing the cores.
    rayon::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|_| {
                let mut policy = DtPolicy::new(model.clone(), device.clone(), config, scheme)
                    .with_window(acting.window)
                    .with_clock(acting.clock);
                // After Ctrl-C no new wave starts; the ones in flight end and are stored.
                while !crate::interrupt::requested() {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(wave) = waves.get(i) else { break };
                    let r = play_wave(wave, &mut policy, acting, config.obs_size, steer)
                        .and_then(|episodes| on_wave(&episodes).map(|()| episodes));
                    let failed = r.is_err();
                    if let Ok(mut all) = results.lock() {
                        all.push(r);
                    }
                    if failed {
                        // Stop handing out waves: the run ends here, resumable.
                        next.store(waves.len(), std::sync::atomic::Ordering::Relaxed);
                        break;
                    }
                }
            });
        }
    });
    let results = results
        .into_inner()
        .map_err(|_| "a worker panicked".to_string())?;
    let mut episodes = Vec::with_capacity(todo.len());
    for r in results {
        episodes.extend(r?);
    }
    episodes.sort_by_key(|e| e.index);
    Ok(episodes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::format::json::parse_instance;

    #[test]
    fn shortest_path_targets_are_what_the_path_would_earn() {
        let text = r#"{"name": "c", "grid": [".....", ".###."], "starts": [[0, 0], [1, 4]], "goals": [[0, 4], [1, 4]], "max_steps": 16}"#;
        let inst = parse_instance(text, "c").unwrap();
        // 4 moves: three at -0.3, then the arrival's +20; on its goal already: 0.
        let t = Target::ShortestPath.for_instance(&inst, 0.0);
        assert!((t[0] - 19.1).abs() < 1e-5 && t[1] == 0.0, "{t:?}");
        assert_eq!(Target::Replan.for_instance(&inst, 0.0), t);
        assert_eq!(Target::Fixed(7.0).for_instance(&inst, 0.0), vec![7.0, 7.0]);
        // An offset raises the targets of agents off their goals only, not a fixed one.
        let up = Target::Replan.for_instance(&inst, 5.0);
        assert!((up[0] - 24.1).abs() < 1e-5 && up[1] == 0.0, "{up:?}");
        assert_eq!(Target::Fixed(7.0).for_instance(&inst, 5.0), vec![7.0, 7.0]);
        assert_eq!(shortest_path_target(None, 5.0), 0.0);
    }

    /// A wave plays each episode as it would be played alone, and a whole suite gives
    /// the same episodes whatever the wave size.
    #[test]
    fn waves_play_each_episode_as_alone() {
        use dtzoo_mapf::generate::{GenSpec, MapKind};
        let device = Device::flex();
        let config = ModelConfig {
            d_model: 16,
            layers: 2,
            heads: 2,
            context: 8,
            max_timestep: 64,
            ..ModelConfig::default()
        };
        let model = DecisionTransformer::new(&config, &device);
        let suite: Vec<Instance> = (0..5)
            .map(|seed| {
                let spec = GenSpec {
                    kind: MapKind::Random,
                    width: 8,
                    height: 8,
                    density: 0.1,
                    agents: 2 + (seed as usize % 2),
                    seed,
                    max_steps: 20 + 3 * seed as u32,
                };
                dtzoo_mapf::generate::instance(&spec, format!("w{seed}")).unwrap()
            })
            .collect();
        let run = |wave, shield, shield_ranking| {
            let acting = Rules {
                wave,
                shield,
                shield_ranking,
                choice: Choice {
                    temperature: Some(1.0),
                    unstick_after: Some(3),
                    unstick_temperature: 2.0,
                    yield_after: Some(2),
                    back_off_after: Some(2),
                    detour: Some(crate::eval::DetourRule {
                        after: 2,
                        penalty: 8,
                        narrow: Some(2),
                        memory: Some(2),
                    }),
                    ..Choice::default()
                },
                clock: Clock::History,
                seed: 3,
                ..Rules::default()
            };
            let todo: Vec<usize> = (0..suite.len()).collect();
            evaluate(
                &suite,
                &todo,
                &model,
                &device,
                &config,
                RewardScheme::Standard,
                &acting,
                None,
                &|_| Ok(()),
            )
            .unwrap()
        };
        let full = Shield::Pibt {
            swap: true,
            away: true,
        };
        for (shield, ranking) in [
            (Shield::None, Ranked::Policy),
            (full, Ranked::Policy),
            (full, Ranked::Blend(1.0)),
            (full, Ranked::Distance),
        ] {
            let (one, all) = (run(1, shield, ranking), run(8, shield, ranking));
            assert_eq!(one.len(), 5);
            for (a, b) in one.iter().zip(&all) {
                assert_eq!(
                    (a.index, &a.actions, a.metrics),
                    (b.index, &b.actions, b.metrics),
                    "{shield} by {ranking}"
                );
                if shield != Shield::None {
                    assert_eq!(b.metrics.collisions, 0, "{shield} by {ranking}");
                }
            }
        }
    }
}
