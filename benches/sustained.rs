//! Benchmarks of sustained slamming (filled in below).
fn main() {}
