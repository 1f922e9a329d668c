//! A sweep as an SVG line chart: Mrays/s of each series (backend and structure) on the left, the
//! packet speedup over scalar through each structure on the right, against the swept value (a
//! log axis for sphere counts and pixel counts). A series left out over the frame budget ends
//! where it was last measured.
//!
//! Hand-written SVG: a few dozen elements, readable in any browser or on GitHub, no plotting
//! dependency, and the same bytes for the same figures.

use std::fmt::Write;

use super::sweep::Parameter;
use super::{Report, SweepReport};

const WIDTH: f64 = 980.0;
const HEIGHT: f64 = 440.0;
const PANEL_WIDTH: f64 = 400.0;
const PANEL_HEIGHT: f64 = 290.0;
const TOP: f64 = 80.0;
const LEFTS: [f64; 2] = [75.0, 565.0];

/// Line colours by structure (in the order the sweep meets them): scalar, packet, speedup
/// (colour-blind safe, from the Okabe-Ito palette; a structure resolves to `bvh` or `none`).
const COLORS: [[&str; 3]; 2] = [
    ["#0072B2", "#D55E00", "#009E73"],
    ["#56B4E9", "#E69F00", "#CC79A7"],
];

/// One line of a panel.
struct Series {
    name: String,
    color: &'static str,
    /// Dashes tell thread counts apart; colour tells backends and structures apart.
    dash: &'static str,
    points: Vec<(f64, f64)>,
}

