//! Episodes of DT agents: a wave of episodes of one agent count plays in lockstep as
//! one batch (each agent one lane of the policy); waves run in parallel across cores.

use super::policy::{DtPolicy, Policy, Seen};
use super::shortest::ShortestPath;
use crate::acting::lever::{Aim, Fields, Lever, Prepare, Resolve, Scene, Stepped, Turn};
use crate::acting::pick::Pick;
use crate::acting::{Acting, Proposer};
use crate::env::{
    HEURISTIC_PLANES, INTENT_PLANES, InWorld, ObsKind, Observations, Observer, OnTarget,
    RewardScheme, StepEvent, World, write_descents, write_intent,
};
use crate::llm::{Query, Steer};
use crate::model::{ACTIONS, DecisionTransformer, ModelConfig};
use crate::runs::{AgentOutcome, Episode, Tally};
use burn::tensor::Device;
use dtzoo_mapf::{Action, Instance, Pos};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::borrow::Cow;

/// One running episode of a wave.
struct Play<'a> {
    index: usize,
    instance: Cow<'a, Instance>,
    world: World,
    observer: Observer,
    obs: Observations,
    /// The heuristic planes (4 × F rows per agent) when the model reads them.
    heuristic: Vec<u64>,
    /// The intent planes (11 × F × F floats per agent) when the model reads them.
    intent: Vec<f32>,
    /// Where each agent stood before the last step (its start before the first).
    previous: Vec<Pos>,
    events: Vec<StepEvent>,
    joint: Vec<Action>,
    actions: Vec<u8>,
    collisions: Vec<u32>,
    fields: Fields,
    rng: ChaCha8Rng,
    llm: Tally,
    /// Steps at which the steerer chose the actions.
    steered: Vec<u32>,
    /// Per agent: its closest distance to its current goal so far, and the steps since
    /// it last came closer.
    best: Vec<u32>,
    stalled: Vec<u32>,
    /// The goals before the last step, and which of them it changed.
    last_goals: Vec<Pos>,
    new_goal: Vec<bool>,
    /// What the levers leave each step: ways read, returns-to-go to set.
    ways: Vec<Option<u32>>,
    returns: Vec<Option<f32>>,
    /// The levers that are on, in the list's order.
    levers: Vec<Box<dyn Lever>>,
}

