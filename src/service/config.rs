//! Settings of the HTTP service: `config/default.toml` (compiled in), an optional file given
//! with `--config`, environment variables `SHAFTSLAM__SECTION__KEY`, then `--bind`.

use std::path::PathBuf;

use figment::providers::{Env, Format, Toml};
use figment::Figment;
use serde::{Deserialize, Serialize};

use super::domain::Limits;

/// The default settings file, compiled into the binary.
pub const DEFAULT_TOML: &str = include_str!("../../config/default.toml");

/// Prefix of the environment variables that override settings (`SHAFTSLAM__SERVER__BIND`).
pub const ENV_PREFIX: &str = "SHAFTSLAM__";

/// Command-line arguments of `shaftslam serve`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ServeArgs {
    /// Settings file (TOML) layered over the built-in defaults of config/default.toml.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Address to listen on, e.g. 127.0.0.1:8080 or 0.0.0.0:8080 (wins over every other layer).
    #[arg(long, value_name = "ADDR")]
    pub bind: Option<String>,
}

/// All settings of the service; see config/default.toml for what each one means.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    pub server: ServerSettings,
    pub http2: Http2Settings,
    pub pool: PoolSettings,
    pub cache: CacheSettings,
    pub limits: LimitSettings,
    pub cors: CorsSettings,
    pub log: LogSettings,
    pub studies: StudySettings,
    pub jobs: JobSettings,
    pub sustained: SustainedRunSettings,
    pub redis: RedisSettings,
}

/// `[redis]`: the shared store of a deployment of several replicas (empty `url`: none).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RedisSettings {
    pub url: String,
    pub key_prefix: String,
    pub cache_ttl_s: u64,
    pub chunk_events: usize,
    pub visibility_timeout_s: u64,
    pub claim_ttl_s: u64,
    pub timeout_ms: u64,
    pub retry_after_s: u64,
}

impl RedisSettings {
    /// Whether a shared store is configured.
    pub fn enabled(&self) -> bool {
        !self.url.is_empty()
    }

