//! LZF, the compression of PCD `binary_compressed` data: a small, safe decoder and encoder.
//!
//! The format (Marc Lehmann's liblzf) is a sequence of chunks, each led by a control byte `c`:
//! `c < 32` is a literal run of `c + 1` bytes that follow; otherwise `len = c >> 5` (7 means
//! "7 plus the next byte") and a back reference copies `len + 2` bytes starting
//! `((c & 31) << 8 | next byte) + 1` bytes back in the output (the copy may overlap itself).
//!
//! Written here instead of using the `lzf` crate, which is deprecated and contains `unsafe`.
//! The decoder never writes past the size the caller expects and never reads outside the input
//! or the output; every malformed stream is an [`LzfError`]. The encoder's output is plain LZF
//! (tested against the `lzf` crate in both directions).

/// What is wrong with an LZF stream; offsets are into the compressed input.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LzfError {
    /// The stream ends inside a chunk.
    #[error("truncated chunk at byte {at}")]
    Truncated {
        /// Offset of the chunk's control byte.
        at: usize,
    },
    /// A back reference points before the start of the output.
    #[error("back reference at byte {at} reaches {distance} bytes back, only {produced} produced")]
    BadReference {
        /// Offset of the chunk's control byte.
        at: usize,
        /// How far back it reaches.
        distance: usize,
        /// Output bytes so far.
        produced: usize,
    },
    /// The output would exceed the expected size.
    #[error("decompresses past the expected {expected} bytes (chunk at byte {at})")]
    TooLong {
        /// Offset of the chunk's control byte.
        at: usize,
        /// The expected size.
        expected: usize,
    },
    /// The stream ends before the expected size.
    #[error("decompresses to {produced} bytes, {expected} expected")]
    TooShort {
        /// Output bytes produced.
        produced: usize,
        /// The expected size.
        expected: usize,
    },
}

/// Decompresses `input`, which must expand to exactly `expected` bytes.
pub(crate) fn decompress(input: &[u8], expected: usize) -> Result<Vec<u8>, LzfError> {
    let mut out: Vec<u8> = Vec::with_capacity(expected);
    let mut i = 0usize;
    while let Some(&control) = input.get(i) {
        let at = i;
        let c = usize::from(control);
        i += 1;
        if c < 32 {
            let n = c + 1;
            let literal = input.get(i..i + n).ok_or(LzfError::Truncated { at })?;
            if out.len() + n > expected {
                return Err(LzfError::TooLong { at, expected });
            }
            out.extend_from_slice(literal);
            i += n;
        } else {
            let mut len = c >> 5;
            if len == 7 {
                len += usize::from(*input.get(i).ok_or(LzfError::Truncated { at })?);
                i += 1;
            }
            let low = usize::from(*input.get(i).ok_or(LzfError::Truncated { at })?);
            i += 1;
            let distance = ((c & 0x1f) << 8) + low + 1;
            let len = len + 2;
            let produced = out.len();
            let start = produced
                .checked_sub(distance)
                .ok_or(LzfError::BadReference {
                    at,
                    distance,
                    produced,
                })?;
            if produced + len > expected {
                return Err(LzfError::TooLong { at, expected });
            }
            if distance >= len {
                out.extend_from_within(start..start + len);
            } else {
                // Overlapping copy: each byte may be one this copy just wrote.
                for k in start..start + len {
                    let b = out.get(k).copied().ok_or(LzfError::BadReference {
                        at,
                        distance,
                        produced,
                    })?;
                    out.push(b);
                }
            }
        }
    }
    if out.len() != expected {
        return Err(LzfError::TooShort {
            produced: out.len(),
            expected,
        });
    }
    Ok(out)
}

const HASH_BITS: u32 = 14;
const MAX_DISTANCE: usize = 1 << 13;
const MAX_MATCH: usize = 264;

