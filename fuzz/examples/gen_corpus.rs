//! Writes the seed corpus of the fuzz targets into `fuzz/corpus/<target>/`: tiny synthetic
//! PCD, PLY, depth-PNG + rig and config files made with the project's own writers (nothing is
//! read from outside). Deterministic: running it again writes the same bytes.
//!
//! ```sh
//! cargo run --manifest-path fuzz/Cargo.toml --example gen_corpus
//! ```

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use gtd_camera::{Camera, DepthEncoding, Intrinsics, Pose, RangeLimits};
use gtd_io::{
    write_depth_png, write_pcd_with, write_pcd_with_options, write_ply, Column, PcdFormat,
    PcdWriteOptions, PlyFormat, PlyTable, Viewpoint,
};
use gtd_merge::{MountedCamera, Rig};
use gtd_pipeline::{GripperParamsConfig, MaskModel};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

fn main() -> Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("corpus");
    pcd(&root.join("pcd_reader"))?;
    ply(&root.join("ply_reader"))?;
    depth_rig(&root.join("depth_rig"))?;
    config(&root.join("config"))?;
    ros_bag(&root.join("ros_bag"))?;
    las_files(&root.join("las_reader"))?;
    check(&root)
}

/// Every seed must be accepted by its parser, or it would only exercise error paths.
fn check(root: &Path) -> Result<()> {
    for (target, parse) in [
        (
            "pcd_reader",
            parse_pcd as fn(&[u8]) -> std::result::Result<(), String>,
        ),
        ("ply_reader", parse_ply),
        ("depth_rig", parse_depth_rig),
        ("config", parse_config),
        ("ros_bag", parse_ros_bag),
        ("las_reader", parse_las),
    ] {
        let mut entries: Vec<_> = std::fs::read_dir(root.join(target))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        entries.sort();
        for path in entries {
            let bytes = std::fs::read(&path)?;
            parse(&bytes).map_err(|e| format!("{}: seed rejected: {e}", path.display()))?;
        }
    }
    println!("every seed parses");
    Ok(())
}

fn parse_pcd(b: &[u8]) -> std::result::Result<(), String> {
    gtd_io::read_pcd(b).map(drop).map_err(|e| e.to_string())
}

fn parse_ply(b: &[u8]) -> std::result::Result<(), String> {
    gtd_io::read_ply(b).map_err(|e| e.to_string())?;
    gtd_io::read_ply_cloud(b)
        .map(drop)
        .map_err(|e| e.to_string())
}

fn parse_depth_rig(b: &[u8]) -> std::result::Result<(), String> {
    let i = b.iter().position(|&c| c == 0).ok_or("no 0 byte")?;
    let text = std::str::from_utf8(&b[..i]).map_err(|e| e.to_string())?;
    gtd_io::rig_file::parse_rig(text)?;
    gtd_io::read_depth_png(&b[i + 1..])
        .map(drop)
        .map_err(|e| e.to_string())
}

fn parse_las(b: &[u8]) -> std::result::Result<(), String> {
    gtd_io::read_las(b.to_vec())
        .map(drop)
        .map_err(|e| e.to_string())
}

