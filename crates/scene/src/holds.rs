//! Labelled bouldering-hold scenes at HubRobo's and LIMBERO's scale (issue 27), for the
//! per-gripper rows of the quality benchmark (`cargo xtask quality`, docs/QUALITY.md).
//!
//! A scene is a flat board — the climbing wall — of side 2·[`HoldSceneSpec::board_half_extent`],
//! tilted 0–90° about a horizontal axis (0°: a floor, 90°: a vertical wall), carrying:
//!
//! * **holds** (graspable, sized by the gripper's own geometry, below): *ovoid* (an ellipsoid
//!   cap, 1–1.25 : 1), *elongated* (a stretched ellipsoid cap, 1.3–2 : 1) and *bar* (a rounded
//!   cylinder lying on the board: a half-capsule of elliptic section, whose top — the points
//!   farthest from the board — is its straight crest, [`HoldFeature::crest`]);
//! * **nubs** (negative): small caps a few millimetres tall, at most 0.4·L_S (below the wrap
//!   term's L_S/2), far too small for the spines;
//! * a **mound** (negative): a cap 2.4–3.2 times as wide as the gripper's open span and 8–14 mm
//!   high (its drop within R_os is a millimetre or two);
//! * the plain board (negative).
//!
//! Every feature is a height field over the board in the board's own frame (x, y on the board,
//! z the distance from it), turned into the world (z up, the board's centre at the origin) by
//! the tilt about the board's x axis and a seeded yaw about the world's z. Everything random —
//! layout, sizes, yaw, noise — comes from [`SplitMix64`](crate::SplitMix64) streams of
//! [`HoldSceneSpec::seed`], so a spec always gives the same points.
//!
//! **Sensing.** One simulated depth camera (optionally a second) stands
//! [`HoldCamera::distance`] in front of the board's centre, [`HoldCamera::off_normal_deg`] off
//! its normal, and casts one ray per pixel of a pinhole grid whose angular step makes the points
//! [`HoldSceneSpec::spacing`] apart across the line of sight at the board's centre (1/cos of the
//! view angle farther apart along it). Each ray is marched through the height field in the board
//! frame (steps of a quarter of the spacing, over the features whose footprint it crosses) and
//! the crossing bisected to 1e-12 m, so the far side of every hold is occluded as in a real
//! one-sided scan. Depth noise is Gaussian along the ray with σ = [`HoldSceneSpec::noise`] at
//! the camera's distance, growing with the square of the depth (a stereo camera). A
//! [`SecondView`] adds the scan of a second camera, misregistered by a shift and a small
//! rotation, as merged scans are. A ray can only miss a surface where it dips into it for less
//! than one step while grazing it.
//!
//! **Sizes from the gripper** ([`GripperScale`], the presets of `gtd_mask::GripperParams` and
//! docs/METHOD.md "Per-gripper numbers"). A hold's size is drawn from its gripper's ranges
//! (HubRobo 5.6–7.6 cm across its narrow direction, 2.5–5 cm tall; LIMBERO 12–15 cm across,
//! 3.5–6 cm tall) and redrawn until the method's own geometry grasps it across that narrow
//! direction ([`hold_fits_gripper`]): the surface drops at least 1.25·L_S within the open spine
//! radius R_os (wrap), the closed spine tip (R_B, H_c) lies inside the hold with the surface at
//! most 0.8·H_c below the top at R_B and steeper than 25° there (contact), and no other hold
//! comes within R_os + 5 mm of its top (free). Nubs and mounds fail the wrap term by
//! construction (their drop within R_os is below L_S/2).
//!
//! **Labels** ([`HoldLabel`], from the noiseless hit): a hold's *top* — within the palm radius
//! Ø_P/2 of its top (the point farthest from the board; a bar's crest), measured along the
//! board — is graspable; the rest of the hold is its *flank* (left out), except its *foot* —
//! the hold lower than the ground clearance H_c/3 and the board within H_c/3 of its footprint —
//! which is planar and negative like the *board*, the *nubs* and the *mound*.
//! [`HoldScene::features`] lists every feature with its top (and crest) in the world frame, for
//! hold recall (a target at a hold's top) and target precision.
//!
//! ```rust
//! use gtd_scene::{hold_scene, HoldGripper, HoldLabel, HoldSceneSpec};
//!
//! // A small board with three HubRobo holds and two nubs, seen by benchmark scene 1's two
//! // cameras (0.62 m away, 40° off the board's normal from below, and a misregistered second).
//! let spec = HoldSceneSpec {
//!     board_half_extent: 0.15,
//!     holds: 3,
//!     nubs: 2,
//!     mound: false,
//!     ..HoldSceneSpec::benchmark(HoldGripper::HubRobo, 1)
//! };
//! let scene = hold_scene(&spec).unwrap();
//! assert_eq!(scene.points.len(), scene.labels.len());
//! assert_eq!(scene.features.iter().filter(|f| f.is_graspable()).count(), 3);
//! assert!(scene.labels.contains(&HoldLabel::Top));
//! assert!(scene.labels.contains(&HoldLabel::Board));
//! // Deterministic from the seed.
//! assert_eq!(scene, hold_scene(&spec).unwrap());
//! ```

use glam::{DMat3, DVec2, DVec3};

use crate::labelled::check;
use crate::rng::SplitMix64;
use crate::sampling::MAX_SAMPLE_POINTS;
use crate::SceneError;

/// The gripper a hold scene is built for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HoldGripper {
    /// HubRobo's spine gripper: palm Ø_P 32 mm, open spine radius R_os 37 mm, spines L_S 15 mm.
    HubRobo,
    /// LIMBERO's spine gripper: palm Ø_P 62 mm, R_os 77 mm (an open span of 154 mm), L_S 25 mm.
    Limbero,
}

/// The figures of a gripper that size a hold scene (metres; docs/METHOD.md "Per-gripper
/// numbers", the presets of `gtd_mask::GripperParams`; xtask's `hold_scales_are_the_presets`
/// checks them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperScale {
    /// Palm radius Ø_P/2.
    pub palm_radius: f64,
    /// Open spine tip radius R_os.
    pub open_radius: f64,
    /// Open spine tip depth D_os (the *free* term's tolerance).
    pub open_depth: f64,
    /// Spine length L_S (the *wrap* term asks for a drop of L_S within R_os).
    pub spine_length: f64,
    /// Closed spine tip radius R_B = Ø_P/2 + H_c·tan θ_c.
    pub closed_radius: f64,
    /// Closed spine tip depth H_c (the closing height).
    pub closed_depth: f64,
}

impl GripperScale {
    /// The ground clearance H_c/3 (method `gtd`'s default, docs/METHOD.md "Ground").
    pub fn clearance(&self) -> f64 {
        self.closed_depth / 3.0
    }
}

impl HoldGripper {
    /// Both grippers.
    pub const ALL: [HoldGripper; 2] = [HoldGripper::HubRobo, HoldGripper::Limbero];

