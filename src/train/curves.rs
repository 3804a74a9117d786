//! Training curves from a run's `log.jsonl`: the loss and the action accuracy against
//! steps (training solid, validation dashed), and the loss against minutes, one colour
//! per run; `dtzoo train` leaves `curves.svg` beside its checkpoints, `dtzoo zoo show M
//! --plot FILE` draws a model's (and others' beside it).

use crate::figure::{self, Drawing, Entry, Stroke, colour};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Deserialize;
use std::path::Path;

/// The figure's size in pixels, and its legend's column.
pub const SIZE: (u32, u32) = (1200, 420);
pub const LEGEND_WIDTH: u32 = 270;
/// The file `train` writes into the run's folder.
pub const FILE: &str = "curves.svg";

/// One point of a curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub step: usize,
    pub loss: f64,
    pub accuracy: f64,
    pub seconds: f64,
}

/// One run's log: training windows and validations.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Curve {
    pub label: String,
    pub train: Vec<Point>,
    pub validation: Vec<Point>,
}

/// What the reader needs of a line of `log.jsonl` (the rest, as `lr`, is skipped).
#[derive(Deserialize)]
struct Line {
    kind: Kind,
    step: usize,
    loss: f64,
    accuracy: f64,
    seconds: f64,
}

#[derive(Deserialize)]
#[serde(rename_all = "lowercase")]
enum Kind {
    Train,
    Validation,
}

impl Curve {
    /// Reads `log.jsonl` text; a line it cannot read is an error naming the line.
    pub fn parse(label: &str, text: &str) -> Result<Curve, String> {
        let mut curve = Curve {
            label: label.to_string(),
            ..Curve::default()
        };
        for (n, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let line: Line = serde_json::from_str(line)
                .map_err(|e| format!("line {}: not a training log line: {e}", n + 1))?;
            let point = Point {
                step: line.step,
                loss: line.loss,
                accuracy: line.accuracy,
                seconds: line.seconds,
            };
            match line.kind {
                Kind::Train => curve.train.push(point),
                Kind::Validation => curve.validation.push(point),
            }
        }
        Ok(curve)
    }

    /// The log of the run folder `dir` (or of the run a checkpoint folder `dir/..` is in).
    pub fn read(label: &str, dir: &Path) -> Result<Curve, String> {
        let path = [dir.join("log.jsonl"), dir.join("../log.jsonl")]
            .into_iter()
            .find(|p| p.is_file())
            .ok_or_else(|| {
                format!(
                    "{}: no training log (log.jsonl) here or above",
                    dir.display()
                )
            })?;
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        Curve::parse(label, &text).map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// The curves of one or more runs.
pub struct Curves<'a> {
    pub title: &'a str,
    pub runs: &'a [Curve],
}

/// Writes the curves of `runs` to `path` (SVG, or PNG by the extension).
pub fn write(path: &Path, title: &str, runs: &[Curve]) -> Result<(), String> {
    figure::write(path, &Curves { title, runs })
}

/// A panel: its caption, x axis, and the value it draws.
struct Panel {
    caption: &'static str,
    x_desc: &'static str,
    x: fn(&Point) -> f64,
    y: fn(&Point) -> f64,
    y_desc: &'static str,
}

const PANELS: [Panel; 3] = [
    Panel {
        caption: "loss",
        x_desc: "steps",
        x: |p| p.step as f64,
        y: |p| p.loss,
        y_desc: "loss",
    },
    Panel {
        caption: "action accuracy",
        x_desc: "steps",
        x: |p| p.step as f64,
        y: |p| p.accuracy,
        y_desc: "accuracy",
    },
    Panel {
        caption: "loss against time",
        x_desc: "minutes",
        x: |p| p.seconds / 60.0,
        y: |p| p.loss,
        y_desc: "loss",
    },
];

impl Drawing for Curves<'_> {
    fn size(&self) -> (u32, u32) {
        SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (plots, legend) = figure::frame(root, self.title, LEGEND_WIDTH)?;
        for (area, panel) in plots.split_evenly((1, 3)).iter().zip(&PANELS) {
            self.panel(area, panel)?;
        }
        let entries: Vec<Entry> = self
            .runs
            .iter()
            .enumerate()
            .flat_map(|(i, c)| {
                [(Stroke::Solid, "training"), (Stroke::Dashed, "validation")].map(
                    |(stroke, what)| Entry {
                        label: format!("{} {what}", c.label),
                        colour: colour(i),
                        stroke,
                    },
                )
            })
            .collect();
        figure::legend(&legend, "runs", &entries, 30)
    }
}

