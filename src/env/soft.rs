//! POGEMA's `soft` collision system (the contract: book/src/architecture.md), exactly, without allocating per step.
//!
//! Every agent claims the cell it aims at; the lower index of a swapping pair is put
//! back first; then, from the highest index down, an agent whose cell is claimed twice
//! (or whose target is blocked) is put back, and putting it back sends back the first
//! agent that was moving into its own cell, and so on down the chain.

use super::events::Cancel;

/// A cell's claimants in insertion order. A cell can be claimed by its occupant and
/// by its four neighbours at most.
#[derive(Debug, Clone, Copy, Default)]
struct Claims {
    len: u8,
    agents: [u32; 5],
}

impl Claims {
    #[inline]
    fn push(&mut self, agent: u32) {
        self.agents[usize::from(self.len)] = agent;
        self.len += 1;
    }

    #[inline]
    fn remove(&mut self, agent: u32) {
        let len = usize::from(self.len);
        if let Some(k) = self.agents[..len].iter().position(|&a| a == agent) {
            self.agents.copy_within(k + 1..len, k);
            self.len -= 1;
        }
    }
}

/// Marks a target that is an obstacle or off the map.
pub const BLOCKED: u32 = u32::MAX;
/// Marks an empty cell in an occupancy array.
pub const EMPTY: u32 = u32::MAX;

/// Scratch space for resolving one joint move; reused from step to step.
#[derive(Debug, Clone)]
pub struct SoftCollision {
    claims: Vec<Claims>,
    swap_partner: Vec<bool>,
}

impl SoftCollision {
    pub fn new(cells: usize, agents: usize) -> SoftCollision {
        SoftCollision {
            claims: vec![Claims::default(); cells],
            swap_partner: vec![false; agents],
        }
    }

    /// Resolves one step. `from[i]` is agent i's cell, `target[i]` the cell its action
    /// aims at (`from[i]` for a wait, [`BLOCKED`] for an obstacle or the map's edge);
    /// `occupant[c]` is the active agent on cell c or [`EMPTY`]. Inactive agents take
    /// no part. On return `target[i]` is where agent i ends and `cancel[i]` why its
    /// move was cancelled, if it was.
    pub fn resolve(
        &mut self,
        from: &[u32],
        active: &[bool],
        occupant: &[u32],
        target: &mut [u32],
        cancel: &mut [Option<Cancel>],
    ) {
        let n = from.len();
        debug_assert!(target.len() == n && cancel.len() == n && active.len() == n);
        for i in 0..n {
            cancel[i] = None;
            self.swap_partner[i] = false;
            if active[i] && target[i] != BLOCKED {
                self.claims[target[i] as usize].push(i as u32);
            }
        }
        // Swaps: only the lower index of a pair is seen as swapping (POGEMA's edge map
        // keeps the later agent's entry), so only it is put back here.
        for i in 0..n {
            let t = target[i];
            if !active[i] || t == BLOCKED || t == from[i] {
                continue;
            }
            let j = occupant[t as usize];
            if j != EMPTY && j as usize > i && target[j as usize] == from[i] {
                self.claims[t as usize].remove(i as u32);
                self.claims[from[i] as usize].push(i as u32);
                target[i] = from[i];
                cancel[i] = Some(Cancel::Swap);
                self.swap_partner[j as usize] = true;
            }
        }
        for i in (0..n).rev() {
            if !active[i] {
                continue;
            }
            let t = target[i];
            let blocked = t == BLOCKED;
            if blocked || self.claims[t as usize].len > 1 {
                let why = if blocked {
                    Cancel::Blocked
                } else if self.swap_partner[i] {
                    Cancel::Swap
                } else {
                    // Into the cell of an agent that was itself sent back: a cascade;
                    // a lost tie or an agent that stays by choice: contested.
                    let occ = occupant[t as usize];
                    let sent_back =
                        occ != EMPTY && target[occ as usize] == t && cancel[occ as usize].is_some();
                    if sent_back {
                        Cancel::Cascade
                    } else {
                        Cancel::Contested
                    }
                };
                self.revert(i as u32, t, why, from, target, cancel);
            }
        }
        // Leave the claims empty for the next step: only these cells were touched.
        // Every active agent is listed at its final target, and nowhere else.
        for i in 0..n {
            if active[i] {
                self.claims[target[i] as usize] = Claims::default();
            }
        }
    }

    /// Puts `agent` back from `cell` onto its own cell; if another agent was moving into
    /// that cell, that one is put back too, and so on.
    fn revert(
        &mut self,
        mut agent: u32,
        mut cell: u32,
        mut why: Cancel,
        from: &[u32],
        target: &mut [u32],
        cancel: &mut [Option<Cancel>],
    ) {
        loop {
            let a = agent as usize;
            if cell != BLOCKED {
                self.claims[cell as usize].remove(agent);
            }
            let home = from[a];
            let stayed_by_choice = target[a] == home && cancel[a].is_none();
            if target[a] != home && cancel[a].is_none() {
                cancel[a] = Some(why);
            }
            target[a] = home;
            let claims = &mut self.claims[home as usize];
            let next = (claims.len > 0).then(|| claims.agents[0]);
            claims.push(agent);
            match next {
                Some(next) => {
                    why = if self.swap_partner[next as usize] {
                        Cancel::Swap
                    } else if stayed_by_choice {
                        Cancel::Contested
                    } else {
                        Cancel::Cascade
                    };
                    agent = next;
                    cell = home;
                }
                None => return,
            }
        }
    }
}
