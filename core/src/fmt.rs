//! Logging shim: forwards to `defmt` (firmware) or `log` (host) by feature, and compiles to nothing
//! with neither. defmt calls are compiled only for bare-metal targets, where a global logger
//! exists; a host build with the `defmt` feature still links.
#![allow(unused_macros)]

macro_rules! log_at {
    ($defmt:ident, $log:ident, $s:literal $(, $x:expr)* $(,)?) => {{
        #[cfg(all(feature = "defmt", target_os = "none"))]
        ::defmt::$defmt!($s $(, $x)*);
        #[cfg(feature = "log")]
        ::log::$log!($s $(, $x)*);
        #[cfg(not(any(feature = "log", all(feature = "defmt", target_os = "none"))))]
        {
            let _ = ($(&$x),*);
        }
    }};
}

macro_rules! debug {
    ($($t:tt)*) => { log_at!(debug, debug, $($t)*) };
}

macro_rules! info {
    ($($t:tt)*) => { log_at!(info, info, $($t)*) };
}

macro_rules! warn {
    ($($t:tt)*) => { log_at!(warn, warn, $($t)*) };
}
