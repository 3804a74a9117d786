//! Training end to end: the tiny variant learns, registers in the zoo, reloads to the
//! same predictions, resumes after SIGKILL to the same model, and refuses bad input.

use assert_cmd::Command;
use burn::tensor::Device;
use dtzoo::store::{Split, TrajectoryStore};
use dtzoo::train::{evaluate, read_options};
use dtzoo::zoo::{Variant, checkpoint};
use predicates::prelude::*;
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};
use tempfile::TempDir;

mod common;

fn dtzoo(data: &Path) -> Command {
    let mut c = Command::cargo_bin("dtzoo").expect("the binary is built");
    c.arg("--data-dir").arg(data);
    c
}

/// A data folder with the tiny recipe collected into data/stores/tiny.db.
fn tiny_data() -> TempDir {
    let dir = tempfile::tempdir().unwrap();
    dtzoo(dir.path())
        .args([
            "collect",
            "--recipe",
            "datasets/tiny.toml",
            "--expert",
            "lacam-first",
            "--json",
        ])
        .assert()
        .success();
    dir
}

fn json(out: &[u8]) -> Value {
    serde_json::from_slice(out).expect("one JSON document")
}

/// A number of a JSON document as it is written, to the last bit: serde_json's default
/// float parser may land one unit in the last place off a 17-digit number.
fn exact_f64(doc: &[u8], key: &str) -> f64 {
    let text = std::str::from_utf8(doc).unwrap();
    let tag = format!("\"{key}\":");
    let at = text
        .find(&tag)
        .unwrap_or_else(|| panic!("no {key} in {text}"))
        + tag.len();
    let rest = text[at..].trim_start();
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
        .unwrap_or(rest.len());
    rest[..end].parse().unwrap()
}

