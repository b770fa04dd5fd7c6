//! `loopdyn plot`: CSV columns as lines, to PNG or SVG (plotters), with axis labels and a legend.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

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
        xs: &xs,
        ys,
        yc: &yc,
        table: &table,
        xr: (x0, x1),
        yr: (y0, y1),
    };
    match ext.as_deref() {
        Some("png") => chart(
            BitMapBackend::new(output, (width, height)).into_drawing_area(),
            title,
            &lines,
        ),
        Some("svg") => chart(
            SVGBackend::new(output, (width, height)).into_drawing_area(),
            title,
            &lines,
        ),
        _ => Err(Error::Argument(format!(
            "{}: the output must end in .png or .svg",
            output.display()
        ))),
    }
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
    let y_desc = if ys.len() == 1 {
        ys[0].clone()
    } else {
        "value".to_string()
    };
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
