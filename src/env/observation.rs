//! The paper's local observation: four F×F bit planes around each agent.
//!
//! Plane order: other agents, the agent's own goal, other agents' goals, obstacles.
//! The agent sits at row and column ⌊(F−1)/2⌋ of the window (4 for F = 10), so the
//! window spans offsets −⌊(F−1)/2⌋ ..= ⌈(F−1)/2⌉. Cells off the map are obstacles. An
//! own goal outside the window is drawn on the nearest cell of the window's border.
//! Planes are kept as bits: row k of a plane is one `u64` whose bit j is column j.

use super::world::World;
use dtzoo_mapf::{Grid, Pos};
use thiserror::Error;

/// The window side of the paper (POGEMA's is 11).
pub const DEFAULT_SIZE: usize = 10;
/// Largest window side (a row must fit a `u64`).
pub const MAX_SIZE: usize = 63;
/// Number of planes.
pub const PLANES: usize = 4;
/// Planes of POGEMA's default observation: obstacles, agents, target.
pub const POGEMA_PLANES: usize = 3;

/// The four planes, in storage order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plane {
    Agents = 0,
    OwnGoal = 1,
    OtherGoals = 2,
    Obstacles = 3,
}

impl Plane {
    pub const ALL: [Plane; PLANES] = [
        Plane::Agents,
        Plane::OwnGoal,
        Plane::OtherGoals,
        Plane::Obstacles,
    ];
}

#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("observation size {0} is not in 1..={MAX_SIZE}")]
pub struct SizeError(pub usize);

/// Observations of every agent of an episode, one block of `4 × F` rows per agent.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Observations {
    size: usize,
    rows: Vec<u64>,
}

impl Observations {
    pub fn new(agents: usize, size: usize) -> Observations {
        Observations {
            size,
            rows: vec![0; agents * PLANES * size],
        }
    }

    pub fn size(&self) -> usize {
        self.size
    }

    pub fn agents(&self) -> usize {
        self.rows.len() / (PLANES * self.size)
    }

    pub fn agent(&self, i: usize) -> Observation<'_> {
        let n = PLANES * self.size;
        Observation {
            size: self.size,
            rows: &self.rows[i * n..(i + 1) * n],
        }
    }

    fn agent_mut(&mut self, i: usize) -> &mut [u64] {
        let n = PLANES * self.size;
        &mut self.rows[i * n..(i + 1) * n]
    }
}

/// One agent's planes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Observation<'a> {
    size: usize,
    rows: &'a [u64],
}

impl<'a> Observation<'a> {
    /// Every plane's rows, plane after plane (bit j of a row is column j).
    pub fn rows(&self) -> &'a [u64] {
        self.rows
    }
}

impl Observation<'_> {
    pub fn size(&self) -> usize {
        self.size
    }

    /// The rows of one plane.
    pub fn plane(&self, plane: Plane) -> &[u64] {
        let k = plane as usize * self.size;
        &self.rows[k..k + self.size]
    }

    /// Whether cell (row, col) of the window is set in `plane`.
    pub fn get(&self, plane: Plane, row: usize, col: usize) -> bool {
        self.plane(plane)[row] >> col & 1 == 1
    }

    /// The planes as 0/1 floats, plane-major then row-major: `[4, F, F]`.
    pub fn write_f32(&self, out: &mut [f32]) {
        let f = self.size;
        assert_eq!(out.len(), PLANES * f * f, "a [4, F, F] buffer");
        rows_f32(self.rows, f, out);
    }

    /// Bytes of a packed observation of side `size`: 4 × F × F bits.
    pub fn packed_len(size: usize) -> usize {
        (PLANES * size * size).div_ceil(8)
    }

    /// Appends the planes as bits, plane-major then row-major, bit k of the stream in
    /// byte k / 8 at bit k % 8 (what the trajectory store keeps).
    pub fn pack_into(&self, out: &mut Vec<u8>) {
        let f = self.size;
        let start = out.len();
        out.resize(start + Self::packed_len(f), 0);
        let bytes = &mut out[start..];
        for (k, &row) in self.rows.iter().enumerate() {
            for j in 0..f {
                if row >> j & 1 == 1 {
                    let bit = k * f + j;
                    bytes[bit / 8] |= 1 << (bit % 8);
                }
            }
        }
    }

    /// A plane drawn in ASCII (`#` set, `.` clear), for tests and debugging.
    pub fn draw(&self, plane: Plane) -> Vec<String> {
        self.plane(plane)
            .iter()
            .map(|&row| {
                (0..self.size)
                    .map(|j| if row >> j & 1 == 1 { '#' } else { '.' })
                    .collect()
            })
            .collect()
    }
}

