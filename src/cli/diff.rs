//! `raypack diff`: compare two images pixel by pixel.

use std::path::PathBuf;

use raypack::film;

use super::print;
use crate::Failure;

#[derive(clap::Args)]
pub struct DiffArgs {
    a: PathBuf,
    b: PathBuf,
    /// Write an image of where they differ (black = equal, blue = 1 level, red to white = more).
    #[arg(long)]
    heatmap: Option<PathBuf>,
    /// Exit 1 if any channel differs by more than N levels.
    #[arg(long, value_name = "N")]
    max_diff: Option<u8>,
    /// Exit 1 if fewer than PCT percent of the pixels are identical.
    #[arg(long, value_name = "PCT", value_parser = percent)]
    min_identical: Option<f64>,
}

/// `--min-identical`: a percentage, 0 to 100 (NaN would pass every image).
fn percent(text: &str) -> Result<f64, String> {
    text.parse::<f64>()
        .ok()
        .filter(|value| (0.0..=100.0).contains(value))
        .ok_or_else(|| format!("{text:?} is not a percentage: a number from 0 to 100"))
}

pub fn run(args: &DiffArgs) -> Result<(), Failure> {
    let a = film::read_image(&args.a)?;
    let b = film::read_image(&args.b)?;
    let mismatch = || raypack::Error::SizeMismatch {
        a: args.a.display().to_string(),
        a_size: a.dimensions(),
        b: args.b.display().to_string(),
        b_size: b.dimensions(),
    };
    let report = film::diff(&a, &b).ok_or_else(mismatch)?;
    let mut text = format!(
        "pixels: {}\nidentical: {} ({:.4}%)\noff by more than 1: {}\nmax channel difference: {}\n",
        report.pixels,
        report.identical,
        report.identical_percent(),
        report.off_by_more_than_one,
        report.max_difference
    );
    text.push_str("histogram (largest channel difference: pixels):\n");
    for (difference, count) in report.histogram.iter().enumerate().filter(|(_, &n)| n > 0) {
        text.push_str(&format!("  {difference:>3}: {count}\n"));
    }
    print(&text);
    if let Some(path) = &args.heatmap {
        let map = film::heatmap(&a, &b).ok_or_else(mismatch)?;
        film::write_image(&map, path)?;
    }

    let mut exceeded = Vec::new();
    if let Some(limit) = args.max_diff {
        if report.max_difference > limit {
            exceeded.push(format!(
                "max channel difference {} > --max-diff {limit}",
                report.max_difference
            ));
        }
    }
    if let Some(limit) = args.min_identical {
        if report.identical_percent() < limit {
            exceeded.push(format!(
                "{:.4}% identical < --min-identical {limit}",
                report.identical_percent()
            ));
        }
    }
    if exceeded.is_empty() {
        Ok(())
    } else {
        Err(anyhow::anyhow!(exceeded.join("; "))
            .context("images differ")
            .into())
    }
}