    /// The gripper preset's name (`hubrobo`, `limbero`), as `gtd --gripper` spells it.
    pub fn name(self) -> &'static str {
        match self {
            HoldGripper::HubRobo => "hubrobo",
            HoldGripper::Limbero => "limbero",
        }
    }

    /// The gripper's figures.
    pub fn scale(self) -> GripperScale {
        match self {
            // Ø_P 32, R_os 37, D_os 5, L_S 15, H_c 16 mm, θ_c 30°.
            HoldGripper::HubRobo => GripperScale {
                palm_radius: 0.016,
                open_radius: 0.037,
                open_depth: 0.005,
                spine_length: 0.015,
                closed_radius: 0.016 + 0.016 * 30f64.to_radians().tan(),
                closed_depth: 0.016,
            },
            // Ø_P 62, R_os 77, D_os 4, L_S 25, H_c 27 mm, θ_c 42°.
            HoldGripper::Limbero => GripperScale {
                palm_radius: 0.031,
                open_radius: 0.077,
                open_depth: 0.004,
                spine_length: 0.025,
                closed_radius: 0.031 + 0.027 * 42f64.to_radians().tan(),
                closed_depth: 0.027,
            },
        }
    }

    /// The size ranges of its holds and negative features.
    fn sizes(self) -> Sizes {
        match self {
            HoldGripper::HubRobo => Sizes {
                half_width: (0.028, 0.038),
                height: (0.025, 0.05),
                bar_half_segment: (0.012, 0.025),
                elongation: (1.5, 2.0),
                nub_half_width: (0.005, 0.012),
                nub_height: (0.002, 0.4 * 0.015),
                mound_half_width: (0.09, 0.12),
                mound_height: (0.008, 0.012),
            },
            HoldGripper::Limbero => Sizes {
                half_width: (0.06, 0.075),
                height: (0.035, 0.06),
                bar_half_segment: (0.02, 0.04),
                elongation: (1.3, 1.5),
                nub_half_width: (0.01, 0.02),
                nub_height: (0.003, 0.4 * 0.025),
                mound_half_width: (0.19, 0.24),
                mound_height: (0.01, 0.014),
            },
        }
    }
}

/// Size ranges (m) of one gripper's features.
struct Sizes {
    half_width: (f64, f64),
    height: (f64, f64),
    bar_half_segment: (f64, f64),
    elongation: (f64, f64),
    nub_half_width: (f64, f64),
    nub_height: (f64, f64),
    mound_half_width: (f64, f64),
    mound_height: (f64, f64),
}

/// What a point of a hold scene lies on (ground truth from the geometry).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum HoldLabel {
    /// A hold's top: within the palm radius Ø_P/2 of its top (a bar's crest), measured along
    /// the board, where the palm sits when the spines close across the hold: positive.
    Top,
    /// The rest of a hold above its foot: left out of the metrics (the gripper may or may not
    /// grasp there).
    Flank,
    /// A hold's foot (lower than the ground clearance H_c/3) or the board within H_c/3 of its
    /// footprint: planar, negative.
    Foot,
    /// The board: planar, negative.
    Board,
    /// A nub (a few millimetres tall): negative.
    Nub,
    /// The broad low mound: negative.
    Mound,
}

impl HoldLabel {
    /// Ground truth: `Some(true)` graspable, `Some(false)` not, `None` left out (the same
    /// meaning as [`crate::SurfaceLabel::graspable`]).
    pub fn graspable(self) -> Option<bool> {
        match self {
            HoldLabel::Top => Some(true),
            HoldLabel::Flank => None,
            _ => Some(false),
        }
    }

    /// The board or a hold's foot (where no target may ever be).
    pub fn is_floor_or_planar(self) -> bool {
        matches!(self, HoldLabel::Board | HoldLabel::Foot)
    }

    /// On a graspable hold (top or flank).
    pub fn is_on_hold(self) -> bool {
        matches!(self, HoldLabel::Top | HoldLabel::Flank)
    }

    /// Short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            HoldLabel::Top => "hold-top",
            HoldLabel::Flank => "hold-flank",
            HoldLabel::Foot => "foot",
            HoldLabel::Board => "board",
            HoldLabel::Nub => "nub",
            HoldLabel::Mound => "mound",
        }
    }
}

/// Kinds of features on the board.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HoldKind {
    /// Ellipsoid cap, 1–1.25 : 1 (a disc at LIMBERO's scale): graspable.
    Ovoid,
    /// Stretched ellipsoid cap (1.5–2 : 1 for HubRobo, 1.3–1.5 : 1 for LIMBERO): graspable.
    Elongated,
    /// Rounded cylinder lying on the board (half-capsule of elliptic section, a straight crest):
    /// graspable across.
    Bar,
    /// Small cap a few millimetres tall: not graspable.
    Nub,
    /// Broad low cap, 2.4–3.2 open spans wide and about a centimetre high: not graspable.
    Mound,
}

impl HoldKind {
    /// Short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            HoldKind::Ovoid => "ovoid",
            HoldKind::Elongated => "elongated",
            HoldKind::Bar => "bar",
            HoldKind::Nub => "nub",
            HoldKind::Mound => "mound",
        }
    }
}

/// One feature of a [`HoldScene`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldFeature {
    /// Kind.
    pub kind: HoldKind,
    /// Its top — the point farthest from the board — in the world frame (a bar's: the middle
    /// of its crest).
    pub top: DVec3,
    /// The ends of its crest, world frame: the segment of points farthest from the board (a
    /// bar's straight crest; both `top` for the other kinds).
    pub crest: [DVec3; 2],
    /// Its top in the board frame (x, y on the board, z = the feature's height).
    pub top_board: DVec3,
    /// Half its length along its long axis (m, footprint).
    pub half_length: f64,
    /// Half its width across (m, footprint): the direction the spines close across.
    pub half_width: f64,
    /// Height above the board (m).
    pub height: f64,
    /// Direction of its long axis on the board (radians from the board's x axis).
    pub heading: f64,
    /// The shape is an ellipsoid (a bar: a capsule) cut by the board at this fraction of its
    /// vertical semi-axis (1: cut at its equator, a vertical foot).
    pub exposure: f64,
}

impl HoldFeature {
    /// A hold (ovoid, elongated or bar): graspable at its top.
    pub fn is_graspable(&self) -> bool {
        matches!(
            self.kind,
            HoldKind::Ovoid | HoldKind::Elongated | HoldKind::Bar
        )
    }
}

/// A simulated depth camera looking at the board's centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldCamera {
    /// Distance from the board's centre (m).
    pub distance: f64,
    /// Angle between the line of sight and the board's normal (degrees, 0–70).
    pub off_normal_deg: f64,
    /// Direction of the camera's offset along the board (degrees from the board's x axis, the
    /// horizontal tilt axis; 90: from up the slope, looking down it; 270: from below).
    pub azimuth_deg: f64,
}

/// A second, misregistered view (merged scans).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondView {
    /// The second camera.
    pub camera: HoldCamera,
    /// Misregistration: shift of the second view's points (m, world frame, each |·| ≤ 0.05).
    pub shift: DVec3,
    /// Misregistration: rotation of the second view about the board's x axis through its centre
    /// (degrees, |·| ≤ 5).
    pub rotation_deg: f64,
}