/// Writes a packed observation (see [`Observation::pack_into`]) of side `size` as the
/// 0/1 floats of a `[4, F, F]` tensor.
pub fn unpack_f32(bytes: &[u8], size: usize, out: &mut [f32]) {
    let n = PLANES * size * size;
    assert!(
        bytes.len() >= n.div_ceil(8) && out.len() == n,
        "a packed observation and a [4, F, F] buffer"
    );
    for (bit, slot) in out.iter_mut().enumerate() {
        *slot = f32::from(bytes[bit / 8] >> (bit % 8) & 1);
    }
}

/// A map-sized bit layer padded by the window size on every side.
#[derive(Debug, Clone)]
struct Layer {
    /// Words per padded row, plus one so a window never reads past a row.
    stride: usize,
    bits: Vec<u64>,
}

impl Layer {
    fn new(height: usize, width: usize, pad: usize) -> Layer {
        let stride = (width + 2 * pad).div_ceil(64) + 1;
        Layer {
            stride,
            bits: vec![0; (height + 2 * pad) * stride],
        }
    }

    #[inline]
    fn set(&mut self, row: usize, col: usize, on: bool) {
        let w = row * self.stride + col / 64;
        if on {
            self.bits[w] |= 1 << (col % 64);
        } else {
            self.bits[w] &= !(1 << (col % 64));
        }
    }

    /// `len` bits of padded row `row` from padded column `col`.
    #[inline]
    fn window(&self, row: usize, col: usize, mask: u64) -> u64 {
        let w = row * self.stride + col / 64;
        let s = col % 64;
        let lo = self.bits[w] >> s;
        let hi = if s == 0 {
            0
        } else {
            self.bits[w + 1] << (64 - s)
        };
        (lo | hi) & mask
    }
}

/// Builds observations for a [`World`]; keeps padded bit layers of the obstacles, the
/// agents and the goals, updated from the world at each call.
#[derive(Debug, Clone)]
pub struct Observer {
    size: usize,
    /// Offset of the window's first row and column from the agent (−4 for F = 10).
    lo: i32,
    pad: usize,
    mask: u64,
    obstacles: Layer,
    agents: Layer,
    goals: Layer,
    /// Padded cells set in `agents` and `goals` by the last sync.
    marked_agents: Vec<(u32, u32)>,
    marked_goals: Vec<(u32, u32)>,
}

impl Observer {
    pub fn new(grid: &Grid, size: usize) -> Result<Observer, SizeError> {
        if size == 0 || size > MAX_SIZE {
            return Err(SizeError(size));
        }
        let (h, w) = (usize::from(grid.height()), usize::from(grid.width()));
        let pad = size;
        let mut obstacles = Layer::new(h, w, pad);
        for row in 0..h + 2 * pad {
            for col in 0..w + 2 * pad {
                let on_map = (pad..pad + h).contains(&row) && (pad..pad + w).contains(&col);
                let blocked =
                    !on_map || grid.is_blocked(Pos::new((row - pad) as u16, (col - pad) as u16));
                obstacles.set(row, col, blocked);
            }
        }
        Ok(Observer {
            size,
            lo: -((size as i32 - 1) / 2),
            pad,
            mask: (1u64 << size) - 1,
            agents: Layer::new(h, w, pad),
            goals: Layer::new(h, w, pad),
            obstacles,
            marked_agents: Vec::new(),
            marked_goals: Vec::new(),
        })
    }