impl Curves<'_> {
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        p: &Panel,
    ) -> Result<(), String> {
        let fail = |e: &dyn std::fmt::Display| e.to_string();
        let points = || {
            self.runs
                .iter()
                .flat_map(|c| c.train.iter().chain(&c.validation))
        };
        let x_max = points().map(p.x).fold(1e-9, f64::max);
        let y_max = points()
            .map(p.y)
            .filter(|v| v.is_finite())
            .fold(1e-9, f64::max);
        // Enough decimals that six ticks read apart (steps are whole).
        let digits = match x_max {
            _ if p.x_desc == "steps" || x_max >= 10.0 => 0,
            _ if x_max >= 1.0 => 1,
            _ => 2,
        };
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .caption(p.caption, ("sans-serif", 16))
            .build_cartesian_2d(0.0..x_max * 1.02, 0.0..y_max * 1.08)
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_labels(6)
            .x_label_formatter(&|v| format!("{v:.digits$}"))
            .x_desc(p.x_desc)
            .y_desc(p.y_desc)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| fail(&e))?;
        for (i, c) in self.runs.iter().enumerate() {
            let style = colour(i).stroke_width(2);
            let line = |v: &[Point]| v.iter().map(|q| ((p.x)(q), (p.y)(q))).collect::<Vec<_>>();
            chart
                .draw_series(LineSeries::new(line(&c.train), style))
                .map_err(|e| fail(&e))?;
            chart
                .draw_series(DashedLineSeries::new(line(&c.validation), 8, 5, style))
                .map_err(|e| fail(&e))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figure::raster::{count, raster, text_boxes};

    fn log(scale: f64) -> String {
        let mut text = String::new();
        for step in (10..=200).step_by(10) {
            let loss = scale * 2.0 / (1.0 + step as f64 / 50.0);
            text += &format!(
                "{{\"kind\":\"train\",\"step\":{step},\"loss\":{loss},\"accuracy\":{},\"lr\":0.001,\"samples_per_s\":50.0,\"seconds\":{}}}\n",
                1.0 - loss / 3.0,
                step as f64 * 1.5
            );
            if step % 50 == 0 {
                text += &format!(
                    "{{\"kind\":\"validation\",\"step\":{step},\"loss\":{},\"accuracy\":0.5,\"seconds\":{}}}\n",
                    loss * 1.1,
                    step as f64 * 1.5
                );
            }
        }
        text
    }

    #[test]
    fn reads_a_log_and_refuses_a_broken_one() {
        let c = Curve::parse("a", &log(1.0)).unwrap();
        assert_eq!((c.train.len(), c.validation.len()), (20, 4));
        assert_eq!(c.validation[0].step, 50);
        let e = Curve::parse("a", "{\"kind\":\"train\"}\n").unwrap_err();
        assert!(e.starts_with("line 1:"), "{e}");
    }

    #[test]
    fn two_runs_on_one_figure_show_both_colours_in_panels_and_legend() {
        let runs = [
            Curve::parse("standard", &log(1.0)).unwrap(),
            Curve::parse("bonus", &log(1.3)).unwrap(),
        ];
        let svg = figure::svg(&Curves {
            title: "standard against bonus",
            runs: &runs,
        })
        .unwrap();
        let pixels = raster(&svg, SIZE);
        let panels = SIZE.0 - LEGEND_WIDTH;
        for i in 0..2 {
            assert!(
                count(&pixels, colour(i), |x, _| x < panels) > 200,
                "run {i} in the panels"
            );
            assert!(
                count(&pixels, colour(i), |x, _| x >= panels) > 20,
                "run {i} in the legend"
            );
        }
        for b in text_boxes(&svg) {
            assert!(b.left() >= 0.0 && b.right() <= SIZE.0 as f32 && b.bottom() <= SIZE.1 as f32);
        }
    }
}
