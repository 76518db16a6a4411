//! The study's charts, as SVG and PNG (plotters): error against cost with the Pareto front, the
//! largest stable dt against stiffness with the predicted limits, and the elasticity cases'
//! error against spacing.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Point, Study};
use springcut::Error;
use springcut::Integrator;

const SIZE: (u32, u32) = (960, 640);
const FONT: &str = "sans-serif";

fn colour(integrator: &str) -> RGBColor {
    match integrator.parse::<Integrator>().ok() {
        Some(Integrator::SeedVerlet) => RGBColor(214, 96, 40),
        Some(Integrator::SymplecticEuler) => RGBColor(40, 110, 200),
        Some(Integrator::ExplicitEuler) => RGBColor(150, 150, 150),
        Some(Integrator::VelocityVerlet) => RGBColor(40, 160, 80),
        Some(Integrator::Xpbd) => RGBColor(170, 60, 170),
        Some(Integrator::ImplicitEuler) => RGBColor(0, 140, 150),
        _ => RGBColor(120, 60, 160),
    }
}

fn chart_error(what: &str, e: impl std::fmt::Display) -> Error {
    Error::field("study charts", format!("drawing the {what}: {e}"))
}

/// The chart text's font: egui's Ubuntu Light, embedded in the binary by
/// `epaint_default_fonts`, so a machine without any installed font still gets labelled charts
/// (plotters' `ab_glyph` backend draws only fonts registered with it and never looks for one).
pub(crate) const FONT_BYTES: &[u8] = epaint_default_fonts::UBUNTU_LIGHT;

/// Registers [`FONT_BYTES`] with plotters under [`FONT`] (it needs one to measure and draw text).
fn register_font() -> Result<(), Error> {
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    if *DONE.get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()) {
        Ok(())
    } else {
        Err(Error::field(
            "study charts",
            "the bundled chart font (Ubuntu Light) did not load; study.json and study.csv were written",
        ))
    }
}

/// Writes `pareto.svg`, `pareto.png`, `stability.svg` and `stability.png` into `dir`, and
/// `elasticity.svg`, `elasticity.png` when the study has elasticity points.
pub fn write_all(study: &Study, dir: &Path) -> Result<(), Error> {
    register_font()?;
    let svg = dir.join("pareto.svg");
    pareto(SVGBackend::new(&svg, SIZE).into_drawing_area(), study)?;
    let png = dir.join("pareto.png");
    pareto(BitMapBackend::new(&png, SIZE).into_drawing_area(), study)?;
    let svg = dir.join("stability.svg");
    stability(SVGBackend::new(&svg, SIZE).into_drawing_area(), study)?;
    let png = dir.join("stability.png");
    stability(BitMapBackend::new(&png, SIZE).into_drawing_area(), study)?;
    if !study.elasticity.is_empty() {
        let svg = dir.join("elasticity.svg");
        elasticity(SVGBackend::new(&svg, SIZE).into_drawing_area(), study)?;
        let png = dir.join("elasticity.png");
        elasticity(BitMapBackend::new(&png, SIZE).into_drawing_area(), study)?;
    }
    Ok(())
}

/// Log range covering `values` with a margin.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) =
        values.filter(|v| v.is_finite() && *v > 0.0).fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi { 1e-3..1.0 } else { lo / 2.0..hi * 2.0 }
}

/// The points no other point beats in both cost and error, by increasing cost.
pub fn pareto_front(points: &[Point]) -> Vec<&Point> {
    let mut done: Vec<&Point> = points.iter().filter(|p| p.error.is_some()).collect();
    done.sort_by(|a, b| a.seconds.total_cmp(&b.seconds));
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for p in done {
        let e = p.error.unwrap_or(f64::INFINITY);
        if e < best {
            best = e;
            front.push(p);
        }
    }
    front
}

/// Both charts' frame: log–log axes with the caption, axis names and labels.
type LogLog<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

fn log_log<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    (x_desc, y_desc): (&str, &str),
) -> Result<LogLog<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 22))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x.log_scale(), y.log_scale())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style((FONT, 14))
        .draw()?;
    Ok(chart)
}

/// The legend of every labelled series, top right.
fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut LogLog<'a, DB>) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()
}

