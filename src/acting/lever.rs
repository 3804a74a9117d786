//! The seam every acting lever acts through. The rollout calls the levers of an
//! episode in the order of the `levers!` list at fixed points of each step:
//! [`Lever::begin`]; then at each step observe → [`Lever::prepare`] → [`Lever::aim`] → the model's logits → per agent
//! [`Lever::shape`], [`Lever::observe`], [`Lever::decide`], [`Lever::chosen`] →
//! [`Lever::steer`] → [`Lever::resolve`] → the simulator's step → [`Lever::stepped`].
//! A lever implements the points it needs; each holds its own per-agent state.

use super::pick::Pick;
use crate::env::{Observation, Observations};
use dtzoo_mapf::distance::{Components, DistanceField};
use dtzoo_mapf::{Action, Grid, Pos};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;

/// Each goal's distance field, made the first time it is asked for. On a large map a
/// field holds only the cells near its agent (every cell of its window that can reach
/// the goal, see [`Fields::of`]), so a million agents' fields do not each take the
/// whole map; the distances read are the whole field's all the same.
#[derive(Debug)]
pub struct Fields {
    fields: HashMap<Pos, Held>,
    /// The side of the window whose cells' distances an agent reads.
    window: usize,
    /// Which cells can reach which (made on a large map's first bounded field).
    components: Option<Components>,
}

/// A field, and the cell whose window it was last checked to hold.
#[derive(Debug)]
struct Held {
    field: DistanceField,
    checked: Option<Pos>,
}

impl Default for Fields {
    fn default() -> Self {
        Fields::new(crate::env::DEFAULT_SIZE)
    }
}

impl Fields {
    /// Fields for agents that read the distances of an F × F window around them.
    pub fn new(obs_size: usize) -> Fields {
        Fields {
            fields: HashMap::new(),
            window: obs_size,
            components: None,
        }
    }

    /// The field of `goal`, holding the distance of every cell in the window around
    /// `at` (and so of `at` and its neighbours) that can reach the goal.
    pub fn of(&mut self, grid: &Grid, goal: Pos, at: Pos) -> &DistanceField {
        let size = self.window;
        let held = self.fields.entry(goal).or_insert_with(|| Held {
            // The whole map's field where a bounded one would hold half of it (every
            // POGEMA map), else one bounded around `at`.
            field: DistanceField::covering(grid, goal, at, size as u32 + 2, 0),
            checked: None,
        });
        if held.checked != Some(at) && !held.field.is_whole() {
            let components = self.components.get_or_insert_with(|| Components::new(grid));
            let mut radius = held.field.radius();
            while !window_held(grid, &held.field, components, goal, at, size) {
                radius = radius.saturating_add(radius / 2 + size as u32);
                held.field = DistanceField::within(grid, goal, radius);
            }
        }
        held.checked = Some(at);
        &held.field
    }

    /// The shortest-path distance from `from` to `goal`.
    pub fn distance(&mut self, grid: &Grid, goal: Pos, from: Pos) -> Option<u32> {
        self.of(grid, goal, from).get(from)
    }

    /// The field of `goal`, which must have been asked for this step.
    pub fn made(&self, goal: Pos) -> Option<&DistanceField> {
        self.fields.get(&goal).map(|h| &h.field)
    }

    /// Bytes the fields' distances take.
    pub fn bytes(&self) -> usize {
        self.fields.values().map(|h| h.field.bytes()).sum()
    }
}

/// Whether `field` holds every cell of the window around `at` that can reach `goal`.
fn window_held(
    grid: &Grid,
    field: &DistanceField,
    components: &Components,
    goal: Pos,
    at: Pos,
    size: usize,
) -> bool {
    let home = components.of(goal);
    crate::env::window_cells(at, size, grid).all(|p| components.of(p) != home || field.holds(p))
}

/// Per agent, the steps in a row something has held (crowded, blocked); a rule acts
/// once it has held `after` steps.
#[derive(Debug, Clone)]
pub struct Streak {
    after: u32,
    counts: Vec<u32>,
}

impl Streak {
    pub fn new(after: u32, agents: usize) -> Streak {
        Streak {
            after,
            counts: vec![0; agents],
        }
    }

