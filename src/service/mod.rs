//! The HTTP calculation service (`shaftslam serve`): REST API over the engine, with a result
//! cache, Prometheus metrics, OpenAPI document and interactive docs. See ARCHITECTURE.md,
//! "Service".

pub mod body;
pub mod cache;
pub mod compute;
pub mod config;
pub mod csv;
pub mod docs;
pub mod domain;
pub mod jobs;
pub mod metrics;
pub mod negotiate;
pub mod openapi;
pub mod pool;
pub mod problem;
pub mod redis;
pub mod results;
pub mod routes;
pub mod singleflight;
pub mod startup;
pub mod state;
pub mod studies;
pub mod telemetry;

pub use config::{ServeArgs, Settings};
pub use startup::{run, serve_command};
