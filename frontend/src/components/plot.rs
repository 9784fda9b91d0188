//! A chart: plotters draws it as SVG (axes with units, sensible ticks, a legend, limit lines,
//! bands, markers, shaded spans); the component places it in the page and reads out the values
//! under the pointer. Values arrive in display units (see [`crate::units`]).

use leptos::prelude::*;
use plotters::prelude::*;

use crate::chart;

/// The chart the layers are drawn on: an SVG string, both axes linear in f64 (a log axis is
/// drawn in its logarithms).
type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    plotters::coord::cartesian::Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// Drawing size of a chart that shares a row with another (two per row at 1280 px).
pub const WIDTH: u32 = 760;
pub const HEIGHT: u32 = 320;
/// Drawing size of a chart across the page (the fleet, a pump's history): drawn larger rather
/// than scaled up, so its text stays the size of the others'.
pub const WIDE: (u32, u32) = (1200, 420);

/// Colours of the app's charts (also the legend's).
pub mod colour {
    use plotters::style::RGBColor;
    pub const BLUE: RGBColor = RGBColor(23, 92, 170);
    pub const ORANGE: RGBColor = RGBColor(214, 120, 0);
    pub const RED: RGBColor = RGBColor(179, 38, 30);
    pub const GREEN: RGBColor = RGBColor(46, 125, 50);
    pub const GREY: RGBColor = RGBColor(110, 120, 130);
    pub const PURPLE: RGBColor = RGBColor(106, 27, 154);
}

/// How the x values read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum XAxis {
    /// Plain numbers in the x unit.
    #[default]
    Linear,
    /// Unix seconds, labelled as dates.
    Date,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    Circle,
    Triangle,
    Cross,
}

/// Something drawn on the chart.
#[derive(Debug, Clone)]
pub enum Layer {
    /// A polyline through the points.
    Line {
        label: String,
        colour: RGBColor,
        points: Vec<(f64, f64)>,
        dashed: bool,
    },
    /// A filled band: (x, lower, upper).
    Band {
        label: String,
        colour: RGBColor,
        points: Vec<(f64, f64, f64)>,
    },
    /// Points.
    Markers {
        label: String,
        colour: RGBColor,
        shape: Shape,
        points: Vec<(f64, f64)>,
    },
    /// A horizontal line across the chart (a limit).
    Level {
        label: String,
        colour: RGBColor,
        y: f64,
    },
    /// A vertical line with its name at the top (a frequency, a date).
    Marker {
        label: String,
        colour: RGBColor,
        x: f64,
    },
    /// A shaded span of x (a step window).
    Span { x0: f64, x1: f64 },
}

/// A whole chart.
#[derive(Debug, Clone, Default)]
pub struct Spec {
    /// Axis titles with their units: `"t (s)"`, `"Ps (MPa)"`.
    pub x_desc: String,
    pub y_desc: String,
    pub x_axis: XAxis,
    /// Log-scaled value axis (positive values only).
    pub y_log: bool,
    pub layers: Vec<Layer>,
    /// Fixed ranges (default: the data's, padded).
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// Names of x = 0, 1, 2, … (a categorical axis, e.g. serial numbers).
    pub categories: Vec<String>,
    /// Units of x and y, for the readout (`"s"`, `"MPa"`).
    pub x_unit: String,
    pub y_unit: String,
    /// Across the page ([`WIDE`]) rather than half of it.
    pub wide: bool,
}

/// The drawn chart and where its plotting area lies, for reading positions back.
#[derive(Debug, Clone, Default)]
pub struct Drawn {
    pub svg: String,
    /// The plotting area in SVG pixels: left, right.
    pub px: (i32, i32),
    pub x_range: (f64, f64),
    /// The SVG's width in pixels.
    pub width: u32,
}

impl Spec {
    fn size(&self) -> (u32, u32) {
        if self.wide { WIDE } else { (WIDTH, HEIGHT) }
    }

