//! Pure functions over results: fragments, statistics, breakage measures.
