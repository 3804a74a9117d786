//! The LLM fallback against a local OpenAI-compatible server written here: it answers
//! 429, 500, junk, an illegal action, then good replies. The run finishes, retries,
//! falls back and counts it; a rerun is served from the cache with no request. A
//! missing key, a refused key, an unreachable server and an over-long prompt each get
//! a clear message. And the oracle, failure mining and the prompt that uses them.

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

fn dtzoo(data: &Path) -> Command {
    let mut c = Command::cargo_bin("dtzoo").expect("the binary is built");
    c.arg("--data-dir")
        .arg(data)
        .env_remove("OPENAI_API_KEY")
        .env_remove("OPENAI_BASE_URL");
    c
}

fn json(out: &[u8]) -> Value {
    serde_json::from_slice(out).expect("one JSON document")
}

type Reply = fn(usize, &str) -> (u16, &'static str, String);

/// A request as the server saw it.
#[derive(Debug, Clone)]
struct Seen {
    headers: Vec<String>,
    body: String,
    at: Instant,
}

/// A server on 127.0.0.1 answering request i with `reply(i, body)`; returns its base
/// URL and the count of requests it has seen.
fn serve(reply: Reply) -> (String, Arc<AtomicUsize>) {
    let (url, count, _) = serve_recording(reply);
    (url, count)
}

/// [`serve`], also keeping every request.
fn serve_recording(reply: Reply) -> (String, Arc<AtomicUsize>, Arc<Mutex<Vec<Seen>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}/v1", listener.local_addr().unwrap());
    let count = Arc::new(AtomicUsize::new(0));
    let log = Arc::new(Mutex::new(Vec::new()));
    let (seen, kept) = (count.clone(), log.clone());
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            let mut reader = BufReader::new(stream);
            let mut length = 0;
            let mut headers = Vec::new();
            loop {
                let mut line = String::new();
                if reader.read_line(&mut line).unwrap_or(0) == 0 || line == "\r\n" {
                    break;
                }
                if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
                    length = v.trim().parse().unwrap_or(0);
                }
                headers.push(line.trim_end().to_string());
            }
            let mut body = vec![0; length];
            if reader.read_exact(&mut body).is_err() {
                continue;
            }
            let body = String::from_utf8_lossy(&body).into_owned();
            kept.lock().unwrap().push(Seen {
                headers,
                body: body.clone(),
                at: Instant::now(),
            });
            let i = seen.fetch_add(1, Ordering::SeqCst);
            let (status, extra, text) = reply(i, &body);
            let mut stream = reader.into_inner();
            let _ = write!(
                stream,
                "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n{extra}\r\n{text}",
                text.len()
            );
        }
    });
    (url, count, log)
}

/// A chat completion whose message is `content`.
fn completion(content: &str) -> String {
    serde_json::json!({
        "choices": [{"message": {"role": "assistant", "content": content}}],
        "usage": {"prompt_tokens": 1000, "completion_tokens": 50},
    })
    .to_string()
}

/// 429, 500, junk, an illegal action, then every robot waits but robot 0, which goes up.
fn scripted(i: usize, body: &str) -> (u16, &'static str, String) {
    match i {
        0 => (
            429,
            "Retry-After: 0\r\n",
            "{\"error\": \"slow down\"}".into(),
        ),
        1 => (500, "", "{\"error\": \"oops\"}".into()),
        2 => (200, "", completion("I am not sure what to do here.")),
        3 => (
            200,
            "",
            completion("{\"actions\": {\"0\": \"fly\", \"1\": \"up\"}}"),
        ),
        _ => {
            let v: Value = serde_json::from_str(body).unwrap();
            let user = v["messages"][1]["content"].as_str().unwrap_or("");
            let query = user.rsplit("Current state").next().unwrap_or("");
            let robots = query.matches("- robot ").count();
            let actions: Vec<String> = (0..robots)
                .map(|r| format!("\"{r}\": \"{}\"", if r == 0 { "up" } else { "wait" }))
                .collect();
            (
                200,
                "",
                completion(&format!(
                    "Thinking...\n```json\n{{\"actions\": {{{}}}}}\n```",
                    actions.join(", ")
                )),
            )
        }
    }
}

