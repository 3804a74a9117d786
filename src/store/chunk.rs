//! Reading a store for training: every agent's trajectory is cut into chunks of K
//! steps (the last one zero-padded, with a mask), indexed so that chunk i can be read
//! on its own without loading the store. Trajectories are in the order of their
//! instance's key and agent, so that chunk i is the same in two stores of the same
//! content whatever order their rows were written in. Rewards and returns-to-go are
//! computed when read, from the stored events and the chosen reward scheme.

use super::schema::{self, Context, StoreError};
use crate::env::{
    Descent, HEURISTIC_PLANES, INTENT_PLANES, IntentSource, ObsKind, Observation, OffGoalReturn,
    OnGoalReturn, PLANES, RewardScheme, StepEvent, returns_to_go, rows_f32, unpack_f32,
    write_intent,
};
use dtzoo_mapf::distance::DistanceField;
use dtzoo_mapf::hash::FastHasher;
use dtzoo_mapf::{Action, Grid, Instance, Pos, format::json};
use rusqlite::{Connection, params};
use serde::{Deserialize, Serialize};
use std::hash::Hasher;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Which instances to read: the split is by instance, never by chunk, so that no map
/// of the validation set is seen in training.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Split {
    All,
    /// Instances outside the validation share.
    Train {
        validation: f64,
    },
    /// A deterministic share of the instances (by their key).
    Validation {
        validation: f64,
    },
}

impl Split {
    fn keeps(self, key: &str) -> bool {
        let in_validation = |share: f64| {
            let mut h = FastHasher::default();
            h.write(key.as_bytes());
            ((h.finish() % 10_000) as f64) < share * 10_000.0
        };
        match self {
            Split::All => true,
            Split::Train { validation } => !in_validation(validation),
            Split::Validation { validation } => in_validation(validation),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadOptions {
    /// Chunk length; the store's `context` when `None`.
    pub context: Option<usize>,
    pub scheme: RewardScheme,
    /// The returns-to-go of steps on the agent's goal.
    pub on_goal: OnGoalReturn,
    /// The returns-to-go of steps off it.
    pub off_goal: OffGoalReturn,
    pub split: Split,
    /// What a step's observation holds; heuristic planes are derived from the stored
    /// instance and the agent's moves, so one store serves both kinds.
    pub observation: ObsKind,
    /// The share of the steps that wait on the agent's goal whose action the loss counts.
    pub goal_waits_kept: GoalWaitsKept,
    /// Where trajectories are cut into chunks.
    pub chunk_starts: ChunkStarts,
}

/// Where a trajectory's chunks start.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ChunkStarts {
    /// At steps 0, K, 2K…: a history's first step is always one of those.
    #[default]
    Aligned,
    /// At 0 and then at an offset of the trajectory's own (0..K, fixed by what it is)
    /// plus multiples of K, so that every place in a history is seen at every step of
    /// an episode: what an agent acting on a short memory (`--window last:N`) reads.
    Shifted,
}

impl ChunkStarts {
    pub fn is_aligned(&self) -> bool {
        *self == ChunkStarts::Aligned
    }
}

/// The first step of chunk `j` of a trajectory cut at `offset` + multiples of `k`.
fn chunk_start(j: u64, offset: u64, k: u64) -> u64 {
    match (offset, j) {
        (0, _) => j * k,
        (_, 0) => 0,
        _ => offset + (j - 1) * k,
    }
}

/// How many chunks a trajectory of `len` steps is cut into.
fn chunk_count(len: u64, offset: u64, k: u64) -> u64 {
    match offset {
        0 => len.div_ceil(k),
        o if o >= len => 1,
        o => 1 + (len - o).div_ceil(k),
    }
}

/// The share of the steps that wait on the agent's own goal that training learns
/// from (MAPF-GPT keeps such waits to about a fifth of its samples). Which ones drop
/// out is fixed by trajectory and step, the same in every epoch; they stay in the
/// chunk as context, only their action is not a target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "f64", into = "f64")]
pub struct GoalWaitsKept(f64);

impl GoalWaitsKept {
    pub const ALL: GoalWaitsKept = GoalWaitsKept(1.0);

    pub fn is_all(&self) -> bool {
        *self == GoalWaitsKept::ALL
    }

    /// Whether step `t` of the trajectory named `name` stays a target.
    fn keeps(self, name: u64, t: usize) -> bool {
        let mut h = FastHasher::default();
        h.write_u64(name);
        h.write_usize(t);
        ((h.finish() % 1_000_000) as f64) < self.0 * 1_000_000.0
    }
}

impl Default for GoalWaitsKept {
    fn default() -> Self {
        GoalWaitsKept::ALL
    }
}

impl TryFrom<f64> for GoalWaitsKept {
    type Error = String;

    fn try_from(share: f64) -> Result<Self, String> {
        match share > 0.0 && share <= 1.0 {
            true => Ok(GoalWaitsKept(share)),
            false => Err(format!("goal_waits_kept = {share} is outside (0, 1]")),
        }
    }
}

impl From<GoalWaitsKept> for f64 {
    fn from(kept: GoalWaitsKept) -> f64 {
        kept.0
    }
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            context: None,
            scheme: RewardScheme::Standard,
            on_goal: OnGoalReturn::Earned,
            off_goal: OffGoalReturn::Earned,
            split: Split::All,
            observation: ObsKind::Paper,
            goal_waits_kept: GoalWaitsKept::ALL,
            chunk_starts: ChunkStarts::Aligned,
        }
    }
}