/// LAS and LAZ (point formats 0, 1, 3 and 6; LAS 1.2 and 1.4) from the `las` crate's writer,
/// LAZ of interleaved flight lines (GPS-time sequence switches), several LAZ chunks, and COPC
/// files from the project's test writer (one and several hierarchy pages).
fn las_files(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let points: Vec<[f64; 3]> = (0..300)
        .map(|i| {
            let t = f64::from(i) * 0.1;
            [t.sin() * 2.0, t.cos() * 1.5, t * 0.01]
        })
        .collect();
    for (format, version, laz) in [
        (0u8, (1u8, 2u8), false),
        (1, (1, 2), true),
        (3, (1, 4), true),
        (6, (1, 4), false),
        (6, (1, 4), true),
    ] {
        let mut builder = las::Builder::from(version);
        builder.point_format = las::point::Format::new(format)?;
        builder.point_format.is_compressed = laz;
        builder.transforms = las::Vector {
            x: las::Transform {
                scale: 0.001,
                offset: 0.0,
            },
            y: las::Transform {
                scale: 0.001,
                offset: 0.0,
            },
            z: las::Transform {
                scale: 0.001,
                offset: 0.0,
            },
        };
        let mut writer =
            las::Writer::new(std::io::Cursor::new(Vec::new()), builder.into_header()?)?;
        for p in &points {
            let mut point = las::Point {
                x: p[0],
                y: p[1],
                z: p[2],
                ..Default::default()
            };
            if format == 1 || format == 3 || format == 6 {
                point.gps_time = Some(f64::from(point.intensity));
            }
            if format == 3 {
                point.color = Some(las::Color::new(1, 2, 3));
            }
            writer.write_point(point)?;
        }
        let bytes = writer.into_inner()?.into_inner();
        let kind = if laz { "laz" } else { "las" };
        std::fs::write(
            dir.join(format!("format{format}-{}.{}.{kind}", version.0, version.1)),
            bytes,
        )?;
    }
    // GPS times of three interleaved flight lines (times far apart): most points switch to
    // another of the coder's time sequences, the path of laz's bounded switch loop
    // (vendor/laz/PATCH.md), in the v2 (format 1) and the layered (format 6) coder.
    for (format, version) in [(1u8, (1u8, 2u8)), (6, (1, 4))] {
        let mut builder = las::Builder::from(version);
        builder.point_format = las::point::Format::new(format)?;
        builder.point_format.is_compressed = true;
        let t = las::Transform {
            scale: 0.001,
            offset: 0.0,
        };
        builder.transforms = las::Vector { x: t, y: t, z: t };
        let mut writer =
            las::Writer::new(std::io::Cursor::new(Vec::new()), builder.into_header()?)?;
        for (i, p) in points.iter().enumerate() {
            let line = [0, 1, 0, 2, 1][i % 5];
            let k = (i / 5) as f64;
            writer.write_point(las::Point {
                x: p[0],
                y: p[1],
                z: p[2],
                gps_time: Some([1000.0, 5.0e8, 3.7e5][line] + k * 1e-5),
                return_number: 1,
                number_of_returns: 1,
                ..Default::default()
            })?;
        }
        let bytes = writer.into_inner()?.into_inner();
        std::fs::write(
            dir.join(format!(
                "format{format}-{}.{}-flight-lines.laz",
                version.0, version.1
            )),
            bytes,
        )?;
    }
    for (name, cap, pages) in [
        ("copc-one-page", 64usize, false),
        ("copc-sub-pages", 16, true),
    ] {
        let written = gtd_test_support::copc::write_copc(&points, 0.001, cap, pages)?;
        std::fs::write(dir.join(format!("{name}.copc.laz")), written.bytes)?;
    }
    Ok(())
}

fn parse_ros_bag(b: &[u8]) -> std::result::Result<(), String> {
    let path = Path::new("seed.mcap");
    // The CDR seeds are bare payloads, not MCAP files.
    if !b.starts_with(b"\x89MCAP0") {
        return gtd_ros::from_cdr::<gtd_ros::msg::PointCloud2>(b, "seed")
            .map(|_| ())
            .map_err(|e| e.to_string());
    }
    let (topics, _) = gtd_ros::mcap_read::topics_of(path, b).map_err(|e| e.to_string())?;
    for t in topics {
        gtd_ros::mcap_read::messages_of(
            path,
            b,
            &t.name,
            gtd_ros::TimeRange::default(),
            &mut 0,
            &mut |m| {
                gtd_ros::decode_point_cloud_message(&m)?;
                Ok::<_, gtd_ros::RosError>(gtd_ros::Flow::Continue)
            },
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn parse_config(b: &[u8]) -> std::result::Result<(), String> {
    let text = std::str::from_utf8(b).map_err(|e| e.to_string())?;
    let config = gtd_pipeline::Config::from_toml(text).map_err(|e| e.to_string())?;
    gtd_pipeline::Pipeline::new(config)
        .map(drop)
        .map_err(|e| e.to_string())
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join(name), bytes)?;
    println!("{} ({} bytes)", dir.join(name).display(), bytes.len());
    Ok(())
}

/// A few points on a small bumpy patch (deterministic).
fn points(n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            let (x, y) = ((i % 4) as f64 * 0.01, (i / 4) as f64 * 0.01);
            DVec3::new(x, y, 0.02 * (x * 40.0).sin() * (y * 30.0).cos())
        })
        .collect()
}