/// Parameters of one hold scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldSceneSpec {
    /// Seed of every random choice (layout, sizes, noise).
    pub seed: u64,
    /// The gripper whose scale the holds have.
    pub gripper: HoldGripper,
    /// Half side of the square board (m).
    pub board_half_extent: f64,
    /// Tilt of the board about a horizontal axis (degrees, 0–90).
    pub tilt_deg: f64,
    /// Number of holds (at most 16; they must fit on the board, see [`hold_scene`]).
    pub holds: usize,
    /// Number of nubs (at most 32).
    pub nubs: usize,
    /// Place one broad low mound.
    pub mound: bool,
    /// The camera.
    pub camera: HoldCamera,
    /// Point spacing across the line of sight at the board's centre (m): the camera's angular
    /// step is `spacing / camera.distance`.
    pub spacing: f64,
    /// Depth noise σ at the camera's distance (m); it grows with the square of the depth.
    pub noise: f64,
    /// A second, misregistered view.
    pub second_view: Option<SecondView>,
}

impl HoldSceneSpec {
    /// Scene `index` of the benchmark's standard set for `gripper` (any index; 0 … 5 are the
    /// documented six): tilts 0, 30, 60, 90, 15, 75°; cameras 20–45° off the board's normal at
    /// 0.45–0.8 m (HubRobo) or 0.8–1.5 m (LIMBERO), from above, below and the sides; a second
    /// view (misregistered by 1–3 mm per axis and 0.2°) in every odd scene; nubs in scenes 0, 1,
    /// 3, 4, a mound in 0, 2, 4. HubRobo: a 0.5 m board with 4–6 holds, points 2–2.4 mm apart,
    /// noise 1–1.5 mm; LIMBERO: a 1 m board with 4–5 holds, points 3.5–4 mm apart, noise
    /// 1.5–2 mm.
    pub fn benchmark(gripper: HoldGripper, index: u64) -> Self {
        let i = index % 6;
        let tilt = [0.0, 30.0, 60.0, 90.0, 15.0, 75.0][i as usize];
        let off = [30.0, 40.0, 25.0, 35.0, 45.0, 20.0][i as usize];
        let azimuth = [90.0, 270.0, 0.0, 90.0, 180.0, 270.0][i as usize];
        let reach = [0.0, 0.5, 0.25, 1.0, 0.75, 0.4][i as usize];
        let (half, holds, distance, spacing, noise) = match gripper {
            HoldGripper::HubRobo => (
                0.25,
                [5, 4, 6, 5, 4, 6][i as usize],
                0.45 + 0.35 * reach,
                0.002 + 0.0002 * (i % 3) as f64,
                0.001 + 0.00025 * (i % 3) as f64,
            ),
            HoldGripper::Limbero => (
                0.5,
                [5, 4, 5, 4, 5, 4][i as usize],
                0.8 + 0.7 * reach,
                0.0035 + 0.00025 * (i % 3) as f64,
                0.0015 + 0.00025 * (i % 3) as f64,
            ),
        };
        let mut rng = SplitMix64::for_stream(0x401d_5ce0e + index, gripper as u64);
        let second_view = (i % 2 == 1).then(|| {
            let sign = |rng: &mut SplitMix64| if rng.next_f64() < 0.5 { -1.0 } else { 1.0 };
            SecondView {
                camera: HoldCamera {
                    distance: distance * rng.uniform(0.9, 1.1),
                    off_normal_deg: rng.uniform(20.0, 40.0),
                    azimuth_deg: azimuth + rng.uniform(120.0, 240.0),
                },
                shift: DVec3::new(
                    sign(&mut rng) * rng.uniform(0.001, 0.003),
                    sign(&mut rng) * rng.uniform(0.001, 0.003),
                    sign(&mut rng) * rng.uniform(0.001, 0.003),
                ),
                rotation_deg: sign(&mut rng) * 0.2,
            }
        });
        Self {
            seed: 0x401d_5000 + 0x100 * gripper as u64 + index,
            gripper,
            board_half_extent: half,
            tilt_deg: tilt,
            holds,
            nubs: if i % 3 == 2 { 0 } else { 3 + (i % 2) as usize },
            mound: i % 2 == 0,
            camera: HoldCamera {
                distance,
                off_normal_deg: off,
                azimuth_deg: azimuth,
            },
            spacing,
            noise,
            second_view,
        }
    }

    /// One line for tables: tilt, views, negative features.
    pub fn describe(&self) -> String {
        let from = |a: f64| match a.rem_euclid(360.0).round() as i64 {
            45..=135 => "above",
            225..=315 => "below",
            _ => "side",
        };
        format!(
            "tilt {:.0}°, cam {:.2} m {:.0}° from {}{}{}{}",
            self.tilt_deg,
            self.camera.distance,
            self.camera.off_normal_deg,
            from(self.camera.azimuth_deg),
            if self.second_view.is_some() {
                ", 2 views"
            } else {
                ""
            },
            if self.nubs > 0 { ", nubs" } else { "" },
            if self.mound { ", mound" } else { "" },
        )
    }
}

/// A sampled, labelled hold scene.
#[derive(Debug, Clone, PartialEq)]
pub struct HoldScene {
    /// The spec it was made from.
    pub spec: HoldSceneSpec,
    /// Points (world frame, z up): the first view's, then the second view's.
    pub points: Vec<DVec3>,
    /// Ground truth per point.
    pub labels: Vec<HoldLabel>,
    /// How many of `points` the first view gave.
    pub first_view_points: usize,
    /// The features: holds first, then nubs, then the mound.
    pub features: Vec<HoldFeature>,
    /// The cameras' positions (world frame).
    pub cameras: Vec<DVec3>,
    /// Rotation from the board frame to the world (the board's centre is the world origin).
    pub board_to_world: DMat3,
    shapes: Vec<Shape>,
}

impl HoldScene {
    /// A world point in the board frame.
    pub fn to_board(&self, p: DVec3) -> DVec3 {
        self.board_to_world.transpose() * p
    }

    /// A board-frame point in the world.
    pub fn to_world(&self, q: DVec3) -> DVec3 {
        self.board_to_world * q
    }

    /// Height of the surface above the board at board coordinates `xy` (0 on the plain board).
    pub fn surface_height(&self, xy: DVec2) -> f64 {
        surface(&self.shapes, xy).0
    }
}

/// One feature's height field, in the board frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Shape {
    kind: HoldKind,
    centre: DVec2,
    /// (cos, sin) of the heading.
    axis: DVec2,
    /// Semi-axes of the ellipsoid (along, across) and its vertical semi-axis.
    semi: DVec3,
    /// The ellipsoid's centre lies `sink` below the board (exposure < 1).
    sink: f64,
    /// Bars: half length of the straight segment (the crest); 0 otherwise.
    segment: f64,
    /// Radius of a circle around `centre` that holds the footprint.
    bound: f64,
    /// The footprint's half-axes (along, across) and the height.
    half_length: f64,
    half_width: f64,
    height: f64,
}

impl Shape {
    fn new(kind: HoldKind, centre: DVec2, heading: f64, size: DVec3, exposure: f64) -> Self {
        // size: footprint half-length along the axis (without a bar's segment), half-width,
        // height; the ellipsoid is cut at `exposure` of its vertical semi-axis.
        let (segment, half_length) = if kind == HoldKind::Bar {
            (size.x, size.y)
        } else {
            (0.0, size.x)
        };
        let footprint = (1.0 - (1.0 - exposure).powi(2)).sqrt();
        let c = size.z / exposure;
        Shape {
            kind,
            centre,
            axis: DVec2::new(heading.cos(), heading.sin()),
            semi: DVec3::new(half_length / footprint, size.y / footprint, c),
            sink: c - size.z,
            segment,
            bound: segment + half_length,
            half_length: segment + half_length,
            half_width: size.y,
            height: size.z,
        }
    }

