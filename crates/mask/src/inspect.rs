//! Human-readable views of a mask and the flat-ground score.

use crate::GripperMask;

impl GripperMask {
    /// One text block per layer, top to bottom: the `h_add` void layers (`d = −h_add … −1`),
    /// then `d = 0 … height − 1`. Each block starts with `d = …: N solid`, followed by one row
    /// per `y` with one character per `x`: `#` solid, `.` empty, `-` not counted. Blocks are
    /// separated by a blank line.
    ///
    /// ```rust
    /// use gtd_mask::GripperMask;
    ///
    /// let mask = GripperMask::from_voxel_csv("# gtd-mask side=3 height=2\n1,1,0\n0,0,1\n", 1)?;
    /// assert_eq!(
    ///     mask.ascii_slices(),
    ///     "d = -1: 0 solid (void layer above the pivot)\n...\n...\n...\n\n\
    ///      d = 0: 1 solid\n...\n.#.\n...\n\n\
    ///      d = 1: 1 solid\n#..\n...\n...\n"
    /// );
    /// # Ok::<(), gtd_mask::MaskError>(())
    /// ```
    pub fn ascii_slices(&self) -> String {
        let side = self.side();
        let mut blocks: Vec<String> = Vec::with_capacity(self.h_add() + self.height());
        let void_row = ".".repeat(side);
        for depth in 1..=self.h_add() {
            let mut block = format!(
                "d = -{}: 0 solid (void layer above the pivot)\n",
                self.h_add() + 1 - depth
            );
            for _ in 0..side {
                block.push_str(&void_row);
                block.push('\n');
            }
            blocks.push(block);
        }
        let layer = side * side;
        let counts = self.layer_solid_counts();
        let layers = self
            .solid_slice()
            .chunks(layer)
            .zip(self.counted_slice().chunks(layer));
        for (d, ((solid, counted), count)) in layers.zip(counts).enumerate() {
            let mut block = format!("d = {d}: {count} solid\n");
            for (solid_row, counted_row) in solid.chunks(side).zip(counted.chunks(side)) {
                block.extend(
                    solid_row
                        .iter()
                        .zip(counted_row)
                        .map(|(&s, &c)| match (s, c) {
                            (_, false) => '-',
                            (true, true) => '#',
                            (false, true) => '.',
                        }),
                );
                block.push('\n');
            }
            blocks.push(block);
        }
        blocks.join("\n")
    }

    /// The Graspability G = GSV/SSV (Eq. 3-17) of a pivot on perfectly flat ground, where the
    /// terrain fills exactly the pivot layer: SSV = counted cells of layer 0, GSV = those that are
    /// also solid. For a fully counted mask (the thesis model) this is
    /// `layer_solid_counts()[0] / side²`. Returns 0 if layer 0 has no counted cell.
    ///
    /// ```rust
    /// use gtd_mask::{GripperMask, GripperParams, MaskModel};
    ///
    /// // SCAR-E at 1 cm: the palm footprint DC ≤ 4 holds 49 of the 27² = 729 cells.
    /// let mask = GripperMask::generate(&GripperParams::scar_e(), 0.01, MaskModel::Thesis, 1)?;
    /// assert_eq!(mask.flat_ground_score(), 49.0 / 729.0);
    /// # Ok::<(), gtd_mask::MaskError>(())
    /// ```
    pub fn flat_ground_score(&self) -> f64 {
        let layer = self.side() * self.side();
        let solid = self.solid_slice().iter().take(layer);
        let counted = self.counted_slice().iter().take(layer);
        let (ssv, gsv) = solid
            .zip(counted)
            .fold((0usize, 0usize), |(ssv, gsv), (&s, &c)| {
                (ssv + usize::from(c), gsv + usize::from(c && s))
            });
        if ssv == 0 {
            0.0
        } else {
            gsv as f64 / ssv as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::GripperMask;

    #[test]
    fn uncounted_cells_print_as_dash() {
        let mask = GripperMask::from_voxel_csv(
            "# gtd-mask side=3 height=1\n1,1,0\n0,0,0,uncounted\n2,2,0,solid-uncounted\n",
            0,
        )
        .unwrap();
        assert_eq!(mask.ascii_slices(), "d = 0: 2 solid\n-..\n.#.\n..-\n");
        // SSV = 7 counted cells, GSV = 1.
        assert_eq!(mask.flat_ground_score(), 1.0 / 7.0);
    }

    #[test]
    fn no_counted_cell_scores_zero() {
        let text = "# gtd-mask side=1 height=1\n0,0,0,uncounted\n";
        let mask = GripperMask::from_voxel_csv(text, 0).unwrap();
        assert_eq!(mask.flat_ground_score(), 0.0);
    }
}