/// K steps of one agent's trajectory, as the Decision Transformer reads them.
#[derive(Debug, Clone, PartialEq)]
pub struct Chunk {
    /// `[K, P, F, F]` (P = 4, 8 with the heuristic planes, 19 with the intent ones).
    pub observations: Vec<f32>,
    /// `[K]`, 0..4 (0 where padded).
    pub actions: Vec<i64>,
    /// `[K]`: the return-to-go at each step.
    pub returns_to_go: Vec<f32>,
    /// `[K]`: the step's index in the episode.
    pub timesteps: Vec<i64>,
    /// `[K]`: true on the steps the loss counts: real ones, less the waits on the goal
    /// that [`GoalWaitsKept`] drops; false on padding.
    pub mask: Vec<bool>,
}

struct Entry {
    id: i64,
    /// A hash of its instance's key and its agent: what it is, whatever its row id.
    name: u64,
    length: u32,
    success: bool,
    /// The episode step of the trajectory's first step (relabelled states).
    first_step: u32,
    /// Index of this trajectory's first chunk.
    first_chunk: u64,
    /// Where its chunks after the first start (see [`ChunkStarts`]); 0 when aligned.
    offset: u64,
}

/// A store opened for reading chunks. Safe to share between data-loading threads: it
/// keeps a few read-only connections and hands them out in turn.
pub struct TrajectoryStore {
    path: PathBuf,
    connections: Vec<Mutex<Connection>>,
    next: AtomicUsize,
    context: usize,
    obs_size: usize,
    max_steps: u32,
    scheme: RewardScheme,
    on_goal: OnGoalReturn,
    off_goal: OffGoalReturn,
    observation: ObsKind,
    goal_waits_kept: GoalWaitsKept,
    entries: Vec<Entry>,
    chunks: u64,
}

impl TrajectoryStore {
    pub fn open(path: &Path, options: ReadOptions) -> Result<TrajectoryStore, StoreError> {
        let conn = schema::open(path, true)?;
        let stored_context = schema::meta_usize(&conn, path, "context")?;
        let context = options.context.unwrap_or(stored_context);
        if context == 0 {
            return Err(StoreError::bad(path, "a context of 0 steps"));
        }
        let obs_size = schema::meta_usize(&conn, path, "obs_size")?;
        let max_steps = schema::meta_usize(&conn, path, "max_steps")? as u32;
        let mut entries = Vec::new();
        let mut chunks = 0u64;
        {
            let (first_step, join) = schema::first_step_sql(&conn, path)?;
            let query = format!(
                "SELECT t.id, t.length, i.key, i.success, {first_step}, t.agent
                 FROM trajectories t JOIN instances i ON t.instance_id = i.id {join}
                 ORDER BY i.key, t.agent"
            );
            let mut stmt = conn.prepare(&query).at(path)?;
            let rows = stmt
                .query_map([], |r| {
                    Ok((
                        r.get::<_, i64>(0)?,
                        r.get::<_, u32>(1)?,
                        r.get::<_, String>(2)?,
                        r.get::<_, bool>(3)?,
                        r.get::<_, u32>(4)?,
                        r.get::<_, u32>(5)?,
                    ))
                })
                .at(path)?;
            for row in rows {
                let (id, length, key, success, first_step, agent) = row.at(path)?;
                if length == 0 || !options.split.keeps(&key) {
                    continue;
                }
                let mut name = FastHasher::default();
                name.write(key.as_bytes());
                name.write_u32(agent);
                let name = name.finish();
                let offset = match options.chunk_starts {
                    ChunkStarts::Aligned => 0,
                    ChunkStarts::Shifted => name % context as u64,
                };
                entries.push(Entry {
                    id,
                    name,
                    offset,
                    length,
                    success,
                    first_step,
                    first_chunk: chunks,
                });
                chunks += chunk_count(u64::from(length), offset, context as u64);
            }
        }
        let readers = std::thread::available_parallelism()
            .map_or(2, |n| n.get())
            .clamp(1, 8);
        let mut connections = vec![Mutex::new(conn)];
        for _ in 1..readers {
            connections.push(Mutex::new(schema::open(path, true)?));
        }
        Ok(TrajectoryStore {
            path: path.to_path_buf(),
            connections,
            next: AtomicUsize::new(0),
            context,
            obs_size,
            max_steps,
            scheme: options.scheme,
            on_goal: options.on_goal,
            off_goal: options.off_goal,
            observation: options.observation,
            goal_waits_kept: options.goal_waits_kept,
            entries,
            chunks,
        })
    }

