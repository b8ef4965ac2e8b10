//! One convention for errors across the crate, and the printer that goes with it.
//!
//! Every error is a `thiserror` type. A variant that wraps a cause returns it from
//! [`std::error::Error::source`] (a `#[source]` or `#[from]` field) and does **not** also
//! format it in its own message: the message says what failed and where (file, row, field,
//! index), the chain says why. [`error_chain`] (like `anyhow`'s `{:#}`, which the command line
//! uses) joins the two, so nothing is printed twice and nothing is lost.
//! `scripts/check-error-sources.py` (run by CI) fails on a variant that prints its own source.

/// An error and its sources, `: `-separated, as `anyhow` prints them with `{:#}`: what the
/// node logs for a failed step, and what the tests compare.
///
/// # Examples
/// ```
/// use myolattice::error_chain;
/// use myolattice::model::ModelError;
/// let e = ModelError::Io {
///     path: "m.yaml".into(),
///     source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
/// };
/// // the message names the file; the chain adds the cause once
/// assert_eq!(e.to_string(), "m.yaml");
/// assert_eq!(error_chain(&e), "m.yaml: no such file");
/// ```
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cur = c.source();
    }
    s
}
