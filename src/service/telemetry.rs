//! Structured logs with `tracing`: human-readable lines or one JSON object per line.

use std::io::IsTerminal;

use tracing_subscriber::EnvFilter;

use super::config::{LogFormat, LogSettings};

/// Installs the global tracing subscriber. `RUST_LOG`, when set, overrides `log.level`.
/// Does nothing when a subscriber is already installed (tests start many servers).
pub fn init(settings: &LogSettings) {
    let filter = EnvFilter::try_from_default_env()
        .or_else(|_| EnvFilter::try_new(&settings.level))
        .unwrap_or_else(|_| EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stdout);
    let result = match settings.format {
        LogFormat::Json => {
            builder.json().flatten_event(true).with_current_span(true).with_span_list(false).try_init()
        }
        LogFormat::Human => builder.with_target(false).with_ansi(std::io::stdout().is_terminal()).try_init(),
    };
    // Err only means a subscriber is already installed.
    let _ = result;
}
