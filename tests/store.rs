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
use std::time::Duration;
use tempfile::TempDir;

mod common;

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

/// `recipe` collected by lacam-first in `n` shards, `part1.db` … `partN.db` in `dir`.
fn shards(recipe: &Path, dir: &Path, n: usize) -> Vec<PathBuf> {
    (1..=n)
        .map(|k| {
            let part = dir.join(format!("part{k}.db"));
            collect(
                recipe,
                &part,
                "lacam-first",
                &["--shard", &format!("{k}/{n}")],
            )
            .success();
            part
        })
        .collect()
}

/// `store stats --json` of a store.
fn stats(db: &Path) -> serde_json::Value {
    let out = dtzoo()
        .args(["store", "stats", "--json", "--db"])
        .arg(db)
        .assert()
        .success();
    serde_json::from_slice(&out.get_output().stdout).unwrap()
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
    let s = stats(&db);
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

/// A recipe's work limit makes the store the machine's business no more: one
/// fingerprint on one core or two, loaded or not. With a time limit only, every anytime
/// search ends on the clock, and the store says so.
#[test]
fn a_work_limit_gives_one_store_on_any_machine() {
    let dir = TempDir::new().unwrap();
    let limited = format!("{RECIPE}work_limit = 3000\ntime_limit = 60\n");
    let recipe = write(dir.path(), "w.toml", &limited);
    let fingerprint = |db: &Path| check(db).1["fingerprint"].as_str().unwrap().to_string();
    let (one, two) = (dir.path().join("one.db"), dir.path().join("two.db"));
    // One job beside a busy core, then two jobs on an idle machine.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let hog = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let mut x = 0u64;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                x = std::hint::black_box(x.wrapping_mul(31).wrapping_add(1));
            }
        })
    };
    let out = dtzoo()
        .args([
            "collect", "--json", "--jobs", "1", "--expert", "lacam", "--recipe",
        ])
        .arg(&recipe)
        .arg("--db")
        .arg(&one)
        .assert()
        .success();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    hog.join().unwrap();
    let r: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(
        (r["solved"].as_u64(), r["stopped_by_time"].as_u64()),
        (Some(48), Some(0))
    );
    collect(&recipe, &two, "lacam", &[]).success();
    assert_eq!(fingerprint(&one), fingerprint(&two));
    // The clock alone: every plan is the machine's, and the store counts them.
    let timed = write(
        dir.path(),
        "t.toml",
        &format!("{RECIPE}time_limit = 0.02\n"),
    );
    let db = dir.path().join("timed.db");
    let out = collect(&timed, &db, "lacam", &[]).success();
    let r: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(r["stopped_by_time"], r["solved"]);
    let s = stats(&db);
    assert_eq!(s["stopped_by_time"], r["solved"]);
}

/// A disk that fills up mid-collect (a file-size limit stands in for it): exit 2 with
/// words that name the folder and say what to do, the store whole and checked clean,
/// and the same command, once there is room, ends with the store an uninterrupted
/// collect makes.
#[cfg(unix)]
#[test]
fn a_full_disk_stops_collect_with_exit_2_and_the_same_command_goes_on() {
    let dir = TempDir::new().unwrap();
    let data = dir.path().join("data");
    let data_arg = data.to_str().unwrap();
    let args = [
        "--data-dir",
        data_arg,
        "collect",
        "--recipe",
        "small",
        "--expert",
        "lacam-first",
    ];
    let stderr = common::fails_for_want_of_room(&args, 8_000_000);
    let db = data.join("stores/small.db");
    for phrase in [
        data.join("stores").display().to_string(),
        "the disk is full".into(),
        "run the same command again".into(),
    ] {
        assert!(stderr.contains(&phrase), "{phrase:?} not in {stderr}");
    }
    let (code, partial, _) = check(&db);
    assert_eq!(code, 0, "the store checks clean: {partial}");
    let stored = partial["instances"].as_u64().unwrap();
    assert!(
        stored > 0 && stored < 3456,
        "{stored} instances before the disk filled"
    );
    dtzoo().args(args).assert().success();
    let whole = dir.path().join("whole.db");
    dtzoo()
        .args(args)
        .arg("--db")
        .arg(&whole)
        .assert()
        .success();
    assert_eq!(check(&db).1["fingerprint"], check(&whole).1["fingerprint"]);
}

