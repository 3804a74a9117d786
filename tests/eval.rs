//! Evaluation end to end with the shipped model: the run store, reproducibility,
//! sampling, resuming a killed run, comparing, rendering, the quickstart.

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::{Value, json};
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

mod common;

fn dtzoo(data: &Path) -> Command {
    let mut c = Command::cargo_bin("dtzoo").expect("the binary is built");
    c.arg("--data-dir").arg(data);
    c
}

fn json(out: &[u8]) -> Value {
    serde_json::from_slice(out).expect("one JSON document")
}

fn eval(data: &Path, args: &[&str]) -> Value {
    succeeds(
        dtzoo(data)
            .args(["eval", "--model", "small", "--acting", "paper", "--json"])
            .args(args),
    )
}

/// What a command that must succeed prints, as JSON.
fn succeeds(cmd: &mut Command) -> Value {
    json(&cmd.assert().success().get_output().stdout)
}

/// What must repeat: everything but the run's id and wall time.
fn figures(mut v: Value) -> Value {
    for k in ["run", "seconds"] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

#[test]
fn a_run_is_stored_reproducible_and_reported() {
    let data = tempfile::tempdir().unwrap();
    let first = eval(data.path(), &["--suite", "random-12", "--limit", "20"]);
    for k in [
        "run",
        "episodes",
        "CSR",
        "ISR",
        "SoC",
        "makespan",
        "CR",
        "by_agents",
    ] {
        assert!(first.get(k).is_some(), "--json has {k}");
    }
    assert_eq!(first["episodes"], 20);
    assert_eq!(first["by_agents"][0]["agents"], 4);
    assert_eq!(first["by_agents"][0]["episodes"], 16);
    assert_eq!(first["by_agents"][1]["episodes"], 4);
    // Every CSR comes with its 95 % interval, which holds it.
    for row in std::iter::once(&first).chain(first["by_agents"].as_array().unwrap()) {
        let (csr, ci) = (row["CSR"].as_f64().unwrap(), &row["CSR_95"]);
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        assert!(
            0.0 <= lo && lo <= csr && csr <= hi && hi <= 1.0 && lo < hi,
            "{row}"
        );
    }
    // The same run again: the same figures, another run id.
    let again = eval(data.path(), &["--suite", "random-12", "--limit", "20"]);
    assert_ne!(first["run"], again["run"]);
    assert_eq!(figures(first.clone()), figures(again));
    // Waves of another size play the same episodes.
    let waves = eval(
        data.path(),
        &["--suite", "random-12", "--limit", "20", "--wave", "3"],
    );
    assert_eq!(first["by_agents"], waves["by_agents"]);
    // Sampling: seeded, so repeatable; another seed, another run.
    let s1 = eval(
        data.path(),
        &[
            "--suite",
            "random-12",
            "--limit",
            "20",
            "--sample",
            "--seed",
            "4",
        ],
    );
    let s2 = eval(
        data.path(),
        &[
            "--suite",
            "random-12",
            "--limit",
            "20",
            "--sample",
            "--seed",
            "4",
        ],
    );
    assert_eq!(figures(s1.clone()), figures(s2));
    assert_eq!(s1["options"]["acting"]["sample"]["sample"], true);
    assert_eq!(
        s1["options"]["overrides"],
        json!(["--sample true", "--seed 4"])
    );

    // The run store lists the runs; compare puts two side by side.
    let out = dtzoo(data.path())
        .args(["runs", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(json(&out).as_array().unwrap().len(), 5);
    let id = first["run"].to_string();
    // Where the run's agent-steps went: every agent-step of every episode counted once,
    // the episodes of each agent count split into failed and solved.
    let out = dtzoo(data.path())
        .args(["runs", "--steps", &id, "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let uses = json(&out);
    let rows = uses["rows"].as_array().unwrap();
    let count = |r: &Value, k: &str| r[k].as_u64().unwrap();
    let keys = [
        "resting",
        "left_goal",
        "closer",
        "away",
        "waited_free",
        "waited_taken",
        "swap",
        "contested",
        "cascade",
        "blocked",
    ];
    for r in rows {
        let sum: u64 = keys.iter().map(|k| count(r, k)).sum();
        assert_eq!(sum, count(r, "agent_steps"), "{r}");
        assert_eq!(count(r, "agent_steps") % count(r, "agents"), 0, "{r}");
    }
    assert_eq!(rows.iter().map(|r| count(r, "episodes")).sum::<u64>(), 20);
    for b in first["by_agents"].as_array().unwrap() {
        let solved: u64 = rows
            .iter()
            .filter(|r| r["agents"] == b["agents"] && r["solved"] == true)
            .map(|r| count(r, "episodes"))
            .sum();
        let csr = b["CSR"].as_f64().unwrap() * b["episodes"].as_f64().unwrap();
        assert_eq!(solved as f64, csr.round(), "{b}");
    }
    dtzoo(data.path())
        .args(["runs", "--steps", &id, "--markdown"])
        .assert()
        .success()
        .stdout(predicate::str::contains("| waited, way free |"));
    dtzoo(data.path())
        .args(["runs", "--steps", "99"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no run 99"));
    let out = dtzoo(data.path())
        .args(["compare", &id, &s1["run"].to_string(), "--markdown"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    assert!(text.starts_with("| agents"), "{text}");
    // A line per agent count and run, then each run's line over all its episodes.
    let lines = |all: bool| {
        text.lines()
            .filter(|l| l.contains("small paper") && l.starts_with("| all") == all)
            .count()
    };
    assert_eq!((lines(false), lines(true)), (4, 2), "{text}");
    let plot = data.path().join("plot.svg");
    dtzoo(data.path())
        .args(["compare", &id, "--json", "--plot"])
        .arg(&plot)
        .assert()
        .success();
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.contains("<svg"));
    for panel in ["CSR", "ISR", "SoC", "makespan"] {
        assert!(
            svg.contains(&format!(">\n{panel}\n</text>")),
            "the {panel} panel"
        );
    }
    // The same figure as a PNG, by the extension: 1200 × 760 pixels.
    let png = data.path().join("plot.png");
    dtzoo(data.path())
        .args(["compare", &id, "--json", "--plot"])
        .arg(&png)
        .assert()
        .success();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let size = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    assert_eq!((size(16), size(20)), (1200, 760));

    // Any episode renders as an animated SVG.
    let out_svg = data.path().join("e.svg");
    let out = dtzoo(data.path())
        .args(["render", "--run", &id, "--episode", "3", "--json", "--out"])
        .arg(&out_svg)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let r = json(&out);
    assert_eq!(r["instance"], "random-12-a4-s3");
    let svg = std::fs::read_to_string(&out_svg).unwrap();
    assert_eq!(svg.matches("<circle").count(), 4);
    // Unknown runs, episodes and suites are bad input.
    dtzoo(data.path())
        .args(["render", "--run", "99", "--episode", "0", "--out"])
        .arg(&out_svg)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no run 99"));
    dtzoo(data.path())
        .args(["render", "--run", &id, "--episode", "500", "--out"])
        .arg(&out_svg)
        .assert()
        .code(2);
    dtzoo(data.path())
        .args(["eval", "--model", "small", "--suite", "nowhere-5"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unknown suite"));
    dtzoo(data.path())
        .args(["eval", "--model", "small", "--suite", "pogema-random:a9"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("[8, 16, 24, 32, 48, 64] agents"));
    dtzoo(data.path())
        .args(["eval", "--model", "small", "--suite", "pogema-random:0"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("a part is `N` (maps)"));
    // The message names the bad value, or for a rule that fires after 0 steps (for every
    // agent at every step) the flag.
    for (flag, bad, named) in [
        ("--clock", "cap:soon", "cap:soon"),
        ("--window", "all", "all"),
        ("--target", "far", "far"),
        ("--yield-after", "0", "--yield-after"),
        ("--back-off-after", "0", "--back-off-after"),
        ("--detour-after", "0", "--detour-after"),
        ("--detour-narrow", "0", "--detour-narrow"),
        // Refinements of detours need detours.
        ("--detour-memory", "3", "--detour-after"),
        ("--target-offset", "nan", "--target-offset"),
    ] {
        dtzoo(data.path())
            .args([
                "eval",
                "--model",
                "small",
                "--acting",
                "paper",
                "--suite",
                "random-10",
                flag,
                bad,
            ])
            .assert()
            .code(2)
            .stderr(predicate::str::contains(named));
    }
}

/// An offset raises shortest-path targets, so it has none to raise with a fixed one.
#[test]
fn a_target_offset_needs_a_shortest_path_target() {
    let data = tempfile::tempdir().unwrap();
    dtzoo(data.path())
        .args(["eval", "--model", "small", "--suite", "random-10"])
        .args(["--target", "12", "--target-offset", "5"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not a fixed --target"));
    // Negative offsets are numbers, not flags; the run keeps its offset.
    let out = dtzoo(data.path())
        .args([
            "eval",
            "--model",
            "small",
            "--suite",
            "random-10",
            "--limit",
            "2",
        ])
        .args(["--target", "replan", "--target-offset", "-2.5", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(
        json(&out)["options"]["acting"]["target"]["target_offset"],
        -2.5
    );
}

/// The return-to-go on a goal is a `replan` target's; the run keeps it as its text.
#[test]
fn an_on_goal_target_needs_replanned_targets() {
    let data = tempfile::tempdir().unwrap();
    dtzoo(data.path())
        .args([
            "eval",
            "--model",
            "small",
            "--suite",
            "random-10",
            "--acting",
            "paper",
        ])
        .args(["--on-goal-target", "crowded:19.7"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--target replan"));
    dtzoo(data.path())
        .args(["eval", "--model", "small", "--suite", "random-10"])
        .args(["--target", "replan", "--on-goal-target", "sometimes:3"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("rest, crowded:R or always:R"));
    let run = eval(
        data.path(),
        &[
            "--suite",
            "random-10",
            "--limit",
            "2",
            "--target",
            "replan",
            "--on-goal-target",
            "crowded:19.7",
        ],
    );
    assert_eq!(
        run["options"]["acting"]["target"]["on_goal_target"],
        "crowded:19.7"
    );
}

/// Cancelled moves in a run, from `runs --steps`.
fn cancelled(data: &Path, run: &Value) -> u64 {
    let out = dtzoo(data)
        .args(["runs", "--steps", &run.to_string(), "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    json(&out)["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            ["swap", "contested", "cascade", "blocked"]
                .iter()
                .map(|k| r[k].as_u64().unwrap())
                .sum::<u64>()
        })
        .sum()
}

/// The shield's joint actions have no conflict, so the simulator cancels no move where
/// the same agents unshielded collide; a run keeps its shield in canonical spelling, and
/// compare labels it.
#[test]
fn a_shielded_run_cancels_no_move_and_keeps_its_shield() {
    let data = tempfile::tempdir().unwrap();
    let suite = [
        "--suite",
        "random-12",
        "--limit",
        "24",
        "--target",
        "replan",
    ];
    let bare = eval(data.path(), &suite);
    assert!(
        cancelled(data.path(), &bare["run"]) > 0,
        "the suite has collisions"
    );
    for (ranking, stored) in [
        ("policy", "policy"),
        ("blend:1.0", "blend:1"),
        ("distance", "distance"),
    ] {
        let mut args = suite.to_vec();
        args.extend([
            "--shield",
            "pibt+away+swap",
            "--shield-ranking",
            ranking,
            "--seed",
            "9",
        ]);
        let run = eval(data.path(), &args);
        assert_eq!(cancelled(data.path(), &run["run"]), 0, "{ranking}");
        let shield = &run["options"]["acting"]["shield"];
        assert_eq!(shield["shield"], "pibt+swap+away");
        assert_eq!(shield["shield_ranking"], stored);
        // A ranking at random draws from the seed, so the run keeps it (others store 0).
        assert_eq!(
            run["options"]["acting"]["seed"],
            if ranking == "distance" { 9 } else { 0 }
        );
    }
    let out = dtzoo(data.path())
        .args(["compare", "1", "3", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let compared = json(&out);
    let label = compared["columns"][1]["label"].as_str().unwrap();
    assert!(
        label.starts_with("small paper, ")
            && label.contains("--shield pibt+swap+away")
            && label.contains("--shield-ranking blend:1"),
        "{label}"
    );
    // Unknown shields and rankings, and a ranking without a shield, are refused.
    for args in [
        vec!["--shield", "cbs"],
        vec!["--shield", "pibt+swap", "--shield-ranking", "blend:-1"],
        vec!["--shield-ranking", "distance"],
    ] {
        dtzoo(data.path())
            .args(["eval", "--model", "small", "--suite", "random-10"])
            .args(&args)
            .assert()
            .code(2)
            .stderr(predicate::str::contains("--shield"));
    }
}

/// Episodes of run `run` in the run store so far (0 before the store exists).
/// The shards of a suite, played in three data folders (as a job array's tasks would)
/// and merged, are the unsharded run: the same figures and every action the same.
#[test]
fn sharded_parts_merge_into_the_whole_run() {
    let root = tempfile::tempdir().unwrap();
    let dir = |name: &str| root.path().join(name);
    let args = ["--suite", "random-12", "--limit", "20"];
    let whole = eval(&dir("a"), &args);
    let mut parts = Vec::new();
    for (k, folder) in [(1, "b"), (2, "c"), (3, "a")] {
        let shard = format!("{k}/3");
        let part = eval(&dir(folder), &[&args[..], &["--shard", &shard]].concat());
        assert_eq!(part["options"]["shard"], shard.as_str());
        parts.push(part["episodes"].as_u64().unwrap());
    }
    assert_eq!(parts, [7, 7, 6]);
    let b = dir("b").join("runs.db");
    let c = format!("{}:1", dir("c").join("runs.db").display());
    let merged = succeeds(
        dtzoo(&dir("a"))
            .args(["runs", "merge", "2", "--json"])
            .arg(&b)
            .arg(&c),
    );
    let report = merged["report"].clone();
    assert_eq!(report["run"], 3);
    assert!(report["options"].get("shard").is_none(), "{report}");
    assert_eq!(
        actions(&dir("a"), &whole["run"]),
        actions(&dir("a"), &report["run"])
    );
    assert_eq!(figures(whole), figures(report));
    // A part missing, or given twice, is refused and merges nothing.
    for (parts, why) in [(vec!["2"], "missing"), (vec!["2", "2"], "twice")] {
        dtzoo(&dir("a"))
            .args(["runs", "merge"])
            .args(&parts)
            .arg(&b)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(why));
    }
    assert_eq!(episodes_stored(&dir("a"), 4), 0);
    // A shard is part of the run: --resume plays it, so it is not given again.
    dtzoo(&dir("a"))
        .args(["eval", "--resume", "2", "--shard", "1/2"])
        .assert()
        .code(2);
}

fn episodes_stored(data: &Path, run: i64) -> i64 {
    rusqlite::Connection::open(data.join("runs.db"))
        .and_then(|c| {
            c.query_row("SELECT count(*) FROM episodes WHERE run = ?1", [run], |r| {
                r.get(0)
            })
        })
        .unwrap_or(0)
}

/// A run killed part-way keeps the episodes of its finished waves; `--resume` plays
/// the rest, and the whole equals an uninterrupted run.
#[cfg(unix)]
#[test]
fn a_killed_run_resumes_to_the_uninterrupted_result() {
    let data = tempfile::tempdir().unwrap();
    let args = ["--suite", "random-16", "--wave", "1"];
    let whole = eval(data.path(), &args);
    let bin = assert_cmd::cargo::cargo_bin("dtzoo");
    let mut child = std::process::Command::new(bin)
        .arg("--data-dir")
        .arg(data.path())
        .args(["eval", "--model", "small", "--acting", "paper", "--json"])
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let count = || episodes_stored(data.path(), 2);
    let started = Instant::now();
    while count() < 3 && started.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let stored = count();
    assert!(
        stored >= 3 && stored < whole["episodes"].as_i64().unwrap(),
        "{stored} stored"
    );
    let out = dtzoo(data.path())
        .args(["runs", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(json(&out)[1]["status"], "running");
    let out = dtzoo(data.path())
        .args(["eval", "--resume", "2", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let resumed = json(&out);
    assert_eq!(resumed["run"], 2);
    assert_eq!(figures(whole), figures(resumed));
}

/// `dtzoo command args` on `data`, spawned to be interrupted (stderr piped).
#[cfg(unix)]
fn interruptible(data: &Path, command: &[&str], args: &[&str]) -> std::process::Child {
    common::sigint_default(command)
        .arg("--data-dir")
        .arg(data)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Ctrl-C: the waves in flight are stored, the command says how to resume and exits
/// 130, and the printed command finishes the run as if it had not stopped.
#[cfg(unix)]
#[test]
fn ctrl_c_stores_the_waves_in_flight_and_prints_the_resume_command() {
    let data = tempfile::tempdir().unwrap();
    let args = ["--suite", "random-16", "--wave", "1"];
    let whole = eval(data.path(), &args);
    let child = interruptible(
        data.path(),
        &["eval", "--model", "small", "--acting", "paper", "--json"],
        &args,
    );
    let count = || episodes_stored(data.path(), 2);
    common::wait_until(|| count() >= 2);
    let command = common::interrupt(child);
    let stored = count();
    assert!(
        stored < whole["episodes"].as_i64().unwrap(),
        "{stored} stored: stopped early"
    );
    assert!(
        command.ends_with(&["eval".into(), "--resume".into(), "2".into()]),
        "{command:?}"
    );
    let resumed = common::resume(&command, &["--json"]);
    assert_eq!(figures(whole), figures(json(&resumed.stdout)));
}

/// Ctrl-C on `compare --variants`, which evaluates what is missing: exit 130, the run
/// in flight `stopped` (not left `running`), and the same compare again goes on with
/// that run, which ends as an uninterrupted evaluation does.
#[cfg(unix)]
#[test]
fn ctrl_c_on_compare_stops_its_run_and_the_same_compare_goes_on() {
    let data = tempfile::tempdir().unwrap();
    let args = ["--suite", "random-16", "--wave", "1", "--acting", "paper"];
    let child = interruptible(data.path(), &["compare", "--variants", "small"], &args);
    common::wait_until(|| episodes_stored(data.path(), 1) >= 2);
    let command = common::interrupt(child);
    assert!(command.contains(&"compare".to_string()), "{command:?}");
    let status = || -> String {
        rusqlite::Connection::open(data.path().join("runs.db"))
            .unwrap()
            .query_row("SELECT status FROM runs WHERE id = 1", [], |r| r.get(0))
            .unwrap()
    };
    assert_eq!(status(), "stopped");
    let out = common::resume(&command, &["--json"]);
    let compared = json(&out.stdout);
    assert_eq!(
        compared["runs"],
        serde_json::json!([1]),
        "the stopped run went on"
    );
    assert_eq!(status(), "done");
    let fresh = tempfile::tempdir().unwrap();
    let whole = succeeds(
        dtzoo(fresh.path())
            .args(["compare", "--variants", "small", "--json"])
            .args(args),
    );
    assert_eq!(compared["columns"], whole["columns"]);
}

/// A disk that fills up mid-run (a file-size limit stands in for it): exit 2 naming
/// the folder, the run `stopped` with its whole waves, and the same command, once there
/// is room, goes on with that run to what an uninterrupted one gives.
#[cfg(unix)]
#[test]
fn a_full_disk_stops_eval_with_exit_2_and_the_same_command_goes_on() {
    let data = tempfile::tempdir().unwrap();
    let dir = data.path().to_str().unwrap();
    // The shipped zoo unpacked first: only the run store meets the limit.
    succeeds(dtzoo(data.path()).args(["zoo", "list", "--json"]));
    let args = [
        "--data-dir",
        dir,
        "eval",
        "--model",
        "small",
        "--acting",
        "paper",
        "--suite",
        "pogema-random:8",
        "--json",
    ];
    let stderr = common::fails_for_want_of_room(&args, 300_000);
    assert!(
        stderr.contains("the disk is full") && stderr.contains(dir),
        "{stderr}"
    );
    let stored = episodes_stored(data.path(), 1);
    assert!(
        stored > 0 && stored < 48,
        "{stored} episodes before the disk filled"
    );
    let resumed = json(&common::resume(&args.map(String::from), &[]).stdout);
    assert_eq!(
        resumed["run"], 1,
        "the same command went on with the stopped run"
    );
    let fresh = tempfile::tempdir().unwrap();
    let whole = eval(fresh.path(), &["--suite", "pogema-random:8"]);
    assert_eq!(figures(resumed), figures(whole));
}

/// Two evaluations writing one run store at once: each run whole, none mixed up.
#[test]
fn two_evals_at_once_share_the_run_store() {
    let data = tempfile::tempdir().unwrap();
    let bin = assert_cmd::cargo::cargo_bin("dtzoo");
    let spawn = |suite: &str| {
        std::process::Command::new(&bin)
            .arg("--data-dir")
            .arg(data.path())
            .args([
                "eval", "--model", "small", "--acting", "paper", "--json", "--wave", "1",
                "--suite", suite,
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn("random-12"), spawn("random-16"));
    let mut runs = Vec::new();
    for child in [a, b] {
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        runs.push(json(&out.stdout));
    }
    let ids: std::collections::BTreeSet<i64> =
        runs.iter().map(|r| r["run"].as_i64().unwrap()).collect();
    assert_eq!(ids.len(), 2, "two runs");
    for r in &runs {
        let suite = r["suite"].as_str().unwrap().to_string();
        let alone = eval(data.path(), &["--suite", &suite, "--wave", "1"]);
        assert_eq!(figures(r.clone()), figures(alone), "{suite}");
        let stored: i64 = rusqlite::Connection::open(data.path().join("runs.db"))
            .unwrap()
            .query_row(
                "SELECT count(*) FROM episodes WHERE run = ?1",
                [r["run"].as_i64().unwrap()],
                |row| row.get(0),
            )
            .unwrap();
        assert_eq!(
            stored,
            r["episodes"].as_i64().unwrap(),
            "{suite}: each episode once"
        );
    }
}

#[test]
fn the_quickstart_runs_the_pipeline_and_compares() {
    let data = tempfile::tempdir().unwrap();
    let out = dtzoo(data.path())
        .args(["quickstart", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let v = json(&out);
    let cols = v["columns"].as_array().unwrap();
    let labels: Vec<&str> = cols.iter().map(|c| c["label"].as_str().unwrap()).collect();
    assert_eq!(labels.len(), 4, "{labels:?}");
    // The model trained here acts as the paper's agents; the shipped one plays its
    // card's presets: the paper's, the recommended one, the shielded one.
    assert_eq!(
        labels,
        [
            "quickstart-tiny paper (run 1)",
            "small paper (run 2)",
            "small decentralised (run 3)",
            "small shielded (run 4)"
        ]
    );
    assert!(data.path().join("runs.db").is_file());
}

/// `compare --variants A,B --suite S` evaluates each model that has no run on S with
/// these acting options, then reuses those runs; the acting options label the columns.
#[test]
fn variants_compare_in_one_command_and_reuse_their_runs() {
    let data = tempfile::tempdir().unwrap();
    let compare = || {
        let out = dtzoo(data.path())
            .args([
                "compare",
                "--variants",
                "small,small-paper",
                "--suite",
                "random-12",
                "--limit",
                "4",
                "--acting",
                "paper",
                "--target",
                "replan",
                "--target-offset",
                "5",
                "--yield-after",
                "2",
                "--back-off-after",
                "3",
                "--detour-after",
                "6",
                "--detour-penalty",
                "5",
                "--detour-narrow",
                "2",
                "--detour-memory",
                "3",
                "--clock",
                "cap:64",
                "--json",
            ])
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        json(&out)
    };
    let first = compare();
    let runs = first["runs"].as_array().unwrap().clone();
    assert_eq!(runs.len(), 2);
    // The second run paired with the first, episode by episode.
    let paired = &first["paired"][0];
    assert_eq!((&paired["run"], &paired["against"]), (&runs[1], &runs[0]));
    let p = &paired["comparison"];
    assert_eq!(p["episodes"], 4);
    let (lo, d, hi) = (
        p["difference_95"][0].as_f64().unwrap(),
        p["difference"].as_f64().unwrap(),
        p["difference_95"][1].as_f64().unwrap(),
    );
    assert!(lo <= d && d <= hi, "{p}");
    let labels: Vec<&str> = first["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["label"].as_str().unwrap())
        .collect();
    assert!(labels[0].starts_with("small paper, ") && labels[1].starts_with("small-paper paper, "));
    assert!(
        labels.iter().all(|l| l.contains("--target replan")
            && l.contains("--target-offset 5")
            && l.contains("--yield-after 2")
            && l.contains("--back-off-after 3")
            && l.contains("--detour-after 6")
            && l.contains("--detour-penalty 5")
            && l.contains("--detour-narrow 2")
            && l.contains("--detour-memory 3")
            && l.contains("--clock cap:64")),
        "{labels:?}"
    );
    // The second time nothing is evaluated: the same runs.
    assert_eq!(compare()["runs"].as_array().unwrap(), &runs);
    let out = dtzoo(data.path())
        .args(["runs", "--json"])
        .output()
        .unwrap();
    assert_eq!(json(&out.stdout).as_array().unwrap().len(), 2);
    // Several suites: a comparison each, the runs there reused, the missing evaluated.
    let both = succeeds(
        dtzoo(data.path())
            .args([
                "compare",
                "--variants",
                "small,small-paper",
                "--acting",
                "paper",
            ])
            .args([
                "--suite",
                "random-12",
                "--suite",
                "maze-12",
                "--limit",
                "4",
                "--json",
            ]),
    );
    let suites = both["suites"].as_array().unwrap().clone();
    let names: Vec<&str> = suites
        .iter()
        .map(|s| s["suite"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["random-12", "maze-12"]);
    for s in &suites {
        assert_eq!(s["comparison"]["runs"].as_array().unwrap().len(), 2);
    }
    // Each model's runs joined over the suites: one column of 8 episodes, paired.
    let joined = &both["joined"];
    let groups = joined["runs"].as_array().unwrap().clone();
    let group = |i: usize| -> Vec<Value> {
        suites
            .iter()
            .map(|s| s["comparison"]["runs"][i].clone())
            .collect()
    };
    assert_eq!(groups, [Value::from(group(0)), Value::from(group(1))]);
    assert_eq!(joined["columns"][1]["all"]["episodes"], 8);
    assert_eq!(joined["paired"][0]["comparison"]["episodes"], 8);
    // The same from run ids joined with `+`, in any order; one model's runs only.
    let ids = |i: usize| -> Vec<String> { group(i).iter().map(|v| v.to_string()).collect() };
    let by_hand = succeeds(dtzoo(data.path()).args([
        "compare",
        &ids(0).join("+"),
        &format!("{}+{}", ids(1)[1], ids(1)[0]),
        "--json",
    ]));
    assert_eq!(
        by_hand["paired"][0]["comparison"],
        joined["paired"][0]["comparison"]
    );
    for key in ["rows", "all"] {
        assert_eq!(by_hand["columns"][1][key], joined["columns"][1][key]);
    }
    let mixed = dtzoo(data.path())
        .args(["compare", &format!("{}+{}", ids(0)[0], ids(1)[1])])
        .assert()
        .code(2);
    let err = String::from_utf8_lossy(&mixed.get_output().stderr).into_owned();
    assert!(err.contains("one model"), "{err}");
    let out = dtzoo(data.path())
        .args(["runs", "--json"])
        .output()
        .unwrap();
    assert_eq!(json(&out.stdout).as_array().unwrap().len(), 6);
}

/// A suite given twice to `compare --variants` is refused before anything is evaluated.
#[test]
fn a_suite_given_twice_is_refused_before_any_evaluation() {
    let data = tempfile::tempdir().unwrap();
    let out = dtzoo(data.path())
        .args(["compare", "--variants", "small", "--suite", "random-12"])
        .args(["--suite", "random-12", "--limit", "2"])
        .assert()
        .code(2);
    let err = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    assert!(err.contains("--suite random-12 is given twice"), "{err}");
    assert!(
        !data.path().join("runs.db").exists(),
        "nothing was evaluated"
    );
}

/// On a POGEMA suite, compare shows the published rows that ship with dtzoo, with no
/// file from outside the repository; --baselines adds rows, --no-baselines hides them.
#[test]
fn compare_shows_the_shipped_published_rows_on_pogema_suites() {
    let data = tempfile::tempdir().unwrap();
    let run = eval(data.path(), &["--suite", "random-12", "--limit", "2"])["run"].to_string();
    // A run on POGEMA's random suite, as far as compare can tell.
    rusqlite::Connection::open(data.path().join("runs.db"))
        .unwrap()
        .execute("UPDATE runs SET pogema = 'random' WHERE id = ?1", [&run])
        .unwrap();
    let compare = |extra: &[&str]| -> Value {
        let out = dtzoo(data.path())
            .args(["compare", &run, "--json"])
            .args(extra)
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        json(&out)
    };
    let labels = |v: &Value| -> Vec<String> {
        v["baselines"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["label"].as_str().unwrap().to_string())
            .collect()
    };
    let shipped = compare(&[]);
    assert_eq!(
        labels(&shipped),
        [
            "DCC (published)",
            "EPH (published)",
            "LaCAM (published)",
            "MAMBA (published)",
            "MAPF-GPT-2M (published)",
            "MAPF-GPT-85M (published)",
            "MAPF-GPT-DDG-2M (published)",
            "SCRIMP (published)"
        ]
    );
    // Each column says what its agents share: the run's preset has no shield or LLM.
    let setting = |v: &Value, key: &str, i: usize| v[key][i]["setting"].as_str().map(String::from);
    assert_eq!(
        setting(&shipped, "columns", 0).as_deref(),
        Some("decentralised")
    );
    assert_eq!(
        setting(&shipped, "baselines", 2).as_deref(),
        Some("centralised")
    );
    assert_eq!(
        setting(&shipped, "baselines", 7).as_deref(),
        Some("neighbours")
    );
    assert!(labels(&compare(&["--no-baselines"])).is_empty());
    let extra = data.path().join("mine.csv");
    std::fs::write(
        &extra,
        "suite,algorithm,num_agents,maps,CSR,SoC,makespan\nrandom,Mine,8,128,0.5,100,20\n",
    )
    .unwrap();
    let more = compare(&["--baselines", extra.to_str().unwrap()]);
    assert!(
        labels(&more).contains(&"Mine (published)".to_string()),
        "{:?}",
        labels(&more)
    );
    assert_eq!(labels(&more).len(), 9);
}

/// Each stored episode's actions of a run.
fn actions(data: &Path, run: &Value) -> Vec<Vec<u8>> {
    let c = rusqlite::Connection::open_with_flags(
        data.join("runs.db"),
        rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY,
    )
    .unwrap();
    let mut q = c
        .prepare("SELECT actions FROM episodes WHERE run = ?1 ORDER BY episode")
        .unwrap();
    q.query_map([run.as_i64().unwrap()], |r| r.get(0))
        .unwrap()
        .map(Result::unwrap)
        .collect()
}

/// With no acting flag a zoo model plays its card's recommended preset, which is the
/// card's options as flags; `--acting` picks another preset, flags change a preset's
/// values and the label says which; an unknown preset names the known ones.
#[test]
fn a_model_plays_its_cards_preset_unless_told_otherwise() {
    let data = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        let eval = [
            "eval",
            "--model",
            "small",
            "--suite",
            "random-10",
            "--limit",
            "12",
        ];
        succeeds(dtzoo(data.path()).args(eval).args(args).arg("--json"))
    };
    let card = run(&[]);
    assert_eq!(card["options"]["preset"], "decentralised");
    assert_eq!(card["options"]["overrides"], json!([]));
    let flags = run(&[
        "--acting",
        "paper",
        "--target",
        "replan",
        "--target-offset",
        "5",
        "--mask-walls",
        "--unstick-after",
        "4",
        "--yield-after",
        "4",
        "--unstick-temperature",
        "2",
        "--clock",
        "cap:64",
        "--detour-after",
        "8",
        "--detour-narrow",
        "2",
        "--detour-memory",
        "3",
    ]);
    assert_eq!(flags["options"]["acting"], card["options"]["acting"]);
    assert_eq!(
        actions(data.path(), &flags["run"]),
        actions(data.path(), &card["run"])
    );
    let paper = run(&["--acting", "paper"]);
    assert_ne!(
        actions(data.path(), &paper["run"]),
        actions(data.path(), &card["run"])
    );
    let changed = run(&["--yield-after", "off", "--mask-walls", "false"]);
    assert_eq!(
        changed["options"]["overrides"],
        json!(["--mask-walls false", "--yield-after off"])
    );
    let compared =
        succeeds(dtzoo(data.path()).args(["compare", &changed["run"].to_string(), "--json"]));
    let label = compared["columns"][0]["label"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        label.starts_with("small decentralised, --mask-walls false, --yield-after off (run"),
        "{label}"
    );
    dtzoo(data.path())
        .args([
            "eval",
            "--model",
            "small",
            "--suite",
            "random-10",
            "--acting",
            "best",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("decentralised, paper, shielded"));
}

/// The agents' play, pinned: each shipped model with each preset of its card on six
/// generated episodes (random and maze maps, 8 to 32 agents), every episode's actions
/// as a digest. A change that alters one action of one agent anywhere here changes the
/// snapshot (`cargo insta review` shows which episodes); a refactor must leave it as is.
#[test]
fn the_agents_play_as_pinned() {
    use sha2::{Digest, Sha256};
    let data = tempfile::tempdir().unwrap();
    let suite = data.path().join("pinned");
    std::fs::create_dir(&suite).unwrap();
    for (kind, size, agents, seed) in [
        ("random", "16", "8", "1"),
        ("random", "20", "16", "2"),
        ("random", "20", "32", "3"),
        ("maze", "16", "8", "4"),
        ("maze", "16", "16", "5"),
        ("maze", "20", "24", "6"),
    ] {
        let file = suite.join(format!("{kind}-{size}-a{agents}.json"));
        dtzoo(data.path())
            .args([
                "map", "gen", "--kind", kind, "--size", size, "--agents", agents,
            ])
            .args(["--seed", seed, "--out"])
            .arg(&file)
            .assert()
            .success();
    }
    let suite = suite.to_str().unwrap();
    let play = |model: &str, args: &[&str]| {
        let eval = ["eval", "--model", model, "--suite", suite, "--json"];
        let run = succeeds(dtzoo(data.path()).args(eval).args(args));
        let digests: Vec<String> = actions(data.path(), &run["run"])
            .iter()
            .map(|a| format!("{:x}", Sha256::digest(a))[..10].to_string())
            .collect();
        format!(
            "CSR {:.3} SoC {:.1} LLM {} | {}\n",
            run["CSR"].as_f64().unwrap(),
            run["SoC"].as_f64().unwrap(),
            run["llm_calls"],
            digests.join(" ")
        )
    };
    let mut pinned = String::new();
    for model in ["small", "medium"] {
        for preset in ["paper", "decentralised", "shielded"] {
            pinned += &format!("{model} {preset}: {}", play(model, &["--acting", preset]));
        }
    }
    // The card's rules around no model: the shortest-path proposer.
    let no_dt = play(
        "medium",
        &["--acting", "decentralised", "--moves", "shortest-path"],
    );
    pinned += &format!("medium decentralised, no DT: {no_dt}");
    // The oracle taking over, a lever like the others.
    let oracle = play(
        "small",
        &["--acting", "paper", "--llm", "oracle", "--llm-after", "16"],
    );
    pinned += &format!("small paper + oracle: {oracle}");
    insta::assert_snapshot!("pinned-play", pinned);
}
