//! Raw CDR payloads through rustdds: the node decodes and encodes messages with `gtd-ros`
//! (hostile-input checks, field-named errors) instead of letting the DDS layer deserialize.

use std::convert::Infallible;

use rustdds::no_key::{Decode, DefaultDecoder, DeserializerAdapter, SerializerAdapter};
use rustdds::RepresentationIdentifier;

/// A serialized message as `gtd-ros` reads and writes it: the 4-byte encapsulation header
/// (`CDR_LE` / `CDR_BE`, options) followed by the plain CDR body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CdrPayload(pub Vec<u8>);

/// The rustdds adapter passing [`CdrPayload`]s through untouched.
#[derive(Debug)]
pub struct RawCdr;

/// The decoder of [`RawCdr`] (no state).
#[derive(Debug, Clone, Copy)]
pub struct RawDecoder;

impl DeserializerAdapter<CdrPayload> for RawCdr {
    type Error = Infallible;
    type Decoded = CdrPayload;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[
            RepresentationIdentifier::CDR_LE,
            RepresentationIdentifier::CDR_BE,
        ]
    }

    fn transform_decoded(decoded: CdrPayload) -> CdrPayload {
        decoded
    }
}

impl<'de> Decode<'de, CdrPayload> for RawDecoder {
    type Error = Infallible;

    fn decode_bytes(
        self,
        input_bytes: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<CdrPayload, Infallible> {
        Ok(CdrPayload(with_header(encoding.to_bytes(), input_bytes)))
    }
}

impl DefaultDecoder<CdrPayload> for RawCdr {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

impl SerializerAdapter<CdrPayload> for RawCdr {
    type Error = Infallible;

    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }

    fn to_bytes(value: &CdrPayload) -> Result<rustdds::bytes::Bytes, Infallible> {
        // rustdds writes the encapsulation header itself (from `output_encoding`).
        Ok(rustdds::bytes::Bytes::copy_from_slice(body(&value.0)))
    }
}

/// The payload `gtd-ros` decodes: `representation` (2 bytes), zero options, then `body`.
pub fn with_header(representation: [u8; 2], body: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&representation);
    out.extend_from_slice(&[0, 0]);
    out.extend_from_slice(body);
    out
}

/// The CDR body of an encoded message (after its 4-byte encapsulation header).
pub fn body(payload: &[u8]) -> &[u8] {
    payload.get(4..).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use gtd_ros::msg::{Header, Time};
    use proptest::prelude::*;

    #[test]
    fn decoder_restores_the_payload_gtd_ros_reads() {
        let h = Header {
            stamp: Time { sec: 7, nanosec: 9 },
            frame_id: "lidar".into(),
        };
        let encoded = gtd_ros::to_cdr(&h, "header").unwrap();
        let out = RawCdr::to_bytes(&CdrPayload(encoded.clone())).unwrap();
        assert_eq!(&out[..], &encoded[4..]);
        let back = RawDecoder
            .decode_bytes(&out, RawCdr::output_encoding())
            .unwrap();
        assert_eq!(back.0, encoded);
        let h2: Header = gtd_ros::from_cdr_owned(&back.0, "header").unwrap();
        assert_eq!(h2, h);
    }

    proptest! {
        #[test]
        fn header_then_body_round_trips(rep in any::<[u8; 2]>(), b in proptest::collection::vec(any::<u8>(), 0..64)) {
            let p = with_header(rep, &b);
            prop_assert_eq!(p.len(), b.len() + 4);
            prop_assert_eq!(&p[..2], &rep[..]);
            prop_assert_eq!(body(&p), &b[..]);
        }
    }
}
