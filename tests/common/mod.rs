//! What the command-line tests share: running the binary in a folder and reading what it left.

use std::path::Path;
use std::process::{Command, Output};

/// `raypack ARGS` run in `dir`, to completion.
pub fn raypack(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_raypack"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// The names in `dir`, sorted.
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}
