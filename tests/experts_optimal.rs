//! The optimal experts against each other, against a brute-force joint-space search,
//! and against the optimal sums of costs computed outside (CBSH2-RTC) in
//! ../shared/benchmarks/optimal; ODrM* with ε > 1 within its bound; LaCAM valid.

use dtzoo::experts::{Registry, solve_checked};
use dtzoo_mapf::format::json::read_instance;
use dtzoo_mapf::generate::{self, GenSpec, MapKind};
use dtzoo_mapf::{Budget, CellGraph, Expert, Instance, Pos};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::path::PathBuf;

fn expert(name: &str) -> std::sync::Arc<dyn Expert> {
    Registry::default().get(name).expect("a built-in expert")
}

/// Exhaustive Dijkstra over joint states (cells, done flags): an agent on its goal may
/// be declared done (it then stays and costs nothing); every other agent pays 1 a step.
fn brute_force_soc(instance: &Instance) -> Option<u64> {
    let graph = CellGraph::new(instance.grid());
    let id = |p: Pos| graph.id(p).unwrap();
    let goals: Vec<u32> = instance.goals().iter().map(|&p| id(p)).collect();
    let start: Vec<u32> = instance.starts().iter().map(|&p| id(p)).collect();
    let n = start.len();
    let all = (1u32 << n) - 1;
    let mut best: HashMap<(Vec<u32>, u32), u64> = HashMap::new();
    let mut open = BinaryHeap::new();
    best.insert((start.clone(), 0), 0);
    open.push(Reverse((0u64, start, 0u32)));
    while let Some(Reverse((g, cells, done))) = open.pop() {
        if best.get(&(cells.clone(), done)).is_some_and(|&b| b < g) {
            continue;
        }
        if done == all {
            return Some(g);
        }
        // Every joint move: each agent picks (cell, done) among its options.
        let options: Vec<Vec<(u32, bool, u64)>> = (0..n)
            .map(|k| {
                let c = cells[k];
                if done >> k & 1 == 1 {
                    return vec![(c, true, 0)];
                }
                let mut v: Vec<(u32, bool, u64)> =
                    graph.neighbours(c).iter().map(|&m| (m, false, 1)).collect();
                v.push((c, false, 1));
                if c == goals[k] {
                    v.push((c, true, 0));
                }
                v
            })
            .collect();
        let mut choice = vec![0usize; n];
        'joint: loop {
            let next: Vec<(u32, bool, u64)> = (0..n).map(|k| options[k][choice[k]]).collect();
            let ok = (0..n).all(|i| {
                (i + 1..n).all(|j| {
                    next[i].0 != next[j].0
                        && !(next[i].0 == cells[j] && next[j].0 == cells[i] && cells[i] != cells[j])
                })
            });
            if ok {
                let c2: Vec<u32> = next.iter().map(|x| x.0).collect();
                let d2 = next
                    .iter()
                    .enumerate()
                    .fold(0, |m, (k, x)| m | (u32::from(x.1) << k));
                let g2 = g + next.iter().map(|x| x.2).sum::<u64>();
                let key = (c2.clone(), d2);
                if best.get(&key).is_none_or(|&b| g2 < b) {
                    best.insert(key, g2);
                    open.push(Reverse((g2, c2, d2)));
                }
            }
            for k in 0..n {
                choice[k] += 1;
                if choice[k] < options[k].len() {
                    continue 'joint;
                }
                choice[k] = 0;
            }
            break;
        }
    }
    None
}

fn small_instances(count: u64, sizes: &[u16], agents: &[usize]) -> Vec<Instance> {
    let mut out = Vec::new();
    let mut seed = 0;
    while out.len() < count as usize {
        let size = sizes[seed as usize % sizes.len()];
        let spec = GenSpec {
            kind: if seed % 3 == 2 {
                MapKind::Maze
            } else {
                MapKind::Random
            },
            width: size,
            height: size + (seed % 2) as u16,
            density: 0.2,
            agents: agents[(seed / 2) as usize % agents.len()],
            seed,
            max_steps: 64,
        };
        if let Ok(i) = generate::instance(&spec, format!("small-{seed}")) {
            out.push(i);
        }
        seed += 1;
    }
    out
}