/// Small MCAP files of PointCloud2 messages in each chunk compression the reader accepts
/// (`bag_mcap.mcap` beside them is the rosbags fixture: one uncompressed chunk), with a
/// summary section, so the fuzzer starts from valid framing, zstd and lz4 streams.
fn ros_bag(dir: &Path) -> Result<()> {
    use gtd_ros::msg::{type_name, Header, Time};
    let cloud_points: Vec<gtd_ros::GraspabilityPoint> = points(12)
        .into_iter()
        .enumerate()
        .map(|(i, position)| gtd_ros::GraspabilityPoint {
            position,
            rgb: [i as u8, 0, 255],
            graspability: i as f32 / 12.0,
            ground: i % 3 == 0,
            interp: false,
        })
        .collect();
    for (name, compression) in [
        ("lz4_chunks.mcap", Some(mcap::Compression::Lz4)),
        ("zstd_chunks.mcap", Some(mcap::Compression::Zstd)),
        ("plain_chunks.mcap", None),
    ] {
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .chunk_size(Some(256))
            .compression(compression)
            .create(&mut out)?;
        let schema = w.add_schema(type_name::POINT_CLOUD2, "ros2msg", b"")?;
        let channel = w.add_channel(schema, "/points", "cdr", &Default::default())?;
        for sequence in 0..2u32 {
            let header = Header {
                stamp: Time {
                    sec: 100 + sequence as i32,
                    nanosec: 0,
                },
                frame_id: "lidar".into(),
            };
            let cloud = gtd_ros::graspability_cloud(header, &cloud_points);
            let data = gtd_ros::to_cdr(&cloud, "seed")?;
            let time = 100_000_000_000 + u64::from(sequence) * 100_000_000;
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence,
                    log_time: time,
                    publish_time: time,
                },
                &data,
            )?;
        }
        w.finish()?;
        drop(w);
        write(dir, name, &out.into_inner())?;
    }
    Ok(())
}

fn pcd(dir: &Path) -> Result<()> {
    let p = points(6);
    let intensity = Column::u8("intensity", vec![0, 10, 20, 30, 200, 255]);
    let rgb = Column::u32(
        "rgb",
        vec![0xff00_00ff, 0x00ff_00ff, 0x0000_ffff, 0, 1, 0xffff_ffff],
    );
    let normal = Column::f32("normal_x", vec![0.0, 0.5, -0.5, 1.0, -1.0, 0.25]);
    let label = Column::i16("label", vec![-3, -2, -1, 0, 1, 2]);
    let cases: [(&str, PcdFormat, Vec<Column>, bool); 4] = [
        (
            "ascii.pcd",
            PcdFormat::Ascii,
            vec![intensity.clone()],
            false,
        ),
        (
            "binary.pcd",
            PcdFormat::Binary,
            vec![rgb.clone(), label],
            false,
        ),
        (
            "binary_f64.pcd",
            PcdFormat::Binary,
            vec![normal.clone()],
            true,
        ),
        (
            "binary_compressed.pcd",
            PcdFormat::BinaryCompressed,
            vec![intensity, rgb, normal],
            false,
        ),
    ];
    for (name, format, extra, xyz_f64) in cases {
        let mut bytes = Vec::new();
        write_pcd_with(&mut bytes, &p, &extra, format, xyz_f64)?;
        write(dir, name, &bytes)?;
    }
    // Organized 3 × 2 with a NaN hole and a viewpoint, compressed.
    let mut holes = points(6);
    holes[4] = DVec3::new(f64::NAN, f64::NAN, f64::NAN);
    let options = PcdWriteOptions {
        format: PcdFormat::BinaryCompressed,
        xyz_f64: false,
        organized: Some((3, 2)),
        viewpoint: Some(Viewpoint {
            translation: DVec3::new(0.1, -0.2, 0.3),
            rotation: DQuat::from_rotation_z(0.5),
        }),
    };
    let mut bytes = Vec::new();
    write_pcd_with_options(&mut bytes, &holes, &[], &options)?;
    write(dir, "organized_compressed.pcd", &bytes)?;
    // Hand-written: PCL padding field, a COUNT-3 field, comments, old VERSION.
    let text = "# .PCD v0.7 - Point Cloud Data file format\n\
                VERSION 0.7\n\
                FIELDS x y z _ hist rgb\n\
                SIZE 4 4 4 1 2 4\n\
                TYPE F F F U U F\n\
                COUNT 1 1 1 1 3 1\n\
                WIDTH 3\n\
                HEIGHT 1\n\
                VIEWPOINT 0 0 0 1 0 0 0\n\
                POINTS 3\n\
                DATA ascii\n\
                0.1 0.2 0.3 0 1 2 3 4.2108e+06\n\
                nan nan nan 0 0 0 0 0\n\
                -1 -2 -3 7 65535 0 1 -1\n";
    write(dir, "padding_count3.pcd", text.as_bytes())?;
    Ok(())
}