    pub fn size(&self) -> usize {
        self.size
    }

    /// An observer of POGEMA's window: `radius` cells each way (F = 2 r + 1).
    pub fn pogema(grid: &Grid, radius: usize) -> Result<Observer, SizeError> {
        Observer::new(grid, 2 * radius + 1)
    }

    /// The window row and column of the agent itself.
    pub fn centre(&self) -> usize {
        (-self.lo) as usize
    }

    /// Observations of every agent into `out` (made with [`Observations::new`] for this
    /// world's agent count and this size). Agents that left the grid see nothing.
    pub fn observe_all(&mut self, world: &World, out: &mut Observations) {
        assert_eq!(out.size, self.size, "observation buffer of another size");
        assert_eq!(
            out.agents(),
            world.agents(),
            "observation buffer for another agent count"
        );
        self.sync(world);
        for i in 0..world.agents() {
            self.write(world, i, out.agent_mut(i));
        }
    }

    /// One agent's observation into `out` (4 × F rows).
    pub fn observe(&mut self, world: &World, agent: usize, out: &mut [u64]) {
        self.sync(world);
        self.write(world, agent, out);
    }

    fn sync(&mut self, world: &World) {
        let pad = self.pad as u32;
        for &(r, c) in &self.marked_agents {
            self.agents.set(r as usize, c as usize, false);
        }
        for &(r, c) in &self.marked_goals {
            self.goals.set(r as usize, c as usize, false);
        }
        self.marked_agents.clear();
        self.marked_goals.clear();
        for i in 0..world.agents() {
            if !world.active()[i] {
                continue;
            }
            let (p, g) = (world.positions()[i], world.goals()[i]);
            let (pr, pc) = (u32::from(p.row) + pad, u32::from(p.col) + pad);
            let (gr, gc) = (u32::from(g.row) + pad, u32::from(g.col) + pad);
            self.agents.set(pr as usize, pc as usize, true);
            self.goals.set(gr as usize, gc as usize, true);
            self.marked_agents.push((pr, pc));
            self.marked_goals.push((gr, gc));
        }
    }

    fn write(&self, world: &World, i: usize, out: &mut [u64]) {
        let f = self.size;
        assert_eq!(out.len(), PLANES * f, "4 × F rows");
        out.fill(0);
        if !world.active()[i] {
            return;
        }
        let p = world.positions()[i];
        let (top, left) = self.corner(p);
        let (agents, rest) = out.split_at_mut(f);
        let (own, rest) = rest.split_at_mut(f);
        let (others, obstacles) = rest.split_at_mut(f);
        for k in 0..f {
            agents[k] = self.agents.window(top + k, left, self.mask);
            others[k] = self.goals.window(top + k, left, self.mask);
            obstacles[k] = self.obstacles.window(top + k, left, self.mask);
        }
        let c = self.centre();
        agents[c] &= !(1 << c);
        let (wr, wc, inside) = self.goal_cell(p, world.goals()[i]);
        own[wr] |= 1 << wc;
        if inside {
            others[wr] &= !(1 << wc);
        }
    }

    /// The padded row and column of the window's first cell around `p`.
    fn corner(&self, p: Pos) -> (usize, usize) {
        let at = |x: u16| (i32::from(x) + self.lo + self.pad as i32) as usize;
        (at(p.row), at(p.col))
    }

