//! Masks as lists of voxels (`x,y,d` per line) — to load the mask of any other gripper
//! (docs/METHOD.md stage 6) and to export ours.
//!
//! The format is described in the crate docs, section "Voxel lists".

use crate::dims::{MAX_HEIGHT, MAX_MASK_CELLS, MAX_SIDE};
use crate::{GripperMask, MaskError};

/// Which way the third coordinate of a voxel list runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DepthAxis {
    /// The third field is `d`, the depth below the pivot layer (`d = 0` is the palm layer).
    #[default]
    Down,
    /// The third field is a height `z` growing upwards; the pivot layer is the top one,
    /// `z = height − 1`, so `d = height − 1 − z` (as in Listing A.5's "flip in z").
    Up,
}

/// How to read the coordinates of a voxel list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VoxelCsvOptions {
    /// Coordinates start at 1 (MATLAB-style subscripts) instead of 0.
    pub one_based: bool,
    /// Direction of the third coordinate.
    pub depth_axis: DepthAxis,
}

impl VoxelCsvOptions {
    /// The layout of `reference/peer_mask_hubrobo.csv`, exported by the SRL reference code:
    /// 0-based `x,y,z` subscripts with z up (the palm layer is the highest z).
    pub const SRL_REFERENCE: Self = Self {
        one_based: false,
        depth_axis: DepthAxis::Up,
    };
}

/// What a line says about its cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct CellState {
    solid: bool,
    counted: bool,
}

struct ListedCell {
    line: usize,
    x: usize,
    y: usize,
    /// The third coordinate as written (after the 1-based shift).
    third: usize,
    state: CellState,
}

fn csv_error(line: usize, reason: impl Into<String>) -> MaskError {
    MaskError::Csv {
        line,
        reason: reason.into(),
    }
}

fn parse_directive(line: usize, body: &str) -> Result<(Option<usize>, Option<usize>), MaskError> {
    let (mut side, mut height) = (None, None);
    for token in body.split_whitespace() {
        let (key, value) = token.split_once('=').ok_or_else(|| {
            csv_error(
                line,
                format!("gtd-mask directive: expected key=value, got `{token}`"),
            )
        })?;
        let parsed: usize = value.parse().map_err(|_| {
            csv_error(
                line,
                format!("gtd-mask directive: {key} = `{value}` is not a count"),
            )
        })?;
        match key {
            "side" => side = Some(parsed),
            "height" => height = Some(parsed),
            _ => {
                return Err(csv_error(
                    line,
                    format!("gtd-mask directive: unknown key `{key}` (valid: side, height)"),
                ))
            }
        }
    }
    Ok((side, height))
}

fn parse_coordinate(
    line: usize,
    name: &str,
    field: &str,
    one_based: bool,
    limit: usize,
) -> Result<usize, MaskError> {
    let value: u64 = field.parse().map_err(|_| {
        csv_error(
            line,
            format!("{name} = `{field}` is not a non-negative integer"),
        )
    })?;
    let value = if one_based {
        value
            .checked_sub(1)
            .ok_or_else(|| csv_error(line, format!("{name} = 0, but coordinates are 1-based")))?
    } else {
        value
    };
    if value >= limit as u64 {
        return Err(csv_error(
            line,
            format!("{name} = {value} (0-based) is beyond the mask limit of {limit} cells"),
        ));
    }
    // value < limit ≤ 4096.
    Ok(value as usize)
}

fn parse_state(line: usize, field: Option<&str>) -> Result<CellState, MaskError> {
    match field {
        None | Some("solid") => Ok(CellState {
            solid: true,
            counted: true,
        }),
        Some("uncounted") => Ok(CellState {
            solid: false,
            counted: false,
        }),
        Some("solid-uncounted") => Ok(CellState {
            solid: true,
            counted: false,
        }),
        Some(other) => Err(csv_error(
            line,
            format!("cell flag `{other}` is not one of solid, uncounted, solid-uncounted"),
        )),
    }
}

impl GripperMask {
    /// Loads a mask from a voxel list in the default layout (0-based `x,y,d`, d down); see the
    /// format in the [module docs](crate#voxel-lists). `h_add` void layers are added above the
    /// pivot.
    ///
    /// ```rust
    /// use gtd_mask::GripperMask;
    ///
    /// let text = "x,y,d\n# the palm cell and a ring one layer below\n1,1,0\n0,1,1\n2,1,1\n1,0,1\n1,2,1\n";
    /// let mask = GripperMask::from_voxel_csv(text, 1)?;
    /// assert_eq!((mask.side(), mask.height(), mask.h_add()), (3, 2, 1));
    /// assert_eq!(mask.layer_solid_counts(), vec![1, 4]);
    /// assert_eq!(GripperMask::from_voxel_csv(&mask.to_voxel_csv(), 1)?, mask);
    /// # Ok::<(), gtd_mask::MaskError>(())
    /// ```
    ///
    /// # Errors
    /// [`MaskError::Csv`] naming the line at fault: a malformed field, a coordinate beyond the
    /// limits, a duplicate cell, an even inferred side, a cell outside a directive's
    /// dimensions, or an empty list without a directive. [`MaskError::Shape`] for `h_add > 4096`.
    pub fn from_voxel_csv(text: &str, h_add: usize) -> Result<Self, MaskError> {
        Self::from_voxel_csv_with(text, h_add, VoxelCsvOptions::default())
    }

