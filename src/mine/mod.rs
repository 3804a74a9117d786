//! Failure mining (`dtzoo mine`): from a run's failed episodes, a simple and a
//! challenging state where the DT's agents were stuck; an expert solves each from that
//! state, and the plan becomes a worked example (question, step-by-step reasoning,
//! the answer's JSON) for the LLM's prompt.
//!
//! The state of a failed episode is the one the LLM would be asked about: the step of
//! the static take-over (`--llm-after`, else half the budget) or the first goal
//! change. The rule: score = agents off their goals × (1 + 2·density) + the sum of
//! their shortest distances left / 10; the *simple* example is the lowest score, the
//! *challenging* one the highest (another episode).

use crate::llm::prompt::{Example, Prompts, State};
use crate::llm::steer::plan_next;
use crate::runs::RunStore;
use dtzoo_mapf::distance::DistanceField;
use dtzoo_mapf::expert::Expert;
use dtzoo_mapf::{Action, Grid, Pos};
use serde::Serialize;
use std::fmt::Write;

/// A failed state, scored.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    pub episode: usize,
    pub instance: String,
    pub step: u32,
    pub agents: usize,
    pub off_goal: usize,
    pub distance_left: u32,
    pub density: f64,
    pub score: f64,
    #[serde(skip)]
    pub grid: Option<Grid>,
    #[serde(skip)]
    pub positions: Vec<Pos>,
    #[serde(skip)]
    pub goals: Vec<Pos>,
}

/// The failed episodes' states of `run`, scored by the rule above.
pub fn candidates(
    store: &RunStore,
    run: i64,
    after: Option<u32>,
) -> Result<Vec<Candidate>, String> {
    let episodes = store.episodes(run).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    for e in episodes.iter().filter(|e| !e.metrics.success()) {
        let (instance, actions) = store.replay(run, e.episode).map_err(|e| e.to_string())?;
        let at = match instance.goal_changes().first() {
            Some(c) => c.step,
            None => after
                .unwrap_or(instance.max_steps() / 2)
                .min(instance.max_steps().saturating_sub(1)),
        };
        let Some(crate::runs::ReplayState {
            step,
            positions,
            goals,
        }) = crate::runs::replay_states(&instance, &actions, &[at]).pop()
        else {
            continue;
        };
        let grid = instance.grid();
        let mut off_goal = 0;
        let mut distance_left = 0;
        for (p, g) in positions.iter().zip(&goals) {
            if p != g {
                off_goal += 1;
                distance_left += DistanceField::new(grid, *g).get(*p).unwrap_or(0);
            }
        }
        if off_goal == 0 {
            continue;
        }
        let density = grid.density();
        out.push(Candidate {
            episode: e.episode,
            instance: e.instance.clone(),
            step,
            agents: positions.len(),
            off_goal,
            distance_left,
            density,
            score: off_goal as f64 * (1.0 + 2.0 * density) + f64::from(distance_left) / 10.0,
            grid: Some(grid.clone()),
            positions,
            goals,
        });
    }
    Ok(out)
}

/// The simple and the challenging candidate (one only if there is one).
pub fn pick(mut c: Vec<Candidate>) -> Vec<(String, Candidate)> {
    c.sort_by(|a, b| a.score.total_cmp(&b.score).then(a.episode.cmp(&b.episode)));
    let mut out = Vec::new();
    let last = c.pop();
    if let Some(first) = (!c.is_empty()).then(|| c.swap_remove(0)) {
        out.push(("simple".to_string(), first));
    }
    if let Some(l) = last {
        let kind = if out.is_empty() {
            "simple"
        } else {
            "challenging"
        };
        out.push((kind.to_string(), l));
    }
    out
}

fn cell(p: Pos) -> String {
    format!("[{}, {}]", p.row, p.col)
}

/// The worked answer: per robot its distance, free and blocked neighbours and the plan's
/// move; who yields to whom; the conflict check; the JSON line.
pub fn reasoning(grid: &Grid, positions: &[Pos], goals: &[Pos], next: &[Pos]) -> String {
    let mut t = String::new();
    let mut actions = Vec::with_capacity(positions.len());
    for (i, ((&p, &g), &q)) in positions.iter().zip(goals).zip(next).enumerate() {
        let field = DistanceField::new(grid, g);
        let d = field.get(p);
        let action = p.action_to(q).unwrap_or(Action::Wait);
        actions.push(action);
        let _ = write!(t, "Robot {i} is at {}, its goal is {}", cell(p), cell(g));
        if p == g {
            let _ = write!(t, " (on its goal)");
        } else if let Some(d) = d {
            let _ = write!(t, ", {d} steps away");
        }
        t += &surroundings(grid, positions, p);
        let closer = matches!((field.get(q), d), (Some(a), Some(b)) if a < b);
        t += &why_the_move(positions, next, i, action, p == g, closer);
    }
    let _ = writeln!(
        t,
        "Check: no two robots end in the same cell and no two swap cells, so every move succeeds."
    );
    let map: Vec<String> = actions
        .iter()
        .enumerate()
        .map(|(i, a)| format!("\"{i}\": \"{}\"", a.name()))
        .collect();
    let _ = write!(t, "{{\"actions\": {{{}}}}}", map.join(", "));
    t
}

