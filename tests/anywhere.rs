//! dtzoo from an empty folder, as after `cargo install`: the shipped zoo, recipes and
//! POGEMA's benchmark travel inside the binary; MovingAI maps and scenarios are suites
//! and recipe sources, and broken ones are refused by file and line.

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;
use std::path::Path;

/// `dtzoo` run in `dir`, with nothing from the environment pointing at the repository.
fn dtzoo_in(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("dtzoo").expect("the binary is built");
    c.current_dir(dir);
    for var in [
        "DTZOO_DATA",
        "DTZOO_ZOO",
        "DTZOO_BASELINES",
        "DTZOO_SHARED",
        "DTZOO_CACHE",
    ] {
        c.env_remove(var);
    }
    c
}

fn json_of(c: &mut Command) -> Value {
    let out = c.assert().success().get_output().stdout.clone();
    serde_json::from_slice(&out).expect("one JSON document")
}

#[test]
fn the_main_commands_work_from_an_empty_folder() {
    let dir = tempfile::tempdir().unwrap();
    let list = json_of(dtzoo_in(dir.path()).args(["zoo", "list", "--json"]));
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|m| m["name"].as_str())
        .collect();
    assert!(
        names.contains(&"medium") && names.contains(&"small"),
        "{names:?}"
    );
    dtzoo_in(dir.path())
        .args(["zoo", "show", "medium"])
        .assert()
        .success()
        .stdout(predicate::str::contains("decentralised"));
    // Read-only commands leave the folder they run in as it was: the shipped files are
    // unpacked into the user's cache folder (here one of the test's own).
    let cache = tempfile::tempdir().unwrap();
    let listed = dtzoo_in(dir.path())
        .env("DTZOO_CACHE", cache.path())
        .args(["zoo", "list"])
        .assert()
        .success();
    assert!(String::from_utf8_lossy(&listed.get_output().stdout).contains("medium"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    let unpacked = std::fs::read_dir(cache.path().join("shipped")).unwrap();
    let zoo = unpacked
        .flatten()
        .next()
        .unwrap()
        .path()
        .join("zoo/registry.toml");
    assert!(zoo.is_file(), "{}", zoo.display());

    // POGEMA's benchmark with no flag, and its published rows beside the run.
    let run = json_of(dtzoo_in(dir.path()).args([
        "eval",
        "--model",
        "small",
        "--suite",
        "pogema-mazes:1:a8",
        "--json",
    ]));
    assert_eq!(run["episodes"], 1);
    assert_eq!(run["suite"], "pogema-mazes:1:a8");
    let id = run["run"].to_string();
    dtzoo_in(dir.path())
        .args(["compare", &id])
        .assert()
        .success()
        .stdout(predicate::str::contains("SCRIMP").and(predicate::str::contains("LaCAM")));

    // A shipped recipe by name, collected here.
    let collected = json_of(dtzoo_in(dir.path()).args([
        "collect",
        "--recipe",
        "tiny",
        "--expert",
        "lacam-first",
        "--json",
        "--db",
        "t.db",
    ]));
    assert_eq!(collected["instances"], 32);
    // A shipped variant by name, trained on it and registered beside the shipped models.
    dtzoo_in(dir.path())
        .args([
            "train",
            "--variant",
            "tiny",
            "--db",
            "t.db",
            "--name",
            "here-tiny",
        ])
        .assert()
        .success();
    let list = json_of(dtzoo_in(dir.path()).args(["zoo", "list", "--json"]));
    assert!(
        list.as_array()
            .unwrap()
            .iter()
            .any(|m| m["name"] == "here-tiny")
    );

    let export = dir.path().join("pogema");
    dtzoo_in(dir.path())
        .args(["suite", "export", "pogema-random:2", "--out"])
        .arg(&export)
        .assert()
        .success();
    assert_eq!(std::fs::read_dir(&export).unwrap().count(), 2 * 6);
    assert!(export.join("validation-random-seed-001-a64.json").is_file());
}

const MAP: &str = "type octile\nheight 6\nwidth 8\nmap\n........\n..@@....\n........\n....@...\n........\n@.......\n";

/// A scenario line: bucket, map, width, height, start x y, goal x y, optimal length.
fn line(map: &str, (sx, sy): (u16, u16), (gx, gy): (u16, u16)) -> String {
    format!("0\t{map}\t8\t6\t{sx}\t{sy}\t{gx}\t{gy}\t0\n")
}

fn scenario(agents: usize) -> String {
    let mut s = String::from("version 1\n");
    for a in 0..agents as u16 {
        s += &line("room.map", (a % 8, 0), ((7 - a) % 8, 4));
    }
    s
}

#[test]
fn a_movingai_folder_is_a_suite_and_a_recipe() {
    let dir = tempfile::tempdir().unwrap();
    let maps = dir.path().join("maps");
    std::fs::create_dir(&maps).unwrap();
    std::fs::write(maps.join("room.map"), MAP).unwrap();
    std::fs::write(maps.join("room-1.scen"), scenario(6)).unwrap();
    std::fs::write(maps.join("room-2.scen"), scenario(4)).unwrap();

    let run = json_of(dtzoo_in(dir.path()).args([
        "eval",
        "--model",
        "small",
        "--suite",
        "maps:a2,6",
        "--json",
    ]));
    // room-1 at 2 and 6 agents; room-2 has lines for 2 only.
    assert_eq!(run["episodes"], 3);

    std::fs::write(
        dir.path().join("room.toml"),
        "name = \"room\"\nkind = \"movingai\"\npath = \"maps\"\nagents = [2, 4]\nseed = 0\nmax_steps = 64\n",
    )
    .unwrap();
    let collected = json_of(dtzoo_in(dir.path()).args([
        "collect",
        "--recipe",
        "room.toml",
        "--expert",
        "lacam-first",
        "--json",
    ]));
    assert_eq!(collected["instances"], 4);
    assert_eq!(collected["solved"], 4);
}

#[test]
fn a_broken_scenario_is_refused_by_file_and_line() {
    let cases = [
        ("header", "version one\n".to_string(), "line 1"),
        (
            "bucket",
            "version 1\nfirst\troom.map\t8\t6\t0\t0\t7\t4\t0\n".to_string(),
            "line 2: bucket",
        ),
        (
            "obstacle",
            format!(
                "version 1\n{}{}",
                line("room.map", (0, 0), (1, 4)),
                line("room.map", (2, 1), (5, 4))
            ),
            "line 3: the start",
        ),
        (
            "size",
            "version 1\n0\troom.map\t9\t6\t0\t0\t7\t4\t0\n".to_string(),
            "line 2: for a 9x6 map",
        ),
    ];
    for (what, text, expected) in cases {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("room.map"), MAP).unwrap();
        let scen = format!("{what}.scen");
        std::fs::write(dir.path().join(&scen), text).unwrap();
        dtzoo_in(dir.path())
            .args(["eval", "--model", "small", "--suite", ".:a1"])
            .assert()
            .code(2)
            .stderr(predicate::str::contains(&scen).and(predicate::str::contains(expected)));
        std::fs::write(
            dir.path().join("r.toml"),
            "name = \"r\"\nkind = \"movingai\"\npath = \".\"\nagents = [1]\nseed = 0\n",
        )
        .unwrap();
        dtzoo_in(dir.path())
            .args(["collect", "--recipe", "r.toml", "--expert", "lacam-first"])
            .assert()
            .code(2)
            .stderr(predicate::str::contains(&scen).and(predicate::str::contains(expected)));
    }
}