/// An episode's randomness comes from its instance and the seed alone, not from where
/// the instance stands in its suite: a subset of a suite pairs with the whole.
fn episode_seed(instance: &Instance, seed: u64) -> u64 {
    instance.content_hash() ^ seed.wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

impl<'a> Play<'a> {
    fn new(
        index: usize,
        instance: Cow<'a, Instance>,
        acting: &Acting,
        observation: ObsKind,
        obs_size: usize,
    ) -> Result<Play<'a>, String> {
        let n = instance.agents();
        let observer = Observer::new(instance.grid(), obs_size).map_err(|e| e.to_string())?;
        Ok(Play {
            index,
            world: World::new(&instance, OnTarget::Nothing),
            observer,
            obs: Observations::new(n, obs_size),
            heuristic: match observation.has_heuristic() {
                true => vec![0; n * HEURISTIC_PLANES * obs_size],
                false => Vec::new(),
            },
            intent: match observation.has_intent() {
                true => vec![0.0; n * INTENT_PLANES * obs_size * obs_size],
                false => Vec::new(),
            },
            previous: instance.starts().to_vec(),
            events: vec![StepEvent::default(); n],
            joint: vec![Action::Wait; n],
            actions: Vec::with_capacity(n * instance.max_steps() as usize),
            collisions: vec![0; n],
            fields: Fields::new(obs_size),
            rng: ChaCha8Rng::seed_from_u64(episode_seed(&instance, acting.seed)),
            llm: Tally::default(),
            steered: Vec::new(),
            best: vec![u32::MAX; n],
            stalled: vec![0; n],
            last_goals: instance.goals().to_vec(),
            new_goal: vec![false; n],
            ways: vec![None; n],
            returns: vec![None; n],
            levers: acting.levers(&instance),
            instance,
        })
    }

    /// Each agent's starting return-to-go.
    fn begin(&mut self) -> Vec<f32> {
        let mut returns = vec![0.0; self.instance.agents()];
        for l in &mut self.levers {
            l.begin(&self.instance, &mut returns);
        }
        returns
    }

    /// Observes, writes the heuristic planes, and lets the levers prepare the model's
    /// inputs; leaves in `returns` the returns-to-go they set.
    fn prepare(&mut self, obs_size: usize) {
        self.observer.observe_all(&self.world, &mut self.obs);
        if !self.heuristic.is_empty() {
            self.write_heuristic(obs_size);
        }
        if !self.intent.is_empty() {
            self.write_intent(obs_size);
        }
        self.ways.fill(None);
        self.returns.fill(None);
        let scene = scene(&self.instance, &self.world, &self.stalled);
        let mut ctx = Prepare {
            scene,
            fields: &mut self.fields,
            obs_size,
            heuristic: &mut self.heuristic,
            ways: &mut self.ways,
        };
        for l in &mut self.levers {
            l.prepare(&mut ctx);
        }
        let mut ctx = Aim {
            scene,
            fields: &mut self.fields,
            views: &self.obs,
            ways: &self.ways,
            returns: &mut self.returns,
        };
        for l in &mut self.levers {
            l.aim(&mut ctx);
        }
    }

    /// Every agent's action from its logits (`logits[i * ACTIONS..]`), as the levers say.
    fn choose(&mut self, logits: &[f32]) {
        let (grid, positions, goals) = (
            self.instance.grid(),
            self.world.positions(),
            self.world.goals(),
        );
        for i in 0..self.instance.agents() {
            let mut turn = Turn {
                agent: i,
                logits: &logits[i * ACTIONS..(i + 1) * ACTIONS],
                view: self.obs.agent(i),
                pick: Pick::default(),
                stalled: self.stalled[i],
                rng: &mut self.rng,
                grid,
                at: positions[i],
                goal: goals[i],
                fields: &mut self.fields,
            };
            for l in &self.levers {
                l.shape(&mut turn);
            }
            for l in &mut self.levers {
                l.observe(&turn);
            }
            let decided = self.levers.iter_mut().find_map(|l| l.decide(&mut turn));
            let action =
                decided.unwrap_or_else(|| turn.pick.pick(turn.logits, &turn.view, turn.rng));
            for l in &mut self.levers {
                l.chosen(&mut turn, action);
            }
            self.joint[i] = action;
        }
    }

    /// Whether the episode's steerer chooses this step's actions.
    fn wants_steer(&mut self) -> bool {
        let scene = scene(&self.instance, &self.world, &self.stalled);
        let mut wants = false;
        for l in &mut self.levers {
            wants |= l.steer(&scene);
        }
        wants
    }

    /// The levers' last word on the joint action.
    fn resolve(&mut self) {
        let steered = self.steered.last() == Some(&self.world.steps());
        let scene = scene(&self.instance, &self.world, &self.stalled);
        let mut ctx = Resolve {
            scene,
            fields: &self.fields,
            joint: &mut self.joint,
            steered,
        };
        for l in &mut self.levers {
            l.resolve(&mut ctx);
        }
    }

    /// Plays the joint action; whether the episode is over.
    fn step(&mut self) -> Result<bool, String> {
        self.previous.copy_from_slice(self.world.positions());
        let over = self
            .world
            .step(&self.joint, &mut self.events)
            .map_err(|e| e.to_string())?;
        self.actions.extend(self.joint.iter().map(|a| a.index()));
        for (c, e) in self.collisions.iter_mut().zip(&self.events) {
            *c += u32::from(e.cancel().is_some_and(crate::env::Cancel::is_collision));
        }
        for i in 0..self.instance.agents() {
            let goal = self.world.goals()[i];
            self.new_goal[i] = goal != self.last_goals[i];
            self.last_goals[i] = goal;
        }
        self.track_progress();
        Ok(over)
    }

    /// After the step (and the policy's rewards): the levers' turn; leaves in `returns`
    /// the returns-to-go they set.
    fn stepped(&mut self) {
        self.returns.fill(None);
        let scene = scene(&self.instance, &self.world, &self.stalled);
        let mut ctx = Stepped {
            scene,
            fields: &mut self.fields,
            new_goal: &self.new_goal,
            returns: &mut self.returns,
        };
        for l in &mut self.levers {
            l.stepped(&mut ctx);
        }
    }

    /// Updates each agent's stall count after a step.
    fn track_progress(&mut self) {
        let grid = self.instance.grid();
        for i in 0..self.instance.agents() {
            let (p, g) = (self.world.positions()[i], self.world.goals()[i]);
            let d = self.fields.distance(grid, g, p).unwrap_or(u32::MAX);
            if self.new_goal[i] || d < self.best[i] || d == 0 {
                self.best[i] = d;
                self.stalled[i] = 0;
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
            let field = self.fields.of(grid, g, p);
            write_descents(
                grid,
                field,
                p,
                size,
                &mut self.heuristic[i * h..(i + 1) * h],
            );
        }
    }

    /// Writes every agent's intent planes for the current positions and goals.
    fn write_intent(&mut self, size: usize) {
        let grid = self.instance.grid();
        for (&g, &p) in self.world.goals().iter().zip(self.world.positions()) {
            self.fields.of(grid, g, p);
        }
        let (world, fields) = (&self.world, &self.fields);
        let source = InWorld {
            world,
            previous: &self.previous,
            distance: |agent: usize, p: Pos| {
                let field = fields.made(world.goals()[agent]);
                field.and_then(|f| f.get(p))
            },
        };
        let per_agent = INTENT_PLANES * size * size;
        for (i, out) in self.intent.chunks_exact_mut(per_agent).enumerate() {
            write_intent(&source, i, size, out);
        }
    }

    fn finish(mut self) -> Episode {
        let metrics = self.world.metrics();
        let n = self.instance.agents();
        let ep_length = u64::from(metrics.ep_length);
        let grid = self.instance.grid();
        let outcomes = (0..n)
            .map(|i| {
                let (p, g) = (self.world.positions()[i], self.world.goals()[i]);
                let start = self.instance.starts()[i];
                let first_goal = self.instance.goals()[i];
                let solve_time = self.world.solve_time(i).unwrap_or(ep_length);
                AgentOutcome {
                    solved: p == g,
                    solve_time,
                    start_distance: self.fields.distance(grid, first_goal, start),
                    final_distance: self.fields.distance(grid, g, p),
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

/// A wave of episodes played one step at a time, all of them one batch of `policy`:
/// [`Wave::choose`] leaves every running episode's joint action, [`Wave::step`] plays
/// it. [`play_wave`] drives a wave to its end; an agent acting in another program's
/// environment drives one step by step, reading the joint actions between.
pub struct Wave<'a> {
    plays: Vec<Play<'a>>,
    done: Vec<Episode>,
    obs_size: usize,
    events: Vec<StepEvent>,
}

impl<'a> Wave<'a> {
    /// The episodes of `wave` (their indices in the suite and their instances) at their
    /// first step; `policy` forgets what it played before.
    pub fn new(
        wave: Vec<(usize, Cow<'a, Instance>)>,
        policy: &mut dyn Policy,
        acting: &Acting,
        obs_size: usize,
    ) -> Result<Wave<'a>, String> {
        let mut plays = Vec::with_capacity(wave.len());
        let mut targets = Vec::new();
        for (index, instance) in wave {
            let mut play = Play::new(index, instance, acting, policy.observation(), obs_size)?;
            targets.extend(play.begin());
            plays.push(play);
        }
        policy.reset(&targets);
        Ok(Wave {
            plays,
            done: Vec::new(),
            obs_size,
            events: Vec::new(),
        })
    }

    /// Whether every episode has ended.
    pub fn is_over(&self) -> bool {
        self.plays.is_empty()
    }

    /// Chooses every running episode's joint action: the policy's logits, the levers
    /// around them, and `steer` where the take-over lever asks for it.
    pub fn choose(
        &mut self,
        policy: &mut dyn Policy,
        steer: Option<&dyn Steer>,
    ) -> Result<(), String> {
        let mut lane = 0;
        for p in &mut self.plays {
            p.prepare(self.obs_size);
            set_returns(policy, lane, &p.returns);
            lane += p.instance.agents();
        }
        let views: Vec<Seen<'_>> = self
            .plays
            .iter()
            .map(|p| Seen {
                planes: &p.obs,
                heuristic: &p.heuristic,
                intent: &p.intent,
            })
            .collect();
        let logits = policy.logits(&views);
        let mut lane = 0;
        for p in &mut self.plays {
            let n = p.instance.agents();
            p.choose(&logits[lane * ACTIONS..(lane + n) * ACTIONS]);
            lane += n;
        }
        if let Some(steer) = steer {
            take_over(&mut self.plays, steer)?;
        }
        for p in &mut self.plays {
            p.resolve();
        }
        Ok(())
    }

    /// Every running episode's index, its world (where its agents stand) and the joint
    /// action [`Wave::choose`] left for it.
    pub fn running(&self) -> impl Iterator<Item = (usize, &World, &[Action])> {
        self.plays
            .iter()
            .map(|p| (p.index, &p.world, p.joint.as_slice()))
    }

    /// Plays the chosen joint actions; the episodes that end leave the batch.
    pub fn step(&mut self, policy: &mut dyn Policy) -> Result<(), String> {
        let joint: Vec<Action> = self
            .plays
            .iter()
            .flat_map(|p| p.joint.iter().copied())
            .collect();
        policy.record(&joint);
        self.events.clear();
        let mut keep = Vec::with_capacity(policy.lanes());
        for p in &mut self.plays {
            let over = p.step()?;
            self.events.extend_from_slice(&p.events);
            keep.extend(std::iter::repeat_n(!over, p.instance.agents()));
        }
        policy.observe(&self.events);
        let mut lane = 0;
        for p in &mut self.plays {
            p.stepped();
            set_returns(policy, lane, &p.returns);
            lane += p.instance.agents();
        }
        policy.retain(&keep);
        let (running, over): (Vec<_>, Vec<_>) = std::mem::take(&mut self.plays)
            .into_iter()
            .partition(|p| !p.world.is_done());
        self.done.extend(over.into_iter().map(Play::finish));
        self.plays = running;
        Ok(())
    }

    /// The episodes that have ended so far, in the order they ended.
    pub fn ended(&self) -> &[Episode] {
        &self.done
    }

    /// The episodes that have ended, in suite order.
    pub fn finish(mut self) -> Vec<Episode> {
        self.done.sort_by_key(|e| e.index);
        self.done
    }
}

/// Plays `wave` (indices into the suite and their instances, all of one agent count
/// for a full batch, though any mix works) to the end with `policy`, the levers of
/// `acting` around it, and `steer` taking over when the take-over lever says.
pub fn play_wave(
    wave: &[(usize, &Instance)],
    policy: &mut dyn Policy,
    acting: &Acting,
    obs_size: usize,
    steer: Option<&dyn Steer>,
) -> Result<Vec<Episode>, String> {
    let wave = wave.iter().map(|&(i, inst)| (i, Cow::Borrowed(inst)));
    let mut wave = Wave::new(wave.collect(), policy, acting, obs_size)?;
    while !wave.is_over() {
        wave.choose(policy, steer)?;
        wave.step(policy)?;
    }
    Ok(wave.finish())
}

/// An episode at a step, as the levers read it.
fn scene<'s>(instance: &'s Instance, world: &'s World, stalled: &'s [u32]) -> Scene<'s> {
    Scene {
        grid: instance.grid(),
        positions: world.positions(),
        goals: world.goals(),
        step: world.steps(),
        stalled,
    }
}

/// Sets the returns-to-go a play's levers asked for, its agents from `lane` on.
fn set_returns(policy: &mut dyn Policy, lane: usize, returns: &[Option<f32>]) {
    for (i, r) in returns.iter().enumerate() {
        if let Some(v) = *r {
            policy.set_return(lane + i, v);
        }
    }
}

/// Lets `steer` choose the joint actions of the episodes whose take-over lever asks
/// for it this step, in one batch (the DT's stand where it gives none).
fn take_over(plays: &mut [Play<'_>], steer: &dyn Steer) -> Result<(), String> {
    let asking: Vec<usize> = (0..plays.len())
        .filter(|&i| plays[i].wants_steer())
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
    }
    Ok(())
}

/// The episodes `todo` of `suite` cut into waves of at most `wave` episodes of one
/// agent count (a wave's episodes are alike in length), longest first.
fn waves<'a>(
    suite: &'a [Instance],
    todo: &[usize],
    wave: usize,
) -> Vec<Vec<(usize, &'a Instance)>> {
    let mut by_agents: Vec<(usize, &Instance)> = todo
        .iter()
        .filter_map(|&i| suite.get(i).map(|inst| (i, inst)))
        .collect();
    by_agents.sort_by_key(|&(i, inst)| (inst.agents(), i));
    let mut waves: Vec<Vec<(usize, &Instance)>> = Vec::new();
    let mut rest = &by_agents[..];
    while let Some(&(_, first)) = rest.first() {
        let same = rest
            .iter()
            .take(wave.max(1))
            .take_while(|(_, i)| i.agents() == first.agents())
            .count();
        let (wave, tail) = rest.split_at(same);
        waves.push(wave.to_vec());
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
    waves
}

/// Who proposes the moves as `acting` says: `model`'s logits with its history
/// options, or the shortest path.
pub fn policy(
    acting: &Acting,
    model: &DecisionTransformer,
    device: &Device,
    config: &ModelConfig,
    scheme: RewardScheme,
) -> Box<dyn Policy> {
    match acting.moves.moves {
        Proposer::Dt => Box::new(
            DtPolicy::new(model.clone(), device.clone(), config, scheme)
                .with_window(acting.history.window)
                .with_clock(acting.history.clock),
        ),
        Proposer::ShortestPath => Box::new(ShortestPath::new()),
    }
}

/// Plays the instances of `suite` at `todo` (indices): waves of `wave` episodes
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
    acting: &Acting,
    wave: usize,
    steer: Option<&dyn Steer>,
    on_wave: &(dyn Fn(&[Episode]) -> Result<(), String> + Sync),
) -> Result<Vec<Episode>, String> {
    let waves = waves(suite, todo, wave);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::with_capacity(waves.len()));
    let workers = rayon::current_num_threads().clamp(1, waves.len().max(1));
    // Workers are rayon tasks: the backend's own parallel kernels then share the same
    // threads instead of oversubscribing the cores.
    rayon::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|_| {
                let mut policy = policy(acting, model, device, config, scheme);
                // After Ctrl-C no new wave starts; the ones in flight end and are stored.
                while !crate::interrupt::requested() {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(wave) = waves.get(i) else { break };
                    let r = play_wave(wave, policy.as_mut(), acting, config.obs_size, steer)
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
    use crate::acting::{After, Clock, Ranked, Shield, Target, shortest_path_target};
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
        let (device, config, model) = crate::model::untrained(2, 8);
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
            let mut acting = Acting::default();
            acting.shield.shield = shield;
            acting.shield.shield_ranking = shield_ranking;
            acting.sample.sample = true;
            acting.unstick.unstick_after = After::steps(3);
            acting.unstick.unstick_temperature = 2.0;
            acting.yielding.yield_after = After::steps(2);
            acting.back_off.back_off_after = After::steps(2);
            acting.detour.detour_after = After::steps(2);
            acting.detour.detour_narrow = After::steps(2);
            acting.detour.detour_memory = After::steps(2);
            acting.history.clock = Clock::History;
            acting.seed = 3;
            let todo: Vec<usize> = (0..suite.len()).collect();
            evaluate(
                &suite,
                &todo,
                &model,
                &device,
                &config,
                RewardScheme::Standard,
                &acting,
                wave,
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

    /// An instance's episode depends on the instance and the seed, not on the suite
    /// around it: a suite cut to some agent counts pairs with the whole.
    #[test]
    fn an_instance_plays_alike_in_any_suite() {
        use dtzoo_mapf::generate::{GenSpec, MapKind};
        let (device, config, model) = crate::model::untrained(2, 8);
        let instance = |seed: u64| {
            let spec = GenSpec {
                kind: MapKind::Random,
                width: 8,
                height: 8,
                density: 0.1,
                agents: 3,
                seed,
                max_steps: 24,
            };
            dtzoo_mapf::generate::instance(&spec, format!("s{seed}")).unwrap()
        };
        let mut acting = Acting::default();
        acting.sample.sample = true;
        acting.seed = 7;
        let play = |suite: &[Instance], seed: u64| {
            let mut acting = acting.clone();
            acting.seed = seed;
            let todo: Vec<usize> = (0..suite.len()).collect();
            let config = &config;
            evaluate(
                suite,
                &todo,
                &model,
                &device,
                config,
                RewardScheme::Standard,
                &acting,
                4,
                None,
                &|_| Ok(()),
            )
            .unwrap()
        };
        let whole = play(&[instance(1), instance(2), instance(3)], 7);
        let alone = play(&[instance(3)], 7);
        let renamed = play(&[instance(3).renamed("elsewhere"), instance(5)], 7);
        assert_eq!(whole[2].actions, alone[0].actions);
        assert_eq!(whole[2].actions, renamed[0].actions);
        // The seed still matters: sampling with another gives another episode.
        let other = play(&[instance(3)], 8);
        assert_ne!(alone[0].actions, other[0].actions);
    }
}
