//! The outputs of a gtd detection, as a library: a typed, serde-derived [`Report`]
//! (`report.json`), the Graspability and Curvature Maps with their rows ([`MapData`]), the
//! ranked [`Target`]s, the PLY / CSV / JSON writers, the PNG and HTML pictures (drawn by
//! gtd-render from the same in-memory data, one palette), and an all-or-nothing commit of the
//! whole set into an output folder ([`OutputDir`]).
//!
//! Thesis Sec. 3.2.7 ("maps") and the output contract of `docs/METHOD.md`. The command-line tool
//! only parses arguments and calls this crate; xtask and the fuzzers use it too.
//!
//! Output invariant: every artifact of a run (maps, report, pictures, and any later sink such
//! as an MCAP recording, added to the same [`OutputSet`]) is rendered in memory first and
//! committed together: after any failure or kill the folder holds either the complete
//! previous set or the complete new one, never a mix, never files of an older run that this run
//! did not produce; a second concurrent run into the same folder is refused
//! ([`ReportError::Locked`]), and no output may overwrite an input of the run.
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_report::{pictures, CommitMode, MapData, OutputDir, RunInfo};
//!
//! // A 0.4 m × 0.4 m patch with a bump, detected with the default preset.
//! let mut cloud = Vec::new();
//! for i in 0..80 {
//!     for j in 0..80 {
//!         let (x, y) = (i as f64 * 0.005 - 0.2, j as f64 * 0.005 - 0.2);
//!         cloud.push(DVec3::new(x, y, 0.05 * (-(x * x + y * y) / 0.005).exp()));
//!     }
//! }
//! let pipeline = gtd_pipeline::Pipeline::new(gtd_pipeline::Config::default())?;
//! let detection = pipeline.run(&cloud)?;
//! let info = RunInfo { input_label: "bump".into(), ..RunInfo::default() };
//! let data = MapData::new(&pipeline, &detection, &info, false);
//! let mut set = data.outputs()?;
//! set.extend(pictures::pictures(&data, None, true)?);
//!
//! let dir = std::env::temp_dir().join(format!("gtd-report-doc-{}", std::process::id()));
//! let out = OutputDir::lock(&dir)?;
//! let written = out.commit(&set, CommitMode::Replace, &[])?;
//! assert!(written.iter().any(|p| p.ends_with("report.json")));
//! drop(out);
//! let back = gtd_report::load_map_dir(&dir)?;
//! assert_eq!(back.voxels.len(), data.voxels.len());
//! assert_eq!(back.report.input, "bump");
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod load;
mod maps;
pub mod output;
pub mod pictures;
mod precision;
mod report;
#[cfg(feature = "ros")]
pub mod ros;

pub use error::ReportError;
pub use load::load_map_dir;
pub use maps::{
    MapData, MapRow, SurfaceKind, SurfaceRow, Target, TargetPoints, TargetsFile, VoxelsFile, Xyz,
};
pub use output::{Artifact, CommitMode, OutputDir, OutputSet};
pub use precision::{check_f32_precision, PrecisionError};
pub use report::{
    frame_warning, CurvatureReport, FrameReport, GridReport, MapFrame, MaskReport, PointCounts,
    Report, ResolvedConfig, ResolvedCurvature, ResolvedGripper, ResolvedGround, ResolvedPreprocess,
    RotationColumns, RunInfo, TilingReport,
};
