//! Pieces the pages share.

pub mod block_choice;
pub mod block_uploads;
pub mod event_row;
pub mod factors_form;
pub mod job_progress;
pub mod limit_histogram;
pub mod line_chart;
pub mod next_to_limit;
pub mod pager;
pub mod plot;
pub mod problem;
pub mod site_tiles;
pub mod status;
pub mod subscription_form;
pub mod subscription_list;
pub mod subscription_row;
pub mod transient_charts;
pub mod units_picker;
