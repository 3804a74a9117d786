//! Episode metrics as POGEMA defines them, plus the paper's collision rate.

use serde::Serialize;

/// One episode's figures. Serialised with POGEMA's names (`CSR`, `ISR`, `SoC`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EpisodeMetrics {
    /// 1 when every agent is on its goal at the end (or has finished), else 0.
    #[serde(rename = "CSR")]
    pub csr: f64,
    /// The share of agents on their goals at the end.
    #[serde(rename = "ISR")]
    pub isr: f64,
    /// Σ t_i, t_i the step (the first counting 1) from which agent i stays on its goal,
    /// or `ep_length` if it is off its goal at the end.
    #[serde(rename = "SoC")]
    pub soc: u64,
    /// max t_i.
    pub makespan: u64,
    /// Steps played.
    pub ep_length: u32,
    /// Moves cancelled by another agent (swaps, lost ties, cascades).
    pub collisions: u64,
    /// collisions / ep_length in a successful episode; `None` when it failed (the
    /// paper averages the rate over successful episodes only).
    #[serde(rename = "CR")]
    pub collision_rate: Option<f64>,
}

impl EpisodeMetrics {
    pub fn new(
        solved: usize,
        agents: usize,
        soc: u64,
        makespan: u64,
        ep_length: u32,
        collisions: u64,
    ) -> EpisodeMetrics {
        let success = solved == agents;
        EpisodeMetrics {
            csr: if success { 1.0 } else { 0.0 },
            isr: if agents == 0 {
                0.0
            } else {
                solved as f64 / agents as f64
            },
            soc,
            makespan,
            ep_length,
            collisions,
            collision_rate: (success && ep_length > 0)
                .then(|| collisions as f64 / f64::from(ep_length)),
        }
    }

    pub fn success(&self) -> bool {
        self.csr == 1.0
    }
}
