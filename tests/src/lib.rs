//! Cross-crate property tests live in `tests/`; this library is empty.
