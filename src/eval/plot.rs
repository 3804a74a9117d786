//! The figure of a comparison, as a paper prints it: one panel per metric (CSR, ISR,
//! SoC, makespan) against the benchmark's agent counts, each run a colour with markers
//! and its CSR's 95 % interval as error bars, published baselines dashed, and a legend
//! with a swatch per line beside the panels, never over them. SVG or PNG.

use super::report::Row;
use crate::figure::{self, Drawing, colour};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The figure's size in pixels.
pub const SIZE: (u32, u32) = (1200, 760);
/// The legend's column, at the figure's right edge.
pub const LEGEND_WIDTH: u32 = 330;
/// The longest label the legend prints (the table has the whole of it): room for a
/// model, its preset, its run and its setting.
const LABEL_CHARS: usize = 38;

/// One line of the figure.
#[derive(Debug, Clone)]
pub struct Series<'a> {
    /// What the legend says (shortened to fit).
    pub label: String,
    pub rows: &'a [Row],
    /// A published result: dashed, no markers, no intervals.
    pub published: bool,
}

/// Writes the figure of `series` to `path`: a PNG where its extension is `.png`, an
/// SVG otherwise.
pub fn write(path: &Path, title: &str, series: &[Series]) -> Result<(), String> {
    figure::write(path, &Figure::new(title, series, true))
}

/// The SVG text of the figure; `legend: false` leaves the legend's column blank (the
/// tests compare the two to see that the legend covers nothing).
pub fn svg(title: &str, series: &[Series], legend: bool) -> Result<String, String> {
    figure::svg(&Figure::new(title, series, legend))
}

/// A metric's panel: its name, its axis' top, and how to read it from a row.
struct Metric {
    name: &'static str,
    top: f64,
    value: fn(&Row) -> Option<f64>,
}

struct Figure<'a> {
    title: &'a str,
    series: &'a [Series<'a>],
    /// The agent counts, in order: the x axis' categories.
    agents: Vec<usize>,
    legend: bool,
}

impl Drawing for Figure<'_> {
    fn size(&self) -> (u32, u32) {
        SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (plots, legend) = figure::frame(root, self.title, LEGEND_WIDTH)?;
        for (panel, metric) in plots.split_evenly((2, 2)).iter().zip(self.metrics()) {
            self.panel(panel, &metric)?;
        }
        if self.legend {
            let entries: Vec<figure::Entry> = self
                .series
                .iter()
                .enumerate()
                .map(|(i, s)| figure::Entry {
                    label: s.label.clone(),
                    colour: colour(i),
                    stroke: if s.published {
                        figure::Stroke::Dashed
                    } else {
                        figure::Stroke::Marked
                    },
                })
                .collect();
            figure::legend(&legend, "runs and baselines", &entries, LABEL_CHARS)?;
        }
        Ok(())
    }
}

