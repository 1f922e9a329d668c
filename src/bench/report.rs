//! A [`Report`] as text: a header, then Markdown tables, which read in a terminal and paste into
//! an issue or a README as they are.

use std::fmt::Write;

use super::schedule::Skipped;
use super::{FrameRow, Report, SceneInfo, SweepReport};

/// The whole report: header, full frames, trace-only replay, one table per sweep.
pub fn render(report: &Report) -> String {
    let mut out = header(report);
    if !report.frames.is_empty() || !report.skipped.is_empty() {
        out.push_str(
            "\nFull frames (Mrays/s and speedup from the median tracing time, build apart):\n\n",
        );
        let mut table = frame_table(None);
        frame_rows(&mut table, &report.frames, &report.skipped, None);
        out.push_str(&table.render());
    }
    if let Some(replay) = &report.replay {
        let _ = write!(
            out,
            "\nTrace only, 1 thread: the rays of one frame replayed through the intersection \
             kernels ({}), without shading:\n\n",
            replay.accel
        );
        let mut table = Table::new(&[
            "rays",
            "count",
            "hit",
            "lanes/packet",
            "scalar Mrays/s",
            "packet Mrays/s",
            "speedup",
            "spread s/p",
        ]);
        for kind in &replay.kinds {
            table.row(vec![
                kind.kind.to_string(),
                kind.rays.to_string(),
                percent(kind.hits, kind.rays),
                format!("{:.2}", kind.lanes_per_packet),
                format!("{:.2}", kind.scalar.mrays_per_s),
                format!("{:.2}", kind.packet.mrays_per_s),
                format!("{:.2}x", kind.speedup),
                format!(
                    "{:.0}% / {:.0}%",
                    kind.scalar.spread_percent, kind.packet.spread_percent
                ),
            ]);
        }
        // The same figures for whole shaded frames, so the two read side by side.
        let one_thread: Vec<&FrameRow> = report
            .frames
            .iter()
            .filter(|r| r.threads == 1 && r.accel == replay.accel)
            .collect();
        if let [scalar, packet] = one_thread.as_slice() {
            table.row(vec![
                "full frame".into(),
                scalar.rays.total.to_string(),
                String::new(),
                String::new(),
                format!("{:.2}", scalar.seconds.mrays_per_s),
                format!("{:.2}", packet.seconds.mrays_per_s),
                packet
                    .speedup
                    .map_or_else(String::new, |s| format!("{s:.2}x")),
                format!(
                    "{:.0}% / {:.0}%",
                    scalar.seconds.spread_percent, packet.seconds.spread_percent
                ),
            ]);
        }
        out.push_str(&table.render());
    }
    if let Some(replay) = report
        .replay
        .as_ref()
        .filter(|replay| !replay.kinds.is_empty())
    {
        out.push_str(
            "\nTests made for those rays: box and sphere tests per ray by the scalar geometry, \
             per packet by the packet geometry (a test serves all its lanes):\n\n",
        );
        let mut table = Table::new(&[
            "rays",
            "scalar boxes/ray",
            "scalar spheres/ray",
            "packet boxes/packet",
            "packet spheres/packet",
        ]);
        for kind in &replay.kinds {
            let (scalar, packet) = (kind.scalar_tests_per_ray, kind.packet_tests_per_packet);
            table.row(vec![
                kind.kind.to_string(),
                format!("{:.1}", scalar.boxes),
                format!("{:.1}", scalar.spheres),
                format!("{:.1}", packet.boxes),
                format!("{:.1}", packet.spheres),
            ]);
        }
        out.push_str(&table.render());
    }
    for sweep in &report.sweeps {
        out.push_str(&sweep_table(sweep));
    }
    if !report.notes.is_empty() {
        out.push('\n');
        for note in &report.notes {
            let _ = writeln!(out, "Note: {note}.");
        }
    }
    if report.interrupted {
        out.push_str("\nInterrupted: the tables hold the runs that finished.\n");
    }
    out
}

fn header(report: &Report) -> String {
    let machine = &report.machine;
    let config = &report.config;
    let mut out = String::new();
    let _ = writeln!(out, "raypack {} bench", report.raypack_version);
    let _ = writeln!(
        out,
        "machine: {}, {} cores, packet SIMD {}, {} build",
        machine.cpu_model, machine.cores, machine.instruction_set, machine.profile
    );
    let subject = if report.sweeps.is_empty() {
        "scene"
    } else {
        "base scene"
    };
    let _ = writeln!(out, "{subject}: {}", describe(&report.scene));
    let _ = writeln!(
        out,
        "runs: {} timed after {} warm-up per series (backend and structure) and thread count, \
         alternating the series; threads {}; accel {}; frame budget {} s",
        config.runs,
        config.warmup,
        config
            .threads
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(","),
        config
            .accels
            .iter()
            .map(|accel| accel.name())
            .collect::<Vec<_>>()
            .join(","),
        config.max_frame_seconds
    );
    for warning in &report.warnings {
        let _ = writeln!(out, "warning: {warning}");
    }
    out
}

