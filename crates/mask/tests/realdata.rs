//! Tests on the shared reference material (`../shared/reference`, next to `../shared/data`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use gtd_mask::{GripperMask, GripperParams, MaskModel, VoxelCsvOptions};

fn data_dir() -> PathBuf {
    std::env::var_os("GTD_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        })
}

fn reference_file(name: &str) -> String {
    let path = data_dir().join("../reference").join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

fn centroid_of_layer(mask: &GripperMask, d: usize) -> (f64, f64) {
    let cells: Vec<_> = mask
        .solid_cells()
        .into_iter()
        .filter(|c| c.2 == d)
        .collect();
    let n = cells.len() as f64;
    let sx: usize = cells.iter().map(|c| c.0).sum();
    let sy: usize = cells.iter().map(|c| c.1).sum();
    (sx as f64 / n, sy as f64 / n)
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn peer_hubrobo_mask_loads() {
    let text = reference_file("peer_mask_hubrobo.csv");
    let listed = text.lines().filter(|l| !l.trim().is_empty()).count();
    // The file holds 0-based x,y,z subscripts, z up (the reference code flips z, Listing A.5):
    // the highest z is the palm layer.
    let peer = GripperMask::from_voxel_csv_with(&text, 0, VoxelCsvOptions::SRL_REFERENCE).unwrap();
    println!(
        "peer hubrobo mask: side {}, height {}, {} solid cells, per layer (d = 0 palm first) {:?}",
        peer.side(),
        peer.height(),
        peer.solid_count(),
        peer.layer_solid_counts()
    );
    println!("{}", peer.ascii_slices());
    assert_eq!((peer.side(), peer.height()), (25, 9));
    assert_eq!(peer.solid_count(), listed);
    assert_eq!(peer.solid_count(), 4808);

    // Same structure as the thesis model: a palm disc at d = 0, full body layers below it, a
    // central void growing towards the bottom layer.
    let counts = peer.layer_solid_counts();
    let full = peer.side() * peer.side();
    assert!(counts[0] < counts[8] && counts[8] < full, "{counts:?}");
    assert!(counts[1..5].iter().all(|&c| c == full), "{counts:?}");
    assert!(counts[5..9].windows(2).all(|w| w[0] >= w[1]), "{counts:?}");
    assert!(peer.is_solid(12, 12, 0) && !peer.is_solid(12, 12, 8));

    // The reference code centres the circles half a voxel off the centre cell (its palm disc
    // is centred at 12.5), so the loaded mask is not exactly symmetric; ours is centred.
    let (cx, cy) = centroid_of_layer(&peer, 0);
    println!("peer palm-layer centroid ({cx:.2}, {cy:.2}); centre cell 12");
    assert!((cx - 12.0).abs() <= 1.0 && (cy - 12.0).abs() <= 1.0);

    // Our HubRobo masks for comparison: at 2 mm, and at the voxel size that gives the same side
    // (L_GM/2 = 44 mm → half 12 for cs in (3.52, 3.83) mm).
    for cs in [0.002, 0.0036] {
        let ours =
            GripperMask::generate(&GripperParams::hubrobo(), cs, MaskModel::Thesis, 0).unwrap();
        println!(
            "our hubrobo at {cs} m: side {}, height {}, {} solid, per layer {:?}, flat-ground G {:.3}",
            ours.side(),
            ours.height(),
            ours.solid_count(),
            ours.layer_solid_counts(),
            ours.flat_ground_score()
        );
    }
    let ours =
        GripperMask::generate(&GripperParams::hubrobo(), 0.0036, MaskModel::Thesis, 0).unwrap();
    assert_eq!(ours.side(), peer.side());
    println!("peer flat-ground G {:.3}", peer.flat_ground_score());
}
