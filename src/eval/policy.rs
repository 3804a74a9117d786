//! Decentralised acting with a trained Decision Transformer: every agent (a *lane*)
//! keeps its own history of at most K steps (observation, return-to-go, action,
//! timestep); the agents of one or several episodes are one batch per step; each
//! return-to-go starts at a target and is lowered by every reward the agent receives
//! (the contract: book/src/architecture.md). A key/value cache makes a step cost its new tokens only.

use crate::acting::{Clock, Window};
use crate::env::{
    HEURISTIC_PLANES, INTENT_PLANES, ObsKind, Observations, PLANES, RewardScheme, StepEvent,
    rows_f32,
};
use crate::model::{ACTIONS, DecisionTransformer, Input, KvCache};
use burn::tensor::{Device, Int, Tensor, TensorData};
use dtzoo_mapf::Action;

/// What one episode's agents see at a step: the paper's planes, and for a model that
/// reads them the heuristic planes (4 × F rows per agent, agent after agent) and the
/// intent planes (11 × F × F floats per agent); empty otherwise.
#[derive(Debug, Clone, Copy)]
pub struct Seen<'a> {
    pub planes: &'a Observations,
    pub heuristic: &'a [u64],
    pub intent: &'a [f32],
}

impl<'a> From<&'a Observations> for Seen<'a> {
    fn from(planes: &'a Observations) -> Seen<'a> {
        Seen {
            planes,
            heuristic: &[],
            intent: &[],
        }
    }
}

