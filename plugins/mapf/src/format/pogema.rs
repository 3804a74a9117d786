//! POGEMA's `maps.yaml`: `"name": |-` followed by the map's rows, indented.

use super::{FileError, FormatError, read_text};
use crate::grid::Grid;
use std::path::Path;

/// A named map from a maps file.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedMap {
    pub name: String,
    pub grid: Grid,
}

/// Parses the block-scalar subset of YAML that POGEMA's map files use, in file order.
pub fn parse_maps(text: &str) -> Result<Vec<NamedMap>, FormatError> {
    let mut maps = Vec::new();
    let mut current: Option<(String, usize, Vec<&str>)> = None;
    let finish = |entry: Option<(String, usize, Vec<&str>)>,
                  maps: &mut Vec<NamedMap>|
     -> Result<(), FormatError> {
        if let Some((name, line, rows)) = entry {
            let grid = Grid::from_rows(&rows)
                .map_err(|e| FormatError::bad(format_args!("map {name:?} (line {line})"), e))?;
            maps.push(NamedMap { name, grid });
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
    fn rejects_broken_files() {
        assert!(parse_maps("  ...\n").is_err());
        assert!(parse_maps("\"a\": 3\n").is_err());
        let e = parse_maps("\"a\": |-\n  ..\n  .\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"a\"") && e.contains("ragged"), "{e}");
    }
}
