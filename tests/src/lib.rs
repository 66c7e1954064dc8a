//! Integration tests live in `tests/`; this library holds the paths they share.