fn eval_llm(data: &Path, url: &str, extra: &[&str]) -> assert_cmd::assert::Assert {
    dtzoo(data)
        .args([
            "eval",
            "--model",
            "small",
            "--suite",
            "random-12",
            "--limit",
            "6",
            "--llm",
            "openai",
            "--llm-after",
            "3",
            "--llm-backoff",
            "0",
            "--llm-base-url",
            url,
            "--json",
        ])
        .args(extra)
        .assert()
}

#[test]
fn a_flaky_server_is_retried_fallen_back_from_and_cached() {
    let data = tempfile::tempdir().unwrap();
    let (url, count) = serve(scripted);
    let out = eval_llm(data.path(), &url, &[])
        .success()
        .get_output()
        .stdout
        .clone();
    let first = json(&out);
    let calls = first["llm_calls"].as_u64().unwrap();
    assert!(calls >= 6, "{first}");
    // Two retries (429, 500) beyond one request per query.
    assert_eq!(count.load(Ordering::SeqCst) as u64, calls + 2);
    // The junk answer falls back for every robot, the illegal one for robots 0 and 2+.
    assert!(first["llm_fallbacks"].as_u64().unwrap() >= 4 + 3, "{first}");
    assert_eq!(first["llm_errors"], 0);
    assert_eq!(first["llm_tokens"].as_u64().unwrap(), calls * 1050);
    assert!(first["llm_cost_usd"].as_f64().unwrap() > 0.0);
    // A rerun sends nothing: every answer comes from the cache, the run is the same.
    let sent = count.load(Ordering::SeqCst);
    let out = eval_llm(data.path(), &url, &[])
        .success()
        .get_output()
        .stdout
        .clone();
    let again = json(&out);
    assert_eq!(
        count.load(Ordering::SeqCst),
        sent,
        "no request on the rerun"
    );
    assert_eq!(again["llm_cached"], again["llm_calls"]);
    assert_eq!(again["by_agents"], first["by_agents"]);
}

