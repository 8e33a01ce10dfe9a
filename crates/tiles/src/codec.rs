//! The two files a distributed runner exchanges: a [`TileJob`] (what every worker needs to run
//! any tile of one map) and a tile result ([`encode_result`] / [`decode_result`]).
//!
//! Both are little-endian binary with a magic, a length and a [`Digest`] over the content, so
//! a truncated or foreign file is refused, never half-read: every count is checked against the
//! bytes left before anything is allocated (the files are written by gtd, but read as hostile
//! input all the same). Floats are stored as their bits, so a result read back is the result
//! computed, bit for bit.

use glam::{DMat3, DVec3};
use gtd_pipeline::tiles::{TilePivot, TilePoint};
use gtd_pipeline::{
    AxisRule, Config, FrameDiagnostics, GraspFit, GraspPose, GraspScore, MapContext,
    OrientationRule, PivotScore, Plane, PointCurvature, StageTime, SurfaceClass, TerrainFrame,
    Tile, TileResult,
};

use crate::TilesError;

/// A 128-bit content digest: two 64-bit multiply-rotate lanes over 8-byte words, finished with
/// the SplitMix64 mixer and the length. It identifies inputs and results and catches torn or
/// corrupted files; it is not a cryptographic hash (the files are the runner's own).
#[derive(Debug, Clone)]
pub struct Digest {
    a: u64,
    b: u64,
    len: u64,
    tail: Vec<u8>,
}

impl Default for Digest {
    fn default() -> Self {
        Self::new()
    }
}

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Digest {
    /// An empty digest.
    pub fn new() -> Self {
        Self {
            a: 0x243F_6A88_85A3_08D3,
            b: 0x1319_8A2E_0370_7344,
            len: 0,
            tail: Vec::with_capacity(8),
        }
    }

    fn word(&mut self, w: u64) {
        self.a = (self.a ^ w)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .rotate_left(31);
        self.b = self
            .b
            .wrapping_add(w)
            .wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
            .rotate_left(29);
    }

    /// Adds bytes.
    pub fn update(&mut self, mut bytes: &[u8]) {
        self.len += bytes.len() as u64;
        if !self.tail.is_empty() {
            let need = 8 - self.tail.len();
            let take = need.min(bytes.len());
            self.tail.extend_from_slice(&bytes[..take]);
            bytes = &bytes[take..];
            if self.tail.len() < 8 {
                return;
            }
            let mut w = [0u8; 8];
            w.copy_from_slice(&self.tail);
            self.tail.clear();
            self.word(u64::from_le_bytes(w));
        }
        let mut words = bytes.chunks_exact(8);
        for c in &mut words {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            self.word(u64::from_le_bytes(w));
        }
        self.tail.extend_from_slice(words.remainder());
    }

    /// Adds points by their coordinates' bits.
    pub fn update_points(&mut self, points: &[DVec3]) {
        for p in points {
            for v in p.to_array() {
                self.update(&v.to_bits().to_le_bytes());
            }
        }
    }

    /// The 16 digest bytes.
    pub fn finish(&self) -> [u8; 16] {
        let mut d = self.clone();
        if !d.tail.is_empty() {
            let mut w = [0u8; 8];
            w[..d.tail.len()].copy_from_slice(&d.tail);
            d.word(u64::from_le_bytes(w) ^ 0x80);
        }
        let a = mix(d.a ^ d.len);
        let b = mix(d.b ^ a.rotate_left(17) ^ d.len.wrapping_mul(3));
        let mut out = [0u8; 16];
        out[..8].copy_from_slice(&a.to_le_bytes());
        out[8..].copy_from_slice(&b.to_le_bytes());
        out
    }

    /// The digest of `bytes`.
    pub fn of(bytes: &[u8]) -> [u8; 16] {
        let mut d = Self::new();
        d.update(bytes);
        d.finish()
    }
}