    /// Local coordinates (along, across) of board point `xy`.
    fn local(&self, xy: DVec2) -> DVec2 {
        let d = xy - self.centre;
        DVec2::new(d.dot(self.axis), self.axis.perp_dot(d))
    }

    /// Height at local coordinates, `None` off the footprint.
    fn height_local(&self, l: DVec2) -> Option<f64> {
        let along = (l.x.abs() - self.segment).max(0.0);
        let rho2 = (along / self.semi.x).powi(2) + (l.y / self.semi.y).powi(2);
        if rho2 >= 1.0 {
            return None;
        }
        let h = self.semi.z * (1.0 - rho2).sqrt() - self.sink;
        (h > 0.0).then_some(h)
    }

    fn height(&self, xy: DVec2) -> Option<f64> {
        if (xy - self.centre).length_squared() >= self.bound * self.bound {
            return None;
        }
        self.height_local(self.local(xy))
    }

    /// Whether `xy` lies within `margin` of the footprint (the footprint's half-axes grown by
    /// `margin`: exact for circles, within a few per cent of `margin` for these ellipses).
    fn near_footprint(&self, xy: DVec2, margin: f64) -> bool {
        let l = self.local(xy);
        let along = (l.x.abs() - self.segment).max(0.0);
        let a = self.half_length - self.segment + margin;
        let b = self.half_width + margin;
        (along / a).powi(2) + (l.y / b).powi(2) <= 1.0
    }

    fn top(&self) -> DVec3 {
        self.centre.extend(self.height)
    }

    /// Distance along the board from `xy` to the top (a bar's crest).
    fn distance_to_top(&self, xy: DVec2) -> f64 {
        let l = self.local(xy);
        DVec2::new((l.x.abs() - self.segment).max(0.0), l.y).length()
    }

    fn feature(&self, board_to_world: DMat3) -> HoldFeature {
        let top_board = self.top();
        let along = (self.axis * self.segment).extend(0.0);
        HoldFeature {
            kind: self.kind,
            top: board_to_world * top_board,
            crest: [
                board_to_world * (top_board - along),
                board_to_world * (top_board + along),
            ],
            top_board,
            half_length: self.half_length,
            half_width: self.half_width,
            height: self.height,
            heading: self.axis.y.atan2(self.axis.x),
            exposure: self.height / self.semi.z,
        }
    }
}

/// Whether a hold is graspable by gripper `g` across its narrow direction by the method's own
/// geometry (docs/METHOD.md "The model", "Gripper fit"), with margins. Along the hold's narrow
/// axis from its top ([`HoldFeature::depth_across`]), the surface
///
/// * drops at least 1.25·L_S within the open spine radius R_os (*wrap*), and
/// * lies at most 0.8·H_c below the top at the closed spine radius R_B, and is steeper than 25°
///   there (*contact*: the closed spine tip lies inside the hold, on a face it does not slide
///   on; the method asks for 10–20°).
///
/// Every hold of a [`HoldScene`] passes (its size is redrawn until it does); nubs and mounds
/// drop less than L_S/2 within R_os (their wrap term is 0).
pub fn hold_fits_gripper(feature: &HoldFeature, g: &GripperScale) -> bool {
    let depth = |r: f64| feature.depth_across(r);
    let dr = 1e-4;
    let slope = (depth(g.closed_radius + dr) - depth(g.closed_radius - dr)) / (2.0 * dr);
    depth(g.open_radius) >= 1.25 * g.spine_length
        && depth(g.closed_radius) <= 0.8 * g.closed_depth
        && slope >= 25f64.to_radians().tan()
}

impl HoldFeature {
    /// Distance from world point `p` to the top (3-D; to a bar's crest segment).
    pub fn distance_to_top(&self, p: DVec3) -> f64 {
        let [a, b] = self.crest;
        let ab = b - a;
        let t = if ab.length_squared() > 0.0 {
            ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (a + ab * t)).length()
    }

    /// Depth of the surface below the top at distance `r` from it across the feature (along
    /// its narrow axis, on the board), the feature's full height beyond its footprint.
    pub fn depth_across(&self, r: f64) -> f64 {
        let shape = shape_of(self);
        self.height - shape.height_local(DVec2::new(0.0, r)).unwrap_or(0.0)
    }
}

/// The shape of a feature.
fn shape_of(f: &HoldFeature) -> Shape {
    let size = if f.kind == HoldKind::Bar {
        DVec3::new(f.half_length - f.half_width, f.half_width, f.height)
    } else {
        DVec3::new(f.half_length, f.half_width, f.height)
    };
    Shape::new(f.kind, f.top_board.truncate(), f.heading, size, f.exposure)
}

/// The highest feature at board point `xy`: its height (0 on the plain board) and index.
fn surface(shapes: &[Shape], xy: DVec2) -> (f64, Option<usize>) {
    let mut best = (0.0, None);
    for (k, s) in shapes.iter().enumerate() {
        if let Some(h) = s.height(xy) {
            if h > best.0 {
                best = (h, Some(k));
            }
        }
    }
    best
}

fn check_camera(prefix: &str, c: &HoldCamera) -> Result<(), SceneError> {
    check(
        &format!("{prefix}.distance"),
        c.distance,
        c.distance > 0.0 && c.distance <= 100.0,
        "must be in (0, 100] m",
    )?;
    check(
        &format!("{prefix}.off_normal_deg"),
        c.off_normal_deg,
        (0.0..=70.0).contains(&c.off_normal_deg),
        "must be in 0 … 70",
    )?;
    check(
        &format!("{prefix}.azimuth_deg"),
        c.azimuth_deg,
        true,
        "must be finite",
    )
}

fn validate(s: &HoldSceneSpec) -> Result<(), SceneError> {
    check(
        "board_half_extent",
        s.board_half_extent,
        s.board_half_extent > 0.0 && s.board_half_extent <= 10.0,
        "must be in (0, 10] m",
    )?;
    check(
        "tilt_deg",
        s.tilt_deg,
        (0.0..=90.0).contains(&s.tilt_deg),
        "must be in 0 … 90",
    )?;
    check("holds", s.holds as f64, s.holds <= 16, "must be at most 16")?;
    check("nubs", s.nubs as f64, s.nubs <= 32, "must be at most 32")?;
    check_camera("camera", &s.camera)?;
    check(
        "spacing",
        s.spacing,
        s.spacing > 0.0 && s.spacing <= s.board_half_extent,
        "must be > 0 and at most board_half_extent",
    )?;
    check(
        "noise",
        s.noise,
        (0.0..=0.05).contains(&s.noise),
        "must be in 0 … 0.05 m",
    )?;
    if let Some(v) = &s.second_view {
        check_camera("second_view.camera", &v.camera)?;
        for (name, value) in [
            ("second_view.shift.x", v.shift.x),
            ("second_view.shift.y", v.shift.y),
            ("second_view.shift.z", v.shift.z),
        ] {
            check(name, value, value.abs() <= 0.05, "must be within ±0.05 m")?;
        }
        check(
            "second_view.rotation_deg",
            v.rotation_deg,
            v.rotation_deg.abs() <= 5.0,
            "must be within ±5",
        )?;
    }
    Ok(())
}

