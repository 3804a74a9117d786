//! The paper's figures for a comparison: CSR and SoC against the number of agents,
//! one line per run or published algorithm, as one SVG or PNG.

use super::report::Column;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// The figure's size in pixels.
const SIZE: (u32, u32) = (1000, 420);

/// DejaVu Sans (Bitstream Vera licence, `fonts/LICENSE`): text is laid out (and in a
/// PNG drawn) with it, so no system font library is needed.
const FONT: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

/// Whether `path` names a PNG (by its extension, in any case); anything else is SVG.
pub fn is_png(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
}

/// Writes the two panels (CSR, SoC) of `columns` to `path`: a PNG where its extension
/// is `.png`, an SVG otherwise.
pub fn write(path: &Path, title: &str, columns: &[Column]) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    // Both backends lay text out with the registered font.
    register_font().map_err(|e| fail(&e))?;
    if is_png(path) {
        draw(
            BitMapBackend::new(path, SIZE).into_drawing_area(),
            title,
            columns,
        )
    } else {
        draw(
            SVGBackend::new(path, SIZE).into_drawing_area(),
            title,
            columns,
        )
    }
    .map_err(|e| fail(&e))
}

/// Makes the embedded font the bitmap backend's `sans-serif` (once).
fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
                .map_err(|_| "the embedded font does not parse".to_string())
        })
        .clone()
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    columns: &[Column],
) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| e.to_string();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let root = root
        .titled(title, ("sans-serif", 18))
        .map_err(|e| fail(&e))?;
    let panels = root.split_evenly((1, 2));
    let max_agents = columns
        .iter()
        .flat_map(|c| c.rows.iter().map(|r| r.agents))
        .max()
        .unwrap_or(1) as f64;
    let max_soc = columns
        .iter()
        .flat_map(|c| c.rows.iter().map(|r| r.soc))
        .fold(1.0f64, f64::max);
    type Pick = fn(&super::report::Row) -> f64;
    let specs: [(&str, f64, Pick); 2] =
        [("CSR", 1.05, |r| r.csr), ("SoC", max_soc * 1.05, |r| r.soc)];
    for (panel, (name, top, pick)) in panels.iter().zip(specs) {
        let mut chart = ChartBuilder::on(panel)
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .caption(format!("{name} against agents"), ("sans-serif", 15))
            .build_cartesian_2d(0.0..max_agents * 1.05, 0.0..top)
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc("agents")
            .y_desc(name)
            .draw()
            .map_err(|e| fail(&e))?;
        for (i, c) in columns.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let points: Vec<(f64, f64)> =
                c.rows.iter().map(|r| (r.agents as f64, pick(r))).collect();
            chart
                .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
                .map_err(|e| fail(&e))?
                .label(c.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| fail(&e))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::report::Row;

    fn columns() -> Vec<Column> {
        let row = |agents, csr, soc| Row {
            agents,
            episodes: 4,
            csr,
            csr_95: None,
            isr: None,
            soc,
            makespan: 0.0,
            cr: None,
        };
        vec![Column {
            label: "a model".into(),
            rows: vec![
                row(8, 0.9, 100.0),
                row(16, 0.5, 400.0),
                row(32, 0.1, 1500.0),
            ],
        }]
    }

    /// The bitmap figure has its text (drawn with the embedded font) and its coloured
    /// line, on white.
    #[test]
    fn a_png_figure_draws_text_and_lines() {
        register_font().unwrap();
        let (w, h) = SIZE;
        let mut buf = vec![0u8; (w * h * 3) as usize];
        draw(
            BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area(),
            "title",
            &columns(),
        )
        .unwrap();
        let px = |x: u32, y: u32| {
            let i = ((y * w + x) * 3) as usize;
            [buf[i], buf[i + 1], buf[i + 2]]
        };
        // The title's band at the top: dark text pixels.
        let dark = (0..w)
            .flat_map(|x| (0..24).map(move |y| (x, y)))
            .filter(|&(x, y)| px(x, y).iter().all(|&c| c < 100))
            .count();
        assert!(dark > 20, "{dark} dark pixels in the title");
        let coloured = (0..w)
            .flat_map(|x| (0..h).map(move |y| (x, y)))
            .filter(|&(x, y)| {
                let [r, g, b] = px(x, y);
                r.max(g).max(b) - r.min(g).min(b) > 60
            })
            .count();
        assert!(coloured > 200, "{coloured} coloured pixels");
    }

    #[test]
    fn the_format_follows_the_extension() {
        assert!(is_png(Path::new("a/b.png")) && is_png(Path::new("B.PNG")));
        assert!(!is_png(Path::new("b.svg")) && !is_png(Path::new("b")));
    }
}
