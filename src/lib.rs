//! shaftslam: slamming of mine-shaft skips (see ARCHITECTURE.md).
pub mod service;
