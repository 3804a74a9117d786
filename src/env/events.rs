//! What happened to one agent in one step, kept as bit flags (one byte).
//! The store keeps these, not rewards: a reward scheme is applied when training.

use std::fmt;

/// Why a move did not happen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cancel {
    /// Into an obstacle or off the map (not a collision).
    Blocked,
    /// Two agents tried to trade cells.
    Swap,
    /// Another agent won the cell (lower index), or it was occupied by one that stayed.
    Contested,
    /// Sent back because the agent whose cell it entered could not move.
    Cascade,
}

impl Cancel {
    pub fn name(self) -> &'static str {
        match self {
            Cancel::Blocked => "blocked",
            Cancel::Swap => "swap",
            Cancel::Contested => "contested",
            Cancel::Cascade => "cascade",
        }
    }

    /// True when another agent caused it: what the collision rate counts.
    pub fn is_collision(self) -> bool {
        self != Cancel::Blocked
    }
}

impl fmt::Display for Cancel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One agent's step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct StepEvent(u8);

impl StepEvent {
    /// The agent changed cell.
    pub const MOVED: u8 = 1;
    /// After the step, the agent stands on its goal.
    pub const ON_GOAL: u8 = 2;
    /// It moved onto its goal in this step.
    pub const ARRIVED: u8 = 4;
    /// The agent had already left the grid (`on_target = finish`) and did not act.
    pub const GONE: u8 = 8;
    const CANCEL_SHIFT: u8 = 4;
    const CANCEL_MASK: u8 = 0b111 << Self::CANCEL_SHIFT;

    pub fn from_bits(bits: u8) -> StepEvent {
        StepEvent(bits)
    }

    pub fn bits(self) -> u8 {
        self.0
    }

    pub(crate) fn new(moved: bool, on_goal: bool, cancel: Option<Cancel>) -> StepEvent {
        let mut bits = 0;
        if moved {
            bits |= Self::MOVED;
            if on_goal {
                bits |= Self::ARRIVED;
            }
        }
        if on_goal {
            bits |= Self::ON_GOAL;
        }
        let code = match cancel {
            None => 0,
            Some(Cancel::Blocked) => 1,
            Some(Cancel::Swap) => 2,
            Some(Cancel::Contested) => 3,
            Some(Cancel::Cascade) => 4,
        };
        StepEvent(bits | code << Self::CANCEL_SHIFT)
    }

    pub(crate) fn left_grid() -> StepEvent {
        StepEvent(Self::GONE)
    }

    pub fn moved(self) -> bool {
        self.0 & Self::MOVED != 0
    }

    pub fn on_goal(self) -> bool {
        self.0 & Self::ON_GOAL != 0
    }

    pub fn arrived(self) -> bool {
        self.0 & Self::ARRIVED != 0
    }

    pub fn gone(self) -> bool {
        self.0 & Self::GONE != 0
    }

    /// Why the agent's move was cancelled, if it tried to move and did not.
    pub fn cancel(self) -> Option<Cancel> {
        match (self.0 & Self::CANCEL_MASK) >> Self::CANCEL_SHIFT {
            1 => Some(Cancel::Blocked),
            2 => Some(Cancel::Swap),
            3 => Some(Cancel::Contested),
            4 => Some(Cancel::Cascade),
            _ => None,
        }
    }

    /// A move cancelled by another agent.
    pub fn collided(self) -> bool {
        self.cancel().is_some_and(Cancel::is_collision)
    }

    /// Stayed in place (by choice or not) while still on the grid.
    pub fn waited(self) -> bool {
        !self.moved() && !self.gone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_round_trip() {
        for cancel in [
            None,
            Some(Cancel::Blocked),
            Some(Cancel::Swap),
            Some(Cancel::Contested),
            Some(Cancel::Cascade),
        ] {
            for on_goal in [false, true] {
                let e = StepEvent::new(false, on_goal, cancel);
                assert_eq!(StepEvent::from_bits(e.bits()), e);
                assert_eq!(e.cancel(), cancel);
                assert_eq!(e.on_goal(), on_goal);
                assert!(e.waited() && !e.arrived());
            }
        }
        let e = StepEvent::new(true, true, None);
        assert!(e.moved() && e.arrived() && !e.collided());
        assert!(StepEvent::left_grid().gone() && !StepEvent::left_grid().waited());
    }
}