fn ply(dir: &Path) -> Result<()> {
    let p = points(5);
    let xyz = |f64_xyz: bool| -> Vec<Column> {
        let (xs, ys, zs): (Vec<f64>, Vec<f64>, Vec<f64>) = (
            p.iter().map(|v| v.x).collect(),
            p.iter().map(|v| v.y).collect(),
            p.iter().map(|v| v.z).collect(),
        );
        if f64_xyz {
            vec![
                Column::f64("x", xs),
                Column::f64("y", ys),
                Column::f64("z", zs),
            ]
        } else {
            let f = |v: Vec<f64>| v.into_iter().map(|c| c as f32).collect::<Vec<_>>();
            vec![
                Column::f32("x", f(xs)),
                Column::f32("y", f(ys)),
                Column::f32("z", f(zs)),
            ]
        }
    };
    let mut colour = xyz(false);
    colour.extend([
        Column::u8("red", vec![255, 0, 0, 10, 20]),
        Column::u8("green", vec![0, 255, 0, 30, 40]),
        Column::u8("blue", vec![0, 0, 255, 50, 60]),
        Column::f32("graspability", vec![0.0, 0.25, 0.5, 0.75, 1.0]),
    ]);
    let mut ints = xyz(true);
    ints.extend([
        Column::i32("i", vec![-1, 0, 1, 2, 3]),
        Column::u16("k", vec![0, 1, 2, 65534, 65535]),
        Column::i8("s", vec![-128, -1, 0, 1, 127]),
    ]);
    let tables = [
        ("ascii.ply", colour.clone(), PlyFormat::Ascii),
        ("binary_le.ply", colour, PlyFormat::BinaryLittleEndian),
        (
            "binary_le_f64.ply",
            ints.clone(),
            PlyFormat::BinaryLittleEndian,
        ),
        ("ascii_f64.ply", ints, PlyFormat::Ascii),
    ];
    for (name, columns, format) in tables {
        let table = PlyTable {
            columns,
            comments: vec!["synthetic seed".into()],
        };
        let mut bytes = Vec::new();
        write_ply(&mut bytes, &table, format)?;
        write(dir, name, &bytes)?;
    }
    // Hand-written: big-endian, sized type names, a face element with a list property before
    // the vertices, obj_info.
    let mut be = b"ply\nformat binary_big_endian 1.0\nobj_info synthetic\ncomment seed\n\
element face 1\nproperty list uint8 int32 vertex_indices\n\
element vertex 2\nproperty float32 x\nproperty float32 y\nproperty float32 z\nproperty uint8 red\n\
end_header\n"
        .to_vec();
    be.push(3);
    for i in [0i32, 1, 0] {
        be.extend(i.to_be_bytes());
    }
    for (v, r) in [([0.5f32, -1.0, 2.0], 7u8), ([1.5, 0.0, -2.0], 200)] {
        for c in v {
            be.extend(c.to_be_bytes());
        }
        be.push(r);
    }
    write(dir, "big_endian_face.ply", &be)?;
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n\
property double z\nproperty list uchar float n\nelement edge 1\nproperty int a\nproperty int b\n\
end_header\n1 2 3 2 0.5 0.5\nnan 0 0 0\n-1 -2 -3 1 9\n0 1\n";
    write(dir, "ascii_list_edge.ply", text.as_bytes())?;
    Ok(())
}

/// `<rig TOML> 0x00 <PNG>`, the input layout of the `depth_rig` target.
fn rig_input(rig_toml: &str, width: u32, height: u32, depth: &[u16]) -> Result<Vec<u8>> {
    let mut bytes = rig_toml.as_bytes().to_vec();
    bytes.push(0);
    write_depth_png(&mut bytes, width, height, depth)?;
    Ok(bytes)
}