#[test]
fn cbs_and_odrmstar_agree_with_brute_force_on_tiny_instances() {
    let (cbs, cg, odr) = (
        expert("cbs"),
        expert("cbs:heuristic=cg,target=false,rectangle=false,corridor=false,disjoint=false"),
        expert("odrmstar"),
    );
    for inst in small_instances(40, &[3, 4], &[2, 3]) {
        let want = brute_force_soc(&inst);
        // Without a plan there is nothing to wait for: the experts must just not claim one.
        let budget = Budget::seconds(if want.is_some() { 10.0 } else { 0.3 });
        let soc = |e: &dyn Expert| solve_checked(e, &inst, &budget).ok().map(|s| s.soc);
        let (a, w, b) = (soc(cbs.as_ref()), soc(cg.as_ref()), soc(odr.as_ref()));
        assert_eq!(a, want, "{}: CBS {a:?}, brute force {want:?}", inst.name());
        assert_eq!(
            w,
            want,
            "{}: CBS with CG, no reasoning and no disjoint splitting {w:?}, brute force {want:?}",
            inst.name()
        );
        assert_eq!(
            b,
            want,
            "{}: ODrM* {b:?}, brute force {want:?}",
            inst.name()
        );
    }
}

#[test]
fn cbs_and_odrmstar_agree_on_300_small_instances() {
    let (cbs, odr) = (expert("cbs"), expert("odrmstar"));
    // Each reasoning alone, with no heuristic to hide a wrong split, and the plainest
    // CBS with CG: all must find CBS's optimum.
    let variants = [
        "cbs:heuristic=cg,target=false,rectangle=false,corridor=false,disjoint=false",
        "cbs:heuristic=none,rectangle=false,corridor=false,disjoint=false",
        "cbs:heuristic=none,target=false,corridor=false,disjoint=false",
        "cbs:heuristic=none,target=false,rectangle=false,disjoint=false",
        "cbs:heuristic=none,target=false,rectangle=false,corridor=false,disjoint=true",
    ]
    .map(|name| (name, expert(name)));
    let mut both = 0;
    for inst in small_instances(300, &[6, 8, 10], &[2, 3, 4, 5, 6]) {
        let budget = Budget::seconds(5.0);
        let a = solve_checked(cbs.as_ref(), &inst, &budget);
        let b = solve_checked(odr.as_ref(), &inst, &budget);
        for (name, variant) in &variants {
            if let (Ok(a), Ok(w)) = (&a, &solve_checked(variant.as_ref(), &inst, &budget)) {
                assert_eq!(
                    a.soc,
                    w.soc,
                    "{}: cbs {} vs {name} {}",
                    inst.name(),
                    a.soc,
                    w.soc
                );
            }
        }
        if let (Ok(a), Ok(b)) = (&a, &b) {
            assert_eq!(
                a.soc,
                b.soc,
                "{}: CBS {} vs ODrM* {}",
                inst.name(),
                a.soc,
                b.soc
            );
            both += 1;
        }
    }
    assert!(both >= 290, "both solved only {both} of 300");
}

#[test]
fn inflated_odrmstar_stays_within_its_bound() {
    let cbs = expert("cbs");
    for eps in ["1.5", "3"] {
        let odr = expert(&format!("odrmstar:eps={eps}"));
        let factor: f64 = eps.parse().unwrap();
        for inst in small_instances(60, &[6, 8], &[3, 4, 5]) {
            let budget = Budget::seconds(5.0);
            let (Ok(opt), Ok(sub)) = (
                solve_checked(cbs.as_ref(), &inst, &budget),
                solve_checked(odr.as_ref(), &inst, &budget),
            ) else {
                continue;
            };
            assert!(
                sub.soc as f64 <= factor * opt.soc as f64 + 1e-9,
                "{}: {} > {eps} x {}",
                inst.name(),
                sub.soc,
                opt.soc
            );
            assert!(sub.soc >= opt.soc);
        }
    }
}

