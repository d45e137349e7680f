//! Image buffers on the wire as one run of bytes each, not as sequences of numbers: serde would otherwise
//! decode a 320 × 240 frame's 230 400 RGB bytes and 76 800 depths one element at a time (0.48 ms a frame,
//! `cargo bench -p convcao-proto --bench codec`). RGB keeps its layout exactly (a length, then the bytes);
//! depth is its f32s little-endian, after the length in bytes.

use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserializer, Serializer};
use std::fmt;

/// `#[serde(with = "raw::bytes")]` for a `Vec<u8>`.
pub mod bytes {
    use super::*;

    pub fn serialize<S: Serializer>(v: &[u8], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(v)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<u8>, D::Error> {
        d.deserialize_byte_buf(ByteBuf)
    }
}

/// `#[serde(with = "raw::f32s")]` for a `Vec<f32>`.
pub mod f32s {
    use super::*;

    pub fn serialize<S: Serializer>(v: &[f32], s: S) -> Result<S::Ok, S::Error> {
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        s.serialize_bytes(&bytes)
    }

    /// Straight from the payload's bytes to the f32s: one pass, no intermediate copy of the bytes.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f32>, D::Error> {
        d.deserialize_bytes(F32s)
    }

    struct F32s;

    impl<'de> Visitor<'de> for F32s {
        type Value = Vec<f32>;

        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a multiple of 4 bytes of little-endian f32s")
        }

        fn visit_bytes<E: de::Error>(self, v: &[u8]) -> Result<Vec<f32>, E> {
            if !v.len().is_multiple_of(4) {
                return Err(E::invalid_length(v.len(), &self));
            }
            Ok(v.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
        }

        fn visit_byte_buf<E: de::Error>(self, v: Vec<u8>) -> Result<Vec<f32>, E> {
            self.visit_bytes(&v)
        }

        /// Self-describing formats (JSON) hand bytes over as a sequence.
        fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Vec<f32>, A::Error> {
            let bytes = ByteBuf.visit_seq(seq)?;
            self.visit_bytes(&bytes)
        }
    }
}

struct ByteBuf;

impl<'de> Visitor<'de> for ByteBuf {
    type Value = Vec<u8>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("bytes")
    }

    fn visit_bytes<E: de::Error>(self, v: &[u8]) -> Result<Vec<u8>, E> {
        Ok(v.to_vec())
    }

    fn visit_byte_buf<E: de::Error>(self, v: Vec<u8>) -> Result<Vec<u8>, E> {
        Ok(v)
    }

    /// Self-describing formats (JSON) hand bytes over as a sequence.
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<u8>, A::Error> {
        let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1 << 20));
        while let Some(b) = seq.next_element()? {
            out.push(b);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Depth(#[serde(with = "super::f32s")] Vec<f32>);

    const CONFIG: bincode::config::Configuration = bincode::config::standard();

    #[test]
    fn depths_come_back_bit_for_bit_through_bincode_and_json() {
        let depth = Depth(vec![0.0, -1.5, 3.25e-7, f32::MAX, 1e30, 7.0]);
        let bytes = bincode::serde::encode_to_vec(&depth, CONFIG).unwrap();
        assert_eq!(bytes.len(), 1 + 4 * 6, "a length and the f32s, nothing per element");
        let (back, read): (Depth, usize) = bincode::serde::borrow_decode_from_slice(&bytes, CONFIG).unwrap();
        assert_eq!((back, read), (depth, bytes.len()));
        let owned: (Depth, usize) = bincode::serde::decode_from_slice(&bytes, CONFIG).unwrap();
        assert_eq!(owned.0.0, vec![0.0, -1.5, 3.25e-7, f32::MAX, 1e30, 7.0]);
        let json = serde_json::to_string(&Depth(vec![1.0, 2.5])).unwrap();
        assert_eq!(serde_json::from_str::<Depth>(&json).unwrap(), Depth(vec![1.0, 2.5]));
    }

    #[test]
    fn a_length_that_is_not_whole_f32s_is_refused() {
        // A byte string of 5 bytes: one f32 and a stray byte.
        let bytes = [5u8, 0, 0, 128, 63, 9];
        let e = bincode::serde::borrow_decode_from_slice::<Depth, _>(&bytes, CONFIG).unwrap_err();
        assert!(e.to_string().contains("multiple of 4"), "{e}");
        assert!(serde_json::from_str::<Depth>("[0,0,128,63,9]").is_err());
    }
}
