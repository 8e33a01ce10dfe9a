//! The LAS / LAZ / COPC readers on arbitrary bytes: any result is fine, a panic or an
//! allocation beyond libFuzzer's limit is a bug. The in-memory reader takes the bytes; the
//! streamed and COPC readers open files, so the bytes go to one file per process.
#![no_main]

use libfuzzer_sys::fuzz_target;

/// A point budget far above the seeds, far below what a hostile header may declare.
const LIMITS: gtd_io::ReadLimits = gtd_io::ReadLimits {
    max_points: 1 << 20,
};

fuzz_target!(
    // libfuzzer-sys aborts on every panic, even one the code under test catches. gtd-io runs
    // the `laz` decoder guarded (`catch_unwind`: laz 0.13 panics on some corrupt arithmetic-coded
    // data), so caught panics are errors here as in gtd; an uncaught one still reaches
    // libfuzzer-sys's own `catch_unwind`, which aborts: a crash.
    init: std::panic::set_hook(Box::new(|_| {})),
    |data: &[u8]| {
    if let Ok(cloud) = gtd_io::read_las_with(data.to_vec(), &LIMITS) {
        assert!(
            cloud.points.iter().all(|p| p.is_finite()),
            "non-finite point"
        );
        for (name, values) in &cloud.extra {
            assert_eq!(
                values.len(),
                cloud.points.len(),
                "extra `{name}` misaligned"
            );
        }
    }
    if !data.starts_with(b"LASF") {
        return;
    }
    let path = std::env::temp_dir().join(format!("gtd-fuzz-las-{}.laz", std::process::id()));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let mut out = Vec::new();
    if let Ok(mut stream) = gtd_io::LasStream::open(&path, &LIMITS) {
        use gtd_io::PointSource;
        while matches!(stream.read_chunk(4096, &mut out), Ok(n) if n > 0) {
            out.clear();
        }
    }
    if let Ok(mut copc) = gtd_io::CopcFile::open(&path, &LIMITS) {
        for node in 0..copc.nodes().len() {
            out.clear();
            let _ = copc.read_node(node, &mut out);
            assert!(out.iter().all(|p| p.is_finite()), "non-finite COPC point");
        }
    }
}
);
