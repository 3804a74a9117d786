//! The readers never panic, whatever the bytes; the generators' output always reads back.

use dtzoo_mapf::format::{json, movingai, pogema};
use dtzoo_mapf::generate::{self, GenSpec, MapKind};
use proptest::prelude::*;

const INSTANCE: &str = r#"{"name": "t", "grid": ["....", ".#..", "...."], "starts": [[0,0],[2,3]], "goals": [[2,0],[0,3]], "max_steps": 16, "goal_changes": [{"step": 3, "agent": 0, "goal": [1, 0]}]}"#;
const ACTIONS: &str = r#"{"actions": [[0, 1], [2, "left"], [4, 3]]}"#;
const SOLUTION: &str = r#"{"expert": "x", "paths": [[[0,0],[1,0],[2,0]], [[2,3],[1,3],[0,3]]], "soc": 4, "makespan": 2, "runtime_ms": 0.5}"#;
const MAP: &str = "type octile\nheight 2\nwidth 3\nmap\n.@.\n...\n";
const SCEN: &str = "version 1\n0\tm.map\t3\t2\t0\t1\t2\t0\t3.0\n";
const YAML: &str = "\"a\": |-\n  ..#\n  ...\n\"b\": |-\n  .\n";

fn read_everything(text: &str) {
    let _ = json::parse_instance(text, "x");
    let _ = json::parse_actions(text, 2);
    let _ = json::parse_solution(text);
    let _ = movingai::parse_map(text);
    let _ = movingai::parse_scen(text);
    let _ = pogema::parse_maps(text);
}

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
                let piece = bytes[a..b].to_vec();
                bytes.splice(a..a, piece);
            }
        }
        String::from_utf8_lossy(&bytes).into_owned()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn arbitrary_text_never_panics(text in ".{0,200}") {
        read_everything(&text);
    }

    #[test]
    fn mutated_files_never_panic(text in prop_oneof![
        mutated(INSTANCE), mutated(ACTIONS), mutated(SOLUTION), mutated(MAP), mutated(SCEN), mutated(YAML)
    ]) {
        read_everything(&text);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn generated_instances_read_back(
        maze in any::<bool>(), width in 1u16..40, height in 1u16..40,
        density in 0.0f64..0.45, agents in 1usize..30, seed in any::<u64>(),
    ) {
        let spec = GenSpec {
            kind: if maze { MapKind::Maze } else { MapKind::Random },
            width, height, density, agents, seed, max_steps: 64,
        };
        if let Ok(inst) = generate::instance(&spec, "g") {
            let text = json::instance_to_string(&inst);
            prop_assert_eq!(json::parse_instance(&text, "other").unwrap(), inst.clone());
            let map = movingai::parse_map(&movingai::map_to_string(inst.grid())).unwrap();
            let scen = movingai::parse_scen(&movingai::scen_to_string("g.map", &inst)).unwrap();
            let back = movingai::instance_from_scen("g", map, &scen, None, 64).unwrap();
            prop_assert_eq!(back, inst);
        }
    }
}

#[test]
fn the_seed_documents_are_valid() {
    assert!(json::parse_instance(INSTANCE, "x").is_ok());
    assert!(json::parse_actions(ACTIONS, 2).is_ok());
    assert!(json::parse_solution(SOLUTION).is_ok());
    assert!(movingai::parse_map(MAP).is_ok());
    assert!(movingai::parse_scen(SCEN).is_ok());
    assert_eq!(pogema::parse_maps(YAML).unwrap().len(), 2);
}
