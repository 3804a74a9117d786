//! `dtzoo expert ...` end to end: listing, solving with every built-in, budgets, and
//! external commands that work, crash, print garbage, lie or overrun.

use assert_cmd::Command;
use predicates::prelude::*;
use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tempfile::TempDir;

fn dtzoo() -> Command {
    Command::cargo_bin("dtzoo").expect("the binary is built")
}

const INSTANCE: &str = r#"{"name": "pocket", "grid": ["..#..", "....."], "starts": [[1,0],[1,4]], "goals": [[1,4],[1,0]], "max_steps": 32}"#;
const NO_PLAN: &str = r#"{"name": "corridor", "grid": ["...."], "starts": [[0,0],[0,3]], "goals": [[0,3],[0,0]], "max_steps": 32}"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    fs::write(&path, text).unwrap();
    path
}

fn script(dir: &Path, name: &str, body: &str) -> PathBuf {
    let path = write(dir, name, &format!("#!/bin/sh\n{body}\n"));
    fs::set_permissions(&path, fs::Permissions::from_mode(0o755)).unwrap();
    path
}

fn json(out: &[u8]) -> serde_json::Value {
    serde_json::from_slice(out).expect("one JSON document")
}

#[test]
fn lists_the_builtins_and_manifests() {
    let dir = TempDir::new().unwrap();
    let out = dtzoo()
        .args(["expert", "list", "--json", "--plugins"])
        .arg(dir.path())
        .assert()
        .success();
    let names: Vec<String> = json(&out.get_output().stdout)
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(names, ["lacam", "lacam-first", "cbs", "odrmstar"]);
    write(
        dir.path(),
        "mine.toml",
        "name = \"mine\"\ncommand = [\"./mine.sh\", \"--fast\"]\ndescription = \"my solver\"\n",
    );
    let out = dtzoo()
        .args(["expert", "list", "--json", "--plugins"])
        .arg(dir.path())
        .assert()
        .success();
    let list = json(&out.get_output().stdout);
    let mine = &list.as_array().unwrap()[4];
    assert_eq!(
        (
            mine["name"].as_str(),
            mine["kind"].as_str(),
            mine["guarantee"].as_str()
        ),
        (Some("mine"), Some("external"), Some("unknown"))
    );
}

#[test]
fn every_builtin_solves_and_its_plan_validates() {
    let dir = TempDir::new().unwrap();
    let inst = write(dir.path(), "i.json", INSTANCE);
    let mut socs = Vec::new();
    for expert in [
        "lacam",
        "lacam-first",
        "cbs",
        "odrmstar",
        "odrmstar:eps=2",
        "lacam:seed=3,lns=false",
    ] {
        let sol = dir.path().join(format!("{expert}.sol.json"));
        let out = dtzoo()
            .args([
                "expert",
                "solve",
                "--json",
                "--time-limit",
                "0.5",
                "--expert",
                expert,
                "--instance",
            ])
            .arg(&inst)
            .arg("--out")
            .arg(&sol)
            .assert()
            .success();
        let v = json(&out.get_output().stdout);
        assert!(v["runtime_ms"].as_f64().unwrap() >= 0.0);
        assert!(v["paths"].as_array().unwrap().len() == 2);
        dtzoo()
            .args(["map", "validate", "--instance"])
            .arg(&inst)
            .arg("--solution")
            .arg(&sol)
            .assert()
            .success();
        socs.push((expert, v["soc"].as_u64().unwrap()));
    }
    let optimal = socs.iter().find(|(e, _)| *e == "cbs").unwrap().1;
    assert_eq!(
        socs.iter().find(|(e, _)| *e == "odrmstar").unwrap().1,
        optimal
    );
    assert!(socs.iter().all(|&(_, s)| s >= optimal), "{socs:?}");
}

