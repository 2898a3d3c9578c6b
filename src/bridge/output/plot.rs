//! Plots of a study's history (curves) and of per-fiber values (bars), each written twice: as a
//! PNG (plotters' bitmap backend) and as an SVG (plotters' SVG backend).
//!
//! Text is drawn with DejaVu Sans, shipped in `font/` and compiled into the program (plotters'
//! `ab_glyph` feature), so plots need no system fonts or fontconfig.

use super::{check_length, OutputError};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Picture size in pixels (the SVG uses the same user units).
const SIZE: (u32, u32) = (960, 640);

/// Curve colours (matplotlib's "tab10" order).
const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// One plot of history columns: `ys` against `x`, written as `NAME.png` and `NAME.svg`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotSpec {
    /// File stem, e.g. `force_displacement`.
    pub name: String,
    pub x: String,
    pub ys: Vec<String>,
    pub x_label: String,
    pub y_label: String,
}

/// Plots columns `ys` of a history table against column `x`; writes `out_stem.png` and
/// `out_stem.svg` and returns their paths. Every row must have one value per column; columns
/// must exist and hold finite numbers.
pub fn plot_curves(
    columns: &[String],
    rows: &[Vec<f64>],
    x: &str,
    ys: &[&str],
    x_label: &str,
    y_label: &str,
    out_stem: &Path,
) -> Result<[PathBuf; 2], OutputError> {
    if ys.is_empty() {
        return Err(OutputError::invalid(
            "plot",
            "name at least one column to plot",
        ));
    }
    for (k, row) in rows.iter().enumerate() {
        check_length(
            &format!("history row {k}"),
            row.len(),
            columns.len(),
            "column",
        )?;
    }
    let column = |name: &str| -> Result<Vec<f64>, OutputError> {
        let k = columns.iter().position(|c| c == name).ok_or_else(|| {
            OutputError::invalid(
                format!("column `{name}`"),
                format!("not in the history (columns: {})", columns.join(", ")),
            )
        })?;
        let values: Vec<f64> = rows.iter().map(|r| r[k]).collect();
        super::check_finite(&format!("column `{name}`"), &values)?;
        Ok(values)
    };
    let xs = column(x)?;
    let curves = ys
        .iter()
        .map(|&name| Ok((name.to_string(), column(name)?)))
        .collect::<Result<Vec<_>, OutputError>>()?;
    let picture = Curves {
        x_range: padded_range(xs.iter().copied()),
        y_range: padded_range(curves.iter().flat_map(|c| c.1.iter().copied())),
        xs,
        curves,
        x_label,
        y_label,
    };
    draw_both(out_stem, &picture)
}

/// A bar per fiber (fiber index on the x axis) with a dashed line at the mean, e.g. the tension
/// each fiber of a yarn carries. Writes `out_stem.png` and `out_stem.svg`.
pub fn plot_per_fiber(
    values: &[f64],
    value_label: &str,
    out_stem: &Path,
) -> Result<[PathBuf; 2], OutputError> {
    if values.is_empty() {
        return Err(OutputError::invalid(value_label, "no fibers to plot"));
    }
    super::check_finite(value_label, values)?;
    let picture = Bars {
        values,
        mean: values.iter().sum::<f64>() / values.len() as f64,
        value_label,
    };
    draw_both(out_stem, &picture)
}

