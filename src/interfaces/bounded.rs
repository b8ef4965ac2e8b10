//! Bounded decoding of the messages the node subscribes to.
//!
//! A peer may send a sequence of 10⁷ elements or a string of megabytes. The fields the node
//! reads are decoded through these functions (`#[serde(deserialize_with = ...)]`): decoding
//! stops with an error at the first element beyond the cap, so neither the work nor the
//! memory of a decode grows with what the peer claims. Serialization is unchanged.
//!
//! | field kind | cap |
//! |---|---|
//! | string ([`string`]) | [`MAX_STRING_BYTES`] bytes |
//! | sequence of values ([`seq`]) | [`MAX_SEQUENCE_LEN`] elements |
//! | sequence of strings ([`strings`]) | [`MAX_STRINGS`] elements of [`MAX_STRING_BYTES`] bytes |
//!
//! # Examples
//! ```
//! use myolattice::interfaces::std_msgs::Float64MultiArray;
//! let mut m = Float64MultiArray::default();
//! m.data = vec![0.5; myolattice::interfaces::bounded::MAX_SEQUENCE_LEN + 1];
//! let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&m).unwrap();
//! let r = cdr_encoding::from_bytes::<Float64MultiArray, byteorder::LittleEndian>(&bytes);
//! assert!(r.is_err());
//! m.data.truncate(3);
//! let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&m).unwrap();
//! let (back, _) = cdr_encoding::from_bytes::<Float64MultiArray, byteorder::LittleEndian>(&bytes).unwrap();
//! assert_eq!(back.data, vec![0.5; 3]);
//! ```

use serde::de::{Deserialize, Deserializer, Error, SeqAccess, Visitor};
use std::marker::PhantomData;

/// Longest string decoded (bytes).
pub const MAX_STRING_BYTES: usize = 4096;
/// Longest sequence of values decoded (elements; 512 KB of doubles).
pub const MAX_SEQUENCE_LEN: usize = 65_536;
/// Longest sequence of strings decoded (elements).
pub const MAX_STRINGS: usize = 1024;

struct StrVisitor;

impl Visitor<'_> for StrVisitor {
    type Value = String;
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "a string of at most {MAX_STRING_BYTES} bytes")
    }
    fn visit_str<E: Error>(self, v: &str) -> Result<String, E> {
        if v.len() > MAX_STRING_BYTES {
            return Err(E::custom(format!(
                "string of {} bytes refused (at most {MAX_STRING_BYTES})",
                v.len()
            )));
        }
        Ok(v.to_string())
    }
    fn visit_string<E: Error>(self, v: String) -> Result<String, E> {
        self.visit_str(&v)
    }
}

/// A string of at most [`MAX_STRING_BYTES`] bytes.
///
/// Use it as `#[serde(deserialize_with = "...::bounded::string")]`.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::bounded::{self, MAX_STRING_BYTES};
/// use serde::{Deserialize, Serialize};
/// #[derive(Serialize, Deserialize)]
/// struct Named {
///     #[serde(deserialize_with = "bounded::string")]
///     name: String,
/// }
/// let enc = |n: usize| {
///     cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&Named { name: "x".repeat(n) }).unwrap()
/// };
/// let dec = |b: &[u8]| cdr_encoding::from_bytes::<Named, byteorder::LittleEndian>(b);
/// // Exactly at the cap decodes; one byte more is refused.
/// assert_eq!(dec(&enc(MAX_STRING_BYTES)).unwrap().0.name.len(), MAX_STRING_BYTES);
/// assert!(dec(&enc(MAX_STRING_BYTES + 1)).is_err());
/// ```
pub fn string<'de, D: Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    d.deserialize_string(StrVisitor)
}

/// A wrapper that decodes a string through [`string`].
struct BoundedString(String);

impl<'de> Deserialize<'de> for BoundedString {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        string(d).map(BoundedString)
    }
}

struct SeqVisitor<T>(PhantomData<T>, usize);

impl<'de, T: Deserialize<'de>> Visitor<'de> for SeqVisitor<T> {
    type Value = Vec<T>;
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "a sequence of at most {} elements", self.1)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
        let max = self.1;
        let refuse = || A::Error::custom(format!("sequence of more than {max} elements refused"));
        if seq.size_hint().is_some_and(|n| n > max) {
            return Err(refuse());
        }
        let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(64));
        while let Some(x) = seq.next_element()? {
            if out.len() == max {
                return Err(refuse());
            }
            out.push(x);
        }
        Ok(out)
    }
}

/// A sequence of at most [`MAX_SEQUENCE_LEN`] elements.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::bounded::{self, MAX_SEQUENCE_LEN};
/// use serde::{Deserialize, Serialize};
/// #[derive(Serialize, Deserialize)]
/// struct Samples {
///     #[serde(deserialize_with = "bounded::seq")]
///     v: Vec<u8>,
/// }
/// let enc = |n: usize| {
///     cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&Samples { v: vec![7; n] }).unwrap()
/// };
/// let dec = |b: &[u8]| cdr_encoding::from_bytes::<Samples, byteorder::LittleEndian>(b);
/// let (at_cap, _) = dec(&enc(MAX_SEQUENCE_LEN)).unwrap();
/// assert!(at_cap.v.len() == MAX_SEQUENCE_LEN && at_cap.v.iter().all(|&x| x == 7));
/// assert!(dec(&enc(MAX_SEQUENCE_LEN + 1)).is_err());
/// ```
pub fn seq<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Vec<T>, D::Error> {
    d.deserialize_seq(SeqVisitor::<T>(PhantomData, MAX_SEQUENCE_LEN))
}

/// A sequence of at most [`MAX_STRINGS`] strings of at most [`MAX_STRING_BYTES`] bytes.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::bounded::{self, MAX_STRINGS, MAX_STRING_BYTES};
/// use serde::{Deserialize, Serialize};
/// #[derive(Serialize, Deserialize)]
/// struct Names {
///     #[serde(deserialize_with = "bounded::strings")]
///     names: Vec<String>,
/// }
/// let enc = |names: Vec<String>| {
///     cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&Names { names }).unwrap()
/// };
/// let dec = |b: &[u8]| cdr_encoding::from_bytes::<Names, byteorder::LittleEndian>(b);
/// let ok = vec!["soleus".to_string(); MAX_STRINGS];
/// assert_eq!(dec(&enc(ok.clone())).unwrap().0.names, ok);
/// // Too many elements, or one element too long: both refused.
/// assert!(dec(&enc(vec![String::new(); MAX_STRINGS + 1])).is_err());
/// assert!(dec(&enc(vec!["y".repeat(MAX_STRING_BYTES + 1)])).is_err());
/// ```
pub fn strings<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<String>, D::Error> {
    let v: Vec<BoundedString> =
        d.deserialize_seq(SeqVisitor::<BoundedString>(PhantomData, MAX_STRINGS))?;
    Ok(v.into_iter().map(|s| s.0).collect())
}
