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
    let axis_error = |what: &str| {
        Error::Csv(CsvError {
            source: src.clone(),
            line: 1,
            column: None,
            message: format!(
                "the {what} values span more than a double can hold with a margin: no axis can be drawn"
            ),
        })
    };
    let (x0, x1) = span(xs.iter().copied()).ok_or_else(|| axis_error("x"))?;
    let (y0, y1) = span(
        table
            .rows
            .iter()
            .flat_map(|r| yc.iter().map(move |&c| r[c])),
    )
    .ok_or_else(|| axis_error("y"))?;
    let title = title.unwrap_or("");
    let ext = output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let lines = Lines {
        x,
        y_desc: &y_label(ys),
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

/// The axis range of `v`: its extent, or a unit around a constant; `None` when the extent
/// (with the 5 % margin the chart adds) overflows, where an axis has no finite ticks.
fn span(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
        (l.min(x), h.max(x))
    });
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        let d = (lo.abs() * 1e-9).max(1.0);
        (lo - d, hi + d)
    };
    let margin = (hi - lo) * 0.05;
    (lo - margin).is_finite().then_some(())?;
    (hi + margin).is_finite().then_some((lo, hi))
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

/// The y axis's label for these columns (`loopdyn solve`'s names, revolute joints): the one
/// column's name, or the quantity all of them are, with the unit if they share it.
fn y_label(ys: &[String]) -> String {
    let known: Option<Vec<(&str, String)>> = ys.iter().map(|y| quantity(y)).collect();
    match (ys, known) {
        ([y], Some(q)) => format!("{y} ({})", q[0].1),
        ([y], None) => y.clone(),
        (_, Some(q)) => {
            let same_symbol = q.iter().all(|(s, _)| *s == q[0].0);
            let same_unit = q.iter().all(|(_, u)| *u == q[0].1);
            match (same_symbol, same_unit) {
                (true, true) => format!("{} ({})", q[0].0, q[0].1),
                (true, false) => q[0].0.to_string(),
                (false, true) => format!("value ({})", q[0].1),
                (false, false) => "value".into(),
            }
        }
        (_, None) => "value".into(),
    }
}

/// The symbol and unit of a column of `loopdyn solve`'s output.
fn quantity(column: &str) -> Option<(&'static str, String)> {
    if column == "passive_deviation" {
        return Some(("|Δq|", "rad".into()));
    }
    let (kind, rest) = column.split_once(':')?;
    let (symbol, unit) = match kind {
        "tau" | "tree_tau" => ("τ", "N·m"),
        "q" => ("q", "rad"),
        "dq" => ("q̇", "rad/s"),
        "ddq" => ("q̈", "rad/s²"),
        "eta" => ("∂τ/∂p", "N·m"),
        "sigma" => ("∂q/∂p", "rad"),
        "dsigma" => ("∂q̇/∂p", "rad/s"),
        _ => return None,
    };
    if rest.is_empty() {
        return None;
    }
    if !symbol.contains('∂') {
        return Some((symbol, unit.into()));
    }
    // `<owner>/<kind>:<joint>`; the first split that gives a parameter kind.
    let parameter = rest
        .match_indices(':')
        .filter(|&(i, _)| i + 1 < rest.len())
        .find_map(|(i, _)| parameter_unit(rest[..i].rsplit_once('/')?.1))?;
    Some((symbol, per(unit, parameter)))
}

/// The unit of a parameter kind (`model::parameters`).
fn parameter_unit(kind: &str) -> Option<&'static str> {
    Some(match kind {
        "mass" => "kg",
        "com_x" | "com_y" | "com_z" | "origin_x" | "origin_y" | "origin_z" => "m",
        "ixx" | "ixy" | "ixz" | "iyy" | "iyz" | "izz" => "kg·m²",
        "origin_roll" | "origin_pitch" | "origin_yaw" => "rad",
        // Revolute joints: N·m·s/rad is N·m·s, the radian being a ratio.
        "viscous" => "N·m·s",
        "coulomb" | "offset" => "N·m",
        "armature" => "kg·m²",
        _ => return None,
    })
}

/// `num` / `den`, one slash: "rad/s" per "kg" is "rad/(s·kg)".
fn per(num: &str, den: &str) -> String {
    let (n, d) = match num.split_once('/') {
        Some((n, d)) => (n, format!("{d}·{den}")),
        None => (num, den.to_string()),
    };
    if d.contains('·') {
        format!("{n}/({d})")
    } else {
        format!("{n}/{d}")
    }
}

#[cfg(test)]
mod tests {
    use super::y_label;

    fn label(ys: &[&str]) -> String {
        y_label(&ys.iter().map(|y| y.to_string()).collect::<Vec<_>>())
    }

    #[test]
    fn y_label_names_the_common_quantity_and_unit() {
        assert_eq!(label(&["tau:joint1", "tree_tau:joint3"]), "τ (N·m)");
        assert_eq!(label(&["q:joint3", "q:joint5"]), "q (rad)");
        assert_eq!(label(&["dq:joint3", "dq:joint5"]), "q̇ (rad/s)");
        assert_eq!(label(&["ddq:a", "ddq:b"]), "q̈ (rad/s²)");
        assert_eq!(
            label(&["eta:link2/mass:joint1", "eta:link3/mass:joint2"]),
            "∂τ/∂p (N·m/kg)"
        );
        assert_eq!(
            label(&["eta:link2/ixx:joint1", "eta:link2/iyz:joint2"]),
            "∂τ/∂p (N·m/(kg·m²))"
        );
        assert_eq!(
            label(&["sigma:link2/mass:joint1", "sigma:link3/mass:joint4"]),
            "∂q/∂p (rad/kg)"
        );
        assert_eq!(
            label(&["dsigma:joint3/origin_x:joint1", "dsigma:link1/com_z:joint4"]),
            "∂q̇/∂p (rad/(s·m))"
        );
        assert_eq!(
            label(&["sigma:joint3/origin_yaw:joint1"]),
            "sigma:joint3/origin_yaw:joint1 (rad/rad)"
        );
        assert_eq!(
            label(&["eta:link2/mass:joint1"]),
            "eta:link2/mass:joint1 (N·m/kg)"
        );
        assert_eq!(label(&["passive_deviation"]), "passive_deviation (rad)");
        // Names with ':' and '/' in them.
        assert_eq!(
            label(&["eta:arm:2/mass:wrist/j1"]),
            "eta:arm:2/mass:wrist/j1 (N·m/kg)"
        );
    }

    #[test]
    fn y_label_falls_back_to_what_the_columns_share() {
        // Same quantity, different units.
        assert_eq!(
            label(&["eta:link2/mass:joint1", "eta:link2/com_x:joint1"]),
            "∂τ/∂p"
        );
        // Different quantities, one unit.
        assert_eq!(label(&["q:joint3", "passive_deviation"]), "value (rad)");
        assert_eq!(label(&["tau:joint1", "q:joint3"]), "value");
        assert_eq!(label(&["tau:joint1", "a"]), "value");
        assert_eq!(label(&["a", "b"]), "value");
        assert_eq!(label(&["a"]), "a");
        // Not a parameter, not a known prefix, no joint.
        assert_eq!(
            label(&["eta:link2/volume:joint1"]),
            "eta:link2/volume:joint1"
        );
        assert_eq!(label(&["theta:joint1"]), "theta:joint1");
        assert_eq!(label(&["tau:"]), "tau:");
        assert_eq!(label(&["eta:link2/mass:"]), "eta:link2/mass:");
    }
}
