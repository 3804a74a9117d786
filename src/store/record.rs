//! Turning an expert's plan into training data: the plan is replayed through the
//! simulator (so what is stored is what the simulator does), recording for every agent
//! and step the observation it saw, the action it took and what happened.

use crate::env::{Observation, Observations, Observer, OnTarget, StepEvent, World};
use dtzoo_mapf::{Action, Instance, Solution};

/// One agent's steps: `actions[t]` taken after seeing observation t, `events[t]` what
/// followed, `observations` the packed observations one after another.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Trajectory {
    pub agent: u32,
    pub actions: Vec<u8>,
    pub events: Vec<u8>,
    pub observations: Vec<u8>,
}

impl Trajectory {
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }
}

/// The episode of a plan.
#[derive(Debug, Clone)]
pub struct Episode {
    pub steps: u32,
    pub success: bool,
    pub trajectories: Vec<Trajectory>,
}

/// Replays `solution` on `instance` and records every agent's trajectory (each from
/// step 0 to the episode's last step, or, with `trim_after_arrival`, to its final
/// arrival). Fails if the plan does not play out as planned under the simulator's
/// rules or runs past `max_steps`.
pub fn record(
    instance: &Instance,
    solution: &Solution,
    obs_size: usize,
    trim_after_arrival: bool,
) -> Result<Episode, String> {
    let n = instance.agents();
    let horizon = solution.horizon();
    if horizon > instance.max_steps() as usize {
        return Err(format!(
            "the plan takes {horizon} steps, more than max_steps = {}",
            instance.max_steps()
        ));
    }
    let mut world = World::new(instance, OnTarget::Nothing);
    let mut observer = Observer::new(instance.grid(), obs_size).map_err(|e| e.to_string())?;
    let mut obs = Observations::new(n, obs_size);
    let mut events = vec![StepEvent::default(); n];
    let mut joint = vec![Action::Wait; n];
    let bytes = Observation::packed_len(obs_size);
    let mut trajectories: Vec<Trajectory> = (0..n as u32)
        .map(|agent| Trajectory {
            agent,
            actions: Vec::with_capacity(horizon),
            events: Vec::with_capacity(horizon),
            observations: Vec::with_capacity(horizon * bytes),
        })
        .collect();
    let mut t = 0;
    while !world.is_done() && t < horizon {
        observer.observe_all(&world, &mut obs);
        for (i, slot) in joint.iter_mut().enumerate() {
            let (from, to) = (solution.at(i, t), solution.at(i, t + 1));
            *slot = from
                .zip(to)
                .and_then(|(a, b)| a.action_to(b))
                .ok_or_else(|| format!("agent {i} jumps at t = {t}"))?;
        }
        world.step(&joint, &mut events).map_err(|e| e.to_string())?;
        for (i, tr) in trajectories.iter_mut().enumerate() {
            obs.agent(i).pack_into(&mut tr.observations);
            tr.actions.push(joint[i].index());
            tr.events.push(events[i].bits());
            if Some(world.positions()[i]) != solution.at(i, t + 1) {
                return Err(format!(
                    "agent {i} is not where the plan puts it after step {}",
                    t + 1
                ));
            }
        }
        t += 1;
    }
    let success = world.metrics().success();
    if !success {
        return Err("the plan does not bring every agent to its goal".into());
    }
    if trim_after_arrival {
        for tr in &mut trajectories {
            // Up to and with the final arrival: the step after the last one off the goal.
            let last_off = tr
                .events
                .iter()
                .rposition(|&e| !StepEvent::from_bits(e).on_goal());
            let keep = last_off.map_or(0, |k| (k + 2).min(tr.len()));
            tr.actions.truncate(keep);
            tr.events.truncate(keep);
            tr.observations.truncate(keep * bytes);
        }
    }
    Ok(Episode {
        steps: world.steps(),
        success,
        trajectories,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::{Grid, Pos};

    #[test]
    fn records_what_the_simulator_does() {
        let grid = Grid::from_rows(&["....", "#.##"]).unwrap();
        let inst = Instance::new(
            "r",
            grid,
            vec![Pos::new(0, 1), Pos::new(0, 3)],
            vec![Pos::new(0, 1), Pos::new(0, 0)],
            16,
        )
        .unwrap();
        // Agent 0 steps down into the pocket to let agent 1 pass, then comes back.
        let p = |v: &[(u16, u16)]| v.iter().map(|&(r, c)| Pos::new(r, c)).collect::<Vec<_>>();
        let plan = Solution::from_paths(
            "t",
            vec![
                p(&[(0, 1), (0, 1), (1, 1), (0, 1)]),
                p(&[(0, 3), (0, 2), (0, 1), (0, 0)]),
            ],
            inst.goals(),
            0.0,
        );
        let ep = record(&inst, &plan, 10, false).unwrap();
        assert_eq!(ep.steps, 3);
        assert!(ep.success);
        assert_eq!(ep.trajectories[0].actions, [0, 2, 1]);
        assert_eq!(ep.trajectories[1].actions, [3, 3, 3]);
        assert_eq!(ep.trajectories[0].observations.len(), 3 * 50);
        let last = StepEvent::from_bits(ep.trajectories[0].events[2]);
        assert!(last.arrived());
        let trimmed = record(&inst, &plan, 10, true).unwrap();
        assert_eq!(trimmed.trajectories[1].len(), 3);
        // A plan the simulator does not follow is refused.
        let bad = Solution::from_paths(
            "t",
            vec![p(&[(0, 1), (0, 2)]), p(&[(0, 3), (0, 2), (0, 1), (0, 0)])],
            inst.goals(),
            0.0,
        );
        assert!(record(&inst, &bad, 10, false).is_err());
    }
}
