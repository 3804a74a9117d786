//! Embeds what ships with dtzoo (the zoo, the recipes, the prompt templates and
//! examples): `src/shipped.rs` unpacks it, so that the binary works from any folder.

use std::hash::Hasher;
use std::path::{Path, PathBuf};

const SHIPPED: [&str; 3] = ["zoo", "datasets", "prompts"];

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let mut files = Vec::new();
    for top in SHIPPED {
        println!("cargo:rerun-if-changed={top}");
        walk(&root, &root.join(top), &mut files);
    }
    files.sort();
    let mut hash = std::collections::hash_map::DefaultHasher::new();
    let mut list = String::from("&[\n");
    for (rel, abs) in &files {
        let bytes = std::fs::read(abs).expect("a shipped file reads");
        hash.write(rel.as_bytes());
        hash.write(&bytes);
        list += &format!(
            "    ({rel:?}, include_bytes!({:?}).as_slice()),\n",
            abs.display().to_string()
        );
    }
    list += "]\n";
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("set by cargo"));
    std::fs::write(out.join("shipped_files.rs"), list).expect("OUT_DIR is writable");
    std::fs::write(
        out.join("shipped_id.txt"),
        format!("{:016x}", hash.finish()),
    )
    .expect("OUT_DIR is writable");
}

/// Every file under `dir`, with its path relative to `root` ('/'-separated).
fn walk(root: &Path, dir: &Path, out: &mut Vec<(String, PathBuf)>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            walk(root, &path, out);
        } else if let Ok(rel) = path.strip_prefix(root) {
            let rel: Vec<String> = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            out.push((rel.join("/"), path));
        }
    }
}