    /// Number of chunks.
    pub fn len(&self) -> usize {
        self.chunks as usize
    }

    pub fn is_empty(&self) -> bool {
        self.chunks == 0
    }

    pub fn context(&self) -> usize {
        self.context
    }

    pub fn obs_size(&self) -> usize {
        self.obs_size
    }

    /// Floats of one step's observation (P × F × F).
    pub fn obs_len(&self) -> usize {
        self.observation.planes() * self.obs_size * self.obs_size
    }

    pub fn observation(&self) -> ObsKind {
        self.observation
    }

    /// The episode step budget of the recipe (the largest timestep + 1).
    pub fn max_steps(&self) -> u32 {
        self.max_steps
    }

    pub fn trajectories(&self) -> usize {
        self.entries.len()
    }

    /// Chunk `index` (0..len).
    pub fn get(&self, index: usize) -> Result<Chunk, StoreError> {
        let i = index as u64;
        if i >= self.chunks {
            return Err(StoreError::bad(
                &self.path,
                format!("chunk {index} of {}", self.chunks),
            ));
        }
        let e = &self.entries[self.entries.partition_point(|e| e.first_chunk <= i) - 1];
        let (j, k) = (i - e.first_chunk, self.context as u64);
        let start = chunk_start(j, e.offset, k) as usize;
        let end = (chunk_start(j + 1, e.offset, k) as usize).min(e.length as usize);
        let Read {
            actions,
            events,
            observations,
            walk,
            crew,
        } = self.read(e)?;
        let len = e.length as usize;
        let bytes = Observation::packed_len(self.obs_size);
        let mut rewards = vec![0.0; len];
        self.scheme.rewards(&events, e.success, &mut rewards);
        let mut rtg = vec![0.0; len];
        returns_to_go(&rewards, &mut rtg);
        self.on_goal.apply(&events, &mut rtg);
        if let Some(w) = walk
            .as_ref()
            .filter(|_| self.off_goal != OffGoalReturn::Earned)
        {
            self.off_goal.apply(&w.distances(&events), &mut rtg);
        }
        let (k, n) = (self.context, self.obs_len());
        let mut chunk = Chunk {
            observations: vec![0.0; k * n],
            actions: vec![0; k],
            returns_to_go: vec![0.0; k],
            timesteps: vec![0; k],
            mask: vec![false; k],
        };
        let steps = start..end;
        let f = self.obs_size;
        let heuristic = self.observation.has_heuristic();
        let intent = match (&walk, crew) {
            (Some(w), Some(crew)) => Some(self.intent_planes(e.id, w, &crew, f, steps.clone())?),
            _ => None,
        };
        let heuristic = walk
            .filter(|_| heuristic)
            .map(|w| w.heuristic_planes(f, &events, steps.clone()));
        let (paper, derived) = (PLANES * f * f, (PLANES + HEURISTIC_PLANES) * f * f);
        for (j, t) in steps.enumerate() {
            let out = &mut chunk.observations[j * n..(j + 1) * n];
            unpack_f32(
                &observations[t * bytes..(t + 1) * bytes],
                f,
                &mut out[..paper],
            );
            if let Some(rows) = &heuristic {
                let h = HEURISTIC_PLANES * f;
                rows_f32(&rows[j * h..(j + 1) * h], f, &mut out[paper..derived]);
            }
            if let Some(planes) = &intent {
                let e = INTENT_PLANES * f * f;
                out[derived..].copy_from_slice(&planes[j * e..(j + 1) * e]);
            }
            chunk.actions[j] = i64::from(actions[t]);
            chunk.returns_to_go[j] = rtg[t];
            chunk.timesteps[j] = i64::from(e.first_step) + t as i64;
            let goal_wait = actions[t] == Action::Wait as u8 && events[t].on_goal();
            chunk.mask[j] = !goal_wait || self.goal_waits_kept.keeps(e.name, t);
        }
        Ok(chunk)
    }

