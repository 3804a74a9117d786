//! A model's agents in another program's environment (POGEMA's, a user's own loop):
//! each step it is told where the agents stand and answers their joint action. The
//! episode is played in dtzoo's simulator beside that environment, so every lever
//! reads what it reads in `dtzoo eval`, and each step checks that the environment
//! moved the agents as POGEMA's soft rules do (agents stay on their goals).

use super::{ApiError, Workspace, evaluate::model, run_options, steerer};
use crate::acting::{Acting, Overrides, RunOptions};
use crate::eval::{Policy, Wave, policy};
use crate::llm::Steer;
use crate::train::Backend;
use crate::zoo::checkpoint;
use dtzoo_mapf::{Action, Instance, Pos};
use std::borrow::Cow;

/// Why the agents cannot answer this step.
#[derive(Debug, thiserror::Error)]
pub enum ActError {
    #[error("no episode has begun: begin one with its instance first")]
    NoEpisode,
    #[error("positions: {given} given for {agents} agents")]
    Agents { given: usize, agents: usize },
    #[error(
        "the environment moved agent {agent} to {given} at step {step}, where POGEMA's soft \
         rules (agents staying on their goals) put it at {expected}: the agents play only \
         those rules"
    )]
    Drift {
        step: u32,
        agent: usize,
        expected: Pos,
        given: Pos,
    },
    #[error("the episode ended at step {step} under POGEMA's rules; begin the next one")]
    Over { step: u32 },
    #[error("{0}")]
    Work(String),
}

/// A zoo model (or checkpoint) acting as its preset and flags say, one episode at a time.
pub struct Agent {
    policy: Box<dyn Policy>,
    acting: Acting,
    options: RunOptions,
    obs_size: usize,
    steer: Option<Box<dyn Steer>>,
    playing: Option<Playing>,
}

/// The episode under way.
struct Playing {
    wave: Wave<'static>,
    /// Whether the joint action last answered is still to be played here.
    answered: bool,
}

impl Agent {
    /// The model `model` (a zoo name or a checkpoint folder) with its preset `preset`
    /// (else its card's recommended one) and the acting flags `flags` over it, as
    /// `dtzoo eval` takes them (`["--sample", "true", "--seed", "3"]`).
    pub fn load(
        workspace: &Workspace,
        model_name: &str,
        preset: Option<&str>,
        flags: &[String],
        backend: Backend,
    ) -> Result<Agent, ApiError> {
        let flags = Overrides::<Acting>::parse(flags)
            .map_err(|e| ApiError::request(e.render().to_string()))?;
        let over = |base: &Acting| flags.over(base).map_err(|e| e.to_string());
        let setup = acting_setup(workspace, model_name, preset, over, backend)?;
        let steer = steerer(&setup.options.acting.takeover, workspace)?;
        Ok(Agent::new(
            setup.policy,
            setup.options,
            setup.obs_size,
            steer,
        ))
    }

    /// Agents whose moves `policy` proposes, acting as `options` say.
    fn new(
        policy: Box<dyn Policy>,
        options: RunOptions,
        obs_size: usize,
        steer: Option<Box<dyn Steer>>,
    ) -> Agent {
        Agent {
            policy,
            acting: options.acting.clone(),
            options,
            obs_size,
            steer,
            playing: None,
        }
    }

    /// The preset and flags it plays, as a run store keeps them.
    pub fn options(&self) -> &RunOptions {
        &self.options
    }

    /// A new episode on `instance`, as the environment set it up.
    pub fn begin(&mut self, instance: Instance) -> Result<(), ActError> {
        self.playing = None;
        let wave = vec![(0, Cow::Owned(instance))];
        let wave = Wave::new(wave, self.policy.as_mut(), &self.acting, self.obs_size)
            .map_err(ActError::Work)?;
        self.playing = Some(Playing {
            wave,
            answered: false,
        });
        Ok(())
    }

    /// The agents' joint action, given where they stand: their starts at the first
    /// step, after that where the environment's step left them.
    pub fn act(&mut self, positions: &[Pos]) -> Result<&[Action], ActError> {
        let playing = self.playing.as_mut().ok_or(ActError::NoEpisode)?;
        if playing.answered {
            playing
                .wave
                .step(self.policy.as_mut())
                .map_err(ActError::Work)?;
            playing.answered = false;
        }
        check(&playing.wave, positions)?;
        let steer = self.steer.as_deref();
        playing
            .wave
            .choose(self.policy.as_mut(), steer)
            .map_err(ActError::Work)?;
        playing.answered = true;
        let (_, _, joint) = playing.wave.running().next().ok_or(ActError::NoEpisode)?;
        Ok(joint)
    }
}

/// A model made ready to act: who proposes the moves, the options, the window side.
pub(crate) struct ActingSetup {
    pub policy: Box<dyn Policy>,
    pub options: RunOptions,
    pub obs_size: usize,
}

