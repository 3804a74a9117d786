//! Collection recipes (`datasets/*.toml`): what instances to make and solve.
//!
//! ```toml
//! name = "tiny"
//! kind = "random"            # random | maze | folder | pogema | movingai
//! sizes = [8, 10]            # square maps; or width = 30, height = 20 (lists zip)
//! densities = [0.1, 0.2]
//! agents = [2, 4]
//! maps_per_combo = 4
//! seed = 1
//! # optional: max_steps, obs_size, context, time_limit, work_limit, trim_after_arrival,
//! #           max_agent_share, path (folder or maps.yaml, relative to the recipe)
//! ```
//!
//! `movingai` reads a folder of MovingAI `.map` and `.scen` files (`path`): for each
//! scenario (the first `maps_per_combo` of each map) and each count of `agents`, the
//! scenario's first N agents, by the benchmark's protocol.
//!
//! ```toml
//! ```

use dtzoo_mapf::format::scenarios::{Scenario, read_scenarios};
use dtzoo_mapf::format::{json, pogema};
use dtzoo_mapf::generate::{self, GenSpec, MapKind};
use dtzoo_mapf::hash::FastHasher;
use dtzoo_mapf::{Budget, Grid, Instance};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::hash::Hasher;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum RecipeError {
    #[error("{}: {problem}", path.display())]
    Bad { path: PathBuf, problem: String },
}

/// The plan holds every instance in memory: a recipe past what one store holds (the
/// product of `factors`) is refused here rather than by the allocator.
fn check_count(path: &Path, factors: &[usize]) -> Result<(), RecipeError> {
    let count = factors.iter().try_fold(1usize, |n, &k| n.checked_mul(k));
    match count {
        Some(n) if n <= MAX_INSTANCES => Ok(()),
        _ => Err(bad(
            path,
            format!(
                "sizes x densities x agents x maps_per_combo makes more than {MAX_INSTANCES} \
                 instances, what one store holds: split it into several recipes"
            ),
        )),
    }
}

fn bad(path: &Path, problem: impl Into<String>) -> RecipeError {
    RecipeError::Bad {
        path: path.to_path_buf(),
        problem: problem.into(),
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Random,
    Maze,
    /// A folder of instance JSON files (`path`).
    Folder,
    /// The maps of a POGEMA `maps.yaml` (`path`), with agents placed by dtzoo.
    Pogema,
    /// MovingAI maps and scenarios (`path`, a folder): each scenario's first N agents.
    Movingai,
}

/// One or several numbers: `width = 30` or `width = [30, 40]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum OneOrMany {
    One(u16),
    Many(Vec<u16>),
}

