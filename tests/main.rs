//! The integration tests, one binary: each module is one area of the suite (its own doc comment
//! says which), and `common` is what the command-line tests share. One binary links the library
//! and its dependencies once, where a binary per file linked them twenty times.

mod common;

mod analytic;
mod animation;
mod batch_cli;
mod bench_cli;
mod book;
mod bvh;
mod cli;
mod crop;
mod exr;
mod farm;
mod frames;
mod help_docs;
mod memory;
mod output_files;
mod parity;
mod progress;
mod sampling;
mod scene_errors;
mod scene_format_doc;
mod sphere_files;
