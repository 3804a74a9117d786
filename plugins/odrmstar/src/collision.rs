//! Collision sets as rM* keeps them: disjoint groups of agents that must be planned
//! together, as bit masks over a planner's agents (bit k: its k-th agent).

/// Disjoint, non-empty groups.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CollisionSet {
    groups: Vec<u64>,
}

impl CollisionSet {
    pub fn is_empty(&self) -> bool {
        self.groups.is_empty()
    }

    pub fn groups(&self) -> &[u64] {
        &self.groups
    }

    /// Adds a group, merging it with every group it overlaps.
    pub fn add(&mut self, mut group: u64) {
        if group == 0 {
            return;
        }
        loop {
            let before = group;
            self.groups.retain(|&g| {
                if g & group != 0 {
                    group |= g;
                    false
                } else {
                    true
                }
            });
            if group == before {
                break;
            }
        }
        self.groups.push(group);
        self.groups.sort_unstable();
    }

    /// The union with another set (overlapping groups merged).
    pub fn merge(&mut self, other: &CollisionSet) {
        for &g in &other.groups {
            self.add(g);
        }
    }

    /// Whether every group of `self` lies inside one group of `other`.
    pub fn is_within(&self, other: &CollisionSet) -> bool {
        self.groups
            .iter()
            .all(|&g| other.groups.iter().any(|&h| g & !h == 0))
    }

    /// All agents in some group.
    pub fn agents(&self) -> u64 {
        self.groups.iter().fold(0, |a, &g| a | g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merges_overlapping_groups() {
        let mut c = CollisionSet::default();
        c.add(0b0011);
        c.add(0b1100);
        assert_eq!(c.groups(), &[0b0011, 0b1100]);
        c.add(0b0110);
        assert_eq!(c.groups(), &[0b1111]);
        let mut small = CollisionSet::default();
        small.add(0b0101);
        assert!(small.is_within(&c));
        assert!(!c.is_within(&small));
    }
}