    /// One more step of agent `i`'s streak where `holds`, else it starts again.
    pub fn track(&mut self, i: usize, holds: bool) {
        let c = &mut self.counts[i];
        *c = if holds { *c + 1 } else { 0 };
    }

    /// Whether agent `i`'s streak is long enough to act on.
    pub fn reached(&self, i: usize) -> bool {
        self.counts[i] >= self.after
    }

    /// Agent `i` acted: its streak starts again.
    pub fn reset(&mut self, i: usize) {
        self.counts[i] = 0;
    }
}

/// An episode at a step, as every lever may read it.
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    pub grid: &'a Grid,
    pub positions: &'a [Pos],
    pub goals: &'a [Pos],
    /// The steps played so far.
    pub step: u32,
    /// Per agent: the steps since it last came closer to its goal (0: it just did, or
    /// it is on it).
    pub stalled: &'a [u32],
}

/// Before the model reads: what levers may write into the agents' inputs.
pub struct Prepare<'a> {
    pub scene: Scene<'a>,
    pub fields: &'a mut Fields,
    pub obs_size: usize,
    /// The heuristic planes, 4 × F rows per agent (empty when the model reads none).
    pub heuristic: &'a mut [u64],
    /// Per agent: the length of the way a lever told it to read this step (a detour).
    pub ways: &'a mut [Option<u32>],
}

/// The return-to-go each agent is to hold before the model reads.
pub struct Aim<'a> {
    pub scene: Scene<'a>,
    pub fields: &'a mut Fields,
    /// What each agent sees this step.
    pub views: &'a Observations,
    /// What [`Lever::prepare`] left.
    pub ways: &'a [Option<u32>],
    /// Per agent: the return-to-go to set, where a lever sets one.
    pub returns: &'a mut [Option<f32>],
}

/// One agent's turn: what it sees and how its action is picked.
pub struct Turn<'a> {
    pub agent: usize,
    pub logits: &'a [f32],
    pub view: Observation<'a>,
    pub pick: Pick,
    pub stalled: u32,
    pub rng: &'a mut ChaCha8Rng,
    pub grid: &'a Grid,
    pub at: Pos,
    pub goal: Pos,
    pub fields: &'a mut Fields,
}

/// The joint action before it is played.
pub struct Resolve<'a> {
    pub scene: Scene<'a>,
    pub fields: &'a Fields,
    pub joint: &'a mut [Action],
    /// Whether a steerer (an LLM, the oracle) chose this step's actions.
    pub steered: bool,
}

/// After the step: what changed.
pub struct Stepped<'a> {
    pub scene: Scene<'a>,
    pub fields: &'a mut Fields,
    /// Per agent: whether the step gave it a new goal.
    pub new_goal: &'a [bool],
    /// Per agent: the return-to-go to set from now, where a lever sets one.
    pub returns: &'a mut [Option<f32>],
}

