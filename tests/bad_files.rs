//! Every file dtzoo reads, damaged or foreign: recipes, variants, zoo cards, the
//! registry, checkpoints, run stores and LLM caches each give exit 2 naming the file and
//! what is wrong, and write nothing. And the readers never panic, whatever the text.

use assert_cmd::Command;
use dtzoo::store::Recipe;
use dtzoo::zoo::Registry;
use dtzoo::zoo::{Variant, checkpoint};
use proptest::prelude::*;
use rusqlite::Connection;
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

fn dtzoo(data: &Path) -> Command {
    let mut c = Command::cargo_bin("dtzoo").expect("the binary is built");
    c.arg("--data-dir")
        .arg(data)
        .env_remove("OPENAI_API_KEY")
        .env_remove("DTZOO_ZOO");
    c
}

/// Every file under `dir` with its bytes: what "writes nothing" compares.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    if let Ok(entries) = fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(snapshot(&p));
            } else {
                out.insert(p.clone(), fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// A copy of a shipped model's folder, to damage.
fn model_copy(root: &Path, name: &str, from: &str) -> PathBuf {
    let dir = root.join(name);
    fs::create_dir_all(&dir).unwrap();
    for f in ["card.json", "model.bpk"] {
        fs::copy(Path::new("zoo").join(from).join(f), dir.join(f)).unwrap();
    }
    dir
}

fn sqlite_with(path: &Path, sql: &str) {
    Connection::open(path).unwrap().execute_batch(sql).unwrap();
}

/// One damaged file: how to make it, the command that reads it, and what stderr says.
struct Case {
    what: &'static str,
    make: fn(&Path, &Path) -> Vec<String>,
    says: &'static [&'static str],
}

const EVAL: [&str; 6] = ["eval", "--suite", "random-12", "--limit", "1", "--json"];

fn eval_args(model: &Path) -> Vec<String> {
    let mut a: Vec<String> = EVAL.iter().map(|s| s.to_string()).collect();
    a.extend(["--model".into(), model.display().to_string()]);
    a
}

fn llm_args() -> Vec<String> {
    let mut a: Vec<String> = EVAL.iter().map(|s| s.to_string()).collect();
    a.extend(
        [
            "--model",
            "small",
            "--llm",
            "openai",
            "--llm-base-url",
            "http://127.0.0.1:9/v1",
        ]
        .map(String::from),
    );
    a
}

const CASES: &[Case] = &[
    Case {
        what: "a recipe that is not TOML",
        make: |root, _| {
            fs::write(root.join("r.toml"), "name = \"r\"\nkind = \n").unwrap();
            ["collect", "--expert", "lacam-first", "--recipe"]
                .iter()
                .map(|s| s.to_string())
                .chain([root.join("r.toml").display().to_string()])
                .collect()
        },
        says: &["r.toml", "line 2"],
    },
    Case {
        what: "a variant with an impossible model",
        make: |root, _| {
            fs::write(
                root.join("v.toml"),
                "name = \"v\"\n[model]\nd_model = 30\nheads = 4\n",
            )
            .unwrap();
            vec![
                "train".into(),
                "--variant".into(),
                root.join("v.toml").display().to_string(),
            ]
        },
        says: &["v.toml", "not a multiple of heads"],
    },
    Case {
        what: "a variant with a value of the wrong type",
        make: |root, _| {
            fs::write(root.join("w.toml"), "name = \"w\"\nsteps = \"many\"\n").unwrap();
            vec![
                "train".into(),
                "--variant".into(),
                root.join("w.toml").display().to_string(),
            ]
        },
        says: &["w.toml", "line 2"],
    },
    Case {
        what: "a zoo card that is not JSON",
        make: |root, _| {
            let m = model_copy(root, "m", "small");
            fs::write(m.join("card.json"), "{ \"format\": ").unwrap();
            eval_args(&m)
        },
        says: &["card.json", "not a checkpoint card"],
    },
    Case {
        what: "a card of another format version",
        make: |root, _| {
            let m = model_copy(root, "m", "small");
            let text = fs::read_to_string(m.join("card.json")).unwrap();
            fs::write(
                m.join("card.json"),
                text.replace("\"version\": 1", "\"version\": 7"),
            )
            .unwrap();
            eval_args(&m)
        },
        says: &["card.json", "v7"],
    },
    Case {
        what: "a card whose model would take terabytes",
        make: |root, _| {
            let m = model_copy(root, "m", "small");
            let text = fs::read_to_string(m.join("card.json")).unwrap();
            assert!(text.contains("\"d_model\": 64"));
            fs::write(
                m.join("card.json"),
                text.replace("\"d_model\": 64", "\"d_model\": 4194304"),
            )
            .unwrap();
            eval_args(&m)
        },
        says: &["card.json", "parameters, above the"],
    },
    Case {
        what: "a registry that is not TOML",
        make: |_, data| {
            fs::create_dir_all(data.join("zoo")).unwrap();
            fs::write(data.join("zoo/registry.toml"), "[[models]\nname = 1\n").unwrap();
            vec!["zoo".into(), "list".into()]
        },
        says: &["registry.toml", "line 1"],
    },
    Case {
        what: "truncated weights",
        make: |root, _| {
            let m = model_copy(root, "m", "small");
            let bytes = fs::read(m.join("model.bpk")).unwrap();
            fs::write(m.join("model.bpk"), &bytes[..bytes.len() / 2]).unwrap();
            eval_args(&m)
        },
        says: &["model.bpk", "cannot be read as the weights"],
    },
    Case {
        what: "another variant's weights under a card",
        make: |root, _| {
            let m = model_copy(root, "m", "medium");
            fs::copy("zoo/small/model.bpk", m.join("model.bpk")).unwrap();
            eval_args(&m)
        },
        says: &["model.bpk", "cannot be read as the weights"],
    },
    Case {
        what: "a run store that is not SQLite",
        make: |_, data| {
            fs::write(data.join("runs.db"), "not a database at all, not at all").unwrap();
            vec!["runs".into()]
        },
        says: &["runs.db", "not a database"],
    },
    Case {
        what: "another program's database as the run store",
        make: |_, data| {
            sqlite_with(
                &data.join("runs.db"),
                "CREATE TABLE photos (id INTEGER, jpeg BLOB);",
            );
            vec!["runs".into()]
        },
        says: &["runs.db", "not a dtzoo run store", "photos"],
    },
    Case {
        what: "a run store of another schema version",
        make: |_, data| {
            sqlite_with(
                &data.join("runs.db"),
                "CREATE TABLE schema_version (version INTEGER NOT NULL); INSERT INTO schema_version VALUES (99);",
            );
            vec!["runs".into()]
        },
        says: &["runs.db", "schema version 99"],
    },
    Case {
        what: "an LLM cache that is not SQLite",
        make: |_, data| {
            fs::write(
                data.join("llm-cache.db"),
                "garbage, more than a page of it?",
            )
            .unwrap();
            llm_args()
        },
        says: &["llm-cache.db", "not a database"],
    },
    Case {
        what: "an LLM cache of another schema",
        make: |_, data| {
            sqlite_with(
                &data.join("llm-cache.db"),
                "CREATE TABLE responses (key TEXT, reply TEXT);",
            );
            llm_args()
        },
        says: &["llm-cache.db", "not a dtzoo LLM cache"],
    },
];

#[test]
fn each_bad_file_exits_2_names_itself_and_writes_nothing() {
    for case in CASES {
        let root = tempfile::tempdir().unwrap();
        let data = root.path().join("data");
        fs::create_dir_all(&data).unwrap();
        let args = (case.make)(root.path(), &data);
        let before = snapshot(root.path());
        let out = dtzoo(&data).args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {stderr}", case.what);
        for phrase in case.says {
            assert!(
                stderr.contains(phrase),
                "{}: {phrase:?} not in {stderr}",
                case.what
            );
        }
        assert!(!stderr.contains("panicked"), "{}: {stderr}", case.what);
        assert_eq!(
            snapshot(root.path()),
            before,
            "{}: something was written",
            case.what
        );
    }
}

#[test]
fn a_damaged_training_checkpoint_is_named_on_resume() {
    let data = tempfile::tempdir().unwrap();
    dtzoo(data.path())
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
    dtzoo(data.path())
        .args(["train", "--variant", "tiny", "--steps", "50", "--json"])
        .assert()
        .success();
    let generation = data
        .path()
        .join("runs/train/tiny/checkpoint/step-000000050");
    for (file, text) in [
        ("state.json", "{\"step\": "),
        ("optim.bpk", "not an optimiser"),
    ] {
        let path = generation.join(file);
        let good = fs::read(&path).unwrap();
        fs::write(&path, text).unwrap();
        let before = snapshot(data.path());
        let out = dtzoo(data.path())
            .args(["train", "--variant", "tiny", "--steps", "50", "--resume"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{file}: {stderr}");
        assert!(
            stderr.contains(file) && stderr.contains("cannot be resumed from"),
            "{stderr}"
        );
        assert_eq!(
            snapshot(data.path()),
            before,
            "{file}: something was written"
        );
        fs::write(&path, good).unwrap();
    }
}

const RECIPE: &str = include_str!("../datasets/small.toml");
const VARIANT: &str = include_str!("../zoo/variants/small.toml");
const CARD: &str = include_str!("../zoo/small/card.json");
const REGISTRY: &str = include_str!("../zoo/registry.toml");
const ANSWER: &str =
    "I think so.\n```json\n{\"actions\": {\"0\": \"up\", \"1\": 4, \"2\": \"wait\"}}\n```";

/// A valid document with one edit: a cut, a byte replaced, or a slice repeated.
fn mutated(base: &'static str) -> impl Strategy<Value = String> {
    let len = base.len();
    (0..len, 0..len, any::<u8>(), 0u8..3).prop_map(move |(i, j, byte, kind)| {
        let mut bytes = base.as_bytes().to_vec();
        match kind {
            0 => bytes.truncate(i),
            1 => bytes[i] = byte,
            _ => {
                let (a, b) = (i.min(j), i.max(j));
                let slice = bytes[a..b].to_vec();
                bytes.splice(b..b, slice);
            }
        }
        String::from_utf8_lossy(&bytes).into_owned()
    })
}

/// Every reader of dtzoo's own formats, on `text`: each may refuse it, none may panic.
fn read_everything(dir: &Path, text: &str) {
    let _ = Recipe::parse(text, Path::new("r.toml")).map(|r| r.plan());
    fs::write(dir.join("v.toml"), text).unwrap();
    let _ = Variant::read(&dir.join("v.toml"));
    fs::write(dir.join("card.json"), text).unwrap();
    let _ = checkpoint::read_card(dir);
    fs::write(dir.join("registry.toml"), text).unwrap();
    let _ = Registry::open(dir, &dir.join("none"));
    let _ = dtzoo::llm::parse::parse_answer(text, 3);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn readers_never_panic_on_edited_files(
        text in prop_oneof![mutated(RECIPE), mutated(VARIANT), mutated(CARD), mutated(REGISTRY), mutated(ANSWER)]
    ) {
        let dir = tempfile::tempdir().unwrap();
        read_everything(dir.path(), &text);
    }

    #[test]
    fn readers_never_panic_on_any_text(text in "\\PC{0,300}") {
        let dir = tempfile::tempdir().unwrap();
        read_everything(dir.path(), &text);
    }
}
