//! Reading a map folder back into [`MapData`] (for `gtd render`, `gtd view`), typed: the
//! report through serde, the maps by their PLY properties. Every error names the file.

use std::path::Path;

use glam::DVec3;
use gtd_io::PlyTable;

use crate::maps::{MapData, MapRow, SurfaceKind, SurfaceRow, TargetsFile};
use crate::report::{MapFrame, Report};
use crate::ReportError;

fn corrupt(path: &Path, message: impl Into<String>) -> ReportError {
    ReportError::Corrupt {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, ReportError> {
    let text = gtd_io::read_regular_text(path).map_err(|source| ReportError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| corrupt(path, e.to_string()))
}

fn read_table(path: &Path) -> Result<PlyTable, ReportError> {
    let bytes = gtd_io::read_regular_file(path).map_err(|source| ReportError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    gtd_io::read_ply(&bytes).map_err(|source| ReportError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// Typed access to a table's columns, errors naming the file.
struct Columns<'a> {
    path: &'a Path,
    table: &'a PlyTable,
}

impl Columns<'_> {
    fn get(&self, name: &str) -> Result<Vec<f64>, ReportError> {
        self.table
            .column(name)
            .map(gtd_io::Column::to_f64_vec)
            .ok_or_else(|| corrupt(self.path, format!("no vertex property `{name}`")))
    }
    fn optional(&self, name: &str) -> Option<Vec<f64>> {
        self.table.column(name).map(gtd_io::Column::to_f64_vec)
    }
    /// Positions converted to both frames, with the file's `frame` comment deciding.
    fn positions(&self, report: &Report) -> Result<Vec<(DVec3, DVec3)>, ReportError> {
        let (x, y, z) = (self.get("x")?, self.get("y")?, self.get("z")?);
        let terrain_file = self
            .table
            .comments
            .iter()
            .any(|c| c.trim() == format!("frame {}", MapFrame::Terrain.name()));
        let frame = &report.terrain_frame;
        let mut out = Vec::with_capacity(x.len());
        for (i, ((x, y), z)) in x.iter().zip(&y).zip(&z).enumerate() {
            let p = DVec3::new(*x, *y, *z);
            if !p.is_finite() {
                return Err(corrupt(
                    self.path,
                    format!("vertex {i}: non-finite position"),
                ));
            }
            out.push(if terrain_file {
                (p, frame.to_input(p))
            } else {
                (frame.to_terrain(p), p)
            });
        }
        Ok(out)
    }
}

fn cell(v: f64, path: &Path, i: usize) -> Result<usize, ReportError> {
    if v >= 0.0 && v.fract() == 0.0 && v < usize::MAX as f64 {
        Ok(v as usize)
    } else {
        Err(corrupt(
            path,
            format!("vertex {i}: `{v}` is not a grid index"),
        ))
    }
}

/// Reads the map folder `dir` (`report.json`, `graspability_map.ply`, and `curvature_map.ply`,
/// `targets.json` when present). Reads only; see [`crate::OutputDir::lock`] for reading a
/// folder another run may be writing.
///
/// # Errors
/// [`ReportError::Read`] or [`ReportError::Corrupt`] naming the file.
pub fn load_map_dir(dir: &Path) -> Result<MapData, ReportError> {
    let report_path = dir.join("report.json");
    let report: Report = read_json(&report_path)?;

    let map_path = dir.join("graspability_map.ply");
    let table = read_table(&map_path)?;
    let cols = Columns {
        path: &map_path,
        table: &table,
    };
    let positions = cols.positions(&report)?;
    let gp = cols.get("graspability")?;
    let g_raw = cols.optional("g_raw");
    let ssv = cols.optional("ssv");
    let gsv = cols.optional("gsv");
    let ground = cols.get("ground")?;
    let interp = cols.optional("interp");
    let (ci, cj, ck) = (cols.get("i")?, cols.get("j")?, cols.get("k")?);
    let class = cols.optional("class");
    let mut voxels = Vec::with_capacity(positions.len());
    for (i, (terrain, input)) in positions.iter().enumerate() {
        let at = |v: &Option<Vec<f64>>| v.as_ref().and_then(|v| v.get(i)).copied();
        let index = [
            cell(ci.get(i).copied().unwrap_or(-1.0), &map_path, i)?,
            cell(cj.get(i).copied().unwrap_or(-1.0), &map_path, i)?,
            cell(ck.get(i).copied().unwrap_or(-1.0), &map_path, i)?,
        ];
        // The voxel centre from its index, computed as the grid does: bit-identical to the
        // run's terrain coordinates (recomputing them from input coordinates would round).
        let centre = DVec3::from_array(report.grid.origin_terrain)
            + (DVec3::new(index[0] as f64, index[1] as f64, index[2] as f64) + 0.5)
                * report.grid.voxel_size;
        let terrain = if (centre - *terrain).length() <= 1e-6 * (1.0 + terrain.length()) {
            centre
        } else {
            *terrain
        };
        voxels.push(MapRow {
            terrain,
            input: *input,
            graspability: gp.get(i).copied().unwrap_or(0.0),
            g_raw: at(&g_raw).unwrap_or(0.0),
            ssv: at(&ssv).unwrap_or(0.0) as u32,
            gsv: at(&gsv).unwrap_or(0.0) as u32,
            ground: ground.get(i).copied().unwrap_or(0.0) > 0.5,
            interp: at(&interp).unwrap_or(0.0) > 0.5,
            index,
            kind: SurfaceKind::from_code(at(&class).unwrap_or(0.0) as u8),
        });
    }

    let mut surface = Vec::new();
    let curv_path = dir.join("curvature_map.ply");
    if curv_path.is_file() {
        let table = read_table(&curv_path)?;
        let cols = Columns {
            path: &curv_path,
            table: &table,
        };
        let positions = cols.positions(&report)?;
        let class = cols.get("class")?;
        let (k1, k2) = (cols.optional("k1"), cols.optional("k2"));
        let (nx, ny, nz) = (cols.get("nx")?, cols.get("ny")?, cols.get("nz")?);
        let rotation = report.terrain_frame.rotation();
        let normals_terrain = !table.comments.iter().any(|c| c.trim() == "frame input");
        for (i, (terrain, input)) in positions.iter().enumerate() {
            let at = |v: &Option<Vec<f64>>| v.as_ref().and_then(|v| v.get(i)).copied();
            let n = DVec3::new(
                nx.get(i).copied().unwrap_or(f64::NAN),
                ny.get(i).copied().unwrap_or(f64::NAN),
                nz.get(i).copied().unwrap_or(f64::NAN),
            );
            surface.push(SurfaceRow {
                terrain: *terrain,
                input: *input,
                k1: at(&k1).unwrap_or(f64::NAN),
                k2: at(&k2).unwrap_or(f64::NAN),
                normal_terrain: if normals_terrain {
                    n
                } else {
                    rotation.transpose() * n
                },
                kind: SurfaceKind::from_code(class.get(i).copied().unwrap_or(0.0) as u8),
            });
        }
    }

    let targets_path = dir.join("targets.json");
    let targets = if targets_path.is_file() {
        read_json::<TargetsFile>(&targets_path)?.targets
    } else {
        Vec::new()
    };
    Ok(MapData {
        report,
        voxels,
        surface,
        targets,
        solid_cells: None,
    })
}
