//! `gtd presets`: the parameter sets of thesis Tab. 2-1, described under each method with the
//! settings that method uses (crates/pipeline: method `gtd` scores G_P from the measured
//! surface and flags ground from a local ground surface, so TSV, H_add and the zero-plane
//! threshold are method `thesis`'s alone).

use gtd_pipeline::{preset, preset_description, Config, Method, PRESET_NAMES};

/// A length in metres, short: at most four decimals, at least two.
fn metres(v: f64) -> String {
    let s = format!("{v:.4}");
    let (whole, frac) = s.split_once('.').unwrap_or((&s, ""));
    let frac = frac.trim_end_matches('0');
    format!("{whole}.{frac:0<2}")
}

/// One table: a header row and rows of cells; numbers right-aligned, words (`left`) left.
fn table(header: &[&str], rows: &[Vec<String>], left: &[&str]) -> String {
    let n = header.len();
    let width = |i: usize| {
        rows.iter()
            .map(|r| r.get(i).map_or(0, |c| c.chars().count()))
            .chain([header[i].chars().count()])
            .max()
            .unwrap_or(0)
    };
    let widths: Vec<usize> = (0..n).map(width).collect();
    let line = |cells: Vec<&str>| {
        let mut out = String::new();
        for (i, cell) in cells.iter().enumerate() {
            let w = widths[i];
            let piece = if left.contains(&header[i]) {
                format!("{cell:<w$}")
            } else {
                format!("{cell:>w$}")
            };
            if i > 0 {
                out.push_str("  ");
            }
            out.push_str(&piece);
        }
        format!("{}\n", out.trim_end())
    };
    let mut out = line(header.to_vec());
    for r in rows {
        out.push_str(&line(r.iter().map(String::as_str).collect()));
    }
    out
}

/// The preset `name` under `method`.
fn under(name: &str, method: Method) -> Option<Config> {
    let mut c = preset(name).ok()?;
    c.method = method;
    Some(c)
}

fn scope(c: &Config) -> String {
    format!("{:?}", c.curvature.scope).to_lowercase()
}

fn yes_no(b: bool) -> String {
    if b { "yes" } else { "no" }.into()
}