fn shared() -> Option<PathBuf> {
    let dir = std::env::var_os("DTZOO_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    dir.join("benchmarks/optimal/optimal-soc.csv")
        .is_file()
        .then_some(dir)
}

#[test]
fn optimal_experts_match_the_outside_optimum() {
    let Some(dir) = shared() else {
        eprintln!("skipped: no shared/benchmarks/optimal here (set DTZOO_SHARED)");
        return;
    };
    let base = dir.join("benchmarks/optimal");
    let csv = std::fs::read_to_string(base.join("optimal-soc.csv")).unwrap();
    let experts: Vec<(String, std::sync::Arc<dyn Expert>, f64)> = vec![
        ("cbs".into(), expert("cbs"), 1.0),
        ("cbs:target=false".into(), expert("cbs:target=false"), 1.0),
        (
            "cbs:rectangle=false".into(),
            expert("cbs:rectangle=false"),
            1.0,
        ),
        (
            "cbs:corridor=false".into(),
            expert("cbs:corridor=false"),
            1.0,
        ),
        ("cbs:disjoint=true".into(), expert("cbs:disjoint=true"), 1.0),
        (
            "cbs:heuristic=cg,target=false,rectangle=false,corridor=false,disjoint=false".into(),
            expert("cbs:heuristic=cg,target=false,rectangle=false,corridor=false,disjoint=false"),
            1.0,
        ),
        ("odrmstar".into(), expert("odrmstar"), 1.0),
        ("odrmstar:eps=1.5".into(), expert("odrmstar:eps=1.5"), 1.5),
    ];
    let mut rows = 0;
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (name, optimal): (&str, u64) = (f[0], f[2].trim().parse().unwrap());
        let inst = read_instance(&base.join("instances").join(format!("{name}.json"))).unwrap();
        for (label, e, factor) in &experts {
            let s = solve_checked(e.as_ref(), &inst, &Budget::seconds(120.0))
                .unwrap_or_else(|err| panic!("{label} on {name}: {err}"));
            if *factor == 1.0 {
                assert_eq!(s.soc, optimal, "{label} on {name}");
            } else {
                assert!(
                    s.soc >= optimal && s.soc as f64 <= factor * optimal as f64,
                    "{label} on {name}: {} vs {optimal}",
                    s.soc
                );
            }
        }
        rows += 1;
    }
    assert_eq!(rows, 160);
}

#[test]
fn lacam_plans_are_valid() {
    for name in ["lacam", "lacam-first"] {
        let e = expert(name);
        for inst in small_instances(100, &[8, 12, 16], &[4, 8, 16, 24]) {
            solve_checked(e.as_ref(), &inst, &Budget::seconds(0.5))
                .unwrap_or_else(|err| panic!("{name} on {}: {err}", inst.name()));
        }
    }
}

#[test]
fn cbs_matches_cbsh2_rtc_where_a_loose_pair_key_once_overestimated() {
    // WDG's cache once kept a pair's extra cost under a key without the other agents'
    // visits; another node with the same key but costlier paths reused it, and with
    // disjoint splitting CBS returned 357 here. CBSH2-RTC's optimum is 356. (The
    // default splits plainly, and then every key holds all the constraints.)
    let spec: dtzoo::eval::suite::SuiteSpec = "pogema-random:15:a24".parse().unwrap();
    let suite = dtzoo::eval::suite::resolve(&spec).unwrap();
    let inst = suite
        .instances
        .iter()
        .find(|i| i.name() == "validation-random-seed-014-a24")
        .expect("POGEMA's 15th random map at 24 agents");
    for name in ["cbs:disjoint=true", "cbs", "cbs:heuristic=cg,disjoint=true"] {
        let s = solve_checked(expert(name).as_ref(), inst, &Budget::seconds(30.0)).unwrap();
        assert_eq!(s.soc, 356, "{name}");
    }
}
