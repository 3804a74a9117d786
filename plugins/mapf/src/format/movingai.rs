//! MovingAI's benchmark formats: `.map` grids and `.scen` scenarios (x is the column,
//! y the row; the 4-connected reading: `.`, `G`, `S` free, `@`, `O`, `T`, `W` blocked).

use super::{FileError, FormatError, read_text, write_text};
use crate::distance::DistanceField;
use crate::grid::Grid;
use crate::instance::Instance;
use crate::pos::Pos;
use std::path::Path;

/// One line of a `.scen` file.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenEntry {
    /// Its line in the file (from 1), for errors.
    pub line: usize,
    pub bucket: u32,
    pub map: String,
    pub width: u16,
    pub height: u16,
    pub start: Pos,
    pub goal: Pos,
    pub optimal_length: f64,
}

/// Parses a `.map` file.
pub fn parse_map(text: &str) -> Result<Grid, FormatError> {
    let mut lines = text.lines().enumerate();
    let (mut width, mut height) = (None, None);
    loop {
        let Some((n, line)) = lines.next() else {
            return Err(FormatError::bad("header", "no `map` line"));
        };
        let mut words = line.split_whitespace();
        match (words.next(), words.next()) {
            (Some("type"), _) | (None, _) => {}
            (Some("height"), Some(v)) => height = Some(header_number(n, "height", v)?),
            (Some("width"), Some(v)) => width = Some(header_number(n, "width", v)?),
            (Some("map"), None) => break,
            _ => {
                return Err(FormatError::bad(
                    format_args!("line {}", n + 1),
                    format_args!("unexpected header {line:?}"),
                ));
            }
        }
    }
    let (Some(width), Some(height)) = (width, height) else {
        return Err(FormatError::bad(
            "header",
            "needs both `height` and `width`",
        ));
    };
    let rows: Vec<&str> = lines
        .map(|(_, l)| l.trim_end_matches('\r'))
        .filter(|l| !l.is_empty())
        .collect();
    if rows.len() != height {
        return Err(FormatError::bad(
            "map",
            format_args!("{} rows, the header says height {height}", rows.len()),
        ));
    }
    let grid = Grid::from_rows(&rows)?;
    if usize::from(grid.width()) != width {
        return Err(FormatError::bad(
            "map",
            format_args!(
                "rows of {} cells, the header says width {width}",
                grid.width()
            ),
        ));
    }
    Ok(grid)
}

fn header_number(line: usize, key: &str, value: &str) -> Result<usize, FormatError> {
    value.parse().map_err(|_| {
        FormatError::bad(
            format_args!("line {}", line + 1),
            format_args!("{key} {value:?} is not a number"),
        )
    })
}

pub fn read_map(path: &Path) -> Result<Grid, FileError> {
    let text = read_text(path)?;
    parse_map(&text).map_err(|e| FileError::new(path, e))
}

/// The `.map` text of a grid (obstacles written as `@`).
pub fn map_to_string(grid: &Grid) -> String {
    let mut out = format!(
        "type octile\nheight {}\nwidth {}\nmap\n",
        grid.height(),
        grid.width()
    );
    for row in grid.to_rows() {
        out += &row.replace('#', "@");
        out.push('\n');
    }
    out
}

/// Parses a `.scen` file: a `version 1` line, then one line per agent.
pub fn parse_scen(text: &str) -> Result<Vec<ScenEntry>, FormatError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, l))
            if matches!(
                l.split_whitespace().collect::<Vec<_>>()[..],
                ["version", "1" | "1.0"]
            ) => {}
        Some((n, l)) => {
            return Err(FormatError::bad(
                format_args!("line {}", n + 1),
                format_args!("expected the header `version 1`, found {:?}", l.trim()),
            ));
        }
        None => return Err(FormatError::bad("line 1", "empty: no `version 1` header")),
    }
    lines.map(|(n, l)| scen_line(n + 1, l.trim())).collect()
}

/// One agent's line: bucket, map, width, height, start x, start y, goal x, goal y,
/// optimal length.
fn scen_line(line: usize, text: &str) -> Result<ScenEntry, FormatError> {
    let at = format!("line {line}");
    let f: Vec<&str> = text.split_whitespace().collect();
    if f.len() != 9 {
        return Err(FormatError::bad(
            at,
            format_args!("{} fields, a scenario line has 9", f.len()),
        ));
    }
    let num = |i: usize, what: &str| -> Result<u16, FormatError> {
        f[i].parse().map_err(|_| {
            FormatError::bad(
                &at,
                format_args!("{what} {:?} is not a cell coordinate", f[i]),
            )
        })
    };
    let bucket = f[0]
        .parse()
        .map_err(|_| FormatError::bad(&at, format_args!("bucket {:?} is not a number", f[0])))?;
    let optimal_length = f[8].parse().map_err(|_| {
        FormatError::bad(
            &at,
            format_args!("optimal length {:?} is not a number", f[8]),
        )
    })?;
    Ok(ScenEntry {
        line,
        bucket,
        map: f[1].to_string(),
        width: num(2, "width")?,
        height: num(3, "height")?,
        start: Pos::new(num(5, "start y")?, num(4, "start x")?),
        goal: Pos::new(num(7, "goal y")?, num(6, "goal x")?),
        optimal_length,
    })
}

