//! Rig files: moved to [`gtd_report::rig_file`] (re-exported here).

pub use gtd_report::rig_file::*;