/// Draws a centre for a feature of footprint radius `bound` on the board (kept `edge` from the
/// border) until `clear(centre)` holds; `None` after 2000 tries.
fn place(
    rng: &mut SplitMix64,
    half: f64,
    bound: f64,
    edge: f64,
    clear: impl Fn(DVec2) -> bool,
) -> Option<DVec2> {
    let room = half - bound - edge;
    if room <= 0.0 {
        return None;
    }
    (0..2000).find_map(|_| {
        let c = DVec2::new(rng.uniform(-room, room), rng.uniform(-room, room));
        clear(c).then_some(c)
    })
}

fn no_room(name: &str, value: usize) -> SceneError {
    SceneError::InvalidParameter {
        name: name.into(),
        value: value as f64,
        reason: "do not fit on the board: enlarge board_half_extent or place fewer",
    }
}

/// Draws the size of a hold of `kind` until it fits the gripper ([`hold_fits_gripper`]).
fn draw_hold(
    rng: &mut SplitMix64,
    kind: HoldKind,
    sizes: &Sizes,
    g: &GripperScale,
) -> Option<(DVec3, f64, f64)> {
    (0..1000).find_map(|_| {
        let b = rng.uniform(sizes.half_width.0, sizes.half_width.1);
        let c = rng.uniform(sizes.height.0, sizes.height.1);
        let exposure = rng.uniform(0.8, 1.0);
        let heading = rng.uniform(0.0, std::f64::consts::PI);
        let along = match kind {
            HoldKind::Ovoid => b * rng.uniform(1.0, 1.25),
            HoldKind::Elongated => b * rng.uniform(sizes.elongation.0, sizes.elongation.1),
            _ => rng.uniform(sizes.bar_half_segment.0, sizes.bar_half_segment.1),
        };
        let size = DVec3::new(along, b, c);
        let shape = Shape::new(kind, DVec2::ZERO, heading, size, exposure);
        hold_fits_gripper(&shape.feature(DMat3::IDENTITY), g).then_some((size, exposure, heading))
    })
}

/// Lays out the features (board frame): the mound, the holds, the nubs.
fn layout(s: &HoldSceneSpec, rng: &mut SplitMix64) -> Result<Vec<Shape>, SceneError> {
    let g = s.gripper.scale();
    let sizes = s.gripper.sizes();
    let half = s.board_half_extent;
    let clearance = g.clearance();
    let mut mound: Option<Shape> = None;
    if s.mound {
        let a = rng.uniform(sizes.mound_half_width.0, sizes.mound_half_width.1);
        let size = DVec3::new(
            a * rng.uniform(1.0, 1.2),
            a,
            rng.uniform(sizes.mound_height.0, sizes.mound_height.1),
        );
        let heading = rng.uniform(0.0, std::f64::consts::PI);
        let probe = Shape::new(HoldKind::Mound, DVec2::ZERO, heading, size, 0.3);
        let c = place(rng, half, probe.bound, 0.0, |_| true).ok_or_else(|| no_room("mound", 1))?;
        mound = Some(Shape { centre: c, ..probe });
    }
    let mut holds: Vec<Shape> = Vec::new();
    let kinds = [HoldKind::Ovoid, HoldKind::Elongated, HoldKind::Bar];
    let first_kind = (s.seed % 3) as usize;
    for k in 0..s.holds {
        let kind = kinds[(first_kind + k) % 3];
        let (size, exposure, heading) =
            draw_hold(rng, kind, &sizes, &g).ok_or_else(|| no_room("holds", s.holds))?;
        let probe = Shape::new(kind, DVec2::ZERO, heading, size, exposure);
        let r = probe.bound;
        let c = place(rng, half, r, 0.5 * g.open_radius, |c| {
            // No other hold within R_os + 5 mm of either top (the *free* term), footprints
            // apart by twice the clearance, the mound half a spine radius away.
            holds.iter().all(|o| {
                let d = (c - o.centre).length();
                d >= r.max(o.bound) + g.open_radius + 0.005 && d >= r + o.bound + 2.0 * clearance
            }) && mound.as_ref().map_or(true, |m| {
                (c - m.centre).length() >= r + m.bound + 0.5 * g.open_radius
            })
        })
        .ok_or_else(|| no_room("holds", s.holds))?;
        holds.push(Shape { centre: c, ..probe });
    }
    let mut nubs: Vec<Shape> = Vec::new();
    for _ in 0..s.nubs {
        let a = rng.uniform(sizes.nub_half_width.0, sizes.nub_half_width.1);
        let size = DVec3::new(
            a * rng.uniform(1.0, 1.3),
            a,
            rng.uniform(sizes.nub_height.0, sizes.nub_height.1),
        );
        let exposure = rng.uniform(0.5, 0.8);
        let heading = rng.uniform(0.0, std::f64::consts::PI);
        let probe = Shape::new(HoldKind::Nub, DVec2::ZERO, heading, size, exposure);
        let r = probe.bound;
        let c = place(rng, half, r, 0.01, |c| {
            holds
                .iter()
                .chain(&nubs)
                .chain(mound.iter())
                .all(|o| (c - o.centre).length() >= r + o.bound + 2.0 * clearance)
        })
        .ok_or_else(|| no_room("nubs", s.nubs))?;
        nubs.push(Shape { centre: c, ..probe });
    }
    holds.extend(nubs);
    holds.extend(mound);
    Ok(holds)
}

/// A camera in the board frame: position, forward, right, up.
struct Pinhole {
    position: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    /// Pixel rows/columns: the tangent-plane coordinates of the first pixel and the count.
    x0: f64,
    y0: f64,
    nx: u64,
    ny: u64,
    step: f64,
}

impl Pinhole {
    fn new(
        c: &HoldCamera,
        prefix: &str,
        half: f64,
        h_max: f64,
        spacing: f64,
    ) -> Result<Self, SceneError> {
        let (b, a) = (c.off_normal_deg.to_radians(), c.azimuth_deg.to_radians());
        let position = c.distance * DVec3::new(b.sin() * a.cos(), b.sin() * a.sin(), b.cos());
        let forward = -position / c.distance;
        let reference = if b.sin() > 1e-9 { DVec3::Z } else { DVec3::Y };
        let right = forward.cross(reference).normalize();
        let up = right.cross(forward);
        let step = spacing / c.distance;
        if position.z <= h_max + 0.01 {
            return Err(SceneError::InvalidParameter {
                name: format!("{prefix}.distance"),
                value: c.distance,
                reason: "the camera must stand clear of the holds",
            });
        }
        let (mut x_min, mut x_max, mut y_min, mut y_max) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for corner in 0..8 {
            let q = DVec3::new(
                if corner & 1 == 0 { -half } else { half },
                if corner & 2 == 0 { -half } else { half },
                if corner & 4 == 0 { 0.0 } else { h_max },
            );
            let v = q - position;
            let depth = v.dot(forward);
            if depth <= 0.01 * c.distance {
                return Err(SceneError::InvalidParameter {
                    name: format!("{prefix}.distance"),
                    value: c.distance,
                    reason: "the whole board must lie in front of the camera: increase the \
                             distance or lower off_normal_deg",
                });
            }
            let (x, y) = (v.dot(right) / depth, v.dot(up) / depth);
            x_min = x_min.min(x);
            x_max = x_max.max(x);
            y_min = y_min.min(y);
            y_max = y_max.max(y);
        }
        let i0 = (x_min / step).floor();
        let j0 = (y_min / step).floor();
        Ok(Pinhole {
            position,
            forward,
            right,
            up,
            x0: i0 * step,
            y0: j0 * step,
            nx: ((x_max / step).ceil() - i0) as u64 + 1,
            ny: ((y_max / step).ceil() - j0) as u64 + 1,
            step,
        })
    }

