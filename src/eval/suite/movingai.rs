//! A folder of MovingAI `.map` and `.scen` files as a suite, by the standard protocol:
//! for each scenario and each agent count N, the scenario's first N agents.

use super::{SuiteError, SuiteSpec, generated::budget};
use dtzoo_mapf::Instance;
use dtzoo_mapf::format::scenarios::read_scenarios;
use std::path::Path;

/// Agent counts when the suite names none: POGEMA's, those a scenario has lines for.
pub const AGENTS: [usize; 6] = [8, 16, 24, 32, 48, 64];

/// Every scenario of `dir` (the first `spec.maps`) at each count; the step budget is the
/// generated suites' for the map's longer side.
pub fn instances(dir: &Path, spec: &SuiteSpec) -> Result<Vec<Instance>, SuiteError> {
    let mut scenarios = read_scenarios(dir).map_err(|e| SuiteError::Instance(e.to_string()))?;
    scenarios.truncate(spec.maps.unwrap_or(usize::MAX));
    let counts = spec.agents.clone().unwrap_or_else(|| AGENTS.to_vec());
    let mut out = Vec::new();
    for s in &scenarios {
        let steps = budget(s.grid.width().max(s.grid.height()));
        for &n in &counts {
            if let Some(i) = s
                .instance(n, steps)
                .map_err(|e| SuiteError::Instance(e.to_string()))?
            {
                out.push(i);
            }
        }
    }
    if out.is_empty() {
        let most = scenarios.iter().map(|s| s.entries.len()).max().unwrap_or(0);
        return Err(SuiteError::Pick(
            spec.to_string(),
            format!("no scenario has lines for {counts:?} agents (the longest has {most})"),
        ));
    }
    Ok(out)
}