/// Lower-case hex of digest bytes (for file names and messages).
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[derive(Default)]
struct Writer(Vec<u8>);

impl Writer {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn usize(&mut self, v: usize) {
        self.u64(v as u64);
    }
    fn i64(&mut self, v: i64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn vec3(&mut self, v: DVec3) {
        for c in v.to_array() {
            self.f64(c);
        }
    }
    fn bytes(&mut self, b: &[u8]) {
        self.usize(b.len());
        self.0.extend_from_slice(b);
    }
}

struct Reader<'a> {
    rest: &'a [u8],
    what: &'static str,
}

impl<'a> Reader<'a> {
    fn corrupt(&self, why: impl Into<String>) -> TilesError {
        TilesError::Corrupt {
            what: self.what,
            why: why.into(),
        }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], TilesError> {
        if n > self.rest.len() {
            return Err(self.corrupt(format!(
                "truncated: {n} bytes needed, {} left",
                self.rest.len()
            )));
        }
        let (head, tail) = self.rest.split_at(n);
        self.rest = tail;
        Ok(head)
    }
    fn array<const N: usize>(&mut self) -> Result<[u8; N], TilesError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }
    fn u8(&mut self) -> Result<u8, TilesError> {
        Ok(self.array::<1>()?[0])
    }
    fn flag(&mut self) -> Result<bool, TilesError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(self.corrupt(format!("flag byte {v}"))),
        }
    }
    fn u32(&mut self) -> Result<u32, TilesError> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    fn u64(&mut self) -> Result<u64, TilesError> {
        Ok(u64::from_le_bytes(self.array()?))
    }
    fn usize(&mut self) -> Result<usize, TilesError> {
        let v = self.u64()?;
        usize::try_from(v).map_err(|_| self.corrupt(format!("count {v} too large")))
    }
    fn i64(&mut self) -> Result<i64, TilesError> {
        Ok(i64::from_le_bytes(self.array()?))
    }
    fn f64(&mut self) -> Result<f64, TilesError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn vec3(&mut self) -> Result<DVec3, TilesError> {
        Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    /// A count of records of at least `min_size` bytes each, checked against the bytes left.
    fn count(&mut self, min_size: usize) -> Result<usize, TilesError> {
        let n = self.usize()?;
        if n.saturating_mul(min_size) > self.rest.len() {
            return Err(self.corrupt(format!(
                "{n} records of ≥ {min_size} bytes declared, {} bytes left",
                self.rest.len()
            )));
        }
        Ok(n)
    }
    fn bytes(&mut self) -> Result<&'a [u8], TilesError> {
        let n = self.count(1)?;
        self.take(n)
    }
    fn end(&self) -> Result<(), TilesError> {
        if self.rest.is_empty() {
            Ok(())
        } else {
            Err(self.corrupt(format!("{} trailing bytes", self.rest.len())))
        }
    }
}

/// Wraps `payload` as `magic ‖ length ‖ payload ‖ digest(magic ‖ length ‖ payload)`.
fn seal(magic: &[u8; 8], payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 32);
    out.extend_from_slice(magic);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    let d = Digest::of(&out);
    out.extend_from_slice(&d);
    out
}

/// The payload of a sealed file, after checking magic, length and digest.
fn unseal<'a>(
    magic: &[u8; 8],
    bytes: &'a [u8],
    what: &'static str,
) -> Result<&'a [u8], TilesError> {
    let corrupt = |why: String| TilesError::Corrupt { what, why };
    if bytes.len() < 32 || &bytes[..8] != magic {
        return Err(corrupt(format!(
            "not a gtd {what} file ({} bytes, magic {:?})",
            bytes.len(),
            &bytes[..bytes.len().min(8)]
        )));
    }
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[8..16]);
    let len = u64::from_le_bytes(len);
    if len != (bytes.len() - 32) as u64 {
        return Err(corrupt(format!(
            "length field {len}, but {} payload bytes",
            bytes.len() - 32
        )));
    }
    let (body, digest) = bytes.split_at(bytes.len() - 16);
    if Digest::of(body) != digest {
        return Err(corrupt("digest mismatch (torn or corrupted file)".into()));
    }
    Ok(&body[16..])
}