    fn pixels(&self) -> u64 {
        self.nx.saturating_mul(self.ny)
    }

    fn ray(&self, i: u64, j: u64) -> DVec3 {
        (self.forward
            + (self.x0 + i as f64 * self.step) * self.right
            + (self.y0 + j as f64 * self.step) * self.up)
            .normalize()
    }
}

/// Ray casting through the height field, board frame.
struct Caster<'a> {
    shapes: &'a [Shape],
    h_max: f64,
    half: f64,
    step: f64,
}

impl Caster<'_> {
    /// The first crossing of the ray `o + t·d` (`d` unit) with the surface, as `t`; `None` when
    /// it misses the board. `candidates` is scratch space.
    fn cast(&self, o: DVec3, d: DVec3, candidates: &mut Vec<usize>) -> Option<f64> {
        if d.z >= -1e-12 {
            return None;
        }
        let t_top = ((self.h_max - o.z) / d.z).max(0.0);
        let t_board = -o.z / d.z;
        let (o2, d2) = (o.truncate(), d.truncate());
        let a = d2.length_squared();
        candidates.clear();
        let (mut t_lo, mut t_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (k, s) in self.shapes.iter().enumerate() {
            let f = o2 - s.centre;
            let c = f.length_squared() - s.bound * s.bound;
            let (t0, t1) = if a < 1e-18 {
                if c >= 0.0 {
                    continue;
                }
                (t_top, t_board)
            } else {
                let b = f.dot(d2);
                let disc = b * b - a * c;
                if disc <= 0.0 {
                    continue;
                }
                let sq = disc.sqrt();
                ((-b - sq) / a, (-b + sq) / a)
            };
            if t1 < t_top || t0 > t_board {
                continue;
            }
            candidates.push(k);
            t_lo = t_lo.min(t0.max(t_top));
            t_hi = t_hi.max(t1.min(t_board));
        }
        let height = |t: f64| -> (f64, f64) {
            let p = o + d * t;
            let xy = p.truncate();
            let h = candidates
                .iter()
                .filter_map(|&k| self.shapes.get(k).and_then(|s| s.height(xy)))
                .fold(0.0, f64::max);
            (p.z, h)
        };
        let mut hit = None;
        if !candidates.is_empty() {
            let mut previous: Option<f64> = None;
            let mut t = t_lo;
            loop {
                let (z, h) = height(t);
                if z <= h {
                    hit = Some(match previous {
                        None => t,
                        Some(mut above) => {
                            let mut below = t;
                            for _ in 0..60 {
                                if below - above < 1e-12 {
                                    break;
                                }
                                let mid = 0.5 * (above + below);
                                let (z, h) = height(mid);
                                if z <= h {
                                    below = mid;
                                } else {
                                    above = mid;
                                }
                            }
                            below
                        }
                    });
                    break;
                }
                if t >= t_hi {
                    break;
                }
                previous = Some(t);
                t = (t + self.step).min(t_hi);
            }
        }
        let t = hit.unwrap_or(t_board);
        let p = o + d * t;
        (p.x.abs() <= self.half && p.y.abs() <= self.half).then_some(t)
    }
}

fn label(shapes: &[Shape], g: &GripperScale, xy: DVec2) -> HoldLabel {
    let (h, on) = surface(shapes, xy);
    match on.and_then(|k| shapes.get(k)) {
        Some(s) => match s.kind {
            HoldKind::Nub => HoldLabel::Nub,
            HoldKind::Mound => HoldLabel::Mound,
            _ if s.distance_to_top(xy) <= g.palm_radius => HoldLabel::Top,
            _ if h <= g.clearance() => HoldLabel::Foot,
            _ => HoldLabel::Flank,
        },
        None => {
            let near = shapes.iter().any(|s| {
                matches!(
                    s.kind,
                    HoldKind::Ovoid | HoldKind::Elongated | HoldKind::Bar
                ) && s.near_footprint(xy, g.clearance())
            });
            if near {
                HoldLabel::Foot
            } else {
                HoldLabel::Board
            }
        }
    }
}