/// ". Free: ...; blocked: ..." for the robot at `p`: each move's cell, and what blocks it.
fn surroundings(grid: &Grid, positions: &[Pos], p: Pos) -> String {
    let (mut free, mut blocked) = (Vec::new(), Vec::new());
    for m in Action::MOVES {
        match grid.step(p, m) {
            Some(c) => match positions.iter().position(|&o| o == c) {
                Some(j) => blocked.push(format!("{} {} (robot {j})", m.name(), cell(c))),
                None => free.push(format!("{} {}", m.name(), cell(c))),
            },
            None => blocked.push(format!("{} (obstacle or edge)", m.name())),
        }
    }
    let mut t = format!(
        ". Free: {}",
        if free.is_empty() {
            "none".into()
        } else {
            free.join(", ")
        }
    );
    if !blocked.is_empty() {
        let _ = write!(t, "; blocked: {}", blocked.join(", "));
    }
    t
}

/// The sentence that ends robot `i`'s line: why the plan moves it as it does.
fn why_the_move(
    positions: &[Pos],
    next: &[Pos],
    i: usize,
    action: Action,
    on_goal: bool,
    closer: bool,
) -> String {
    let q = next[i];
    if action == Action::Wait {
        if on_goal {
            return ". It stays on its goal: wait.\n".into();
        }
        return match nearest_mover(positions, next, i) {
            Some(j) => format!(". It yields to robot {j}, which moves next to it: wait.\n"),
            None => ". Its way is taken for now: wait.\n".into(),
        };
    }
    if closer {
        let leaving = positions
            .iter()
            .position(|&o| o == q)
            .map(|j| format!(" (robot {j} leaves it this turn)"))
            .unwrap_or_default();
        return format!(
            ". It moves {} to {}{leaving}, one step closer.\n",
            action.name(),
            cell(q)
        );
    }
    let why = match nearest_mover(positions, next, i) {
        Some(j) => format!("to let robot {j} pass"),
        None => "to clear the way".into(),
    };
    format!(". It steps aside {} to {} {why}.\n", action.name(), cell(q))
}

/// The robot other than `i` nearest to it that moves this turn.
fn nearest_mover(positions: &[Pos], next: &[Pos], i: usize) -> Option<usize> {
    (0..positions.len())
        .filter(|&j| j != i && positions[j] != next[j])
        .min_by_key(|&j| (positions[j].manhattan(positions[i]), j))
}

/// An example from a candidate: the expert's plan from its state.
pub fn example(
    kind: &str,
    c: &Candidate,
    run: i64,
    prompts: &Prompts,
    expert: &dyn Expert,
    budget_s: f64,
) -> Result<Example, String> {
    let grid = c.grid.as_ref().ok_or("no grid")?;
    let (next, soc) = plan_next(expert, grid, &c.positions, &c.goals, budget_s)
        .map_err(|e| format!("episode {} ({}): {e}", c.episode, c.instance))?;
    let state = State {
        grid,
        positions: &c.positions,
        goals: &c.goals,
        step: c.step,
    };
    Ok(Example {
        kind: kind.to_string(),
        question: prompts.question(&state).map_err(|e| e.to_string())?,
        answer: reasoning(grid, &c.positions, &c.goals, &next),
        source: serde_json::json!({
            "run": run, "episode": c.episode, "instance": c.instance, "step": c.step,
            "off_goal": c.off_goal, "distance_left": c.distance_left, "density": c.density,
            "expert": expert.name(), "plan_soc": soc,
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::llm::parse::parse_answer;

    #[test]
    fn the_reasoning_ends_in_an_answer_that_parses_to_the_plan() {
        let grid = Grid::from_rows(&["...", ".#.", "..."]).unwrap();
        let positions = [Pos::new(0, 0), Pos::new(0, 1), Pos::new(2, 2)];
        let goals = [Pos::new(0, 2), Pos::new(0, 1), Pos::new(2, 2)];
        // Robot 1 steps off its goal to the right so that robot 0 can pass; robot 0
        // waits for it; robot 2 stays on its goal.
        let next = [Pos::new(0, 0), Pos::new(0, 2), Pos::new(2, 2)];
        let text = reasoning(&grid, &positions, &goals, &next);
        let parsed = parse_answer(&text, 3);
        assert_eq!(
            parsed.actions,
            vec![Some(Action::Wait), Some(Action::Right), Some(Action::Wait)]
        );
        assert!(
            text.contains("Robot 0 is at [0, 0], its goal is [0, 2], 2 steps away"),
            "{text}"
        );
        assert!(text.contains("It yields to robot 1"), "{text}");
        assert!(text.contains("It steps aside right to [0, 2]"), "{text}");
        insta::assert_snapshot!(text);
    }
}
