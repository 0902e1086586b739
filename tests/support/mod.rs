//! The helper the binary's integration tests share: a temporary working directory with the
//! packing cache inside it, and the real `frostdem` binary run there; and, re-exported, what
//! they share with the solver's tests (`frostdem_testkit`: `repo`, `fixture`, `tiny_scene_path`,
//! `tiny_scene`, `python_module_available`, `csv_lines`, …).
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

// The helpers the solver's tests share too (fixture paths, scene builders, the Python reader
// checks): one copy, in `crates/testkit`.
#[allow(unused_imports)]
pub use frostdem_testkit::*;

/// A JSON file's value (e.g. a run's `summary.json`).
pub fn read_json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The exit code of a finished run (−1 if a signal ended it).
pub fn code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

/// A run's standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A run's standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A temporary working directory and the binary.
pub struct Env {
    /// The directory (removed when dropped).
    pub dir: tempfile::TempDir,
}

impl Env {
    /// A new empty directory.
    pub fn new() -> Env {
        Env {
            dir: tempfile::tempdir().unwrap(),
        }
    }

    /// A path inside the directory.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// `frostdem ARGS` as a command in the directory: the packing cache inside it, no HOME.
    pub fn command(&self, args: &[&str]) -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_frostdem"));
        c.args(args)
            .current_dir(self.dir.path())
            .env("XDG_CACHE_HOME", self.path("cache"))
            .env_remove("HOME");
        c
    }

    /// Runs `frostdem ARGS` in the directory and waits for it.
    pub fn run(&self, args: &[&str]) -> Output {
        self.command(args).output().expect("the binary runs")
    }

    /// The tiny scene (`fixtures/scenes/accuracy-tiny.toml`: implicit 60 s, `duration_min =
    /// 120`) as `s.toml`, its packing (`fixtures/tiny-column.json`) copied beside it as `p.json`.
    pub fn tiny_scene(&self) {
        std::fs::copy(
            repo().join("fixtures/tiny-column.json"),
            self.path("p.json"),
        )
        .unwrap();
        let scene = std::fs::read_to_string(repo().join("fixtures/scenes/accuracy-tiny.toml"))
            .unwrap()
            .replace("../tiny-column.json", "p.json");
        self.write("s.toml", &scene);
    }

    /// Writes a file (creating its directories) and returns its path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path(name);
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d).unwrap();
        }
        std::fs::write(&p, text).unwrap();
        p
    }
}
