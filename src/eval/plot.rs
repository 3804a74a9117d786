//! The paper's figures for a comparison: CSR and SoC against the number of agents,
//! one line per run or published algorithm, as one SVG.

use super::report::Column;
use plotters::prelude::*;
use std::path::Path;

/// Writes the two panels (CSR, SoC) of `columns` to `path` (SVG).
pub fn write_svg(path: &Path, title: &str, columns: &[Column]) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let root = SVGBackend::new(path, (1000, 420)).into_drawing_area();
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
