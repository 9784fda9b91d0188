//! Reusable pieces of the pages.

pub mod factors_form;
pub mod line_chart;
pub mod transient_charts;
