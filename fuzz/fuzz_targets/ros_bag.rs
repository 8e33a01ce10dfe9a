//! The gtd-ros readers on arbitrary bytes: an MCAP file (summary, message stream, every
//! message decoded as a PointCloud2) and a bare CDR payload (PointCloud2, MarkerArray,
//! TFMessage). Any result is fine, a panic or an allocation the input did not pay for is a bug.
#![no_main]

use std::path::Path;

use gtd_ros::msg::{MarkerArray, PointCloud2, TfMessage};
use gtd_ros::{Flow, RosError, TimeRange};
use libfuzzer_sys::fuzz_target;

static QUIET_CAUGHT_PANICS: std::sync::Once = std::sync::Once::new();

fuzz_target!(|data: &[u8]| {
    // gtd-ros catches panics of the `mcap` parser (it has an overflow on malformed chunks) and
    // returns an error; libfuzzer-sys's hook would abort on those caught panics too. A panic
    // that escapes still aborts: libfuzzer-sys catches the unwind and aborts.
    QUIET_CAUGHT_PANICS.call_once(|| std::panic::set_hook(Box::new(|_| {})));
    let path = Path::new("fuzz.mcap");
    if let Ok((topics, _)) = gtd_ros::mcap_read::topics_of(path, data) {
        for t in topics {
            let _ = gtd_ros::mcap_read::messages_of(
                path,
                data,
                &t.name,
                TimeRange::default(),
                &mut 0,
                &mut |m| {
                    if let Ok(cloud) = gtd_ros::decode_point_cloud_message(&m) {
                        assert!(cloud.points.iter().all(|p| p.is_finite()));
                    }
                    Ok::<_, RosError>(Flow::Continue)
                },
            );
        }
    }
    if let Ok(cloud) = gtd_ros::from_cdr::<PointCloud2>(data, "fuzz") {
        if let Ok(d) = gtd_ros::decode_points(&cloud, "fuzz") {
            assert!(d.points.len() + d.dropped_non_finite <= cloud.data.len());
        }
        // The point budget is checked before the points are allocated.
        if let Ok(d) = gtd_ros::decode_points_within(&cloud, "fuzz", 64) {
            assert!(d.points.len() + d.dropped_non_finite <= 64);
        }
    }
    let _ = gtd_ros::from_cdr_owned::<MarkerArray>(data, "fuzz");
    let _ = gtd_ros::from_cdr_owned::<TfMessage>(data, "fuzz");
});
