//! The real-cloud part of `cargo xtask quality` (issue 27): each gripper on its own real terrain,
//! both methods, against the labelled holds in `fixtures/labels/` (made by
//! `fixtures/labels/label_holds.py`, procedure in `fixtures/labels/README.md`).
//!
//! Per cloud and method: holds found (a target *on* the hold: within the hold's radius of its top
//! across the terrain's up, and no lower than half its prominence below the top), target
//! precision (targets on some hold), and where the cloud has a top distance, tops found and
//! targets at a top (within that distance of a labelled top, 3-D).

use std::fmt::Write as _;
use std::path::Path;

use glam::DVec3;
use gtd_pipeline::{preset, Method, Pipeline};

/// One labelled real cloud.
pub struct RealCloud {
    /// File in `../shared/data`.
    pub file: &'static str,
    /// Gripper preset (its own settings: `Config::select_gripper`).
    pub gripper: &'static str,
    /// Labels in `fixtures/labels/`.
    pub labels: &'static str,
    /// Stem of its pictures in `docs/quality/` (`STEM-thesis.png`, `STEM-gtd.png`).
    pub picture: &'static str,
    /// Distance within which a target is at a labelled top; `None`: holds only.
    pub top_distance: Option<f64>,
    /// Whether the goals on targets at a top (≥ 0.9, ≥ [`GOAL_HUBROBO_TOPS`] tops) apply.
    pub top_goals: bool,
}

/// The clouds: HubRobo's bouldering holds, LIMBERO's test field, SCAR-E's artificial rocks.
pub const CLOUDS: [RealCloud; 3] = [
    RealCloud {
        file: "leaning_bouldering_holds.pcd",
        gripper: "hubrobo",
        labels: "leaning_bouldering_holds.csv",
        picture: "holds",
        top_distance: Some(0.02),
        top_goals: true,
    },
    RealCloud {
        file: "limbero_testfield_quarter.pcd",
        gripper: "limbero",
        labels: "limbero_testfield_quarter.csv",
        picture: "limbero",
        top_distance: Some(0.04),
        top_goals: false,
    },
    RealCloud {
        file: "artificial_rocks.pcd",
        gripper: "scar-e",
        labels: "artificial_rocks.csv",
        picture: "rocks",
        top_distance: None,
        top_goals: false,
    },
];

/// Goal: HubRobo's tops found on the leaning holds (issue 27).
pub const GOAL_HUBROBO_TOPS: usize = 9;
/// Goal: share of targets on a hold (and, with a top distance, at a top).
pub const GOAL_REAL_PRECISION: f64 = 0.9;

/// A labelled hold.
#[derive(Debug, Clone, Copy)]
pub struct Hold {
    /// Top, input frame.
    pub top: DVec3,
    /// The terrain's up, input frame.
    pub up: DVec3,
    /// Radius across `up` within which a target is on the hold.
    pub radius: f64,
    /// Height of the top above its surroundings.
    pub prominence: f64,
}

impl Hold {
    /// Whether `p` (input frame) lies on the hold.
    pub fn holds(&self, p: DVec3) -> bool {
        let d = p - self.top;
        let h = d.dot(self.up);
        (d - h * self.up).length() <= self.radius && h >= -0.5 * self.prominence
    }
}

/// Reads a label file (`hold,x,y,z,up_x,up_y,up_z,radius_m,prominence_m`).
pub fn read_labels(path: &Path) -> Result<Vec<Hold>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut holds = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let v: Vec<f64> = line
            .split(',')
            .map(|f| f.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{} line {}: {e}", path.display(), n + 1))?;
        let [_, x, y, z, ux, uy, uz, radius, prominence] = v[..] else {
            return Err(format!(
                "{} line {}: expected 9 fields",
                path.display(),
                n + 1
            ));
        };
        holds.push(Hold {
            top: DVec3::new(x, y, z),
            up: DVec3::new(ux, uy, uz).normalize(),
            radius,
            prominence,
        });
    }
    Ok(holds)
}

/// One method's figures on one cloud.
#[derive(Debug, Clone, Default)]
pub struct RealMetrics {
    /// Targets.
    pub targets: usize,
    /// Targets on a labelled hold.
    pub on_hold: usize,
    /// Labelled holds.
    pub holds: usize,
    /// Holds with a target on them.
    pub holds_found: usize,
    /// Targets within the top distance of a top (0 without one).
    pub at_top: usize,
    /// Tops with a target within the top distance.
    pub tops_found: usize,
    /// Graspable voxels (non-ground, G_P ≥ threshold).
    pub graspable: usize,
}

impl RealMetrics {
    /// Share of targets on a hold (1 without targets).
    pub fn precision(&self) -> f64 {
        ratio(self.on_hold, self.targets)
    }
    /// Share of targets at a top (1 without targets).
    pub fn top_precision(&self) -> f64 {
        ratio(self.at_top, self.targets)
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        1.0
    } else {
        a as f64 / b as f64
    }
}