/// The plots that suit a history, chosen from its column names; a curve is left out when its
/// x column does not change or its y column is zero throughout (e.g. moment–twist in a tension
/// test, whose `rotation_rad` stays 0):
///
/// | columns | plot (file stem) |
/// |---|---|
/// | `reaction_force_n` against `strain`, else `displacement_m`, else `load_parameter` | `force_strain` / `force_displacement` / `force_load` |
/// | `reaction_moment_nm` against `rotation_rad` | `moment_rotation` |
/// | `tension_ratio`; `tension_in_n`, `tension_out_n` against `load_parameter` (capstan) | `tension_ratio`, `capstan_tensions` |
/// | `conductivity_w_per_mk`; `heat_out_of_hot_w`, `heat_into_cold_w` against `time_s` | `conductivity_time`, `heat_flow_time` |
/// | `broken` against `step` (failure runs) | `broken_segments` |
pub fn default_plots(columns: &[String], rows: &[Vec<f64>]) -> Vec<PlotSpec> {
    let values = |name: &str| -> Option<Vec<f64>> {
        let k = columns.iter().position(|c| c == name)?;
        rows.iter().map(|r| r.get(k).copied()).collect()
    };
    let varies = |name: &str| values(name).is_some_and(|v| v.iter().any(|&x| x != v[0]));
    let shows = |name: &str| values(name).is_some_and(|v| v.iter().any(|&x| x != 0.0));
    let has = |name: &str| columns.iter().any(|c| c == name);
    let spec = |name: &str, x: &str, ys: &[&str], y_label: &str| PlotSpec {
        name: name.to_string(),
        x: x.to_string(),
        ys: ys.iter().map(|y| y.to_string()).collect(),
        x_label: axis_label(x),
        y_label: y_label.to_string(),
    };
    let mut plots = Vec::new();
    if shows("reaction_force_n") {
        let x = if has("strain") {
            Some(("strain", "force_strain"))
        } else if has("displacement_m") {
            Some(("displacement_m", "force_displacement"))
        } else {
            Some(("load_parameter", "force_load"))
        };
        if let Some((x, name)) = x.filter(|(x, _)| varies(x)) {
            plots.push(spec(
                name,
                x,
                &["reaction_force_n"],
                &axis_label("reaction_force_n"),
            ));
        }
    }
    if shows("reaction_moment_nm") && varies("rotation_rad") {
        plots.push(spec(
            "moment_rotation",
            "rotation_rad",
            &["reaction_moment_nm"],
            &axis_label("reaction_moment_nm"),
        ));
    }
    if varies("load_parameter") {
        if shows("tension_ratio") {
            plots.push(spec(
                "tension_ratio",
                "load_parameter",
                &["tension_ratio"],
                "tension ratio T_out / T_in (–)",
            ));
        }
        if shows("tension_in_n") || shows("tension_out_n") {
            plots.push(spec(
                "capstan_tensions",
                "load_parameter",
                &["tension_in_n", "tension_out_n"],
                "tension (N)",
            ));
        }
    }
    if varies("time_s") {
        if shows("conductivity_w_per_mk") {
            plots.push(spec(
                "conductivity_time",
                "time_s",
                &["conductivity_w_per_mk"],
                &axis_label("conductivity_w_per_mk"),
            ));
        }
        if shows("heat_out_of_hot_w") || shows("heat_into_cold_w") {
            plots.push(spec(
                "heat_flow_time",
                "time_s",
                &["heat_out_of_hot_w", "heat_into_cold_w"],
                "heat flow (W)",
            ));
        }
        if shows("mass_loss_kg") {
            plots.push(spec(
                "mass_loss",
                "time_s",
                &["recession_mass_kg", "mass_loss_kg", "ejected_mass_kg"],
                "mass (kg)",
            ));
        }
    }
    if shows("broken") && varies("step") {
        plots.push(spec(
            "broken_segments",
            "step",
            &["broken"],
            "broken segments (–)",
        ));
    }
    plots
}

/// Writes every plot of [`default_plots`] into `dir`; returns the files written.
pub fn write_default_plots(
    dir: &Path,
    columns: &[String],
    rows: &[Vec<f64>],
) -> Result<Vec<PathBuf>, OutputError> {
    let mut written = Vec::new();
    for spec in default_plots(columns, rows) {
        let ys: Vec<&str> = spec.ys.iter().map(String::as_str).collect();
        written.extend(plot_curves(
            columns,
            rows,
            &spec.x,
            &ys,
            &spec.x_label,
            &spec.y_label,
            &dir.join(&spec.name),
        )?);
    }
    Ok(written)
}

