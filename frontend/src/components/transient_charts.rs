//! The three signals a technician records in a step test: Ps, Pcp and the swash angle.

use leptos::prelude::*;

use crate::{api::Transient, chart::Quantity, components::line_chart::LineChart};

#[component]
pub fn TransientCharts(transient: Transient) -> impl IntoView {
    let Transient {
        id,
        t_s,
        ps_pa,
        pcp_pa,
        phi_rad,
    } = transient;
    let window = format!(
        "Run #{id}: {} points from {} to {}",
        t_s.len(),
        Quantity::Time.format(Quantity::Time.display(t_s.first().copied().unwrap_or(0.0))),
        Quantity::Time.format(Quantity::Time.display(t_s.last().copied().unwrap_or(0.0))),
    );
    view! {
        <p class="run">{window}</p>
        <div class="charts">
            <LineChart id="ps" title="Pump outlet pressure" symbol="Ps" quantity=Quantity::Pressure
                t_s=t_s.clone() values_si=ps_pa/>
            <LineChart id="pcp" title="Control-piston pressure" symbol="Pcp" quantity=Quantity::Pressure
                t_s=t_s.clone() values_si=pcp_pa/>
            <LineChart id="phi" title="Swashplate angle" symbol="φ" quantity=Quantity::Angle
                t_s=t_s values_si=phi_rad/>
        </div>
    }
}
