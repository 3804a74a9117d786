//! The CLI end to end: generation, replay, bench, and bad input (exit 2, file named).

use assert_cmd::Command;
use predicates::prelude::*;
use std::fs;
use std::path::{Path, PathBuf};
use tempfile::TempDir;

mod common;

fn dtzoo() -> Command {
    Command::cargo_bin("dtzoo").expect("the binary is built")
}

const INSTANCE: &str = r#"{"name": "corridor", "grid": ["....", ".#.."], "starts": [[0,0],[0,3]], "goals": [[0,3],[1,0]], "max_steps": 16}"#;

fn write(dir: &TempDir, name: &str, text: &str) -> PathBuf {
    let path = dir.path().join(name);
    fs::write(&path, text).unwrap();
    path
}

fn replay_json(instance: &Path, actions: &Path) -> serde_json::Value {
    let out = dtzoo()
        .args(["env", "replay", "--json", "--instance"])
        .arg(instance)
        .arg("--actions")
        .arg(actions)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    serde_json::from_slice(&out).expect("one JSON document")
}

#[test]
fn replay_prints_positions_metrics_and_collisions() {
    let dir = TempDir::new().unwrap();
    let inst = write(&dir, "i.json", INSTANCE);
    // Agent 1 steps down out of agent 0's way (bumping once into the wall at (1,1)),
    // comes back up once agent 0 is home, and walks round to (1,0).
    let actions = write(
        &dir,
        "a.json",
        r#"{"actions": [[4, 2], [4, 3], [4, 3], [0, 1], [0, 3], [0, 3], [0, 2]]}"#,
    );
    let v = replay_json(&inst, &actions);
    let positions = v["positions"].as_array().unwrap();
    assert_eq!(positions.len(), 8, "the starts plus one entry a step");
    assert_eq!(positions[0], serde_json::json!([[0, 0], [0, 3]]));
    assert_eq!(positions[7], serde_json::json!([[0, 3], [1, 0]]));
    let m = &v["metrics"];
    assert_eq!(
        (m["CSR"].as_f64(), m["SoC"].as_u64(), m["makespan"].as_u64()),
        (Some(1.0), Some(3 + 7), Some(7))
    );
    assert_eq!(m["ep_length"], 7);
    assert_eq!(v["collisions"], serde_json::json!([]));
    assert_eq!(v["blocked"], 1);
}