/// An acting lever's rule over one episode.
pub trait Lever: Send {
    /// Before the first step: each agent's starting return-to-go.
    fn begin(&mut self, _: &dtzoo_mapf::Instance, _returns: &mut [f32]) {}
    /// Before the model reads: agents' heuristic planes, the ways they read.
    fn prepare(&mut self, _: &mut Prepare<'_>) {}
    /// The agents' return-to-go before the model reads.
    fn aim(&mut self, _: &mut Aim<'_>) {}
    /// How the agent picks this step (before any lever decides).
    fn shape(&self, _: &mut Turn<'_>) {}
    /// What the agent's counters make of its turn (before any lever decides).
    fn observe(&mut self, _: &Turn<'_>) {}
    /// The agent's action, where this lever decides it (the first lever that does).
    fn decide(&mut self, _: &mut Turn<'_>) -> Option<Action> {
        None
    }
    /// After the agent's action is chosen.
    fn chosen(&mut self, _: &mut Turn<'_>, _action: Action) {}
    /// Whether the episode's steerer chooses this step's actions.
    fn steer(&mut self, _: &Scene<'_>) -> bool {
        false
    }
    /// The joint action before it is played.
    fn resolve(&mut self, _: &mut Resolve<'_>) {}
    /// After the step.
    fn stepped(&mut self, _: &mut Stepped<'_>) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::acting::{Acting, After};
    use crate::env::{Observations, Observer, OnTarget, World};
    use rand::SeedableRng;

    /// On a map large enough for bounded fields, every cell of an agent's window reads
    /// the whole field's distance, wherever the agent wanders, maze walls and pockets
    /// included; and the fields stay far smaller than whole ones.
    #[test]
    fn bounded_fields_read_as_whole_ones_in_the_window() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for (grid, smaller) in [
            (
                dtzoo_mapf::generate::random_grid(240, 200, 0.2, &mut rng),
                10,
            ),
            (dtzoo_mapf::generate::maze_grid(201, 201, 0.6, &mut rng), 1),
        ] {
            let free: Vec<Pos> = grid.free_cells().collect();
            let mut fields = Fields::new(10);
            let mut whole_bytes = 0;
            for k in 0..30 {
                let goal = free[k * 7919 % free.len()];
                let whole = DistanceField::new(&grid, goal);
                whole_bytes += whole.bytes();
                // A walk of cells near the goal, then farther away.
                for step in 0..6u16 {
                    let at = Pos::new(
                        goal.row.saturating_add(3 * step).min(grid.height() - 1),
                        goal.col.saturating_sub(2 * step),
                    );
                    if !grid.is_free(at) || whole.get(at).is_none() {
                        continue;
                    }
                    let field = fields.of(&grid, goal, at);
                    for dr in -4i32..=5 {
                        for dc in -4i32..=5 {
                            let (r, c) = (i32::from(at.row) + dr, i32::from(at.col) + dc);
                            if r < 0 || c < 0 {
                                continue;
                            }
                            let p = Pos::new(r as u16, c as u16);
                            assert_eq!(
                                field.get(p),
                                whole.get(p),
                                "goal {goal:?}, agent {at:?}, cell {p:?}"
                            );
                        }
                    }
                }
            }
            assert!(
                fields.bytes() * smaller <= whole_bytes,
                "{} of {whole_bytes}",
                fields.bytes()
            );
        }
    }

    /// Agent 0 rests on its goal in a corridor with agent 1, off its own, beside it.
    fn corridor() -> (dtzoo_mapf::Instance, Observations) {
        observed("[1, 1]")
    }

    /// The corridor with agent 1 starting at `start`, and what each agent sees there.
    fn observed(start: &str) -> (dtzoo_mapf::Instance, Observations) {
        let text = format!(
            r#"{{"name": "c", "grid": ["@@.@@", ".....", "@@@@@"], "starts": [[1, 2], {start}], "goals": [[1, 2], [1, 4]], "max_steps": 16}}"#
        );
        let instance = dtzoo_mapf::format::json::parse_instance(&text, "c").unwrap();
        let mut obs = Observations::new(2, 10);
        Observer::new(instance.grid(), 10)
            .unwrap()
            .observe_all(&World::new(&instance, OnTarget::Nothing), &mut obs);
        (instance, obs)
    }

    /// What agent `agent` does after `turns` turns alike (the levers of `acting`, stalled
    /// `stalled` steps), as the rollout asks them: shape, observe, decide.
    fn turns(
        acting: &Acting,
        agent: usize,
        logits: &[f32],
        stalled: u32,
        n: usize,
    ) -> Vec<(Pick, Option<Action>)> {
        let (instance, obs) = corridor();
        let mut levers = acting.levers(&instance);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut fields = Fields::default();
        (0..n)
            .map(|_| {
                let mut turn = Turn {
                    agent,
                    logits,
                    view: obs.agent(agent),
                    pick: Pick::default(),
                    stalled,
                    rng: &mut rng,
                    grid: instance.grid(),
                    at: instance.starts()[agent],
                    goal: instance.goals()[agent],
                    fields: &mut fields,
                };
                levers.iter().for_each(|l| l.shape(&mut turn));
                levers.iter_mut().for_each(|l| l.observe(&turn));
                let decided = levers.iter_mut().find_map(|l| l.decide(&mut turn));
                (turn.pick, decided)
            })
            .collect()
    }

    #[test]
    fn a_crowded_agent_steps_aside_after_its_count_then_counts_again() {
        let mut acting = Acting::default();
        acting.yielding.yield_after = After::steps(2);
        // The model wants to wait; stepping aside moves into the free cells only.
        let logits = [9.0, 0.0, 0.0, 5.0, -3.0];
        let decided: Vec<Option<Action>> = turns(&acting, 0, &logits, 0, 4)
            .into_iter()
            .map(|t| t.1)
            .collect();
        assert_eq!(decided[0], None);
        assert!(
            matches!(decided[1], Some(Action::Up | Action::Right)),
            "{decided:?}"
        );
        assert_eq!(decided[2], None, "counting starts again");
        assert!(decided[3].is_some());
        // Agent 1 is off its goal: never crowded.
        assert!(
            turns(&acting, 1, &logits, 0, 4)
                .iter()
                .all(|t| t.1.is_none())
        );
    }

    #[test]
    fn a_blocked_agent_may_back_off_after_its_count() {
        let mut acting = Acting::default();
        acting.back_off.back_off_after = After::steps(3);
        // Agent 1 pushes right into agent 0, turn after turn.
        let push = [0.0, 0.0, 0.0, 0.0, 4.0];
        let decided: Vec<Option<Action>> = turns(&acting, 1, &push, 0, 40)
            .into_iter()
            .map(|t| t.1)
            .collect();
        assert!(decided[..2].iter().all(Option::is_none));
        // From the third turn a coin: heads backs off (into a free cell), tails waits on.
        let backed: Vec<Action> = decided.iter().flatten().copied().collect();
        assert!(!backed.is_empty() && backed.len() < 38, "{decided:?}");
        assert!(
            backed
                .iter()
                .all(|a| *a != Action::Right && *a != Action::Wait)
        );
    }

    #[test]
    fn masks_samples_and_unsticking_shape_the_pick() {
        let logits = [0.0; 5];
        assert_eq!(
            turns(&Acting::default(), 1, &logits, 9, 1)[0].0,
            Pick::default()
        );
        let mut acting = Acting::default();
        acting.masks.mask_walls = true;
        acting.unstick.unstick_after = After::steps(4);
        acting.unstick.unstick_temperature = 1.5;
        assert_eq!(
            turns(&acting, 1, &logits, 3, 1)[0].0,
            Pick {
                mask_walls: true,
                temperature: None
            }
        );
        assert_eq!(turns(&acting, 1, &logits, 4, 1)[0].0.temperature, Some(1.5));
        acting.sample.sample = true;
        acting.sample.temperature = 0.5;
        assert_eq!(turns(&acting, 1, &logits, 0, 1)[0].0.temperature, Some(0.5));
        assert_eq!(turns(&acting, 1, &logits, 4, 1)[0].0.temperature, Some(1.5));
    }

    /// The returns-to-go `acting`'s levers aim at in the first step, agent 1 at `start`.
    fn aimed(acting: &Acting, start: &str) -> Vec<Option<f32>> {
        let (instance, obs) = observed(start);
        let mut fields = Fields::default();
        let mut returns = vec![None; 2];
        let mut ctx = Aim {
            scene: Scene {
                grid: instance.grid(),
                positions: instance.starts(),
                goals: instance.goals(),
                step: 0,
                stalled: &[0, 0],
            },
            fields: &mut fields,
            views: &obs,
            ways: &[None, None],
            returns: &mut returns,
        };
        for l in &mut acting.levers(&instance) {
            l.aim(&mut ctx);
        }
        returns
    }

    #[test]
    fn a_crowded_agent_on_its_goal_is_asked_to_make_way() {
        use crate::acting::target::{OnGoal, Target, shortest_path_return};
        let mut acting = Acting::default();
        acting.target.target = Target::Replan;
        let walk = Some(shortest_path_return(Some(3)));
        assert_eq!(aimed(&acting, "[1, 1]"), vec![Some(0.0), walk]);
        acting.target.on_goal_target = OnGoal::Crowded(19.7);
        assert_eq!(aimed(&acting, "[1, 1]"), vec![Some(19.7), walk]);
        // Two cells away, agent 1 crowds nobody.
        assert_eq!(aimed(&acting, "[1, 0]")[0], Some(0.0));
        acting.target.on_goal_target = OnGoal::Always(5.0);
        assert_eq!(aimed(&acting, "[1, 0]")[0], Some(5.0));
    }
}
