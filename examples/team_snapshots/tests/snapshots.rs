//! Every material under materials/: WGSL, layout and renders at 0 and 60 degrees.

#[test]
fn materials_match_their_snapshots() {
    relief::assert_snapshots!("materials", "snapshots");
}
