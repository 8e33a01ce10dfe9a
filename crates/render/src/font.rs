//! A tiny built-in 5×7 bitmap font: digits, upper-case letters, `.`, `-`, `:`, `/`, `m` and
//! space — enough for legends, scale bars and target ranks without a font dependency.

/// Glyph cell width in font pixels (5 columns + 1 spacing).
pub const ADVANCE: u32 = 6;
/// Glyph height in font pixels.
pub const HEIGHT: u32 = 7;

/// Rows of a glyph, top first, `#` = ink. `None` for characters the font lacks.
#[rustfmt::skip]
fn glyph(c: char) -> Option<[&'static str; 7]> {
    Some(match c {
        '0' => [" ### ", "#   #", "#  ##", "# # #", "##  #", "#   #", " ### "],
        '1' => ["  #  ", " ##  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "],
        '2' => [" ### ", "#   #", "    #", "   # ", "  #  ", " #   ", "#####"],
        '3' => ["#####", "   # ", "  #  ", "   # ", "    #", "#   #", " ### "],
        '4' => ["   # ", "  ## ", " # # ", "#  # ", "#####", "   # ", "   # "],
        '5' => ["#####", "#    ", "#### ", "    #", "    #", "#   #", " ### "],
        '6' => ["  ## ", " #   ", "#    ", "#### ", "#   #", "#   #", " ### "],
        '7' => ["#####", "    #", "   # ", "  #  ", " #   ", " #   ", " #   "],
        '8' => [" ### ", "#   #", "#   #", " ### ", "#   #", "#   #", " ### "],
        '9' => [" ### ", "#   #", "#   #", " ####", "    #", "   # ", " ##  "],
        'A' => [" ### ", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"],
        'B' => ["#### ", "#   #", "#   #", "#### ", "#   #", "#   #", "#### "],
        'C' => [" ### ", "#   #", "#    ", "#    ", "#    ", "#   #", " ### "],
        'D' => ["###  ", "#  # ", "#   #", "#   #", "#   #", "#  # ", "###  "],
        'E' => ["#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#####"],
        'F' => ["#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#    "],
        'G' => [" ### ", "#   #", "#    ", "# ###", "#   #", "#   #", " ####"],
        'H' => ["#   #", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"],
        'I' => [" ### ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "],
        'J' => ["  ###", "   # ", "   # ", "   # ", "   # ", "#  # ", " ##  "],
        'K' => ["#   #", "#  # ", "# #  ", "##   ", "# #  ", "#  # ", "#   #"],
        'L' => ["#    ", "#    ", "#    ", "#    ", "#    ", "#    ", "#####"],
        'M' => ["#   #", "## ##", "# # #", "# # #", "#   #", "#   #", "#   #"],
        'N' => ["#   #", "#   #", "##  #", "# # #", "#  ##", "#   #", "#   #"],
        'O' => [" ### ", "#   #", "#   #", "#   #", "#   #", "#   #", " ### "],
        'P' => ["#### ", "#   #", "#   #", "#### ", "#    ", "#    ", "#    "],
        'Q' => [" ### ", "#   #", "#   #", "#   #", "# # #", "#  # ", " ## #"],
        'R' => ["#### ", "#   #", "#   #", "#### ", "# #  ", "#  # ", "#   #"],
        'S' => [" ####", "#    ", "#    ", " ### ", "    #", "    #", "#### "],
        'T' => ["#####", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  "],
        'U' => ["#   #", "#   #", "#   #", "#   #", "#   #", "#   #", " ### "],
        'V' => ["#   #", "#   #", "#   #", "#   #", "#   #", " # # ", "  #  "],
        'W' => ["#   #", "#   #", "#   #", "# # #", "# # #", "# # #", " # # "],
        'X' => ["#   #", "#   #", " # # ", "  #  ", " # # ", "#   #", "#   #"],
        'Y' => ["#   #", "#   #", "#   #", " # # ", "  #  ", "  #  ", "  #  "],
        'Z' => ["#####", "    #", "   # ", "  #  ", " #   ", "#    ", "#####"],
        'm' => ["     ", "     ", "## # ", "# # #", "# # #", "# # #", "# # #"],
        '.' => ["     ", "     ", "     ", "     ", "     ", " ##  ", " ##  "],
        '-' => ["     ", "     ", "     ", " ### ", "     ", "     ", "     "],
        ':' => ["     ", " ##  ", " ##  ", "     ", " ##  ", " ##  ", "     "],
        '/' => ["    #", "    #", "   # ", "  #  ", " #   ", "#    ", "#    "],
        '_' => ["     ", "     ", "     ", "     ", "     ", "     ", "#####"],
        ' ' => ["     "; 7],
        _ => return None,
    })
}

/// Whether font pixel (`col`, `row`) of `c` is ink. Lower-case letters other than `m` use
/// their upper-case glyph; unknown characters are blank.
#[must_use]
pub fn ink(c: char, col: u32, row: u32) -> bool {
    let c = if c == 'm' { c } else { c.to_ascii_uppercase() };
    glyph(c)
        .and_then(|rows| rows.get(row as usize).copied())
        .and_then(|line| line.as_bytes().get(col as usize).copied())
        .is_some_and(|byte| byte == b'#')
}

/// Width in font pixels of `text` (no trailing spacing).
#[must_use]
pub fn text_width(text: &str) -> u32 {
    let n = u32::try_from(text.chars().count()).unwrap_or(u32::MAX);
    n.saturating_mul(ADVANCE).saturating_sub(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_glyph_is_5_by_7() {
        for c in "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZm.-:/_ ".chars() {
            let rows = glyph(c).unwrap();
            assert!(rows.iter().all(|r| r.len() == 5), "{c}");
        }
        assert!(glyph('?').is_none());
    }

    #[test]
    fn ink_reads_the_bitmap() {
        assert!(ink('1', 2, 0));
        assert!(!ink('1', 0, 0));
        assert!(ink('l', 0, 6)); // lower case maps to upper case
        assert!(!ink('#', 0, 0));
        assert!(!ink('1', 9, 9));
        assert_eq!(text_width("10"), 11);
        assert_eq!(text_width(""), 0);
    }
}
