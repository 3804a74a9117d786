//! POGEMA's `soft` collision system (the contract: book/src/architecture.md), exactly, without allocating per step.
//!
//! Every agent claims the cell it aims at; the lower index of a swapping pair is put
//! back first; then, from the highest index down, an agent whose cell is claimed twice
//! (or whose target is blocked) is put back, and putting it back sends back the first
//! agent that was moving into its own cell, and so on down the chain.

use super::events::Cancel;

/// Every cell's claimants in the order they claimed it, as linked lists: a cell holds
/// its first claimant and each agent the next one after it. An agent claims one cell at
/// a time, so 4 bytes a cell and 4 an agent suffice, and a million-agent map's claims
/// stay small enough for the caches (a list of five per cell took 24 bytes a cell).
#[derive(Debug, Clone)]
struct Claims {
    first: Vec<u32>,
    next: Vec<u32>,
}

impl Claims {
    fn new(cells: usize, agents: usize) -> Claims {
        Claims {
            first: vec![NONE; cells],
            next: vec![NONE; agents],
        }
    }

    /// The earliest claimant of `cell` still on it.
    #[inline]
    fn first(&self, cell: u32) -> Option<u32> {
        let a = self.first[cell as usize];
        (a != NONE).then_some(a)
    }

    /// Whether two or more agents claim `cell`.
    #[inline]
    fn contested(&self, cell: u32) -> bool {
        self.first(cell)
            .is_some_and(|a| self.next[a as usize] != NONE)
    }

    /// `agent` (claiming nothing else) joins the end of `cell`'s claimants.
    #[inline]
    fn push(&mut self, cell: u32, agent: u32) {
        self.next[agent as usize] = NONE;
        let mut a = self.first[cell as usize];
        if a == NONE {
            self.first[cell as usize] = agent;
            return;
        }
        while self.next[a as usize] != NONE {
            a = self.next[a as usize];
        }
        self.next[a as usize] = agent;
    }

    /// `agent` leaves `cell`'s claimants, if it is among them.
    #[inline]
    fn remove(&mut self, cell: u32, agent: u32) {
        let after = self.next[agent as usize];
        let mut a = self.first[cell as usize];
        if a == agent {
            self.first[cell as usize] = after;
            return;
        }
        while a != NONE {
            let b = self.next[a as usize];
            if b == agent {
                self.next[a as usize] = after;
                return;
            }
            a = b;
        }
    }

    #[inline]
    fn clear(&mut self, cell: u32) {
        self.first[cell as usize] = NONE;
    }
}

/// The end of a list of claimants.
const NONE: u32 = u32::MAX;

/// Marks a target that is an obstacle or off the map.
pub const BLOCKED: u32 = u32::MAX;
/// Marks an empty cell in an occupancy array.
pub const EMPTY: u32 = u32::MAX;

/// Scratch space for resolving one joint move; reused from step to step.
#[derive(Debug, Clone)]
pub struct SoftCollision {
    claims: Claims,
    swap_partner: Vec<bool>,
}

impl SoftCollision {
    pub fn new(cells: usize, agents: usize) -> SoftCollision {
        SoftCollision {
            claims: Claims::new(cells, agents),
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
                self.claims.push(target[i], i as u32);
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
                self.claims.remove(t, i as u32);
                self.claims.push(from[i], i as u32);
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
            if blocked || self.claims.contested(t) {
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
                self.claims.clear(target[i]);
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
                self.claims.remove(cell, agent);
            }
            let home = from[a];
            let stayed_by_choice = target[a] == home && cancel[a].is_none();
            if target[a] != home && cancel[a].is_none() {
                cancel[a] = Some(why);
            }
            target[a] = home;
            let next = self.claims.first(home);
            self.claims.push(home, agent);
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