fn pareto<DB: DrawingBackend>(area: DrawingArea<DB, Shift>, study: &Study) -> Result<(), Error> {
    let err = |e| chart_error("pareto chart", e);
    area.fill(&WHITE).map_err(err)?;
    let done: Vec<&Point> = study.points.iter().filter(|p| p.error.is_some()).collect();
    let x = log_range(done.iter().map(|p| p.seconds));
    let y = log_range(done.iter().filter_map(|p| p.error));
    let caption = format!("Error against cost: {}", study.scene);
    let axes = ("wall-clock seconds per simulated second (this machine)", "RMS error ÷ body size");
    let mut chart = log_log(&area, &caption, x, y, axes).map_err(err)?;
    let mut backends: Vec<&str> = done.iter().map(|p| p.backend.as_str()).collect();
    backends.dedup();
    for integrator in Integrator::ALL {
        for backend in &backends {
            let mut runs: Vec<u32> =
                done.iter().filter(|p| p.integrator == integrator.name()).map(|p| p.iterations).collect();
            runs.dedup();
            let (runs_of_integrator, first_run) = (runs.len(), runs.first().copied().unwrap_or(1));
            for iterations in runs {
                let series: Vec<(f64, f64)> = done
                    .iter()
                    .filter(|p| {
                        p.integrator == integrator.name() && p.backend == *backend && p.iterations == iterations
                    })
                    .map(|p| (p.seconds, p.error.unwrap_or_default()))
                    .collect();
                if series.is_empty() {
                    continue;
                }
                let name = if matches!(integrator, Integrator::Xpbd | Integrator::ImplicitEuler) {
                    format!("{} ×{iterations} ({backend})", integrator.name())
                } else {
                    format!("{} ({backend})", integrator.name())
                };
                // Joined in the sweep's dt order (coarsest first), not by cost: timings are noisy.
                let c = colour(integrator.name());
                let dashed = *backend != "cpu";
                // The smaller of two iteration counts drawn faint.
                let faint = dashed || (runs_of_integrator > 1 && iterations == first_run);
                let style = if faint { c.mix(0.5).stroke_width(2) } else { c.stroke_width(2) };
                chart
                    .draw_series(LineSeries::new(series.clone(), style))
                    .map_err(err)?
                    .label(name)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                chart.draw_series(series.iter().map(|&p| Circle::new(p, 4, c.filled()))).map_err(err)?;
            }
        }
    }
    let front: Vec<(f64, f64)> =
        pareto_front(&study.points).iter().map(|p| (p.seconds, p.error.unwrap_or_default())).collect();
    chart
        .draw_series(LineSeries::new(front.clone(), BLACK.stroke_width(1)))
        .map_err(err)?
        .label("Pareto front")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1)));
    chart.draw_series(front.iter().map(|&p| Circle::new(p, 7, BLACK.stroke_width(1)))).map_err(err)?;
    legend(&mut chart).map_err(err)?;
    area.present().map_err(err)
}

fn stability<DB: DrawingBackend>(area: DrawingArea<DB, Shift>, study: &Study) -> Result<(), Error> {
    let err = |e| chart_error("stability chart", e);
    area.fill(&WHITE).map_err(err)?;
    // The stiffness sweep: the points at the scene's own damping.
    let damping = study
        .stability
        .iter()
        .map(|s| s.damping)
        .fold(std::collections::BTreeMap::new(), |mut m, d| {
            *m.entry(d.to_bits()).or_insert(0) += 1;
            m
        })
        .into_iter()
        .max_by_key(|(_, n)| *n)
        .map(|(bits, _)| f64::from_bits(bits))
        .unwrap_or_default();
    let sweep: Vec<_> = study.stability.iter().filter(|s| s.damping == damping).collect();
    let x = log_range(sweep.iter().map(|s| s.stiffness));
    let y = log_range(sweep.iter().flat_map(|s| [s.measured_dt, s.predicted_dt]).filter(|v| v.is_finite()));
    let caption = format!("Largest stable dt (damping {damping:.3} N·s/m): measured (dots), predicted (lines)");
    let axes = ("structural stiffness, N/m (shear and bend scaled with it)", "time step, s");
    let mut chart = log_log(&area, &caption, x, y, axes).map_err(err)?;
    for integrator in Integrator::ALL {
        let c = colour(integrator.name());
        let mut mine: Vec<_> = sweep.iter().filter(|s| s.integrator == integrator.name()).collect();
        mine.sort_by(|a, b| a.stiffness.total_cmp(&b.stiffness));
        let predicted: Vec<(f64, f64)> = mine
            .iter()
            .filter(|s| s.predicted_dt > 0.0 && s.predicted_dt.is_finite())
            .map(|s| (s.stiffness, s.predicted_dt))
            .collect();
        // Velocity Verlet's prediction equals symplectic Euler's: dashed so both show.
        let drawn = if integrator == Integrator::VelocityVerlet {
            chart.draw_series(DashedLineSeries::new(predicted, 10, 8, c.stroke_width(2)))
        } else {
            chart.draw_series(LineSeries::new(predicted, c.stroke_width(2)))
        };
        drawn
            .map_err(err)?
            .label(integrator.name())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart
            .draw_series(
                mine.iter()
                    .filter(|s| s.measured_dt > 0.0)
                    .map(|s| Circle::new((s.stiffness, s.measured_dt), 5, c.filled())),
            )
            .map_err(err)?;
    }
    legend(&mut chart).map_err(err)?;
    area.present().map_err(err)
}

