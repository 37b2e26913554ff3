//! The `hemobim` command-line program.
fn main() {}