/// The `zoo list --json` entry of `name`.
fn listed(data: &Path, name: &str) -> Value {
    let out = dtzoo(data)
        .args(["zoo", "list", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let list = json(&out);
    list.as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == name)
        .unwrap_or_else(|| panic!("{name} is not listed"))
        .clone()
}

#[test]
fn tiny_learns_registers_and_reloads_to_the_same_predictions() {
    let data = tiny_data();
    let out = dtzoo(data.path())
        .args(["train", "--variant", "tiny", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let s = json(&out);
    for key in [
        "model",
        "variant",
        "steps",
        "initial_loss",
        "final_loss",
        "samples_per_s",
        "params",
    ] {
        assert!(s.get(key).is_some(), "summary lacks {key}: {s}");
    }
    assert_eq!(s["steps"], 150);
    let (first, last) = (
        s["initial_loss"].as_f64().unwrap(),
        s["final_loss"].as_f64().unwrap(),
    );
    assert!(
        last <= 0.8 * first,
        "loss {first} -> {last}: not down by 20 %"
    );

    // The zoo's entry names the step RUN/best was kept from.
    let shown = dtzoo(data.path())
        .args(["zoo", "show", "tiny", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let best = checkpoint::read_card(&data.path().join("runs/train/tiny/best")).unwrap();
    assert_eq!(json(&shown)["training"]["best_step"], best.step);

    // The log: one line per 10 steps and the validations, losses going down.
    let log = fs::read_to_string(data.path().join("runs/train/tiny/log.jsonl")).unwrap();
    let lines: Vec<Value> = log
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.iter().filter(|l| l["kind"] == "train").count(), 15);
    assert_eq!(
        lines.iter().filter(|l| l["kind"] == "validation").count(),
        3
    );

    // Its curves beside the checkpoints, and on demand for the zoo model (not for a
    // shipped one, which keeps no log).
    let curves = fs::read_to_string(data.path().join("runs/train/tiny/curves.svg")).unwrap();
    assert!(curves.contains("<svg") && curves.contains("tiny validation"));
    let plot = data.path().join("tiny-curves.png");
    dtzoo(data.path())
        .args(["zoo", "show", "tiny", "--plot"])
        .arg(&plot)
        .assert()
        .success();
    assert_eq!(&fs::read(&plot).unwrap()[..4], b"\x89PNG");
    dtzoo(data.path())
        .args(["zoo", "show", "tiny", "--with", "small", "--plot"])
        .arg(&plot)
        .assert()
        .code(2)
        .stderr(
            predicates::str::contains("model small")
                .and(predicates::str::contains("no training log")),
        );

    // Registered, not shipped; shown; the reloaded checkpoint gives the validation
    // figures the run reported, to the last bit of its arithmetic.
    let entry = listed(data.path(), "tiny");
    assert_eq!(entry["shipped"], false);
    assert_eq!(entry["variant"], "tiny");
    let show = json(
        &dtzoo(data.path())
            .args(["zoo", "show", "tiny", "--json"])
            .assert()
            .success()
            .get_output()
            .stdout,
    );
    let ckpt = PathBuf::from(show["path"].as_str().unwrap());
    let device = Device::flex();
    let variant = Variant::find(Path::new("zoo/variants"), "tiny").unwrap();
    let (model, card) = checkpoint::load(&ckpt, Some(&variant), &device).unwrap();
    assert_eq!(card.params, s["params"].as_u64().unwrap() as usize);
    let read = read_options(
        &variant,
        Split::Validation {
            validation: variant.validation,
        },
    );
    let val = TrajectoryStore::open(&data.path().join("stores/tiny.db"), read).unwrap();
    let (loss, acc) = evaluate(
        &model,
        &val,
        variant.batch_size,
        variant.eval_chunks,
        &device,
    )
    .unwrap();
    assert_eq!(loss, exact_f64(&out, "final_val_loss"));
    assert_eq!(acc, exact_f64(&out, "final_val_accuracy"));

    // Its agents act: the same episodes from the registry name and from the folder,
    // every run (greedy acting from reloaded weights is deterministic).
    let suite = data.path().join("suite");
    fs::create_dir_all(&suite).unwrap();
    for seed in ["1", "2"] {
        dtzoo(data.path())
            .args([
                "map",
                "gen",
                "--kind",
                "random",
                "--size",
                "8",
                "--density",
                "0.1",
                "--agents",
                "3",
                "--max-steps",
                "32",
                "--seed",
                seed,
                "--out",
            ])
            .arg(suite.join(format!("s{seed}.json")))
            .assert()
            .success();
    }
    let eval = |model: &str| {
        let out = dtzoo(data.path())
            .args(["eval", "--model", model, "--json", "--suite"])
            .arg(&suite)
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        let mut v = json(&out);
        for k in ["seconds", "model", "run"] {
            v.as_object_mut().unwrap().remove(k);
        }
        v
    };
    let first = eval("tiny");
    assert_eq!(first["by_agents"][0]["agents"], 3);
    assert_eq!(first["by_agents"][0]["episodes"], 2);
    let csr = first["by_agents"][0]["CSR"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&csr));
    assert_eq!(first, eval("tiny"));
    assert_eq!(first, eval(ckpt.to_str().unwrap()));
    for extra in [["--target", "replan"], ["--target", "12.5"]] {
        let out = dtzoo(data.path())
            .args([
                "eval",
                "--model",
                "tiny",
                "--mask-walls",
                "--json",
                "--suite",
            ])
            .arg(&suite)
            .args(extra)
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        assert_eq!(json(&out)["by_agents"][0]["episodes"], 2);
    }
    dtzoo(data.path())
        .args(["eval", "--model", "tiny", "--target", "lots", "--suite"])
        .arg(&suite)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--target"));

    // A model trained here plays the paper's agents unless it takes a card's presets.
    let out = dtzoo(data.path())
        .args([
            "train",
            "--variant",
            "tiny",
            "--name",
            "carded",
            "--steps",
            "5",
        ])
        .args(["--acting-from", "small", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(json(&out)["steps"], 5);
    let shown = |name: &str| {
        json(
            &dtzoo(data.path())
                .args(["zoo", "show", name, "--json"])
                .assert()
                .success()
                .get_output()
                .stdout,
        )
    };
    let carded = shown("carded");
    assert_eq!(carded["recommended"], "decentralised");
    let presets: Vec<&String> = carded["acting"].as_object().unwrap().keys().collect();
    assert_eq!(presets, ["decentralised", "paper", "shielded"]);
    assert!(
        carded["acting"]["decentralised"].get("eval").is_none(),
        "no figures copied"
    );
    assert!(shown("tiny")["recommended"].is_null());
    let played = dtzoo(data.path())
        .args(["eval", "--model", "carded", "--json", "--suite"])
        .arg(&suite)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(json(&played)["options"]["preset"], "decentralised");

    // --seed: the variant's seed replaced (in the card), so another start and order;
    // a resume must give it again.
    let seeded = |extra: &[&str]| {
        dtzoo(data.path())
            .args([
                "train",
                "--variant",
                "tiny",
                "--name",
                "seeded",
                "--steps",
                "5",
            ])
            .args(extra)
            .assert()
    };
    seeded(&["--seed", "7"]).success();
    let card: Value = serde_json::from_slice(
        &fs::read(data.path().join("runs/train/seeded/final/card.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(card["variant"]["seed"], 7);
    assert_ne!(losses(data.path(), "seeded"), losses(data.path(), "carded"));
    seeded(&["--resume"])
        .code(2)
        .stderr(predicate::str::contains(
            "started with seed 7, not 0 (--seed)",
        ));
    dtzoo(data.path())
        .args(["train", "--variant", "tiny", "--name", "seeded"])
        .args(["--steps", "6", "--seed", "7", "--resume"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "started for 5 steps, not 6 (--steps)",
        ));
    // Resumed when done, it registers again with the rate it trained at.
    let rate = |name: &str| shown(name)["training"]["samples_per_s"].as_f64().unwrap();
    let trained_at = rate("seeded");
    seeded(&["--resume", "--seed", "7"]).success();
    assert!(trained_at > 0.0 && (rate("seeded") - trained_at).abs() < 1e-6 * trained_at);

    // A run of that name exists: refused without --resume or --force.
    dtzoo(data.path())
        .args(["train", "--variant", "tiny"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--resume"));
    // Removed: gone from the list, its run folder deleted.
    dtzoo(data.path())
        .args(["zoo", "remove", "tiny"])
        .assert()
        .success();
    assert!(!data.path().join("runs/train/tiny").exists());
    dtzoo(data.path())
        .args(["zoo", "show", "tiny"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no model `tiny`"));
}

/// The tiny variant, shortened: 80 steps, a checkpoint every 20.
fn resumable_variant(data: &Path) -> PathBuf {
    let text = fs::read_to_string("zoo/variants/tiny.toml")
        .unwrap()
        .replace("checkpoint_every = 50", "checkpoint_every = 20")
        .replace("eval_every = 50", "eval_every = 30")
        .replace("steps = 150", "steps = 80");
    let variant = data.join("resumable.toml");
    fs::write(&variant, text).unwrap();
    variant
}

/// The tiny store, the resumable variant, and that variant trained undisturbed as
/// "whole": what a disturbed training is compared with.
fn trained_whole() -> (TempDir, PathBuf) {
    let data = tiny_data();
    let variant = resumable_variant(data.path());
    dtzoo(data.path())
        .args(["train", "--variant", variant.to_str().unwrap()])
        .args(["--name", "whole", "--json"])
        .assert()
        .success();
    (data, variant)
}

/// The final model's validation figures on the whole tiny store: equal to the last bit
/// exactly when the weights are (the files differ in their parameter ids, drawn per
/// process).
fn figures(data: &Path, variant: &Path, name: &str) -> (f64, f64) {
    let device = Device::flex();
    let v = Variant::read(variant).unwrap();
    let read = read_options(&v, Split::All);
    let store = TrajectoryStore::open(&data.join("stores/tiny.db"), read).unwrap();
    let (model, _) = checkpoint::load(
        &data.join(format!("runs/train/{name}/final")),
        Some(&v),
        &device,
    )
    .unwrap();
    evaluate(&model, &store, 16, usize::MAX, &device).unwrap()
}

/// The log's lines without their timings.
fn losses(data: &Path, name: &str) -> Vec<String> {
    fs::read_to_string(data.join(format!("runs/train/{name}/log.jsonl")))
        .unwrap()
        .lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).unwrap();
            format!(
                "{} {} {} {}",
                v["kind"], v["step"], v["loss"], v["accuracy"]
            )
        })
        .collect()
}

#[test]
fn a_training_killed_anywhere_resumes_to_the_same_model() {
    let (data, variant) = trained_whole();
    let v = variant.to_str().unwrap();
    let whole = (
        figures(data.path(), &variant, "whole"),
        losses(data.path(), "whole"),
    );
    let train = |name: &str, fault: Option<&str>, resume: bool| {
        let mut c = dtzoo(data.path());
        c.args(["train", "--variant", v, "--name", name, "--json"]);
        if resume {
            c.arg("--resume");
        }
        if let Some(f) = fault {
            c.env("DTZOO_FAULT", f);
        }
        c.output().unwrap()
    };
    // Inside each part of a checkpoint write (the 2nd: step 40, over step 20's), while
    // the older generation is being removed, after it, and between checkpoints. Each
    // killed run is resumed once more with the next point armed, then to its end.
    let points = [
        "checkpoint:weights@2",
        "checkpoint:optimizer@2",
        "checkpoint:written@2",
        "checkpoint:renamed@2",
        "checkpoint:pruning@1",
        "checkpoint:pruned@1",
        "train:step@33",
        // Between the weights and the card of the 4th such write (20: a checkpoint, 30:
        // RUN/best, 40: a checkpoint, 60: RUN/best where validation improves there).
        "card:weights@4",
    ];
    let best_step = |name: &str| {
        checkpoint::read_card(&data.path().join(format!("runs/train/{name}/best")))
            .unwrap()
            .step
    };
    let best = best_step("whole");
    for (k, point) in points.iter().enumerate() {
        let name = format!("cut{k}");
        let out = train(&name, Some(point), false);
        assert_eq!(out.status.code(), None, "{point}: killed by a signal");
        let next = points[(k + 1) % points.len()];
        let again = train(&name, Some(next), true);
        assert!(
            again.status.code().is_none() || again.status.success(),
            "{point} then {next}: {}",
            String::from_utf8_lossy(&again.stderr)
        );
        let last = train(&name, None, true);
        assert!(
            last.status.success(),
            "{point}: {}",
            String::from_utf8_lossy(&last.stderr)
        );
        let s = json(&last.stdout);
        assert_eq!(s["steps"], 80, "{point}");
        assert_eq!(
            (
                figures(data.path(), &variant, &name),
                losses(data.path(), &name)
            ),
            whole,
            "{point} then {next}: the resumed run differs from the uninterrupted one"
        );
        assert_eq!(
            best_step(&name),
            best,
            "{point} then {next}: RUN/best is whole"
        );
    }

    // Killed before its first checkpoint was whole: --resume says so and starts nothing.
    for point in ["train:step@5", "checkpoint:written@1"] {
        let out = train("early", Some(point), false);
        assert_eq!(out.status.code(), None, "{point}: killed");
        dtzoo(data.path())
            .args(["train", "--variant", v, "--name", "early", "--resume"])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("no checkpoint to resume from"));
        assert!(
            data.path().join("runs/train/early/log.jsonl").exists(),
            "{point}: the refused resume removed nothing"
        );
        // Without --resume it starts again, and says so.
        dtzoo(data.path())
            .args(["train", "--variant", v, "--name", "early", "--json"])
            .assert()
            .success()
            .stderr(predicate::str::contains(
                "stopped before its first checkpoint",
            ));
        fs::remove_dir_all(data.path().join("runs/train/early")).unwrap();
    }

    // A SIGKILL from outside, at some moment of the run, then resumed.
    let bin = assert_cmd::cargo::cargo_bin("dtzoo");
    let mut child = std::process::Command::new(&bin)
        .arg("--data-dir")
        .arg(data.path())
        .args(["train", "--variant", v, "--name", "outside", "--json"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let ckpt = data.path().join("runs/train/outside/checkpoint");
    let deadline = Instant::now() + Duration::from_secs(120);
    let generation = || {
        fs::read_dir(&ckpt).ok().and_then(|d| {
            d.flatten()
                .map(|e| e.file_name().into_string().unwrap())
                .find(|n| n.starts_with("step-") && !n.ends_with(".tmp"))
        })
    };
    while generation().is_none() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let out = train("outside", None, true);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = json(&out.stdout);
    assert!(
        s["steps_run"].as_u64().unwrap() < 80,
        "resumed, not started again"
    );
    assert_eq!(
        (
            figures(data.path(), &variant, "outside"),
            losses(data.path(), "outside")
        ),
        whole
    );
}

#[test]
fn ctrl_c_checkpoints_prints_the_resume_command_and_exits_130() {
    let data = tiny_data();
    let variant = resumable_variant(data.path());
    let text = fs::read_to_string(&variant)
        .unwrap()
        .replace("steps = 80", "steps = 300");
    fs::write(&variant, text).unwrap();
    let v = variant.to_str().unwrap();
    dtzoo(data.path())
        .args(["train", "--variant", v, "--name", "whole", "--json"])
        .assert()
        .success();
    let child = common::sigint_default(&["train", "--variant", v, "--name", "ctrl-c", "--force"])
        .arg("--data-dir")
        .arg(data.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let log = data.path().join("runs/train/ctrl-c/log.jsonl");
    common::wait_until(|| fs::metadata(&log).is_ok_and(|m| m.len() > 0));
    let command = common::interrupt(child);
    assert!(command.iter().any(|a| a == "--resume"), "{command:?}");
    // The command it printed goes on from the step it stopped at (between two
    // checkpoints), to the model an uninterrupted run makes.
    let resumed = common::resume(&command, &["--json"]);
    let s = json(&resumed.stdout);
    let run = s["steps_run"].as_u64().unwrap();
    assert!(0 < run && run < 300, "resumed after {run} steps");
    assert_eq!(
        (
            figures(data.path(), &variant, "ctrl-c"),
            losses(data.path(), "ctrl-c")
        ),
        (
            figures(data.path(), &variant, "whole"),
            losses(data.path(), "whole")
        )
    );
}

/// A checkpoint that cannot be written for want of room stops the training with exit 2
/// and words that name the run's folder; the same command once there is room trains to
/// the model an undisturbed run makes (no checkpoint was whole, so it starts again).
#[test]
fn a_full_disk_stops_train_with_exit_2_and_the_same_command_goes_on() {
    let (data, variant) = trained_whole();
    let v = variant.to_str().unwrap();
    let dir = data.path().to_str().unwrap();
    let args = [
        "--data-dir",
        dir,
        "train",
        "--variant",
        v,
        "--name",
        "full",
        "--json",
    ];
    // Weights are larger than the limit; the log is not.
    let stderr = common::fails_for_want_of_room(&args, 100_000);
    let run = data.path().join("runs/train/full");
    for phrase in [
        run.display().to_string(),
        "the disk is full".into(),
        "run the same command again".into(),
    ] {
        assert!(stderr.contains(&phrase), "{phrase:?} in {stderr}");
    }
    // No checkpoint was whole, so no --resume: the same command starts it again.
    assert!(
        !stderr.contains("os error") && !stderr.contains("--resume"),
        "{stderr}"
    );
    dtzoo(data.path())
        .args(["train", "--variant", v, "--name", "full", "--json"])
        .assert()
        .success();
    assert_eq!(
        (
            figures(data.path(), &variant, "full"),
            losses(data.path(), "full")
        ),
        (
            figures(data.path(), &variant, "whole"),
            losses(data.path(), "whole")
        )
    );
}

/// A branch of a run's checkpoint goes on as that run would (the same variant gives the
/// undisturbed model, bit for bit, and its log from there); a variant that reads its data
/// otherwise branches too, and one with another seed or schedule is refused.
#[test]
fn a_branch_goes_on_from_its_parents_step_as_the_parent_would() {
    let (data, variant) = trained_whole();
    let v = variant.to_str().unwrap();
    let stem = dtzoo(data.path())
        .args(["train", "--variant", v, "--name", "stem"])
        .env("DTZOO_FAULT", "train:step@33")
        .output()
        .unwrap();
    assert_eq!(stem.status.code(), None, "killed by a signal");
    let at = data.path().join("runs/train/stem/checkpoint");
    let ckpt = fs::read_dir(&at).unwrap().next().unwrap().unwrap().path();
    let branch = |variant: &Path, name: &str| {
        let mut c = dtzoo(data.path());
        c.args([
            "train",
            "--variant",
            variant.to_str().unwrap(),
            "--name",
            name,
        ])
        .arg("--branch")
        .arg(&ckpt)
        .arg("--json");
        c.assert()
    };
    branch(&variant, "same").success();
    let from = checkpoint::read_card(&ckpt).unwrap().step;
    let after = |lines: Vec<String>| -> Vec<String> {
        lines
            .into_iter()
            .filter(|l| l.split(' ').nth(1).unwrap().parse::<usize>().unwrap() > from)
            .collect()
    };
    assert_eq!(
        (
            figures(data.path(), &variant, "same"),
            losses(data.path(), "same")
        ),
        (
            figures(data.path(), &variant, "whole"),
            after(losses(data.path(), "whole"))
        )
    );
    let text = fs::read_to_string(&variant).unwrap();
    let fewer_waits = data.path().join("fewer-waits.toml");
    fs::write(&fewer_waits, format!("goal_waits_kept = 0.3\n{text}")).unwrap();
    let out = branch(&fewer_waits, "fewer")
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(json(&out)["steps"], 80);
    let card = data.path().join("runs/train/fewer/final");
    let card = checkpoint::read_card(&card).unwrap();
    assert_eq!(card.branch.as_deref(), ckpt.to_str());
    assert_ne!(
        figures(data.path(), &fewer_waits, "fewer"),
        figures(data.path(), &variant, "whole")
    );
    let reseeded = data.path().join("reseeded.toml");
    fs::write(&reseeded, text.replace("seed = 0", "seed = 7")).unwrap();
    assert_ne!(fs::read_to_string(&reseeded).unwrap(), text);
    branch(&reseeded, "reseeded")
        .code(2)
        .stderr(predicate::str::contains("cannot branch from it"));
}

#[test]
fn bad_variants_stores_backends_and_checkpoints_exit_2() {
    let data = tiny_data();
    dtzoo(data.path())
        .args(["train", "--variant", "nope"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no such variant").and(predicate::str::contains("tiny")));
    dtzoo(data.path())
        .args(["train", "--variant", "base"])
        .assert()
        .code(2)
        .stderr(
            predicate::str::contains("paper.db").and(predicate::str::contains("dtzoo collect")),
        );
    dtzoo(data.path())
        .args(["train", "--variant", "tiny", "--backend", "tpu"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unknown backend"));
    if !cfg!(feature = "tch") {
        dtzoo(data.path())
            .args(["train", "--variant", "tiny", "--backend", "tch"])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("--features tch"));
    }
    let junk = data.path().join("junk.db");
    fs::write(&junk, "not sqlite at all").unwrap();
    dtzoo(data.path())
        .args(["train", "--variant", "tiny", "--db"])
        .arg(&junk)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("junk.db"));

    // A run whose checkpoint was damaged: --resume names the file, no panic.
    dtzoo(data.path())
        .args(["train", "--variant", "tiny", "--steps", "20", "--json"])
        .assert()
        .success();
    let weights = data
        .path()
        .join("runs/train/tiny/checkpoint/step-000000020/model.bpk");
    let bytes = fs::read(&weights).unwrap();
    fs::write(&weights, &bytes[..bytes.len() / 3]).unwrap();
    dtzoo(data.path())
        .args(["train", "--variant", "tiny", "--steps", "40", "--resume"])
        .assert()
        .code(2)
        .stderr(
            predicate::str::contains("model.bpk").and(predicate::str::contains("panicked").not()),
        );
    // Another variant resumed into that run: refused.
    dtzoo(data.path())
        .args([
            "train",
            "--variant",
            "small",
            "--name",
            "tiny",
            "--resume",
            "--db",
        ])
        .arg(data.path().join("stores/tiny.db"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("differs"));
}

#[test]
fn the_shipped_model_is_listed_loads_and_stays() {
    let data = tempfile::tempdir().unwrap();
    // The shipped models: `medium` (the best reachable here), `small` (what quickstart
    // plays) and `small-paper` (the paper's recipe at this scale, the ablation's
    // baseline).
    for (name, variant) in [
        ("medium", "medium-heuristic"),
        ("small", "small-heuristic"),
        ("small-paper", "small"),
    ] {
        let entry = listed(data.path(), name);
        assert_eq!(entry["shipped"], true);
        assert_eq!(entry["variant"], variant);
        let v = Variant::find(Path::new("zoo/variants"), variant).unwrap();
        let dir = Path::new("zoo").join(name);
        let (_, card) = checkpoint::load(&dir, Some(&v), &Device::flex())
            .unwrap_or_else(|e| panic!("zoo/{name} loads: {e}"));
        assert_eq!(card.params, entry["params"].as_u64().unwrap() as usize);
    }
    dtzoo(data.path())
        .args(["zoo", "remove", "small"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("shipped"));
    assert!(Path::new("zoo/small/model.bpk").exists());
}
