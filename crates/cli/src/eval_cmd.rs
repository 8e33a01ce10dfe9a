//! `gtd eval`: a graspability map (or a table of scores) against field-test labels
//! (thesis Sec. 5.2): ROC table, AUC, best cutoff, metrics at a cutoff.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use gtd_eval::{evaluate, label_map_points, Evaluation, Sample};
use serde_json::{json, Value};

use crate::CliError;

/// Output format of `gtd eval`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EvalFormat {
    /// The ROC table laid out like thesis Tab. 5-1, then the metrics at the cutoff.
    Text,
    /// One JSON object (`roc`, `auc`, `best_cutoff`, `not_visible`, `at_cutoff`).
    Json,
}

/// Arguments of `gtd eval`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  gtd eval --map gtd-out/graspability_map.ply --labels field_test.csv --cutoff 0.8\n  \
gtd eval --scores table.csv --label-column field_test --score-column prescanned --cutoff 0.8"
)]
pub struct EvalArgs {
    /// Graspability map written by `gtd detect` (graspability_map.ply, input frame).
    #[arg(
        long,
        value_name = "MAP.ply",
        conflicts_with = "scores",
        requires = "labels"
    )]
    pub map: Option<PathBuf>,
    /// Labelled positions: CSV with columns x,y,z,label (input frame) and optionally id.
    #[arg(long, value_name = "POINTS.csv")]
    pub labels: Option<PathBuf>,
    /// Search radius for the nearest map voxel \[m\]; default 2 voxels (voxel size from the map).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub radius: Option<f64>,
    /// A table that already holds scores (empty cell = not visible).
    #[arg(long, value_name = "TABLE.csv", requires_all = ["label_column", "score_column"])]
    pub scores: Option<PathBuf>,
    /// Column of the 0/1 field-test result (with --scores).
    #[arg(long, value_name = "NAME")]
    pub label_column: Option<String>,
    /// Column of the scores (with --scores).
    #[arg(long, value_name = "NAME")]
    pub score_column: Option<String>,
    /// Operating point: score ≥ cutoff is predicted graspable.
    #[arg(
        long,
        value_name = "C",
        default_value_t = 0.8,
        allow_negative_numbers = true
    )]
    pub cutoff: f64,
    /// Output format.
    #[arg(long, value_enum, default_value = "text")]
    pub format: EvalFormat,
}

/// A parsed CSV: header and rows of trimmed cells.
struct Csv {
    header: Vec<String>,
    rows: Vec<(usize, Vec<String>)>,
}

fn read_csv(path: &Path) -> Result<Csv, CliError> {
    let text = gtd_io::read_regular_text(path).map_err(CliError::io)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let split = |l: &str| -> Vec<String> {
        l.split(',')
            .map(|c| c.trim().trim_matches('"').to_string())
            .collect()
    };
    let header = lines
        .next()
        .map(|(_, l)| split(l))
        .ok_or_else(|| CliError::file(path, "empty CSV file"))?;
    let rows = lines.map(|(n, l)| (n + 1, split(l))).collect();
    Ok(Csv { header, rows })
}

impl Csv {
    fn column(&self, path: &Path, name: &str) -> Result<usize, CliError> {
        self.header
            .iter()
            .position(|h| h.eq_ignore_ascii_case(name))
            .ok_or_else(|| {
                CliError::file(
                    path,
                    format!("no column `{name}` (columns: {})", self.header.join(", ")),
                )
            })
    }
}

fn cell<'a>(
    path: &Path,
    line: usize,
    row: &'a [String],
    col: usize,
    name: &str,
) -> Result<&'a str, CliError> {
    row.get(col)
        .map(String::as_str)
        .ok_or_else(|| CliError::file(path, format!("line {line}: missing column `{name}`")))
}