/// The text `gtd presets` prints.
pub fn text() -> String {
    let mut out = String::from(
        "Parameter sets of thesis Tab. 2-1, SCAR-E gripper; every key of one: gtd config --preset NAME.\n\n\
         Method gtd (the default): G_P from the measured surface and the gripper's geometry; ground\n\
         within a clearance of a local ground surface; interpolation at most 6 point spacings from a\n\
         measured point. (TSV, H_add and the zero-plane threshold are method thesis's.)\n",
    );
    let gtd_rows: Vec<Vec<String>> = PRESET_NAMES
        .iter()
        .filter_map(|name| {
            let c = under(name, Method::Gtd)?;
            Some(vec![
                name.to_string(),
                metres(c.grid.voxel_size),
                yes_no(c.preprocess.interpolate),
                c.matching.graspability_threshold.to_string(),
                metres(c.ground_clearance().ok()?),
                metres(c.ground_cell()),
                metres(c.curvature_radius()),
                scope(&c),
                preset_description(name).to_string(),
            ])
        })
        .collect();
    out.push_str(&table(
        &[
            "preset",
            "voxel[m]",
            "interp",
            "G_P>=",
            "clearance[m]",
            "cell[m]",
            "curv.r[m]",
            "scope",
            "scene",
        ],
        &gtd_rows,
        &["preset", "interp", "scope", "scene"],
    ));
    out.push_str(
        "\nMethod thesis (--method thesis): G_P from the voxel mask (H_add void layers, TSV penalty);\n\
         ground below the zero-plane threshold (terrain-frame z).\n",
    );
    let thesis_rows: Vec<Vec<String>> = PRESET_NAMES
        .iter()
        .filter_map(|name| {
            let c = under(name, Method::Thesis)?;
            Some(vec![
                name.to_string(),
                metres(c.grid.voxel_size),
                yes_no(c.preprocess.interpolate),
                c.matching.graspability_threshold.to_string(),
                c.gripper.h_add.to_string(),
                c.matching.tsv.to_string(),
                metres(c.matching.ground_threshold),
                metres(c.curvature_radius()),
                scope(&c),
            ])
        })
        .collect();
    out.push_str(&table(
        &[
            "preset",
            "voxel[m]",
            "interp",
            "G_P>=",
            "H_add",
            "TSV",
            "zero-plane[m]",
            "curv.r[m]",
            "scope",
        ],
        &thesis_rows,
        &["preset", "interp", "scope"],
    ));
    out.push_str(
        "\n--gripper hubrobo|limbero brings its own voxel size, TSV, H_add, clearance (H_c / 3) and\n\
         method gtd's curvature radius (docs/METHOD.md, \"Per-gripper defaults\").\n",
    );
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    /// The section of `text` from the line starting with `from` to the next blank line.
    fn section<'a>(text: &'a str, from: &str) -> Vec<&'a str> {
        text.lines()
            .skip_while(|l| !l.starts_with(from))
            .take_while(|l| !l.is_empty())
            .collect()
    }

    fn row<'a>(lines: &[&'a str], name: &str) -> Vec<&'a str> {
        lines
            .iter()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no row {name}"))
            .split_whitespace()
            .collect()
    }

    #[test]
    fn lengths_are_short() {
        assert_eq!(metres(0.005), "0.005");
        assert_eq!(metres(0.01), "0.01");
        assert_eq!(metres(0.0), "0.00");
        assert_eq!(metres(-0.07), "-0.07");
        assert_eq!(metres(0.1), "0.10");
    }

    #[test]
    fn each_method_shows_the_settings_it_uses() {
        let text = text();
        let gtd = section(&text, "Method gtd");
        let thesis = section(&text, "Method thesis");
        let gtd_header = gtd.iter().find(|l| l.starts_with("preset")).unwrap();
        let thesis_header = thesis.iter().find(|l| l.starts_with("preset")).unwrap();
        // Method gtd's table has none of method thesis's settings, and its own.
        for unused in ["TSV", "H_add", "zero-plane"] {
            assert!(!gtd_header.contains(unused), "{gtd_header}");
            assert!(thesis_header.contains(unused), "{thesis_header}");
        }
        for own in ["clearance", "cell"] {
            assert!(gtd_header.contains(own) && !thesis_header.contains(own));
        }
        for name in PRESET_NAMES {
            let g = under(name, Method::Gtd).unwrap();
            let t = under(name, Method::Thesis).unwrap();
            let gr = row(&gtd, name);
            let tr = row(&thesis, name);
            assert_eq!(gr[1].parse::<f64>().unwrap(), g.grid.voxel_size);
            assert_eq!(gr[4].parse::<f64>().unwrap(), g.ground_clearance().unwrap());
            assert_eq!(gr[5].parse::<f64>().unwrap(), g.ground_cell());
            assert_eq!(gr[6].parse::<f64>().unwrap(), g.curvature_radius());
            assert_eq!(tr[4].parse::<usize>().unwrap(), t.gripper.h_add);
            assert_eq!(tr[5].parse::<i64>().unwrap(), t.matching.tsv);
            assert_eq!(tr[6].parse::<f64>().unwrap(), t.matching.ground_threshold);
            assert_eq!(tr[7].parse::<f64>().unwrap(), t.curvature_radius());
            assert_eq!(gr[7], scope(&g));
            assert_eq!(tr[8], scope(&t));
            assert!(gtd.iter().any(|l| l.contains(preset_description(name))));
        }
        assert_eq!(row(&thesis, "scenario2")[6], "-0.07");
        assert_eq!(row(&gtd, "scenario1")[5], "0.02", "4 voxels of 5 mm");
    }
}
