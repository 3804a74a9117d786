//! POGEMA's `maps.yaml`: `"name": |-` followed by the map's rows, indented. Cells read
//! as POGEMA reads them: `.` free, `#` an obstacle, and the free cells that mark where
//! agents may be placed: `@` starts only, `$` goals only, `!` neither.

use super::{FileError, FormatError, read_text};
use crate::generate::{Marks, PlacementError, pogema_marked_placement, pogema_placement};
use crate::grid::Grid;
use crate::pos::Pos;
use std::path::Path;

/// A named map from a maps file.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedMap {
    pub name: String,
    pub grid: Grid,
    /// Where starts and goals may go, if the map marks it (`@`, `$`, `!`).
    pub marks: Option<Marks>,
}

impl NamedMap {
    /// Starts and goals for `agents` agents, where POGEMA 1.4 places them for `seed`.
    pub fn place(&self, agents: usize, seed: u64) -> Result<(Vec<Pos>, Vec<Pos>), PlacementError> {
        match &self.marks {
            Some(marks) => pogema_marked_placement(marks, agents, seed),
            None => pogema_placement(&self.grid, agents, seed),
        }
    }
}

/// A map's rows as POGEMA reads them: the grid, and its marks if any cell is marked.
fn read_rows(rows: &[&str]) -> Result<(Grid, Option<Marks>), String> {
    let mut plain = Vec::with_capacity(rows.len());
    for (r, row) in rows.iter().enumerate() {
        let mut line = String::with_capacity(row.len());
        for (c, ch) in row.chars().enumerate() {
            line.push(match ch {
                '#' => '#',
                '.' | '@' | '$' | '!' => '.',
                _ => {
                    return Err(format!(
                        "row {r}, column {c}: unknown cell {ch:?} (POGEMA's cells: . # @ $ !)"
                    ));
                }
            });
        }
        plain.push(line);
    }
    // The grid checks the size first, so every position below fits.
    let grid = Grid::from_rows(&plain).map_err(|e| e.to_string())?;
    if !rows.iter().any(|row| row.contains(['@', '$', '!'])) {
        return Ok((grid, None));
    }
    let mut marks = Marks {
        starts: Vec::new(),
        goals: Vec::new(),
    };
    for (r, row) in rows.iter().enumerate() {
        for (c, ch) in row.chars().enumerate() {
            let at = Pos::new(r as u16, c as u16);
            if matches!(ch, '.' | '@') {
                marks.starts.push(at);
            }
            if matches!(ch, '.' | '$') {
                marks.goals.push(at);
            }
        }
    }
    Ok((grid, Some(marks)))
}

/// Parses the block-scalar subset of YAML that POGEMA's map files use, in file order.
pub fn parse_maps(text: &str) -> Result<Vec<NamedMap>, FormatError> {
    let mut maps = Vec::new();
    let mut current: Option<(String, usize, Vec<&str>)> = None;
    let finish = |entry: Option<(String, usize, Vec<&str>)>,
                  maps: &mut Vec<NamedMap>|
     -> Result<(), FormatError> {
        if let Some((name, line, rows)) = entry {
            let (grid, marks) = read_rows(&rows)
                .map_err(|e| FormatError::bad(format_args!("map {name:?} (line {line})"), e))?;
            maps.push(NamedMap { name, grid, marks });
        }
        Ok(())
    };
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim_end_matches('\r');
        if line.trim().is_empty() || line.trim_start().starts_with('#') && !line.starts_with(' ') {
            continue;
        }
        if !line.starts_with([' ', '\t']) {
            let Some((key, value)) = line.rsplit_once(':') else {
                return Err(FormatError::bad(
                    format_args!("line {}", n + 1),
                    format_args!("expected `\"name\": |-`, found {line:?}"),
                ));
            };
            if !matches!(value.trim(), "|" | "|-" | "|+") {
                return Err(FormatError::bad(
                    format_args!("line {}", n + 1),
                    "a map must be a block scalar (`|-`)",
                ));
            }
            finish(current.take(), &mut maps)?;
            let name = key.trim().trim_matches('"').trim_matches('\'').to_string();
            current = Some((name, n + 1, Vec::new()));
        } else {
            match current.as_mut() {
                Some((_, _, rows)) => rows.push(line.trim()),
                None => {
                    return Err(FormatError::bad(
                        format_args!("line {}", n + 1),
                        "map rows before any map name",
                    ));
                }
            }
        }
    }
    finish(current.take(), &mut maps)?;
    Ok(maps)
}

pub fn read_maps(path: &Path) -> Result<Vec<NamedMap>, FileError> {
    let text = read_text(path)?;
    parse_maps(&text).map_err(|e| FileError::new(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_two_maps() {
        let text = "\"a\": |-\n  ..#\n  ...\n\"b\": |-\n  .\n";
        let maps = parse_maps(text).unwrap();
        assert_eq!(maps.len(), 2);
        assert_eq!(maps[0].name, "a");
        assert_eq!(maps[0].grid.obstacle_count(), 1);
        assert_eq!((maps[1].grid.width(), maps[1].grid.height()), (1, 1));
    }

    #[test]
    fn reads_marks_as_pogema_does() {
        let maps = parse_maps("\"w\": |-\n  @.$\n  .#!\n\"plain\": |-\n  ..\n").unwrap();
        let marks = maps[0].marks.as_ref().expect("marked");
        let cells = |v: &[Pos]| v.iter().map(|p| (p.row, p.col)).collect::<Vec<_>>();
        assert_eq!(cells(&marks.starts), [(0, 0), (0, 1), (1, 0)]);
        assert_eq!(cells(&marks.goals), [(0, 1), (0, 2), (1, 0)]);
        assert_eq!(maps[0].grid.obstacle_count(), 1, "only # is an obstacle");
        assert!(
            maps[1].marks.is_none(),
            "a map with no marks is placed by components"
        );
        let e = parse_maps("\"a\": |-\n  .a\n").unwrap_err().to_string();
        assert!(e.contains("unknown cell 'a'"), "{e}");
    }

    #[test]
    fn rejects_broken_files() {
        assert!(parse_maps("  ...\n").is_err());
        assert!(parse_maps("\"a\": 3\n").is_err());
        let e = parse_maps("\"a\": |-\n  ..\n  .\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"a\"") && e.contains("ragged"), "{e}");
    }
}
