//! The three signals a technician records in a step test: Ps, Pcp and the swash angle.

use leptos::prelude::*;
use pumpwatch_wire::simulate::SimulateResponse;

use crate::{components::line_chart::LineChart, session::units, units::Quantity};

#[component]
pub fn TransientCharts(response: SimulateResponse) -> impl IntoView {
    let SimulateResponse { id, transient } = response;
    let t_s = transient.t_s;
    let ms = |t: Option<&f64>| Quantity::TimeMs.format_si(units(), t.copied().unwrap_or(0.0));
    let window = format!(
        "Run #{id}: {} points from {} to {}",
        t_s.len(),
        ms(t_s.first()),
        ms(t_s.last()),
    );
    view! {
        <p class="run">{window}</p>
        <div class="charts">
            <LineChart id="ps" title="Pump outlet pressure" symbol="Ps" quantity=Quantity::Pressure
                t_s=t_s.clone() values_si=transient.ps_pa/>
            <LineChart id="pcp" title="Control-piston pressure" symbol="Pcp" quantity=Quantity::Pressure
                t_s=t_s.clone() values_si=transient.pcp_pa/>
            <LineChart id="phi" title="Swashplate angle" symbol="φ" quantity=Quantity::Angle
                t_s=t_s values_si=transient.phi_rad/>
        </div>
    }
}