/// What the rollout asks of whoever proposes the agents' moves: one lane per agent of
/// the episodes played together, logits over the five actions for each lane at each
/// step, told what was played and what it earned.
pub trait Policy {
    /// What it reads per step (the heuristic planes are made only if it reads them).
    fn observation(&self) -> ObsKind;
    /// Forgets the histories: new episodes begin, one lane per agent, each starting
    /// from its return-to-go target.
    fn reset(&mut self, targets: &[f32]);
    fn lanes(&self) -> usize;
    /// Every lane's action logits (`[lanes × 5]`) for the current observations, given
    /// as one [`Seen`] per episode in lane order; [`Policy::record`] follows.
    fn logits(&mut self, observations: &[Seen<'_>]) -> Vec<f32>;
    /// The actions taken at the newest step (its own, an LLM's, an expert's).
    fn record(&mut self, joint: &[Action]);
    /// Sets one lane's current return-to-go (replanned targets, new goals).
    fn set_return(&mut self, lane: usize, value: f32);
    /// What the joint action earned; the next step begins.
    fn observe(&mut self, events: &[StepEvent]);
    /// Keeps the lanes whose `keep` is true (the agents of episodes still running).
    fn retain(&mut self, keep: &[bool]);
}

pub struct DtPolicy {
    model: DecisionTransformer,
    device: Device,
    context: usize,
    observation: ObsKind,
    /// Floats of one step's observation as the model reads it, and the window's side.
    obs_len: usize,
    obs_size: usize,
    max_timestep: usize,
    scheme: RewardScheme,
    window: Window,
    clock: Clock,
    lanes: usize,
    /// Lanes played as one forward pass (each with its own cache), so that the
    /// activations stay bounded however many agents act.
    block: usize,
    /// Steps in each lane's history (≤ the window's capacity).
    len: usize,
    /// The episode step of the next observation.
    t: usize,
    /// Per lane, `capacity` slots, oldest first: the binary planes as bit rows (the
    /// paper's, then the heuristic ones), the intent planes as floats, the return-to-go,
    /// action and timestep.
    rows: Vec<u64>,
    intent: Vec<f32>,
    rtg: Vec<f32>,
    actions: Vec<i64>,
    steps: Vec<i64>,
    /// Each lane's current return-to-go.
    returns: Vec<f32>,
    /// Per block of lanes: keys and values of the history's tokens (its last action's
    /// excepted).
    caches: Vec<KvCache>,
}

/// Lanes in one forward pass: every wave `eval` plays fits in one.
pub const BLOCK: usize = 4096;

impl DtPolicy {
    pub fn new(
        model: DecisionTransformer,
        device: Device,
        config: &crate::model::ModelConfig,
        scheme: RewardScheme,
    ) -> DtPolicy {
        let f = config.obs_size;
        DtPolicy {
            model,
            device,
            context: config.context,
            // A config's plane count is one of the kinds' (its file names the kind).
            observation: ObsKind::of_planes(config.planes).unwrap_or_default(),
            obs_len: config.planes * f * f,
            obs_size: f,
            max_timestep: config.max_timestep,
            scheme,
            window: Window::default(),
            clock: Clock::default(),
            lanes: 0,
            block: BLOCK,
            len: 0,
            t: 0,
            rows: Vec::new(),
            intent: Vec::new(),
            rtg: Vec::new(),
            actions: Vec::new(),
            steps: Vec::new(),
            returns: Vec::new(),
            caches: Vec::new(),
        }
    }

    /// What a full history keeps (see [`Window`]).
    pub fn with_window(mut self, window: Window) -> DtPolicy {
        self.window = window;
        self
    }

    /// Which timesteps the histories carry (see [`Clock`]).
    pub fn with_clock(mut self, clock: Clock) -> DtPolicy {
        self.clock = clock;
        self
    }

    /// Lanes per forward pass (at least one).
    pub fn with_block(mut self, lanes: usize) -> DtPolicy {
        self.block = lanes.max(1);
        self
    }

    /// Steps a history holds when full.
    fn capacity(&self) -> usize {
        self.window.capacity(self.context)
    }

    /// Bit rows and intent floats of one step.
    fn widths(&self) -> (usize, usize) {
        let f = self.obs_size;
        let binary = PLANES + usize::from(self.observation.has_heuristic()) * HEURISTIC_PLANES;
        let intent = usize::from(self.observation.has_intent()) * INTENT_PLANES * f * f;
        (binary * f, intent)
    }

    /// Makes room for the new step when the histories are full, keeping what the
    /// window keeps; the caches then have to be rebuilt from the kept steps.
    fn push_slot(&mut self) -> usize {
        let full = self.capacity();
        if self.len == full {
            let keep = self.window.keep(full);
            let (r, e) = self.widths();
            for a in 0..self.lanes {
                let (from, to) = (a * full + full - keep, a * full + full);
                self.rows.copy_within(from * r..to * r, a * full * r);
                self.intent.copy_within(from * e..to * e, a * full * e);
                self.rtg.copy_within(from..to, a * full);
                self.actions.copy_within(from..to, a * full);
                self.steps.copy_within(from..to, a * full);
                if self.clock == Clock::History {
                    for (j, step) in self.steps[a * full..a * full + keep].iter_mut().enumerate() {
                        *step = j as i64;
                    }
                }
            }
            self.len = keep;
            self.caches.clear();
        }
        self.len += 1;
        self.len - 1
    }

    /// Slots `from..to` of lanes `lanes` as model input.
    fn input(&self, lanes: std::ops::Range<usize>, from: usize, to: usize) -> Input {
        let (cap, n, s) = (self.capacity(), self.obs_len, to - from);
        let ((r, e), f) = (self.widths(), self.obs_size);
        let count = lanes.len();
        let mut obs = vec![0.0; count * s * n];
        let (mut rtg, mut act, mut time) = (
            Vec::with_capacity(count * s),
            Vec::with_capacity(count * s),
            Vec::with_capacity(count * s),
        );
        let mut out = obs.chunks_exact_mut(n);
        for a in lanes {
            for slot in a * cap + from..a * cap + to {
                let o = out.next().expect("one chunk per lane and step");
                rows_f32(&self.rows[slot * r..(slot + 1) * r], f, &mut o[..r * f]);
                o[r * f..].copy_from_slice(&self.intent[slot * e..(slot + 1) * e]);
            }
            rtg.extend_from_slice(&self.rtg[a * cap + from..a * cap + to]);
            act.extend_from_slice(&self.actions[a * cap + from..a * cap + to]);
            time.extend_from_slice(&self.steps[a * cap + from..a * cap + to]);
        }
        let d = &self.device;
        Input {
            observations: Tensor::from_data(TensorData::new(obs, [count, s, n]), d),
            returns_to_go: Tensor::from_data(TensorData::new(rtg, [count, s, 1]), d),
            actions: Tensor::from_data(TensorData::new(act, [count, s]), d),
            timesteps: Tensor::from_data(TensorData::new(time, [count, s]), d),
        }
    }

    /// Writes the observations of the new step into slot `slot` of every lane.
    fn write_step(&mut self, observations: &[Seen<'_>], slot: usize) {
        let (cap, (r, e)) = (self.capacity(), self.widths());
        let mut lane = 0;
        for o in observations {
            let f = o.planes.size();
            let h = HEURISTIC_PLANES * f;
            let (heuristic, intent) = (
                self.observation.has_heuristic(),
                self.observation.has_intent(),
            );
            if heuristic {
                assert_eq!(o.heuristic.len(), o.planes.agents() * h, "heuristic planes");
            }
            if intent {
                assert_eq!(o.intent.len(), o.planes.agents() * e, "intent planes");
            }
            for i in 0..o.planes.agents() {
                let at = lane * cap + slot;
                let rows = &mut self.rows[at * r..(at + 1) * r];
                let paper = o.planes.agent(i).rows();
                rows[..paper.len()].copy_from_slice(paper);
                if heuristic {
                    rows[paper.len()..].copy_from_slice(&o.heuristic[i * h..(i + 1) * h]);
                }
                if intent {
                    self.intent[at * e..(at + 1) * e]
                        .copy_from_slice(&o.intent[i * e..(i + 1) * e]);
                }
                self.rtg[at] = self.returns[lane];
                self.actions[at] = 0;
                let step = match self.clock {
                    Clock::Episode => self.t,
                    Clock::History => slot,
                    Clock::Capped(n) => self.t.min(n),
                };
                self.steps[at] = step.min(self.max_timestep - 1) as i64;
                lane += 1;
            }
        }
    }
}

impl Policy for DtPolicy {
    fn reset(&mut self, targets: &[f32]) {
        let (cap, lanes, (r, e)) = (self.capacity(), targets.len(), self.widths());
        self.lanes = lanes;
        self.len = 0;
        self.t = 0;
        self.rows = vec![0; lanes * cap * r];
        self.intent = vec![0.0; lanes * cap * e];
        self.rtg = vec![0.0; lanes * cap];
        self.actions = vec![0; lanes * cap];
        self.steps = vec![0; lanes * cap];
        self.returns = targets.to_vec();
        self.caches.clear();
    }

    fn lanes(&self) -> usize {
        self.lanes
    }

    fn observation(&self) -> ObsKind {
        self.observation
    }

    fn logits(&mut self, observations: &[Seen<'_>]) -> Vec<f32> {
        let given: usize = observations.iter().map(|o| o.planes.agents()).sum();
        assert_eq!(given, self.lanes, "reset() with one target per agent first");
        let slot = self.push_slot();
        self.write_step(observations, slot);
        let fresh = self.caches.is_empty();
        let blocks = self.lanes.div_ceil(self.block);
        if fresh {
            self.caches = (0..blocks)
                .map(|_| KvCache::with_capacity(3 * self.capacity()))
                .collect();
        }
        // A full history that keeps nothing starts again at the next step: its cache
        // is dropped block by block as soon as it is read (`last:1` keeps none).
        let dead = self.len == self.capacity() && self.window.keep(self.capacity()) == 0;
        let mut logits = Vec::with_capacity(self.lanes * ACTIONS);
        for b in 0..blocks {
            let lanes = b * self.block..((b + 1) * self.block).min(self.lanes);
            let (input, first) = match fresh {
                true => (self.input(lanes, 0, slot + 1), 0),
                false => (self.input(lanes, slot - 1, slot + 1), 2),
            };
            let out = self.model.forward_step(input, first, &mut self.caches[b]);
            if dead {
                self.caches[b] = KvCache::default();
            }
            let count = out.dims()[0];
            match out.into_data().convert::<f32>().try_to_vec::<f32>() {
                Ok(v) => logits.extend(v),
                Err(_) => logits.extend(std::iter::repeat_n(0.0, count * ACTIONS)),
            }
        }
        if dead {
            self.caches.clear();
        }
        logits
    }

    fn record(&mut self, joint: &[Action]) {
        if self.len == 0 {
            return;
        }
        let (slot, cap) = (self.len - 1, self.capacity());
        for (a, &action) in joint.iter().enumerate().take(self.lanes) {
            self.actions[a * cap + slot] = i64::from(action.index());
        }
    }

    fn set_return(&mut self, lane: usize, value: f32) {
        self.returns[lane] = value;
    }

    fn observe(&mut self, events: &[StepEvent]) {
        for (r, &e) in self.returns.iter_mut().zip(events) {
            *r -= self.scheme.step_reward(e);
        }
        self.t += 1;
    }

    fn retain(&mut self, keep: &[bool]) {
        if keep.iter().all(|&x| x) {
            return;
        }
        let (cap, (r, e)) = (self.capacity(), self.widths());
        let rows: Vec<usize> = (0..self.lanes).filter(|&a| keep[a]).collect();
        for (to, &from) in rows.iter().enumerate() {
            if to != from {
                self.rows
                    .copy_within(from * cap * r..(from + 1) * cap * r, to * cap * r);
                self.intent
                    .copy_within(from * cap * e..(from + 1) * cap * e, to * cap * e);
                self.rtg.copy_within(from * cap..(from + 1) * cap, to * cap);
                self.actions
                    .copy_within(from * cap..(from + 1) * cap, to * cap);
                self.steps
                    .copy_within(from * cap..(from + 1) * cap, to * cap);
                self.returns[to] = self.returns[from];
            }
        }
        let lanes = rows.len();
        self.rows.truncate(lanes * cap * r);
        self.intent.truncate(lanes * cap * e);
        self.rtg.truncate(lanes * cap);
        self.actions.truncate(lanes * cap);
        self.steps.truncate(lanes * cap);
        self.returns.truncate(lanes);
        self.lanes = lanes;
        if lanes == 0 {
            self.caches.clear();
        } else if !self.caches.is_empty() {
            let old = std::mem::take(&mut self.caches);
            self.caches = regroup(old, &rows, self.block, &self.device);
        }
    }
}

/// The caches of blocks of `block` lanes, cut again into blocks after only the lanes
/// `rows` (ascending) are kept: each new block gathers its rows from the old ones.
fn regroup(old: Vec<KvCache>, rows: &[usize], block: usize, device: &Device) -> Vec<KvCache> {
    let index = |rows: &[usize], base: usize| {
        let local: Vec<i64> = rows.iter().map(|&r| (r - base) as i64).collect();
        let n = local.len();
        Tensor::<1, Int>::from_data(TensorData::new(local, [n]), device)
    };
    if old.len() == 1 {
        let mut cache = old.into_iter().next().expect("one cache");
        cache.select(index(rows, 0));
        return vec![cache];
    }
    rows.chunks(block)
        .map(|new| {
            let parts: Vec<KvCache> = new
                .chunk_by(|a, b| a / block == b / block)
                .map(|run| {
                    let from = run[0] / block;
                    let mut part = old[from].clone();
                    part.select(index(run, from * block));
                    part
                })
                .collect();
            KvCache::cat(parts)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{Observer, OnTarget, World};
    use crate::model::ModelConfig;
    use dtzoo_mapf::Instance;
    use dtzoo_mapf::generate::{GenSpec, MapKind};
    use rand::{Rng, SeedableRng};

    fn argmax(v: &[f32]) -> i64 {
        (0..v.len()).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap() as i64
    }

    /// Acting step by step (histories, the cache, the window, return-to-go bookkeeping)
    /// must predict what the model predicts on the whole history at once, as in
    /// training: for every window, past the context's length too.
    #[test]
    fn acting_step_by_step_predicts_what_the_model_predicts_on_the_history() {
        let device = Device::flex();
        let config = ModelConfig {
            d_model: 16,
            layers: 2,
            heads: 2,
            context: 6,
            max_timestep: 64,
            ..ModelConfig::default()
        };
        let model = DecisionTransformer::new(&config, &device);
        let spec = GenSpec {
            kind: MapKind::Random,
            width: 9,
            height: 9,
            density: 0.15,
            agents: 3,
            seed: 5,
            max_steps: 64,
        };
        let instance = dtzoo_mapf::generate::instance(&spec, "t").expect("an instance");
        let n = instance.agents();
        let olen = PLANES * config.obs_size * config.obs_size;
        let t_max = 16;
        for window in [
            Window::Sliding,
            Window::Chunked,
            Window::Half,
            Window::Last(1),
            Window::Last(3),
        ] {
            let mut policy = DtPolicy::new(
                model.clone(),
                device.clone(),
                &config,
                RewardScheme::Standard,
            )
            .with_window(window);
            let targets = [15.0f32, 17.0, 19.0];
            policy.reset(&targets);
            let mut world = World::new(&instance, OnTarget::Nothing);
            let mut observer = Observer::new(instance.grid(), config.obs_size).unwrap();
            let mut obs = Observations::new(n, config.obs_size);
            let mut events = vec![StepEvent::default(); n];
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
            let (mut seq_obs, mut seq_rtg, mut seq_act) = (
                vec![0.0f32; n * t_max * olen],
                vec![0.0f32; n * t_max],
                vec![0i64; n * t_max],
            );
            let mut returns = targets.to_vec();
            let mut len = 0;
            for t in 0..t_max {
                observer.observe_all(&world, &mut obs);
                let logits = policy.logits(&[(&obs).into()]);
                let joint: Vec<Action> = (0..n)
                    .map(|_| Action::ALL[rng.random_range(0..5)])
                    .collect();
                policy.record(&joint);
                for a in 0..n {
                    let at = a * t_max + t;
                    obs.agent(a)
                        .write_f32(&mut seq_obs[at * olen..(at + 1) * olen]);
                    seq_rtg[at] = returns[a];
                    seq_act[at] = i64::from(joint[a].index());
                }
                // The history the window leaves: steps start..=t.
                if len == window.capacity(config.context) {
                    len = window.keep(window.capacity(config.context));
                }
                len += 1;
                let start = t + 1 - len;
                let pick = |v: &[f32], w: usize| -> Vec<f32> {
                    (0..n)
                        .flat_map(|a| v[(a * t_max + start) * w..(a * t_max + t + 1) * w].to_vec())
                        .collect()
                };
                let steps: Vec<i64> = (0..n).flat_map(|_| start as i64..=t as i64).collect();
                let input = Input {
                    observations: Tensor::from_data(
                        TensorData::new(pick(&seq_obs, olen), [n, len, olen]),
                        &device,
                    ),
                    returns_to_go: Tensor::from_data(
                        TensorData::new(pick(&seq_rtg, 1), [n, len, 1]),
                        &device,
                    ),
                    actions: Tensor::from_data(
                        TensorData::new(
                            (0..n)
                                .flat_map(|a| {
                                    seq_act[a * t_max + start..a * t_max + t + 1].to_vec()
                                })
                                .collect::<Vec<_>>(),
                            [n, len],
                        ),
                        &device,
                    ),
                    timesteps: Tensor::from_data(TensorData::new(steps, [n, len]), &device),
                };
                let whole: Vec<f32> = model
                    .forward(input)
                    .narrow(1, len - 1, 1)
                    .into_data()
                    .try_to_vec::<f32>()
                    .unwrap();
                for a in 0..n {
                    let (got, want) = (
                        &logits[a * ACTIONS..(a + 1) * ACTIONS],
                        &whole[a * ACTIONS..(a + 1) * ACTIONS],
                    );
                    assert!(
                        got.iter().zip(want).all(|(x, y)| (x - y).abs() < 1e-4),
                        "{window} step {t} agent {a}: {got:?} vs {want:?}"
                    );
                    assert_eq!(argmax(got), argmax(want));
                }
                world.step(&joint, &mut events).unwrap();
                policy.observe(&events);
                for (r, e) in returns.iter_mut().zip(&events) {
                    *r -= RewardScheme::Standard.step_reward(*e);
                }
            }
        }
    }

    #[test]
    fn clocks_parse_and_print_as_given() {
        for text in ["episode", "history", "cap:80"] {
            assert_eq!(text.parse::<Clock>().unwrap().to_string(), text);
        }
        assert_eq!("cap:7".parse::<Clock>(), Ok(Clock::Capped(7)));
        for bad in ["cap:", "cap:x", "capped", "cap:-1"] {
            assert!(bad.parse::<Clock>().is_err(), "{bad}");
        }
    }

    /// A one-layer model with K = 4 and a two-agent 8×8 instance, for the clock tests.
    fn clock_fixture() -> (Device, ModelConfig, DecisionTransformer, Instance) {
        let (device, config, model) = crate::model::untrained(1, 4);
        let spec = GenSpec {
            kind: MapKind::Random,
            width: 8,
            height: 8,
            density: 0.1,
            agents: 2,
            seed: 4,
            max_steps: 64,
        };
        let instance = dtzoo_mapf::generate::instance(&spec, "clock").unwrap();
        (device, config, model, instance)
    }

    /// The capped clock carries the episode's step up to N and N from there on.
    #[test]
    fn the_capped_clock_holds_the_step_at_its_cap() {
        let (device, config, model, instance) = clock_fixture();
        let mut policy = DtPolicy::new(model, device, &config, RewardScheme::Standard)
            .with_clock(Clock::Capped(6));
        policy.reset(&[12.0, 14.0]);
        let world = World::new(&instance, OnTarget::Nothing);
        let mut observer = Observer::new(instance.grid(), config.obs_size).unwrap();
        let mut obs = Observations::new(2, config.obs_size);
        let events = vec![StepEvent::default(); 2];
        for t in 0..11 {
            observer.observe_all(&world, &mut obs);
            policy.logits(&[(&obs).into()]);
            let slot = policy.len - 1;
            for lane in 0..2 {
                assert_eq!(policy.steps[lane * config.context + slot], t.min(6) as i64);
            }
            policy.record(&[Action::Wait, Action::Wait]);
            policy.observe(&events);
        }
    }

    /// With the history clock, each new chunked history predicts what a policy reset at
    /// that step (the episode's clock starting again at 0) predicts from the same state.
    #[test]
    fn the_history_clock_starts_every_history_at_zero() {
        let (device, config, model, instance) = clock_fixture();
        let mut clocked = DtPolicy::new(
            model.clone(),
            device.clone(),
            &config,
            RewardScheme::Standard,
        )
        .with_clock(Clock::History);
        let mut fresh = DtPolicy::new(model, device, &config, RewardScheme::Standard);
        clocked.reset(&[12.0, 14.0]);
        let mut world = World::new(&instance, OnTarget::Nothing);
        let mut observer = Observer::new(instance.grid(), config.obs_size).unwrap();
        let mut obs = Observations::new(2, config.obs_size);
        let mut events = vec![StepEvent::default(); 2];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for t in 0..11 {
            if t % config.context == 0 {
                fresh.reset(&clocked.returns.clone());
            }
            observer.observe_all(&world, &mut obs);
            let (a, b) = (
                clocked.logits(&[(&obs).into()]),
                fresh.logits(&[(&obs).into()]),
            );
            assert!(
                a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-4),
                "step {t}"
            );
            if t >= config.context {
                assert!(clocked.steps.iter().all(|&s| s < config.context as i64));
            }
            let joint: Vec<Action> = (0..2)
                .map(|_| Action::ALL[rng.random_range(0..5)])
                .collect();
            clocked.record(&joint);
            fresh.record(&joint);
            world.step(&joint, &mut events).unwrap();
            clocked.observe(&events);
            fresh.observe(&events);
        }
    }

    /// Dropping an episode's lanes leaves the others' predictions as they were.
    #[test]
    fn retained_lanes_predict_as_if_alone() {
        let device = Device::flex();
        let config = ModelConfig {
            d_model: 16,
            layers: 2,
            heads: 2,
            context: 4,
            max_timestep: 64,
            ..ModelConfig::default()
        };
        let model = DecisionTransformer::new(&config, &device);
        let instance = |seed| {
            let spec = GenSpec {
                kind: MapKind::Random,
                width: 8,
                height: 8,
                density: 0.1,
                agents: 2,
                seed,
                max_steps: 64,
            };
            dtzoo_mapf::generate::instance(&spec, "r").expect("an instance")
        };
        let (a, b) = (instance(1), instance(2));
        let mut both = DtPolicy::new(
            model.clone(),
            device.clone(),
            &config,
            RewardScheme::Standard,
        );
        let mut alone = DtPolicy::new(model, device.clone(), &config, RewardScheme::Standard);
        both.reset(&[10.0, 11.0, 12.0, 13.0]);
        alone.reset(&[12.0, 13.0]);
        let mut observer_a = Observer::new(a.grid(), config.obs_size).unwrap();
        let mut observer_b = Observer::new(b.grid(), config.obs_size).unwrap();
        let (wa, wb) = (
            World::new(&a, OnTarget::Nothing),
            World::new(&b, OnTarget::Nothing),
        );
        let mut oa = Observations::new(2, config.obs_size);
        let mut ob = Observations::new(2, config.obs_size);
        observer_a.observe_all(&wa, &mut oa);
        observer_b.observe_all(&wb, &mut ob);
        let events = [StepEvent::default(); 4];
        for t in 0..7 {
            let l_both = if t < 3 {
                both.logits(&[(&oa).into(), (&ob).into()])
            } else {
                both.logits(&[(&ob).into()])
            };
            let l_alone = alone.logits(&[(&ob).into()]);
            let from = if t < 3 { 2 * ACTIONS } else { 0 };
            let got = &l_both[from..from + 2 * ACTIONS];
            assert!(
                got.iter().zip(&l_alone).all(|(x, y)| (x - y).abs() < 1e-4),
                "step {t}"
            );
            both.record(&[Action::Up; 4]);
            alone.record(&[Action::Up; 2]);
            both.observe(&events[..both.lanes()]);
            alone.observe(&events[..2]);
            if t == 2 {
                both.retain(&[false, false, true, true]);
            }
        }
    }

    /// Lanes cut into blocks (each its own forward pass and cache) predict as one
    /// batch does, also after an episode between others leaves and the blocks are cut
    /// again across the old ones.
    #[test]
    fn blocks_of_lanes_predict_as_one_batch() {
        let (device, config, model) = crate::model::untrained(2, 4);
        let instance = |seed| {
            let spec = GenSpec {
                kind: MapKind::Random,
                width: 8,
                height: 8,
                density: 0.1,
                agents: 3,
                seed,
                max_steps: 64,
            };
            dtzoo_mapf::generate::instance(&spec, "b").expect("an instance")
        };
        let episodes = [instance(1), instance(2), instance(3)];
        let mut views: Vec<Observations> = episodes
            .iter()
            .map(|e| {
                let mut o = Observations::new(3, config.obs_size);
                let mut observer = Observer::new(e.grid(), config.obs_size).unwrap();
                observer.observe_all(&World::new(e, OnTarget::Nothing), &mut o);
                o
            })
            .collect();
        let mut one = DtPolicy::new(
            model.clone(),
            device.clone(),
            &config,
            RewardScheme::Standard,
        );
        let mut blocks =
            DtPolicy::new(model, device, &config, RewardScheme::Standard).with_block(2);
        let targets: Vec<f32> = (0..9).map(|i| 10.0 + i as f32).collect();
        one.reset(&targets);
        blocks.reset(&targets);
        let events = [StepEvent::default(); 9];
        for t in 0..7 {
            let seen: Vec<Seen<'_>> = views.iter().map(|o| o.into()).collect();
            let (a, b) = (one.logits(&seen), blocks.logits(&seen));
            assert_eq!(a.len(), b.len());
            assert!(
                a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-5),
                "step {t}"
            );
            let joint = vec![Action::ALL[t % 5]; one.lanes()];
            one.record(&joint);
            blocks.record(&joint);
            one.observe(&events[..one.lanes()]);
            blocks.observe(&events[..blocks.lanes()]);
            if t == 2 {
                let keep = [true, true, true, false, false, false, true, true, true];
                one.retain(&keep);
                blocks.retain(&keep);
                views.remove(1);
            }
        }
    }

    /// With `mask_walls`, an agent in a corridor never bumps into the walls it sees,
    /// whatever the (random) model prefers, greedy or sampled.
    #[test]
    fn masked_agents_never_walk_into_visible_walls() {
        let device = Device::flex();
        let config = ModelConfig {
            d_model: 16,
            layers: 1,
            heads: 2,
            context: 8,
            max_timestep: 64,
            ..ModelConfig::default()
        };
        for seed in 0..6 {
            device.seed(seed);
            let model = DecisionTransformer::new(&config, &device);
            let spec = GenSpec {
                kind: MapKind::Maze,
                width: 9,
                height: 9,
                density: 0.3,
                agents: 2,
                seed,
                max_steps: 40,
            };
            let instance = dtzoo_mapf::generate::instance(&spec, "m").expect("an instance");
            let choice = crate::acting::pick::Pick {
                mask_walls: true,
                temperature: (seed % 2 == 1).then_some(2.0),
            };
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut policy = DtPolicy::new(model, device.clone(), &config, RewardScheme::Standard);
            policy.reset(&[10.0, 10.0]);
            let mut world = World::new(&instance, OnTarget::Nothing);
            let mut observer = Observer::new(instance.grid(), config.obs_size).unwrap();
            let mut obs = Observations::new(2, config.obs_size);
            let mut events = vec![StepEvent::default(); 2];
            while !world.is_done() {
                observer.observe_all(&world, &mut obs);
                let logits = policy.logits(&[(&obs).into()]);
                let joint: Vec<Action> = (0..2)
                    .map(|a| {
                        choice.pick(
                            &logits[a * ACTIONS..(a + 1) * ACTIONS],
                            &obs.agent(a),
                            &mut rng,
                        )
                    })
                    .collect();
                policy.record(&joint);
                world.step(&joint, &mut events).unwrap();
                policy.observe(&events);
                assert!(
                    events
                        .iter()
                        .all(|e| e.cancel() != Some(crate::env::Cancel::Blocked)),
                    "seed {seed}: a masked agent hit a wall"
                );
            }
        }
    }
}