    fn y_of(&self, y: f64) -> Option<f64> {
        if self.y_log {
            (y > 0.0 && y.is_finite()).then(|| y.log10())
        } else {
            y.is_finite().then_some(y)
        }
    }

    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for layer in &self.layers {
            match layer {
                Layer::Line { points, .. } | Layer::Markers { points, .. } => {
                    xs.extend(points.iter().map(|p| p.0));
                    ys.extend(points.iter().map(|p| p.1));
                }
                Layer::Band { points, .. } => {
                    xs.extend(points.iter().map(|p| p.0));
                    ys.extend(points.iter().flat_map(|p| [p.1, p.2]));
                }
                Layer::Level { y, .. } => ys.push(*y),
                Layer::Marker { x, .. } => xs.push(*x),
                Layer::Span { .. } => {}
            }
        }
        let x = self.x_range.unwrap_or_else(|| match chart::extent(&xs) {
            Some((a, b)) if b > a => (a, b),
            _ => chart::padded_range(&xs, 0.05),
        });
        let y = self.y_range.unwrap_or_else(|| {
            if self.y_log {
                let (lo, hi) = chart::decade_range(&ys);
                (lo, hi)
            } else {
                chart::padded_range(&ys, 0.08)
            }
        });
        (x, y)
    }

    /// Draw the chart.
    pub fn draw(&self) -> Result<Drawn, String> {
        let ((x0, x1), (ylo, yhi)) = self.ranges();
        let (y0, y1) = if self.y_log {
            (ylo.log10(), yhi.log10())
        } else {
            (ylo, yhi)
        };
        let mut svg = String::new();
        let px;
        {
            let root = SVGBackend::with_string(&mut svg, self.size()).into_drawing_area();
            root.fill(&WHITE).map_err(|e| e.to_string())?;
            let mut chart = ChartBuilder::on(&root)
                .margin(12)
                .margin_right(24)
                .x_label_area_size(46)
                .y_label_area_size(74)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|e| e.to_string())?;
            let x_ticks = 7;
            let y_ticks = if self.y_log {
                ((y1 - y0).round() as usize + 1).clamp(2, 10)
            } else {
                6
            };
            let x_decimals = chart::tick_decimals(x0, x1, x_ticks);
            let y_decimals = chart::tick_decimals(y0, y1, y_ticks);
            let date_axis = self.x_axis == XAxis::Date;
            let categories = &self.categories;
            let x_ticks = if categories.is_empty() {
                x_ticks
            } else {
                categories.len().min(24)
            };
            let y_log = self.y_log;
            chart
                .configure_mesh()
                .x_labels(x_ticks)
                .y_labels(y_ticks)
                .x_label_formatter(&|v| {
                    if !categories.is_empty() {
                        let i = v.round();
                        if (v - i).abs() < 1e-6 && i >= 0.0 {
                            categories.get(i as usize).cloned().unwrap_or_default()
                        } else {
                            String::new()
                        }
                    } else if date_axis {
                        chart::date(*v)
                    } else {
                        format!("{v:.x_decimals$}")
                    }
                })
                .y_label_formatter(&|v| {
                    if y_log {
                        format!("1e{}", v.round())
                    } else {
                        format!("{v:.y_decimals$}")
                    }
                })
                .x_desc(self.x_desc.as_str())
                .y_desc(self.y_desc.as_str())
                .label_style(("sans-serif", 15))
                .axis_desc_style(("sans-serif", 15))
                .light_line_style(RGBColor(236, 239, 243))
                .draw()
                .map_err(|e| e.to_string())?;
            let fills = self.draw_fills(&mut chart, y0, y1)?;
            let lines = self.draw_lines(&mut chart, (x0, x1), (y0, y1))?;
            let legend = fills || lines;
            if legend {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperLeft)
                    .background_style(WHITE.mix(0.6))
                    .border_style(BLACK.mix(0.25))
                    .label_font(("sans-serif", 13))
                    .draw()
                    .map_err(|e| e.to_string())?;
            }
            let (xs, _) = chart.plotting_area().get_pixel_range();
            px = (xs.start, xs.end);
            root.present().map_err(|e| e.to_string())?;
        }
        Ok(Drawn {
            svg,
            px,
            x_range: (x0, x1),
            width: self.size().0,
        })
    }

    /// The spans and bands, under everything else: whether any has a legend entry.
    fn draw_fills<'a>(&self, chart: &mut Chart<'a, 'a>, y0: f64, y1: f64) -> Result<bool, String> {
        let mut legend = false;
        for layer in &self.layers {
            match layer {
                Layer::Span { x0: a, x1: b } => {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(*a, y0), (*b, y1)],
                            colour::BLUE.mix(0.08).filled(),
                        )))
                        .map_err(|e| e.to_string())?;
                }
                Layer::Band {
                    label,
                    colour,
                    points,
                } => {
                    let mut outline: Vec<(f64, f64)> = points
                        .iter()
                        .filter_map(|&(x, lo, _)| Some((x, self.y_of(lo)?)))
                        .collect();
                    outline.extend(
                        points
                            .iter()
                            .rev()
                            .filter_map(|&(x, _, hi)| Some((x, self.y_of(hi)?))),
                    );
                    let style = colour.mix(0.18).filled();
                    chart
                        .draw_series(std::iter::once(Polygon::new(outline, style)))
                        .map_err(|e| e.to_string())?
                        .label(label.as_str())
                        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], style));
                    legend = true;
                }
                _ => {}
            }
        }
        Ok(legend)
    }

    /// The lines, markers, levels and vertical markers over the fills: whether any has a legend
    /// entry.
    fn draw_lines<'a>(
        &self,
        chart: &mut Chart<'a, 'a>,
        (x0, x1): (f64, f64),
        (y0, y1): (f64, f64),
    ) -> Result<bool, String> {
        let mut legend = false;
        for layer in &self.layers {
            match layer {
                Layer::Line {
                    label,
                    colour,
                    points,
                    dashed,
                } => {
                    let pts: Vec<(f64, f64)> = points
                        .iter()
                        .filter_map(|&(x, y)| Some((x, self.y_of(y)?)))
                        .filter(|p| p.0.is_finite())
                        .collect();
                    let style = colour.stroke_width(2);
                    let series = if *dashed {
                        chart
                            .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                            .map_err(|e| e.to_string())?
                    } else {
                        chart
                            .draw_series(LineSeries::new(pts, style))
                            .map_err(|e| e.to_string())?
                    };
                    if !label.is_empty() {
                        series.label(label.as_str()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], style)
                        });
                        legend = true;
                    }
                }
                Layer::Markers {
                    label,
                    colour,
                    shape,
                    points,
                } => {
                    let c = *colour;
                    let pts: Vec<(f64, f64)> = points
                        .iter()
                        .filter_map(|&(x, y)| Some((x, self.y_of(y)?)))
                        .collect();
                    let series = match shape {
                        Shape::Circle => chart.draw_series(
                            pts.into_iter()
                                .map(move |p| Circle::new(p, 4, c.filled()).into_dyn()),
                        ),
                        Shape::Triangle => chart.draw_series(
                            pts.into_iter()
                                .map(move |p| TriangleMarker::new(p, 7, c.filled()).into_dyn()),
                        ),
                        Shape::Cross => chart.draw_series(
                            pts.into_iter()
                                .map(move |p| Cross::new(p, 5, c.stroke_width(2)).into_dyn()),
                        ),
                    }
                    .map_err(|e| e.to_string())?;
                    let shape = *shape;
                    series
                        .label(label.as_str())
                        .legend(move |(x, y)| match shape {
                            Shape::Circle => Circle::new((x + 10, y), 4, c.filled()).into_dyn(),
                            Shape::Triangle => {
                                TriangleMarker::new((x + 10, y), 7, c.filled()).into_dyn()
                            }
                            Shape::Cross => {
                                Cross::new((x + 10, y), 5, c.stroke_width(2)).into_dyn()
                            }
                        });
                    legend = true;
                }
                Layer::Level { label, colour, y } => {
                    let Some(y) = self.y_of(*y) else { continue };
                    let style = colour.stroke_width(2);
                    chart
                        .draw_series(DashedLineSeries::new(vec![(x0, y), (x1, y)], 10, 4, style))
                        .map_err(|e| e.to_string())?
                        .label(label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                    legend = true;
                }
                Layer::Marker { label, colour, x } => {
                    if !(x0..=x1).contains(x) {
                        continue;
                    }
                    let style = colour.stroke_width(1);
                    chart
                        .draw_series(LineSeries::new(vec![(*x, y0), (*x, y1)], style))
                        .map_err(|e| e.to_string())?;
                    chart
                        .draw_series(std::iter::once(Text::new(
                            label.clone(),
                            (*x, y1),
                            ("sans-serif", 13).into_font().color(colour),
                        )))
                        .map_err(|e| e.to_string())?;
                }
                Layer::Band { .. } | Layer::Span { .. } => {}
            }
        }
        Ok(legend)
    }

    /// The readout at x: the nearest point of every line and marker layer.
    pub fn readout(&self, x: f64) -> String {
        let x_text = if !self.categories.is_empty() {
            let i = x.round().max(0.0) as usize;
            self.categories.get(i).cloned().unwrap_or_default()
        } else {
            match self.x_axis {
                XAxis::Date => chart::date(x),
                XAxis::Linear => format!("{x:.4} {}", self.x_unit),
            }
        };
        let mut parts = vec![x_text];
        for layer in &self.layers {
            if let Layer::Line { label, points, .. } | Layer::Markers { label, points, .. } = layer
            {
                let xs: Vec<f64> = points.iter().map(|p| p.0).collect();
                if let Some(i) = chart::nearest(&xs, x) {
                    let name = if label.is_empty() { "value" } else { label };
                    parts.push(format!("{name}: {:.4} {}", points[i].1, self.y_unit));
                }
            }
        }
        parts.join(" · ")
    }
}