const JOB_MAGIC: &[u8; 8] = b"GTDJOB\x00\x01";
const RESULT_MAGIC: &[u8; 8] = b"GTDTILE\x01";

/// What a worker needs to run any tile of one map: the effective config, the map's frame and
/// lattice, the tile side and halo, and the digest of the input's points (so a result computed
/// from other points or another config is never reused).
///
/// The frame diagnostics stay with the client (they only enter the report, written after
/// stitching): a worker's [`TileJob::context`] carries placeholder diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct TileJob {
    /// The effective config.
    pub config: Config,
    /// The map's terrain frame.
    pub frame: TerrainFrame,
    /// Lattice anchor (terrain frame).
    pub anchor: DVec3,
    /// Voxel size of the lattice \[m\].
    pub voxel_size: f64,
    /// The map's lattice extent, lowest index per axis.
    pub lo: [i64; 3],
    /// The map's lattice extent, highest index per axis.
    pub hi: [i64; 3],
    /// Tile side \[m\] as given to [`gtd_pipeline::TilePlan::new`].
    pub tile: f64,
    /// Halo \[m\] as given to [`gtd_pipeline::TilePlan::new`].
    pub halo: f64,
    /// Digest of the input's points, in file order.
    pub input_digest: [u8; 16],
}

impl TileJob {
    /// The job of a map context.
    pub fn new(
        config: Config,
        ctx: &MapContext,
        tile: f64,
        halo: f64,
        input_digest: [u8; 16],
    ) -> Self {
        Self {
            config,
            frame: ctx.frame,
            anchor: ctx.anchor,
            voxel_size: ctx.voxel_size,
            lo: ctx.lo,
            hi: ctx.hi,
            tile,
            halo,
            input_digest,
        }
    }

    /// The map context a worker runs tiles in: frame and lattice as the client's, point counts
    /// zero and placeholder diagnostics (neither enters a tile's result).
    pub fn context(&self) -> MapContext {
        MapContext {
            frame: self.frame,
            frame_diagnostics: FrameDiagnostics {
                plane: Plane {
                    centroid: self.frame.origin,
                    normal: self.frame.rotation.z_axis,
                    eigenvalues: [0.0; 3],
                },
                orientation_rule: OrientationRule::UpHint,
                axis_rule: AxisRule::InputAxisProjection,
                rms_distance: 0.0,
                tilt_from_input_z_rad: 0.0,
                fraction_beyond_viewpoint: 0.0,
                kind: None,
                kind_reason: "frame given by the tile job",
                weak_evidence: false,
                evidence: None,
                skewness: None,
                envelope: None,
            },
            anchor: self.anchor,
            voxel_size: self.voxel_size,
            lo: self.lo,
            hi: self.hi,
            input_points: 0,
            dropped_non_finite: 0,
        }
    }

    /// The job as bytes (sealed: magic, length, digest).
    ///
    /// # Errors
    /// [`TilesError::Config`] when the config does not serialize (it always does for a
    /// config that validated).
    pub fn encode(&self) -> Result<Vec<u8>, TilesError> {
        let toml = toml::to_string(&self.config).map_err(|e| TilesError::Config(e.to_string()))?;
        let mut w = Writer::default();
        w.bytes(toml.as_bytes());
        w.vec3(self.frame.origin);
        for c in [
            self.frame.rotation.x_axis,
            self.frame.rotation.y_axis,
            self.frame.rotation.z_axis,
        ] {
            w.vec3(c);
        }
        w.vec3(self.anchor);
        w.f64(self.voxel_size);
        for v in self.lo.iter().chain(&self.hi) {
            w.i64(*v);
        }
        w.f64(self.tile);
        w.f64(self.halo);
        w.0.extend_from_slice(&self.input_digest);
        Ok(seal(JOB_MAGIC, &w.0))
    }