fn depth_rig(dir: &Path) -> Result<()> {
    let (w, h) = (8u32, 6u32);
    // Depth in millimetres: a tilted plane 0.4 … 1.2 m, with holes (0) and a far value.
    let mm: Vec<u16> = (0..w * h)
        .map(|i| match i {
            5 | 17 => 0,
            30 => 4000,
            _ => (400 + 16 * i) as u16,
        })
        .collect();
    // 1. Two cameras, hfov/vfov and pinhole, rpy and quaternion (the rig file's own syntax).
    let hand = r#"[[camera]]
name = "front"
width = 8
height = 6
hfov_deg = 87.0
vfov_deg = 58.0
encoding = "scale"
scale_m_per_unit = 0.001
min_range = 0.28
max_range = 1.5
translation = [0.2, 0.0, 0.0]
rpy_deg = [-120.0, 0.0, -90.0]
image = "front.png"

[[camera]]
name = "back"
width = 8
height = 6
fu = 5.0
fv = 5.5
cu = 4.0
encoding = "scale"
scale_m_per_unit = 0.001
min_range = 0.2
max_range = 1.8
translation = [-0.2, 0.0, 0.05]
quaternion = [0.0, 0.0, 0.0, 2.0]
"#;
    write(dir, "two_cameras_scale.bin", &rig_input(hand, w, h, &mm)?)?;
    // 2. A rig written by the project's rig_to_toml: normalized encoding, 3 ring cameras.
    let camera = Camera::new(
        Intrinsics::from_fov(w, h, 87f64.to_radians(), 58f64.to_radians())?,
        DepthEncoding::Normalized {
            near: 0.28,
            far: 1.5,
        },
        RangeLimits::new(0.28, 1.5)?,
    )?;
    let ring = Rig::ring(camera, 3, std::f64::consts::FRAC_PI_6, 0.2)?;
    let normalized: Vec<u16> = (0..w * h).map(|i| (i * 1365) as u16).collect();
    let text = gtd_io::rig_file::rig_to_toml(&ring);
    write(
        dir,
        "ring3_normalized.bin",
        &rig_input(&text, w, h, &normalized)?,
    )?;
    // 3. One camera whose size differs from the image (the mismatch path), 4 × 3 image.
    let small = Rig::new(vec![MountedCamera {
        name: "solo".into(),
        camera: Camera::new(
            Intrinsics::new(5, 3, 4.0, 4.0, 2.5, 1.5)?,
            DepthEncoding::Scale(0.0005),
            RangeLimits::new(0.1, 3.0)?,
        )?,
        pose: Pose::from_euler(0.1, -0.2, 0.3, DVec3::new(0.0, 0.0, 0.35)),
    }])?;
    let text = gtd_io::rig_file::rig_to_toml(&small);
    let raw: Vec<u16> = (0..12).map(|i| 500 + 300 * i).collect();
    write(dir, "size_mismatch.bin", &rig_input(&text, 4, 3, &raw)?)?;
    // 4. Same one-camera rig with a matching 5 × 3 image.
    let raw: Vec<u16> = (0..15)
        .map(|i| if i % 4 == 0 { 0 } else { 900 + 100 * i })
        .collect();
    write(dir, "solo_match.bin", &rig_input(&text, 5, 3, &raw)?)?;
    Ok(())
}

fn config(dir: &Path) -> Result<()> {
    for name in gtd_pipeline::PRESET_NAMES {
        let c = gtd_pipeline::preset(name)?;
        write(dir, &format!("{name}.toml"), c.to_toml().as_bytes())?;
    }
    // Explicit gripper geometry with the cylindrical model and optional lengths set.
    let mut c = gtd_pipeline::preset("scenario2")?;
    let g = c.gripper_params()?;
    c.gripper.params = Some(GripperParamsConfig {
        palm_diameter: g.palm_diameter,
        finger_joint_diameter: g.finger_joint_diameter,
        finger_length: g.finger_length,
        spine_length: g.spine_length,
        spine_depth: g.spine_depth,
        opening_angle_deg: g.opening_angle_deg,
        closing_angle_deg: g.closing_angle_deg,
        opening_spine_radius: g.opening_spine_radius,
        opening_spine_depth: g.opening_spine_depth,
        grasp_height: g.grasp_height,
    });
    c.gripper.model = MaskModel::Cylindrical {
        exclude_outside: true,
    };
    c.grid.voxel_size = 0.02;
    c.preprocess.interp_spacing = Some(0.01);
    c.preprocess.interp_max_edge = Some(0.05);
    c.curvature.peak_distance = Some(0.03);
    c.curvature.cluster_tolerance = Some(0.02);
    write(dir, "params_cylindrical.toml", c.to_toml().as_bytes())?;
    // Sparse hand-written configs: defaults fill the rest.
    write(dir, "minimal.toml", b"[grid]\nvoxel_size = 0.03\n")?;
    write(
        dir,
        "hubrobo.toml",
        b"[gripper]\npreset = \"hubrobo\"\nh_add = 2\n[matching]\ntsv = 10\n[orientation]\nup = [0.0, 0.0, -1.0]\n",
    )?;
    Ok(())
}