/// Whether every line fits `grid`: its size, and free cells for start and goal.
pub fn check_scen(grid: &Grid, entries: &[ScenEntry]) -> Result<(), FormatError> {
    for e in entries {
        let at = format!("line {}", e.line);
        if e.width != grid.width() || e.height != grid.height() {
            return Err(FormatError::bad(
                at,
                format_args!(
                    "for a {}x{} map, the map is {}x{}",
                    e.width,
                    e.height,
                    grid.width(),
                    grid.height()
                ),
            ));
        }
        for (what, p) in [("start", e.start), ("goal", e.goal)] {
            if !grid.is_free(p) {
                return Err(FormatError::bad(
                    &at,
                    format_args!(
                        "the {what} (x {}, y {}) is not a free cell of the map",
                        p.col, p.row
                    ),
                ));
            }
        }
    }
    Ok(())
}

pub fn read_scen(path: &Path) -> Result<Vec<ScenEntry>, FileError> {
    let text = read_text(path)?;
    parse_scen(&text).map_err(|e| FileError::new(path, e))
}

/// The `.scen` text for the agents of an instance, with 4-connected optimal lengths.
pub fn scen_to_string(map_name: &str, instance: &Instance) -> String {
    let grid = instance.grid();
    let mut out = String::from("version 1\n");
    for (&s, &g) in instance.starts().iter().zip(instance.goals()) {
        let d = DistanceField::new(grid, g).get(s).unwrap_or(0);
        out += &format!(
            "0\t{map_name}\t{}\t{}\t{}\t{}\t{}\t{}\t{d}\n",
            grid.width(),
            grid.height(),
            s.col,
            s.row,
            g.col,
            g.row
        );
    }
    out
}

/// An instance from a map and the first `agents` scenario lines (all when `None`).
pub fn instance_from_scen(
    name: &str,
    grid: Grid,
    entries: &[ScenEntry],
    agents: Option<usize>,
    max_steps: u32,
) -> Result<Instance, FormatError> {
    let n = agents.unwrap_or(entries.len());
    if n > entries.len() {
        return Err(FormatError::bad(
            "scenario",
            format_args!("{n} agents asked, {} lines", entries.len()),
        ));
    }
    check_scen(&grid, &entries[..n])?;
    let starts = entries[..n].iter().map(|e| e.start).collect();
    let goals = entries[..n].iter().map(|e| e.goal).collect();
    Ok(Instance::new(name, grid, starts, goals, max_steps)?)
}

/// Writes `MAP.map` and `MAP.scen` beside each other for an instance.
pub fn write_map_and_scen(map_path: &Path, instance: &Instance) -> Result<(), FileError> {
    write_text(map_path, &map_to_string(instance.grid()))?;
    let map_name = map_path
        .file_name()
        .and_then(|s| s.to_str())
        .unwrap_or("map");
    write_text(
        &map_path.with_extension("scen"),
        &scen_to_string(map_name, instance),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::instance::DEFAULT_MAX_STEPS;

    #[test]
    fn map_and_scen_round_trip() {
        let grid = Grid::from_rows(&["....", "@@..", "T..."]).unwrap();
        let again = parse_map(&map_to_string(&grid)).unwrap();
        assert_eq!(again, grid);
        let inst = Instance::new(
            "m",
            grid.clone(),
            vec![Pos::new(0, 0), Pos::new(2, 3)],
            vec![Pos::new(2, 1), Pos::new(0, 1)],
            32,
        )
        .unwrap();
        let scen = parse_scen(&scen_to_string("m.map", &inst)).unwrap();
        assert_eq!(scen[0].start, Pos::new(0, 0));
        assert_eq!(scen[0].optimal_length, 5.0);
        let back = instance_from_scen("m", grid, &scen, None, 32).unwrap();
        assert_eq!(back, inst);
    }

    #[test]
    fn reads_a_movingai_header_and_rejects_lies() {
        let text = "type octile\nheight 2\nwidth 3\nmap\n.@.\n...\n";
        assert_eq!(parse_map(text).unwrap().obstacle_count(), 1);
        assert!(parse_map("type octile\nheight 3\nwidth 3\nmap\n.@.\n...\n").is_err());
        assert!(parse_map("height 2\nwidth 2\nmap\n.@.\n...\n").is_err());
        assert!(parse_map("garbage").is_err());
        assert!(parse_scen("version 1\n0 m 3 2 0 0 x 1 1\n").is_err());
        let scen = parse_scen("version 1\n0\tm.map\t3\t2\t0\t1\t2\t0\t3.0\n").unwrap();
        assert_eq!(scen[0].start, Pos::new(1, 0));
        assert!(
            instance_from_scen(
                "m",
                parse_map(text).unwrap(),
                &scen,
                Some(2),
                DEFAULT_MAX_STEPS
            )
            .is_err()
        );
    }
}