    /// Trajectory `e`'s blobs, checked, and what its derived planes and replanned
    /// returns need: the agent's walk and (for the intent planes) every agent's moves.
    fn read(&self, e: &Entry) -> Result<Read, StoreError> {
        let slot = self.next.fetch_add(1, Ordering::Relaxed) % self.connections.len();
        let conn = self.connections[slot]
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        // One row read; the derived planes and replanned returns also need the agent and
        // its instance, and the intent planes every agent's moves.
        let (heuristic, intent) = (
            self.observation.has_heuristic(),
            self.observation.has_intent(),
        );
        let query = if heuristic || self.off_goal != OffGoalReturn::Earned {
            "SELECT t.actions, t.events, t.observations, t.agent, i.instance
             FROM trajectories t JOIN instances i ON t.instance_id = i.id WHERE t.id = ?1"
        } else {
            "SELECT actions, events, observations, NULL, NULL FROM trajectories WHERE id = ?1"
        };
        type Row = (Vec<u8>, Vec<u8>, Vec<u8>, Option<u32>, Option<String>);
        let (actions, events, observations, agent, text): Row = conn
            .query_row(query, params![e.id], |r| {
                Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?))
            })
            .at(&self.path)?;
        let crew = match intent {
            true => Some(self.crew(&conn, e.id)?),
            false => None,
        };
        drop(conn);
        let (len, bytes) = (e.length as usize, Observation::packed_len(self.obs_size));
        if actions.len() != len || events.len() != len || observations.len() != len * bytes {
            return Err(StoreError::bad(
                &self.path,
                format!("trajectory {} has blobs of the wrong size", e.id),
            ));
        }
        if let Some(t) = actions
            .iter()
            .position(|&a| Action::from_index(a).is_none())
        {
            return Err(StoreError::bad(
                &self.path,
                format!(
                    "trajectory {}: action {} at step {t} is none of the five moves",
                    e.id, actions[t]
                ),
            ));
        }
        let events: Vec<StepEvent> = events.into_iter().map(StepEvent::from_bits).collect();
        let walk = match (agent, text) {
            (Some(agent), Some(text)) => {
                Some(self.walk(e.id, agent as usize, &text, (&actions, &events))?)
            }
            _ => None,
        };
        Ok(Read {
            actions,
            events,
            observations,
            walk,
            crew,
        })
    }

    /// Where one agent stands at each step of its trajectory: from its start, actions
    /// and moved flags.
    fn walk(
        &self,
        id: i64,
        agent: usize,
        text: &str,
        (actions, events): (&[u8], &[StepEvent]),
    ) -> Result<Walk, StoreError> {
        let bad =
            |problem: String| StoreError::bad(&self.path, format!("trajectory {id}: {problem}"));
        let instance = json::parse_instance(text, "stored").map_err(|e| bad(e.to_string()))?;
        let (Some(&start), Some(&goal)) =
            (instance.starts().get(agent), instance.goals().get(agent))
        else {
            return Err(bad(format!("agent {agent} is not in its instance")));
        };
        let field = DistanceField::new(instance.grid(), goal);
        let cells = walk_cells(instance.grid(), start, actions, events).map_err(bad)?;
        Ok(Walk {
            agent,
            instance,
            field,
            cells,
        })
    }

    /// Every agent's actions and events in trajectory `id`'s instance, by agent.
    fn crew(&self, conn: &Connection, id: i64) -> Result<Vec<Moves>, StoreError> {
        let mut stmt = conn
            .prepare_cached(
                "SELECT agent, actions, events FROM trajectories WHERE instance_id =
                 (SELECT instance_id FROM trajectories WHERE id = ?1) ORDER BY agent",
            )
            .at(&self.path)?;
        let rows = stmt
            .query_map(params![id], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
            .at(&self.path)?;
        rows.map(|r| r.at(&self.path)).collect()
    }

    /// The intent planes of steps `steps` of `walk`'s agent (11 × F × F floats per
    /// step, from `steps.start`), from every agent's moves in its instance.
    fn intent_planes(
        &self,
        id: i64,
        walk: &Walk,
        crew: &[Moves],
        f: usize,
        steps: std::ops::Range<usize>,
    ) -> Result<Vec<f32>, StoreError> {
        let bad =
            |problem: String| StoreError::bad(&self.path, format!("trajectory {id}: {problem}"));
        let (grid, starts, goals) = (
            walk.instance.grid(),
            walk.instance.starts(),
            walk.instance.goals(),
        );
        let mut cells = vec![Vec::new(); starts.len()];
        for (agent, actions, events) in crew {
            let agent = *agent as usize;
            let start = *starts
                .get(agent)
                .ok_or_else(|| bad(format!("agent {agent} is not in its instance")))?;
            let events: Vec<StepEvent> = events.iter().map(|&b| StepEvent::from_bits(b)).collect();
            cells[agent] = walk_cells(grid, start, actions, &events).map_err(&bad)?;
        }
        // An agent without a trajectory of its own stays where it starts.
        for (c, &s) in cells.iter_mut().zip(starts) {
            if c.is_empty() {
                c.push(s);
            }
        }
        let fields: Vec<DistanceField> =
            goals.iter().map(|&g| DistanceField::new(grid, g)).collect();
        let e = INTENT_PLANES * f * f;
        let mut out = vec![0.0; steps.len() * e];
        let mut occupied = vec![u32::MAX; grid.cells()];
        for (j, t) in steps.enumerate() {
            let at = Replayed {
                grid,
                goals,
                fields: &fields,
                cells: &cells,
                occupied: &mut occupied,
                t,
            };
            let at = at.placed();
            write_intent(&at, walk.agent, f, &mut out[j * e..(j + 1) * e]);
        }
        Ok(out)
    }
}

/// A trajectory's row as read (see [`TrajectoryStore::read`]).
struct Read {
    actions: Vec<u8>,
    events: Vec<StepEvent>,
    observations: Vec<u8>,
    walk: Option<Walk>,
    crew: Option<Vec<Moves>>,
}

/// One agent's actions and events blobs, by its index.
type Moves = (u32, Vec<u8>, Vec<u8>);

