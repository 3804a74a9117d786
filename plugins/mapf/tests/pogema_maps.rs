//! POGEMA's benchmark maps (shipped in the repository's datasets/pogema) read as POGEMA
//! reads them: 128 Random and 128 Mazes maps, every one a valid grid.

use dtzoo_mapf::format::pogema;
use std::path::PathBuf;

#[test]
fn reads_the_pogema_benchmark_maps() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../datasets/pogema");
    for (file, prefix) in [
        ("random-maps.yaml", "validation-random-seed-"),
        ("mazes-maps.yaml", "validation-mazes-seed-"),
    ] {
        let maps = pogema::read_maps(&dir.join(file)).unwrap();
        assert_eq!(maps.len(), 128, "{file}");
        assert!(maps.iter().all(|m| m.name.starts_with(prefix)), "{file}");
        assert!(
            maps.iter().all(
                |m| (17..=21).contains(&m.grid.width()) && (17..=21).contains(&m.grid.height())
            )
        );
        let density: f64 = maps.iter().map(|m| m.grid.density()).sum::<f64>() / 128.0;
        assert!(
            (0.15..0.35).contains(&density),
            "{file}: mean density {density}"
        );
    }
}