/// An axis label from a column name: words, then the unit its suffix names, e.g.
/// `reaction_force_n` → `reaction force (N)`, `conductivity_w_per_mk` → `conductivity (W/(m·K))`.
/// A column without a unit suffix is dimensionless or a count: `strain (–)`.
pub fn axis_label(column: &str) -> String {
    // Longest suffixes first, so `_nm` is not read as `_m`.
    const UNITS: [(&str, &str); 14] = [
        ("_w_per_mk", "W/(m·K)"),
        ("_nm_per_rad", "N·m/rad"),
        ("_n_per_m", "N/m"),
        ("_m2", "m²"),
        ("_nm", "N·m"),
        ("_rad", "rad"),
        ("_pa", "Pa"),
        ("_n", "N"),
        ("_m", "m"),
        ("_j", "J"),
        ("_w", "W"),
        ("_s", "s"),
        ("_k", "K"),
        ("_hz", "Hz"),
    ];
    let (words, unit) = UNITS
        .iter()
        .find_map(|(suffix, unit)| {
            column
                .strip_suffix(suffix)
                .filter(|w| !w.is_empty())
                .map(|w| (w, *unit))
        })
        .unwrap_or((column, "–"));
    format!("{} ({unit})", words.replace('_', " "))
}

/// A tick label: plain decimals for ordinary magnitudes, scientific notation for small or
/// large ones (fiber displacements are often micrometres).
fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".to_string()
    } else if (1e-3..1e4).contains(&a) {
        // Four significant digits, trailing zeros dropped.
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        let text = format!("{v:.decimals$}");
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.2e}")
    }
}

/// The range of the values with 5 % room on each side (and a unit-free room when they are all
/// equal).
fn padded_range(values: impl Iterator<Item = f64>) -> Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else if lo != 0.0 {
        0.05 * lo.abs()
    } else {
        1.0
    };
    lo - pad..hi + pad
}

/// A plotters drawing failure, as its message.
struct DrawFailure(String);

fn draw_failure(e: impl std::fmt::Display) -> DrawFailure {
    DrawFailure(e.to_string())
}

/// Something drawn the same way on every plotters backend.
trait Picture {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), DrawFailure>;
}

/// Curves of history columns against one column.
struct Curves<'a> {
    xs: Vec<f64>,
    /// (column name, values)
    curves: Vec<(String, Vec<f64>)>,
    x_range: Range<f64>,
    y_range: Range<f64>,
    x_label: &'a str,
    y_label: &'a str,
}

impl Picture for Curves<'_> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), DrawFailure> {
        let mut chart = ChartBuilder::on(area)
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(100)
            .build_cartesian_2d(self.x_range.clone(), self.y_range.clone())
            .map_err(draw_failure)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .x_label_formatter(&|v| tick_label(*v))
            .y_label_formatter(&|v| tick_label(*v))
            .axis_desc_style(("sans-serif", 22))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(draw_failure)?;
        for (k, (name, values)) in self.curves.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            let points: Vec<(f64, f64)> = self
                .xs
                .iter()
                .copied()
                .zip(values.iter().copied())
                .collect();
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(draw_failure)?;
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(draw_failure)?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(draw_failure)
    }
}

/// One bar per fiber and a dashed line at the mean.
struct Bars<'a> {
    values: &'a [f64],
    mean: f64,
    value_label: &'a str,
}

