//! One signal against time, drawn by plotters as an SVG string and placed in the page.

use leptos::prelude::*;
use plotters::prelude::*;

use crate::{chart, session::units, units::Quantity};

const WIDTH: u32 = 720;
const HEIGHT: u32 = 280;
/// Tick labels per axis (plotters' own default is 10).
const X_TICKS: usize = 8;
const Y_TICKS: usize = 6;

#[component]
pub fn LineChart(
    /// `data-chart` attribute, for tests and styling.
    id: &'static str,
    /// Heading, e.g. "Pump pressure".
    title: &'static str,
    /// Symbol on the value axis, e.g. "Ps".
    symbol: &'static str,
    quantity: Quantity,
    /// Time in seconds.
    t_s: Vec<f64>,
    /// The signal in SI units.
    values_si: Vec<f64>,
) -> impl IntoView {
    let u = units();
    let t_ms = Quantity::TimeMs.display_all(u, &t_s);
    let values = quantity.display_all(u, &values_si);
    let y_desc = format!("{symbol} ({})", quantity.unit(u));
    let svg = render_svg(&t_ms, &values, &y_desc).unwrap_or_else(|e| {
        leptos::logging::error!("chart {id}: {e}");
        String::new()
    });
    let numbers = chart::summary(&values).map(|s| {
        format!(
            "start {} · end {} · peak {}",
            quantity.format(u, s.start),
            quantity.format(u, s.end),
            quantity.format(u, s.peak)
        )
    });

    view! {
        <figure class="chart" data-chart=id>
            <figcaption>
                <strong>{title}</strong>
                " "
                <span class="numbers">{numbers}</span>
            </figcaption>
            <div class="plot" inner_html=svg></div>
        </figure>
    }
}

fn render_svg(t_ms: &[f64], values: &[f64], y_desc: &str) -> Result<String, String> {
    let (x0, x1) = chart::time_range(t_ms);
    let (y0, y1) = chart::padded_range(values, 0.06);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .x_label_area_size(46)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        let x_decimals = chart::tick_decimals(x0, x1, X_TICKS);
        let y_decimals = chart::tick_decimals(y0, y1, Y_TICKS);
        chart
            .configure_mesh()
            .x_labels(X_TICKS)
            .y_labels(Y_TICKS)
            .x_label_formatter(&|v| format!("{v:.x_decimals$}"))
            .y_label_formatter(&|v| format!("{v:.y_decimals$}"))
            .x_desc("t (ms)")
            .y_desc(y_desc)
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(RGBColor(236, 239, 243))
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(LineSeries::new(
                chart::points(t_ms, values),
                RGBColor(23, 92, 170).stroke_width(2),
            ))
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}
