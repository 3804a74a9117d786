//! The trajectory store end to end: collect, resume after SIGKILL, shards and merge,
//! refusals of foreign files and bad recipes, and reading chunks back.

use assert_cmd::Command;
use dtzoo::env::{RewardScheme, StepEvent};
use dtzoo::store::{ReadOptions, Split, TrajectoryStore};
use predicates::prelude::*;
use rusqlite::Connection;
use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};
use tempfile::TempDir;

fn dtzoo() -> Command {
    Command::cargo_bin("dtzoo").expect("the binary is built")
}

const RECIPE: &str = "name = \"t\"\nkind = \"random\"\nsizes = [8, 10]\ndensities = [0.1, 0.2]\nagents = [2, 4]\nmaps_per_combo = 6\nseed = 7\nmax_steps = 64\n";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p
}

fn collect(recipe: &Path, db: &Path, expert: &str, extra: &[&str]) -> assert_cmd::assert::Assert {
    dtzoo()
        .args([
            "collect", "--json", "--jobs", "2", "--expert", expert, "--recipe",
        ])
        .arg(recipe)
        .arg("--db")
        .arg(db)
        .args(extra)
        .assert()
}

/// Everything a store holds, by instance key, without ids and timings.
fn content(db: &Path) -> Vec<String> {
    let conn = Connection::open(db).unwrap();
    let mut rows = Vec::new();
    let mut stmt = conn
        .prepare("SELECT key, status, reason, expert, soc, makespan, steps, success, instance FROM instances ORDER BY key")
        .unwrap();
    let it = stmt
        .query_map([], |r| {
            Ok(format!(
                "{}|{}|{:?}|{}|{:?}|{:?}|{}|{}|{}",
                r.get::<_, String>(0)?,
                r.get::<_, String>(1)?,
                r.get::<_, Option<String>>(2)?,
                r.get::<_, String>(3)?,
                r.get::<_, Option<i64>>(4)?,
                r.get::<_, Option<i64>>(5)?,
                r.get::<_, i64>(6)?,
                r.get::<_, bool>(7)?,
                r.get::<_, String>(8)?
            ))
        })
        .unwrap();
    rows.extend(it.map(Result::unwrap));
    let mut stmt = conn
        .prepare(
            "SELECT i.key, t.agent, t.length, t.actions, t.events, t.observations FROM trajectories t
             JOIN instances i ON i.id = t.instance_id ORDER BY i.key, t.agent",
        )
        .unwrap();
    let it = stmt
        .query_map([], |r| {
            Ok(format!(
                "{}#{}#{}#{:?}#{:?}#{:?}",
                r.get::<_, String>(0)?,
                r.get::<_, i64>(1)?,
                r.get::<_, i64>(2)?,
                r.get::<_, Vec<u8>>(3)?,
                r.get::<_, Vec<u8>>(4)?,
                r.get::<_, Vec<u8>>(5)?
            ))
        })
        .unwrap();
    rows.extend(it.map(Result::unwrap));
    rows
}

fn integrity(db: &Path) -> String {
    Connection::open(db)
        .unwrap()
        .query_row("PRAGMA integrity_check", [], |r| r.get(0))
        .unwrap()
}

#[test]
fn collects_counts_and_resumes() {
    let dir = TempDir::new().unwrap();
    let recipe = write(dir.path(), "t.toml", RECIPE);
    let db = dir.path().join("t.db");
    let out = collect(&recipe, &db, "lacam-first", &[]).success();
    let v: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(v["instances"], 48);
    assert_eq!(
        v["solved"].as_u64().unwrap() + v["failed"].as_u64().unwrap(),
        48
    );
    let again = collect(&recipe, &db, "lacam-first", &[]).success();
    let v2: serde_json::Value = serde_json::from_slice(&again.get_output().stdout).unwrap();
    assert_eq!(
        (v2["resumed"].as_u64(), v2["solved"].as_u64()),
        (Some(48), Some(0)),
        "a rerun has nothing left to do"
    );
    let stats = dtzoo()
        .args(["store", "stats", "--json", "--db"])
        .arg(&db)
        .assert()
        .success();
    let s: serde_json::Value = serde_json::from_slice(&stats.get_output().stdout).unwrap();
    for key in [
        "instances",
        "solved",
        "failed",
        "trajectories",
        "chunks",
        "context",
        "steps",
        "experts",
        "recipe",
    ] {
        assert!(!s[key].is_null(), "stats has {key}");
    }
    assert_eq!(s["instances"], 48);
    assert_eq!(s["trajectories"], v["trajectories"]);
    assert_eq!(s["context"], 50);
    assert_eq!(integrity(&db), "ok");
}