    /// [`GripperMask::from_voxel_csv`] with explicit coordinate conventions, e.g.
    /// [`VoxelCsvOptions::SRL_REFERENCE`] for the reference code's exports.
    ///
    /// ```rust
    /// use gtd_mask::{GripperMask, VoxelCsvOptions};
    ///
    /// // z up: the highest layer (z = 1) is the palm layer d = 0.
    /// let mask = GripperMask::from_voxel_csv_with("0,0,0\n1,1,1\n", 0, VoxelCsvOptions::SRL_REFERENCE);
    /// assert!(mask.is_err()); // extent 2 is even: no centre cell
    /// let mask = GripperMask::from_voxel_csv_with("0,0,0\n1,1,1\n2,2,0\n", 0, VoxelCsvOptions::SRL_REFERENCE)?;
    /// assert!(mask.is_solid(1, 1, 0) && mask.is_solid(0, 0, 1) && mask.is_solid(2, 2, 1));
    /// # Ok::<(), gtd_mask::MaskError>(())
    /// ```
    ///
    /// # Errors
    /// As [`GripperMask::from_voxel_csv`]; with `one_based`, a coordinate 0 is an error.
    pub fn from_voxel_csv_with(
        text: &str,
        h_add: usize,
        options: VoxelCsvOptions,
    ) -> Result<Self, MaskError> {
        let mut directive: (Option<usize>, Option<usize>) = (None, None);
        let mut cells: Vec<ListedCell> = Vec::new();
        let mut seen_content = false;
        for (index, raw) in text.lines().enumerate() {
            let line = index + 1;
            let trimmed = raw.trim();
            if trimmed.is_empty() {
                continue;
            }
            if let Some(comment) = trimmed.strip_prefix('#') {
                if let Some(body) = comment.trim_start().strip_prefix("gtd-mask") {
                    let (side, height) = parse_directive(line, body)?;
                    directive = (side.or(directive.0), height.or(directive.1));
                }
                continue;
            }
            let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
            let first_content = !seen_content;
            seen_content = true;
            if first_content && fields.first().is_some_and(|f| f.parse::<i64>().is_err()) {
                continue; // header line
            }
            let (x, y, third, flag) = match fields.as_slice() {
                [x, y, third] => (*x, *y, *third, None),
                [x, y, third, flag] => (*x, *y, *third, Some(*flag)),
                _ => {
                    return Err(csv_error(
                        line,
                        format!(
                            "expected `x,y,d` or `x,y,d,flag`, got {} fields",
                            fields.len()
                        ),
                    ))
                }
            };
            let third_name = match options.depth_axis {
                DepthAxis::Down => "d",
                DepthAxis::Up => "z",
            };
            cells.push(ListedCell {
                line,
                x: parse_coordinate(line, "x", x, options.one_based, MAX_SIDE)?,
                y: parse_coordinate(line, "y", y, options.one_based, MAX_SIDE)?,
                third: parse_coordinate(line, third_name, third, options.one_based, MAX_HEIGHT)?,
                state: parse_state(line, flag)?,
            });
            if cells.len() > MAX_MASK_CELLS {
                return Err(csv_error(
                    line,
                    format!("more than {MAX_MASK_CELLS} cells listed"),
                ));
            }
        }

        let side = match directive.0 {
            Some(side) => {
                if side == 0 || side % 2 == 0 || side > MAX_SIDE {
                    return Err(MaskError::CsvLayout(format!(
                        "gtd-mask directive: side = {side} must be odd and in 1..={MAX_SIDE}"
                    )));
                }
                side
            }
            None => {
                let widest = cells
                    .iter()
                    .max_by_key(|c| (c.x.max(c.y), std::cmp::Reverse(c.line)))
                    .ok_or_else(|| {
                        MaskError::CsvLayout(String::from(
                            "no cells listed and no `# gtd-mask side=… height=…` directive",
                        ))
                    })?;
                let extent = widest.x.max(widest.y) + 1;
                if extent % 2 == 0 {
                    return Err(csv_error(
                        widest.line,
                        format!(
                            "the widest cell (x = {}, y = {}) gives an even side {extent}, which has no centre cell \
                             for the pivot; state the odd side with `# gtd-mask side=…`",
                            widest.x, widest.y
                        ),
                    ));
                }
                extent
            }
        };
        let height = match directive.1 {
            Some(height) => {
                if height == 0 || height > MAX_HEIGHT {
                    return Err(MaskError::CsvLayout(format!(
                        "gtd-mask directive: height = {height} must be in 1..={MAX_HEIGHT}"
                    )));
                }
                height
            }
            None => cells.iter().map(|c| c.third + 1).max().ok_or_else(|| {
                MaskError::CsvLayout(String::from(
                    "no cells listed and no `# gtd-mask height=…` directive",
                ))
            })?,
        };
        let layer = side * side;
        let total = layer * height;
        if total > MAX_MASK_CELLS {
            return Err(MaskError::CsvLayout(format!(
                "mask of {side}×{side}×{height} cells exceeds the limit of {MAX_MASK_CELLS}"
            )));
        }

        let mut solid = vec![false; total];
        let mut counted = vec![true; total];
        // Line that set each cell, to report duplicates; 0 = not listed.
        let mut listed_on = vec![0usize; total];
        for cell in &cells {
            if cell.x >= side || cell.y >= side || cell.third >= height {
                return Err(csv_error(
                    cell.line,
                    format!(
                        "cell ({}, {}, {}) lies outside the declared {side}×{side}×{height} mask",
                        cell.x, cell.y, cell.third
                    ),
                ));
            }
            let d = match options.depth_axis {
                DepthAxis::Down => cell.third,
                DepthAxis::Up => height - 1 - cell.third,
            };
            let index = cell.x + side * (cell.y + side * d);
            // index < total: x, y < side and d < height were checked just above.
            let (Some(solid_cell), Some(counted_cell), Some(listed)) = (
                solid.get_mut(index),
                counted.get_mut(index),
                listed_on.get_mut(index),
            ) else {
                return Err(csv_error(cell.line, "cell index out of range"));
            };
            if *listed != 0 {
                return Err(csv_error(
                    cell.line,
                    format!(
                        "cell ({}, {}, {}) is already listed on line {listed}",
                        cell.x, cell.y, cell.third
                    ),
                ));
            }
            *listed = cell.line;
            *solid_cell = cell.state.solid;
            *counted_cell = cell.state.counted;
        }
        let counted = counted.iter().any(|&c| !c).then_some(counted);
        Self::from_cells(side, height, h_add, solid, counted)
    }