impl OneOrMany {
    fn list(&self) -> Vec<u16> {
        match self {
            OneOrMany::One(v) => vec![*v],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RecipeFile {
    name: String,
    kind: Kind,
    #[serde(default)]
    sizes: Option<Vec<u16>>,
    #[serde(default)]
    width: Option<OneOrMany>,
    #[serde(default)]
    height: Option<OneOrMany>,
    #[serde(default)]
    densities: Option<Vec<f64>>,
    #[serde(default)]
    agents: Option<Vec<usize>>,
    #[serde(default)]
    maps_per_combo: Option<usize>,
    seed: u64,
    #[serde(default)]
    max_steps: Option<u32>,
    #[serde(default)]
    obs_size: Option<usize>,
    #[serde(default)]
    context: Option<usize>,
    #[serde(default)]
    time_limit: Option<f64>,
    #[serde(default)]
    work_limit: Option<u64>,
    #[serde(default)]
    trim_after_arrival: Option<bool>,
    #[serde(default)]
    max_agent_share: Option<f64>,
    #[serde(default)]
    path: Option<PathBuf>,
}

/// A recipe's sizes and limits, checked (defaults filled in).
struct Limits {
    obs_size: usize,
    context: usize,
    max_steps: u32,
    time_limit: f64,
    max_agent_share: f64,
}

impl RecipeFile {
    fn is_generated(&self) -> bool {
        matches!(self.kind, Kind::Random | Kind::Maze)
    }

    /// The map shapes: `sizes` (square) or `width` and `height` zipped; none for the
    /// kinds that read their maps.
    fn shapes(&self, path: &Path) -> Result<Vec<(u16, u16)>, RecipeError> {
        let shapes: Vec<(u16, u16)> = match (&self.sizes, &self.width, &self.height) {
            (Some(sizes), None, None) => sizes.iter().map(|&s| (s, s)).collect(),
            (None, Some(w), Some(h)) => {
                let (w, h) = (w.list(), h.list());
                if w.len() != h.len() {
                    return Err(bad(
                        path,
                        format!("width has {} values, height {}", w.len(), h.len()),
                    ));
                }
                w.into_iter().zip(h).collect()
            }
            (None, None, None) if !self.is_generated() => Vec::new(),
            (None, None, None) => return Err(bad(path, "give `sizes`, or `width` and `height`")),
            _ => {
                return Err(bad(
                    path,
                    "give either `sizes` or `width` and `height`, not both",
                ));
            }
        };
        if shapes.iter().any(|&(w, h)| w == 0 || h == 0) {
            return Err(bad(path, "a map side must be at least 1"));
        }
        Ok(shapes)
    }

    /// The agent counts and the maps per combination (every map of a folder when
    /// not given).
    fn counts(&self, path: &Path) -> Result<(Vec<usize>, usize), RecipeError> {
        let agents = match (&self.agents, self.kind) {
            (Some(a), _) => a.clone(),
            (None, Kind::Folder) => Vec::new(),
            (None, _) => return Err(bad(path, "give `agents`, a list of agent counts")),
        };
        if agents.contains(&0) {
            return Err(bad(path, "an agent count must be at least 1"));
        }
        let maps_per_combo = match (self.maps_per_combo, self.kind) {
            (Some(0), _) => return Err(bad(path, "maps_per_combo must be at least 1")),
            (Some(m), _) => m,
            (None, Kind::Random | Kind::Maze) => return Err(bad(path, "give `maps_per_combo`")),
            (None, _) => usize::MAX,
        };
        Ok((agents, maps_per_combo))
    }

    fn limits(&self, path: &Path) -> Result<Limits, RecipeError> {
        let obs_size = self.obs_size.unwrap_or(crate::env::DEFAULT_SIZE);
        if obs_size == 0 || obs_size > crate::env::MAX_SIZE {
            return Err(bad(
                path,
                format!("obs_size {obs_size} is not in 1..={}", crate::env::MAX_SIZE),
            ));
        }
        let context = self.context.unwrap_or(DEFAULT_CONTEXT);
        if context == 0 {
            return Err(bad(path, "context must be at least 1"));
        }
        let max_steps = self.max_steps.unwrap_or(DEFAULT_MAX_STEPS);
        if max_steps == 0 {
            return Err(bad(path, "max_steps must be at least 1"));
        }
        let time_limit = self.time_limit.unwrap_or(DEFAULT_TIME_LIMIT);
        if !(time_limit > 0.0 && time_limit.is_finite()) {
            return Err(bad(
                path,
                format!("time_limit {time_limit} must be a positive number of seconds"),
            ));
        }
        if self.work_limit == Some(0) {
            return Err(bad(path, "work_limit must be at least 1"));
        }
        let max_agent_share = self.max_agent_share.unwrap_or(DEFAULT_AGENT_SHARE);
        if !(max_agent_share > 0.0 && max_agent_share <= 1.0) {
            return Err(bad(
                path,
                format!("max_agent_share {max_agent_share} is not in (0, 1]"),
            ));
        }
        Ok(Limits {
            obs_size,
            context,
            max_steps,
            time_limit,
            max_agent_share,
        })
    }

    /// `path`, against the recipe's folder; only the kinds that read maps have one.
    fn resolved_path(&self, path: &Path) -> Result<Option<PathBuf>, RecipeError> {
        let resolved = self
            .path
            .as_ref()
            .map(|p| path.parent().unwrap_or(Path::new(".")).join(p));
        match (self.kind, &resolved) {
            (Kind::Folder | Kind::Pogema | Kind::Movingai, None) => {
                Err(bad(path, "this kind needs `path`"))
            }
            (Kind::Random | Kind::Maze, Some(_)) => Err(bad(
                path,
                "`path` is for the folder, pogema and movingai kinds",
            )),
            _ => Ok(resolved),
        }
    }
}

/// A checked recipe.
#[derive(Debug, Clone)]
pub struct Recipe {
    pub name: String,
    pub kind: Kind,
    pub shapes: Vec<(u16, u16)>,
    pub densities: Vec<f64>,
    pub agents: Vec<usize>,
    pub maps_per_combo: usize,
    pub seed: u64,
    pub max_steps: u32,
    pub obs_size: usize,
    pub context: usize,
    /// Seconds per instance: the budget, or with `work_limit` its safety net.
    pub time_limit: f64,
    /// Budget checks per instance (see [`dtzoo_mapf::Budget`]): the same store on any
    /// machine.
    pub work_limit: Option<u64>,
    pub trim_after_arrival: bool,
    /// Combinations with more agents than this share of the expected free cells are
    /// skipped.
    pub max_agent_share: f64,
    /// The folder or maps file, resolved against the recipe's folder.
    pub path: Option<PathBuf>,
    /// The recipe's text, kept in the store so that a resume can check it.
    pub text: String,
}

pub const DEFAULT_MAX_STEPS: u32 = 256;
pub const DEFAULT_CONTEXT: usize = 50;
pub const DEFAULT_TIME_LIMIT: f64 = 1.0;
pub const DEFAULT_AGENT_SHARE: f64 = 1.0 / 3.0;
/// The most instances a generated recipe may make (its plan is held in memory).
pub const MAX_INSTANCES: usize = 10_000_000;

impl Recipe {
    pub fn read(path: &Path) -> Result<Recipe, RecipeError> {
        let text = std::fs::read_to_string(path).map_err(|e| bad(path, e.to_string()))?;
        Recipe::parse(&text, path)
    }

    /// Parses and checks a recipe; `path` names it in errors and anchors `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Recipe, RecipeError> {
        let f: RecipeFile =
            toml::from_str(text).map_err(|e| bad(path, crate::toml_error::describe(text, &e)))?;
        let shapes = f.shapes(path)?;
        let densities = f.densities.clone().unwrap_or_else(|| vec![0.0]);
        if let Some(d) = densities.iter().find(|d| !(0.0..1.0).contains(*d)) {
            return Err(bad(path, format!("density {d} is not in 0..1")));
        }
        let (agents, maps_per_combo) = f.counts(path)?;
        if f.is_generated() {
            check_count(
                path,
                &[shapes.len(), densities.len(), agents.len(), maps_per_combo],
            )?;
        }
        let limits = f.limits(path)?;
        let resolved = f.resolved_path(path)?;
        if f.name.trim().is_empty() {
            return Err(bad(path, "name must not be empty"));
        }
        Ok(Recipe {
            name: f.name,
            kind: f.kind,
            shapes,
            densities,
            agents,
            maps_per_combo,
            seed: f.seed,
            max_steps: limits.max_steps,
            obs_size: limits.obs_size,
            context: limits.context,
            time_limit: limits.time_limit,
            work_limit: f.work_limit,
            trim_after_arrival: f.trim_after_arrival.unwrap_or(false),
            max_agent_share: limits.max_agent_share,
            path: resolved,
            text: text.to_string(),
        })
    }

    /// The budget of one solve: the recipe's limits, each replaced by its override.
    pub fn budget(&self, time_limit: Option<f64>, work_limit: Option<u64>) -> Budget {
        Budget {
            work_limit: work_limit.or(self.work_limit),
            ..Budget::seconds(time_limit.unwrap_or(self.time_limit))
        }
    }

    /// Every instance of the recipe, in a fixed order, and notes on what was skipped.
    pub fn plan(&self) -> Result<Plan, RecipeError> {
        let mut plan = Plan::default();
        match self.kind {
            Kind::Random | Kind::Maze => self.plan_generated(&mut plan),
            Kind::Folder => self.plan_folder(&mut plan)?,
            Kind::Pogema => self.plan_pogema(&mut plan)?,
            Kind::Movingai => self.plan_movingai(&mut plan)?,
        }
        Ok(plan)
    }

    /// Every shape × density × agent count × map index, less the crowded combinations.
    fn plan_generated(&self, plan: &mut Plan) {
        let kind = match self.kind {
            Kind::Maze => MapKind::Maze,
            _ => MapKind::Random,
        };
        for &(w, h) in &self.shapes {
            for &d in &self.densities {
                for &n in &self.agents {
                    let free = f64::from(w) * f64::from(h) * (1.0 - d);
                    if n as f64 > self.max_agent_share * free {
                        plan.skipped.push(format!(
                            "{w}x{h} at density {d} with {n} agents: more than {:.0} % of the ~{free:.0} free cells",
                            100.0 * self.max_agent_share
                        ));
                        continue;
                    }
                    for m in 0..self.maps_per_combo {
                        let key = format!("{}/{w}x{h}/d{d}/a{n}/{m}", self.kind_name());
                        let source = Source::Generated {
                            kind,
                            width: w,
                            height: h,
                            density: d,
                            agents: n,
                        };
                        plan.specs.push(self.spec(key, source));
                    }
                }
            }
        }
    }

    /// The folder's instance files, sorted, at most `maps_per_combo` of them.
    fn plan_folder(&self, plan: &mut Plan) -> Result<(), RecipeError> {
        let dir = self.path.as_ref().expect("checked in parse");
        let entries = std::fs::read_dir(dir).map_err(|e| bad(dir, e.to_string()))?;
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "json"))
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(bad(dir, "no instance files (*.json)"));
        }
        for file in files.into_iter().take(self.maps_per_combo) {
            let name = file
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or("?")
                .to_string();
            let key = format!("file/{name}");
            plan.specs.push(self.spec(key, Source::File(file)));
        }
        Ok(())
    }

    /// Each of POGEMA's maps (at most `maps_per_combo`) at each agent count.
    fn plan_pogema(&self, plan: &mut Plan) -> Result<(), RecipeError> {
        let file = self.path.as_ref().expect("checked in parse");
        let maps = pogema::read_maps(file).map_err(|e| bad(file, e.error.to_string()))?;
        for map in maps.into_iter().take(self.maps_per_combo) {
            for &n in &self.agents {
                let key = format!("pogema/{}/a{n}", map.name);
                let source = Source::Map {
                    name: map.name.clone(),
                    grid: map.grid.clone(),
                    agents: n,
                };
                plan.specs.push(self.spec(key, source));
            }
        }
        Ok(())
    }

    /// Each MovingAI scenario (at most `maps_per_combo` a map) at each agent count.
    fn plan_movingai(&self, plan: &mut Plan) -> Result<(), RecipeError> {
        let dir = self.path.as_ref().expect("checked in parse");
        let scenarios = read_scenarios(dir).map_err(|e| bad(&e.path, e.error.to_string()))?;
        if scenarios.is_empty() {
            return Err(bad(dir, "no MovingAI scenarios (*.scen)"));
        }
        let mut per_map: BTreeMap<&Path, usize> = BTreeMap::new();
        for s in &scenarios {
            let taken = per_map.entry(&s.map).or_default();
            *taken += 1;
            if *taken > self.maps_per_combo {
                continue;
            }
            let scenario = Arc::new(s.clone());
            for &n in &self.agents {
                let key = format!("movingai/{}/a{n}", s.name);
                let source = Source::Scenario {
                    scenario: Arc::clone(&scenario),
                    agents: n,
                };
                plan.specs.push(self.spec(key, source));
            }
        }
        Ok(())
    }

    fn kind_name(&self) -> &'static str {
        match self.kind {
            Kind::Random => "random",
            Kind::Maze => "maze",
            Kind::Folder => "folder",
            Kind::Pogema => "pogema",
            Kind::Movingai => "movingai",
        }
    }

    /// The instance `key` made from `source`, with its seed.
    fn spec(&self, key: String, source: Source) -> InstanceSpec {
        InstanceSpec {
            seed: self.seed_of(&key),
            key,
            source,
        }
    }

    /// A seed per instance from the recipe's seed and the instance's key.
    fn seed_of(&self, key: &str) -> u64 {
        let mut h = FastHasher::default();
        h.write_u64(self.seed);
        h.write(key.as_bytes());
        h.finish()
    }
}