/// An expert that takes its time (so a collect can be killed half-way) and is
/// deterministic: dtzoo's own first-plan LaCAM behind the external protocol.
fn slow_expert(dir: &Path) -> String {
    let bin = assert_cmd::cargo::cargo_bin("dtzoo");
    let path = dir.join("slow.sh");
    fs::write(&path, format!("#!/bin/sh\nsleep 0.02\nexec {} expert solve --expert lacam-first --instance /dev/stdin --json\n", bin.display())).unwrap();
    fs::set_permissions(&path, fs::Permissions::from_mode(0o755)).unwrap();
    format!("cmd:{}", path.display())
}

#[test]
fn a_killed_collect_resumes_to_the_same_store() {
    let dir = TempDir::new().unwrap();
    let recipe = write(
        dir.path(),
        "t.toml",
        &RECIPE.replace("maps_per_combo = 6", "maps_per_combo = 12"),
    );
    let expert = slow_expert(dir.path());
    let whole = dir.path().join("whole.db");
    collect(&recipe, &whole, &expert, &[]).success();
    let killed = dir.path().join("killed.db");
    let mut kills = 0;
    for round in 0..20 {
        let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("dtzoo"))
            .args(["collect", "--jobs", "2", "--expert", &expert, "--recipe"])
            .arg(&recipe)
            .arg("--db")
            .arg(&killed)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(150 + 40 * round));
        if child.try_wait().unwrap().is_some() {
            break; // it finished before the kill: the store is complete
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        kills += 1;
        assert_eq!(integrity(&killed), "ok", "after kill {kills}");
    }
    assert!(kills > 0, "the collect was never caught half-way");
    collect(&recipe, &killed, &expert, &[]).success();
    assert_eq!(integrity(&killed), "ok");
    assert_eq!(content(&killed), content(&whole));
}

#[test]
fn shards_merge_into_the_whole() {
    let dir = TempDir::new().unwrap();
    let recipe = write(dir.path(), "t.toml", RECIPE);
    let whole = dir.path().join("whole.db");
    collect(&recipe, &whole, "lacam-first", &[]).success();
    let parts: Vec<PathBuf> = (1..=3)
        .map(|k| dir.path().join(format!("part{k}.db")))
        .collect();
    for (k, part) in parts.iter().enumerate() {
        collect(
            &recipe,
            part,
            "lacam-first",
            &["--shard", &format!("{}/3", k + 1)],
        )
        .success();
    }
    let merged = dir.path().join("merged.db");
    dtzoo()
        .args(["store", "merge", "--json", "--out"])
        .arg(&merged)
        .args(&parts)
        .assert()
        .success();
    assert_eq!(content(&merged), content(&whole));
    // Not over an existing file without --force, and not parts of another recipe.
    dtzoo()
        .args(["store", "merge", "--out"])
        .arg(&merged)
        .args(&parts)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--force"));
    let other = write(
        dir.path(),
        "o.toml",
        &RECIPE.replace("seed = 7", "seed = 8"),
    );
    let foreign = dir.path().join("foreign.db");
    collect(&other, &foreign, "lacam-first", &[]).success();
    dtzoo()
        .args(["store", "merge", "--force", "--out"])
        .arg(&merged)
        .arg(&parts[0])
        .arg(&foreign)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not parts of one recipe"));
}

#[test]
fn foreign_files_and_bad_recipes_exit_2_and_are_left_alone() {
    let dir = TempDir::new().unwrap();
    let recipe = write(dir.path(), "t.toml", RECIPE);
    let db = dir.path().join("t.db");
    collect(&recipe, &db, "lacam-first", &[]).success();
    // Another schema version.
    let old = dir.path().join("old.db");
    fs::copy(&db, &old).unwrap();
    Connection::open(&old)
        .unwrap()
        .execute("UPDATE schema_version SET version = 99", [])
        .unwrap();
    // A truncated store and a file that is not SQLite at all.
    let cut = dir.path().join("cut.db");
    fs::write(&cut, &fs::read(&db).unwrap()[..3000]).unwrap();
    let text = write(
        dir.path(),
        "text.db",
        "these are not the droids you are looking for\n",
    );
    for (file, problem) in [
        (&old, "schema version 99"),
        (&cut, "not a dtzoo trajectory store"),
        (&text, "not a dtzoo trajectory store"),
    ] {
        let before = fs::read(file).unwrap();
        collect(&recipe, file, "lacam-first", &[]).code(2).stderr(
            predicate::str::contains(file.to_str().unwrap()).and(predicate::str::contains(problem)),
        );
        dtzoo()
            .args(["store", "stats", "--db"])
            .arg(file)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(problem));
        assert_eq!(
            fs::read(file).unwrap(),
            before,
            "{} was changed",
            file.display()
        );
    }
    // Another recipe into an existing store: refused, unless --force.
    let other = write(
        dir.path(),
        "o.toml",
        &RECIPE.replace("seed = 7", "seed = 9"),
    );
    let before = fs::read(&db).unwrap();
    collect(&other, &db, "lacam-first", &[])
        .code(2)
        .stderr(predicate::str::contains("--force"));
    assert_eq!(fs::read(&db).unwrap(), before);
    collect(&other, &db, "lacam-first", &["--force"]).success();
    // Recipes with unknown keys or impossible values.
    for (text, problem) in [
        (format!("{RECIPE}colour = \"blue\"\n"), "unknown field"),
        (RECIPE.replace("[0.1, 0.2]", "[0.1, 2.0]"), "density 2"),
        (
            RECIPE.replace("maps_per_combo = 6", "maps_per_combo = -1"),
            "maps_per_combo",
        ),
        (
            RECIPE.replace("kind = \"random\"", "kind = \"folder\""),
            "needs `path`",
        ),
    ] {
        let bad = write(dir.path(), "bad.toml", &text);
        collect(&bad, &dir.path().join("new.db"), "lacam-first", &[])
            .code(2)
            .stderr(predicate::str::contains("bad.toml").and(predicate::str::contains(problem)));
    }
    assert!(
        !dir.path().join("new.db").exists(),
        "nothing is made for a bad recipe"
    );
    dtzoo()
        .args(["collect", "--expert", "lacam", "--shard", "4/3", "--recipe"])
        .arg(&recipe)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--shard"));
}