fn describe(scene: &SceneInfo) -> String {
    format!(
        "{}, {}x{}, depth {}, {} spheres, {} lights{}",
        scene.name,
        scene.width,
        scene.height,
        scene.recursion_depth,
        scene.spheres,
        scene.lights,
        if scene.shadows { "" } else { ", no shadows" }
    )
}

/// A table of full-frame rows; `value` names the swept value's first column.
fn frame_table(value: Option<&str>) -> Table {
    let mut headers = vec![
        "backend",
        "accel",
        "threads",
        "primary",
        "shadow",
        "reflection",
        "build s",
        "min s",
        "median s",
        "Mrays/s",
        "speedup",
        "spread (min-max)",
    ];
    if let Some(name) = value {
        headers.insert(0, name);
    }
    Table::new(&headers)
}

/// Adds `rows`, then a row for each series `skipped`, to a [`frame_table`]; `value` is the swept
/// value of the first column.
fn frame_rows(table: &mut Table, rows: &[FrameRow], skipped: &[Skipped], value: Option<&str>) {
    for row in rows {
        let seconds = &row.seconds;
        let cells = vec![
            row.backend.to_string(),
            row.accel.to_string(),
            row.threads.to_string(),
            row.rays.primary.to_string(),
            row.rays.shadow.to_string(),
            row.rays.reflection.to_string(),
            format!("{:.4}", row.build_seconds),
            format!("{:.4}", seconds.min_seconds),
            format!("{:.4}", seconds.median_seconds),
            format!("{:.2}", seconds.mrays_per_s),
            row.speedup
                .map_or_else(|| "-".into(), |s| format!("{s:.2}x")),
            format!(
                "{:.4}-{:.4} ({:.1}%)",
                seconds.min_seconds, seconds.max_seconds, seconds.spread_percent
            ),
        ];
        table.row(value.into_iter().map(str::to_string).chain(cells).collect());
    }
    for series in skipped {
        // The figures empty, the reason in the last column.
        let mut cells = vec![String::new(); table.headers.len()];
        let first = usize::from(value.is_some());
        cells[first] = series.backend.to_string();
        cells[first + 1] = series.accel.to_string();
        cells[table.headers.len() - 1] = "skipped: over the frame budget".into();
        if let Some(value) = value {
            cells[0] = value.to_string();
        }
        table.row(cells);
    }
}

fn sweep_table(sweep: &SweepReport) -> String {
    let mut table = frame_table(Some(sweep.parameter));
    for point in &sweep.points {
        frame_rows(
            &mut table,
            &point.frames,
            &point.skipped,
            Some(&point.label),
        );
    }
    format!("\nSweep over {}:\n\n{}", sweep.parameter, table.render())
}

fn percent(part: u64, whole: u64) -> String {
    format!("{:.1}%", part as f64 / whole.max(1) as f64 * 100.0)
}

/// A Markdown table with its columns padded to their widest cell; numbers align right.
struct Table {
    headers: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn new(headers: &[&str]) -> Table {
        Table {
            headers: headers.iter().map(|h| h.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    fn render(&self) -> String {
        let widths: Vec<usize> = (0..self.headers.len())
            .map(|column| {
                std::iter::once(&self.headers)
                    .chain(&self.rows)
                    .map(|row| row.get(column).map_or(0, |cell| cell.chars().count()))
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        // A column is numeric when every body cell starts with a digit (or is empty).
        let numeric: Vec<bool> = (0..self.headers.len())
            .map(|column| {
                self.rows.iter().all(|row| {
                    row.get(column)
                        .is_none_or(|cell| cell.chars().next().is_none_or(|c| c.is_ascii_digit()))
                })
            })
            .collect();
        let line = |cells: &[String]| {
            let padded: Vec<String> = cells
                .iter()
                .zip(&widths)
                .zip(&numeric)
                .map(|((cell, &width), &right)| {
                    if right {
                        format!("{cell:>width$}")
                    } else {
                        format!("{cell:<width$}")
                    }
                })
                .collect();
            format!("| {} |\n", padded.join(" | "))
        };
        let rule: Vec<String> = widths
            .iter()
            .zip(&numeric)
            .map(|(&width, &right)| {
                // The rule spans the cell and its two spaces; a colon at its end aligns right.
                let dashes = "-".repeat(width + 1);
                if right {
                    format!("{dashes}:")
                } else {
                    format!("{dashes}-")
                }
            })
            .collect();
        let mut out = line(&self.headers);
        out.push_str(&format!("|{}|\n", rule.join("|")));
        for row in &self.rows {
            out.push_str(&line(row));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_pad_columns_and_align_numbers_right() {
        let mut table = Table::new(&["name", "n"]);
        table.row(vec!["scalar".into(), "7".into()]);
        table.row(vec!["packet".into(), "123".into()]);
        assert_eq!(
            table.render(),
            "| name   |   n |\n|--------|----:|\n| scalar |   7 |\n| packet | 123 |\n"
        );
    }
}