#[test]
fn a_budget_ends_in_a_typed_failure_on_time() {
    let dir = TempDir::new().unwrap();
    let inst = write(dir.path(), "i.json", NO_PLAN);
    for expert in ["cbs", "odrmstar", "lacam-first"] {
        let started = Instant::now();
        let out = dtzoo()
            .args([
                "expert",
                "solve",
                "--time-limit",
                "0.5",
                "--expert",
                expert,
                "--instance",
            ])
            .arg(&inst)
            .assert()
            .code(1);
        let stderr = String::from_utf8_lossy(&out.get_output().stderr).to_string();
        assert!(stderr.contains("corridor"), "{stderr}");
        // The search has no end of its own here: only its limit stops it. The bound
        // tells a stop from a hang on any machine, however loaded.
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "{expert} did not stop: {:?}",
            started.elapsed()
        );
    }
}

#[test]
fn bad_names_options_and_manifests_exit_2() {
    let dir = TempDir::new().unwrap();
    let inst = write(dir.path(), "i.json", INSTANCE);
    let solve = |expert: &str| {
        dtzoo()
            .args(["expert", "solve", "--expert", expert, "--instance"])
            .arg(&inst)
            .arg("--plugins")
            .arg(dir.path())
            .assert()
    };
    solve("nosuch")
        .code(2)
        .stderr(predicate::str::contains("unknown expert").and(predicate::str::contains("lacam")));
    solve("odrmstar:eps=0.5")
        .code(2)
        .stderr(predicate::str::contains("at least 1"));
    solve("cbs:colour=red")
        .code(2)
        .stderr(predicate::str::contains("unknown option"));
    solve("cmd:/no/such/solver")
        .code(2)
        .stderr(predicate::str::contains("/no/such/solver"));
    write(dir.path(), "broken.toml", "name = 3\n");
    solve("cbs")
        .code(2)
        .stderr(predicate::str::contains("broken.toml"));
}

#[test]
fn external_commands_are_run_checked_and_killed() {
    let dir = TempDir::new().unwrap();
    let inst = write(dir.path(), "i.json", INSTANCE);
    let bin = assert_cmd::cargo::cargo_bin("dtzoo");
    // A good one: dtzoo's own CBS behind the external protocol (instance on stdin).
    let good = script(
        dir.path(),
        "good.sh",
        &format!(
            "exec {} expert solve --expert cbs --instance /dev/stdin --json",
            bin.display()
        ),
    );
    let run = |solver: &Path, limit: &str| {
        dtzoo()
            .args([
                "expert",
                "solve",
                "--json",
                "--time-limit",
                limit,
                "--instance",
            ])
            .arg(&inst)
            .arg("--expert")
            .arg(format!("cmd:{}", solver.display()))
            .assert()
    };
    let out = run(&good, "5").success();
    let direct = dtzoo()
        .args(["expert", "solve", "--json", "--expert", "cbs", "--instance"])
        .arg(&inst)
        .assert()
        .success();
    assert_eq!(
        json(&out.get_output().stdout)["soc"],
        json(&direct.get_output().stdout)["soc"]
    );
    let crash = script(
        dir.path(),
        "crash.sh",
        "echo 'segfault, sort of' >&2; exit 3",
    );
    run(&crash, "5").code(1).stderr(
        predicate::str::contains("failed").and(predicate::str::contains("segfault, sort of")),
    );
    let garbage = script(
        dir.path(),
        "garbage.sh",
        "cat > /dev/null; echo 'here is your plan: go left'",
    );
    run(&garbage, "5")
        .code(1)
        .stderr(predicate::str::contains("no solution JSON"));
    let liar = script(
        dir.path(),
        "liar.sh",
        r#"cat > /dev/null; echo '{"paths": [[[1,0],[1,4]], [[1,4],[1,0]]], "soc": 2, "makespan": 1}'"#,
    );
    run(&liar, "5")
        .code(1)
        .stderr(predicate::str::contains("invalid").and(predicate::str::contains("jumps")));
    let slow = script(dir.path(), "slow.sh", "sleep 30");
    let started = Instant::now();
    run(&slow, "0.5")
        .code(1)
        .stderr(predicate::str::contains("time limit"));
    // The command would sleep 30 s: ending well before that, it was killed at its limit.
    assert!(
        started.elapsed() < Duration::from_secs(20),
        "not killed: {:?}",
        started.elapsed()
    );
    // Registered by a manifest, relative to it, with arguments.
    write(
        dir.path(),
        "mine.toml",
        "name = \"mine\"\ncommand = [\"./good.sh\"]\nguarantee = \"optimal\"\n",
    );
    let out = dtzoo()
        .args([
            "expert",
            "solve",
            "--json",
            "--expert",
            "mine",
            "--instance",
        ])
        .arg(&inst)
        .arg("--plugins")
        .arg(dir.path())
        .assert()
        .success();
    assert_eq!(json(&out.get_output().stdout)["expert"], "mine");
}

