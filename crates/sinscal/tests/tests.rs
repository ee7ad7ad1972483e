//! The library's integration tests, one module per subject, in one binary:
//! `cargo test --release -p sinscal --test tests <module_or_filter>`, e.g.
//! `-- --ignored <module>::<test>` for a long one. Without `-p` the filter
//! runs in both crates' binaries and reuses the build of `cargo test --release`.

mod common;

mod alignment;
mod allan;
mod allan_report;
mod analysis;
mod architecture;
mod bad_input;
mod compare;
mod compare_nominal;
mod compensation_noise;
mod design;
mod error_free_navigation;
mod export;
mod extended_model;
mod filter_consistency;
mod filters;
mod innovation_rate;
mod innovations;
mod interrupted_commit;
mod journal_confinement;
mod linear_model;
mod linearization;
mod log_formats;
mod log_reading;
mod low_rate_and_heading_mislabel;
mod multiposition;
mod noise_alarm_rate;
mod noise_check;
mod noise_rests;
mod observability;
mod orientation_check;
mod orientations;
mod original_algorithm;
mod original_sigma;
mod rate_and_time_checks;
mod reference_integration;
mod report;
mod rest_gravity;
mod schuler;
mod segment;
mod smooth_turn;
mod smoother;
mod structured_fuzzing;
mod sub_sample_timing;
mod turn_check;
mod velocity_signatures;
