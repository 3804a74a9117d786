//! Decentralised acting with a trained Decision Transformer: every agent keeps its own
//! last K steps (observation, return-to-go, action, timestep); all agents of an episode
//! are one batch per step; each return-to-go target starts at `target` and is lowered
//! by every reward the agent receives (DESIGN.md).

use crate::env::{Observations, PLANES, Plane, RewardScheme, StepEvent};
use crate::model::{ACTIONS, DecisionTransformer, Input};
use burn::tensor::{Device, Tensor, TensorData};
use dtzoo_mapf::Action;

/// Where each agent's return-to-go starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// The same value for every agent.
    Fixed(f32),
    /// What the agent's own shortest path would earn under the standard scheme:
    /// +20 for the arrival, −0.3 for each of the other moves (the data's typical R̂₀).
    ShortestPath,
    /// [`Target::ShortestPath`] from where the agent stands, again at every step (0 on
    /// its goal): the return-to-go never drifts with the collisions and waits behind it.
    Replan,
}

/// What an agent `d` steps from its goal earns by walking there: +20 for the arrival,
/// −0.3 for each of the other moves; 0 on its goal (or with no way there).
pub fn shortest_path_return(d: Option<u32>) -> f32 {
    match d {
        Some(0) | None => 0.0,
        Some(d) => RewardScheme::ARRIVAL + RewardScheme::MOVE * (d - 1) as f32,
    }
}

impl Target {
    pub fn for_instance(self, instance: &dtzoo_mapf::Instance) -> Vec<f32> {
        (0..instance.agents())
            .map(|i| match self {
                Target::Fixed(v) => v,
                Target::ShortestPath | Target::Replan => {
                    let field = dtzoo_mapf::distance::DistanceField::new(
                        instance.grid(),
                        instance.goals()[i],
                    );
                    shortest_path_return(field.get(instance.starts()[i]))
                }
            })
            .collect()
    }
}

/// The most likely action (by `logits`, one per action) that does not move into an
/// obstacle of the agent's window; cells off the map are obstacles there.
fn best_free_action(view: &crate::env::Observation<'_>, logits: &[f32]) -> i64 {
    let c = (view.size() - 1) / 2;
    let free = |action: Action| {
        let (dr, dc) = action.delta();
        let (r, col) = (c as i32 + dr, c as i32 + dc);
        let inside =
            r >= 0 && col >= 0 && (r as usize) < view.size() && (col as usize) < view.size();
        !inside || !view.get(Plane::Obstacles, r as usize, col as usize)
    };
    Action::ALL
        .into_iter()
        .filter(|&action| free(action))
        .max_by(|x, y| logits[x.index() as usize].total_cmp(&logits[y.index() as usize]))
        .map_or(0, |x| i64::from(x.index()))
}

pub struct DtPolicy {
    model: DecisionTransformer,
    device: Device,
    context: usize,
    obs_len: usize,
    max_timestep: usize,
    scheme: RewardScheme,
    target: f32,
    agents: usize,
    /// Steps in each agent's history (≤ context).
    len: usize,
    /// The episode step of the newest history entry's observation.
    t: usize,
    /// `[agents, K, obs_len]`, `[agents, K]`, ...: oldest first.
    obs: Vec<f32>,
    rtg: Vec<f32>,
    actions: Vec<i64>,
    steps: Vec<i64>,
    /// Each agent's current return-to-go.
    returns: Vec<f32>,
    /// Never choose a move into an obstacle (or off the map) the agent can see.
    mask_walls: bool,
}

impl DtPolicy {
    /// `model` acting for episodes of `agents` agents; `target` is the return-to-go each
    /// agent starts with.
    pub fn new(
        model: DecisionTransformer,
        device: Device,
        config: &crate::model::ModelConfig,
        scheme: RewardScheme,
        target: f32,
    ) -> DtPolicy {
        DtPolicy {
            model,
            device,
            context: config.context,
            obs_len: PLANES * config.obs_size * config.obs_size,
            max_timestep: config.max_timestep,
            scheme,
            target,
            agents: 0,
            len: 0,
            t: 0,
            obs: Vec::new(),
            rtg: Vec::new(),
            actions: Vec::new(),
            steps: Vec::new(),
            returns: Vec::new(),
            mask_walls: false,
        }
    }

