//! An episode as an animated SVG (SMIL, plays in any browser): the grid, each agent a
//! coloured disc with its id moving step by step, its goal a square of its colour
//! (moving when the goal changes), its path a faint line, a ring where a move was
//! cancelled (red: by another agent, a soft collision; grey: by a wall or the edge),
//! an "LLM" frame on the steps the take-over steered, and a step counter.

use crate::env::{Cancel, OnTarget, StepEvent, World};
use dtzoo_mapf::{Action, Instance, Pos};
use std::fmt::Write;

const CELL: f64 = 16.0;
/// Seconds per step of the animation, unless told otherwise.
pub const STEP_SECONDS: f64 = 0.25;

/// Positions and goals of every agent at each step 0..=T of the replay, and the agents
/// whose move was cancelled in each step (from step t to t + 1), with why.
pub struct Trace {
    pub positions: Vec<Vec<Pos>>,
    pub goals: Vec<Vec<Pos>>,
    pub cancelled: Vec<Vec<(usize, Cancel)>>,
}

/// How to draw an episode besides its trace.
pub struct Look<'a> {
    pub title: &'a str,
    /// Seconds per step.
    pub step_seconds: f64,
    /// Steps (from 0) at which the LLM take-over chose the actions.
    pub steered: &'a [u32],
}

/// Replays `actions` (agent action indices per step) on `instance`.
pub fn trace(instance: &Instance, actions: &[Vec<u8>]) -> Result<Trace, String> {
    let mut world = World::new(instance, OnTarget::Nothing);
    let n = instance.agents();
    let mut events = vec![StepEvent::default(); n];
    let mut positions = vec![world.positions().to_vec()];
    let mut goals = vec![world.goals().to_vec()];
    let mut cancelled = Vec::new();
    for (t, step) in actions.iter().enumerate() {
        if world.is_done() {
            break;
        }
        let joint: Vec<Action> = step
            .iter()
            .map(|&a| Action::from_index(a).ok_or_else(|| format!("step {t}: action {a}")))
            .collect::<Result<_, _>>()?;
        world
            .step(&joint, &mut events)
            .map_err(|e| format!("step {t}: {e}"))?;
        positions.push(world.positions().to_vec());
        goals.push(world.goals().to_vec());
        cancelled.push(
            (0..n)
                .filter_map(|i| events[i].cancel().map(|c| (i, c)))
                .collect(),
        );
    }
    Ok(Trace {
        positions,
        goals,
        cancelled,
    })
}

fn colour(i: usize, n: usize) -> String {
    format!("hsl({:.0},75%,45%)", 360.0 * i as f64 / n.max(1) as f64)
}

fn centre(p: Pos) -> (f64, f64) {
    (
        (f64::from(p.col) + 0.5) * CELL,
        (f64::from(p.row) + 0.5) * CELL,
    )
}

/// `values` for one coordinate across the steps, with the step's key times.
fn animate(attr: &str, values: &[f64], dur: f64) -> String {
    let v: Vec<String> = values.iter().map(|x| format!("{x:.1}")).collect();
    format!(
        r#"<animate attributeName="{attr}" values="{}" dur="{dur:.2}s" repeatCount="indefinite"/>"#,
        v.join(";")
    )
}

/// An element shown only during step `t`'s slot of the loop (of `steps` slots).
fn in_slot(t: usize, steps: usize, dur: f64) -> String {
    let last = steps.max(2) - 1;
    let on = t as f64 / last as f64;
    let next = ((t + 1) as f64 / last as f64).min(1.0);
    format!(
        r#"<animate attributeName="opacity" values="0;1;0" keyTimes="0;{on:.4};{next:.4}" calcMode="discrete" dur="{dur:.2}s" repeatCount="indefinite"/>"#
    )
}

/// The animated SVG of an episode.
pub fn svg(instance: &Instance, trace: &Trace, look: &Look) -> String {
    let grid = instance.grid();
    let (w, h) = (
        f64::from(grid.width()) * CELL,
        f64::from(grid.height()) * CELL,
    );
    let steps = trace.positions.len();
    let frame = Frame {
        w,
        h,
        steps,
        dur: (steps.max(2) - 1) as f64 * look.step_seconds,
        agents: instance.agents(),
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {w} {}" width="{}" height="{}">"#,
        h + 20.0,
        w.max(320.0),
        (h + 20.0) * w.max(320.0) / w
    );
    let _ = writeln!(s, "<title>{}</title>", escape(look.title));
    draw_map(&mut s, grid, &frame);
    draw_trails_and_goals(&mut s, trace, &frame);
    draw_agents(&mut s, trace, &frame);
    draw_cancelled(&mut s, trace, &frame);
    draw_steered(&mut s, look, &frame);
    draw_counter(&mut s, &frame);
    s.push_str("</svg>\n");
    s
}

