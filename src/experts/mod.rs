//! The registry of experts: the built-in solvers, the external commands registered by
//! manifests, and `cmd:/path` commands. Every plan is validated before it leaves.

mod external;

pub use external::{External, Manifest};

use dtzoo_cbs::Cbs;
use dtzoo_lacam::{Lacam, LacamConfig};
use dtzoo_mapf::{Budget, Expert, Instance, Solution, SolveError, validate};
use dtzoo_odrmstar::OdrMstar;
use std::collections::BTreeMap;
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

/// Options after the name: `lacam:seed=3,anytime=false`.
type Options = BTreeMap<String, String>;

fn parse_options(name: &str, text: &str) -> Result<Options, RegistryError> {
    let mut options = Options::new();
    for item in text.split(',').filter(|s| !s.is_empty()) {
        let (k, v) = item
            .split_once('=')
            .ok_or_else(|| RegistryError::BadOption {
                name: name.to_string(),
                problem: format!("{item:?} is not key=value"),
            })?;
        options.insert(k.trim().to_string(), v.trim().to_string());
    }
    Ok(options)
}

fn take<T: std::str::FromStr>(
    name: &str,
    options: &mut Options,
    key: &str,
) -> Result<Option<T>, RegistryError> {
    match options.remove(key) {
        None => Ok(None),
        Some(v) => v.parse().map(Some).map_err(|_| RegistryError::BadOption {
            name: name.to_string(),
            problem: format!("{key}={v} is not a valid value"),
        }),
    }
}

fn no_more(name: &str, options: &Options) -> Result<(), RegistryError> {
    match options.keys().next() {
        None => Ok(()),
        Some(k) => Err(RegistryError::BadOption {
            name: name.to_string(),
            problem: format!("unknown option {k:?}"),
        }),
    }
}

/// Makes a built-in expert from its options (taking the ones it knows).
type Make = fn(&str, &mut Options) -> Result<Arc<dyn Expert>, RegistryError>;

/// A built-in expert: its name, what its options are, and how to make it.
struct Builtin {
    name: &'static str,
    options: &'static str,
    make: Make,
}

fn make_lacam(
    name: &str,
    o: &mut Options,
    anytime: bool,
) -> Result<Arc<dyn Expert>, RegistryError> {
    let mut config = LacamConfig {
        anytime,
        ..LacamConfig::default()
    };
    if let Some(seed) = take(name, o, "seed")? {
        config.seed = seed;
    }
    if let Some(swap) = take(name, o, "swap")? {
        config.swap = swap;
    }
    if let Some(rate) = take(name, o, "restart")? {
        config.restart_rate = rate;
    }
    if let Some(lns) = take(name, o, "lns")? {
        config.lns = lns;
    }
    if let Some(share) = take(name, o, "lacam_share")? {
        config.lacam_share = share;
    }
    if let Some(size) = take(name, o, "neighbourhood")? {
        config.neighbourhood = size;
    }
    Ok(Arc::new(Lacam::new(config)))
}

fn make_cbs(name: &str, o: &mut Options) -> Result<Arc<dyn Expert>, RegistryError> {
    let mut cbs = Cbs::default();
    if let Some(v) = take(name, o, "cardinal")? {
        cbs.options.cardinal_first = v;
    }
    if let Some(v) = take(name, o, "bypass")? {
        cbs.options.bypass = v;
    }
    if let Some(v) = take(name, o, "heuristic")? {
        cbs.options.heuristic = v;
    }
    Ok(Arc::new(cbs))
}

fn make_odrmstar(name: &str, o: &mut Options) -> Result<Arc<dyn Expert>, RegistryError> {
    let mut e = OdrMstar::default();
    if let Some(eps) = take::<f64>(name, o, "eps")? {
        if eps.is_nan() || eps < 1.0 {
            return Err(RegistryError::BadOption {
                name: name.to_string(),
                problem: format!("eps={eps} must be at least 1"),
            });
        }
        e.epsilon = eps;
    }
    if let Some(mode) = take(name, o, "mode")? {
        e.mode = mode;
    }
    Ok(Arc::new(e))
}

const BUILTINS: &[Builtin] = &[
    Builtin {
        name: "lacam",
        options: "seed=N, swap=BOOL, restart=P, lns=BOOL, lacam_share=F, neighbourhood=N",
        make: |n, o| make_lacam(n, o, true),
    },
    Builtin {
        name: "lacam-first",
        options: "seed=N, swap=BOOL, restart=P",
        make: |n, o| make_lacam(n, o, false),
    },
    Builtin {
        name: "cbs",
        options: "cardinal=BOOL, bypass=BOOL, heuristic=BOOL",
        make: make_cbs,
    },
    Builtin {
        name: "odrmstar",
        options: "eps=F (at least 1; 1 is optimal), mode=portfolio|recursive|flat",
        make: make_odrmstar,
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
            let mut none = Options::new();
            if let Ok(e) = (b.make)(b.name, &mut none) {
                out.push(ExpertEntry {
                    name: b.name.to_string(),
                    description: e.description(),
                    guarantee: e.guarantee().to_string(),
                    kind: "builtin",
                    options: b.options.to_string(),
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
            let mut options = parse_options(name, options)?;
            let expert = (b.make)(name, &mut options)?;
            no_more(name, &options)?;
            return Ok(expert);
        }
        if let Some(e) = self.external.iter().find(|e| e.name() == name) {
            no_more(name, &parse_options(name, options)?)?;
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
