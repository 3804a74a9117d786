//! The policy levers end to end: a run's states relabelled by an expert (DAgger), mixed
//! into training at a ratio, a round fine-tuned from the last model, and a variant that
//! reads the heuristic planes, trained and evaluated from the same stores.

use assert_cmd::Command;
use dtzoo::store::{ReadOptions, TrajectoryStore};
use serde_json::Value;
use std::path::Path;

fn dtzoo(data: &Path) -> Command {
    let mut c = Command::cargo_bin("dtzoo").expect("the binary is built");
    c.arg("--data-dir").arg(data);
    c
}

fn run_json(data: &Path, args: &[&str]) -> Value {
    let out = dtzoo(data)
        .args(args)
        .arg("--json")
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    serde_json::from_slice(&out).expect("one JSON document")
}

#[test]
fn a_runs_states_are_relabelled_mixed_in_and_fine_tuned_from() {
    let data = tempfile::tempdir().unwrap();
    let d = data.path();
    run_json(
        d,
        &[
            "collect",
            "--recipe",
            "datasets/tiny.toml",
            "--expert",
            "lacam-first",
        ],
    );
    run_json(d, &["train", "--variant", "tiny", "--steps", "60"]);
    let eval = run_json(
        d,
        &[
            "eval",
            "--model",
            "tiny",
            "--suite",
            "random-12",
            "--limit",
            "16",
        ],
    );
    let run = eval["run"].to_string();
    let relabel = d.join("relabel.db");
    let relabel_s = relabel.to_str().unwrap();
    let args = [
        "collect",
        "--from-run",
        &run,
        "--expert",
        "lacam-first",
        "--time-limit",
        "0.5",
        "--db",
        relabel_s,
    ];
    let first = run_json(d, &args);
    let states = first["states"].as_u64().unwrap();
    assert!(first["failed_episodes"].as_u64().unwrap() > 0, "{first}");
    assert!(
        states > 0 && first["solved"].as_u64().unwrap() > 0,
        "{first}"
    );
    assert!(first["trajectories"].as_u64().unwrap() > 0);
    // Again: every state is already stored.
    let again = run_json(d, &args);
    assert_eq!(again["resumed"].as_u64(), Some(states));
    assert_eq!(again["solved"].as_u64(), Some(0));
    let stats = run_json(d, &["store", "stats", "--db", relabel_s]);
    assert_eq!(stats["recipe"], "relabel");

    // Each state keeps its episode step: tiny's context is 16, so states start at
    // steps 16, 32, ... and so do their chunks' timesteps.
    let store = TrajectoryStore::open(
        &relabel,
        ReadOptions {
            context: Some(16),
            ..ReadOptions::default()
        },
    )
    .unwrap();
    let mut firsts = std::collections::BTreeSet::new();
    for i in 0..store.len() {
        let t0 = store.get(i).unwrap().timesteps[0];
        assert!(t0 >= 16 && t0 % 16 == 0, "chunk {i} starts at step {t0}");
        firsts.insert(t0);
    }
    assert!(firsts.contains(&16));

    // A DAgger round: the relabelled chunks make half of each batch, from tiny's weights.
    let tuned = run_json(
        d,
        &[
            "train",
            "--variant",
            "tiny",
            "--name",
            "tiny-dagger",
            "--init",
            "tiny",
            "--mix",
            relabel_s,
            "--mix-ratio",
            "0.5",
            "--steps",
            "10",
        ],
    );
    assert_eq!(tuned["mix_per_batch"], 8);
    assert_eq!(tuned["mix_chunks"].as_u64(), Some(store.len() as u64));
    let card: Value = serde_json::from_str(
        &std::fs::read_to_string(d.join("runs/train/tiny-dagger/final/card.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(card["mix"]["ratio"], 0.5);
    assert!(card["init"].as_str().unwrap().ends_with("final"), "{card}");
    // Fine-tuning starts where tiny ended, not from scratch: the same batches (same
    // store, mix and seed) score better under tiny's weights than under fresh ones.
    // The relabelled states depend on how far the expert got in its time limit, so
    // only a run with the same mix is a fair comparison.
    let scratch = run_json(
        d,
        &[
            "train",
            "--variant",
            "tiny",
            "--name",
            "tiny-scratch",
            "--mix",
            relabel_s,
            "--mix-ratio",
            "0.5",
            "--steps",
            "10",
        ],
    );
    assert!(
        tuned["initial_loss"].as_f64() < scratch["initial_loss"].as_f64(),
        "{tuned} vs {scratch}"
    );

    // A variant's [mix] table reads the mixed-in store with its own returns: the same
    // batches as tiny-dagger's, told the shortest path's return plus 5, start from
    // another loss.
    let told = d.join("tiny-told.toml");
    let text = std::fs::read_to_string("zoo/variants/tiny.toml")
        .unwrap()
        .replace("name = \"tiny\"", "name = \"tiny-told\"");
    std::fs::write(
        &told,
        text + "\n[mix]\noff_goal_return = { replan = 5.0 }\n",
    )
    .unwrap();
    let told_s = told.to_str().unwrap();
    let fine_tune = ["--init", "tiny", "--mix-ratio", "0.5", "--steps", "10"];
    let mut args = vec!["train", "--variant", told_s, "--mix", relabel_s];
    args.extend(fine_tune);
    let told_run = run_json(d, &args);
    assert_ne!(told_run["initial_loss"], tuned["initial_loss"]);
    let card: Value = serde_json::from_str(
        &std::fs::read_to_string(d.join("runs/train/tiny-told/final/card.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(card["variant"]["mix"]["off_goal_return"]["replan"], 5.0);
    let alone = [
        "train",
        "--variant",
        told_s,
        "--name",
        "z",
        "--init",
        "tiny",
        "--steps",
        "10",
    ];
    let refused = dtzoo(d)
        .args(alone)
        .assert()
        .code(2)
        .get_output()
        .stderr
        .clone();
    let refused = String::from_utf8_lossy(&refused);
    assert!(
        refused.contains("[mix]") && refused.contains("--mix"),
        "{refused}"
    );

    // The heuristic planes come from the same stores: train, mix and evaluate.
    let variant = d.join("tiny-heuristic.toml");
    let text = std::fs::read_to_string("zoo/variants/tiny.toml")
        .unwrap()
        .replace("name = \"tiny\"", "name = \"tiny-heuristic\"")
        .replace(
            "obs_size = 10",
            "obs_size = 10\nobservation = \"heuristic\"",
        );
    std::fs::write(&variant, text).unwrap();
    let v = variant.to_str().unwrap();
    let db = d.join("stores/tiny.db");
    run_json(
        d,
        &[
            "train",
            "--variant",
            v,
            "--db",
            db.to_str().unwrap(),
            "--mix",
            relabel_s,
            "--steps",
            "10",
        ],
    );
    let h = run_json(
        d,
        &[
            "eval",
            "--model",
            "tiny-heuristic",
            "--suite",
            "random-12",
            "--limit",
            "4",
        ],
    );
    assert_eq!(h["episodes"], 4);

    // What is refused, and how.
    for bad in [
        vec!["collect", "--from-run", "999", "--expert", "lacam-first"],
        vec![
            "train",
            "--variant",
            "tiny",
            "--name",
            "x",
            "--mix",
            relabel_s,
            "--mix-ratio",
            "1.5",
        ],
        vec![
            "train",
            "--variant",
            "tiny",
            "--name",
            "y",
            "--init",
            "tiny-heuristic",
        ],
        vec![
            "collect",
            "--from-run",
            &run,
            "--recipe",
            "datasets/tiny.toml",
            "--expert",
            "lacam",
        ],
    ] {
        dtzoo(d).args(&bad).assert().code(2);
    }
}

/// `--expert own` stores a run's successful episodes as its agents played them: one
/// state per episode, at its start, every agent's whole trajectory.
#[test]
fn a_runs_own_successes_are_stored_as_played() {
    let data = tempfile::tempdir().unwrap();
    let d = data.path();
    let eval = run_json(
        d,
        &[
            "eval",
            "--model",
            "small",
            "--suite",
            "random-12",
            "--limit",
            "16",
            "--target",
            "replan",
            "--yield-after",
            "4",
        ],
    );
    let run = eval["run"].to_string();
    let episodes = eval["episodes"].as_u64().unwrap();
    let (mut solved_episodes, mut solved_agents) = (0, 0);
    for row in eval["by_agents"].as_array().unwrap() {
        let n = (row["CSR"].as_f64().unwrap() * row["episodes"].as_f64().unwrap()).round() as u64;
        solved_episodes += n;
        solved_agents += n * row["agents"].as_u64().unwrap();
    }
    assert!(solved_episodes > 0 && solved_episodes <= episodes, "{eval}");
    let own = d.join("own.db");
    let own_s = own.to_str().unwrap();
    let args = [
        "collect",
        "--from-run",
        &run,
        "--expert",
        "own",
        "--db",
        own_s,
    ];
    let first = run_json(d, &args);
    assert_eq!(first["states"].as_u64(), Some(solved_episodes), "{first}");
    assert_eq!(first["solved"].as_u64(), Some(solved_episodes), "{first}");
    assert_eq!(first["trajectories"].as_u64(), Some(solved_agents));
    let again = run_json(d, &args);
    assert_eq!(again["resumed"].as_u64(), Some(solved_episodes));
    let stats = run_json(d, &["store", "stats", "--db", own_s]);
    assert_eq!(stats["recipe"], "relabel");
    let store = TrajectoryStore::open(&own, ReadOptions::default()).unwrap();
    assert!(!store.is_empty());
    assert!((0..store.len()).any(|i| store.get(i).unwrap().timesteps[0] == 0));
    // Its own episodes are a run's: no recipe is collected "by" them.
    dtzoo(d)
        .args([
            "collect",
            "--recipe",
            "datasets/tiny.toml",
            "--expert",
            "own",
        ])
        .assert()
        .code(2);
}