impl<'a> Figure<'a> {
    fn new(title: &'a str, series: &'a [Series<'a>], legend: bool) -> Figure<'a> {
        let mut agents: Vec<usize> = series
            .iter()
            .flat_map(|s| s.rows.iter().map(|r| r.agents))
            .collect();
        agents.sort_unstable();
        agents.dedup();
        Figure {
            title,
            series,
            agents,
            legend,
        }
    }

    fn metrics(&self) -> [Metric; 4] {
        let top = |f: fn(&Row) -> f64| {
            let max = self
                .series
                .iter()
                .flat_map(|s| s.rows.iter().map(f))
                .fold(1.0f64, f64::max);
            max * 1.08
        };
        [
            Metric {
                name: "CSR",
                top: 1.05,
                value: |r| Some(r.csr),
            },
            Metric {
                name: "ISR",
                top: 1.05,
                value: |r| r.isr,
            },
            Metric {
                name: "SoC",
                top: top(|r| r.soc),
                value: |r| Some(r.soc),
            },
            Metric {
                name: "makespan",
                top: top(|r| r.makespan),
                value: |r| Some(r.makespan),
            },
        ]
    }

    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        metric: &Metric,
    ) -> Result<(), String> {
        let fail = |e: &dyn std::fmt::Display| e.to_string();
        let n = self.agents.len().max(1) as i32;
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .caption(metric.name, ("sans-serif", 16))
            .build_cartesian_2d((0..n - 1).into_segmented(), 0.0..metric.top)
            .map_err(|e| fail(&e))?;
        let agents = &self.agents;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(agents.len())
            .x_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => agents
                    .get(*i as usize)
                    .map_or(String::new(), |a| a.to_string()),
                _ => String::new(),
            })
            .y_label_formatter(&|v| {
                if metric.top > 10.0 {
                    format!("{v:.0}")
                } else {
                    format!("{v:.1}")
                }
            })
            .x_desc("agents")
            .y_desc(metric.name)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| fail(&e))?;
        for (i, s) in self.series.iter().enumerate() {
            let style = colour(i).stroke_width(2);
            let points: Vec<(SegmentValue<i32>, f64)> = s
                .rows
                .iter()
                .filter_map(|r| {
                    let x = agents.binary_search(&r.agents).ok()? as i32;
                    Some((SegmentValue::CenterOf(x), (metric.value)(r)?))
                })
                .collect();
            if s.published {
                chart
                    .draw_series(DashedLineSeries::new(points, 8, 5, style))
                    .map_err(|e| fail(&e))?;
                continue;
            }
            chart
                .draw_series(LineSeries::new(points.clone(), style))
                .map_err(|e| fail(&e))?;
            chart
                .draw_series(
                    points
                        .iter()
                        .map(|p| Circle::new(p.clone(), 4, colour(i).filled())),
                )
                .map_err(|e| fail(&e))?;
            if metric.name == "CSR" {
                // The 95 % interval of each CSR, with caps.
                let bar = colour(i).mix(0.8).stroke_width(1);
                for r in s.rows {
                    let (Ok(x), Some([lo, hi])) = (agents.binary_search(&r.agents), r.csr_95)
                    else {
                        continue;
                    };
                    let x = SegmentValue::CenterOf(x as i32);
                    let caps = [lo, hi].map(|y| {
                        EmptyElement::at((x.clone(), y))
                            + PathElement::new(vec![(-5, 0), (5, 0)], bar)
                    });
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            vec![(x.clone(), lo), (x, hi)],
                            bar,
                        )))
                        .map_err(|e| fail(&e))?;
                    chart.draw_series(caps).map_err(|e| fail(&e))?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::report::wilson;
    use crate::figure::raster::{count, raster, text_boxes, texts};
    use crate::figure::shorten;
    use resvg::tiny_skia;

    fn rows(csr: [f64; 3], scale: f64) -> Vec<Row> {
        [8, 16, 32]
            .into_iter()
            .zip(csr)
            .map(|(agents, csr)| Row {
                agents,
                episodes: 128,
                csr,
                csr_95: Some(wilson(csr, 128)),
                isr: Some((csr + 1.0) / 2.0),
                soc: scale * agents as f64,
                makespan: scale,
                cr: None,
            })
            .collect()
    }

    /// Four runs (long labels among them) and two published lines.
    fn figure(legend: bool) -> String {
        let data = [
            rows([1.0, 0.9, 0.5], 20.0),
            rows([0.9, 0.6, 0.2], 30.0),
            rows([0.8, 0.4, 0.1], 40.0),
            rows([0.7, 0.3, 0.0], 50.0),
            rows([1.0, 1.0, 0.9], 15.0),
            rows([1.0, 0.8, 0.4], 25.0),
        ];
        let labels = [
            "quickstart-tiny paper (run 1)",
            "small paper (run 2)",
            "small decentralised, --mask-walls false, --yield-after off (run 3)",
            "small shielded (run 4)",
            "LaCAM (published)",
            "SCRIMP (published)",
        ];
        let series: Vec<Series> = labels
            .iter()
            .zip(&data)
            .enumerate()
            .map(|(i, (label, rows))| Series {
                label: label.to_string(),
                rows,
                published: i >= 4,
            })
            .collect();
        svg("dtzoo compare: random-10", &series, legend).unwrap()
    }

    const PANELS: u32 = SIZE.0 - LEGEND_WIDTH;

    #[test]
    fn the_legend_covers_nothing_and_shows_every_colour() {
        let (with, without) = (raster(&figure(true), SIZE), raster(&figure(false), SIZE));
        // The panels are pixel for pixel the same with and without the legend.
        let differ = (0..SIZE.1)
            .flat_map(|y| (0..PANELS).map(move |x| (x, y)))
            .filter(|&(x, y)| with.pixel(x, y) != without.pixel(x, y))
            .count();
        assert_eq!(differ, 0, "pixels of the panels that the legend changes");
        for i in 0..6 {
            let in_legend = count(&with, colour(i), |x, _| x >= PANELS);
            let in_panels = count(&with, colour(i), |x, _| x < PANELS);
            assert!(
                in_legend > 20,
                "series {i}: {in_legend} pixels of its swatch"
            );
            assert!(
                in_panels > 200,
                "series {i}: {in_panels} pixels of its lines"
            );
            assert_eq!(count(&without, colour(i), |x, _| x >= PANELS), 0);
        }
    }

    #[test]
    fn every_text_lies_inside_the_canvas() {
        let boxes = text_boxes(&figure(true));
        assert!(boxes.len() > 30, "{} texts laid out", boxes.len());
        for b in boxes {
            assert!(
                b.left() >= 0.0
                    && b.top() >= 0.0
                    && b.right() <= SIZE.0 as f32
                    && b.bottom() <= SIZE.1 as f32,
                "a text at {b:?} leaves the {SIZE:?} canvas"
            );
        }
    }

    /// The figure's structure: its texts in order (titles, ticks, the legend).
    #[test]
    fn the_figure_says_what_it_shows() {
        let svg = figure(true);
        let texts = texts(&svg);
        for tick in ["8", "16", "32"] {
            assert_eq!(
                texts.iter().filter(|t| **t == tick).count(),
                4,
                "{tick}: a tick per panel"
            );
        }
        // The agent counts are categories, not a continuous axis with ticks between.
        for between in ["2.0", "4.0", "6.0"] {
            assert!(!texts.contains(&between), "a tick {between}");
        }
        insta::assert_snapshot!(texts.join("\n"));
    }

    #[test]
    fn a_png_figure_draws_text_and_lines() {
        let path = std::env::temp_dir().join(format!("dtzoo-plot-{}.png", std::process::id()));
        let data = rows([0.9, 0.5, 0.1], 10.0);
        let one = [Series {
            label: "a model".into(),
            rows: &data,
            published: false,
        }];
        write(&path, "title", &one).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let png = tiny_skia::Pixmap::decode_png(&bytes).unwrap();
        assert_eq!((png.width(), png.height()), SIZE);
        let dark = count(&png, RGBColor(0, 0, 0), |_, y| y < figure::TITLE_HEIGHT);
        assert!(dark > 20, "{dark} dark pixels in the title");
        assert!(count(&png, colour(0), |x, _| x < PANELS) > 200);
    }

    #[test]
    fn the_format_follows_the_extension() {
        assert!(figure::is_png(Path::new("a/b.png")) && figure::is_png(Path::new("B.PNG")));
        assert!(!figure::is_png(Path::new("b.svg")) && !figure::is_png(Path::new("b")));
        assert_eq!(shorten("short", LABEL_CHARS), "short");
        assert_eq!(
            shorten(&"x".repeat(40), LABEL_CHARS).chars().count(),
            LABEL_CHARS
        );
    }
}