#[test]
fn bench_reports_per_agent_count() {
    let dir = TempDir::new().unwrap();
    for seed in 0..4 {
        dtzoo()
            .args([
                "map",
                "gen",
                "--size",
                "10",
                "--agents",
                if seed % 2 == 0 { "4" } else { "8" },
                "--seed",
                &seed.to_string(),
                "--out",
            ])
            .arg(dir.path().join(format!("g{seed}.json")))
            .assert()
            .success();
    }
    let out_dir = dir.path().join("sols");
    let out = dtzoo()
        .args([
            "expert",
            "bench",
            "--json",
            "--expert",
            "lacam-first",
            "--time-limit",
            "1",
            "--instances",
        ])
        .arg(dir.path())
        .arg("--out")
        .arg(&out_dir)
        .assert()
        .success();
    let v = json(&out.get_output().stdout);
    assert_eq!(v["total"]["instances"], 4);
    assert!(
        v["total"].get("agents").is_none(),
        "the total is over every count"
    );
    assert_eq!(v["total"]["solved"], 4);
    let groups: Vec<u64> = v["by_agents"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["agents"].as_u64().unwrap())
        .collect();
    assert_eq!(groups, [4, 8]);
    assert_eq!(fs::read_dir(&out_dir).unwrap().count(), 4);
}

#[test]
fn the_list_as_people_read_it() {
    let dir = TempDir::new().unwrap();
    let out = dtzoo()
        .args(["expert", "list", "--plugins"])
        .arg(dir.path())
        .assert()
        .success();
    insta::assert_snapshot!(String::from_utf8(out.get_output().stdout.clone()).unwrap());
}

/// LaCAM's first plans, pinned: on generated random and maze maps with 8 to 64 agents,
/// each plan's cost and a digest of its paths. PIBT, which LaCAM and the collision
/// shield share, must not change one move unnoticed.
#[test]
fn lacams_first_plans_are_as_pinned() {
    use sha2::{Digest, Sha256};
    let dir = TempDir::new().unwrap();
    let mut pinned = String::new();
    for (kind, size, agents, seed) in [
        ("random", "20", "16", "1"),
        ("random", "24", "48", "2"),
        ("random", "32", "64", "3"),
        ("maze", "20", "8", "4"),
        ("maze", "24", "32", "5"),
    ] {
        let file = dir.path().join(format!("{kind}-{agents}.json"));
        dtzoo()
            .args([
                "map", "gen", "--kind", kind, "--size", size, "--agents", agents,
            ])
            .args(["--seed", seed, "--out"])
            .arg(&file)
            .assert()
            .success();
        let out = dir.path().join(format!("{kind}-{agents}.plan.json"));
        dtzoo()
            .args(["expert", "solve", "--expert", "lacam-first", "--instance"])
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .assert()
            .success();
        let plan = json(&fs::read(&out).unwrap());
        let paths = plan["paths"].to_string();
        pinned += &format!(
            "{kind} {size} a{agents}: SoC {} makespan {} | {}\n",
            plan["soc"],
            plan["makespan"],
            &format!("{:x}", Sha256::digest(paths.as_bytes()))[..12]
        );
    }
    insta::assert_snapshot!("lacam-first-plans", pinned);
}
