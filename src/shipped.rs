//! What ships with dtzoo, embedded in the binary: the zoo (registry, models, variants),
//! the recipes and POGEMA's data (`datasets/`), the prompt templates and examples. The
//! first command that needs them as files unpacks them once into the user's cache
//! folder, `CACHE/shipped/ID/` (ID: a hash of their content; see [`cache_dir`]), so
//! dtzoo works from any folder and after `cargo install` and writes nothing where it
//! runs; `--zoo`, `--prompts` and the data folder add to or override them.

use std::io;
use std::path::{Path, PathBuf};

/// Every shipped file: its path in the repository and its bytes.
static FILES: &[(&str, &[u8])] = include!(concat!(env!("OUT_DIR"), "/shipped_files.rs"));
const ID: &str = include_str!(concat!(env!("OUT_DIR"), "/shipped_id.txt"));

/// A shipped file's bytes, by its path in the repository (`zoo/registry.toml`).
pub fn file(path: &str) -> Option<&'static [u8]> {
    FILES.iter().find(|(p, _)| *p == path).map(|(_, b)| *b)
}

/// Shipped files under a folder (`prompts/examples`), in name order.
pub fn files_under(dir: &str) -> impl Iterator<Item = (&'static str, &'static [u8])> {
    let prefix = format!("{}/", dir.trim_end_matches('/'));
    FILES
        .iter()
        .filter(move |(p, _)| p.starts_with(&prefix))
        .map(|(p, b)| (*p, *b))
}

/// The environment variable naming dtzoo's cache folder.
pub const CACHE_VAR: &str = "DTZOO_CACHE";

/// dtzoo's cache folder: `$DTZOO_CACHE`, else `$XDG_CACHE_HOME/dtzoo`, else
/// `~/.cache/dtzoo` (`%LOCALAPPDATA%\dtzoo` on Windows), else one in the system's
/// temporary folder. What lies there can always be made again.
pub fn cache_dir() -> PathBuf {
    let var = |name: &str| {
        std::env::var_os(name)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    if let Some(dir) = var(CACHE_VAR) {
        return dir;
    }
    let base = var("XDG_CACHE_HOME")
        .or_else(|| var("HOME").map(|h| h.join(".cache")))
        .or_else(|| var("LOCALAPPDATA"));
    match base {
        Some(dir) => dir.join("dtzoo"),
        None => std::env::temp_dir().join("dtzoo-cache"),
    }
}

/// Where the shipped files of this build are (or will be) unpacked.
pub fn unpacked_dir() -> PathBuf {
    cache_dir().join("shipped").join(ID)
}

/// The folder holding the shipped files, unpacked into [`unpacked_dir`] if not yet there.
pub fn root() -> io::Result<PathBuf> {
    let root = unpacked_dir();
    if root.join(".complete").is_file() {
        return Ok(root);
    }
    let parent = root.parent().unwrap_or(&root).to_path_buf();
    // Unpacked beside, then moved in whole: a kill leaves a stray folder, never half a zoo.
    let tmp = parent.join(format!("{ID}.tmp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    for (rel, bytes) in FILES {
        let path = tmp.join(rel);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(&path, bytes)?;
    }
    std::fs::write(tmp.join(".complete"), ID)?;
    match std::fs::rename(&tmp, &root) {
        Ok(()) => Ok(root),
        // Another dtzoo unpacked it first.
        Err(_) if root.join(".complete").is_file() => {
            let _ = std::fs::remove_dir_all(&tmp);
            Ok(root)
        }
        Err(e) => Err(e),
    }
}

/// A file the user names, or else the shipped file of that path or name: `--recipe
/// datasets/paper.toml` and `--recipe paper` work from any folder.
pub fn resolve(given: &Path, folder: &str, ext: &str) -> io::Result<PathBuf> {
    if given.exists() {
        return Ok(given.to_path_buf());
    }
    let text = given.to_string_lossy().replace('\\', "/");
    let mut candidates = vec![text.clone(), format!("{folder}/{text}")];
    if !text.ends_with(&format!(".{ext}")) {
        candidates.push(format!("{folder}/{text}.{ext}"));
    }
    match candidates.iter().find(|c| file(c).is_some()) {
        Some(rel) => Ok(root()?.join(rel)),
        None => Ok(given.to_path_buf()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_zoo_recipes_and_prompts_ship() {
        for path in [
            "zoo/registry.toml",
            "zoo/medium/model.bpk",
            "zoo/variants/base.toml",
            "datasets/paper.toml",
            "datasets/pogema/random-maps.yaml",
            "prompts/system.txt",
        ] {
            assert!(file(path).is_some(), "{path}");
        }
        assert!(files_under("prompts/examples").count() >= 2);
    }

    #[test]
    fn unpacks_once_and_finds_names() {
        let root = root().unwrap();
        let again = super::root().unwrap();
        assert_eq!(root, again);
        assert!(root.starts_with(cache_dir()));
        assert_eq!(
            std::fs::read(root.join("zoo/registry.toml")).unwrap(),
            file("zoo/registry.toml").unwrap()
        );
        let paper = resolve(Path::new("paper"), "datasets", "toml").unwrap();
        assert_eq!(paper, root.join("datasets/paper.toml"));
        let missing = resolve(Path::new("nope"), "datasets", "toml").unwrap();
        assert_eq!(missing, Path::new("nope"));
    }
}
