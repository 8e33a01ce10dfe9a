//! `gtd_io::read_pcd` on arbitrary bytes: any result is fine, a panic is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(cloud) = gtd_io::read_pcd(data) {
        // What a reader returns must hold together: finite points, aligned attributes.
        assert!(
            cloud.points.iter().all(|p| p.is_finite()),
            "non-finite point returned"
        );
        for (name, values) in &cloud.extra {
            assert_eq!(
                values.len(),
                cloud.points.len(),
                "extra `{name}` misaligned"
            );
        }
    }
    // The content sniffer must not panic either.
    let _ = gtd_io::read_cloud(data);
});
