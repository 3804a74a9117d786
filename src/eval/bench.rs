//! Timing a model's agents acting at scale (`dtzoo zoo bench`): one episode of many
//! agents played step by step as `eval` plays it, the time split between the model's
//! forward pass, the observations with the levers around it, and the simulator.

use super::policy::{Policy, Seen};
use super::rollout::Wave;
use crate::acting::Acting;
use crate::env::{ObsKind, StepEvent};
use dtzoo_mapf::{Action, Instance};
use serde::Serialize;
use std::borrow::Cow;
use std::time::{Duration, Instant};

/// A policy whose calls are timed: the logits apart, the bookkeeping between steps
/// (recording actions, returns, dropping lanes) together.
struct Timed<'p> {
    inner: &'p mut dyn Policy,
    logits: Duration,
    bookkeeping: Duration,
}

impl Timed<'_> {
    fn time<T>(slot: &mut Duration, f: impl FnOnce() -> T) -> T {
        let start = Instant::now();
        let out = f();
        *slot += start.elapsed();
        out
    }
}

impl Policy for Timed<'_> {
    fn observation(&self) -> ObsKind {
        self.inner.observation()
    }
    fn reset(&mut self, targets: &[f32]) {
        self.inner.reset(targets);
    }
    fn lanes(&self) -> usize {
        self.inner.lanes()
    }
    fn logits(&mut self, observations: &[Seen<'_>]) -> Vec<f32> {
        Timed::time(&mut self.logits, || self.inner.logits(observations))
    }
    fn record(&mut self, joint: &[Action]) {
        Timed::time(&mut self.bookkeeping, || self.inner.record(joint));
    }
    fn set_return(&mut self, lane: usize, value: f32) {
        self.inner.set_return(lane, value);
    }
    fn observe(&mut self, events: &[StepEvent]) {
        Timed::time(&mut self.bookkeeping, || self.inner.observe(events));
    }
    fn retain(&mut self, keep: &[bool]) {
        Timed::time(&mut self.bookkeeping, || self.inner.retain(keep));
    }
}

/// Where one step's time went, in seconds.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct StepTimes {
    /// The policy's logits: the model's forward pass and its input.
    pub model_s: f64,
    /// The rest of choosing: observations, heuristic and intent planes, the levers.
    pub observe_and_levers_s: f64,
    /// Playing the joint action: the simulator and the levers' after-step work.
    pub simulator_s: f64,
}

impl StepTimes {
    fn total(&self) -> f64 {
        self.model_s + self.observe_and_levers_s + self.simulator_s
    }

    fn scaled(&self, by: f64) -> StepTimes {
        StepTimes {
            model_s: self.model_s * by,
            observe_and_levers_s: self.observe_and_levers_s * by,
            simulator_s: self.simulator_s * by,
        }
    }

    fn add(&mut self, other: &StepTimes) {
        self.model_s += other.model_s;
        self.observe_and_levers_s += other.observe_and_levers_s;
        self.simulator_s += other.simulator_s;
    }
}

/// One episode's first steps, timed.
#[derive(Debug, Clone, Serialize)]
pub struct ActingTimes {
    pub agents: usize,
    /// Steps played (fewer than asked when the episode ended first).
    pub steps: usize,
    /// Making the wave: the simulator, the levers, the histories.
    pub setup_s: f64,
    /// The first step (it makes each goal's distance field).
    pub first_step: StepTimes,
    /// The mean of the steps after the first.
    pub per_step: StepTimes,
    /// Agents' decisions per second over the steps after the first.
    pub decisions_per_s: f64,
    /// Share of the agents on their goals after the last step.
    pub on_goal: f64,
}

/// Plays up to `steps` steps of `instance` with `policy` and the levers of `acting`.
pub fn time_acting(
    instance: Instance,
    policy: &mut dyn Policy,
    acting: &Acting,
    obs_size: usize,
    steps: usize,
) -> Result<ActingTimes, String> {
    let agents = instance.agents();
    let mut timed = Timed {
        inner: policy,
        logits: Duration::ZERO,
        bookkeeping: Duration::ZERO,
    };
    let start = Instant::now();
    let mut wave = Wave::new(
        vec![(0, Cow::Owned(instance))],
        &mut timed,
        acting,
        obs_size,
    )?;
    let setup_s = start.elapsed().as_secs_f64();
    let (mut first_step, mut later, mut played) = (StepTimes::default(), StepTimes::default(), 0);
    while played < steps && !wave.is_over() {
        let step = time_step(&mut wave, &mut timed)?;
        match played {
            0 => first_step = step,
            _ => later.add(&step),
        }
        played += 1;
    }
    let later_steps = played.saturating_sub(1);
    let per_step = later.scaled(1.0 / later_steps.max(1) as f64);
    let on_goal = match wave.running().next() {
        Some((_, world, _)) => {
            let home = world.positions().iter().zip(world.goals());
            home.filter(|(p, g)| p == g).count() as f64 / agents.max(1) as f64
        }
        None => wave.ended().first().map_or(0.0, |e| e.metrics.isr),
    };
    Ok(ActingTimes {
        agents,
        steps: played,
        setup_s,
        first_step,
        decisions_per_s: match later_steps {
            0 => 0.0,
            _ => agents as f64 / per_step.total(),
        },
        per_step,
        on_goal,
    })
}

/// One step of `wave`, its time split.
fn time_step(wave: &mut Wave<'_>, timed: &mut Timed<'_>) -> Result<StepTimes, String> {
    let (logits, bookkeeping) = (timed.logits, timed.bookkeeping);
    let start = Instant::now();
    wave.choose(timed, None)?;
    let chose = start.elapsed();
    wave.step(timed)?;
    let stepped = start.elapsed() - chose;
    let model = timed.logits - logits;
    let kept = timed.bookkeeping - bookkeeping;
    Ok(StepTimes {
        model_s: (model + kept).as_secs_f64(),
        observe_and_levers_s: (chose - model).as_secs_f64(),
        simulator_s: (stepped - kept).as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::RewardScheme;
    use crate::eval::DtPolicy;
    use dtzoo_mapf::generate::{GenSpec, MapKind};

    #[test]
    fn a_timed_episode_plays_as_the_evaluator_does() {
        let spec = GenSpec {
            kind: MapKind::Random,
            width: 12,
            height: 12,
            density: 0.2,
            agents: 6,
            seed: 4,
            max_steps: 5,
        };
        let instance = dtzoo_mapf::generate::instance(&spec, "t").unwrap();
        let (device, config, net) = crate::model::untrained(2, 8);
        let acting = Acting::default();
        let mut policy =
            DtPolicy::new(net.clone(), device.clone(), &config, RewardScheme::Standard);
        let times =
            time_acting(instance.clone(), &mut policy, &acting, config.obs_size, 9).unwrap();
        // The episode's budget (5 steps) ends it before the 9 asked.
        assert_eq!((times.agents, times.steps), (6, 5));
        assert!(times.decisions_per_s > 0.0);
        let mut policy = DtPolicy::new(net, device, &config, RewardScheme::Standard);
        let episodes = crate::eval::play_wave(
            &[(0, &instance)],
            &mut policy,
            &acting,
            config.obs_size,
            None,
        )
        .unwrap();
        assert_eq!(times.on_goal, episodes[0].metrics.isr);
    }
}
