//! The architecture chapter's layer table is the code's: every source file belongs to
//! a row, imports only what its row names, and the solver crates depend on what theirs say.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// One row of the table: its layer, its places, what it may import, and whether it
/// may import every row above it.
struct Row {
    layer: String,
    places: Vec<String>,
    knows: Vec<String>,
    above: bool,
}

/// The `code spans` of a cell.
fn spans(cell: &str) -> Vec<String> {
    cell.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

fn table() -> Vec<Row> {
    let text = fs::read_to_string("book/src/architecture.md").unwrap();
    let layers = &text[text.find("## Layers").expect("a Layers section")..];
    layers
        .lines()
        .skip_while(|l| !l.starts_with("|---"))
        .skip(1)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split(" | ").map(str::trim).collect();
            assert_eq!(cells.len(), 3, "{l}");
            Row {
                layer: cells[0].to_string(),
                places: spans(cells[1]),
                knows: spans(cells[2]),
                above: cells[2].contains("every layer in the rows above"),
            }
        })
        .collect()
}

/// The top module of `crate::…` paths in `source`, `crate::{a, b}` lists included.
fn imports(source: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (at, _) in source.match_indices("crate::") {
        let rest = &source[at + "crate::".len()..];
        let names = match rest.strip_prefix('{') {
            Some(list) => list[..list.find('}').unwrap_or(list.len())]
                .split(',')
                .map(|n| n.trim().split("::").next().unwrap_or("").to_string())
                .collect(),
            None => vec![
                rest.split(|c: char| !c.is_alphanumeric() && c != '_')
                    .next()
                    .unwrap()
                    .to_string(),
            ],
        };
        out.extend(names.into_iter().filter(|n| !n.is_empty() && n != "self"));
    }
    out
}

/// The place of module `name` (`src/env` or `src/disk.rs`).
fn place_of(name: &str) -> String {
    match Path::new("src").join(name).is_dir() {
        true => format!("src/{name}"),
        false => format!("src/{name}.rs"),
    }
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The row whose place holds `file`, the most specific one.
fn row_of<'a>(rows: &'a [Row], file: &str) -> Option<(usize, &'a Row)> {
    rows.iter()
        .enumerate()
        .filter_map(|(i, r)| {
            let hit = r
                .places
                .iter()
                .filter(|p| file == *p || file.starts_with(&format!("{p}/")));
            hit.map(|p| p.len()).max().map(|len| (len, i, r))
        })
        .max_by_key(|(len, ..)| *len)
        .map(|(_, i, r)| (i, r))
}

#[test]
fn every_file_imports_only_what_its_layer_knows() {
    let rows = table();
    assert!(rows.len() >= 10, "{} rows", rows.len());
    let helpers = rows
        .iter()
        .find(|r| r.layer == "helpers")
        .expect("a helpers row");
    let mut files = Vec::new();
    rust_files(Path::new("src"), &mut files);
    let mut wrong = Vec::new();
    for file in &files {
        let name = file.to_string_lossy().replace('\\', "/");
        if name == "src/main.rs" || name == "src/lib.rs" {
            continue;
        }
        let Some((index, row)) = row_of(&rows, &name) else {
            wrong.push(format!("{name} is in no row"));
            continue;
        };
        let mut allowed: BTreeSet<String> = row.places.iter().cloned().collect();
        allowed.extend(row.knows.iter().cloned());
        allowed.extend(helpers.places.iter().cloned());
        if row.above {
            allowed.extend(rows[..index].iter().flat_map(|r| r.places.iter().cloned()));
        }
        // A file's own module, and the module a place inside another sits in.
        let own: BTreeSet<String> = row
            .places
            .iter()
            .filter_map(|p| p.split('/').nth(1))
            .map(|m| place_of(m.trim_end_matches(".rs")))
            .collect();
        let source = fs::read_to_string(file).unwrap();
        for module in imports(&source) {
            let place = place_of(&module);
            if !allowed.contains(&place) && !own.contains(&place) {
                wrong.push(format!("{name} ({}) imports {place}", row.layer));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn the_solver_crates_depend_on_the_mapf_core_only() {
    for (krate, allowed) in [
        ("mapf", &[][..]),
        ("lacam", &["dtzoo-mapf"][..]),
        ("cbs", &["dtzoo-mapf"][..]),
        ("odrmstar", &["dtzoo-mapf"][..]),
    ] {
        let manifest = fs::read_to_string(format!("plugins/{krate}/Cargo.toml")).unwrap();
        let ours: Vec<&str> = manifest
            .lines()
            .filter_map(|l| l.split(['=', '.', ' ']).next())
            .filter(|name| name.starts_with("dtzoo") && *name != format!("dtzoo-{krate}"))
            .collect();
        assert!(
            ours.iter().all(|d| allowed.contains(d)),
            "{krate}: {ours:?}"
        );
    }
}

#[test]
fn the_import_reader_sees_lists_and_paths() {
    let source = "use crate::{fault, interrupt::Stop};\nlet x = crate::env::World::new();";
    let found: Vec<String> = imports(source).into_iter().collect();
    assert_eq!(found, ["env", "fault", "interrupt"]);
}
