//! # knack-host
#![forbid(unsafe_code)]