/// The SVG of `sweep`, titled with the machine and base scene of `report`.
pub fn sweep_svg(report: &Report, sweep: &SweepReport) -> String {
    let parameter = Parameter::ALL
        .into_iter()
        .find(|p| p.name() == sweep.parameter)
        .unwrap_or(Parameter::Depth);
    let log_x = parameter.log_scale() && sweep.points.iter().all(|p| p.x > 0.0);
    let dashes = ["", "8 4", "2 3", "12 3 2 3"];
    let mut accels: Vec<&str> = Vec::new();
    for row in sweep.points.iter().flat_map(|point| &point.frames) {
        if !accels.contains(&row.accel) {
            accels.push(row.accel);
        }
    }
    let mut rates = Vec::new();
    let mut speedups = Vec::new();
    for (&accel, [scalar, packet, speedup]) in accels.iter().zip(COLORS) {
        for (index, &threads) in report.config.threads.iter().enumerate() {
            let dash = dashes[index % dashes.len()];
            let threads_name = format!("{threads} thread{}", if threads == 1 { "" } else { "s" });
            let series = |backend: &str| -> Vec<(f64, f64, Option<f64>)> {
                sweep
                    .points
                    .iter()
                    .flat_map(|point| {
                        point
                            .frames
                            .iter()
                            .filter(|row| {
                                row.backend == backend
                                    && row.accel == accel
                                    && row.threads == threads
                            })
                            .map(|row| (point.x, row.seconds.mrays_per_s, row.speedup))
                    })
                    .collect()
            };
            for (backend, color) in [("scalar", scalar), ("packet", packet)] {
                rates.push(Series {
                    name: format!("{backend}, {accel}, {threads_name}"),
                    color,
                    dash,
                    points: series(backend).iter().map(|&(x, y, _)| (x, y)).collect(),
                });
            }
            speedups.push(Series {
                name: format!("packet / scalar, {accel}, {threads_name}"),
                color: speedup,
                dash,
                points: series("packet")
                    .iter()
                    .filter_map(|&(x, _, speedup)| Some((x, speedup?)))
                    .collect(),
            });
        }
    }
    let ticks: Vec<(f64, String)> = sweep
        .points
        .iter()
        .map(|point| (point.x, point.label.clone()))
        .collect();
    let x_axis = Axis::new(ticks.iter().map(|t| t.0), log_x);

    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let machine = &report.machine;
    let scene = &report.scene;
    let _ = writeln!(
        svg,
        r#"<text x="{}" y="26" font-size="16" text-anchor="middle">raypack bench: scalar vs packet over {}</text>"#,
        WIDTH / 2.0,
        escape(parameter.axis_title())
    );
    let _ = writeln!(
        svg,
        r##"<text x="{}" y="46" text-anchor="middle" fill="#555">{}, {} cores, {}, {} build; {}{}x{}, depth {}; median of {} runs</text>"##,
        WIDTH / 2.0,
        escape(&machine.cpu_model),
        machine.cores,
        escape(machine.instruction_set),
        machine.profile,
        if parameter == Parameter::Spheres {
            format!("{} layout, ", report.config.layout.name())
        } else {
            String::new()
        },
        scene.width,
        scene.height,
        scene.recursion_depth,
        report.config.runs
    );
    // Rates that span orders of magnitude (the plain loop against the BVH over sphere counts)
    // go on a log axis, where every series stays readable.
    let (low, high) = rates
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), y| {
            (lo.min(y), hi.max(y))
        });
    let log_rates = low > 0.0 && high / low > 20.0;
    let panels = [
        ("Mrays/s (higher is faster)", rates, None, log_rates),
        ("speedup, packet over scalar", speedups, Some(1.0), false),
    ];
    for ((title, series, reference, log_y), left) in panels.into_iter().zip(LEFTS) {
        panel(
            &mut svg,
            left,
            title,
            parameter.axis_title(),
            &series,
            (&x_axis, &ticks),
            reference,
            log_y,
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// Maps data to a `[0, 1]` position along an axis.
struct Axis {
    low: f64,
    high: f64,
    log: bool,
}

impl Axis {
    /// An axis over `values` with a little room at both ends.
    fn new(values: impl Iterator<Item = f64>, log: bool) -> Axis {
        let (low, high) = values
            .map(|v| if log { v.log10() } else { v })
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        let (low, high) = if low.is_finite() {
            (low, high)
        } else {
            (0.0, 1.0)
        };
        let pad = if high > low { (high - low) * 0.06 } else { 0.5 };
        Axis {
            low: low - pad,
            high: high + pad,
            log,
        }
    }

    fn position(&self, value: f64) -> f64 {
        let value = if self.log { value.log10() } else { value };
        (value - self.low) / (self.high - self.low)
    }
}

/// Ticks from 0 to at least `max` at a round step (1, 2 or 5 times a power of ten).
fn nice_ticks(max: f64) -> Vec<f64> {
    let max = if max > 0.0 && max.is_finite() {
        max
    } else {
        1.0
    };
    let rough = max / 5.0;
    let power = 10f64.powf(rough.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * power)
        .find(|&step| step >= rough)
        .unwrap_or(10.0 * power);
    let count = (max / step).ceil() as usize;
    (0..=count).map(|i| i as f64 * step).collect()
}

#[allow(clippy::too_many_arguments)]
fn panel(
    svg: &mut String,
    left: f64,
    title: &str,
    x_title: &str,
    series: &[Series],
    (x_axis, x_ticks): (&Axis, &[(f64, String)]),
    reference: Option<f64>,
    log_y: bool,
) {
    let bottom = TOP + PANEL_HEIGHT;
    let values = || {
        series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .chain(reference)
    };
    let y_max = values().fold(0.0, f64::max);
    // A log axis runs between the powers of ten around the values, a linear one from 0.
    let (y_ticks, y_axis) = if log_y {
        let y_min = values().filter(|&y| y > 0.0).fold(f64::INFINITY, f64::min);
        let (low, high) = (y_min.log10().floor() as i32, y_max.log10().ceil() as i32);
        let high = high.max(low + 1);
        let ticks = (low..=high).map(|power| 10f64.powi(power)).collect();
        let axis = Axis {
            low: f64::from(low),
            high: f64::from(high),
            log: true,
        };
        (ticks, axis)
    } else {
        let ticks = nice_ticks(y_max * 1.05);
        let high = ticks.last().copied().unwrap_or(1.0);
        let axis = Axis {
            low: 0.0,
            high,
            log: false,
        };
        (ticks, axis)
    };
    let px = |x: f64| left + x_axis.position(x) * PANEL_WIDTH;
    let py = |y: f64| bottom - y_axis.position(y) * PANEL_HEIGHT;

    let _ = writeln!(
        svg,
        r#"<text x="{}" y="{}" font-size="14" text-anchor="middle">{}{}</text>"#,
        left + PANEL_WIDTH / 2.0,
        TOP - 12.0,
        escape(title),
        if log_y { ", log scale" } else { "" }
    );
    for &tick in &y_ticks {
        let y = py(tick);
        let _ = writeln!(
            svg,
            r##"<line x1="{left}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#e4e4e4"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
            left + PANEL_WIDTH,
            left - 6.0,
            y + 4.0,
            format_tick(tick)
        );
    }
    for (x, label) in x_ticks {
        let x = px(*x);
        let _ = writeln!(
            svg,
            r##"<line x1="{x:.1}" y1="{bottom}" x2="{x:.1}" y2="{:.1}" stroke="#333"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
            bottom + 5.0,
            bottom + 19.0,
            escape(label)
        );
    }
    let _ = writeln!(
        svg,
        r##"<path d="M{left},{TOP} V{bottom} H{:.1}" fill="none" stroke="#333"/>"##,
        left + PANEL_WIDTH
    );
    let _ = writeln!(
        svg,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}{}</text>"#,
        left + PANEL_WIDTH / 2.0,
        bottom + 38.0,
        escape(x_title),
        if x_axis.log { " (log scale)" } else { "" }
    );
    if let Some(reference) = reference {
        let y = py(reference);
        let _ = writeln!(
            svg,
            r##"<line x1="{left}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#999" stroke-dasharray="3 3"/>"##,
            left + PANEL_WIDTH
        );
    }
    for (index, line) in series.iter().enumerate() {
        let mut sorted = line.points.clone();
        sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
        let path: Vec<String> = sorted
            .iter()
            .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
            .collect();
        let _ = writeln!(
            svg,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="2" stroke-dasharray="{}"/>"#,
            path.join(" "),
            line.color,
            line.dash
        );
        for &(x, y) in &sorted {
            let _ = writeln!(
                svg,
                r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{}"/>"#,
                px(x),
                py(y),
                line.color
            );
        }
        // Legend, top left inside the panel.
        let y = TOP + 14.0 + index as f64 * 17.0;
        let _ = writeln!(
            svg,
            r#"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{}" stroke-width="2" stroke-dasharray="{}"/><text x="{:.1}" y="{:.1}">{}</text>"#,
            left + 10.0,
            left + 34.0,
            line.color,
            line.dash,
            left + 40.0,
            y + 4.0,
            escape(&line.name)
        );
    }
}

fn format_tick(value: f64) -> String {
    if value.fract() == 0.0 {
        format!("{value:.0}")
    } else {
        let text = format!("{value:.3}");
        text.trim_end_matches('0').to_string()
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_maximum() {
        assert_eq!(nice_ticks(9.0), [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(
            nice_ticks(0.9),
            [0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        assert_eq!(nice_ticks(0.0), nice_ticks(1.0));
        assert_eq!(format_tick(0.6000000000000001), "0.6");
        assert_eq!(format_tick(250.0), "250");
    }

    #[test]
    fn log_axes_space_powers_evenly() {
        let axis = Axis::new([4.0, 16.0, 64.0].into_iter(), true);
        let (a, b, c) = (axis.position(4.0), axis.position(16.0), axis.position(64.0));
        assert!((b - a - (c - b)).abs() < 1e-12 && a > 0.0 && c < 1.0);
    }

    #[test]
    fn a_log_rate_axis_has_a_tick_per_power_of_ten() {
        let series = [Series {
            name: "packet, none, 1 thread".into(),
            color: "#000",
            dash: "",
            points: vec![(1.0, 0.2), (1000.0, 300.0)],
        }];
        let x_axis = Axis::new([1.0, 1000.0].into_iter(), true);
        let mut svg = String::new();
        let ticks = [(1.0, "1".to_string())];
        panel(
            &mut svg,
            0.0,
            "Mrays/s",
            "spheres",
            &series,
            (&x_axis, &ticks),
            None,
            true,
        );
        assert!(svg.contains("Mrays/s, log scale"), "{svg}");
        for tick in ["0.1", "1", "10", "100", "1000"] {
            assert!(
                svg.contains(&format!(">{tick}</text>")),
                "no tick {tick}: {svg}"
            );
        }
        // The lowest value sits between the 0.1 and 1 ticks, not at the bottom.
        let mut linear = String::new();
        panel(
            &mut linear,
            0.0,
            "Mrays/s",
            "spheres",
            &series,
            (&x_axis, &ticks),
            None,
            false,
        );
        assert!(!linear.contains("Mrays/s, log scale") && linear.contains(">0</text>"));
    }

    #[test]
    fn text_is_escaped() {
        assert_eq!(escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }
}
