//! The `relief` command-line tool.
fn main() {}