/// Builds, senses and labels the hold scene `spec` describes.
///
/// # Errors
/// [`SceneError::InvalidParameter`], naming the field, for a value out of its domain (the
/// board's half extent in (0, 10] m, a tilt outside 0–90°, more than 16 holds or 32 nubs, a
/// camera distance outside (0, 100] m or one that does not see the whole board in front of it,
/// a camera more than 70° off the normal, a spacing not in (0, board_half_extent], noise outside
/// 0–0.05 m, a misregistration beyond ±0.05 m or ±5°) and when the features do not fit on the
/// board (`holds`, `nubs`, `mound`); [`SceneError::TooManyPoints`] when the cameras' pixels
/// would exceed [`MAX_SAMPLE_POINTS`] (checked before any ray is cast).
pub fn hold_scene(spec: &HoldSceneSpec) -> Result<HoldScene, SceneError> {
    validate(spec)?;
    let g = spec.gripper.scale();
    let mut rng = SplitMix64::new(spec.seed);
    let yaw = rng.uniform(0.0, std::f64::consts::TAU);
    let board_to_world =
        DMat3::from_rotation_z(yaw) * DMat3::from_rotation_x(spec.tilt_deg.to_radians());
    let shapes = layout(spec, &mut rng)?;
    let h_max = shapes.iter().map(|s| s.height).fold(0.0, f64::max) + 1e-6;
    let half = spec.board_half_extent;

    let mut views = vec![(
        Pinhole::new(&spec.camera, "camera", half, h_max, spec.spacing)?,
        spec.camera,
        None,
    )];
    if let Some(v) = &spec.second_view {
        views.push((
            Pinhole::new(&v.camera, "second_view.camera", half, h_max, spec.spacing)?,
            v.camera,
            Some(v),
        ));
    }
    let requested = views
        .iter()
        .fold(0u64, |n, (p, _, _)| n.saturating_add(p.pixels()));
    if requested > MAX_SAMPLE_POINTS {
        return Err(SceneError::TooManyPoints {
            requested,
            limit: MAX_SAMPLE_POINTS,
        });
    }

    let caster = Caster {
        shapes: &shapes,
        h_max,
        half,
        step: spec.spacing / 4.0,
    };
    let mut points = Vec::new();
    let mut labels = Vec::new();
    let mut first_view_points = 0;
    let mut candidates = Vec::new();
    for (view, (cam, camera, second)) in views.iter().enumerate() {
        let mut noise = SplitMix64::for_stream(spec.seed, 1 + view as u64);
        let misregistration = second.map(|v| {
            let axis = board_to_world * DVec3::X;
            (
                DMat3::from_axis_angle(axis, v.rotation_deg.to_radians()),
                v.shift,
            )
        });
        for j in 0..cam.ny {
            for i in 0..cam.nx {
                let d = cam.ray(i, j);
                let Some(t) = caster.cast(cam.position, d, &mut candidates) else {
                    continue;
                };
                let hit = cam.position + d * t;
                let depth = t * d.dot(cam.forward);
                let sigma = spec.noise * (depth / camera.distance).powi(2);
                let noisy = cam.position + d * t * (1.0 + sigma * noise.gaussian() / depth);
                let mut p = board_to_world * noisy;
                if let Some((rotation, shift)) = misregistration {
                    p = rotation * p + shift;
                }
                points.push(p);
                labels.push(label(&shapes, &g, hit.truncate()));
            }
        }
        if view == 0 {
            first_view_points = points.len();
        }
    }
    Ok(HoldScene {
        spec: *spec,
        points,
        labels,
        first_view_points,
        features: shapes.iter().map(|s| s.feature(board_to_world)).collect(),
        cameras: views
            .iter()
            .map(|(c, _, _)| board_to_world * c.position)
            .collect(),
        board_to_world,
        shapes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(gripper: HoldGripper, index: u64) -> HoldScene {
        hold_scene(&HoldSceneSpec::benchmark(gripper, index)).unwrap()
    }

    fn count(s: &HoldScene, label: HoldLabel) -> usize {
        s.labels.iter().filter(|l| **l == label).count()
    }

    #[test]
    fn benchmark_scenes_have_their_features_and_labels() {
        for gripper in HoldGripper::ALL {
            let g = gripper.scale();
            for index in 0..6 {
                let s = scene(gripper, index);
                let spec = s.spec;
                assert_eq!(s.points.len(), s.labels.len());
                let holds = s.features.iter().filter(|f| f.is_graspable()).count();
                assert_eq!(holds, spec.holds);
                let of = |k: HoldKind| s.features.iter().filter(|f| f.kind == k).count();
                assert_eq!(of(HoldKind::Nub), spec.nubs);
                assert_eq!(of(HoldKind::Mound), usize::from(spec.mound));
                assert_eq!(
                    s.first_view_points < s.points.len(),
                    spec.second_view.is_some()
                );
                for label in [
                    HoldLabel::Top,
                    HoldLabel::Flank,
                    HoldLabel::Foot,
                    HoldLabel::Board,
                ] {
                    assert!(count(&s, label) > 0, "{gripper:?} {index}: no {label:?}");
                }
                assert_eq!(count(&s, HoldLabel::Nub) > 0, spec.nubs > 0);
                assert_eq!(count(&s, HoldLabel::Mound) > 0, spec.mound);
                // Bounded: a 0.5 m (HubRobo) or 1 m (LIMBERO) board, at most two views.
                assert!(s.points.len() < 250_000, "{}", s.points.len());
                for f in &s.features {
                    if f.is_graspable() {
                        assert!(hold_fits_gripper(f, &g), "{gripper:?} {index}: {f:?}");
                    } else {
                        assert!(f.depth_across(g.open_radius) < 0.5 * g.spine_length);
                        assert!(!hold_fits_gripper(f, &g));
                    }
                }
            }
        }
    }

    #[test]
    fn hold_sizes_are_the_documented_ones() {
        for (gripper, across, tall) in [
            (HoldGripper::HubRobo, (0.056, 0.076), (0.025, 0.05)),
            (HoldGripper::Limbero, (0.12, 0.15), (0.035, 0.06)),
        ] {
            let g = gripper.scale();
            for index in 0..6 {
                for f in &scene(gripper, index).features {
                    match f.kind {
                        HoldKind::Nub => assert!(f.height < 0.4 * g.spine_length + 1e-12),
                        HoldKind::Mound => {
                            assert!(f.half_width > 2.4 * g.open_radius, "{f:?}");
                            assert!((0.008..=0.014).contains(&f.height));
                        }
                        _ => {
                            let w = 2.0 * f.half_width;
                            assert!(w >= across.0 && w <= across.1, "{gripper:?}: {f:?}");
                            assert!(f.height >= tall.0 && f.height <= tall.1, "{f:?}");
                            assert!(f.half_length >= f.half_width, "{f:?}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn scenes_are_deterministic_and_seeded() {
        let a = scene(HoldGripper::HubRobo, 1);
        assert_eq!(a, scene(HoldGripper::HubRobo, 1));
        let other = HoldSceneSpec {
            seed: a.spec.seed + 1,
            ..a.spec
        };
        assert_ne!(a.points, hold_scene(&other).unwrap().points);
    }

    #[test]
    fn tops_lie_at_the_holds_tops_and_nubs_on_nubs() {
        for gripper in HoldGripper::ALL {
            let g = gripper.scale();
            let s = scene(gripper, 0);
            let noise = 6.0 * s.spec.noise * 4.0;
            for (p, l) in s.points.iter().zip(&s.labels).take(s.first_view_points) {
                let q = s.to_board(*p);
                let near = |kinds: &[HoldKind], reach: f64| {
                    s.features.iter().any(|f| {
                        kinds.contains(&f.kind)
                            && (q.truncate() - f.top_board.truncate()).length() <= reach
                    })
                };
                match l {
                    HoldLabel::Top => {
                        // Within the palm radius along the board, a few mm below the top.
                        assert!(s.features.iter().any(|f| f.is_graspable()
                            && f.distance_to_top(*p) <= g.palm_radius + 0.4 * g.spine_length));
                        // Near the top's height: the palm's footprint on a hold.
                        assert!(q.z > 0.4 * g.spine_length, "{q}");
                    }
                    HoldLabel::Nub => assert!(near(&[HoldKind::Nub], 0.03)),
                    HoldLabel::Board => assert!(q.z.abs() < noise, "{q}"),
                    _ => {}
                }
            }
        }
    }

    #[test]
    fn the_far_side_of_a_hold_is_occluded() {
        // One view, no noise: the holds' faces turned away from the camera get no points (their
        // far side is occluded), the faces turned toward it are covered.
        for gripper in HoldGripper::ALL {
            let spec = HoldSceneSpec {
                noise: 0.0,
                ..HoldSceneSpec::benchmark(gripper, 0)
            };
            let s = hold_scene(&spec).unwrap();
            let camera = s.to_board(s.cameras[0]);
            let board: Vec<DVec3> = s.points.iter().map(|p| s.to_board(*p)).collect();
            let nearest = |q: DVec3| {
                board
                    .iter()
                    .map(|p| (*p - q).length())
                    .fold(f64::INFINITY, f64::min)
            };
            let (mut hidden, mut seen) = (0, 0);
            for f in s.features.iter().filter(|f| f.is_graspable()) {
                let c = f.top_board.truncate();
                let step = 0.002;
                let n = (f.half_length / step).ceil() as i64;
                for i in -n..=n {
                    for j in -n..=n {
                        let xy = c + DVec2::new(i as f64, j as f64) * step;
                        let h = s.surface_height(xy);
                        if h < 0.004 {
                            continue;
                        }
                        let e = 1e-5;
                        let gx = (s.surface_height(xy + DVec2::X * e) - h) / e;
                        let gy = (s.surface_height(xy + DVec2::Y * e) - h) / e;
                        let normal = DVec3::new(-gx, -gy, 1.0).normalize();
                        let q = xy.extend(h);
                        let facing = normal.dot((camera - q).normalize());
                        if facing < -0.3 {
                            hidden += 1;
                            assert!(nearest(q) > 0.001, "{gripper:?}: {q} seen, {f:?}");
                        } else if facing > 0.3 {
                            seen += 1;
                            assert!(nearest(q) < 2.0 * spec.spacing, "{gripper:?}: {q}");
                        }
                    }
                }
            }
            // (A hold nearly under the camera shows every face.)
            assert!(hidden > 20 && seen > 1000, "{gripper:?}: {hidden} {seen}");
        }
    }

    #[test]
    fn noise_moves_points_along_the_ray_by_a_few_sigma() {
        let spec = HoldSceneSpec::benchmark(HoldGripper::Limbero, 3);
        let noisy = hold_scene(&spec).unwrap();
        let clean = hold_scene(&HoldSceneSpec { noise: 0.0, ..spec }).unwrap();
        assert_eq!(noisy.labels, clean.labels);
        // σ grows with the square of the depth: the board's far corner is at most ~1.5 × the
        // distance away.
        let bound = 6.0 * spec.noise * 1.5f64.powi(2);
        let mut sum = 0.0;
        for (a, b) in noisy
            .points
            .iter()
            .zip(&clean.points)
            .take(noisy.first_view_points)
        {
            let d = (*a - *b).length();
            assert!(d <= bound, "{d}");
            sum += d * d;
        }
        let rms = (sum / noisy.first_view_points as f64).sqrt();
        assert!(
            rms > 0.7 * spec.noise && rms < 1.6 * spec.noise,
            "rms {rms}"
        );
    }

    #[test]
    fn the_second_view_is_misregistered() {
        let spec = HoldSceneSpec::benchmark(HoldGripper::HubRobo, 1);
        let view = spec.second_view.unwrap();
        let clean = |v: SecondView| {
            hold_scene(&HoldSceneSpec {
                noise: 0.0,
                second_view: Some(v),
                ..spec
            })
            .unwrap()
        };
        let registered = clean(SecondView {
            shift: DVec3::ZERO,
            rotation_deg: 0.0,
            ..view
        });
        let shifted = clean(view);
        let n = registered.first_view_points;
        assert_eq!(registered.points[..n], shifted.points[..n]);
        // Every second-view point moved by the shift plus the rotation about the board's x axis.
        let limit = view.shift.length() + view.rotation_deg.to_radians().abs() * 0.3 * 1.5;
        for (a, b) in registered.points[n..].iter().zip(&shifted.points[n..]) {
            let d = (*a - *b).length();
            assert!(d > 0.0 && d <= limit, "{d}");
        }
    }

    #[test]
    fn invalid_specs_are_named() {
        let base = HoldSceneSpec::benchmark(HoldGripper::HubRobo, 0);
        let name = |spec: HoldSceneSpec| match hold_scene(&spec) {
            Err(SceneError::InvalidParameter { name, .. }) => name,
            other => panic!("expected InvalidParameter, got {other:?}"),
        };
        assert_eq!(
            name(HoldSceneSpec {
                tilt_deg: 95.0,
                ..base
            }),
            "tilt_deg"
        );
        assert_eq!(
            name(HoldSceneSpec {
                spacing: f64::NAN,
                ..base
            }),
            "spacing"
        );
        assert_eq!(
            name(HoldSceneSpec {
                noise: -1e-3,
                ..base
            }),
            "noise"
        );
        assert_eq!(name(HoldSceneSpec { holds: 17, ..base }), "holds");
        assert_eq!(
            name(HoldSceneSpec {
                board_half_extent: 0.12,
                holds: 6,
                mound: false,
                ..base
            }),
            "holds"
        );
        assert_eq!(
            name(HoldSceneSpec {
                camera: HoldCamera {
                    off_normal_deg: 80.0,
                    ..base.camera
                },
                ..base
            }),
            "camera.off_normal_deg"
        );
        // Too close: the board's corners are not in front of the camera.
        assert_eq!(
            name(HoldSceneSpec {
                camera: HoldCamera {
                    distance: 0.2,
                    off_normal_deg: 60.0,
                    ..base.camera
                },
                ..base
            }),
            "camera.distance"
        );
        assert_eq!(
            name(HoldSceneSpec {
                second_view: Some(SecondView {
                    camera: base.camera,
                    shift: DVec3::new(0.0, 0.1, 0.0),
                    rotation_deg: 0.0,
                }),
                ..base
            }),
            "second_view.shift.y"
        );
        let e = hold_scene(&HoldSceneSpec {
            spacing: 2e-5,
            ..base
        })
        .unwrap_err();
        assert!(matches!(e, SceneError::TooManyPoints { .. }), "{e}");
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(12))]

        /// Without noise and misregistration every point lies on the board-frame surface: at or
        /// below it, with the ray 1 nm back toward the camera above it; labels match points.
        #[test]
        fn noiseless_points_lie_on_the_surface(
            seed in proptest::prelude::any::<u64>(),
            limbero in proptest::prelude::any::<bool>(),
            tilt in 0.0f64..=90.0,
            off in 0.0f64..=45.0,
            azimuth in 0.0f64..360.0,
        ) {
            let gripper = if limbero { HoldGripper::Limbero } else { HoldGripper::HubRobo };
            let base = HoldSceneSpec::benchmark(gripper, 0);
            let spec = HoldSceneSpec {
                seed,
                tilt_deg: tilt,
                board_half_extent: base.board_half_extent * 0.6,
                holds: 2,
                nubs: 2,
                mound: false,
                camera: HoldCamera { off_normal_deg: off, azimuth_deg: azimuth, ..base.camera },
                spacing: base.spacing * 2.0,
                noise: 0.0,
                second_view: None,
                ..base
            };
            // A draw whose holds do not fit on the smaller board is no case (the placement's
            // own error, tested in `invalid_specs_are_named`); any other error fails.
            let s = match hold_scene(&spec) {
                Err(SceneError::InvalidParameter { name, .. }) if name == "holds" => {
                    return Err(proptest::test_runner::TestCaseError::reject("holds do not fit"));
                }
                other => other.unwrap(),
            };
            proptest::prop_assert_eq!(s.points.len(), s.labels.len());
            proptest::prop_assert!(!s.points.is_empty());
            let camera = s.to_board(s.cameras[0]);
            for p in &s.points {
                let q = s.to_board(*p);
                proptest::prop_assert!(q.x.abs() <= spec.board_half_extent + 1e-9);
                proptest::prop_assert!(q.z <= s.surface_height(q.truncate()) + 1e-9, "{}", q);
                let back = q + (camera - q).normalize() * 1e-9;
                proptest::prop_assert!(
                    back.z > s.surface_height(back.truncate()) - 1e-12,
                    "{}", q
                );
            }
        }
    }
}