    /// A job from [`TileJob::encode`]'s bytes.
    ///
    /// # Errors
    /// [`TilesError::Corrupt`] for anything but a complete job file, [`TilesError::Config`]
    /// for a config that does not parse.
    pub fn decode(bytes: &[u8]) -> Result<Self, TilesError> {
        let mut r = Reader {
            rest: unseal(JOB_MAGIC, bytes, "tile job")?,
            what: "tile job",
        };
        let toml = std::str::from_utf8(r.bytes()?).map_err(|e| r.corrupt(e.to_string()))?;
        let config: Config = toml::from_str(toml).map_err(|e| TilesError::Config(e.to_string()))?;
        let origin = r.vec3()?;
        let rotation = DMat3::from_cols(r.vec3()?, r.vec3()?, r.vec3()?);
        let anchor = r.vec3()?;
        let voxel_size = r.f64()?;
        let lo = [r.i64()?, r.i64()?, r.i64()?];
        let hi = [r.i64()?, r.i64()?, r.i64()?];
        let tile = r.f64()?;
        let halo = r.f64()?;
        let input_digest = r.array::<16>()?;
        r.end()?;
        Ok(Self {
            config,
            frame: TerrainFrame { origin, rotation },
            anchor,
            voxel_size,
            lo,
            hi,
            tile,
            halo,
            input_digest,
        })
    }

    /// The key of one tile's result: digest of the encoded job and the tile. A result file
    /// holding another key belongs to another job (or tile) and is not reused.
    ///
    /// # Errors
    /// Those of [`TileJob::encode`].
    pub fn tile_key(&self, tile: Tile) -> Result<[u8; 16], TilesError> {
        let mut d = Digest::new();
        d.update(&self.encode()?);
        d.update(&tile.ix.to_le_bytes());
        d.update(&tile.iy.to_le_bytes());
        Ok(d.finish())
    }
}

/// Stage names a tile's timings may carry (the pipeline's `&'static str` names).
const STAGES: [&str; 14] = [
    "filter",
    "downsample",
    "voxelize",
    "matching",
    "ground",
    "grasp",
    "curvature",
    "targets",
    "flags",
    "plane",
    "envelope",
    "interpolate",
    "frame",
    "stitch",
];

fn class_code(c: SurfaceClass) -> u8 {
    match c {
        SurfaceClass::ConvexPeak => 0,
        SurfaceClass::NotPeak => 1,
        SurfaceClass::Unclassified => 2,
    }
}