    /// Acting option: the best action among those not into a visible obstacle.
    pub fn with_mask_walls(mut self, on: bool) -> DtPolicy {
        self.mask_walls = on;
        self
    }

    /// Forgets the histories: a new episode begins, each agent starting from its own
    /// return-to-go target (see [`Target`]).
    pub fn reset_with(&mut self, targets: &[f32]) {
        self.reset(targets.len());
        self.returns.copy_from_slice(targets);
    }

    /// Forgets the histories: a new episode of `agents` agents begins.
    pub fn reset(&mut self, agents: usize) {
        let k = self.context;
        self.agents = agents;
        self.len = 0;
        self.t = 0;
        self.obs = vec![0.0; agents * k * self.obs_len];
        self.rtg = vec![0.0; agents * k];
        self.actions = vec![0; agents * k];
        self.steps = vec![0; agents * k];
        self.returns = vec![self.target; agents];
    }

    /// Shifts every history one step left when it is full.
    fn push_slot(&mut self) -> usize {
        let k = self.context;
        if self.len < k {
            self.len += 1;
            return self.len - 1;
        }
        for a in 0..self.agents {
            self.obs.copy_within(
                a * k * self.obs_len + self.obs_len..(a + 1) * k * self.obs_len,
                a * k * self.obs_len,
            );
            self.rtg.copy_within(a * k + 1..(a + 1) * k, a * k);
            self.actions.copy_within(a * k + 1..(a + 1) * k, a * k);
            self.steps.copy_within(a * k + 1..(a + 1) * k, a * k);
        }
        k - 1
    }

    /// The joint action for the current observations (greedy: each agent's most likely
    /// action).
    pub fn act(&mut self, observations: &Observations, out: &mut [Action]) {
        let (k, n, agents) = (self.context, self.obs_len, self.agents);
        assert_eq!(
            observations.agents(),
            agents,
            "reset() with the episode's agent count first"
        );
        let slot = self.push_slot();
        for a in 0..agents {
            let at = a * k + slot;
            observations
                .agent(a)
                .write_f32(&mut self.obs[at * n..(at + 1) * n]);
            self.rtg[at] = self.returns[a];
            self.actions[at] = 0;
            self.steps[at] = self.t.min(self.max_timestep - 1) as i64;
        }
        let d = &self.device;
        let input = Input {
            observations: Tensor::from_data(TensorData::new(self.obs.clone(), [agents, k, n]), d),
            returns_to_go: Tensor::from_data(TensorData::new(self.rtg.clone(), [agents, k, 1]), d),
            actions: Tensor::from_data(TensorData::new(self.actions.clone(), [agents, k]), d),
            timesteps: Tensor::from_data(TensorData::new(self.steps.clone(), [agents, k]), d),
        };
        // The prediction at the newest step; positions after it are ignored (causal).
        let logits = self.model.forward(input).narrow(1, slot, 1);
        let best: Vec<i64> = if self.mask_walls {
            let values: Vec<f32> = logits
                .into_data()
                .convert::<f32>()
                .try_to_vec::<f32>()
                .unwrap_or_default();
            (0..agents)
                .map(|a| {
                    best_free_action(
                        &observations.agent(a),
                        &values[a * ACTIONS..(a + 1) * ACTIONS],
                    )
                })
                .collect()
        } else {
            logits
                .argmax(2)
                .into_data()
                .convert::<i64>()
                .try_to_vec::<i64>()
                .unwrap_or_default()
        };
        for (a, o) in out.iter_mut().enumerate().take(agents) {
            let i = best.get(a).copied().unwrap_or(0);
            *o = Action::from_index(i as u8).unwrap_or(Action::Wait);
            self.actions[a * k + slot] = i;
        }
    }

    /// Sets every agent's current return-to-go (for [`Target::Replan`]).
    pub fn set_returns(&mut self, returns: &[f32]) {
        self.returns.copy_from_slice(returns);
    }

    /// Replaces the actions `act` chose for the newest step by those actually taken (an
    /// LLM's, an expert's): the histories then hold what happened.
    pub fn record_actions(&mut self, joint: &[Action]) {
        if self.len == 0 {
            return;
        }
        let slot = self.len - 1;
        for (a, &action) in joint.iter().enumerate().take(self.agents) {
            self.actions[a * self.context + slot] = i64::from(action.index());
        }
    }

