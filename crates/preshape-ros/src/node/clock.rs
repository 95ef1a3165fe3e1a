//! The wall clock as the node reads it.

/// The wall clock, ns since the epoch (0 before 1970): what a cloud's stamp is checked against.
pub(crate) fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}