/// Compresses `input` (greedy matching through a hash of the next three bytes).
pub(crate) fn compress(input: &[u8]) -> Vec<u8> {
    fn flush(out: &mut Vec<u8>, literal: &[u8]) {
        for chunk in literal.chunks(32) {
            out.push((chunk.len() - 1) as u8);
            out.extend_from_slice(chunk);
        }
    }
    let mut out = Vec::with_capacity(input.len() + input.len() / 32 + 1);
    let mut table = vec![0usize; 1 << HASH_BITS];
    let hash = |a: u8, b: u8, c: u8| -> usize {
        let v = (u32::from(a) << 16) | (u32::from(b) << 8) | u32::from(c);
        (v.wrapping_mul(2_654_435_761) >> (32 - HASH_BITS)) as usize
    };
    let (mut i, mut literal_start) = (0usize, 0usize);
    while let (Some(&a), Some(&b), Some(&c)) = (input.get(i), input.get(i + 1), input.get(i + 2)) {
        let h = hash(a, b, c);
        let candidate = table.get(h).copied().unwrap_or(0);
        if let Some(slot) = table.get_mut(h) {
            *slot = i + 1;
        }
        if candidate > 0 {
            let r = candidate - 1;
            let distance = i - r;
            if distance <= MAX_DISTANCE && input.get(r..r + 3) == input.get(i..i + 3) {
                let limit = MAX_MATCH.min(input.len() - i);
                let mut len = 3;
                while len < limit && input.get(r + len) == input.get(i + len) {
                    len += 1;
                }
                flush(&mut out, input.get(literal_start..i).unwrap_or_default());
                let (l, d) = (len - 2, distance - 1);
                if l < 7 {
                    out.push(((l << 5) | (d >> 8)) as u8);
                } else {
                    out.push(((7 << 5) | (d >> 8)) as u8);
                    out.push((l - 7) as u8);
                }
                out.push((d & 0xff) as u8);
                i += len;
                literal_start = i;
                continue;
            }
        }
        i += 1;
    }
    flush(&mut out, input.get(literal_start..).unwrap_or_default());
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    fn data() -> impl Strategy<Value = Vec<u8>> {
        prop_oneof![
            proptest::collection::vec(any::<u8>(), 0..2000),
            // Repetitive data, as float columns are: long and overlapping matches.
            (proptest::collection::vec(any::<u8>(), 1..12), 0usize..3000)
                .prop_map(|(unit, n)| unit.iter().copied().cycle().take(n).collect()),
        ]
    }

    proptest! {
        #[test]
        fn round_trip(input in data()) {
            let packed = compress(&input);
            prop_assert_eq!(decompress(&packed, input.len()).unwrap(), input);
        }

        /// Differential: the `lzf` crate decodes our stream and we decode its stream.
        #[test]
        fn agrees_with_the_lzf_crate(input in data()) {
            prop_assume!(!input.is_empty());
            let ours = compress(&input);
            prop_assert_eq!(lzf::decompress(&ours, input.len()).unwrap(), input.clone());
            if let Ok(theirs) = lzf::compress(&input) {
                prop_assert_eq!(decompress(&theirs, input.len()).unwrap(), input);
            }
        }

        /// Arbitrary bytes never panic, never exceed the expected size.
        #[test]
        fn hostile_streams_fail_cleanly(input in proptest::collection::vec(any::<u8>(), 0..300), expected in 0usize..5000) {
            if let Ok(out) = decompress(&input, expected) {
                prop_assert_eq!(out.len(), expected);
            }
        }
    }

    #[test]
    fn malformed_streams_name_the_chunk() {
        assert_eq!(
            decompress(&[5, 1, 2], 6),
            Err(LzfError::Truncated { at: 0 })
        );
        assert_eq!(
            decompress(&[0, 9, 0x20, 4], 5),
            Err(LzfError::BadReference {
                at: 2,
                distance: 5,
                produced: 1
            })
        );
        assert_eq!(
            decompress(&[1, 1, 2], 1),
            Err(LzfError::TooLong { at: 0, expected: 1 })
        );
        assert_eq!(
            decompress(&[0, 7], 3),
            Err(LzfError::TooShort {
                produced: 1,
                expected: 3
            })
        );
        // A run: one literal byte, then 8 copies of it (overlapping reference).
        assert_eq!(decompress(&[0, 7, 0xC0, 0], 9).unwrap(), vec![7; 9]);
        assert!(compress(&[]).is_empty());
    }
}