impl Picture for Bars<'_> {
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), DrawFailure> {
        let n = self.values.len();
        let x_end = n as f64 - 0.5;
        let mut chart = ChartBuilder::on(area)
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(100)
            .build_cartesian_2d(
                -0.5..x_end,
                padded_range(self.values.iter().copied().chain([0.0])),
            )
            .map_err(draw_failure)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("fiber")
            .y_desc(self.value_label)
            .x_labels(n.min(20))
            .x_label_formatter(&|v| {
                // Only whole numbers are fiber indices.
                if (v - v.round()).abs() < 1e-6 {
                    format!("{}", v.round() as i64)
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|v| tick_label(*v))
            .axis_desc_style(("sans-serif", 22))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(draw_failure)?;
        chart
            .draw_series(self.values.iter().enumerate().map(|(i, &v)| {
                let x = i as f64;
                Rectangle::new([(x - 0.4, 0.0), (x + 0.4, v)], COLOURS[0].filled())
            }))
            .map_err(draw_failure)?;
        let mean_style = COLOURS[1].stroke_width(2);
        chart
            .draw_series(DashedLineSeries::new(
                [(-0.5, self.mean), (x_end, self.mean)],
                8,
                6,
                mean_style,
            ))
            .map_err(draw_failure)?
            .label(format!("mean {}", tick_label(self.mean)))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], mean_style));
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(draw_failure)
    }
}

/// Draws `picture` as `out_stem.png` and `out_stem.svg`.
fn draw_both(out_stem: &Path, picture: &impl Picture) -> Result<[PathBuf; 2], OutputError> {
    register_font()?;
    let png = out_stem.with_extension("png");
    let svg = out_stem.with_extension("svg");
    if let Some(parent) = png.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| OutputError::io(parent, e))?;
    }
    draw_on(BitMapBackend::new(&png, SIZE).into_drawing_area(), picture).map_err(|message| {
        OutputError::Plot {
            path: png.clone(),
            message: message.0,
        }
    })?;
    draw_on(SVGBackend::new(&svg, SIZE).into_drawing_area(), picture).map_err(|message| {
        OutputError::Plot {
            path: svg.clone(),
            message: message.0,
        }
    })?;
    Ok([png, svg])
}

fn draw_on<DB: DrawingBackend>(
    area: DrawingArea<DB, Shift>,
    picture: &impl Picture,
) -> Result<(), DrawFailure> {
    area.fill(&WHITE).map_err(draw_failure)?;
    picture.draw(&area)?;
    area.present().map_err(draw_failure)
}

