//! A team's crate: its materials live in `materials/`, and `tests/snapshots.rs` snapshot-tests
//! every permutation of them with `relief::assert_snapshots!` (references in `snapshots/`).