/// The picture's size and clock: the map's width and height in pixels, the steps and
/// the loop's length in seconds.
struct Frame {
    w: f64,
    h: f64,
    steps: usize,
    dur: f64,
    agents: usize,
}

/// The floor and the obstacles.
fn draw_map(s: &mut String, grid: &dtzoo_mapf::Grid, frame: &Frame) {
    let (w, h) = (frame.w, frame.h);
    let _ = writeln!(s, r##"<rect width="{w}" height="{h}" fill="#fafafa"/>"##);
    for p in (0..grid.cells())
        .map(|i| grid.pos(i))
        .filter(|&p| grid.is_blocked(p))
    {
        let _ = writeln!(
            s,
            r##"<rect x="{}" y="{}" width="{CELL}" height="{CELL}" fill="#444"/>"##,
            f64::from(p.col) * CELL,
            f64::from(p.row) * CELL
        );
    }
}

/// Each agent's trail, faint, and its goal, moving when the goal changes.
fn draw_trails_and_goals(s: &mut String, trace: &Trace, frame: &Frame) {
    let (n, dur) = (frame.agents, frame.dur);
    for i in 0..n {
        let c = colour(i, n);
        let pts: Vec<String> = trace
            .positions
            .iter()
            .map(|ps| {
                let (x, y) = centre(ps[i]);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{c}" stroke-opacity="0.3" stroke-width="2"/>"#,
            pts.join(" ")
        );
        let gx: Vec<f64> = trace
            .goals
            .iter()
            .map(|g| centre(g[i]).0 - CELL * 0.3)
            .collect();
        let gy: Vec<f64> = trace
            .goals
            .iter()
            .map(|g| centre(g[i]).1 - CELL * 0.3)
            .collect();
        let _ = writeln!(
            s,
            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="{c}" stroke-width="2">{}{}</rect>"#,
            gx[0],
            gy[0],
            CELL * 0.6,
            CELL * 0.6,
            animate("x", &gx, dur),
            animate("y", &gy, dur)
        );
    }
}

/// The agents, numbered, moving step by step.
fn draw_agents(s: &mut String, trace: &Trace, frame: &Frame) {
    let (n, dur) = (frame.agents, frame.dur);
    for i in 0..n {
        let c = colour(i, n);
        let xs: Vec<f64> = trace.positions.iter().map(|p| centre(p[i]).0).collect();
        let ys: Vec<f64> = trace.positions.iter().map(|p| centre(p[i]).1).collect();
        let _ = writeln!(
            s,
            r#"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="{c}"><title>agent {i}</title>{}{}</circle>"#,
            xs[0],
            ys[0],
            CELL * 0.38,
            animate("cx", &xs, dur),
            animate("cy", &ys, dur)
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" font-family="sans-serif" font-size="{:.1}" fill="white" text-anchor="middle" dominant-baseline="central">{i}{}{}</text>"#,
            xs[0],
            ys[0],
            if i < 10 { CELL * 0.5 } else { CELL * 0.38 },
            animate("x", &xs, dur),
            animate("y", &ys, dur)
        );
    }
}

/// Cancelled moves, in the slot of the step they ended: a red ring where another agent
/// stopped the move (a soft collision), a grey one at a wall or the edge.
fn draw_cancelled(s: &mut String, trace: &Trace, frame: &Frame) {
    let (steps, dur) = (frame.steps, frame.dur);
    for (t, agents) in trace
        .cancelled
        .iter()
        .enumerate()
        .filter(|(_, a)| !a.is_empty())
    {
        let _ = write!(s, r#"<g opacity="0">"#);
        for &(i, why) in agents {
            let (x, y) = centre(trace.positions[t + 1][i]);
            let stroke = if why.is_collision() { "#e00" } else { "#999" };
            let _ = write!(
                s,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" fill="none" stroke="{stroke}" stroke-width="2"><title>agent {i}: {}</title></circle>"#,
                CELL * 0.48,
                why.name()
            );
        }
        let _ = writeln!(s, "{}</g>", in_slot(t + 1, steps, dur));
    }
}

/// The take-over's steps: a frame round the grid and a word beside the counter.
fn draw_steered(s: &mut String, look: &Look, frame: &Frame) {
    let (w, h, steps, dur) = (frame.w, frame.h, frame.steps, frame.dur);
    for &t in look.steered.iter().filter(|&&t| (t as usize) < steps) {
        let _ = writeln!(
            s,
            r##"<g opacity="0"><rect x="1" y="1" width="{:.1}" height="{:.1}" fill="none" stroke="#f80" stroke-width="3"/><text x="{:.1}" y="{:.1}" font-family="monospace" font-size="12" fill="#f80" text-anchor="end">LLM</text>{}</g>"##,
            w - 2.0,
            h - 2.0,
            w - 4.0,
            h + 15.0,
            in_slot(t as usize, steps, dur)
        );
    }
}

/// A step counter: one text per step, shown in its slot of the loop.
fn draw_counter(s: &mut String, frame: &Frame) {
    let (h, steps, dur) = (frame.h, frame.steps, frame.dur);
    for t in 0..steps {
        let _ = writeln!(
            s,
            r#"<text x="4" y="{:.1}" font-family="monospace" font-size="12" opacity="0">step {t}{}</text>"#,
            h + 15.0,
            in_slot(t, steps, dur)
        );
    }
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use dtzoo_mapf::format::json::parse_instance;

    #[test]
    fn a_render_animates_every_agent_over_every_step() {
        let text = r#"{"name": "r", "grid": ["....", ".#..", "...."], "starts": [[0, 0], [2, 3]], "goals": [[0, 2], [2, 1]], "max_steps": 8}"#;
        let inst = parse_instance(text, "r").unwrap();
        let actions = vec![vec![4, 3], vec![4, 3]];
        let tr = trace(&inst, &actions).unwrap();
        assert_eq!(tr.positions.len(), 3);
        assert_eq!(tr.positions[2], vec![Pos::new(0, 2), Pos::new(2, 1)]);
        let look = Look {
            title: "run 1 episode 0",
            step_seconds: STEP_SECONDS,
            steered: &[],
        };
        let svg = svg(&inst, &tr, &look);
        assert_eq!(svg.matches("<circle").count(), 2);
        assert!(
            svg.contains(">0<animate") && svg.contains(">1<animate"),
            "agent ids"
        );
        assert!(!svg.contains("#e00") && !svg.contains("LLM"));
        assert_eq!(svg.matches("step ").count(), 3);
        assert!(
            svg.contains(r#"values="8.0;24.0;40.0""#),
            "agent 0 moves right twice"
        );
        assert!(trace(&inst, &[vec![9, 0]]).is_err());
    }

    #[test]
    fn a_cancelled_move_and_a_steered_step_are_marked_in_their_slots() {
        // Agent 0 steps into agent 1, which waits, at step 0 (a collision), and into the
        // map's edge below it at step 1 (none); the LLM steers step 1.
        let text = r#"{"name": "r", "grid": ["....", "...."], "starts": [[1, 0], [1, 1]], "goals": [[1, 3], [0, 1]], "max_steps": 8}"#;
        let inst = parse_instance(text, "r").unwrap();
        let tr = trace(&inst, &[vec![4, 0], vec![2, 0]]).unwrap();
        assert_eq!(
            tr.cancelled,
            vec![vec![(0, Cancel::Contested)], vec![(0, Cancel::Blocked)]]
        );
        let look = Look {
            title: "t",
            step_seconds: 1.0,
            steered: &[1],
        };
        let svg = svg(&inst, &tr, &look);
        assert_eq!(
            svg.matches("#e00").count(),
            1,
            "one red ring, the collision"
        );
        assert_eq!(svg.matches("#999").count(), 1, "one grey ring, the edge");
        assert!(
            svg.contains(r#"keyTimes="0;0.5000;1.0000""#),
            "shown in step 1's slot"
        );
        assert_eq!(svg.matches(">LLM<").count(), 1);
        assert!(svg.contains(r#"dur="2.00s""#), "two steps of a second");
    }
}
