//! Positions, actions and agent ids: the small value types everything else uses.

use std::fmt;

/// A cell of a grid, `[row, col]` with row 0 at the top (POGEMA's `xy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Pos {
    pub row: u16,
    pub col: u16,
}

impl Pos {
    pub const fn new(row: u16, col: u16) -> Self {
        Pos { row, col }
    }

    /// The cell one `action` away, or `None` when that leaves the quadrant of
    /// non-negative coordinates (the grid decides about its other borders).
    pub fn step(self, action: Action) -> Option<Pos> {
        let (dr, dc) = action.delta();
        let row = i32::from(self.row) + dr;
        let col = i32::from(self.col) + dc;
        Some(Pos::new(u16::try_from(row).ok()?, u16::try_from(col).ok()?))
    }

    /// Manhattan distance.
    pub fn manhattan(self, other: Pos) -> u32 {
        u32::from(self.row.abs_diff(other.row)) + u32::from(self.col.abs_diff(other.col))
    }

    /// The action that moves from `self` to the adjacent (or same) cell `to`.
    pub fn action_to(self, to: Pos) -> Option<Action> {
        Action::ALL.into_iter().find(|&a| self.step(a) == Some(to))
    }
}

impl fmt::Display for Pos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{}, {}]", self.row, self.col)
    }
}

/// One agent's action, in POGEMA's order: 0 wait, 1 up, 2 down, 3 left, 4 right.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
#[repr(u8)]
pub enum Action {
    #[default]
    Wait = 0,
    Up = 1,
    Down = 2,
    Left = 3,
    Right = 4,
}

impl Action {
    pub const ALL: [Action; 5] = [
        Action::Wait,
        Action::Up,
        Action::Down,
        Action::Left,
        Action::Right,
    ];
    /// The four moves, without waiting.
    pub const MOVES: [Action; 4] = [Action::Up, Action::Down, Action::Left, Action::Right];

    /// The action with POGEMA's number `index`, if there is one.
    pub fn from_index(index: u8) -> Option<Action> {
        Action::ALL.get(usize::from(index)).copied()
    }

    pub fn index(self) -> u8 {
        self as u8
    }

    /// `(d_row, d_col)`.
    pub fn delta(self) -> (i32, i32) {
        match self {
            Action::Wait => (0, 0),
            Action::Up => (-1, 0),
            Action::Down => (1, 0),
            Action::Left => (0, -1),
            Action::Right => (0, 1),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Action::Wait => "wait",
            Action::Up => "up",
            Action::Down => "down",
            Action::Left => "left",
            Action::Right => "right",
        }
    }

    /// The action named `name` (wait, up, down, left, right; any case).
    pub fn from_name(name: &str) -> Option<Action> {
        Action::ALL
            .into_iter()
            .find(|a| a.name().eq_ignore_ascii_case(name.trim()))
    }

    pub fn is_wait(self) -> bool {
        self == Action::Wait
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The index of an agent in its instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct AgentId(pub u32);

impl AgentId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl fmt::Display for AgentId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "agent {}", self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_follow_pogema_order() {
        let p = Pos::new(3, 3);
        assert_eq!(p.step(Action::Wait), Some(Pos::new(3, 3)));
        assert_eq!(p.step(Action::Up), Some(Pos::new(2, 3)));
        assert_eq!(p.step(Action::Down), Some(Pos::new(4, 3)));
        assert_eq!(p.step(Action::Left), Some(Pos::new(3, 2)));
        assert_eq!(p.step(Action::Right), Some(Pos::new(3, 4)));
        for (i, a) in Action::ALL.into_iter().enumerate() {
            assert_eq!(Action::from_index(i as u8), Some(a));
            assert_eq!(Action::from_name(a.name()), Some(a));
        }
        assert_eq!(Action::from_index(5), None);
    }

    #[test]
    fn steps_off_the_top_left_are_none() {
        assert_eq!(Pos::new(0, 0).step(Action::Up), None);
        assert_eq!(Pos::new(0, 0).step(Action::Left), None);
        assert_eq!(
            Pos::new(0, 0).action_to(Pos::new(0, 1)),
            Some(Action::Right)
        );
        assert_eq!(Pos::new(0, 0).action_to(Pos::new(1, 1)), None);
    }
}