/// Colour of an elasticity case's quantity.
fn quantity_colour(quantity: &str) -> RGBColor {
    match quantity {
        "centroid drop" => RGBColor(214, 96, 40),
        "tip deflection" => RGBColor(40, 110, 200),
        "centroid deflection" => RGBColor(0, 140, 150),
        "poisson ratio" => RGBColor(170, 60, 170),
        "youngs modulus" => RGBColor(150, 150, 150),
        "wave speed" => RGBColor(40, 160, 80),
        _ => RGBColor(120, 60, 160),
    }
}

/// |error| against the spacing (as a fraction of the width), one line per case quantity and
/// Poisson's ratio (ν = 0.25 solid, the others dashed), the 5 % target as a grey line.
fn elasticity<DB: DrawingBackend>(area: DrawingArea<DB, Shift>, study: &Study) -> Result<(), Error> {
    let err = |e| chart_error("elasticity chart", e);
    area.fill(&WHITE).map_err(err)?;
    let width = super::elasticity::WIDTH as f64;
    let points: Vec<_> = study.elasticity.iter().filter(|p| p.error.is_finite() && p.backend == "cpu").collect();
    let x = log_range(points.iter().map(|p| p.spacing / width));
    // Headroom above the 5 % target for the legend.
    let y = log_range(points.iter().map(|p| p.error.abs()).chain([0.2]));
    let caption = "Elasticity: error against spacing (ν = 0.25 solid, 0.45 dashed; grey: the 5 % target)";
    let axes = ("spacing p ÷ the thinnest dimension", "|measured − analytic| ÷ analytic");
    let mut chart = log_log(&area, caption, x.clone(), y, axes).map_err(err)?;
    chart.draw_series(LineSeries::new([(x.start, 0.05), (x.end, 0.05)], RGBColor(160, 160, 160))).map_err(err)?;
    let mut series: Vec<(String, String, u64)> = Vec::new();
    for p in &points {
        let key = (p.case.clone(), p.quantity.clone(), p.poisson_ratio.to_bits());
        if !series.contains(&key) {
            series.push(key);
        }
    }
    for (case, quantity, nu) in series {
        let nu = f64::from_bits(nu);
        let mut line: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| p.case == case && p.quantity == quantity && p.poisson_ratio == nu)
            .map(|p| (p.spacing / width, p.error.abs().max(1e-6)))
            .collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        let c = quantity_colour(&quantity);
        let style = c.stroke_width(2);
        let name = format!("{case}: {quantity}, ν = {nu:.2}");
        let drawn = if (nu - 0.25).abs() < 1e-6 {
            chart.draw_series(LineSeries::new(line.clone(), style))
        } else {
            chart.draw_series(DashedLineSeries::new(line.clone(), 10, 6, style))
        };
        drawn.map_err(err)?.label(name).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        chart.draw_series(line.iter().map(|&p| Circle::new(p, 4, c.filled()))).map_err(err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()
        .map_err(err)?;
    area.present().map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Defect 13: the charts took their font from the system (DejaVu) and drew no text on a
    /// machine without one. The font is now compiled in, and a caption drawn with it puts ink
    /// where the caption is and nowhere else on a white bitmap.
    #[test]
    fn chart_text_needs_no_system_font() {
        assert!(FONT_BYTES.len() > 10_000 && FONT_BYTES[..4] == [0, 1, 0, 0], "not a TrueType font");
        register_font().unwrap();
        let (w, h) = (320u32, 80u32);
        let mut pixels = vec![0u8; (w * h * 3) as usize];
        {
            let area = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            area.fill(&WHITE).unwrap();
            area.draw_text("Largest stable dt", &(FONT, 28).into_font().color(&BLACK), (10, 10)).unwrap();
            area.present().unwrap();
        }
        let dark = |x: u32, y: u32| pixels[((y * w + x) * 3) as usize] < 128;
        let inked = |ys: std::ops::Range<u32>| {
            ys.flat_map(|y| (0..w).map(move |x| (x, y))).filter(|&(x, y)| dark(x, y)).count()
        };
        assert!(inked(10..40) > 200, "no text pixels where the caption is: {}", inked(10..40));
        assert_eq!(inked(50..80), 0, "ink below the caption");
    }
}