/// An expert that takes its time (so a collect can be killed half-way) and is
/// deterministic: dtzoo's own first-plan LaCAM behind the external protocol.
fn slow_expert(dir: &Path) -> String {
    let bin = assert_cmd::cargo::cargo_bin("dtzoo");
    let path = dir.join("slow.sh");
    // With SOLVES set, each call leaves a line there (appends of one line do not mix).
    fs::write(&path, format!("#!/bin/sh\n[ -n \"$SOLVES\" ] && echo solved >> \"$SOLVES\"\nsleep 0.02\nexec {} expert solve --expert lacam-first --instance /dev/stdin --json\n", bin.display())).unwrap();
    fs::set_permissions(&path, fs::Permissions::from_mode(0o755)).unwrap();
    format!("cmd:{}", path.display())
}

/// A recipe of 96 instances, the slow expert, and the store it collects uninterrupted.
fn slow_whole(dir: &Path) -> (PathBuf, String, PathBuf) {
    let recipe = write(
        dir,
        "t.toml",
        &RECIPE.replace("maps_per_combo = 6", "maps_per_combo = 12"),
    );
    let expert = slow_expert(dir);
    let whole = dir.join("whole.db");
    collect(&recipe, &whole, &expert, &[]).success();
    (recipe, expert, whole)
}