fn parse_label(path: &Path, line: usize, s: &str) -> Result<bool, CliError> {
    match s.to_ascii_lowercase().as_str() {
        "1" | "true" | "yes" => Ok(true),
        "0" | "false" | "no" => Ok(false),
        _ => Err(CliError::file(
            path,
            format!("line {line}: label `{s}` is not 0/1"),
        )),
    }
}

fn parse_number(path: &Path, line: usize, name: &str, s: &str) -> Result<f64, CliError> {
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| {
            CliError::file(
                path,
                format!("line {line}: `{name}` value `{s}` is not a finite number"),
            )
        })
}

fn samples_from_scores(a: &EvalArgs, path: &Path) -> Result<Vec<Sample>, CliError> {
    let csv = read_csv(path)?;
    let label_name = a.label_column.as_deref().unwrap_or("label");
    let score_name = a.score_column.as_deref().unwrap_or("score");
    let (lc, sc) = (csv.column(path, label_name)?, csv.column(path, score_name)?);
    let mut samples = Vec::with_capacity(csv.rows.len());
    for (line, row) in &csv.rows {
        let label = parse_label(path, *line, cell(path, *line, row, lc, label_name)?)?;
        let raw = row.get(sc).map_or("", String::as_str);
        let score = if raw.is_empty() {
            None
        } else {
            Some(parse_number(path, *line, score_name, raw)?)
        };
        samples.push(Sample { label, score });
    }
    Ok(samples)
}

fn voxel_size_of(table: &gtd_io::PlyTable) -> Option<f64> {
    table
        .comments
        .iter()
        .find_map(|c| c.strip_prefix("voxel_size ")?.trim().parse().ok())
}

fn samples_from_map(
    a: &EvalArgs,
    map_path: &Path,
    labels_path: &Path,
) -> Result<Vec<Sample>, CliError> {
    if map_path.is_dir() {
        return Err(CliError::file(
            map_path,
            format!(
                "a folder; --map takes the map file, e.g. {}",
                map_path.join("graspability_map.ply").display()
            ),
        ));
    }
    let bytes = gtd_io::read_regular_file(map_path).map_err(CliError::io)?;
    let table = gtd_io::read_ply(&bytes).map_err(|e| CliError::file(map_path, e))?;
    let col = |name: &str| -> Result<&gtd_io::Column, CliError> {
        table
            .column(name)
            .ok_or_else(|| CliError::file(map_path, format!("no vertex property `{name}`")))
    };
    let (x, y, z, g) = (col("x")?, col("y")?, col("z")?, col("graspability")?);
    let n = table.len();
    let mut positions = Vec::with_capacity(n);
    let mut scores = Vec::with_capacity(n);
    for i in 0..n {
        match (x.get_f64(i), y.get_f64(i), z.get_f64(i), g.get_f64(i)) {
            (Some(px), Some(py), Some(pz), Some(s)) => {
                positions.push([px, py, pz]);
                scores.push(s);
            }
            _ => {
                return Err(CliError::file(
                    map_path,
                    format!("vertex {i} is incomplete"),
                ))
            }
        }
    }
    let radius = match a.radius {
        Some(r) if r.is_finite() && r > 0.0 => r,
        Some(r) => {
            return Err(CliError::Usage(format!(
                "--radius must be a positive length in metres, got {r}"
            )))
        }
        None => {
            2.0 * voxel_size_of(&table).ok_or_else(|| {
                CliError::file(
                    map_path,
                    "no `voxel_size` comment in the map header: give --radius",
                )
            })?
        }
    };
    let csv = read_csv(labels_path)?;
    let cols: Vec<usize> = ["x", "y", "z", "label"]
        .iter()
        .map(|n| csv.column(labels_path, n))
        .collect::<Result<_, _>>()?;
    let mut labels = Vec::with_capacity(csv.rows.len());
    for (line, row) in &csv.rows {
        let mut p = [0.0; 3];
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            p[k] = parse_number(
                labels_path,
                *line,
                name,
                cell(labels_path, *line, row, cols[k], name)?,
            )?;
        }
        labels.push((
            p,
            parse_label(
                labels_path,
                *line,
                cell(labels_path, *line, row, cols[3], "label")?,
            )?,
        ));
    }
    label_map_points(&positions, &scores, &labels, radius)
        .map_err(|e| CliError::Input(e.to_string()))
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "undefined".to_string(), |x| format!("{x:.2}"))
}