/// Runs `method` with the cloud's gripper (preset `scenario4-prescan`, the gripper's settings).
pub fn evaluate(
    points: &[DVec3],
    cloud: &RealCloud,
    holds: &[Hold],
    method: Method,
) -> Result<(RealMetrics, gtd_pipeline::Detection), String> {
    let mut c = preset("scenario4-prescan").map_err(|e| e.to_string())?;
    c.select_gripper(cloud.gripper, |_| false);
    c.method = method;
    let threshold = c.matching.graspability_threshold;
    let d = Pipeline::new(c)
        .and_then(|p| p.run(points))
        .map_err(|e| format!("{}: {e}", cloud.file))?;
    let mut m = RealMetrics {
        targets: d.targets.len(),
        holds: holds.len(),
        graspable: d.graspable_count(threshold),
        ..RealMetrics::default()
    };
    let mut found = vec![false; holds.len()];
    let mut top_found = vec![false; holds.len()];
    for t in &d.targets {
        let p = t.best_input;
        let mut on = false;
        let mut at = false;
        for (k, h) in holds.iter().enumerate() {
            if h.holds(p) {
                on = true;
                found[k] = true;
            }
            if cloud
                .top_distance
                .is_some_and(|r| (p - h.top).length() <= r)
            {
                at = true;
                top_found[k] = true;
            }
        }
        m.on_hold += usize::from(on);
        m.at_top += usize::from(at);
    }
    m.holds_found = found.iter().filter(|f| **f).count();
    m.tops_found = top_found.iter().filter(|f| **f).count();
    Ok((m, d))
}

/// The real-cloud table and whether method `gtd` meets the goals on every cloud: at least as
/// many holds found as method `thesis`, precision ≥ 0.9 (on a hold, and at a top where the
/// cloud has a top distance), and HubRobo's tops ≥ [`GOAL_HUBROBO_TOPS`].
/// Also returns the pictures (`holds-gtd.png`, …: graspability top views with the targets).
pub fn run(data: &Path, labels_dir: &Path) -> Result<RealReport, String> {
    let mut table = String::from(
        "| cloud | gripper | method | targets | on a hold | holds found | at a top | tops found | graspable voxels |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    let mut misses = Vec::new();
    let mut pictures = Vec::new();
    for cloud in &CLOUDS {
        let path = data.join(cloud.file);
        let points = gtd_io::read_cloud_file(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?
            .points;
        let holds = read_labels(&labels_dir.join(cloud.labels))?;
        let (thesis, d_thesis) = evaluate(&points, cloud, &holds, Method::Thesis)?;
        let (gtd, d_gtd) = evaluate(&points, cloud, &holds, Method::Gtd)?;
        for (name, d) in [("thesis", &d_thesis), ("gtd", &d_gtd)] {
            pictures.push((
                format!("{}-{name}.png", cloud.picture),
                crate::quality::picture(d)?,
            ));
        }
        for (name, m) in [("thesis", &thesis), ("gtd", &gtd)] {
            let tops = match cloud.top_distance {
                Some(r) => (
                    format!(
                        "{}/{} = {:.2} (≤ {:.0} cm)",
                        m.at_top,
                        m.targets,
                        m.top_precision(),
                        r * 100.0
                    ),
                    format!("{}/{}", m.tops_found, m.holds),
                ),
                None => ("—".into(), "—".into()),
            };
            let _ = writeln!(
                table,
                "| {} | {} | {name} | {} | {}/{} = {:.2} | {}/{} | {} | {} | {} |",
                cloud.file,
                cloud.gripper,
                m.targets,
                m.on_hold,
                m.targets,
                m.precision(),
                m.holds_found,
                m.holds,
                tops.0,
                tops.1,
                m.graspable
            );
            eprintln!("quality: {} {} {name}: {m:?}", cloud.file, cloud.gripper);
        }
        if gtd.holds_found < thesis.holds_found {
            misses.push(format!(
                "{}: method gtd finds {} holds, method thesis {}",
                cloud.file, gtd.holds_found, thesis.holds_found
            ));
        }
        if gtd.precision() < GOAL_REAL_PRECISION {
            misses.push(format!(
                "{}: precision {:.2} (≥ {GOAL_REAL_PRECISION})",
                cloud.file,
                gtd.precision()
            ));
        }
        if cloud.top_goals && gtd.top_precision() < GOAL_REAL_PRECISION {
            misses.push(format!(
                "{}: targets at a top {:.2} (≥ {GOAL_REAL_PRECISION})",
                cloud.file,
                gtd.top_precision()
            ));
        }
        if cloud.top_goals && gtd.tops_found < GOAL_HUBROBO_TOPS {
            misses.push(format!(
                "{}: {} tops found (≥ {GOAL_HUBROBO_TOPS})",
                cloud.file, gtd.tops_found
            ));
        }
    }
    Ok((table, misses, pictures))
}

/// The real-cloud table, the goals missed, the pictures (file name, PNG bytes).
pub type RealReport = (String, Vec<String>, Vec<(String, Vec<u8>)>);
