#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The output library on a real detection: pictures from memory, a typed round trip through a
//! folder, and the commit invariants (lock, failures, removals).

use std::path::PathBuf;

use glam::DVec3;
use gtd_pipeline::{Config, Pipeline};
use gtd_report::{
    load_map_dir, pictures, CommitMode, MapData, MapFrame, OutputDir, OutputSet, ReportError,
    RunInfo,
};
use proptest::prelude::*;

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gtd-report-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Two bumps on a 0.5 m patch, 5 mm sampling.
fn cloud(offset: DVec3) -> Vec<DVec3> {
    let mut v = Vec::new();
    for i in 0..100 {
        for j in 0..100 {
            let (x, y) = (f64::from(i) * 0.005 + 0.0013, f64::from(j) * 0.005 + 0.0029);
            let bump =
                |cx: f64, cy: f64| 0.06 * (-((x - cx).powi(2) + (y - cy).powi(2)) / 0.003).exp();
            v.push(offset + DVec3::new(x, y, bump(0.15, 0.2) + bump(0.35, 0.3)));
        }
    }
    v
}

fn data(frame: MapFrame, offset: DVec3) -> MapData {
    let pipeline = Pipeline::new(Config::default()).unwrap();
    let detection = pipeline.run(&cloud(offset)).unwrap();
    let info = RunInfo {
        input_label: "two bumps".into(),
        frame,
        ..RunInfo::default()
    };
    MapData::new(&pipeline, &detection, &info, true)
}