#[test]
fn replay_reports_collisions_with_their_kind() {
    let dir = TempDir::new().unwrap();
    let inst = write(
        &dir,
        "i.json",
        r#"{"grid": ["...."], "starts": [[0,1],[0,2]], "goals": [[0,3],[0,0]], "max_steps": 4}"#,
    );
    let actions = write(&dir, "a.json", r#"{"actions": [[4, 3]]}"#);
    let v = replay_json(&inst, &actions);
    assert_eq!(
        v["collisions"],
        serde_json::json!([{"step": 1, "agent": 0, "kind": "swap"}, {"step": 1, "agent": 1, "kind": "swap"}])
    );
    assert_eq!(v["stopped_early"], true);
    assert_eq!(
        v["instance"], "i",
        "the file stem names an unnamed instance"
    );
}

#[test]
fn map_gen_is_deterministic_and_replayable() {
    let dir = TempDir::new().unwrap();
    let a = dir.path().join("a.json");
    let b = dir.path().join("b.json");
    for out in [&a, &b] {
        dtzoo()
            .args([
                "map",
                "gen",
                "--kind",
                "maze",
                "--width",
                "15",
                "--height",
                "9",
                "--density",
                "0.3",
                "--agents",
                "6",
                "--seed",
                "5",
                "--name",
                "m",
                "--out",
            ])
            .arg(out)
            .assert()
            .success()
            .stdout(predicate::str::contains("6 agents"));
    }
    assert_eq!(
        fs::read_to_string(&a).unwrap(),
        fs::read_to_string(&b).unwrap()
    );
    let actions = write(&dir, "w.json", r#"{"actions": [[0,0,0,0,0,0]]}"#);
    let v = replay_json(&a, &actions);
    assert_eq!(v["positions"].as_array().unwrap().len(), 2);
}

#[test]
fn map_gen_writes_movingai_files() {
    let dir = TempDir::new().unwrap();
    let map = dir.path().join("r.map");
    let out = dtzoo()
        .args([
            "map", "gen", "--size", "12", "--agents", "4", "--json", "--out",
        ])
        .arg(&map)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(v["agents"], 4);
    assert!(
        fs::read_to_string(&map)
            .unwrap()
            .starts_with("type octile\nheight 12\nwidth 12\nmap\n")
    );
    assert_eq!(
        fs::read_to_string(map.with_extension("scen"))
            .unwrap()
            .lines()
            .count(),
        5
    );
}

#[test]
fn map_gen_refuses_what_does_not_fit() {
    let dir = TempDir::new().unwrap();
    dtzoo()
        .args([
            "map",
            "gen",
            "--size",
            "3",
            "--density",
            "0",
            "--agents",
            "10",
            "--out",
        ])
        .arg(dir.path().join("x.json"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot place 10 agents"));
    dtzoo()
        .args(["map", "gen", "--size", "3", "--agents", "1", "--out"])
        .arg(dir.path().join("x.txt"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains(".json"));
}

/// Each bad input: exit 2, the file's name and what is wrong in the message.
#[test]
fn bad_input_exits_2_and_names_the_problem() {
    let dir = TempDir::new().unwrap();
    let good_actions = write(&dir, "ok-actions.json", r#"{"actions": [[0, 0]]}"#);
    let cases = [
        ("ragged.json", INSTANCE.replace(".#..", ".#."), "ragged"),
        (
            "on-obstacle.json",
            INSTANCE.replace("[[0,0],[0,3]]", "[[1,1],[0,3]]"),
            "obstacle",
        ),
        (
            "shared-start.json",
            INSTANCE.replace("[[0,0],[0,3]]", "[[0,0],[0,0]]"),
            "same start",
        ),
        (
            "unreachable.json",
            INSTANCE.replace("\"....\"", "\"..#.\""),
            "cannot be reached",
        ),
        (
            "truncated.json",
            INSTANCE[..50].to_string(),
            "not valid JSON",
        ),
        (
            "outside.json",
            INSTANCE.replace("[[0,3],[1,0]]", "[[0,3],[5,0]]"),
            "outside",
        ),
    ];
    for (name, text, problem) in cases {
        let inst = write(&dir, name, &text);
        dtzoo()
            .args(["env", "replay", "--instance"])
            .arg(&inst)
            .arg("--actions")
            .arg(&good_actions)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(name).and(predicate::str::contains(problem)));
    }
    let inst = write(&dir, "i.json", INSTANCE);
    let action_cases = [
        (
            "seven.json",
            r#"{"actions": [[0, 7]]}"#,
            "actions[0][1]: 7 is not an action",
        ),
        (
            "negative.json",
            r#"{"actions": [[-1, 0]]}"#,
            "-1 is not an action",
        ),
        (
            "short.json",
            r#"{"actions": [[0]]}"#,
            "1 actions for 2 agents",
        ),
        ("cut.json", r#"{"actions": [[0, 1], [2"#, "not valid JSON"),
    ];
    for (name, text, problem) in action_cases {
        let actions = write(&dir, name, text);
        dtzoo()
            .args(["env", "replay", "--instance"])
            .arg(&inst)
            .arg("--actions")
            .arg(&actions)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(name).and(predicate::str::contains(problem)));
    }
    dtzoo()
        .args([
            "env",
            "replay",
            "--instance",
            "no/such/file.json",
            "--actions",
        ])
        .arg(&good_actions)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no/such/file.json"));
}

/// `dtzoo env bench --json` with `args` (and no least timing), its report.
fn bench_json(args: &[&str]) -> serde_json::Value {
    json_of(&[&["env", "bench", "--min-time", "0", "--json"], args].concat())
}

/// What `dtzoo ARGS` prints, as JSON (it must succeed).
fn json_of(args: &[&str]) -> serde_json::Value {
    let out = dtzoo()
        .args(args)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    serde_json::from_slice(&out).unwrap()
}

#[test]
fn bench_prints_rates() {
    let v = bench_json(&["--agents", "8", "--size", "10", "--steps", "200"]);
    assert!(v["agent_steps_per_s"].as_f64().unwrap() > 0.0);
    assert!(v["agent_steps_per_s_with_obs"].as_f64().unwrap() > 0.0);
    assert!(v["instance_s"].as_f64().unwrap() >= 0.0);
    assert!(v["setup_s"].as_f64().unwrap() >= 0.0);
}

/// `dtzoo zoo bench medium --json` with `args`, its report.
fn acting_bench_json(args: &[&str]) -> serde_json::Value {
    json_of(&[&["zoo", "bench", "medium", "--json"], args].concat())
}

#[test]
fn zoo_bench_times_the_agents_of_the_recommended_preset() {
    let v = acting_bench_json(&["--agents", "16", "--size", "12", "--steps", "3"]);
    assert_eq!(
        (v["agents"].as_u64(), v["steps"].as_u64()),
        (Some(16), Some(3))
    );
    assert_eq!(v["preset"], "decentralised");
    assert!(v["decisions_per_s"].as_f64().unwrap() > 0.0);
    assert!(v["per_step"]["model_s"].as_f64().unwrap() > 0.0);
    dtzoo()
        .args(["zoo", "bench", "medium", "--density", "1.5"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--density"));
}

/// Acting reads each goal's distances around its agent: a whole field per goal would
/// be 1 MB an agent here (4 GB); fields bounded near the agents take a few KB each.
#[test]
#[cfg(target_os = "linux")]
fn acting_memory_does_not_grow_as_agents_times_cells() {
    let v = acting_bench_json(&[
        "--agents",
        "4096",
        "--size",
        "512",
        "--goals-within",
        "16",
        "--steps",
        "2",
        "--window",
        "last:1",
    ]);
    let peak = v["peak_rss_mb"].as_f64().expect("Linux reports the peak");
    assert!(
        peak < 600.0,
        "peak memory {peak} MB for 4,096 agents on 262,144 cells"
    );
}

/// 4,096 agents on a 256x256 map took 1.06 GB when the bench kept one distance field
/// per agent (agents x cells); linear in agents plus cells it needs a few MB.
#[test]
#[cfg(target_os = "linux")]
fn bench_memory_grows_with_agents_plus_cells_not_their_product() {
    let v = bench_json(&["--agents", "4096", "--size", "256", "--steps", "2"]);
    let peak = v["peak_rss_mb"].as_f64().expect("Linux reports the peak");
    assert!(
        peak < 100.0,
        "peak memory {peak} MB for 4,096 agents on 65,536 cells"
    );
}

#[test]
fn usage_errors_exit_2() {
    dtzoo().args(["env", "replay"]).assert().code(2);
    dtzoo().args(["frobnicate"]).assert().code(2);
    dtzoo()
        .args([
            "env",
            "replay",
            "--instance",
            "a",
            "--actions",
            "b",
            "--on-target",
            "explode",
        ])
        .assert()
        .code(2);
}

#[test]
fn help_texts() {
    for args in [
        vec!["--help"],
        vec!["map", "gen", "--help"],
        vec!["env", "replay", "--help"],
        vec!["map", "validate", "--help"],
        vec!["env", "bench", "--help"],
        vec!["expert", "list", "--help"],
        vec!["expert", "solve", "--help"],
        vec!["expert", "bench", "--help"],
        vec!["collect", "--help"],
        vec!["store", "stats", "--help"],
        vec!["store", "merge", "--help"],
        vec!["train", "--help"],
        vec!["zoo", "list", "--help"],
        vec!["zoo", "show", "--help"],
        vec!["zoo", "remove", "--help"],
        vec!["eval", "--help"],
        vec!["compare", "--help"],
        vec!["runs", "--help"],
        vec!["runs", "merge", "--help"],
        vec!["suite", "export", "--help"],
        vec!["render", "--help"],
        vec!["quickstart", "--help"],
        vec!["mine", "--help"],
    ] {
        let out = dtzoo()
            .args(&args)
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        let name = args[..args.len() - 1].join("-");
        insta::assert_snapshot!(
            format!("help-{}", if name.is_empty() { "dtzoo" } else { &name }),
            String::from_utf8(out).unwrap()
        );
    }
}

#[test]
fn validate_judges_plans() {
    let dir = TempDir::new().unwrap();
    let inst = write(&dir, "i.json", INSTANCE);
    let good = write(
        &dir,
        "good.json",
        r#"{"paths": [[[0,0],[0,1],[0,2],[0,3]], [[0,3],[1,3],[1,2],[1,2],[0,2],[0,1],[0,0],[1,0]]], "soc": 10, "makespan": 7}"#,
    );
    let out = dtzoo()
        .args(["map", "validate", "--json", "--instance"])
        .arg(&inst)
        .arg("--solution")
        .arg(&good)
        .assert()
        .success();
    let v: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(
        v,
        serde_json::json!({"valid": true, "soc": 10, "makespan": 7})
    );
    let swap = write(
        &dir,
        "swap.json",
        r#"{"paths": [[[0,0],[0,1],[0,2],[0,3]], [[0,3],[0,2],[0,1],[0,0],[1,0]]], "soc": 7, "makespan": 4}"#,
    );
    let out = dtzoo()
        .args(["map", "validate", "--json", "--instance"])
        .arg(&inst)
        .arg("--solution")
        .arg(&swap)
        .assert()
        .code(1);
    let v: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(v["valid"], false);
    assert!(v["problem"].as_str().unwrap().contains("swap"), "{v}");
    let cut = write(&dir, "cut.json", r#"{"paths": [[[0,0]"#);
    dtzoo()
        .args(["map", "validate", "--instance"])
        .arg(&inst)
        .arg("--solution")
        .arg(&cut)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cut.json"));
}

/// The features cargo resolves for every crate the binary uses, building it alone
/// (`cargo run`: the package dtzoo, no dev-dependencies) or the whole workspace with the
/// tests' dev-dependencies (`cargo test --workspace`, the Python package included).
fn features(with_dev: bool) -> std::collections::BTreeMap<String, String> {
    let (edges, packages) = if with_dev {
        ("normal,build,dev", "--workspace")
    } else {
        ("normal,build", "--package=dtzoo")
    };
    let out = std::process::Command::new(std::env::var("CARGO").unwrap_or("cargo".into()))
        .args([
            "tree",
            packages,
            "--offline",
            "--prefix",
            "none",
            "-e",
            edges,
        ])
        .args(["-f", "{p}|{f}", "--manifest-path"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.trim_end_matches(" (*)").split_once('|'))
        .map(|(p, f)| (p.to_string(), f.to_string()))
        .collect()
}

/// The README's two commands build the dependency graph once: no crate that the binary
/// shares with the tests gets other features under `cargo test` (each such crate, and
/// all above it, burn included, would be compiled again).
#[test]
fn the_binary_and_the_tests_resolve_one_feature_set() {
    let (alone, tested) = (features(false), features(true));
    assert!(alone.keys().any(|p| p.starts_with("burn ")), "{alone:?}");
    let differ: Vec<String> = alone
        .iter()
        .filter(|(p, f)| tested.get(*p) != Some(f))
        .map(|(p, f)| format!("{p}: [{f}] alone, [{}] with the tests", tested[p]))
        .collect();
    assert!(
        differ.is_empty(),
        "ask for these features in Cargo.toml's [dependencies]:\n{}",
        differ.join("\n")
    );
}

/// Commands that do not stop cleanly on Ctrl-C keep the default: the first one ends them.
#[cfg(unix)]
#[test]
fn other_commands_end_on_the_first_ctrl_c() {
    use std::os::unix::process::ExitStatusExt;
    let mut child = common::sigint_default(&["env", "bench", "--min-time", "60"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(300));
    // SAFETY: a signal to our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let started = std::time::Instant::now();
    let status = child.wait().unwrap();
    assert_eq!(status.signal(), Some(libc::SIGINT), "{status:?}");
    // The bench would run 60 s: ending well before, it ended on the signal.
    assert!(started.elapsed() < std::time::Duration::from_secs(40));
}

#[test]
fn an_unknown_recipe_is_refused_with_the_shipped_ones_named() {
    let dir = TempDir::new().unwrap();
    dtzoo()
        .arg("--data-dir")
        .arg(dir.path())
        .args(["collect", "--recipe", "nosuch", "--expert", "lacam"])
        .assert()
        .code(2)
        .stderr(
            predicate::str::contains("nosuch: no such recipe")
                .and(predicate::str::contains("paper"))
                .and(predicate::str::contains("tiny")),
        );
}