/// The instances of a recipe.
#[derive(Debug, Default)]
pub struct Plan {
    pub specs: Vec<InstanceSpec>,
    /// Combinations left out, with why.
    pub skipped: Vec<String>,
}

/// How to make one instance.
#[derive(Debug, Clone)]
pub struct InstanceSpec {
    /// Stable across runs: what a resume looks up.
    pub key: String,
    pub seed: u64,
    pub source: Source,
}

#[derive(Debug, Clone)]
pub enum Source {
    Generated {
        kind: MapKind,
        width: u16,
        height: u16,
        density: f64,
        agents: usize,
    },
    File(PathBuf),
    Map {
        name: String,
        grid: Grid,
        agents: usize,
    },
    /// The first `agents` agents of a MovingAI scenario.
    Scenario {
        scenario: Arc<Scenario>,
        agents: usize,
    },
}

impl InstanceSpec {
    /// The instance, or why it cannot be made (the agents do not fit, a bad file).
    pub fn make(&self, max_steps: u32) -> Result<Instance, String> {
        match &self.source {
            Source::Generated {
                kind,
                width,
                height,
                density,
                agents,
            } => {
                let spec = GenSpec {
                    kind: *kind,
                    width: *width,
                    height: *height,
                    density: *density,
                    agents: *agents,
                    seed: self.seed,
                    max_steps,
                };
                generate::instance(&spec, self.key.clone()).map_err(|e| e.to_string())
            }
            Source::File(path) => json::read_instance(path).map_err(|e| e.to_string()),
            Source::Map { name, grid, agents } => {
                let mut rng = generate::rng(self.seed, 1);
                let (starts, goals) =
                    generate::place_agents(grid, *agents, &mut rng).map_err(|e| e.to_string())?;
                Instance::new(
                    format!("{name}-a{agents}"),
                    grid.clone(),
                    starts,
                    goals,
                    max_steps,
                )
                .map_err(|e| e.to_string())
            }
            Source::Scenario { scenario, agents } => match scenario.instance(*agents, max_steps) {
                Ok(Some(instance)) => Ok(instance),
                Ok(None) => Err(format!(
                    "{}: {} agent lines, {agents} asked",
                    scenario.path.display(),
                    scenario.entries.len()
                )),
                Err(e) => Err(e.to_string()),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Recipe, String> {
        Recipe::parse(text, Path::new("datasets/t.toml")).map_err(|e| e.to_string())
    }

    const TINY: &str = "name = \"t\"\nkind = \"random\"\nsizes = [8, 10]\ndensities = [0.0, 0.2]\nagents = [2, 30]\nmaps_per_combo = 3\nseed = 5\n";

    #[test]
    fn plans_every_combination_but_the_crowded_ones() {
        let r = parse(TINY).unwrap();
        let plan = r.plan().unwrap();
        // 30 agents fit only on 10x10 without obstacles (100 / 3 = 33).
        assert_eq!(plan.specs.len(), (4 + 1) * 3);
        assert_eq!(plan.skipped.len(), 3);
        let keys: std::collections::HashSet<&str> =
            plan.specs.iter().map(|s| s.key.as_str()).collect();
        assert_eq!(keys.len(), plan.specs.len(), "keys are unique");
        let again = parse(TINY).unwrap().plan().unwrap();
        assert_eq!(
            again.specs.iter().map(|s| s.seed).collect::<Vec<_>>(),
            plan.specs.iter().map(|s| s.seed).collect::<Vec<_>>()
        );
        assert!(plan.specs[0].make(64).is_ok());
    }

    /// The recipes under datasets/ that the book and the zoo's cards name: each reads,
    /// plans every combination it lists, and makes its first instance.
    #[test]
    fn shipped_recipes_plan() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets");
        let mut names = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let recipe = Recipe::read(&path).unwrap();
                let plan = recipe.plan().unwrap();
                assert!(!plan.specs.is_empty(), "{}", path.display());
                assert!(
                    plan.specs[0].make(recipe.max_steps).is_ok(),
                    "{}",
                    path.display()
                );
                names.push(recipe.name.clone());
            }
        }
        names.sort();
        assert_eq!(
            names,
            [
                "crowds",
                "gpt-mazes",
                "gpt-random",
                "mazes",
                "paper",
                "small",
                "tiny"
            ]
        );
        // MAPF-GPT's regime: nine maze instances to one random, 16 to 32 agents.
        let gpt = |name: &str| Recipe::read(&dir.join(name)).unwrap().plan().unwrap();
        assert_eq!(gpt("gpt-mazes.toml").specs.len(), 18_000);
        assert_eq!(gpt("gpt-random.toml").specs.len(), 1_998);
        let mazes = Recipe::read(&dir.join("mazes.toml"))
            .unwrap()
            .plan()
            .unwrap();
        assert_eq!(mazes.specs.len(), 3 * 5 * 96);
        assert!(mazes.skipped.is_empty());
        let maze = mazes.specs[0].make(128).unwrap();
        let share = maze.grid().density();
        assert!((0.25..=0.32).contains(&share), "a maze's walls: {share}");
    }