#[test]
fn chunks_read_back_with_rewards_computed_on_the_fly() {
    let dir = TempDir::new().unwrap();
    let recipe = write(
        dir.path(),
        "t.toml",
        &RECIPE.replace("max_steps = 64", "max_steps = 64\ncontext = 8"),
    );
    let db = dir.path().join("t.db");
    collect(&recipe, &db, "cbs", &[]).success();
    let conn = Connection::open(&db).unwrap();
    let (steps, trajectories): (i64, i64) = conn
        .query_row("SELECT SUM(length), COUNT(*) FROM trajectories", [], |r| {
            Ok((r.get(0)?, r.get(1)?))
        })
        .unwrap();
    let store = TrajectoryStore::open(&db, ReadOptions::default()).unwrap();
    assert_eq!(store.context(), 8);
    assert_eq!(store.trajectories() as i64, trajectories);
    let mut real = 0;
    for i in 0..store.len() {
        let c = store.get(i).unwrap();
        assert_eq!((c.observations.len(), c.actions.len()), (8 * 400, 8));
        real += c.mask.iter().filter(|&&m| m).count();
        // Padding comes only at the end of a chunk; timesteps run on.
        let n = c.mask.iter().filter(|&&m| m).count();
        assert!(c.mask[..n].iter().all(|&m| m) && c.mask[n..].iter().all(|&m| !m));
        assert!(c.timesteps[..n].windows(2).all(|w| w[1] == w[0] + 1));
        assert!(c.actions.iter().all(|&a| (0..5).contains(&a)));
    }
    assert_eq!(
        real as i64, steps,
        "every stored step is in exactly one chunk"
    );
    // A whole trajectory: its first chunk's return-to-go is the sum of its rewards.
    let (length, events): (i64, Vec<u8>) = conn
        .query_row(
            "SELECT length, events FROM trajectories ORDER BY id LIMIT 1",
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    let events: Vec<StepEvent> = events.into_iter().map(StepEvent::from_bits).collect();
    let mut rewards = vec![0.0; events.len()];
    RewardScheme::Standard.rewards(&events, true, &mut rewards);
    let first = store.get(0).unwrap();
    assert!((first.returns_to_go[0] - rewards.iter().sum::<f32>()).abs() < 1e-4);
    assert!(length > 0);
    // The bonus scheme adds 20 to the return of a solved episode's every step.
    let bonus = TrajectoryStore::open(
        &db,
        ReadOptions {
            scheme: RewardScheme::Bonus,
            ..ReadOptions::default()
        },
    )
    .unwrap();
    assert!((bonus.get(0).unwrap().returns_to_go[0] - first.returns_to_go[0] - 20.0).abs() < 1e-4);
    // Train and validation split the instances, and together they are everything.
    let part = |split| {
        TrajectoryStore::open(
            &db,
            ReadOptions {
                split,
                ..ReadOptions::default()
            },
        )
        .unwrap()
        .trajectories()
    };
    let (train, val) = (
        part(Split::Train { validation: 0.25 }),
        part(Split::Validation { validation: 0.25 }),
    );
    assert_eq!(train + val, store.trajectories());
    assert!(val > 0 && train > val);
    // Another context when opening.
    let long = TrajectoryStore::open(
        &db,
        ReadOptions {
            context: Some(50),
            ..ReadOptions::default()
        },
    )
    .unwrap();
    assert!(long.len() <= store.len());
    let started = Instant::now();
    let mut n = 0;
    while started.elapsed() < Duration::from_millis(200) {
        store.get(n % store.len()).unwrap();
        n += 1;
    }
    assert!(n > 100, "{n} chunks in 0.2 s");
}
