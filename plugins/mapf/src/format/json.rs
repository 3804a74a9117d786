//! dtzoo's JSON files (the contract: book/src/architecture.md): instances, joint actions, solutions.

use super::{FileError, FormatError, read_text, write_text};
use crate::grid::Grid;
use crate::instance::{DEFAULT_MAX_STEPS, GoalChange, Instance, InstanceError};
use crate::pos::{Action, AgentId, Pos};
use crate::solution::Solution;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct InstanceFile {
    #[serde(default)]
    name: Option<String>,
    grid: Vec<String>,
    starts: Vec<[i64; 2]>,
    goals: Vec<[i64; 2]>,
    #[serde(default)]
    max_steps: Option<u32>,
    #[serde(default)]
    goal_changes: Vec<GoalChangeFile>,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct GoalChangeFile {
    step: u32,
    agent: u32,
    goal: [i64; 2],
}

/// Parses instance JSON; `default_name` is used when the file has no `name`.
pub fn parse_instance(text: &str, default_name: &str) -> Result<Instance, FormatError> {
    let file: InstanceFile = serde_json::from_str(text)?;
    let grid = Grid::from_rows(&file.grid)?;
    let starts = to_positions(&grid, "start", &file.starts)?;
    let goals = to_positions(&grid, "goal", &file.goals)?;
    let mut changes = Vec::with_capacity(file.goal_changes.len());
    for c in &file.goal_changes {
        let goal = to_pos(&grid, "changed goal", c.agent as usize, c.goal)?;
        changes.push(GoalChange {
            step: c.step,
            agent: AgentId(c.agent),
            goal,
        });
    }
    let name = file.name.unwrap_or_else(|| default_name.to_string());
    let max_steps = file.max_steps.unwrap_or(DEFAULT_MAX_STEPS);
    Ok(Instance::with_goal_changes(
        name, grid, starts, goals, max_steps, changes,
    )?)
}

fn to_positions(
    grid: &Grid,
    what: &'static str,
    cells: &[[i64; 2]],
) -> Result<Vec<Pos>, InstanceError> {
    cells
        .iter()
        .enumerate()
        .map(|(agent, &rc)| to_pos(grid, what, agent, rc))
        .collect()
}

fn to_pos(
    grid: &Grid,
    what: &'static str,
    agent: usize,
    [row, col]: [i64; 2],
) -> Result<Pos, InstanceError> {
    if !grid.contains_signed(row, col) {
        return Err(InstanceError::OutOfBounds {
            what,
            agent,
            row,
            col,
            width: grid.width(),
            height: grid.height(),
        });
    }
    Ok(Pos::new(row as u16, col as u16))
}

/// Reads an instance JSON file (its name defaults to the file stem).
pub fn read_instance(path: &Path) -> Result<Instance, FileError> {
    let text = read_text(path)?;
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("instance");
    parse_instance(&text, stem).map_err(|e| FileError::new(path, e))
}

/// Instance JSON with one map row a line.
pub fn instance_to_string(instance: &Instance) -> String {
    let rows: Vec<String> = instance
        .grid()
        .to_rows()
        .into_iter()
        .map(|r| format!("    {}", json_string(&r)))
        .collect();
    let mut out = String::from("{\n");
    out += &format!("  \"name\": {},\n", json_string(instance.name()));
    out += &format!("  \"grid\": [\n{}\n  ],\n", rows.join(",\n"));
    out += &format!("  \"starts\": {},\n", positions_json(instance.starts()));
    out += &format!("  \"goals\": {},\n", positions_json(instance.goals()));
    if !instance.goal_changes().is_empty() {
        let changes: Vec<GoalChangeFile> = instance
            .goal_changes()
            .iter()
            .map(|c| GoalChangeFile {
                step: c.step,
                agent: c.agent.0,
                goal: [i64::from(c.goal.row), i64::from(c.goal.col)],
            })
            .collect();
        out += &format!(
            "  \"goal_changes\": {},\n",
            serde_json::to_string(&changes).expect("plain data serialises")
        );
    }
    out += &format!("  \"max_steps\": {}\n}}\n", instance.max_steps());
    out
}

pub fn write_instance(path: &Path, instance: &Instance) -> Result<(), FileError> {
    write_text(path, &instance_to_string(instance))
}

fn json_string(s: &str) -> String {
    serde_json::to_string(s).expect("strings serialise")
}

/// `[[r,c], ...]` on one line.
pub fn positions_json(cells: &[Pos]) -> String {
    let items: Vec<String> = cells
        .iter()
        .map(|p| format!("[{},{}]", p.row, p.col))
        .collect();
    format!("[{}]", items.join(","))
}

/// Serde form of a position list, for documents that embed positions.
pub fn positions_value(cells: &[Pos]) -> serde_json::Value {
    serde_json::Value::Array(
        cells
            .iter()
            .map(|p| serde_json::json!([p.row, p.col]))
            .collect(),
    )
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ActionsFile {
    actions: Vec<Vec<ActionValue>>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum ActionValue {
    Index(i64),
    Name(String),
}

/// Parses `{"actions": [[a0, a1, ...], ...]}` for `agents` agents; an action is its
/// number 0..4 or its name (wait, up, down, left, right).
pub fn parse_actions(text: &str, agents: usize) -> Result<Vec<Vec<Action>>, FormatError> {
    let file: ActionsFile = serde_json::from_str(text)?;
    let mut joint = Vec::with_capacity(file.actions.len());
    for (t, step) in file.actions.iter().enumerate() {
        if step.len() != agents {
            return Err(FormatError::bad(
                format_args!("actions[{t}]"),
                format_args!("{} actions for {agents} agents", step.len()),
            ));
        }
        let mut row = Vec::with_capacity(agents);
        for (i, value) in step.iter().enumerate() {
            let action = match value {
                ActionValue::Index(k) => u8::try_from(*k).ok().and_then(Action::from_index),
                ActionValue::Name(name) => Action::from_name(name),
            };
            let action = action.ok_or_else(|| {
                let shown = match value {
                    ActionValue::Index(k) => k.to_string(),
                    ActionValue::Name(n) => format!("{n:?}"),
                };
                FormatError::bad(
                    format_args!("actions[{t}][{i}]"),
                    format_args!("{shown} is not an action (0..4: wait, up, down, left, right)"),
                )
            })?;
            row.push(action);
        }
        joint.push(row);
    }
    Ok(joint)
}

pub fn read_actions(path: &Path, agents: usize) -> Result<Vec<Vec<Action>>, FileError> {
    let text = read_text(path)?;
    parse_actions(&text, agents).map_err(|e| FileError::new(path, e))
}

/// `{"actions": [[...], ...]}` with one joint action a line.
pub fn actions_to_string(actions: &[Vec<Action>]) -> String {
    let rows: Vec<String> = actions
        .iter()
        .map(|step| {
            let a: Vec<String> = step.iter().map(|a| a.index().to_string()).collect();
            format!("  [{}]", a.join(","))
        })
        .collect();
    format!("{{\"actions\": [\n{}\n]}}\n", rows.join(",\n"))
}

#[derive(Debug, Deserialize, Serialize)]
struct SolutionFile {
    #[serde(default)]
    expert: String,
    paths: Vec<Vec<[i64; 2]>>,
    soc: u64,
    makespan: u64,
    #[serde(default)]
    runtime_ms: f64,
    #[serde(default)]
    work: u64,
    #[serde(default)]
    stopped_by_time: bool,
}

pub fn parse_solution(text: &str) -> Result<Solution, FormatError> {
    let file: SolutionFile = serde_json::from_str(text)?;
    let mut paths = Vec::with_capacity(file.paths.len());
    for (i, path) in file.paths.iter().enumerate() {
        let mut cells = Vec::with_capacity(path.len());
        for (t, &[r, c]) in path.iter().enumerate() {
            let (Ok(row), Ok(col)) = (u16::try_from(r), u16::try_from(c)) else {
                return Err(FormatError::bad(
                    format_args!("paths[{i}][{t}]"),
                    format_args!("[{r}, {c}] is not a cell"),
                ));
            };
            cells.push(Pos::new(row, col));
        }
        paths.push(cells);
    }
    Ok(Solution {
        expert: file.expert,
        paths,
        soc: file.soc,
        makespan: file.makespan,
        runtime_ms: file.runtime_ms,
        work: file.work,
        stopped_by_time: file.stopped_by_time,
    })
}

pub fn read_solution(path: &Path) -> Result<Solution, FileError> {
    let text = read_text(path)?;
    parse_solution(&text).map_err(|e| FileError::new(path, e))
}

/// The solution as a JSON value (the contract's Solution JSON).
pub fn solution_value(solution: &Solution) -> serde_json::Value {
    serde_json::json!({
        "expert": solution.expert,
        "paths": solution.paths.iter().map(|p| positions_value(p)).collect::<Vec<_>>(),
        "soc": solution.soc,
        "makespan": solution.makespan,
        "runtime_ms": solution.runtime_ms,
        "work": solution.work,
        "stopped_by_time": solution.stopped_by_time,
    })
}

pub fn write_solution(path: &Path, solution: &Solution) -> Result<(), FileError> {
    write_text(path, &(solution_value(solution).to_string() + "\n"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const INSTANCE: &str = r#"{"name": "t", "grid": ["...", ".#.", "..."], "starts": [[0,0],[2,2]], "goals": [[2,2],[0,0]], "max_steps": 16}"#;

    #[test]
    fn instance_round_trips() {
        let inst = parse_instance(INSTANCE, "x").unwrap();
        assert_eq!(inst.name(), "t");
        assert_eq!(inst.starts(), &[Pos::new(0, 0), Pos::new(2, 2)]);
        let again = parse_instance(&instance_to_string(&inst), "y").unwrap();
        assert_eq!(again, inst);
    }

    #[test]
    fn goal_changes_round_trip() {
        let text = INSTANCE.replace(
            "\"max_steps\": 16",
            "\"max_steps\": 16, \"goal_changes\": [{\"step\": 3, \"agent\": 1, \"goal\": [1, 0]}]",
        );
        let inst = parse_instance(&text, "x").unwrap();
        assert_eq!(inst.goal_changes().len(), 1);
        assert_eq!(
            parse_instance(&instance_to_string(&inst), "y").unwrap(),
            inst
        );
    }

    #[test]
    fn bad_instances_say_why() {
        let err = |text: &str| parse_instance(text, "x").unwrap_err().to_string();
        assert!(err(&INSTANCE.replace(".#.", ".#")).contains("ragged"));
        assert!(
            err(&INSTANCE.replace("[[0,0],[2,2]], \"goals\"", "[[1,1],[2,2]], \"goals\""))
                .contains("obstacle")
        );
        assert!(
            err(&INSTANCE.replace("[[0,0],[2,2]], \"goals\"", "[[0,0],[0,0]], \"goals\""))
                .contains("same start")
        );
        assert!(err(&INSTANCE.replace("[[2,2],[0,0]]", "[[2,2],[-1,0]]")).contains("outside"));
        assert!(err(&INSTANCE[..40]).contains("not valid JSON"));
        assert!(err(&INSTANCE.replace("\"max_steps\"", "\"max_step\"")).contains("unknown field"));
    }

    #[test]
    fn actions_by_number_or_name() {
        let acts = parse_actions(r#"{"actions": [[0, 4], ["up", "LEFT"]]}"#, 2).unwrap();
        assert_eq!(
            acts,
            vec![
                vec![Action::Wait, Action::Right],
                vec![Action::Up, Action::Left]
            ]
        );
        assert_eq!(parse_actions(&actions_to_string(&acts), 2).unwrap(), acts);
        let e = parse_actions(r#"{"actions": [[0, 5]]}"#, 2)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("actions[0][1]") && e.contains("5 is not an action"),
            "{e}"
        );
        let e = parse_actions(r#"{"actions": [[0]]}"#, 2)
            .unwrap_err()
            .to_string();
        assert!(e.contains("1 actions for 2 agents"), "{e}");
    }

    #[test]
    fn solution_round_trips() {
        let s = Solution::from_paths(
            "x",
            vec![vec![Pos::new(0, 0), Pos::new(0, 1)]],
            &[Pos::new(0, 1)],
            1.5,
        );
        let again = parse_solution(&solution_value(&s).to_string()).unwrap();
        assert_eq!(again, s);
    }
}
