//! The exit codes of every feed node's process.

/// A clean stop (duration reached, SIGINT, SIGTERM).
pub const OK: i32 = 0;
/// Middleware or I/O failure.
pub const FAILURE: i32 = 1;
/// Bad arguments or parameters.
pub const USAGE: i32 = 2;