/// A chart in a `<figure data-chart=id>`, with a caption and a pointer readout.
#[component]
pub fn Plot(
    /// `data-chart` attribute, for tests and styling.
    #[prop(into)]
    id: String,
    #[prop(into)] title: String,
    spec: Spec,
    /// Called with (x0, x1) in x units when the user drags across the chart (zoom).
    #[prop(optional)]
    on_select: Option<Callback<(f64, f64)>>,
) -> impl IntoView {
    let mut spec = spec;
    // On a narrow screen (a tablet) a wide chart would be scaled down to small print: draw it at
    // the half-page size instead, which fits such a screen at about its own scale.
    let narrow = web_sys::window()
        .and_then(|w| w.inner_width().ok())
        .and_then(|w| w.as_f64())
        .is_some_and(|w| w < 1000.0);
    if narrow {
        spec.wide = false;
    }
    let drawn = spec.draw().unwrap_or_else(|e| {
        leptos::logging::error!("chart {id}: {e}");
        Drawn::default()
    });
    let readout = RwSignal::new(String::new());
    let drag_from = RwSignal::new(None::<f64>);
    let (left, right) = drawn.px;
    let (x0, x1) = drawn.x_range;
    let width = f64::from(drawn.width);
    let to_x = move |e: &web_sys::MouseEvent| -> Option<f64> {
        use wasm_bindgen::JsCast;
        let target = e.current_target()?.dyn_into::<web_sys::Element>().ok()?;
        let rect = target.get_bounding_client_rect();
        if rect.width() <= 0.0 || right <= left {
            return None;
        }
        let px = (f64::from(e.client_x()) - rect.left()) * width / rect.width();
        let f = (px - f64::from(left)) / f64::from(right - left);
        (0.0..=1.0).contains(&f).then_some(x0 + f * (x1 - x0))
    };
    let spec_for_readout = spec.clone();
    let svg = drawn.svg;
    view! {
        <figure class="chart" data-chart=id.clone()>
            <figcaption><strong>{title}</strong></figcaption>
            <div
                class="plot"
                class:zoomable=on_select.is_some()
                inner_html=svg
                on:mousemove=move |e| {
                    if let Some(x) = to_x(&e) {
                        readout.set(spec_for_readout.readout(x));
                    }
                }
                on:mouseleave=move |_| readout.set(String::new())
                on:mousedown=move |e| drag_from.set(to_x(&e))
                on:mouseup=move |e| {
                    if let (Some(cb), Some(a), Some(b)) = (on_select, drag_from.get_untracked(), to_x(&e))
                        && (b - a).abs() > (x1 - x0) * 0.01
                    {
                        cb.run((a.min(b), a.max(b)));
                    }
                    drag_from.set(None);
                }
            ></div>
            <div class="readout" aria-live="off">{move || readout.get()}</div>
        </figure>
    }
}