/// The cells an agent stands in at the start of each of its steps, and after its last:
/// from its start, actions and moved flags.
fn walk_cells(
    grid: &Grid,
    start: Pos,
    actions: &[u8],
    events: &[StepEvent],
) -> Result<Vec<Pos>, String> {
    if actions.len() != events.len() {
        return Err("actions and events of different lengths".into());
    }
    let mut cells = Vec::with_capacity(actions.len() + 1);
    let mut pos = start;
    for (t, (&a, e)) in actions.iter().zip(events).enumerate() {
        cells.push(pos);
        if e.moved() {
            let action = Action::from_index(a).ok_or_else(|| format!("action {a}"))?;
            pos = grid
                .step(pos, action)
                .ok_or_else(|| format!("a move off the free cells at step {t}"))?;
        }
    }
    cells.push(pos);
    Ok(cells)
}

/// Step `t` of a stored episode, as the intent planes read it. Agents whose
/// trajectories ended stay in their last cell.
struct Replayed<'a> {
    grid: &'a Grid,
    goals: &'a [Pos],
    fields: &'a [DistanceField],
    cells: &'a [Vec<Pos>],
    /// Per grid cell, the agent in it at step `t` (`u32::MAX`: none).
    occupied: &'a mut Vec<u32>,
    t: usize,
}

impl Replayed<'_> {
    fn cell(&self, agent: usize, t: usize) -> Pos {
        let c = &self.cells[agent];
        c[t.min(c.len() - 1)]
    }

    /// Marks every agent's cell at step `t` (clearing the last step's marks).
    fn placed(self) -> Self {
        if self.t > 0 {
            for agent in 0..self.cells.len() {
                let p = self.cell(agent, self.t - 1);
                self.occupied[self.grid.index(p)] = u32::MAX;
            }
        }
        for agent in 0..self.cells.len() {
            let p = self.cell(agent, self.t);
            self.occupied[self.grid.index(p)] = agent as u32;
        }
        self
    }
}

impl IntentSource for Replayed<'_> {
    fn grid(&self) -> &Grid {
        self.grid
    }
    fn position(&self, agent: usize) -> Pos {
        self.cell(agent, self.t)
    }
    fn previous(&self, agent: usize) -> Pos {
        self.cell(agent, self.t.saturating_sub(1))
    }
    fn goal(&self, agent: usize) -> Pos {
        self.goals[agent]
    }
    fn occupant(&self, p: Pos) -> Option<usize> {
        let i = self.occupied[self.grid.index(p)];
        (i != u32::MAX).then_some(i as usize)
    }
    fn distance(&self, agent: usize, p: Pos) -> Option<u32> {
        self.fields[agent].get(p)
    }
}

/// One agent's trajectory on its grid: the cell it stands in at the start of each step
/// (and after its last).
struct Walk {
    agent: usize,
    instance: Instance,
    field: DistanceField,
    cells: Vec<Pos>,
}

impl Walk {
    /// Its distance to its goal at each step (`None` where it has left the grid).
    fn distances(&self, events: &[StepEvent]) -> Vec<Option<u32>> {
        let cells = self.cells.iter().zip(events);
        cells
            .map(|(&p, e)| if e.gone() { None } else { self.field.get(p) })
            .collect()
    }

