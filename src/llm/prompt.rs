//! Prompts from the templates of `prompts/` (minijinja): a system message, then one user
//! message of problem, environment, constraints, task, the in-context examples and the
//! query. A template missing from the folder falls back to the built-in copy.

use dtzoo_mapf::{Grid, Pos};
use minijinja::{Environment, context};
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// The template names, in the order of the user message (system is separate).
pub const PARTS: [&str; 7] = [
    "system",
    "problem",
    "environment",
    "constraints",
    "task",
    "example",
    "query",
];

const BUILT_IN: [(&str, &str); 7] = [
    ("system", include_str!("../../prompts/system.txt")),
    ("problem", include_str!("../../prompts/problem.txt")),
    ("environment", include_str!("../../prompts/environment.txt")),
    ("constraints", include_str!("../../prompts/constraints.txt")),
    ("task", include_str!("../../prompts/task.txt")),
    ("example", include_str!("../../prompts/example.txt")),
    ("query", include_str!("../../prompts/query.txt")),
];

#[derive(Debug, Error)]
pub enum PromptError {
    #[error("{path}: {problem}")]
    File { path: String, problem: String },
    #[error("template {name}: {problem}")]
    Template { name: String, problem: String },
}

/// A mined in-context example (`prompts/examples/*.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Example {
    /// `simple` or `challenging`.
    pub kind: String,
    pub question: String,
    pub answer: String,
    /// Where it was mined from (run, episode, instance), for people.
    #[serde(default)]
    pub source: serde_json::Value,
}

/// One state to ask about.
#[derive(Debug, Clone, Copy)]
pub struct State<'a> {
    pub grid: &'a Grid,
    pub positions: &'a [Pos],
    pub goals: &'a [Pos],
    pub step: u32,
}

/// Chat messages: (role, content).
pub type Messages = Vec<(String, String)>;

pub struct Prompts {
    env: Environment<'static>,
    examples: Vec<Example>,
}

impl Prompts {
    /// Templates from `dir` (each file optional), examples from `dir/examples/*.json`.
    pub fn load(dir: &Path) -> Result<Prompts, PromptError> {
        let mut env = Environment::new();
        for (name, text) in BUILT_IN {
            let path = dir.join(format!("{name}.txt"));
            let source = if path.is_file() {
                std::fs::read_to_string(&path).map_err(|e| PromptError::File {
                    path: path.display().to_string(),
                    problem: e.to_string(),
                })?
            } else {
                text.to_string()
            };
            env.add_template_owned(name.to_string(), source)
                .map_err(|e| PromptError::Template {
                    name: name.into(),
                    problem: e.to_string(),
                })?;
        }
        // The folder's examples, else those that ship with dtzoo.
        let ex_dir = dir.join("examples");
        let mut texts: Vec<(String, String)> = Vec::new();
        if ex_dir.is_dir() {
            let file_error = |path: &Path, e: std::io::Error| PromptError::File {
                path: path.display().to_string(),
                problem: e.to_string(),
            };
            let mut files: Vec<_> = std::fs::read_dir(&ex_dir)
                .map_err(|e| file_error(&ex_dir, e))?
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "json"))
                .collect();
            files.sort();
            for f in files {
                let text = std::fs::read_to_string(&f).map_err(|e| file_error(&f, e))?;
                texts.push((f.display().to_string(), text));
            }
        } else {
            let shipped = crate::shipped::files_under("prompts/examples");
            for (path, bytes) in shipped.filter(|(p, _)| p.ends_with(".json")) {
                let text = String::from_utf8_lossy(bytes).into_owned();
                texts.push((format!("(shipped) {path}"), text));
            }
        }
        let examples = texts
            .into_iter()
            .map(|(path, text)| {
                serde_json::from_str(&text).map_err(|e| PromptError::File {
                    path,
                    problem: format!("not an example ({{kind, question, answer}}): {e}"),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Prompts { env, examples })
    }

    pub fn examples(&self) -> &[Example] {
        &self.examples
    }

    fn render(&self, name: &str, ctx: minijinja::Value) -> Result<String, PromptError> {
        self.env
            .get_template(name)
            .and_then(|t| t.render(ctx))
            .map(|s| s.trim_end().to_string())
            .map_err(|e| PromptError::Template {
                name: name.into(),
                problem: e.to_string(),
            })
    }

    /// The template context of a state.
    fn context(s: &State<'_>) -> minijinja::Value {
        let obstacles: Vec<String> = (0..s.grid.cells())
            .map(|i| s.grid.pos(i))
            .filter(|&p| s.grid.is_blocked(p))
            .map(|p| format!("[{}, {}]", p.row, p.col))
            .collect();
        let robots: Vec<minijinja::Value> = s
            .positions
            .iter()
            .zip(s.goals)
            .enumerate()
            .map(|(i, (p, g))| {
                context! {
                    id => i, pos => [p.row, p.col], goal => [g.row, g.col], on_goal => p == g,
                }
            })
            .collect();
        context! {
            agents => s.positions.len(), width => s.grid.width(), height => s.grid.height(),
            obstacles => obstacles, robots => robots, step => s.step,
        }
    }

    /// A state as an example's question: problem, environment, query.
    pub fn question(&self, s: &State<'_>) -> Result<String, PromptError> {
        let ctx = Self::context(s);
        Ok([
            self.render("problem", ctx.clone())?,
            self.render("environment", ctx.clone())?,
            self.render("query", ctx)?,
        ]
        .join("\n\n"))
    }

    /// The whole conversation for a state (the contract's order): the system message, then
    /// problem, environment, constraints, task, the examples, the query.
    pub fn messages(&self, s: &State<'_>) -> Result<Messages, PromptError> {
        let ctx = Self::context(s);
        let mut user = vec![
            self.render("problem", ctx.clone())?,
            self.render("environment", ctx.clone())?,
            self.render("constraints", ctx.clone())?,
            self.render("task", ctx.clone())?,
        ];
        for e in &self.examples {
            user.push(self.render(
                "example",
                context! { kind => e.kind, question => e.question, answer => e.answer },
            )?);
        }
        user.push(self.render("query", ctx.clone())?);
        Ok(vec![
            ("system".into(), self.render("system", ctx)?),
            ("user".into(), user.join("\n\n")),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rendered_prompt_is_what_the_templates_say() {
        let grid = Grid::from_rows(&["..#.", "....", ".#.."]).unwrap();
        let prompts = Prompts::load(Path::new("prompts")).unwrap();
        let positions = [Pos::new(0, 0), Pos::new(2, 3)];
        let goals = [Pos::new(2, 0), Pos::new(2, 3)];
        let state = State {
            grid: &grid,
            positions: &positions,
            goals: &goals,
            step: 12,
        };
        let mut p = Prompts {
            env: prompts.env,
            examples: Vec::new(),
        };
        p.examples.push(Example {
            kind: "simple".into(),
            question: "Q?".into(),
            answer: "A.\n{\"actions\": {\"0\": \"wait\"}}".into(),
            source: serde_json::Value::Null,
        });
        let messages = p.messages(&state).unwrap();
        let text: String = messages
            .iter()
            .map(|(role, content)| format!("[{role}]\n{content}\n"))
            .collect();
        insta::assert_snapshot!(text);
    }
}