/// `model_name` (a zoo name or a checkpoint folder) loaded to act by its preset
/// `preset` (else its card's recommended one) changed by `edit`.
pub(crate) fn acting_setup(
    workspace: &Workspace,
    model_name: &str,
    preset: Option<&str>,
    edit: impl FnOnce(&Acting) -> Result<Acting, String>,
    backend: Backend,
) -> Result<ActingSetup, ApiError> {
    let model_ref = model(workspace, model_name)?;
    let options = run_options(&model_ref, preset, edit, 0)?;
    let device = backend.device().map_err(ApiError::request)?;
    let (net, card) =
        checkpoint::load(model_ref.dir(), None, &device).map_err(ApiError::request)?;
    let variant = &card.variant;
    let policy = policy(
        &options.acting,
        &net,
        &device,
        &variant.model,
        variant.reward,
    );
    Ok(ActingSetup {
        policy,
        options,
        obs_size: variant.model.obs_size,
    })
}

/// That the episode still runs and its agents stand at `positions`.
fn check(wave: &Wave<'_>, positions: &[Pos]) -> Result<(), ActError> {
    let Some((_, world, _)) = wave.running().next() else {
        let step = wave.ended().last().map_or(0, |e| e.metrics.ep_length);
        return Err(ActError::Over { step });
    };
    let expected = world.positions();
    if expected.len() != positions.len() {
        return Err(ActError::Agents {
            given: positions.len(),
            agents: expected.len(),
        });
    }
    match expected.iter().zip(positions).position(|(a, b)| a != b) {
        None => Ok(()),
        Some(agent) => Err(ActError::Drift {
            step: world.steps(),
            agent,
            expected: expected[agent],
            given: positions[agent],
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::acting::{After, Shield};
    use crate::env::{OnTarget, RewardScheme, StepEvent, World};
    use crate::model::{DecisionTransformer, ModelConfig};
    use burn::tensor::Device;
    use dtzoo_mapf::generate::{GenSpec, MapKind};

    fn instance(seed: u64) -> Instance {
        let spec = GenSpec {
            kind: MapKind::Random,
            width: 8,
            height: 8,
            density: 0.15,
            agents: 4,
            seed,
            max_steps: 24,
        };
        dtzoo_mapf::generate::instance(&spec, format!("a{seed}")).unwrap()
    }

    /// An untrained model, sampling with several levers on, and the options it acts by.
    fn setup() -> (DecisionTransformer, Device, ModelConfig, Acting) {
        let (device, config, net) = crate::model::untrained(2, 8);
        let mut acting = Acting::default();
        acting.sample.sample = true;
        acting.unstick.unstick_after = After::steps(3);
        acting.shield.shield = Shield::Pibt {
            swap: true,
            away: false,
        };
        acting.seed = 5;
        (net, device, config, acting)
    }

    /// Driven step by step from another world, the agents play what `eval` plays.
    #[test]
    fn an_agent_told_the_positions_plays_as_eval_does() {
        let (net, device, config, acting) = setup();
        let suite = [instance(1), instance(2)];
        let scheme = RewardScheme::Standard;
        let played = crate::eval::evaluate(
            &suite,
            &[0, 1],
            &net,
            &device,
            &config,
            scheme,
            &acting,
            2,
            None,
            &|_| Ok(()),
        )
        .unwrap();
        let options = RunOptions::new("test", &acting, &acting, 0);
        let moves = policy(&acting, &net, &device, &config, scheme);
        let mut agent = Agent::new(moves, options, config.obs_size, None);
        for (inst, episode) in suite.iter().zip(&played) {
            agent.begin(inst.clone()).unwrap();
            let mut world = World::new(inst, OnTarget::Nothing);
            let mut events = vec![StepEvent::default(); inst.agents()];
            let mut actions = Vec::new();
            while !world.is_done() {
                let joint = agent.act(world.positions()).unwrap().to_vec();
                actions.extend(joint.iter().map(|a| a.index()));
                world.step(&joint, &mut events).unwrap();
            }
            assert_eq!(actions, episode.actions, "{}", inst.name());
            let over = agent.act(world.positions());
            assert!(matches!(over, Err(ActError::Over { .. })), "{over:?}");
        }
    }

    /// An environment that moves an agent otherwise is named, not followed.
    #[test]
    fn positions_other_rules_give_are_refused() {
        let (net, device, config, acting) = setup();
        let options = RunOptions::new("test", &acting, &acting, 0);
        let moves = policy(&acting, &net, &device, &config, RewardScheme::Standard);
        let mut agent = Agent::new(moves, options, config.obs_size, None);
        let inst = instance(3);
        assert!(matches!(agent.act(inst.starts()), Err(ActError::NoEpisode)));
        agent.begin(inst.clone()).unwrap();
        let short = agent.act(&inst.starts()[1..]);
        assert!(
            matches!(
                short,
                Err(ActError::Agents {
                    given: 3,
                    agents: 4
                })
            ),
            "{short:?}"
        );
        let joint = agent.act(inst.starts()).unwrap().to_vec();
        let mut world = World::new(&inst, OnTarget::Nothing);
        world.step(&joint, &mut [StepEvent::default(); 4]).unwrap();
        let mut moved = world.positions().to_vec();
        let elsewhere = [inst.goals()[2], inst.starts()[2], inst.goals()[1]];
        moved[2] = *elsewhere.iter().find(|&&p| p != moved[2]).unwrap();
        let drift = agent.act(&moved);
        assert!(
            matches!(
                drift,
                Err(ActError::Drift {
                    agent: 2,
                    step: 1,
                    ..
                })
            ),
            "{drift:?}"
        );
    }
}