    #[test]
    fn rejects_unknown_keys_and_impossible_values() {
        let e = |extra: &str| parse(&format!("{TINY}{extra}")).unwrap_err();
        assert!(
            e("colour = \"red\"\n").contains("unknown field"),
            "{}",
            e("colour = 1\n")
        );
        assert!(
            parse(&TINY.replace("[0.0, 0.2]", "[1.5]"))
                .unwrap_err()
                .contains("density 1.5")
        );
        assert!(
            parse(&TINY.replace("[2, 30]", "[0]"))
                .unwrap_err()
                .contains("at least 1")
        );
        assert!(
            parse(&TINY.replace("maps_per_combo = 3", "maps_per_combo = 0"))
                .unwrap_err()
                .contains("maps_per_combo")
        );
        assert!(e("time_limit = -1\n").contains("time_limit"));
        let huge = TINY.replace("maps_per_combo = 3", "maps_per_combo = 4000000000");
        assert!(
            parse(&huge)
                .unwrap_err()
                .contains("split it into several recipes")
        );
        assert!(e("context = 0\n").contains("context"));
        assert!(
            parse(&TINY.replace("kind = \"random\"", "kind = \"spiral\""))
                .unwrap_err()
                .contains("spiral")
        );
        assert!(
            parse("name = \"x\"")
                .unwrap_err()
                .contains("datasets/t.toml")
        );
    }

    #[test]
    fn width_and_height_zip() {
        let r =
            parse(&TINY.replace("sizes = [8, 10]", "width = [30, 12]\nheight = 20")).unwrap_err();
        assert!(r.contains("width has 2 values"));
        let r = parse(&TINY.replace("sizes = [8, 10]", "width = 30\nheight = 20")).unwrap();
        assert_eq!(r.shapes, vec![(30, 20)]);
    }
}
