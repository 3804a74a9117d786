//! Where a program's work goes and what it reads: the data folder's layout in one type.

use std::io;
use std::path::PathBuf;

/// The data folder (stores, runs, trained models, caches), the zoo read in place of the
/// shipped one, and the folder of external experts' manifests.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Workspace {
    pub data: PathBuf,
    /// A zoo folder to read in place of the shipped one (`--zoo`); `None`: the shipped.
    pub zoo: Option<PathBuf>,
    /// External experts' manifests (`--plugins`).
    pub plugins: PathBuf,
}

impl Workspace {
    /// The data folder `data`, the shipped zoo, `plugins/` for external experts.
    pub fn new(data: impl Into<PathBuf>) -> Workspace {
        Workspace {
            data: data.into(),
            zoo: None,
            plugins: PathBuf::from("plugins"),
        }
    }

    /// The run store's file.
    pub fn runs_db(&self) -> PathBuf {
        self.data.join("runs.db")
    }

    /// The store collected from `recipe` (`DATA/stores/RECIPE.db`).
    pub fn store(&self, recipe: &str) -> PathBuf {
        self.data.join("stores").join(format!("{recipe}.db"))
    }

    /// The folder of the training run of the model `name`.
    pub fn training_run(&self, name: &str) -> PathBuf {
        self.data.join("runs").join("train").join(name)
    }

    /// The LLM's response cache.
    pub fn llm_cache(&self) -> PathBuf {
        self.data.join("llm-cache.db")
    }

    /// Why the shipped files (zoo, recipes, prompts) could not be unpacked into the
    /// cache folder: a full disk or a read-only folder is the request's (exit 2), in
    /// words a person acts on; anything else the work's.
    pub fn unpack_failure(&self, e: io::Error) -> super::ApiError {
        let shipped = crate::shipped::unpacked_dir();
        match crate::disk::DiskError::io(&shipped, &e) {
            Some(disk) => super::ApiError::request(disk),
            None => super::ApiError::work(format!(
                "unpacking the shipped files into {}: {e}",
                shipped.display()
            )),
        }
    }

    /// The zoo folder: the one given, or the shipped zoo (unpacked into the cache folder).
    pub fn zoo_dir(&self) -> io::Result<PathBuf> {
        match &self.zoo {
            Some(dir) => Ok(dir.clone()),
            None => Ok(crate::shipped::root()?.join("zoo")),
        }
    }
}
