//! `loopdyn plot`: CSV columns as lines, to PNG or SVG (plotters), with axis labels and a legend.
//!
//! Both formats are drawn by plotters' SVG backend; a PNG is that SVG rasterized by resvg.
//! plotters' own bitmap backend rasterizes each glyph into a canvas that starts at the pen
//! position, so the part of a glyph left of its origin (a negative left side bearing, as the
//! tail of DejaVu Sans' "j") is cut off: "joint1" came out as "oint1". resvg shapes and draws
//! the text whole, with the system font that plotters measured it with (font-kit's sans-serif).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use resvg::{tiny_skia, usvg};

use super::{Error, Result, error::read};
use crate::io::csv::{CsvError, Table};

pub(super) fn plot(
    csv: &Path,
    x: &str,
    ys: &[String],
    output: &Path,
    width: u32,
    height: u32,
    title: Option<&str>,
) -> Result<()> {
    let src = csv.display().to_string();
    let table = Table::parse(&read(csv)?, &src)?;
    let col = |name: &str| {
        table.column(name).ok_or_else(|| {
            Error::Csv(CsvError {
                source: src.clone(),
                line: 1,
                column: None,
                message: format!("no column '{name}' (columns: {})", table.header.join(", ")),
            })
        })
    };
    let xc = col(x)?;
    let yc: Vec<usize> = ys.iter().map(|y| col(y)).collect::<Result<_>>()?;
    if table.rows.is_empty() {
        return Err(Error::Csv(CsvError {
            source: src.clone(),
            line: 2,
            column: None,
            message: "no rows to plot".into(),
        }));
    }
    if !(16..=10_000).contains(&width) || !(16..=10_000).contains(&height) {
        return Err(Error::Argument(
            "--width and --height must be 16 to 10000 pixels".into(),
        ));
    }
    let xs: Vec<f64> = table.rows.iter().map(|r| r[xc]).collect();
    let (x0, x1) = span(xs.iter().copied());
    let (y0, y1) = span(
        table
            .rows
            .iter()
            .flat_map(|r| yc.iter().map(move |&c| r[c])),
    );
    let title = title.unwrap_or("");
    let ext = output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let lines = Lines {
        x,
        y_desc: &if ys.len() == 1 {
            ys[0].clone()
        } else {
            "value".to_string()
        },
        xs: &xs,
        ys,
        yc: &yc,
        table: &table,
        xr: (x0, x1),
        yr: (y0, y1),
    };
    let png = match ext.as_deref() {
        Some("png") => true,
        Some("svg") => false,
        _ => {
            return Err(Error::Argument(format!(
                "{}: the output must end in .png or .svg",
                output.display()
            )));
        }
    };
    let mut svg = String::new();
    chart(
        SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area(),
        title,
        &lines,
    )?;
    let bytes = if png {
        rasterize(&svg, width, height)?
    } else {
        svg.into_bytes()
    };
    std::fs::write(output, bytes).map_err(|error| Error::Io {
        path: output.display().to_string(),
        error,
    })
}

/// The PNG of an SVG, `width` × `height` pixels.
fn rasterize(svg: &str, width: u32, height: u32) -> Result<Vec<u8>> {
    let failed = |why: String| Error::Argument(format!("rendering the PNG failed: {why}"));
    let mut options = usvg::Options::default();
    let fonts = options.fontdb_mut();
    fonts.load_system_fonts();
    // fontdb's own "sans-serif" is Arial, often absent; plotters laid the text out with
    // fontconfig's choice (through font-kit), so draw it with that one.
    if let Some(family) = sans_serif_family() {
        fonts.set_sans_serif_family(family);
    }
    let tree = usvg::Tree::from_str(svg, &options).map_err(|e| failed(e.to_string()))?;
    let mut pixmap =
        tiny_skia::Pixmap::new(width, height).ok_or_else(|| failed("no pixmap".into()))?;
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| failed(e.to_string()))
}

/// The family the system gives for "sans-serif", as plotters asks for it.
fn sans_serif_family() -> Option<String> {
    use font_kit::{family_name::FamilyName, properties::Properties, source::SystemSource};
    let handle = SystemSource::new()
        .select_best_match(&[FamilyName::SansSerif], &Properties::new())
        .ok()?;
    Some(handle.load().ok()?.family_name())
}

fn span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
        (l.min(x), h.max(x))
    });
    if hi > lo {
        (lo, hi)
    } else {
        (lo - 1.0, hi + 1.0)
    }
}

/// What to draw: x values, the y columns and their names, the axis ranges.
struct Lines<'a> {
    x: &'a str,
    y_desc: &'a str,
    xs: &'a [f64],
    ys: &'a [String],
    yc: &'a [usize],
    table: &'a Table,
    xr: (f64, f64),
    yr: (f64, f64),
}

fn chart<DB: DrawingBackend>(area: DrawingArea<DB, Shift>, title: &str, l: &Lines) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let Lines {
        x,
        y_desc,
        xs,
        ys,
        yc,
        table,
        xr,
        yr,
    } = *l;
    let err =
        |e: DrawingAreaErrorKind<DB::ErrorType>| Error::Argument(format!("drawing failed: {e}"));
    area.fill(&WHITE).map_err(err)?;
    let pad = (yr.1 - yr.0) * 0.05;
    let mut c = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(xr.0..xr.1, (yr.0 - pad)..(yr.1 + pad))
        .map_err(err)?;
    c.configure_mesh()
        .x_desc(x)
        .y_desc(y_desc)
        .draw()
        .map_err(err)?;
    for (k, (&col, name)) in yc.iter().zip(ys).enumerate() {
        let color = Palette99::pick(k).to_rgba();
        c.draw_series(LineSeries::new(
            xs.iter().zip(&table.rows).map(|(&xv, r)| (xv, r[col])),
            color.stroke_width(2),
        ))
        .map_err(err)?
        .label(name.clone())
        .legend(move |(lx, ly)| {
            PathElement::new(vec![(lx, ly), (lx + 20, ly)], color.stroke_width(2))
        });
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    area.present().map_err(err)
}
