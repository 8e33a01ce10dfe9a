#![allow(clippy::unwrap_used, clippy::expect_used)]
//! One type per choice (issue 15): the config holds the stage crates' own `MaskModel` and
//! `OrientationMode`, with the TOML (and report.json) spellings of before.

use gtd_pipeline::{preset, Config, MaskModel, OrientationMode, PRESET_NAMES};

fn gripper(keys: &str) -> Config {
    Config::from_toml(&format!("[gripper]\n{keys}\n")).unwrap()
}

#[test]
fn mask_model_is_two_keys_in_toml() {
    let cases = [
        ("model = \"thesis\"", MaskModel::Thesis),
        (
            "model = \"cylindrical\"",
            MaskModel::Cylindrical {
                exclude_outside: false,
            },
        ),
        (
            "model = \"cylindrical\"\nexclude_outside = true",
            MaskModel::Cylindrical {
                exclude_outside: true,
            },
        ),
        (
            "model = \"cylindrical\"\nexclude_outside = false",
            MaskModel::Cylindrical {
                exclude_outside: false,
            },
        ),
        // The option belongs to the cylindrical model; with `thesis` it has no effect.
        (
            "model = \"thesis\"\nexclude_outside = true",
            MaskModel::Thesis,
        ),
        // gtd-mask's own name of the combination is read too.
        (
            "model = \"cylindrical-exclude\"",
            MaskModel::Cylindrical {
                exclude_outside: true,
            },
        ),
    ];
    for (keys, model) in cases {
        let c = gripper(keys);
        assert_eq!(c.gripper.model, model, "{keys}");
        // Written back with the two keys of before, never the combined name.
        let text = c.to_toml();
        assert!(
            text.contains(&format!("model = \"{}\"", model.family())),
            "{keys}:\n{text}"
        );
        assert!(
            text.contains(&format!("exclude_outside = {}", model.exclude_outside())),
            "{keys}:\n{text}"
        );
        assert!(!text.contains("cylindrical-exclude"), "{text}");
        assert_eq!(Config::from_toml(&text).unwrap(), c, "{keys}");
    }
}

#[test]
fn unknown_mask_model_names_the_value_and_the_valid_names() {
    let err = Config::from_toml("[gripper]\nmodel = \"cone\"\n").unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("cone") && message.contains("thesis, cylindrical"),
        "{message}"
    );
    // Unknown keys under [gripper] are still refused.
    let err = Config::from_toml("[gripper]\nexclude_outsid = true\n").unwrap_err();
    assert!(err.to_string().contains("exclude_outsid"), "{err}");
}

#[test]
fn a_layered_config_sets_either_key_alone() {
    // The option alone over a preset's `thesis` model: accepted, without effect.
    let c = Config::from_toml_with_preset("[gripper]\nexclude_outside = true\n", Some("scenario1"))
        .unwrap();
    assert_eq!(c.gripper.model, MaskModel::Thesis);
    // The family alone, then both.
    let c =
        Config::from_toml_with_preset("[gripper]\nmodel = \"cylindrical\"\n", Some("scenario1"))
            .unwrap();
    assert_eq!(
        c.gripper.model,
        MaskModel::Cylindrical {
            exclude_outside: false
        }
    );
    let c = Config::from_toml_with_preset(
        "[gripper]\nmodel = \"cylindrical\"\nexclude_outside = true\n",
        Some("scenario1"),
    )
    .unwrap();
    assert!(c.gripper.model.exclude_outside());
    let mut expected = preset("scenario1").unwrap();
    expected.gripper.model = c.gripper.model;
    assert_eq!(c, expected);
}

#[test]
fn orientation_mode_spellings() {
    for (name, mode) in [
        ("auto", OrientationMode::Auto),
        ("viewpoint", OrientationMode::Viewpoint),
        ("up", OrientationMode::UpHint),
    ] {
        let c = Config::from_toml(&format!("[orientation]\nmode = \"{name}\"\n")).unwrap();
        assert_eq!(c.orientation.mode, mode, "{name}");
        let text = c.to_toml();
        assert!(text.contains(&format!("mode = \"{name}\"")), "{text}");
        assert_eq!(Config::from_toml(&text).unwrap(), c);
    }
    let err = Config::from_toml("[orientation]\nmode = \"uphint\"\n").unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("uphint") && message.contains("`up`"),
        "{message}"
    );
}

#[test]
fn every_preset_round_trips_with_the_stage_types() {
    for name in PRESET_NAMES {
        let c = preset(name).unwrap();
        assert_eq!(Config::from_toml(&c.to_toml()).unwrap(), c, "{name}");
    }
}