    /// The window cell of goal `g` seen from `p`, on the nearest border cell when `g`
    /// is outside, and whether it is inside.
    fn goal_cell(&self, p: Pos, g: Pos) -> (usize, usize, bool) {
        let hi = self.lo + self.size as i32 - 1;
        let (dr, dc) = (
            i32::from(g.row) - i32::from(p.row),
            i32::from(g.col) - i32::from(p.col),
        );
        let inside = (self.lo..=hi).contains(&dr) && (self.lo..=hi).contains(&dc);
        (
            (dr.clamp(self.lo, hi) - self.lo) as usize,
            (dc.clamp(self.lo, hi) - self.lo) as usize,
            inside,
        )
    }

    /// POGEMA's default observation of every agent into `out`, `[agents, 3, F, F]`
    /// floats: obstacles (and POGEMA's ring of them around the map, with free cells
    /// beyond, its `empty_outside`), agents (itself included) and its
    /// target, drawn on the window's border when outside it. An agent that left the
    /// grid (`on_target = finish`) is drawn no more but still sees from its last cell,
    /// as in POGEMA. `before` holds the agents' cells before the step just played (their
    /// cells now after a reset): POGEMA moves agents one by one in index order, each
    /// clearing its old cell, so an agent that followed a higher-numbered one into the
    /// cell it left is missing from the agents plane for that step; so it is here.
    /// Made with [`Observer::pogema`].
    pub fn observe_all_pogema<T: Cell>(&mut self, world: &World, before: &[Pos], out: &mut [T]) {
        let f = self.size;
        let per_agent = POGEMA_PLANES * f * f;
        assert_eq!(f % 2, 1, "POGEMA's window has an odd side");
        assert_eq!(out.len(), world.agents() * per_agent, "[agents, 3, F, F]");
        assert_eq!(
            before.len(),
            world.agents(),
            "a cell before the step per agent"
        );
        self.sync(world);
        let pad = self.pad;
        for (i, (&was, &now)) in before.iter().zip(world.positions()).enumerate() {
            if was != now && world.agent_at(was).is_some_and(|j| j < i) {
                let (r, c) = (usize::from(was.row) + pad, usize::from(was.col) + pad);
                self.agents.set(r, c, false);
            }
        }
        // POGEMA walls the map in with one ring of obstacles; beyond it is free.
        let h = i32::from(world.grid().height());
        for (i, obs) in out.chunks_exact_mut(per_agent).enumerate() {
            let p = world.positions()[i];
            let (top, left) = self.corner(p);
            let (obstacles, rest) = obs.split_at_mut(f * f);
            let (agents, target) = rest.split_at_mut(f * f);
            let ring = self.ring_columns(p, world.grid().width());
            for k in 0..f {
                let o = match i32::from(p.row) + self.lo + k as i32 {
                    r if (0..h).contains(&r) => {
                        self.obstacles.window(top + k, left, self.mask) & ring
                    }
                    r if r == -1 || r == h => ring,
                    _ => 0,
                };
                let a = self.agents.window(top + k, left, self.mask);
                T::row(o, &mut obstacles[k * f..(k + 1) * f]);
                T::row(a, &mut agents[k * f..(k + 1) * f]);
            }
            target.fill(T::ZERO);
            let (wr, wc, _) = self.goal_cell(p, world.goals()[i]);
            target[wr * f + wc] = T::ONE;
        }
    }

    /// The window columns around `p` on a map `width` wide or on the ring around it.
    fn ring_columns(&self, p: Pos, width: u16) -> u64 {
        // Window column j is map column first + j; those in -1..=width count.
        let first = i32::from(p.col) + self.lo;
        let lo = (-1 - first).max(0);
        let hi = (i32::from(width) - first).min(self.size as i32 - 1);
        if lo > hi {
            return 0;
        }
        (u64::MAX >> (63 - hi)) & (u64::MAX << lo)
    }
}