/// Makes DejaVu Sans plotters' `sans-serif` font (once per process).
fn register_font() -> Result<(), OutputError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("font/DejaVuSans.ttf"),
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(OutputError::invalid(
            "plot font",
            "the shipped DejaVu Sans font could not be loaded",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STANDARD: [&str; 8] = [
        "step",
        "load_parameter",
        "displacement_m",
        "rotation_rad",
        "reaction_force_n",
        "reaction_moment_nm",
        "energy_j",
        "iterations",
    ];

    fn names(columns: &[&str]) -> Vec<String> {
        columns.iter().map(|c| c.to_string()).collect()
    }

    /// A tension history: displacement and force grow, rotation stays 0, moment is noise.
    fn tension_rows() -> Vec<Vec<f64>> {
        (0..5)
            .map(|k| {
                let l = k as f64 / 4.0;
                vec![
                    k as f64,
                    l,
                    1e-5 * l,
                    0.0,
                    0.8 * l,
                    1e-19 * l,
                    1e-6 * l * l,
                    2.0,
                ]
            })
            .collect()
    }

    fn temp_stem(name: &str) -> PathBuf {
        // One folder per test: the tests run in parallel and each removes its own.
        std::env::temp_dir()
            .join(format!("fibermech-plot-{}-{name}", std::process::id()))
            .join(name)
    }

    fn plot_names(specs: &[PlotSpec]) -> Vec<&str> {
        specs.iter().map(|s| s.name.as_str()).collect()
    }

    #[test]
    fn an_ablation_history_plots_its_mass_curves() {
        let columns = names(&[
            "time_s",
            "front_position_m",
            "recession_mass_kg",
            "ejected_mass_kg",
            "mass_loss_kg",
            "pieces_ejected",
        ]);
        let rows: Vec<Vec<f64>> = (0..3)
            .map(|k| {
                let t = k as f64;
                vec![t, 1e-5 * t, 1e-9 * t, 0.0, 2e-9 * t, t]
            })
            .collect();
        let plots = default_plots(&columns, &rows);
        assert_eq!(plot_names(&plots), ["mass_loss"]);
        assert_eq!(plots[0].x_label, "time (s)");
        assert_eq!(plots[0].ys.len(), 3);
    }

    #[test]
    fn axis_labels_carry_the_unit_of_the_column_suffix() {
        assert_eq!(axis_label("reaction_force_n"), "reaction force (N)");
        assert_eq!(axis_label("reaction_moment_nm"), "reaction moment (N·m)");
        assert_eq!(axis_label("displacement_m"), "displacement (m)");
        assert_eq!(axis_label("rotation_rad"), "rotation (rad)");
        assert_eq!(
            axis_label("conductivity_w_per_mk"),
            "conductivity (W/(m·K))"
        );
        assert_eq!(axis_label("time_s"), "time (s)");
        assert_eq!(axis_label("load_parameter"), "load parameter (–)");
        assert_eq!(axis_label("strain"), "strain (–)");
    }

    #[test]
    fn default_plots_follow_the_study() {
        let standard = names(&STANDARD);
        let tension = default_plots(&standard, &tension_rows());
        assert_eq!(plot_names(&tension), ["force_displacement"]);
        assert_eq!(tension[0].x_label, "displacement (m)");
        assert_eq!(tension[0].y_label, "reaction force (N)");

        // Torsion: twist grows, the prescribed displacement stays 0.
        let torsion: Vec<Vec<f64>> = (0..4)
            .map(|k| {
                let l = k as f64 / 3.0;
                vec![k as f64, l, 0.0, 0.1 * l, 1e-12 * l, 2e-4 * l, 0.0, 1.0]
            })
            .collect();
        assert_eq!(
            plot_names(&default_plots(&standard, &torsion)),
            ["moment_rotation"]
        );

        // A study that adds a strain column is plotted against strain.
        let mut with_strain = names(&STANDARD);
        with_strain.push("strain".into());
        let rows: Vec<Vec<f64>> = tension_rows()
            .into_iter()
            .map(|mut r| {
                r.push(r[1] * 0.01);
                r
            })
            .collect();
        assert_eq!(
            plot_names(&default_plots(&with_strain, &rows)),
            ["force_strain"]
        );

        let mut capstan = names(&STANDARD);
        capstan.extend(names(&["tension_in_n", "tension_out_n", "tension_ratio"]));
        let rows: Vec<Vec<f64>> = tension_rows()
            .into_iter()
            .map(|mut r| {
                let l = r[1];
                r.extend([l, 2.0 * l, if l > 0.0 { 2.0 } else { 0.0 }]);
                r
            })
            .collect();
        assert_eq!(
            plot_names(&default_plots(&capstan, &rows)),
            ["force_displacement", "tension_ratio", "capstan_tensions"]
        );

        let conductivity = names(&[
            "step",
            "time_s",
            "heat_out_of_hot_w",
            "heat_into_cold_w",
            "conductivity_w_per_mk",
        ]);
        let rows: Vec<Vec<f64>> = (0..4)
            .map(|k| {
                let t = k as f64 * 1e-3;
                vec![k as f64, t, 1.0, t * 900.0, t * 1e4]
            })
            .collect();
        let plots = default_plots(&conductivity, &rows);
        assert_eq!(plot_names(&plots), ["conductivity_time", "heat_flow_time"]);
        assert_eq!(plots[0].y_label, "conductivity (W/(m·K))");

        let mut damage = names(&STANDARD);
        damage.extend(names(&["broken", "dynamic", "kinetic_energy_j"]));
        let rows: Vec<Vec<f64>> = tension_rows()
            .into_iter()
            .enumerate()
            .map(|(k, mut r)| {
                r.extend([if k > 2 { 1.0 } else { 0.0 }, 0.0, 0.0]);
                r
            })
            .collect();
        assert_eq!(
            plot_names(&default_plots(&damage, &rows)),
            ["force_displacement", "broken_segments"]
        );
        // No rows, no plots.
        assert!(default_plots(&standard, &[]).is_empty());
    }

    #[test]
    fn curves_are_written_as_png_and_svg_with_their_axis_labels() {
        let stem = temp_stem("force_displacement");
        let [png, svg] = plot_curves(
            &names(&STANDARD),
            &tension_rows(),
            "displacement_m",
            &["reaction_force_n"],
            "displacement (m)",
            "reaction force (N)",
            &stem,
        )
        .unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(bytes[..8], *b"\x89PNG\r\n\x1a\n");
        assert!(bytes.len() > 10_000, "PNG of {} bytes", bytes.len());
        // PNG width and height (IHDR, big-endian at bytes 16..24).
        assert_eq!(bytes[16..24], [0, 0, 3, 192, 0, 0, 2, 128]);
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("<svg"));
        assert!(text.contains("displacement (m)") && text.contains("reaction force (N)"));
        assert!(text.contains("<polyline"), "the curve is drawn");
        std::fs::remove_dir_all(stem.parent().unwrap()).unwrap();
    }

    #[test]
    fn bad_history_tables_are_refused() {
        let columns = names(&STANDARD);
        let stem = temp_stem("bad");
        let plot = |rows: &[Vec<f64>], y: &str| {
            plot_curves(&columns, rows, "displacement_m", &[y], "x", "y", &stem)
                .unwrap_err()
                .to_string()
        };
        let err = plot(&tension_rows(), "reaction_force");
        assert!(
            err.contains("column `reaction_force`: not in the history"),
            "{err}"
        );
        let mut rows = tension_rows();
        rows[3][4] = f64::NAN;
        let err = plot(&rows, "reaction_force_n");
        assert!(
            err.contains("column `reaction_force_n`: entry 3 is NaN"),
            "{err}"
        );
        let mut rows = tension_rows();
        rows[1].pop();
        let err = plot(&rows, "reaction_force_n");
        assert_eq!(
            err,
            "history row 1 has 7 entries, expected 8 (one per column)"
        );
        assert!(plot_curves(&columns, &rows, "step", &[], "x", "y", &stem).is_err());
        assert!(!stem.with_extension("png").exists());
    }

    #[test]
    fn per_fiber_bars_are_written_with_their_label_and_mean() {
        let stem = temp_stem("fiber_tension");
        let tension = [0.05, 0.04, 0.045, 0.03, 0.052, 0.041, 0.038];
        let [png, svg] = plot_per_fiber(&tension, "mean tension (N)", &stem).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 5_000);
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(
            text.contains("mean tension (N)") && text.contains(">\nfiber\n</text>"),
            "{text}"
        );
        assert!(text.contains("mean 0.042"), "mean label");
        assert_eq!(text.matches("<rect").count() >= tension.len(), true);
        assert!(plot_per_fiber(&[], "t", &stem).is_err());
        assert!(plot_per_fiber(&[1.0, f64::INFINITY], "t", &stem).is_err());
        std::fs::remove_dir_all(stem.parent().unwrap()).unwrap();
    }

    #[test]
    fn tick_labels_switch_to_scientific_notation_for_small_values() {
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(120.0), "120");
        assert_eq!(tick_label(0.005), "0.005");
        assert_eq!(tick_label(-0.0125), "-0.0125");
        assert_eq!(tick_label(1234.6), "1235");
        assert_eq!(tick_label(2.5e-5), "2.50e-5");
    }
}