    /// How long a synchronous study's computation is claimed across replicas (none without a
    /// shared store).
    pub fn claim_ttl(&self) -> Option<std::time::Duration> {
        self.enabled().then(|| std::time::Duration::from_secs(self.claim_ttl_s))
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StudySettings {
    pub max_events: usize,
    pub max_sync_events: usize,
    pub threads: usize,
    pub nice: i32,
    pub max_concurrent: usize,
    pub retry_after_s: u64,
    pub max_p_values: usize,
    pub max_grid_points: usize,
    pub max_parameter_values: usize,
    pub max_scan_points: usize,
}

/// Bounds of one sustained-slamming run (`[sustained]`; history points and Fourier terms
/// come from `[limits]`, as for a case).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SustainedRunSettings {
    pub max_spans: f64,
    pub max_contacts: usize,
    pub max_contacts_per_span: f64,
    pub max_steps: usize,
    pub max_steps_per_span: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JobSettings {
    pub max_active: usize,
    pub max_running: usize,
    pub threads: usize,
    pub nice: i32,
    pub retry_after_s: u64,
    pub data_dir: PathBuf,
    pub keep_finished: usize,
    pub keep_finished_s: u64,
    pub keep_finished_bytes: u64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ServerSettings {
    pub bind: String,
    pub worker_threads: usize,
    pub body_limit_bytes: usize,
    pub request_timeout_ms: u64,
    pub header_read_timeout_ms: u64,
    pub shutdown_grace_s: u64,
}

/// HTTP/2 without TLS (h2c, prior knowledge): off by default, see `[http2]` in
/// config/default.toml for why and for what each limit bounds.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Http2Settings {
    pub enabled: bool,
    pub max_concurrent_streams: u32,
    pub keep_alive_interval_ms: u64,
    pub keep_alive_timeout_ms: u64,
    pub max_header_list_bytes: u32,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PoolSettings {
    pub size: usize,
    pub queue: usize,
    pub retry_after_s: u64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CacheSettings {
    pub max_bytes: u64,
    pub idle_timeout_s: u64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LimitSettings {
    pub max_history_points: usize,
    pub max_spans: f64,
    pub max_fourier_terms: usize,
    pub max_steps: usize,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CorsSettings {
    pub allowed_origins: Vec<String>,
    pub max_age_s: u64,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum LogFormat {
    Human,
    Json,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LogSettings {
    pub format: LogFormat,
    pub level: String,
}

/// Settings that could not be loaded.
#[derive(Debug)]
pub struct ConfigError(String);

impl std::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "configuration: {}", self.0)
    }
}

impl std::error::Error for ConfigError {}

impl From<figment::Error> for ConfigError {
    fn from(e: figment::Error) -> Self {
        ConfigError(e.to_string())
    }
}

impl Settings {
    /// The built-in defaults (config/default.toml), ignoring the environment.
    pub fn defaults() -> Settings {
        Figment::from(Toml::string(DEFAULT_TOML)).extract().expect("config/default.toml is valid")
    }

    /// Layers defaults, `--config`, environment and `--bind` as `shaftslam serve` does.
    pub fn load(args: &ServeArgs) -> Result<Settings, ConfigError> {
        Self::load_from(args, Env::prefixed(ENV_PREFIX).split("__"))
    }

    fn load_from(args: &ServeArgs, env: Env) -> Result<Settings, ConfigError> {
        let mut figment = Figment::from(Toml::string(DEFAULT_TOML));
        if let Some(path) = &args.config {
            if !path.is_file() {
                return Err(ConfigError(format!("settings file {} does not exist", path.display())));
            }
            figment = figment.merge(Toml::file_exact(path));
        }
        let mut settings: Settings = figment.merge(env).extract()?;
        if let Some(bind) = &args.bind {
            settings.server.bind = bind.clone();
        }
        settings.validate()?;
        Ok(settings)
    }

    fn validate(&self) -> Result<(), ConfigError> {
        if self.server.body_limit_bytes == 0 {
            return Err(ConfigError("server.body_limit_bytes must be > 0".into()));
        }
        if self.server.request_timeout_ms == 0 {
            return Err(ConfigError("server.request_timeout_ms must be > 0".into()));
        }
        let h2 = &self.http2;
        if h2.max_concurrent_streams == 0 {
            return Err(ConfigError("http2.max_concurrent_streams must be > 0".into()));
        }
        if h2.keep_alive_interval_ms == 0 || h2.keep_alive_timeout_ms == 0 {
            // The pings are the only bound on a stalled HTTP/2 connection: no "off".
            return Err(ConfigError(
                "http2.keep_alive_interval_ms and keep_alive_timeout_ms must be > 0".into(),
            ));
        }
        if h2.max_header_list_bytes < 1024 {
            return Err(ConfigError("http2.max_header_list_bytes must be >= 1024".into()));
        }
        if self.cache.max_bytes == 0 {
            return Err(ConfigError("cache.max_bytes must be > 0".into()));
        }
        if self.studies.max_concurrent == 0 {
            return Err(ConfigError("studies.max_concurrent must be > 0".into()));
        }
        if self.studies.max_sync_events > self.studies.max_events {
            return Err(ConfigError("studies.max_sync_events must be <= studies.max_events".into()));
        }
        for (name, nice) in [("studies.nice", self.studies.nice), ("jobs.nice", self.jobs.nice)] {
            if !(0..=19).contains(&nice) {
                return Err(ConfigError(format!("{name} must be from 0 to 19")));
            }
        }
        if self.jobs.keep_finished == 0 {
            return Err(ConfigError("jobs.keep_finished must be > 0".into()));
        }
        if self.jobs.max_running == 0 {
            return Err(ConfigError("jobs.max_running must be > 0".into()));
        }
        if self.limits.max_spans.is_nan() || self.limits.max_spans <= 0.0 {
            return Err(ConfigError("limits.max_spans must be > 0".into()));
        }
        let r = &self.redis;
        if r.enabled() {
            if r.chunk_events == 0 || r.visibility_timeout_s == 0 || r.claim_ttl_s == 0 || r.timeout_ms == 0 {
                return Err(ConfigError(
                    "redis.chunk_events, visibility_timeout_s, claim_ttl_s and timeout_ms must be > 0".into(),
                ));
            }
            if r.key_prefix.is_empty() || r.key_prefix.contains(char::is_whitespace) {
                return Err(ConfigError("redis.key_prefix must be a non-empty word".into()));
            }
        }
        for origin in &self.cors.allowed_origins {
            if origin != "*" && http::HeaderValue::from_str(origin).is_err() {
                return Err(ConfigError(format!("cors.allowed_origins: bad origin {origin:?}")));
            }
        }
        if self.cors.allowed_origins.len() > 1 && self.cors.allowed_origins.iter().any(|o| o == "*") {
            return Err(ConfigError("cors.allowed_origins: \"*\" must stand alone".into()));
        }
        Ok(())
    }

    /// Blocking-pool threads actually used (`pool.size`, 0 meaning one per core).
    pub fn pool_size(&self) -> usize {
        if self.pool.size == 0 {
            cores()
        } else {
            self.pool.size
        }
    }

    /// Async worker threads actually used (`server.worker_threads`, 0 meaning one per core).
    pub fn worker_threads(&self) -> usize {
        if self.server.worker_threads == 0 {
            cores()
        } else {
            self.server.worker_threads
        }
    }

    /// The engine's work bounds.
    pub fn engine_limits(&self) -> Limits {
        Limits {
            max_history_points: self.limits.max_history_points,
            max_spans: self.limits.max_spans,
            max_fourier_terms: self.limits.max_fourier_terms,
            max_steps: self.limits.max_steps,
        }
    }
}

impl Settings {
    /// The bounds of one study (events per study from `studies.max_events`).
    pub fn study_limits(&self) -> crate::studies::StudyLimits {
        let st = &self.studies;
        crate::studies::StudyLimits {
            case: self.engine_limits(),
            max_events: st.max_events,
            max_p_values: st.max_p_values,
            max_grid_points: st.max_grid_points,
            max_parameter_values: st.max_parameter_values,
            max_scan_points: st.max_scan_points,
        }
    }

    /// The bounds of one sustained-slamming run (`[sustained]`, with `[limits]`' history points
    /// and Fourier terms).
    pub fn sustained_limits(&self) -> crate::sustained::SustainedLimits {
        crate::sustained::SustainedLimits {
            max_spans: self.sustained.max_spans,
            max_contacts: self.sustained.max_contacts,
            max_contacts_per_span: self.sustained.max_contacts_per_span,
            max_steps: self.sustained.max_steps,
            max_steps_per_span: self.sustained.max_steps_per_span,
            max_history_points: self.limits.max_history_points,
            max_fourier_terms: self.limits.max_fourier_terms,
            max_study_events: self.studies.max_events,
            ..crate::sustained::SustainedLimits::default()
        }
    }

    /// Threads of the pool of synchronous studies (`studies.threads`; 0 meaning all cores but
    /// one, at least one: see `study_pool_default`).
    pub fn study_threads(&self) -> usize {
        match self.studies.threads {
            0 => study_pool_default(),
            n => n,
        }
    }

    /// Threads of the pool of jobs (`jobs.threads`; 0 as for `studies.threads`).
    pub fn job_threads(&self) -> usize {
        match self.jobs.threads {
            0 => study_pool_default(),
            n => n,
        }
    }
}

/// Default size of a study or job pool: one thread fewer than the cores (at least one), so
/// that a study alone never has every core; with the lower priority of study threads
/// (`studies.nice`) this kept single-case latency closest to that of an idle server
/// (BENCHMARKS.md, "Single cases while studies run"). The price is study throughput on an
/// otherwise idle server (half on two cores); set the threads to the core count to choose
/// throughput instead.
fn study_pool_default() -> usize {
    cores().saturating_sub(1).max(1)
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

#[cfg(test)]
#[allow(clippy::result_large_err)]
mod tests {
    use super::*;

    #[test]
    fn defaults_parse_and_serve_on_8080() {
        let s = Settings::defaults();
        assert_eq!(s.server.bind, "127.0.0.1:8080");
        assert_eq!(s.log.format, LogFormat::Human);
        s.validate().unwrap();
    }

    #[test]
    fn env_and_flags_override() {
        figment::Jail::expect_with(|jail| {
            jail.set_env("SHAFTSLAM__SERVER__BIND", "0.0.0.0:9000");
            jail.set_env("SHAFTSLAM__POOL__SIZE", "3");
            jail.set_env("SHAFTSLAM__LOG__FORMAT", "json");
            jail.set_env("SHAFTSLAM__CORS__ALLOWED_ORIGINS", "[\"https://a.example\"]");
            jail.create_file("extra.toml", "[cache]\nmax_bytes = 1000\n")?;
            let args = ServeArgs { config: Some("extra.toml".into()), bind: None };
            let s = Settings::load(&args).map_err(|e| e.to_string())?;
            assert_eq!(s.server.bind, "0.0.0.0:9000");
            assert_eq!(s.pool.size, 3);
            assert_eq!(s.cache.max_bytes, 1000);
            assert_eq!(s.log.format, LogFormat::Json);
            assert_eq!(s.cors.allowed_origins, vec!["https://a.example".to_string()]);
            let args = ServeArgs { config: None, bind: Some("127.0.0.1:1".into()) };
            let s = Settings::load(&args).map_err(|e| e.to_string())?;
            assert_eq!(s.server.bind, "127.0.0.1:1");
            Ok(())
        });
    }

    #[test]
    fn unknown_keys_are_rejected() {
        figment::Jail::expect_with(|jail| {
            jail.create_file("bad.toml", "[server]\nbnid = \"x\"\n")?;
            let args = ServeArgs { config: Some("bad.toml".into()), bind: None };
            let err = Settings::load(&args).unwrap_err().to_string();
            assert!(err.contains("bnid"), "{err}");
            Ok(())
        });
    }
}
