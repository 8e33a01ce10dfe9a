//! `gtd_io::read_ply` and `gtd_io::read_ply_cloud` on arbitrary bytes: any result is fine,
//! a panic is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(table) = gtd_io::read_ply(data) {
        let n = table.len();
        for column in &table.columns {
            assert_eq!(
                column.len(),
                n,
                "column `{}` has another length",
                column.name
            );
        }
    }
    if let Ok(cloud) = gtd_io::read_ply_cloud(data) {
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
});