    /// Tells the policy what the joint action did: lowers each return-to-go by its reward.
    pub fn observe(&mut self, events: &[StepEvent]) {
        for (r, &e) in self.returns.iter_mut().zip(events) {
            *r -= self.scheme.step_reward(e);
        }
        self.t += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{Observer, OnTarget, World};
    use crate::model::ModelConfig;
    use dtzoo_mapf::generate::{GenSpec, MapKind};
    use rand::{Rng, SeedableRng};

    /// Acting step by step (histories, return-to-go bookkeeping, the newest slot) must
    /// predict what the model predicts on the whole sequence at once, as in training.
    #[test]
    fn acting_step_by_step_predicts_what_the_model_predicts_on_the_sequence() {
        let device = Device::flex();
        let config = ModelConfig {
            d_model: 16,
            layers: 2,
            heads: 2,
            context: 12,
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
        let mut policy = DtPolicy::new(
            model.clone(),
            device.clone(),
            &config,
            RewardScheme::Standard,
            0.0,
        );
        let targets = [15.0f32, 17.0, 19.0];
        policy.reset_with(&targets);
        let mut world = World::new(&instance, OnTarget::Nothing);
        let mut observer = Observer::new(instance.grid(), config.obs_size).unwrap();
        let mut obs = Observations::new(n, config.obs_size);
        let mut events = vec![StepEvent::default(); n];
        let mut chosen = vec![Action::Wait; n];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let olen = PLANES * config.obs_size * config.obs_size;
        let t_max = 10;
        let (mut seq_obs, mut seq_rtg, mut seq_act, mut stepwise) = (
            vec![0.0f32; n * t_max * olen],
            vec![0.0f32; n * t_max],
            vec![0i64; n * t_max],
            vec![0i64; n * t_max],
        );
        let mut returns = targets.to_vec();
        for t in 0..t_max {
            observer.observe_all(&world, &mut obs);
            policy.act(&obs, &mut chosen);
            let joint: Vec<Action> = (0..n)
                .map(|_| Action::ALL[rng.random_range(0..5)])
                .collect();
            policy.record_actions(&joint);
            for a in 0..n {
                let at = a * t_max + t;
                obs.agent(a)
                    .write_f32(&mut seq_obs[at * olen..(at + 1) * olen]);
                seq_rtg[at] = returns[a];
                seq_act[at] = i64::from(joint[a].index());
                stepwise[at] = i64::from(chosen[a].index());
            }
            world.step(&joint, &mut events).unwrap();
            policy.observe(&events);
            for (r, e) in returns.iter_mut().zip(&events) {
                *r -= RewardScheme::Standard.step_reward(*e);
            }
        }
        let steps: Vec<i64> = (0..n * t_max).map(|i| (i % t_max) as i64).collect();
        let input = Input {
            observations: Tensor::from_data(TensorData::new(seq_obs, [n, t_max, olen]), &device),
            returns_to_go: Tensor::from_data(TensorData::new(seq_rtg, [n, t_max, 1]), &device),
            actions: Tensor::from_data(TensorData::new(seq_act, [n, t_max]), &device),
            timesteps: Tensor::from_data(TensorData::new(steps, [n, t_max]), &device),
        };
        let whole: Vec<i64> = model
            .forward(input)
            .argmax(2)
            .into_data()
            .convert::<i64>()
            .try_to_vec::<i64>()
            .unwrap();
        assert_eq!(whole, stepwise);
    }

    /// With `mask_walls`, an agent in a corridor never bumps into the walls it sees,
    /// whatever the (random) model prefers.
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
            let mut policy =
                DtPolicy::new(model, device.clone(), &config, RewardScheme::Standard, 0.0)
                    .with_mask_walls(true);
            policy.reset_with(&[10.0, 10.0]);
            let mut world = World::new(&instance, OnTarget::Nothing);
            let mut observer = Observer::new(instance.grid(), config.obs_size).unwrap();
            let mut obs = Observations::new(2, config.obs_size);
            let mut events = vec![StepEvent::default(); 2];
            let mut joint = vec![Action::Wait; 2];
            while !world.is_done() {
                observer.observe_all(&world, &mut obs);
                policy.act(&obs, &mut joint);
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