/// Encodes one tile's outcome (`None`: the tile's box held no point) under `key`
/// ([`TileJob::tile_key`]).
pub fn encode_result(key: [u8; 16], result: Option<&TileResult>, tile: Tile) -> Vec<u8> {
    let mut w = Writer::default();
    w.0.extend_from_slice(&key);
    w.i64(tile.ix);
    w.i64(tile.iy);
    match result {
        None => w.u8(0),
        Some(r) => {
            w.u8(1);
            w.usize(r.read_points);
            w.usize(r.pivots.len());
            for p in &r.pivots {
                for v in p.lattice {
                    w.i64(v);
                }
                for v in p.score.index {
                    w.usize(v);
                }
                w.f64(p.score.graspability);
                w.f64(p.score.g_raw);
                w.u32(p.score.ssv);
                w.u32(p.score.gsv);
                w.u8(u8::from(p.ground));
                w.u8(u8::from(p.interpolated));
                w.u8(u8::from(p.combined));
                match &p.grasp {
                    None => w.u8(0),
                    Some(g) => {
                        w.u8(1);
                        w.f64(g.graspability);
                        match &g.pose {
                            None => w.u8(0),
                            Some(pose) => {
                                w.u8(1);
                                for v in [pose.position, pose.approach, pose.x_axis, pose.y_axis] {
                                    w.vec3(v);
                                }
                            }
                        }
                        let f = &g.fit;
                        for v in [
                            f.free,
                            f.wrap,
                            f.contact,
                            f.clearance,
                            f.min_drop,
                            f.min_contact_slope_deg,
                            f.mean_contact_depth,
                        ] {
                            w.f64(v);
                        }
                        w.usize(f.sectors_seen);
                        w.usize(f.neighbours);
                        w.f64(f.plane_rms);
                    }
                }
            }
            w.usize(r.measured.len());
            for p in &r.measured {
                w.vec3(*p);
            }
            w.usize(r.surface.len());
            for p in &r.surface {
                w.vec3(p.terrain);
                w.vec3(p.curvature.normal);
                w.f64(p.curvature.k1);
                w.f64(p.curvature.k2);
                w.u8(class_code(p.curvature.class));
                w.u32(p.curvature.neighbors);
            }
            w.usize(r.timings.len());
            for t in &r.timings {
                w.bytes(t.stage.as_bytes());
                w.f64(t.ms);
            }
        }
    }
    seal(RESULT_MAGIC, &w.0)
}

