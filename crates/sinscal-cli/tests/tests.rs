//! The command-line tests, one module per subject, in one binary:
//! `cargo test --release -p sinscal-cli --test tests <module_or_filter>`, e.g.
//! `-- --ignored <module>::<test>` for a long one. Without `-p` the filter
//! runs in both crates' binaries and reuses the build of `cargo test --release`.

mod common;

mod apply;
mod apply_checks;
mod bad_input_cli;
mod binlog;
mod compare_model;
mod design;
mod documents;
mod extended_cli;
mod golden;
mod innovation_cli;
mod io_safety;
mod linearization_cli;
mod log_formats_cli;
mod malformed_files;
mod noise_cli;
mod output_checked_first;
mod plan_checks_cli;
mod simulate_refusals;
mod study_folders_and_sensor_range;
mod unused_samples;