    /// The heuristic planes of steps `steps` (4 × F rows per step, from `steps.start`).
    fn heuristic_planes(
        &self,
        f: usize,
        events: &[StepEvent],
        steps: std::ops::Range<usize>,
    ) -> Vec<u64> {
        let descent = Descent::from_field(self.instance.grid(), &self.field);
        let h = HEURISTIC_PLANES * f;
        let mut rows = vec![0u64; steps.len() * h];
        for (j, t) in steps.enumerate() {
            if !events[t].gone() {
                descent.write(self.cells[t], f, &mut rows[j * h..(j + 1) * h]);
            }
        }
        rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{OnTarget, World, shortest_path_return};
    use crate::store::{CollectOptions, Recipe, collect};

    const RECIPE: &str = "name = \"t\"\nkind = \"random\"\nsizes = [9]\ndensities = [0.2]\nagents = [3]\nmaps_per_combo = 3\nseed = 2\nmax_steps = 48\ntime_limit = 0.2\ncontext = 8\n";

    fn store(dir: &Path) -> PathBuf {
        let db = dir.join("t.db");
        let recipe = Recipe::parse(RECIPE, &dir.join("t.toml")).unwrap();
        let expert = crate::experts::Registry::load(Path::new("plugins"))
            .unwrap()
            .get("lacam-first")
            .unwrap();
        let opts = CollectOptions {
            db: db.clone(),
            expert: "lacam-first".into(),
            jobs: 1,
            time_limit: None,
            work_limit: None,
            shard: None,
            force: false,
            progress: false,
        };
        collect(&recipe, expert.as_ref(), &opts).unwrap();
        db
    }

    /// Trajectory `id`'s agent and its instance.
    fn agent_and_instance(conn: &Connection, id: i64) -> (u32, Instance) {
        let (agent, text): (u32, String) = conn
            .query_row(
                "SELECT t.agent, i.instance FROM trajectories t JOIN instances i
                 ON t.instance_id = i.id WHERE t.id = ?1",
                [id],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .unwrap();
        (agent, json::parse_instance(&text, "t").unwrap())
    }

    /// Chunks follow what the trajectories are, not their row ids: a copy of the store
    /// with its rows renumbered in reverse reads chunk for chunk the same, waits kept
    /// included.
    #[test]
    fn chunks_do_not_depend_on_the_order_rows_were_written_in() {
        let dir = tempfile::tempdir().unwrap();
        let db = store(dir.path());
        let copy = dir.path().join("reversed.db");
        {
            let conn = Connection::open(&db).unwrap();
            conn.execute("VACUUM INTO ?1", [copy.to_str().unwrap()])
                .unwrap();
        }
        let conn = Connection::open(&copy).unwrap();
        conn.execute_batch(
            "UPDATE trajectories SET id = -id; UPDATE trajectories SET id = 1000000 + id;",
        )
        .unwrap();
        drop(conn);
        let read = ReadOptions {
            goal_waits_kept: 0.5.try_into().unwrap(),
            ..ReadOptions::default()
        };
        let (a, b) = (
            TrajectoryStore::open(&db, read).unwrap(),
            TrajectoryStore::open(&copy, read).unwrap(),
        );
        assert_eq!(a.len(), b.len());
        assert_ne!(a.entries[0].id, b.entries[0].id, "the rows were renumbered");
        for i in 0..a.len() {
            assert_eq!(a.get(i).unwrap(), b.get(i).unwrap(), "chunk {i}");
        }
    }

    /// A stored action that is none of the five moves (a damaged or forged store) is
    /// refused by name when read, never handed to the model's embedding; found by the
    /// `trajectory_store` fuzz target.
    #[test]
    fn an_action_past_the_five_moves_is_refused_on_read() {
        let dir = tempfile::tempdir().unwrap();
        let db = store(dir.path());
        let id: i64 = {
            let conn = Connection::open(&db).unwrap();
            let (id, mut actions): (i64, Vec<u8>) = conn
                .query_row(
                    "SELECT id, actions FROM trajectories ORDER BY id LIMIT 1",
                    [],
                    |r| Ok((r.get(0)?, r.get(1)?)),
                )
                .unwrap();
            actions[0] = 7;
            conn.execute(
                "UPDATE trajectories SET actions = ?1 WHERE id = ?2",
                params![actions, id],
            )
            .unwrap();
            id
        };
        let store = TrajectoryStore::open(&db, ReadOptions::default()).unwrap();
        let first = (0..store.len())
            .find(|&i| {
                store
                    .entries
                    .iter()
                    .any(|e| e.id == id && e.first_chunk == i as u64)
            })
            .unwrap();
        let err = store.get(first).unwrap_err().to_string();
        assert!(
            err.contains(&format!("trajectory {id}: action 7 at step 0")),
            "{err}"
        );
    }

    /// Shifted chunks cut each trajectory at an offset of its own: every stored step is
    /// in exactly one chunk, in order, and a history's first step falls at every place
    /// of the context, not only at multiples of K.
    #[test]
    fn shifted_chunks_cover_every_step_once_and_start_anywhere() {
        let dir = tempfile::tempdir().unwrap();
        let db = store(dir.path());
        let k = 4;
        let open = |chunk_starts| {
            let read = ReadOptions {
                context: Some(k),
                chunk_starts,
                ..ReadOptions::default()
            };
            TrajectoryStore::open(&db, read).unwrap()
        };
        let (aligned, shifted) = (open(ChunkStarts::Aligned), open(ChunkStarts::Shifted));
        assert_eq!(aligned.trajectories(), shifted.trajectories());
        let walk = |store: &TrajectoryStore| {
            let (mut steps, mut starts) = (Vec::new(), std::collections::BTreeSet::new());
            for i in 0..store.len() {
                let c = store.get(i).unwrap();
                let n = c.mask.iter().take_while(|&&m| m).count();
                assert!(n >= 1 && c.mask[n..].iter().all(|&m| !m), "chunk {i}");
                starts.insert(c.timesteps[0] as usize % k);
                steps.extend(
                    c.timesteps[..n]
                        .iter()
                        .zip(&c.actions[..n])
                        .map(|(t, a)| (*t, *a)),
                );
            }
            (steps, starts)
        };
        let ((every, at), (cut, shifted_at)) = (walk(&aligned), walk(&shifted));
        assert_eq!(every, cut, "the same steps, in the same order");
        assert_eq!(at.len(), 1, "aligned histories start at multiples of K");
        assert_eq!(
            shifted_at.len(),
            k,
            "shifted ones at every place: {shifted_at:?}"
        );
        for (len, offset) in [(1, 3), (7, 0), (7, 3), (8, 3), (3, 3), (9, 1)] {
            let n = chunk_count(len, offset, 4);
            assert!(chunk_start(n - 1, offset, 4) < len, "{len} {offset}");
            assert!(chunk_start(n, offset, 4) >= len, "{len} {offset}");
        }
    }

    /// Keeping a share of the waits on the goal takes out of the loss only steps that
    /// wait on the agent's goal, about the share asked and the same ones on every read.
    #[test]
    fn goal_waits_kept_drops_only_waits_on_the_goal() {
        let dir = tempfile::tempdir().unwrap();
        let db = store(dir.path());
        let open = |goal_waits_kept| {
            let read = ReadOptions {
                context: Some(1000),
                goal_waits_kept,
                ..ReadOptions::default()
            };
            TrajectoryStore::open(&db, read).unwrap()
        };
        let (all, some) = (open(GoalWaitsKept::ALL), open(0.3.try_into().unwrap()));
        let conn = schema::open(&db, true).unwrap();
        let (mut waits, mut kept) = (0, 0);
        for (index, entry) in all.entries.iter().enumerate() {
            let (actions, events): (Vec<u8>, Vec<u8>) = conn
                .query_row(
                    "SELECT actions, events FROM trajectories WHERE id = ?1",
                    [entry.id],
                    |r| Ok((r.get(0)?, r.get(1)?)),
                )
                .unwrap();
            let (every, chosen) = (all.get(index).unwrap(), some.get(index).unwrap());
            assert_eq!(
                some.get(index).unwrap(),
                chosen,
                "the same steps on every read"
            );
            for (t, (&a, &e)) in actions.iter().zip(&events).enumerate() {
                assert!(every.mask[t]);
                if a == Action::Wait as u8 && StepEvent::from_bits(e).on_goal() {
                    waits += 1;
                    kept += usize::from(chosen.mask[t]);
                } else {
                    assert!(chosen.mask[t], "step {t} of trajectory {}", entry.id);
                }
            }
        }
        let share = kept as f64 / waits as f64;
        assert!(
            waits >= 20 && (0.15..0.45).contains(&share),
            "{kept} of {waits}"
        );
        assert!(GoalWaitsKept::try_from(0.0).is_err() && GoalWaitsKept::try_from(1.5).is_err());
    }

    /// The heuristic planes derived when reading (from the agent's start, actions and
    /// moved flags) are those of the cells the simulator puts the agent in, step by
    /// step; the paper's planes are unchanged beside them. Replanned returns are the
    /// shortest path's from those cells off the goal, and the earned ones on it.
    #[test]
    fn heuristic_planes_follow_the_agent_through_the_simulator() {
        let dir = tempfile::tempdir().unwrap();
        let db = store(dir.path());
        let open = |observation, off_goal| {
            let read = ReadOptions {
                context: Some(1000),
                observation,
                off_goal,
                ..ReadOptions::default()
            };
            TrajectoryStore::open(&db, read).unwrap()
        };
        let (paper, guided) = (
            open(ObsKind::Paper, OffGoalReturn::Earned),
            open(ObsKind::Heuristic, OffGoalReturn::Earned),
        );
        let replanned = open(ObsKind::Paper, OffGoalReturn::Replan(5.0));
        let mut replanned_steps = 0;
        assert_eq!(guided.obs_len(), 2 * paper.obs_len());
        assert!(guided.len() >= 6, "one chunk per trajectory");
        let conn = schema::open(&db, true).unwrap();
        let f = paper.obs_size();
        let (n_paper, h) = (paper.obs_len(), HEURISTIC_PLANES * f);
        let mut checked = 0;
        for (index, entry) in guided.entries.iter().enumerate() {
            let (agent, instance) = agent_and_instance(&conn, entry.id);
            // Every agent's stored actions replay the episode.
            let mut joint_steps: Vec<Vec<Action>> = Vec::new();
            let mut stmt = conn
                .prepare(
                    "SELECT agent, actions FROM trajectories WHERE instance_id =
                     (SELECT instance_id FROM trajectories WHERE id = ?1) ORDER BY agent",
                )
                .unwrap();
            let rows: Vec<(u32, Vec<u8>)> = stmt
                .query_map([entry.id], |r| Ok((r.get(0)?, r.get(1)?)))
                .unwrap()
                .map(Result::unwrap)
                .collect();
            for (i, actions) in &rows {
                for (t, &a) in actions.iter().enumerate() {
                    if joint_steps.len() <= t {
                        joint_steps.push(vec![Action::Wait; instance.agents()]);
                    }
                    joint_steps[t][*i as usize] = Action::from_index(a).unwrap();
                }
            }
            let (p, g) = (paper.get(index).unwrap(), guided.get(index).unwrap());
            let r = replanned.get(index).unwrap();
            assert_eq!(r.observations, p.observations);
            let field = DistanceField::new(instance.grid(), instance.goals()[agent as usize]);
            let descent = Descent::new(instance.grid(), instance.goals()[agent as usize]);
            let mut world = World::new(&instance, OnTarget::Nothing);
            let mut events = vec![StepEvent::default(); instance.agents()];
            let mut rows_h = vec![0u64; h];
            let mut want = vec![0.0f32; h * f];
            assert_eq!(joint_steps.len(), entry.length as usize);
            for (t, joint) in joint_steps.iter().enumerate() {
                let (obs_p, obs_g) = (
                    &p.observations[t * n_paper..(t + 1) * n_paper],
                    &g.observations[t * 2 * n_paper..(t + 1) * 2 * n_paper],
                );
                assert_eq!(&obs_g[..n_paper], obs_p, "the paper's planes come first");
                let d = field.get(world.positions()[agent as usize]);
                let want_return = match d {
                    Some(0) => p.returns_to_go[t],
                    d => shortest_path_return(d) + 5.0,
                };
                assert_eq!(
                    r.returns_to_go[t], want_return,
                    "step {t}, {d:?} from the goal"
                );
                replanned_steps += usize::from(d != Some(0));
                descent.write(world.positions()[agent as usize], f, &mut rows_h);
                rows_f32(&rows_h, f, &mut want);
                assert_eq!(
                    &obs_g[n_paper..],
                    &want[..],
                    "trajectory {} step {t}",
                    entry.id
                );
                world.step(joint, &mut events).unwrap();
                checked += 1;
            }
        }
        assert!(checked > 50, "{checked} steps checked");
        assert!(replanned_steps > 20, "{replanned_steps} steps off the goal");
    }

    /// The intent planes derived when reading are those a live world gives (the
    /// rollout's source) while the stored plan plays: every agent's cells, goals and
    /// last moves come back from the store's trajectories.
    #[test]
    fn intent_planes_are_those_of_the_live_world() {
        use crate::env::{INTENT_PLANES, InWorld, write_intent};
        let dir = tempfile::tempdir().unwrap();
        let db = store(dir.path());
        let read = ReadOptions {
            context: Some(1000),
            observation: ObsKind::Intent,
            ..ReadOptions::default()
        };
        let stored = TrajectoryStore::open(&db, read).unwrap();
        let f = stored.obs_size();
        let (n, e) = (stored.obs_len(), INTENT_PLANES * f * f);
        assert_eq!(n, (PLANES + HEURISTIC_PLANES + INTENT_PLANES) * f * f);
        let conn = schema::open(&db, true).unwrap();
        let (mut checked, mut neighbours) = (0, 0);
        for (index, entry) in stored.entries.iter().enumerate() {
            let (agent, instance) = agent_and_instance(&conn, entry.id);
            let agent = agent as usize;
            let crew = stored.crew(&conn, entry.id).unwrap();
            let fields: Vec<DistanceField> = instance
                .goals()
                .iter()
                .map(|&g| DistanceField::new(instance.grid(), g))
                .collect();
            let chunk = stored.get(index).unwrap();
            let mut world = World::new(&instance, OnTarget::Nothing);
            let mut events = vec![StepEvent::default(); instance.agents()];
            let mut previous = instance.starts().to_vec();
            let mut want = vec![0.0; e];
            for t in 0..entry.length as usize {
                let source = InWorld {
                    world: &world,
                    previous: &previous,
                    distance: |a: usize, p: Pos| fields[a].get(p),
                };
                write_intent(&source, agent, f, &mut want);
                assert_eq!(
                    &chunk.observations[(t + 1) * n - e..(t + 1) * n],
                    &want[..],
                    "trajectory {} step {t}",
                    entry.id
                );
                neighbours += usize::from(want[e / INTENT_PLANES..].iter().any(|&x| x != 0.0));
                let joint: Vec<Action> = crew
                    .iter()
                    .map(|(_, actions, _)| {
                        actions
                            .get(t)
                            .map_or(Action::Wait, |&a| Action::from_index(a).unwrap())
                    })
                    .collect();
                previous.copy_from_slice(world.positions());
                world.step(&joint, &mut events).unwrap();
                checked += 1;
            }
        }
        assert!(checked > 50, "{checked} steps checked");
        assert!(
            neighbours > 10,
            "{neighbours} steps with another agent in view"
        );
    }

    /// Chunks of K steps carry the same planes as the one chunk of a whole trajectory.
    #[test]
    fn short_chunks_derive_the_planes_of_their_own_steps() {
        let dir = tempfile::tempdir().unwrap();
        let db = store(dir.path());
        let open = |k| {
            let read = ReadOptions {
                context: Some(k),
                observation: ObsKind::Heuristic,
                ..ReadOptions::default()
            };
            TrajectoryStore::open(&db, read).unwrap()
        };
        let (whole, short) = (open(1000), open(8));
        let n = whole.obs_len();
        let mut next = 0;
        for (i, entry) in whole.entries.iter().enumerate() {
            let all = whole.get(i).unwrap();
            for part in 0..(entry.length as usize).div_ceil(8) {
                let c = short.get(next).unwrap();
                next += 1;
                for j in (0..c.mask.len()).filter(|&j| c.mask[j]) {
                    let t = part * 8 + j;
                    assert_eq!(
                        &c.observations[j * n..(j + 1) * n],
                        &all.observations[t * n..(t + 1) * n]
                    );
                }
            }
        }
        assert_eq!(next, short.len());
    }
}