#[test]
fn a_killed_collect_resumes_to_the_same_store() {
    let dir = TempDir::new().unwrap();
    let (recipe, expert, whole) = slow_whole(dir.path());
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
    let parts = shards(&recipe, dir.path(), 3);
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
    // A whole trajectory (the first by instance key and agent, the reading order): its
    // first chunk's return-to-go is the sum of its rewards.
    let (length, events): (i64, Vec<u8>) = conn
        .query_row(
            "SELECT t.length, t.events FROM trajectories t JOIN instances i
             ON t.instance_id = i.id ORDER BY i.key, t.agent LIMIT 1",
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
    // Every chunk reads, in order and alone (how fast: `cargo bench --bench store`).
    for i in (0..store.len()).rev() {
        let chunk = store.get(i).unwrap();
        assert_eq!(chunk.actions.len(), store.context());
        assert!(chunk.mask[0], "chunk {i} starts with a real step");
    }
    assert!(store.get(store.len()).is_err());
}

/// `store check --json` on `db`: its exit code, report and standard error.
fn check(db: &Path) -> (i32, serde_json::Value, String) {
    let out = dtzoo()
        .args(["store", "check", "--json", "--db"])
        .arg(db)
        .output()
        .unwrap();
    let report = serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null);
    (
        out.status.code().unwrap_or(-1),
        report,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A copy of a store, made by SQLite (so its WAL is folded in).
fn copy_store(db: &Path, to: &Path) -> Connection {
    let _ = fs::remove_file(to);
    Connection::open(db)
        .unwrap()
        .execute("VACUUM INTO ?1", [to.to_str().unwrap()])
        .unwrap();
    Connection::open(to).unwrap()
}

#[test]
fn check_passes_a_collected_store_and_names_each_broken_row() {
    let dir = TempDir::new().unwrap();
    let recipe = write(dir.path(), "t.toml", RECIPE);
    let db = dir.path().join("t.db");
    let out = collect(&recipe, &db, "lacam-first", &[]).success();
    let collected: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let (code, r, _) = check(&db);
    assert_eq!(code, 0, "{r}");
    assert_eq!(r["problem_count"], 0);
    assert_eq!(r["replayed"], collected["solved"]);
    assert_eq!(r["trajectories"], collected["trajectories"]);
    assert_eq!(r["fingerprint"].as_str().unwrap().len(), 64);

    // The first trajectory of the first solved instance, and its instance's key.
    let (tid, key): (i64, String) = Connection::open(&db)
        .unwrap()
        .query_row(
            "SELECT t.id, i.key FROM trajectories t JOIN instances i ON i.id = t.instance_id
             WHERE t.length > 2 ORDER BY t.id LIMIT 1",
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    let broken = dir.path().join("broken.db");
    let flip_action = |c: &Connection| {
        let mut a: Vec<u8> = c
            .query_row(
                "SELECT actions FROM trajectories WHERE id = ?1",
                [tid],
                |r| r.get(0),
            )
            .unwrap();
        a[0] = (a[0] + 1) % 5;
        c.execute(
            "UPDATE trajectories SET actions = ?1 WHERE id = ?2",
            rusqlite::params![a, tid],
        )
        .unwrap();
    };
    type Damage<'a> = Box<dyn Fn(&Connection) + 'a>;
    let cases: Vec<(&str, Damage, Vec<&str>)> = vec![
        (
            "an action changed",
            Box::new(flip_action),
            vec![
                "its digest is not that of its contents",
                "not what the simulator",
            ],
        ),
        (
            "a digest changed",
            Box::new(|c: &Connection| {
                c.execute(
                    "UPDATE trajectories SET digest = zeroblob(32) WHERE id = ?1",
                    [tid],
                )
                .unwrap();
            }),
            vec!["its digest is not that of its contents"],
        ),
        (
            "a length that disagrees with the blobs",
            Box::new(|c: &Connection| {
                c.execute(
                    "UPDATE trajectories SET length = length + 1 WHERE id = ?1",
                    [tid],
                )
                .unwrap();
            }),
            vec!["length"],
        ),
        (
            "an episode length that does not replay",
            Box::new(|c: &Connection| {
                c.execute(
                    "UPDATE instances SET steps = steps + 3 WHERE id = (SELECT instance_id FROM trajectories WHERE id = ?1)",
                    [tid],
                )
                .unwrap();
            }),
            vec!["the episode ends after"],
        ),
        (
            "a trajectory missing",
            Box::new(|c: &Connection| {
                c.execute("DELETE FROM trajectories WHERE id = ?1", [tid])
                    .unwrap();
            }),
            vec!["trajectories for"],
        ),
        (
            "a trajectory without its instance",
            Box::new(|c: &Connection| {
                c.execute_batch("PRAGMA foreign_keys = OFF").unwrap();
                c.execute(
                    "DELETE FROM instances WHERE id = (SELECT instance_id FROM trajectories WHERE id = ?1)",
                    [tid],
                )
                .unwrap();
            }),
            vec!["no instances row it refers to"],
        ),
    ];
    for (what, damage, expected) in cases {
        damage(&copy_store(&db, &broken));
        let (code, r, stderr) = check(&broken);
        assert_eq!(code, 1, "{what}: {r}");
        assert!(r["problem_count"].as_u64().unwrap() >= 1, "{what}");
        for phrase in expected {
            assert!(
                stderr.contains(phrase),
                "{what}: {phrase:?} not in {stderr}"
            );
        }
        if what != "a trajectory without its instance" {
            assert!(
                stderr.contains(&key),
                "{what}: the instance is named in {stderr}"
            );
        }
    }
    // Not a store at all: exit 2, as for every command.
    let junk = write(dir.path(), "junk.db", "not sqlite");
    assert_eq!(check(&junk).0, 2);
}

#[test]
fn fingerprints_hash_the_trajectories_however_they_were_collected() {
    let dir = TempDir::new().unwrap();
    let recipe = write(dir.path(), "t.toml", RECIPE);
    let whole = dir.path().join("whole.db");
    collect(&recipe, &whole, "lacam-first", &[]).success();
    let parts = shards(&recipe, dir.path(), 2);
    let merged = dir.path().join("merged.db");
    dtzoo()
        .args(["store", "merge", "--out"])
        .arg(&merged)
        .args(parts.iter().rev())
        .assert()
        .success();
    let fingerprint = |db: &Path| check(db).1["fingerprint"].as_str().unwrap().to_string();
    assert_eq!(
        fingerprint(&merged),
        fingerprint(&whole),
        "same trajectories, same fingerprint"
    );
    assert_ne!(fingerprint(&parts[0]), fingerprint(&whole));
    // The same counts, one observation bit different (digest and all): another store.
    let changed = dir.path().join("changed.db");
    let c = copy_store(&whole, &changed);
    let (id, key, agent, first): (i64, String, u32, Vec<u8>) = c
        .query_row(
            "SELECT t.id, i.key, t.agent, t.observations FROM trajectories t JOIN instances i ON i.id = t.instance_id LIMIT 1",
            [],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
        )
        .unwrap();
    let mut obs = first;
    obs[0] ^= 1;
    let (actions, events): (Vec<u8>, Vec<u8>) = c
        .query_row(
            "SELECT actions, events FROM trajectories WHERE id = ?1",
            [id],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .unwrap();
    // The digest as dtzoo writes it (see src/store/digest.rs), recomputed here.
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for field in [key.as_bytes(), &actions, &events, &obs] {
        h.update((field.len() as u64).to_le_bytes());
        h.update(field);
    }
    h.update(0u32.to_le_bytes());
    h.update(agent.to_le_bytes());
    let digest: [u8; 32] = h.finalize().into();
    c.execute(
        "UPDATE trajectories SET observations = ?1, digest = ?2 WHERE id = ?3",
        rusqlite::params![obs, &digest[..], id],
    )
    .unwrap();
    drop(c);
    let (code, r, stderr) = check(&changed);
    assert_eq!(
        code, 1,
        "the replay still sees the changed observation: {r}"
    );
    assert!(stderr.contains("observation"), "{stderr}");
    assert!(
        !stderr.contains("digest"),
        "the digest fits the new contents: {stderr}"
    );
    assert_ne!(r["fingerprint"].as_str().unwrap(), fingerprint(&whole));
}

/// The store schema of version 1 (dtzoo before digests), as it wrote stores.
const SCHEMA_V1: &str = "
CREATE TABLE schema_version (version INTEGER NOT NULL);
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE instances (
    id INTEGER PRIMARY KEY, key TEXT NOT NULL UNIQUE, name TEXT NOT NULL, width INTEGER NOT NULL,
    height INTEGER NOT NULL, agents INTEGER NOT NULL, obstacles INTEGER NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('solved', 'failed')), reason TEXT, expert TEXT NOT NULL,
    soc INTEGER, makespan INTEGER, runtime_ms REAL, steps INTEGER NOT NULL DEFAULT 0,
    success INTEGER NOT NULL DEFAULT 0, instance TEXT NOT NULL
);
CREATE TABLE trajectories (
    id INTEGER PRIMARY KEY, instance_id INTEGER NOT NULL REFERENCES instances(id),
    agent INTEGER NOT NULL, length INTEGER NOT NULL, actions BLOB NOT NULL, events BLOB NOT NULL,
    observations BLOB NOT NULL, UNIQUE (instance_id, agent)
);
";

#[test]
fn a_store_of_schema_version_1_is_migrated_when_opened() {
    let dir = TempDir::new().unwrap();
    let recipe = write(dir.path(), "t.toml", RECIPE);
    let db = dir.path().join("t.db");
    collect(&recipe, &db, "lacam-first", &[]).success();
    let old = dir.path().join("old.db");
    let c = Connection::open(&old).unwrap();
    c.execute_batch(SCHEMA_V1).unwrap();
    c.execute("ATTACH DATABASE ?1 AS new", [db.to_str().unwrap()])
        .unwrap();
    c.execute_batch(
        "INSERT INTO schema_version VALUES (1);
         INSERT INTO meta SELECT * FROM new.meta;
         INSERT INTO instances SELECT * FROM new.instances;
         INSERT INTO trajectories SELECT id, instance_id, agent, length, actions, events, observations
             FROM new.trajectories;
         DETACH DATABASE new;",
    )
    .unwrap();
    drop(c);
    let before = content(&old);
    let (code, r, stderr) = check(&old);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(r["schema_version"], 2);
    let version: i64 = Connection::open(&old)
        .unwrap()
        .query_row("SELECT version FROM schema_version", [], |r| r.get(0))
        .unwrap();
    assert_eq!(version, 2, "migrated on disk");
    assert_eq!(content(&old), before, "nothing else changed");
    assert_eq!(r["fingerprint"], check(&db).1["fingerprint"]);
    // A second collect into the migrated store finds it complete.
    let again = collect(&recipe, &old, "lacam-first", &[]).success();
    let v: serde_json::Value = serde_json::from_slice(&again.get_output().stdout).unwrap();
    assert_eq!(v["solved"], 0);
}

#[test]
fn two_collects_on_one_store_share_the_work_and_lose_nothing() {
    let dir = TempDir::new().unwrap();
    let recipe = write(dir.path(), "t.toml", RECIPE);
    let expert = slow_expert(dir.path());
    let whole = dir.path().join("whole.db");
    collect(&recipe, &whole, &expert, &[]).success();
    let shared = dir.path().join("shared.db");
    let solves = dir.path().join("solves.log");
    let spawn = || {
        std::process::Command::new(assert_cmd::cargo::cargo_bin("dtzoo"))
            .args([
                "collect", "--json", "--jobs", "1", "--expert", &expert, "--recipe",
            ])
            .arg(&recipe)
            .arg("--db")
            .arg(&shared)
            .env("SOLVES", &solves)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let mut written = 0;
    for child in [a, b] {
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        written += v["solved"].as_u64().unwrap() + v["failed"].as_u64().unwrap();
    }
    assert_eq!(written, 48, "each instance written by one of the two");
    // They shared the work: each instance was solved once, by the one that claimed it.
    let solved = fs::read_to_string(&solves).unwrap().lines().count();
    assert_eq!(solved, 48, "each instance solved by one of the two");
    assert_eq!(content(&shared), content(&whole));
    assert_eq!(check(&shared).0, 0);
}

#[test]
fn a_merge_killed_before_its_rename_leaves_the_old_store() {
    let dir = TempDir::new().unwrap();
    let recipe = write(dir.path(), "t.toml", RECIPE);
    let parts = shards(&recipe, dir.path(), 2);
    let out = dir.path().join("merged.db");
    dtzoo()
        .args(["store", "merge", "--out"])
        .arg(&out)
        .arg(&parts[0])
        .assert()
        .success();
    let before = content(&out);
    let killed = dtzoo()
        .env("DTZOO_FAULT", "merge:partial")
        .args(["store", "merge", "--force", "--out"])
        .arg(&out)
        .args(&parts)
        .output()
        .unwrap();
    assert!(!killed.status.success(), "killed");
    assert_eq!(content(&out), before, "the old merge, whole");
    dtzoo()
        .args(["store", "merge", "--force", "--out"])
        .arg(&out)
        .args(&parts)
        .assert()
        .success();
    assert_eq!(
        content(&out).len(),
        content(&parts[0]).len() + content(&parts[1]).len()
    );
    assert!(!dir.path().join("merged.db.partial").exists());
}

#[test]
fn ctrl_c_ends_the_transaction_in_flight_and_prints_the_resume_command() {
    let dir = TempDir::new().unwrap();
    let (recipe, expert, whole) = slow_whole(dir.path());
    let db = dir.path().join("stopped.db");
    let child = common::sigint_default(&[
        "collect", "--jobs", "2", "--force", "--expert", &expert, "--recipe",
    ])
    .arg(&recipe)
    .arg("--db")
    .arg(&db)
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    // Read-only: opening it to write would make the file before collect does.
    let stored = || -> i64 {
        Connection::open_with_flags(&db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
            .and_then(|c| c.query_row("SELECT count(*) FROM instances", [], |r| r.get(0)))
            .unwrap_or(0)
    };
    common::wait_until(|| stored() >= 3);
    let command = common::interrupt(child);
    assert!(stored() < 96, "stopped before the end");
    assert_eq!(integrity(&db), "ok");
    common::resume(&command, &[]);
    assert_eq!(content(&db), content(&whole));
}

/// Started with SIGINT ignored (a background job of a script, `nohup`), collect keeps
/// ignoring it, as Unix programs do.
#[test]
fn an_ignored_sigint_stays_ignored() {
    let dir = TempDir::new().unwrap();
    let recipe = write(dir.path(), "t.toml", RECIPE);
    let expert = slow_expert(dir.path());
    let db = dir.path().join("t.db");
    let mut child = common::with_sigint(
        &["collect", "--jobs", "2", "--expert", &expert],
        libc::SIG_IGN,
    )
    .arg("--recipe")
    .arg(&recipe)
    .arg("--db")
    .arg(&db)
    .stdout(Stdio::null())
    .stderr(Stdio::null())
    .spawn()
    .unwrap();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        // SAFETY: a signal to our own child.
        unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "{status:?}");
    assert_eq!(check(&db).0, 0, "the store is whole");
}