/// Decodes a tile result written by [`encode_result`], requiring `key` and `tile`.
///
/// # Errors
/// [`TilesError::Corrupt`] for a truncated, torn or foreign file, [`TilesError::StaleResult`]
/// for a complete result of another job or tile.
pub fn decode_result(
    bytes: &[u8],
    key: [u8; 16],
    tile: Tile,
) -> Result<Option<TileResult>, TilesError> {
    const WHAT: &str = "tile result";
    let mut r = Reader {
        rest: unseal(RESULT_MAGIC, bytes, WHAT)?,
        what: WHAT,
    };
    let found = r.array::<16>()?;
    let (ix, iy) = (r.i64()?, r.i64()?);
    if found != key || (ix, iy) != (tile.ix, tile.iy) {
        return Err(TilesError::StaleResult {
            tile: (tile.ix, tile.iy),
        });
    }
    if !r.flag()? {
        r.end()?;
        return Ok(None);
    }
    let read_points = r.usize()?;
    // Smallest pivot record: lattice 24 + index 24 + 2 f64 + 2 u32 + 3 flags + grasp flag.
    let n = r.count(24 + 24 + 16 + 8 + 3 + 1)?;
    let mut pivots = Vec::with_capacity(n);
    for _ in 0..n {
        let lattice = [r.i64()?, r.i64()?, r.i64()?];
        let index = [r.usize()?, r.usize()?, r.usize()?];
        let score = PivotScore {
            index,
            graspability: r.f64()?,
            g_raw: r.f64()?,
            ssv: r.u32()?,
            gsv: r.u32()?,
        };
        let (ground, interpolated, combined) = (r.flag()?, r.flag()?, r.flag()?);
        let grasp = if r.flag()? {
            let graspability = r.f64()?;
            let pose = if r.flag()? {
                Some(GraspPose {
                    position: r.vec3()?,
                    approach: r.vec3()?,
                    x_axis: r.vec3()?,
                    y_axis: r.vec3()?,
                })
            } else {
                None
            };
            let fit = GraspFit {
                free: r.f64()?,
                wrap: r.f64()?,
                contact: r.f64()?,
                clearance: r.f64()?,
                min_drop: r.f64()?,
                min_contact_slope_deg: r.f64()?,
                mean_contact_depth: r.f64()?,
                sectors_seen: r.usize()?,
                neighbours: r.usize()?,
                plane_rms: r.f64()?,
            };
            Some(GraspScore {
                graspability,
                pose,
                fit,
            })
        } else {
            None
        };
        pivots.push(TilePivot {
            lattice,
            score,
            grasp,
            ground,
            interpolated,
            combined,
        });
    }
    let n = r.count(24)?;
    let mut measured = Vec::with_capacity(n);
    for _ in 0..n {
        measured.push(r.vec3()?);
    }
    let n = r.count(24 + 24 + 16 + 1 + 4)?;
    let mut surface = Vec::with_capacity(n);
    for _ in 0..n {
        let terrain = r.vec3()?;
        let normal = r.vec3()?;
        let (k1, k2) = (r.f64()?, r.f64()?);
        let class = match r.u8()? {
            0 => SurfaceClass::ConvexPeak,
            1 => SurfaceClass::NotPeak,
            2 => SurfaceClass::Unclassified,
            v => return Err(r.corrupt(format!("surface class {v}"))),
        };
        let neighbors = r.u32()?;
        surface.push(TilePoint {
            terrain,
            curvature: PointCurvature {
                normal,
                k1,
                k2,
                class,
                neighbors,
            },
        });
    }
    let n = r.count(8 + 8)?;
    let mut timings = Vec::with_capacity(n);
    for _ in 0..n {
        let name = r.bytes()?;
        let stage = STAGES
            .iter()
            .copied()
            .find(|s| s.as_bytes() == name)
            .ok_or_else(|| {
                r.corrupt(format!(
                    "unknown stage `{}` in the timings",
                    String::from_utf8_lossy(name)
                ))
            })?;
        timings.push(StageTime {
            stage,
            ms: r.f64()?,
        });
    }
    r.end()?;
    Ok(Some(TileResult {
        tile,
        read_points,
        pivots,
        measured,
        surface,
        timings,
    }))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    fn sample_result(seed: u64, pivots: usize, points: usize) -> TileResult {
        let mut rng = gtd_test_support::SplitMix64::new(seed);
        let mut v3 = || DVec3::new(rng.uniform(), rng.uniform() - 0.5, rng.uniform() * 3.0);
        let pivots = (0..pivots)
            .map(|i| TilePivot {
                lattice: [i as i64, -(i as i64), 7],
                score: PivotScore {
                    index: [i, i + 1, 2],
                    graspability: v3().x,
                    g_raw: v3().y,
                    ssv: i as u32 * 3,
                    gsv: i as u32,
                },
                grasp: (i % 3 != 0).then(|| GraspScore {
                    graspability: v3().z,
                    pose: (i % 2 == 0).then(|| GraspPose {
                        position: v3(),
                        approach: v3(),
                        x_axis: v3(),
                        y_axis: v3(),
                    }),
                    fit: GraspFit {
                        free: v3().x,
                        wrap: v3().y,
                        contact: f64::NAN,
                        clearance: -0.0,
                        min_drop: f64::INFINITY,
                        min_contact_slope_deg: v3().z,
                        mean_contact_depth: 1e-300,
                        sectors_seen: i,
                        neighbours: i * 11,
                        plane_rms: v3().x,
                    },
                }),
                ground: i % 2 == 1,
                interpolated: false,
                combined: i % 5 == 0,
            })
            .collect();
        let measured = (0..points).map(|_| v3()).collect();
        let surface = (0..points)
            .map(|i| TilePoint {
                terrain: v3(),
                curvature: if i % 4 == 0 {
                    gtd_pipeline::NOT_EVALUATED
                } else {
                    PointCurvature {
                        normal: v3(),
                        k1: v3().x,
                        k2: v3().y,
                        class: [SurfaceClass::ConvexPeak, SurfaceClass::NotPeak][i % 2],
                        neighbors: i as u32,
                    }
                },
            })
            .collect();
        TileResult {
            tile: Tile { ix: 2, iy: 3 },
            read_points: points * 9,
            pivots,
            measured,
            surface,
            timings: vec![
                StageTime {
                    stage: "matching",
                    ms: 1.5,
                },
                StageTime {
                    stage: "grasp",
                    ms: 0.25,
                },
            ],
        }
    }

    const TILE: Tile = Tile { ix: 2, iy: 3 };

    #[test]
    fn a_job_round_trips_for_every_preset() {
        for name in gtd_pipeline::PRESET_NAMES {
            let config = gtd_pipeline::preset(name).unwrap();
            let job = TileJob {
                config,
                frame: TerrainFrame {
                    origin: DVec3::new(1.0 / 3.0, -2.5, 1e-9),
                    rotation: DMat3::from_rotation_z(0.3),
                },
                anchor: DVec3::new(-0.1, 0.2, -0.3),
                voxel_size: 0.01,
                lo: [0, 0, 0],
                hi: [400, 300, 50],
                tile: 2.5,
                halo: 1.13,
                input_digest: [7; 16],
            };
            let bytes = job.encode().unwrap();
            assert_eq!(TileJob::decode(&bytes).unwrap(), job, "{name}");
            // Any other tile, halo or input has another key.
            let mut other = job.clone();
            other.input_digest[0] = 8;
            assert_ne!(other.tile_key(TILE).unwrap(), job.tile_key(TILE).unwrap());
            assert_ne!(
                job.tile_key(Tile { ix: 3, iy: 2 }).unwrap(),
                job.tile_key(TILE).unwrap()
            );
        }
    }

    #[test]
    fn a_result_of_another_key_or_tile_is_stale() {
        let r = sample_result(1, 4, 5);
        let bytes = encode_result([1; 16], Some(&r), TILE);
        assert!(matches!(
            decode_result(&bytes, [2; 16], TILE),
            Err(TilesError::StaleResult { tile: (2, 3) })
        ));
        assert!(matches!(
            decode_result(&bytes, [1; 16], Tile { ix: 0, iy: 0 }),
            Err(TilesError::StaleResult { .. })
        ));
        let empty = encode_result([1; 16], None, TILE);
        assert_eq!(decode_result(&empty, [1; 16], TILE).unwrap(), None);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn results_round_trip_bit_for_bit(seed in any::<u64>(), pivots in 0usize..40, points in 0usize..40) {
            let r = sample_result(seed, pivots, points);
            let bytes = encode_result([9; 16], Some(&r), TILE);
            let back = decode_result(&bytes, [9; 16], TILE).unwrap().unwrap();
            prop_assert_eq!(encode_result([9; 16], Some(&back), TILE), bytes);
            prop_assert_eq!(back.pivots.len(), pivots);
            prop_assert_eq!(back.surface.len(), points);
        }

        #[test]
        fn a_truncated_or_flipped_file_is_refused(seed in any::<u64>(), cut in any::<prop::sample::Index>(), bit in 0u8..8) {
            let r = sample_result(seed, 6, 6);
            let bytes = encode_result([3; 16], Some(&r), TILE);
            let n = cut.index(bytes.len());
            prop_assert!(decode_result(&bytes[..n], [3; 16], TILE).is_err());
            let mut flipped = bytes.clone();
            flipped[n] ^= 1 << bit;
            prop_assert!(decode_result(&flipped, [3; 16], TILE).is_err());
        }

        #[test]
        fn the_digest_does_not_depend_on_how_the_bytes_are_split(bytes in prop::collection::vec(any::<u8>(), 0..200), cuts in prop::collection::vec(any::<prop::sample::Index>(), 0..5)) {
            let mut at: Vec<usize> = cuts.iter().map(|c| c.index(bytes.len() + 1)).collect();
            at.sort_unstable();
            let mut d = Digest::new();
            let mut from = 0;
            for &c in &at {
                d.update(&bytes[from..c]);
                from = c;
            }
            d.update(&bytes[from..]);
            prop_assert_eq!(d.finish(), Digest::of(&bytes));
            let mut longer = bytes.clone();
            longer.push(0);
            prop_assert_ne!(Digest::of(&longer), Digest::of(&bytes));
        }
    }
}
