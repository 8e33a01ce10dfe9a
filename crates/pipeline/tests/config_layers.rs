#![allow(clippy::unwrap_used, clippy::expect_used)]
//! `preset` in a config file (or given with one) means: start from that preset, then apply the
//! file's keys (issue 15, defect 3).

use gtd_pipeline::{preset, Config, PipelineError, PRESET_NAMES};
use proptest::prelude::*;

#[test]
fn a_file_with_only_a_preset_is_that_preset() {
    for name in PRESET_NAMES {
        let c = Config::from_toml(&format!("preset = \"{name}\"\n")).unwrap();
        assert_eq!(c, preset(name).unwrap(), "{name}");
    }
}

#[test]
fn keys_override_the_preset_and_conflicts_are_errors() {
    let c =
        Config::from_toml_with_preset("[grid]\nvoxel_size = 0.02\n", Some("scenario1")).unwrap();
    let mut expected = preset("scenario1").unwrap();
    expected.grid.voxel_size = 0.02;
    assert_eq!(c, expected);
    let err =
        Config::from_toml_with_preset("preset = \"scenario2\"\n", Some("scenario1")).unwrap_err();
    assert!(
        matches!(err, PipelineError::Parameter { ref name, .. } if name == "preset"),
        "{err}"
    );
    let err = Config::from_toml("preset = \"nope\"\n").unwrap_err();
    assert!(err.to_string().contains("unknown preset `nope`"), "{err}");
    // Typos keep their line numbers.
    let err = Config::from_toml("preset = \"scenario1\"\n[matching]\ntvs = 3\n").unwrap_err();
    assert!(
        err.to_string().contains("tvs") && err.to_string().contains('3'),
        "{err}"
    );
    // A byte order mark is not a key.
    assert!(Config::from_toml("\u{feff}preset = \"scenario2\"\n").is_ok());
}

proptest! {
    /// Any preset written out completely and read back is itself, with or without naming it.
    #[test]
    fn a_complete_config_round_trips_over_any_preset(i in 0usize..6, j in 0usize..6) {
        let full = preset(PRESET_NAMES[i]).unwrap();
        let text = full.to_toml();
        let back = Config::from_toml(&text).unwrap();
        prop_assert_eq!(&back, &full);
        // Laid over another preset, a complete file still wins key by key.
        let stripped: String = text.lines().filter(|l| !l.starts_with("preset")).map(|l| format!("{l}\n")).collect();
        let over = Config::from_toml_with_preset(&stripped, Some(PRESET_NAMES[j])).unwrap();
        let mut expected = full.clone();
        expected.preset = PRESET_NAMES[j].to_string();
        prop_assert_eq!(over, expected);
    }
}

#[test]
fn h_add_is_a_mask_parameter_and_the_old_key_says_where_it_went() {
    let c = Config::from_toml("[gripper]\nh_add = 3\n").unwrap();
    assert_eq!(c.gripper.h_add, 3);
    let p = gtd_pipeline::Pipeline::new(c).unwrap();
    assert_eq!(p.mask().h_add(), 3);
    assert_eq!(p.mask().voxel_size(), Some(0.01));
    let err = Config::from_toml("[matching]\nh_add = 3\n").unwrap_err();
    let m = err.to_string();
    assert!(
        m.contains("matching.h_add") && m.contains("gripper.h_add"),
        "{m}"
    );
    // A mask made for another voxel size is refused when the pipeline is built.
    let params = gtd_mask::GripperParams::preset("scar-e").unwrap();
    let fine =
        gtd_mask::GripperMask::generate(&params, 0.005, gtd_mask::MaskModel::Thesis, 1).unwrap();
    let err = gtd_pipeline::Pipeline::with_mask(Config::default(), fine).unwrap_err();
    assert!(err.to_string().contains("grid.voxel_size"), "{err}");
}

#[test]
fn stage_errors_keep_their_typed_source() {
    use std::error::Error as _;
    let p = gtd_pipeline::Pipeline::new(Config::default()).unwrap();
    // Three collinear points: the plane fit refuses them.
    let line: Vec<glam::DVec3> = (0..10)
        .map(|i| glam::DVec3::new(f64::from(i), 0.0, 0.0))
        .collect();
    let err = p.run(&line).unwrap_err();
    let source = err.source().expect("a typed source");
    assert!(
        matches!(
            err,
            PipelineError::Failed {
                source: gtd_pipeline::StageError::Plane(_),
                ..
            }
        ),
        "{err}: {source}"
    );
}