/// What an observation's 0/1 cells are written as: POGEMA's floats, or bytes (a
/// quarter of the memory, for loops where writing the planes is the cost).
pub trait Cell: Copy + 'static {
    const ZERO: Self;
    const ONE: Self;
    /// Every byte's eight bits as cells, lowest bit first.
    const TABLE: &'static [[Self; 8]; 256];

    /// Rows of bit planes (bit j of a row is column j) as the cells of `[P, F, F]`.
    fn rows(rows: &[u64], size: usize, out: &mut [Self]) {
        assert_eq!(out.len(), rows.len() * size, "a [P, F, F] buffer");
        for (&bits, row) in rows.iter().zip(out.chunks_exact_mut(size)) {
            Self::row(bits, row);
        }
    }

    /// One row of bits as `out.len()` cells: eight at a time from the table.
    #[inline(always)]
    fn row(bits: u64, out: &mut [Self]) {
        let (mut eights, mut b) = (out.chunks_exact_mut(8), bits);
        for chunk in &mut eights {
            chunk.copy_from_slice(&Self::TABLE[(b & 0xff) as usize]);
            b >>= 8;
        }
        for (j, cell) in eights.into_remainder().iter_mut().enumerate() {
            *cell = if (b >> j) & 1 == 1 {
                Self::ONE
            } else {
                Self::ZERO
            };
        }
    }
}

impl Cell for f32 {
    const ZERO: f32 = 0.0;
    const ONE: f32 = 1.0;
    const TABLE: &'static [[f32; 8]; 256] = &BYTE_FLOATS;
}

impl Cell for u8 {
    const ZERO: u8 = 0;
    const ONE: u8 = 1;
    const TABLE: &'static [[u8; 8]; 256] = &BYTE_CELLS;
}

/// Every byte's eight bits as 0/1 bytes, lowest bit first.
const BYTE_CELLS: [[u8; 8]; 256] = {
    let mut table = [[0; 8]; 256];
    let mut b = 0;
    while b < 256 {
        let mut j = 0;
        while j < 8 {
            table[b][j] = ((b >> j) & 1) as u8;
            j += 1;
        }
        b += 1;
    }
    table
};

/// Every byte's eight bits as 0/1 floats, lowest bit first.
const BYTE_FLOATS: [[f32; 8]; 256] = {
    let mut table = [[0.0; 8]; 256];
    let mut b = 0;
    while b < 256 {
        let mut j = 0;
        while j < 8 {
            table[b][j] = BYTE_CELLS[b][j] as f32;
            j += 1;
        }
        b += 1;
    }
    table
};

/// Rows of bit planes (bit j of a row is column j) as the 0/1 floats of `[P, F, F]`,
/// eight floats at a time from a table.
pub fn rows_f32(rows: &[u64], size: usize, out: &mut [f32]) {
    f32::rows(rows, size, out);
}

/// The free cells of the F×F window around `from` (`size` = F), placed as the observer
/// places it.
pub fn window_cells(from: Pos, size: usize, grid: &Grid) -> impl Iterator<Item = Pos> + '_ {
    let lo = -((size as i64 - 1) / 2);
    let (r0, c0) = (i64::from(from.row) + lo, i64::from(from.col) + lo);
    (r0..r0 + size as i64)
        .flat_map(move |r| (c0..c0 + size as i64).map(move |c| (r, c)))
        .filter(|&(r, c)| grid.contains_signed(r, c))
        .map(|(r, c)| Pos::new(r as u16, c as u16))
        .filter(|&p| grid.is_free(p))
}

/// Whether `q` lies in the F×F window around `from` (`size` = F), placed as the
/// [`Observer`] places it: rows and columns from `-(F-1)/2` to `F/2` around `from`.
pub fn in_window(from: Pos, q: Pos, size: usize) -> bool {
    let lo = -((size as i32 - 1) / 2);
    let hi = lo + size as i32 - 1;
    let dr = i32::from(q.row) - i32::from(from.row);
    let dc = i32::from(q.col) - i32::from(from.col);
    (lo..=hi).contains(&dr) && (lo..=hi).contains(&dc)
}
