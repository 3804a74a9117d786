//! The library's entry points as a program calls them: `dtzoo::api::evaluate` plays the
//! episodes `dtzoo eval` plays, into the same run store, and says what is wrong with a
//! request by its kind.

use assert_cmd::Command;
use dtzoo::acting::Acting;
use dtzoo::api::{self, ApiError, EvalRequest, OriginRef, Progress, Start, Workspace};
use dtzoo::train::Backend;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Counts what the evaluation tells as it goes.
#[derive(Default)]
struct Count {
    total: AtomicUsize,
    stored: AtomicUsize,
}

impl Progress for Count {
    fn begin(&self, _run: i64, episodes: usize) {
        self.total.store(episodes, Ordering::SeqCst);
    }
    fn advance(&self, episodes: usize) {
        self.stored.fetch_add(episodes, Ordering::SeqCst);
    }
}

#[test]
fn a_program_evaluates_as_the_command_line_does() {
    let data = tempfile::tempdir().unwrap();
    let workspace = Workspace::new(data.path());
    let model = api::model(&workspace, "small").unwrap();
    let options = api::run_options(&model, None, |a: &Acting| Ok(a.clone()), 6).unwrap();
    let request = EvalRequest {
        model: "small".into(),
        suite: "random-12".parse().unwrap(),
        options,
        wave: 8,
        backend: Backend::Flex,
    };
    let count = Count::default();
    let run = api::evaluate(&workspace, &request, Start::Fresh, &count).unwrap();
    assert_eq!(count.total.load(Ordering::SeqCst), 6);
    assert_eq!(count.stored.load(Ordering::SeqCst), 6);
    let ours = api::report(&workspace, run).unwrap();
    // The same model, preset and suite through the command line, in the same store.
    let out = Command::cargo_bin("dtzoo")
        .unwrap()
        .args(["--data-dir", data.path().to_str().unwrap()])
        .args(["eval", "--model", "small", "--suite", "random-12"])
        .args(["--limit", "6", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let cli: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_ne!(cli["run"], ours.run, "a second run");
    assert_eq!(cli["options"]["preset"], ours.options.preset);
    for (key, ours) in [
        ("CSR", ours.csr),
        ("SoC", ours.soc),
        ("makespan", ours.makespan),
    ] {
        assert_eq!(cli[key].as_f64(), Some(ours), "{key}");
    }
}

#[test]
fn bad_requests_say_so_by_their_kind() {
    let data = tempfile::tempdir().unwrap();
    let workspace = Workspace::new(data.path());
    let unknown = api::model(&workspace, "no-such-model").unwrap_err();
    assert!(matches!(unknown, ApiError::Request(_)), "{unknown}");
    assert!(unknown.to_string().contains("no-such-model"), "{unknown}");
    let model = api::model(&workspace, "small").unwrap();
    let preset = api::run_options(&model, Some("nosuch"), |a: &Acting| Ok(a.clone()), 0);
    let e = preset.unwrap_err();
    assert!(
        matches!(e, ApiError::Request(_)) && e.to_string().contains("nosuch"),
        "{e}"
    );
    let refused = api::run_options(&model, None, |_: &Acting| Err("no".to_string()), 0);
    assert!(matches!(refused, Err(ApiError::Request(_))));
    let missing = api::report(&workspace, 42).unwrap_err();
    assert!(matches!(missing, ApiError::Request(_)), "{missing}");
}

#[test]
fn a_training_request_is_checked_before_it_trains() {
    use dtzoo::api::{TrainRequest, TrainStart, VariantRef};
    let data = tempfile::tempdir().unwrap();
    let workspace = Workspace::new(data.path());
    let request = |variant: &str, steps: Option<usize>| TrainRequest {
        variant: VariantRef::parse(variant),
        db: None,
        steps,
        seed: None,
        name: None,
        backend: Backend::Flex,
        start: TrainStart::Fresh,
        mix: None,
        origin: OriginRef::Scratch,
        acting_from: None,
        progress: false,
    };
    let said = |r: TrainRequest| match api::train(&workspace, &r) {
        Err(ApiError::Request(e)) => e.to_string(),
        other => panic!("a bad request, not {other:?}"),
    };
    assert!(said(request("no-such-variant", None)).contains("no-such-variant"));
    assert!(said(request("tiny", Some(0))).contains("--steps"));
    // No store yet: the message says how to make it.
    assert!(said(request("tiny", None)).contains("dtzoo collect --recipe datasets/tiny.toml"));
}
