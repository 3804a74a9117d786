//! A suite as the user names it: `NAME[:N][:aN,M,…]`. `:N` keeps the first N maps of
//! each combination (`pogema-random:32`, `dynamic:4`), `:aN,M` these agent counts
//! (`pogema-mazes:a8,64`; for a MovingAI folder, the counts to play).

use std::fmt;
use std::str::FromStr;

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SuiteSpec {
    /// The built-in's name or the folder.
    pub base: String,
    /// Maps (seeds, scenarios) per combination; the suite's own number when `None`.
    pub maps: Option<usize>,
    /// Agent counts; all the suite has when `None`.
    pub agents: Option<Vec<usize>>,
}

impl SuiteSpec {
    /// Whether `n` agents are among those asked for.
    pub fn wants(&self, n: usize) -> bool {
        self.agents.as_ref().is_none_or(|a| a.contains(&n))
    }

    /// The counts asked for among `all`, in `all`'s order.
    pub fn counts(&self, all: &[usize]) -> Vec<usize> {
        all.iter().copied().filter(|&n| self.wants(n)).collect()
    }
}

impl FromStr for SuiteSpec {
    type Err = String;

    fn from_str(text: &str) -> Result<SuiteSpec, String> {
        let mut parts = text.split(':');
        let base = parts.next().unwrap_or_default().to_string();
        if base.is_empty() {
            return Err("a suite needs a name before its `:` parts".into());
        }
        let mut spec = SuiteSpec {
            base,
            maps: None,
            agents: None,
        };
        for part in parts {
            let number = |s: &str| s.parse::<usize>().ok().filter(|&n| n > 0);
            if let Some(list) = part.strip_prefix('a') {
                let counts: Option<Vec<usize>> = list.split(',').map(number).collect();
                let counts = counts.filter(|c| !c.is_empty()).ok_or_else(|| {
                    format!("`{part}` in suite `{text}`: agent counts are `aN` or `aN,M,…`")
                })?;
                if spec.agents.replace(counts).is_some() {
                    return Err(format!("suite `{text}` gives agent counts twice"));
                }
            } else {
                let n = number(part).ok_or_else(|| {
                    format!("`{part}` in suite `{text}`: a part is `N` (maps) or `aN,M` (agents)")
                })?;
                if spec.maps.replace(n).is_some() {
                    return Err(format!("suite `{text}` gives the number of maps twice"));
                }
            }
        }
        Ok(spec)
    }
}

impl fmt::Display for SuiteSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.base)?;
        if let Some(n) = self.maps {
            write!(f, ":{n}")?;
        }
        if let Some(a) = &self.agents {
            let list: Vec<String> = a.iter().map(|n| n.to_string()).collect();
            write!(f, ":a{}", list.join(","))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_pick_maps_and_agents_and_print_back() {
        let s: SuiteSpec = "pogema-random:a8,64:32".parse().unwrap();
        assert_eq!(s.base, "pogema-random");
        assert_eq!(s.maps, Some(32));
        assert_eq!(s.agents, Some(vec![8, 64]));
        assert_eq!(s.to_string(), "pogema-random:32:a8,64");
        assert_eq!(s.counts(&[8, 16, 64]), vec![8, 64]);
        let plain: SuiteSpec = "dynamic".parse().unwrap();
        assert!(plain.wants(5) && plain.maps.is_none());
        for bad in ["", ":4", "x:0", "x:a", "x:a8,", "x:4:5", "x:a1:a2", "x:big"] {
            assert!(bad.parse::<SuiteSpec>().is_err(), "{bad}");
        }
    }
}