/// The evaluation as text, ROC table laid out like thesis Tab. 5-1.
pub fn format_text(e: &Evaluation) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>6}  {:>18}  {:>18}  {:>9}  {:>9}",
        "cutoff", "predicted positive", "predicted negative", "TPR", "FPR"
    );
    for r in &e.roc {
        let _ = writeln!(
            s,
            "{:>6.1}  {:>18}  {:>18}  {:>9}  {:>9}",
            r.cutoff,
            r.predicted_positive,
            r.predicted_negative,
            opt(r.tpr),
            opt(r.fpr)
        );
    }
    let c = &e.at_cutoff;
    let _ = writeln!(s, "\nvisible {}, not visible {}", e.visible, e.not_visible);
    let _ = writeln!(
        s,
        "AUC (trapezoidal) {}   best cutoff (Youden's J) {}",
        e.auc
            .map_or_else(|| "undefined".into(), |a| format!("{a:.3}")),
        opt(e.best_cutoff)
    );
    let _ = writeln!(
        s,
        "at cutoff {:.2}: TP {} TN {} FP {} FN {}",
        e.cutoff, c.tp, c.tn, c.fp, c.fn_
    );
    let _ = writeln!(
        s,
        "  TPR {}  TNR {}  FPR {}  FNR {}  PPV {}  ACC {}",
        opt(c.tpr()),
        opt(c.tnr()),
        opt(c.fpr()),
        opt(c.fnr()),
        opt(c.ppv()),
        opt(c.acc())
    );
    s
}

/// The evaluation as JSON; undefined ratios are `null`.
pub fn to_json(e: &Evaluation) -> Value {
    let c = &e.at_cutoff;
    json!({
        "roc": e.roc.iter().map(|r| json!({
            "cutoff": r.cutoff,
            "predicted_positive": r.predicted_positive,
            "predicted_negative": r.predicted_negative,
            "tpr": r.tpr,
            "fpr": r.fpr,
        })).collect::<Vec<_>>(),
        "auc": e.auc,
        "best_cutoff": e.best_cutoff,
        "visible": e.visible,
        "not_visible": e.not_visible,
        "curve": e.curve.iter().map(|(f, t)| [*f, *t]).collect::<Vec<_>>(),
        "at_cutoff": {
            "cutoff": e.cutoff, "tp": c.tp, "tn": c.tn, "fp": c.fp, "fn": c.fn_,
            "tpr": c.tpr(), "tnr": c.tnr(), "fpr": c.fpr(), "fnr": c.fnr(), "ppv": c.ppv(), "acc": c.acc(),
        },
    })
}

/// Runs `gtd eval`.
pub fn run(a: &EvalArgs) -> Result<(), CliError> {
    if !a.cutoff.is_finite() {
        return Err(CliError::Usage(format!(
            "--cutoff must be a finite number, got {}",
            a.cutoff
        )));
    }
    let samples = match (&a.map, &a.labels, &a.scores) {
        (Some(map), Some(labels), None) => samples_from_map(a, map, labels)?,
        (None, _, Some(scores)) => samples_from_scores(a, scores)?,
        _ => {
            return Err(CliError::Usage(
                "give --map with --labels, or --scores with --label-column and --score-column"
                    .into(),
            ))
        }
    };
    let e = evaluate(&samples, a.cutoff).map_err(|e| CliError::Input(e.to_string()))?;
    match a.format {
        EvalFormat::Text => print!("{}", format_text(&e)),
        EvalFormat::Json => println!(
            "{}",
            serde_json::to_string_pretty(&to_json(&e)).unwrap_or_default()
        ),
    }
    Ok(())
}