    /// The mask as a voxel list that [`GripperMask::from_voxel_csv`] reads back to an equal mask
    /// (given the same `h_add`): a `# gtd-mask side=… height=…` directive, an `x,y,d` header and
    /// one line per solid or not-counted cell, in layout order (d, then y, then x).
    ///
    /// ```rust
    /// use gtd_mask::{GripperMask, GripperParams, MaskModel};
    ///
    /// let mask = GripperMask::generate(&GripperParams::scar_e(), 0.01, MaskModel::Thesis, 1)?;
    /// let csv = mask.to_voxel_csv();
    /// assert!(csv.starts_with("# gtd-mask side=27 height=9\n"));
    /// let back = GripperMask::from_voxel_csv(&csv, mask.h_add())?;
    /// // The list carries no voxel size: record it to compare.
    /// assert_eq!(back.with_voxel_size(0.01), mask);
    /// # Ok::<(), gtd_mask::MaskError>(())
    /// ```
    pub fn to_voxel_csv(&self) -> String {
        use std::fmt::Write as _;
        let side = self.side();
        let mut out = format!("# gtd-mask side={side} height={}\n", self.height());
        // Writing to a String cannot fail, so the fmt::Results below are ignored.
        let _ = writeln!(
            out,
            "# pivot at ({h}, {h}, 0); d = depth below the pivot layer; {} void layer(s) above the pivot are not listed",
            self.h_add(),
            h = self.half()
        );
        out.push_str("x,y,d\n");
        for (index, (&solid, &counted)) in self
            .solid_slice()
            .iter()
            .zip(self.counted_slice())
            .enumerate()
        {
            let (x, y, d) = (index % side, (index / side) % side, index / (side * side));
            let _ = match (solid, counted) {
                (true, true) => writeln!(out, "{x},{y},{d}"),
                (true, false) => writeln!(out, "{x},{y},{d},solid-uncounted"),
                (false, false) => writeln!(out, "{x},{y},{d},uncounted"),
                (false, true) => Ok(()),
            };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_of(result: Result<GripperMask, MaskError>) -> usize {
        match result {
            Err(MaskError::Csv { line, .. }) => line,
            other => panic!("expected a CSV error, got {other:?}"),
        }
    }

    #[test]
    fn comments_blank_lines_and_header_are_skipped() {
        let text = "\n# comment\nx, y, d\n\n 2 , 2 , 0 \n# another\n2,2,1\r\n";
        let mask = GripperMask::from_voxel_csv(text, 0).unwrap();
        assert_eq!((mask.side(), mask.height()), (3, 2));
        assert_eq!(mask.solid_cells(), vec![(2, 2, 0), (2, 2, 1)]);
    }

    #[test]
    fn errors_name_the_line() {
        assert_eq!(
            line_of(GripperMask::from_voxel_csv("x,y,d\n2,2,0\n2,a,0\n", 0)),
            3
        );
        assert_eq!(line_of(GripperMask::from_voxel_csv("2,2,0\n2,2\n", 0)), 2);
        assert_eq!(
            line_of(GripperMask::from_voxel_csv("2,2,0\n-2,2,0\n", 0)),
            2
        );
        assert_eq!(
            line_of(GripperMask::from_voxel_csv("2,2,0\n\n2,2,0\n", 0)),
            3
        );
        assert_eq!(
            line_of(GripperMask::from_voxel_csv("2,2,0\n2,2,0,maybe\n", 0)),
            2
        );
        assert_eq!(
            line_of(GripperMask::from_voxel_csv("2,2,0\n2,2,5000\n", 0)),
            2
        );
        // A header is only allowed as the first content line.
        assert_eq!(line_of(GripperMask::from_voxel_csv("2,2,0\nx,y,d\n", 0)), 2);
        let message = GripperMask::from_voxel_csv("2,2,0\n2,2,0\n", 0)
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("line 2") && message.contains("line 1"),
            "{message}"
        );
    }

    #[test]
    fn even_extent_is_refused_at_the_widest_cell() {
        let err = GripperMask::from_voxel_csv("0,0,0\n3,1,0\n", 0).unwrap_err();
        assert_eq!(line_of(Err(err.clone())), 2);
        assert!(err.to_string().contains("even side 4"), "{err}");
        // The directive settles it.
        let mask =
            GripperMask::from_voxel_csv("# gtd-mask side=5 height=3\n0,0,0\n3,1,0\n", 0).unwrap();
        assert_eq!((mask.side(), mask.height()), (5, 3));
    }

    #[test]
    fn directive_bounds_the_cells() {
        assert_eq!(
            line_of(GripperMask::from_voxel_csv(
                "# gtd-mask side=3 height=1\n1,1,0\n1,1,1\n",
                0
            )),
            3
        );
        assert!(GripperMask::from_voxel_csv("# gtd-mask side=4 height=1\n", 0).is_err());
        assert!(GripperMask::from_voxel_csv("# gtd-mask side=3 height=1 depth=2\n", 0).is_err());
        let empty = GripperMask::from_voxel_csv("# gtd-mask side=3 height=2\n", 0).unwrap();
        assert_eq!(empty.solid_count(), 0);
        assert!(GripperMask::from_voxel_csv("# nothing\n", 0).is_err());
    }

    #[test]
    fn one_based_and_z_up() {
        let options = VoxelCsvOptions {
            one_based: true,
            depth_axis: DepthAxis::Up,
        };
        // 1-based (2,2,2) is 0-based (1,1,1); height 2 (z = 0, 1), z up: z = 1 is d = 0.
        let mask = GripperMask::from_voxel_csv_with("1,1,1\n2,2,2\n3,3,1\n", 0, options).unwrap();
        assert_eq!((mask.side(), mask.height()), (3, 2));
        assert_eq!(mask.solid_cells(), vec![(1, 1, 0), (0, 0, 1), (2, 2, 1)]);
        assert_eq!(
            line_of(GripperMask::from_voxel_csv_with("0,1,1\n", 0, options)),
            1
        );
    }

    #[test]
    fn flags_round_trip() {
        let text = "# gtd-mask side=3 height=1\n1,1,0\n0,0,0,uncounted\n2,2,0,solid-uncounted\n";
        let mask = GripperMask::from_voxel_csv(text, 2).unwrap();
        assert!(mask.is_solid(1, 1, 0) && mask.is_counted(1, 1, 0));
        assert!(!mask.is_solid(0, 0, 0) && !mask.is_counted(0, 0, 0));
        assert!(mask.is_solid(2, 2, 0) && !mask.is_counted(2, 2, 0));
        assert_eq!(
            GripperMask::from_voxel_csv(&mask.to_voxel_csv(), 2).unwrap(),
            mask
        );
    }
}
