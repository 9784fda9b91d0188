//! Pieces the pages share.

pub mod block_choice;
pub mod block_uploads;
pub mod calibrate_form;
pub mod cv_charts;
pub mod dataset_form;
pub mod estimator_detail;
pub mod estimator_select;
pub mod event_row;
pub mod factors_form;
pub mod job_forms;
pub mod job_progress;
pub mod line_chart;
pub mod plot;
pub mod pole_map;
pub mod problem;
pub mod sensitivity_chart;
pub mod spread_form;
pub mod status;
pub mod subscription_form;
pub mod subscription_list;
pub mod subscription_row;
pub mod train_form;
pub mod transient_charts;
pub mod units_picker;