#[test]
fn pictures_are_drawn_from_memory_and_match_a_reloaded_folder() {
    let d = data(MapFrame::Input, DVec3::ZERO);
    assert!(d.report.curvature.ran && !d.surface.is_empty());
    // No folder exists: the pictures come from the in-memory maps alone.
    let pics = pictures::pictures(&d, Some(300), true).unwrap();
    assert_eq!(
        pics.names().collect::<Vec<_>>(),
        [
            "graspability_top.png",
            "graspability_oblique.png",
            "curvature_top.png",
            "view.html"
        ]
    );
    for name in pictures::PNG_NAMES {
        let png = pics.get(name).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{name}");
    }
    // The same pictures after writing the maps and loading them back: the files carry
    // everything the pictures need (classes included), in either frame.
    for frame in [MapFrame::Input, MapFrame::Terrain] {
        let d = data(frame, DVec3::ZERO);
        let dir = temp(&format!("reload-{}", frame.name()));
        let out = OutputDir::lock(&dir).unwrap();
        out.commit(&d.outputs().unwrap(), CommitMode::Replace, &[])
            .unwrap();
        drop(out);
        let back = load_map_dir(&dir).unwrap();
        assert_eq!(back.report, d.report);
        assert_eq!(back.targets, d.targets);
        assert_eq!(back.voxels.len(), d.voxels.len());
        for (a, b) in back.voxels.iter().zip(&d.voxels) {
            assert_eq!(a.index, b.index);
            assert_eq!(a.kind, b.kind);
            assert!((a.terrain - b.terrain).length() < 1e-9);
        }
        let again = pictures::pictures(&back, Some(300), true).unwrap();
        let first = pictures::pictures(&d, Some(300), true).unwrap();
        for name in pictures::PNG_NAMES {
            assert_eq!(
                again.get(name),
                first.get(name),
                "{name} differs after reload"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn one_palette_for_the_curvature_map_file_and_the_pictures() {
    let d = data(MapFrame::Input, DVec3::ZERO);
    let table = d.curvature_table().unwrap();
    let (r, g, b, class) = (
        table.column("red").unwrap(),
        table.column("green").unwrap(),
        table.column("blue").unwrap(),
        table.column("class").unwrap(),
    );
    let mut seen = [false; 3];
    for i in 0..table.len() {
        let c = class.get_f64(i).unwrap() as u8;
        seen[usize::from(c)] = true;
        let rgb = [r, g, b].map(|col| col.get_f64(i).unwrap() as u8);
        assert_eq!(rgb, gtd_render::curvature_colour(c));
    }
    assert!(seen[0] && seen[1], "classes seen: {seen:?}");
}

#[test]
fn survey_offsets_do_not_merge_map_positions() {
    let d = data(MapFrame::Input, DVec3::new(5.0e5, 4.0e6, 100.0));
    let t = d.graspability_table();
    let pos: std::collections::BTreeSet<[u64; 3]> = (0..t.len())
        .map(|i| ["x", "y", "z"].map(|n| t.column(n).unwrap().get_f64(i).unwrap().to_bits()))
        .collect();
    assert_eq!(pos.len(), t.len());
    // float32 would have merged them.
    let as_f32: std::collections::BTreeSet<[u32; 3]> = (0..t.len())
        .map(|i| {
            ["x", "y", "z"].map(|n| (t.column(n).unwrap().get_f64(i).unwrap() as f32).to_bits())
        })
        .collect();
    assert!(as_f32.len() < t.len(), "{} of {}", as_f32.len(), t.len());
}

#[test]
fn the_lock_refuses_a_second_holder_until_released() {
    let dir = temp("lock");
    let first = OutputDir::lock(&dir).unwrap();
    let err = OutputDir::lock(&dir).unwrap_err();
    assert!(matches!(err, ReportError::Locked { .. }), "{err}");
    assert!(
        err.to_string()
            .contains(&format!("pid {}", std::process::id())),
        "{err}"
    );
    drop(first);
    // Released, and the new folder (still empty) removed with the lock.
    assert!(!dir.exists());
    drop(OutputDir::lock(&dir).unwrap());
}

#[test]
fn a_failing_commit_leaves_the_old_set() {
    let dir = temp("fail");
    let out = OutputDir::lock(&dir).unwrap();
    let mut old = OutputSet::default();
    old.add("a.txt", b"old a".to_vec());
    old.add("b.txt", b"old b".to_vec());
    out.commit(&old, CommitMode::Replace, &[]).unwrap();
    // `c.txt` is taken by a directory: refused before anything moves.
    std::fs::create_dir(dir.join("c.txt")).unwrap();
    let mut new = OutputSet::default();
    new.add("a.txt", b"new a".to_vec());
    new.add("c.txt", b"new c".to_vec());
    assert!(out.commit(&new, CommitMode::Replace, &[]).is_err());
    assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"old a");
    assert_eq!(std::fs::read(dir.join("b.txt")).unwrap(), b"old b");
    // A bad name is refused too.
    let mut bad = OutputSet::default();
    bad.add("../escape.txt", Vec::new());
    assert!(matches!(
        out.commit(&bad, CommitMode::Replace, &[]),
        Err(ReportError::BadName { .. })
    ));
    // An input is never overwritten.
    let input = dir.join("b.txt");
    let mut over = OutputSet::default();
    over.add("b.txt", b"x".to_vec());
    assert!(matches!(
        out.commit(&over, CommitMode::Add, &[input.as_path()]),
        Err(ReportError::WouldOverwriteInput { .. })
    ));
    assert_eq!(std::fs::read(&input).unwrap(), b"old b");
    drop(out);
    std::fs::remove_dir_all(&dir).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Whatever sequence of Replace / Add commits, the folder holds exactly the union the
    /// modes imply, the manifest names it, and no temporary file remains.
    #[test]
    fn commits_keep_exactly_the_implied_set(
        steps in proptest::collection::vec(
            (any::<bool>(), proptest::collection::btree_set("[a-e]\\.txt", 0..4)),
            1..6,
        ),
    ) {
        let dir = temp(&format!("prop-{:x}", steps.len() * 7919 + steps.iter().map(|s| s.1.len()).sum::<usize>()));
        let _ = std::fs::remove_dir_all(&dir);
        let out = OutputDir::lock(&dir).unwrap();
        let mut expected = std::collections::BTreeSet::new();
        for (replace, names) in &steps {
            let mut set = OutputSet::default();
            for n in names {
                set.add(n.clone(), n.as_bytes().to_vec());
            }
            let mode = if *replace { CommitMode::Replace } else { CommitMode::Add };
            out.commit(&set, mode, &[]).unwrap();
            if *replace {
                expected.clone_from(names);
            } else {
                expected.extend(names.iter().cloned());
            }
            let visible: std::collections::BTreeSet<String> = std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .filter(|n| !n.starts_with('.'))
                .collect();
            prop_assert_eq!(&visible, &expected);
            prop_assert_eq!(out.manifest(), expected.clone());
            let temps = std::fs::read_dir(&dir)
                .unwrap()
                .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().contains("tmp"))
                .count();
            prop_assert_eq!(temps, 0);
        }
        drop(out);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
