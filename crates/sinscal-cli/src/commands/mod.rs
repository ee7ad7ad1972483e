//! One module per command: its arguments (clap) and `run`, which resolves
//! them once, calls the library and prints. Commands share only the
//! helpers beside `main` (`args`, `imu_log`, `output`, `exit`).

pub mod analyze;
pub mod apply;
pub mod calibrate;
pub mod compare;
pub mod convert;
pub mod demo;
pub mod design;
pub mod export;
pub mod navigate;
pub mod noise;
pub mod simulate;