#[test]
fn keys_servers_and_prompt_limits_fail_clearly() {
    let data = tempfile::tempdir().unwrap();
    // No key for the official API: refused before anything runs.
    dtzoo(data.path())
        .args([
            "eval",
            "--model",
            "small",
            "--suite",
            "random-12",
            "--limit",
            "2",
            "--llm",
            "openai",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("OPENAI_API_KEY"));
    // A refused key stops the run cleanly.
    let (url, _) = serve(|_, _| (401, "", "{\"error\": \"invalid api key\"}".into()));
    eval_llm(data.path(), &url, &[]).code(1).stderr(
        predicate::str::contains("refused the key (401)").and(predicate::str::contains("--resume")),
    );
    // Nobody listening: retried, then a clear stop.
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let dead = format!("http://127.0.0.1:{port}/v1");
    eval_llm(data.path(), &dead, &["--llm-retries", "1"])
        .code(1)
        .stderr(predicate::str::contains("unreachable after 2 attempts"));
    // A prompt over the limit is not sent: the DT acts, the run completes and says so.
    let (url, count) = serve(scripted);
    let out = eval_llm(data.path(), &url, &["--llm-max-prompt-tokens", "50"])
        .success()
        .stderr(predicate::str::contains("over the limit of 50"))
        .get_output()
        .stdout
        .clone();
    let v = json(&out);
    assert_eq!(count.load(Ordering::SeqCst), 0);
    assert_eq!(v["llm_errors"], v["llm_calls"]);
    assert!(v["llm_calls"].as_u64().unwrap() > 0);
}

/// Hostile answers, one kind per request: a reply of megabytes, an answer nested
/// 100,000 deep, moves for robots that do not exist and into walls, thousands of
/// steps asked for, prose with no answer at all.
fn hostile(i: usize, _body: &str) -> (u16, &'static str, String) {
    let robots: Vec<String> = (0..1000).map(|r| format!("\"{r}\": \"up\"")).collect();
    let content = match i % 5 {
        0 => return (200, "", completion(&"x".repeat(6 << 20))),
        1 => "{\"a\": ".repeat(100_000) + "1" + &"}".repeat(100_000),
        2 => format!(
            "{{\"actions\": {{{}}}, \"steps\": 100000}}",
            robots.join(", ")
        ),
        3 => "{\"actions\": {\"robot 7777\": \"left\", \"-1\": \"up\", \"0\": [\"up\"]}}".into(),
        _ => "{".repeat(200_000),
    };
    (200, "", completion(&content))
}

/// Whatever the answer, the episodes go on with the simulator's legal moves, each
/// answer costs a bounded read, and the run says how many answers fell back or failed.
#[test]
fn hostile_answers_leave_legal_episodes_and_a_count_of_what_happened() {
    let data = tempfile::tempdir().unwrap();
    let (url, count) = serve(hostile);
    let out = eval_llm(data.path(), &url, &["--llm-retries", "0"])
        .success()
        .get_output()
        .stdout
        .clone();
    let v = json(&out);
    let calls = v["llm_calls"].as_u64().unwrap();
    assert!(calls >= 5, "every kind of answer was met: {v}");
    assert_eq!(count.load(Ordering::SeqCst) as u64, calls);
    // The reply of megabytes is refused unread: an error, the DT acts.
    assert!(v["llm_errors"].as_u64().unwrap() >= 1, "{v}");
    assert!(v["llm_fallbacks"].as_u64().unwrap() >= 1, "{v}");
    assert_eq!(v["episodes"], 6);
    for key in ["CSR", "ISR"] {
        let x = v[key].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&x), "{key} {x}");
    }
    // The run is whole in the run store, every episode kept (the moves were the
    // simulator's: an answer's actions only ever reach it as proposals).
    let out = dtzoo(data.path())
        .args(["runs", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let runs = json(&out);
    let run = &runs.as_array().unwrap()[0];
    assert_eq!(
        (&run["status"], &run["episodes"]),
        (&"done".into(), &6.into()),
        "{run}"
    );
}

#[test]
fn the_oracle_helps_and_failures_are_mined_into_the_prompt() {
    let data = tempfile::tempdir().unwrap();
    let eval = |llm: &str| {
        let out = dtzoo(data.path())
            .args([
                "eval",
                "--model",
                "small",
                "--suite",
                "random-20",
                "--limit",
                "48",
                "--acting",
                "paper",
                "--target",
                "replan",
                "--json",
                "--llm",
                llm,
            ])
            .assert()
            .success()
            .get_output()
            .stdout
            .clone();
        json(&out)
    };
    let dt = eval("none");
    let oracle = eval("oracle");
    assert_eq!(dt["llm_calls"], 0);
    assert!(oracle["llm_calls"].as_u64().unwrap() > 0);
    assert_eq!(oracle["llm_tokens"], 0);
    // The oracle only ever acts where the DT failed, and plans well from there.
    assert!(
        oracle["CSR"].as_f64().unwrap() >= dt["CSR"].as_f64().unwrap(),
        "{dt} {oracle}"
    );

    let examples = data.path().join("examples");
    let out = dtzoo(data.path())
        .args(["mine", "--run", &dt["run"].to_string(), "--json", "--out"])
        .arg(&examples)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let mined = json(&out);
    assert_eq!(mined["examples"], 2);
    let simple: Value =
        serde_json::from_str(&std::fs::read_to_string(examples.join("simple.json")).unwrap())
            .unwrap();
    let hard: Value =
        serde_json::from_str(&std::fs::read_to_string(examples.join("challenging.json")).unwrap())
            .unwrap();
    assert!(simple["source"]["off_goal"].as_u64() <= hard["source"]["off_goal"].as_u64());
    assert!(
        simple["answer"]
            .as_str()
            .unwrap()
            .contains("{\"actions\": {")
    );
    assert!(
        hard["question"]
            .as_str()
            .unwrap()
            .contains("Current state at step")
    );
    // An unknown run is bad input.
    dtzoo(data.path())
        .args(["mine", "--run", "99"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no run 99"));
}

/// Every robot waits, in a reply of JSON only (as in JSON mode).
fn all_wait(body: &str) -> String {
    let v: Value = serde_json::from_str(body).unwrap();
    let user = v["messages"][1]["content"].as_str().unwrap_or("");
    let robots = user
        .rsplit("Current state")
        .next()
        .unwrap_or("")
        .matches("- robot ")
        .count();
    let actions: Vec<String> = (0..robots).map(|r| format!("\"{r}\": \"wait\"")).collect();
    completion(&format!("{{\"actions\": {{{}}}}}", actions.join(", ")))
}

/// Every file under `dir`, read whole.
fn files(dir: &Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            out.extend(files(&path));
        } else {
            out.push((path.clone(), std::fs::read(&path).unwrap()));
        }
    }
    out
}

#[test]
fn the_key_reaches_the_server_and_nothing_that_is_written() {
    let data = tempfile::tempdir().unwrap();
    let key = "sk-dtzoo-test-5f1e0c9a7b3d";
    let (url, _, seen) = serve_recording(|_, body| (200, "", all_wait(body)));
    let out = dtzoo(data.path())
        .env("OPENAI_API_KEY", key)
        .args([
            "eval",
            "--model",
            "small",
            "--suite",
            "random-12",
            "--limit",
            "4",
            "--llm",
            "openai",
            "--llm-after",
            "3",
            "--llm-base-url",
            &url,
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let requests = seen.lock().unwrap().clone();
    assert!(!requests.is_empty());
    for r in &requests {
        assert!(
            r.headers
                .iter()
                .any(|h| h.eq_ignore_ascii_case(&format!("authorization: Bearer {key}"))),
            "the key is sent: {:?}",
            r.headers
        );
    }
    let written = files(data.path());
    assert!(
        written.iter().any(|(p, _)| p.ends_with("llm-cache.db")),
        "{written:?}"
    );
    assert!(written.iter().any(|(p, _)| p.ends_with("runs.db")));
    for (path, bytes) in written.iter().chain(
        [
            (Path::new("stdout").to_path_buf(), out.stdout.clone()),
            (Path::new("stderr").to_path_buf(), out.stderr.clone()),
        ]
        .iter(),
    ) {
        assert!(
            !bytes.windows(key.len()).any(|w| w == key.as_bytes()),
            "{} holds the key",
            path.display()
        );
    }
}

/// `time` as an HTTP date (IMF-fixdate).
fn http_date(time: SystemTime) -> String {
    let secs = time.duration_since(UNIX_EPOCH).unwrap().as_secs() as i64;
    let (days, rest) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil from days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let weekday = ["Thu", "Fri", "Sat", "Sun", "Mon", "Tue", "Wed"][days.rem_euclid(7) as usize];
    let months = [
        "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
    ];
    format!(
        "{weekday}, {day:02} {} {year} {:02}:{:02}:{:02} GMT",
        months[month as usize - 1],
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

#[test]
fn retry_after_as_a_date_is_waited_for_and_json_mode_falls_back_once_refused() {
    assert_eq!(
        http_date(UNIX_EPOCH + Duration::from_secs(784_111_777)),
        "Sun, 06 Nov 1994 08:49:37 GMT"
    );
    let data = tempfile::tempdir().unwrap();
    // A server without JSON mode that is busy once, asking to come back in 2-3 s.
    let (url, _, seen) = serve_recording(|i, body| {
        if body.contains("response_format") {
            return (
                400,
                "",
                "{\"error\": {\"message\": \"Unrecognized request argument supplied: response_format\"}}".into(),
            );
        }
        if i == 1 {
            let at = http_date(SystemTime::now() + Duration::from_secs(3));
            let header: &'static str = Box::leak(format!("Retry-After: {at}\r\n").into_boxed_str());
            return (429, header, "{\"error\": \"busy\"}".into());
        }
        (200, "", all_wait(body))
    });
    let one_at_a_time = ["--llm-concurrency", "1"];
    let out = eval_llm(data.path(), &url, &one_at_a_time)
        .success()
        .get_output()
        .stdout
        .clone();
    let v = json(&out);
    assert_eq!(v["llm_errors"], 0, "{v}");
    let requests = seen.lock().unwrap().clone();
    assert!(
        requests[0].body.contains("\"json_object\""),
        "JSON mode asked for first"
    );
    assert!(
        requests[1..]
            .iter()
            .all(|r| !r.body.contains("response_format")),
        "and never again once refused"
    );
    let gap = requests[2].at - requests[1].at;
    assert!(gap >= Duration::from_secs(2), "waited {gap:?} for the date");
    assert!(gap < Duration::from_secs(10), "{gap:?}");
    // A server with JSON mode keeps getting it.
    let (url, _, seen) = serve_recording(|_, body| (200, "", all_wait(body)));
    eval_llm(tempfile::tempdir().unwrap().path(), &url, &one_at_a_time).success();
    let requests = seen.lock().unwrap().clone();
    assert!(!requests.is_empty());
    assert!(requests.iter().all(|r| r.body.contains("\"json_object\"")));
}

/// Every robot waits, as a [`Reply`].
fn waits(_: usize, body: &str) -> (u16, &'static str, String) {
    (200, "", all_wait(body))
}

/// An LLM run killed between two waves resumes with every LLM option it started with:
/// the resumed episodes still call the same server with the same model, for as many
/// steps, and nothing on the resume's command line repeats them.
#[test]
fn a_killed_llm_run_resumes_with_the_llm() {
    let data = tempfile::tempdir().unwrap();
    let (url, served, seen) = serve_recording(waits);
    let started = dtzoo(data.path())
        .env("DTZOO_FAULT", "eval:wave@2")
        .env("RAYON_NUM_THREADS", "1")
        .args([
            "eval",
            "--model",
            "small",
            "--acting",
            "paper",
            "--suite",
            "random-12",
        ])
        .args([
            "--limit",
            "8",
            "--wave",
            "2",
            "--llm",
            "openai",
            "--llm-after",
            "2",
        ])
        .args([
            "--llm-steps",
            "2",
            "--llm-model",
            "resume-test",
            "--llm-backoff",
            "0",
        ])
        .args(["--llm-base-url", &url, "--json"])
        .output()
        .unwrap();
    assert!(!started.status.success(), "the fault point killed it");
    let db = data.path().join("runs.db");
    let stored = || -> Vec<(i64, i64)> {
        let c =
            rusqlite::Connection::open_with_flags(&db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
                .unwrap();
        let mut q = c
            .prepare("SELECT episode, llm_calls FROM episodes WHERE run = 1 ORDER BY episode")
            .unwrap();
        q.query_map([], |r| Ok((r.get(0)?, r.get(1)?)))
            .unwrap()
            .map(Result::unwrap)
            .collect()
    };
    let before = stored();
    assert_eq!(
        before.len(),
        4,
        "two waves of two episodes stored: {before:?}"
    );
    let asked = served.load(Ordering::SeqCst);
    assert!(asked > 0);

    let out = dtzoo(data.path())
        .args(["eval", "--resume", "1", "--json"])
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let report = json(&out);
    assert_eq!(report["episodes"], 8);
    let takeover = &report["options"]["acting"]["takeover"];
    assert_eq!(takeover["llm"], "openai");
    assert_eq!(takeover["llm_model"], "resume-test");
    assert_eq!(takeover["llm_steps"], 2);
    let after = stored();
    let resumed: Vec<_> = after.iter().filter(|e| !before.contains(e)).collect();
    assert_eq!(resumed.len(), 4);
    assert!(resumed.iter().all(|(_, calls)| *calls > 0), "{after:?}");
    assert!(served.load(Ordering::SeqCst) > asked);
    let requests = seen.lock().unwrap();
    assert!(requests.iter().all(|r| r.body.contains("\"resume-test\"")));

    // The resume plays the run as it started: acting flags beside --resume are refused.
    dtzoo(data.path())
        .args(["eval", "--resume", "1", "--llm", "none"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("leave out --llm"));
}
