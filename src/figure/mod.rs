//! What every figure dtzoo draws shares: the embedded font, the colours, and writing a
//! drawing as SVG or PNG (by the file's extension), pure Rust.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// DejaVu Sans (Bitstream Vera licence, `fonts/LICENSE`): text is laid out (and in a
/// PNG drawn) with it, so no system font library is needed.
pub const FONT: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

/// Tableau's ten colours: told apart on screen and in print.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The colour of the `i`th line of a figure.
pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// A figure that can be drawn on any of plotters' backends.
pub trait Drawing {
    /// Its size in pixels.
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Whether `path` names a PNG (by its extension, in any case); anything else is SVG.
pub fn is_png(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
}

/// Writes `figure` to `path`: a PNG where its extension is `.png`, an SVG otherwise.
pub fn write(path: &Path, figure: &impl Drawing) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    register_font().map_err(|e| fail(&e))?;
    let size = figure.size();
    if is_png(path) {
        let root = BitMapBackend::new(path, size).into_drawing_area();
        figure
            .draw(&root)
            .and_then(|()| root.present().map_err(|e| e.to_string()))
    } else {
        let root = SVGBackend::new(path, size).into_drawing_area();
        figure
            .draw(&root)
            .and_then(|()| root.present().map_err(|e| e.to_string()))
    }
    .map_err(|e| fail(&e))
}

/// The SVG text of `figure`.
pub fn svg(figure: &impl Drawing) -> Result<String, String> {
    register_font()?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, figure.size()).into_drawing_area();
        figure.draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(text)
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

/// How a line is drawn, and so its legend swatch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stroke {
    /// Solid with a marker at each point (a run).
    Marked,
    Solid,
    /// Dashed (a published row, a validation curve).
    Dashed,
}

/// The title's band, at the top of every figure.
pub const TITLE_HEIGHT: u32 = 40;

/// A white canvas with `title` in a band at the top, the rest split into the panels'
/// area and the legend's column (`legend_width` pixels at the right).
#[allow(clippy::type_complexity)]
pub fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    legend_width: u32,
) -> Result<(DrawingArea<DB, Shift>, DrawingArea<DB, Shift>), String> {
    let fail = |e: &dyn std::fmt::Display| e.to_string();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let (top, body) = root.split_vertically(TITLE_HEIGHT);
    let font = ("sans-serif", 20).into_font().color(&BLACK);
    top.draw(&Text::new(title.to_string(), (16, 10), font))
        .map_err(|e| fail(&e))?;
    let width = root.dim_in_pixel().0;
    Ok(body.split_horizontally(width.saturating_sub(legend_width)))
}

/// One line of a legend.
pub struct Entry {
    pub label: String,
    pub colour: RGBColor,
    pub stroke: Stroke,
}

/// A legend in its own area: a swatch and a label per line, top to bottom, labels cut
/// to `chars` characters.
pub fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    heading: &str,
    entries: &[Entry],
    chars: usize,
) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| e.to_string();
    let font = ("sans-serif", 13).into_font().color(&BLACK);
    area.draw(&Text::new(heading.to_string(), (12, 16), font.clone()))
        .map_err(|e| fail(&e))?;
    for (i, e) in entries.iter().enumerate() {
        let y = 44 + 24 * i as i32;
        let style = e.colour.stroke_width(3);
        if e.stroke == Stroke::Dashed {
            for x in [12, 24] {
                area.draw(&PathElement::new(vec![(x, y), (x + 8, y)], style))
                    .map_err(|e| fail(&e))?;
            }
        } else {
            area.draw(&PathElement::new(vec![(12, y), (36, y)], style))
                .map_err(|e| fail(&e))?;
        }
        if e.stroke == Stroke::Marked {
            area.draw(&Circle::new((24, y), 4, e.colour.filled()))
                .map_err(|e| fail(&e))?;
        }
        area.draw(&Text::new(
            shorten(&e.label, chars),
            (44, y - 7),
            font.clone(),
        ))
        .map_err(|e| fail(&e))?;
    }
    Ok(())
}

/// `label` cut to `chars` characters, with an ellipsis where cut.
pub fn shorten(label: &str, chars: usize) -> String {
    if label.chars().count() <= chars {
        return label.to_string();
    }
    let cut: String = label.chars().take(chars.saturating_sub(1)).collect();
    format!("{}…", cut.trim_end())
}

#[cfg(test)]
pub mod raster {
    //! What a viewer sees of a figure: its SVG drawn by resvg with the embedded font.
    use super::FONT;
    use plotters::style::RGBColor;
    use resvg::{tiny_skia, usvg};

    pub fn options() -> usvg::Options<'static> {
        let mut opt = usvg::Options::default();
        opt.fontdb_mut().load_font_data(FONT.to_vec());
        opt.fontdb_mut().set_sans_serif_family("DejaVu Sans");
        opt
    }

    pub fn raster(svg: &str, (w, h): (u32, u32)) -> tiny_skia::Pixmap {
        let tree = usvg::Tree::from_str(svg, &options()).expect("the SVG parses");
        let mut pixmap = tiny_skia::Pixmap::new(w, h).expect("a canvas");
        resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
        pixmap
    }

    /// Pixels of `c` (within a little antialiasing) where `inside` holds.
    pub fn count(p: &tiny_skia::Pixmap, c: RGBColor, inside: impl Fn(u32, u32) -> bool) -> usize {
        let close = |a: u8, b: u8| a.abs_diff(b) <= 8;
        (0..p.height())
            .flat_map(|y| (0..p.width()).map(move |x| (x, y)))
            .filter(|&(x, y)| inside(x, y))
            .filter(|&(x, y)| {
                let px = p.pixel(x, y).expect("inside the pixmap").demultiply();
                close(px.red(), c.0) && close(px.green(), c.1) && close(px.blue(), c.2)
            })
            .count()
    }

    /// The bounding boxes of every text of the SVG, as laid out with the embedded font.
    pub fn text_boxes(svg: &str) -> Vec<tiny_skia::Rect> {
        let tree = usvg::Tree::from_str(svg, &options()).expect("the SVG parses");
        let mut out = Vec::new();
        let mut stack = vec![tree.root().clone()];
        while let Some(group) = stack.pop() {
            for node in group.children() {
                match node {
                    usvg::Node::Group(g) => stack.push((**g).clone()),
                    usvg::Node::Text(t) => out.push(t.abs_bounding_box()),
                    _ => {}
                }
            }
        }
        out
    }

    /// The texts of the SVG, in document order.
    pub fn texts(svg: &str) -> Vec<&str> {
        svg.split("</text>")
            .filter_map(|t| t.rsplit_once('>').map(|(_, text)| text.trim()))
            .filter(|t| !t.is_empty())
            .collect()
    }
}
