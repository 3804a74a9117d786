//! The registry of experts: the built-in solvers, the external commands registered by
//! manifests, and `cmd:/path` commands. Every plan is validated before it leaves.

mod external;

pub use external::{External, Manifest};

use dtzoo_cbs::Cbs;
use dtzoo_lacam::{Lacam, LacamConfig};
use dtzoo_mapf::options::configure;
use dtzoo_mapf::{
    Budget, Configure, Expert, Instance, OptionError, Solution, SolveError, validate,
};
use dtzoo_odrmstar::OdrMstar;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum RegistryError {
    #[error("unknown expert {name:?} (known: {known})")]
    Unknown { name: String, known: String },
    #[error("expert {name:?}: {problem}")]
    BadOption { name: String, problem: String },
    #[error("{}: {problem}", path.display())]
    Manifest { path: PathBuf, problem: String },
    #[error("{}: {problem}", path.display())]
    Command { path: PathBuf, problem: String },
}

/// A built-in expert: its name and how to make it with the options after its name
/// (`lacam:seed=3,swap=false`), which the expert's own crate reads ([`Configure`]).
struct Builtin {
    name: &'static str,
    make: fn(&str) -> Made,
}

/// A built-in expert as its options made it, and its option keys.
type Made = Result<(Arc<dyn Expert>, &'static str), OptionError>;

/// `config` with `options` set, as an expert made by `make`, and its option keys.
fn built<C: Configure>(config: C, options: &str, make: impl FnOnce(C) -> Arc<dyn Expert>) -> Made {
    let config = configure(config, options)?;
    let keys = config.keys();
    Ok((make(config), keys))
}

/// What an external command takes after its name: nothing.
struct NoOptions;

impl Configure for NoOptions {
    fn keys(&self) -> &'static str {
        ""
    }
    fn set(&mut self, key: &str, _: &str) -> Result<(), OptionError> {
        Err(OptionError::Unknown(key.to_string()))
    }
}

/// The built-in experts, one line each.
const BUILTINS: &[Builtin] = &[
    Builtin {
        name: "lacam",
        make: |o| built(LacamConfig::default(), o, |c| Arc::new(Lacam::new(c))),
    },
    Builtin {
        name: "lacam-first",
        make: |o| {
            built(
                LacamConfig {
                    anytime: false,
                    ..LacamConfig::default()
                },
                o,
                |c| Arc::new(Lacam::new(c)),
            )
        },
    },
    Builtin {
        name: "cbs",
        make: |o| built(Cbs::default(), o, |c| Arc::new(c)),
    },
    Builtin {
        name: "odrmstar",
        make: |o| built(OdrMstar::default(), o, |c| Arc::new(c)),
    },
];

/// One entry of `dtzoo expert list`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ExpertEntry {
    pub name: String,
    pub description: String,
    pub guarantee: String,
    pub kind: &'static str,
    pub options: String,
}

/// The experts dtzoo knows.
#[derive(Default)]
pub struct Registry {
    external: Vec<Arc<External>>,
}

impl Registry {
    /// The built-ins and the manifests in `dir` (`*.toml`), if it exists.
    pub fn load(dir: &Path) -> Result<Registry, RegistryError> {
        let mut registry = Registry::default();
        let Ok(entries) = std::fs::read_dir(dir) else {
            return Ok(registry);
        };
        let mut paths: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        paths.sort();
        for path in paths {
            let problem = |problem: String| RegistryError::Manifest {
                path: path.clone(),
                problem,
            };
            let text = std::fs::read_to_string(&path).map_err(|e| problem(e.to_string()))?;
            let manifest: Manifest =
                toml::from_str(&text).map_err(|e| problem(e.to_string().trim().to_string()))?;
            if BUILTINS.iter().any(|b| b.name == manifest.name)
                || registry.external.iter().any(|e| e.name() == manifest.name)
            {
                return Err(problem(format!(
                    "an expert named {:?} exists already",
                    manifest.name
                )));
            }
            registry.external.push(Arc::new(
                External::from_manifest(manifest, &path).map_err(problem)?,
            ));
        }
        Ok(registry)
    }

    /// Every expert, built-ins first.
    pub fn entries(&self) -> Vec<ExpertEntry> {
        let mut out = Vec::new();
        for b in BUILTINS {
            if let Ok((e, keys)) = (b.make)("") {
                out.push(ExpertEntry {
                    name: b.name.to_string(),
                    description: e.description(),
                    guarantee: e.guarantee().to_string(),
                    kind: "builtin",
                    options: keys.to_string(),
                });
            }
        }
        for e in &self.external {
            out.push(ExpertEntry {
                name: e.name().to_string(),
                description: e.description(),
                guarantee: e.guarantee().to_string(),
                kind: "external",
                options: String::new(),
            });
        }
        out
    }

    /// The expert for `spec`: `NAME`, `NAME:key=value,...` or `cmd:/path/to/solver`.
    pub fn get(&self, spec: &str) -> Result<Arc<dyn Expert>, RegistryError> {
        if let Some(path) = spec.strip_prefix("cmd:") {
            let path = Path::new(path);
            if !path.is_file() {
                return Err(RegistryError::Command {
                    path: path.to_path_buf(),
                    problem: "no such file".into(),
                });
            }
            return Ok(Arc::new(External::from_path(spec, path)));
        }
        let (name, options) = spec.split_once(':').unwrap_or((spec, ""));
        if let Some(b) = BUILTINS.iter().find(|b| b.name == name) {
            let (expert, _) = (b.make)(options).map_err(|e| RegistryError::BadOption {
                name: name.to_string(),
                problem: e.to_string(),
            })?;
            return Ok(expert);
        }
        if let Some(e) = self.external.iter().find(|e| e.name() == name) {
            // External commands take no options.
            configure(NoOptions, options).map_err(|e| RegistryError::BadOption {
                name: name.to_string(),
                problem: e.to_string(),
            })?;
            return Ok(e.clone());
        }
        let known: Vec<String> = self.entries().into_iter().map(|e| e.name).collect();
        Err(RegistryError::Unknown {
            name: spec.to_string(),
            known: known.join(", ") + ", cmd:/path",
        })
    }
}

/// Solves with `expert` and checks the plan with dtzoo-mapf's validator: nothing
/// invalid ever leaves the registry.
pub fn solve_checked(
    expert: &dyn Expert,
    instance: &Instance,
    budget: &Budget,
) -> Result<Solution, SolveError> {
    let solution = expert.solve(instance, budget)?;
    validate(instance, &solution).map_err(SolveError::InvalidPlan)?;
    Ok(solution)
}
