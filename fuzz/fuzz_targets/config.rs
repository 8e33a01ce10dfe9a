//! `gtd_pipeline::Config::from_toml` on UTF-8 input; a config that parses must build a
//! `gtd_pipeline::Pipeline` (gripper mask included) or fail with an error, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(config) = gtd_pipeline::Config::from_toml(text) else {
        return;
    };
    // A parsed config writes back to TOML that parses again.
    let again = config.to_toml();
    assert!(
        gtd_pipeline::Config::from_toml(&again).is_ok(),
        "to_toml output does not parse back:\n{again}"
    );
    let _ = gtd_pipeline::Pipeline::new(config);
});
