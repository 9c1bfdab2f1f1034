//! The shared store of a deployment of several replicas (`[redis] url`): Redis (or Valkey)
//! holds the result cache ([`cache::RedisCache`]), the job records, progress and results
//! ([`jobs::RedisJobs`]) and the work queue of jobs' chunks ([`queue`]), so that every
//! replica pointed at it answers for any result or job and helps compute every job.
//!
//! [`Shared`] is the link: connections (the `redis` crate's reconnecting
//! `ConnectionManager`), the key layout, and whether Redis answers. Redis lost while
//! serving is a state, not an error at each call site: a background task pings it every
//! [`HEALTH_INTERVAL`] and the commands record each failure, so that while it is down the
//! cache answers "miss" at once and the job routes 503 at once (no request waits for a
//! timeout), and everything resumes when it answers again.

pub mod cache;
pub mod jobs;
pub mod queue;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use redis::aio::{ConnectionManager, ConnectionManagerConfig};
use redis::{FromRedisValue, RedisResult};

use super::config::RedisSettings;
use super::metrics::{Metrics, RedisLabels};

/// How often the link checks that Redis answers.
pub const HEALTH_INTERVAL: Duration = Duration::from_millis(500);

/// The link to the shared store (cheap to clone).
#[derive(Clone)]
pub struct Shared(Arc<Inner>);

pub struct Inner {
    /// For every command but the queue's blocking reads.
    commands: ConnectionManager,
    /// The URL, for messages (the password, if any, left out).
    pub url: String,
    pub settings: RedisSettings,
    up: AtomicBool,
    metrics: Arc<Metrics>,
}

impl std::ops::Deref for Shared {
    type Target = Inner;
    fn deref(&self) -> &Inner {
        &self.0
    }
}

/// Redis could not be reached at start-up.
#[derive(Debug)]
pub struct ConnectError(pub String);

impl std::fmt::Display for ConnectError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ConnectError {}

/// The URL without a password, for messages and logs.
fn redacted(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(scheme), Some(at)) if at > scheme => format!("{}://***@{}", &url[..scheme], &url[at + 1..]),
        _ => url.to_string(),
    }
}

/// A reconnecting connection to `settings.url`, its commands timing out after `timeout`.
async fn connection(settings: &RedisSettings, timeout: Duration) -> RedisResult<ConnectionManager> {
    let client = redis::Client::open(settings.url.as_str())?;
    let config = ConnectionManagerConfig::new()
        .set_connection_timeout(Some(Duration::from_millis(settings.timeout_ms)))
        .set_response_timeout(Some(timeout))
        // Reconnection is retried by the next command, not inside this one: a command
        // fails within the time limit while Redis is away.
        .set_number_of_retries(1)
        .set_max_delay(Duration::from_millis(settings.timeout_ms));
    ConnectionManager::new_with_config(client, config).await
}

impl Shared {
    /// Connects to `settings.url` (an error naming the URL if Redis does not answer) and
    /// starts the health check.
    pub async fn connect(settings: &RedisSettings, metrics: Arc<Metrics>) -> Result<Shared, ConnectError> {
        let url = redacted(&settings.url);
        let fail = |e: redis::RedisError| {
            ConnectError(format!(
                "the shared store (redis.url = {url}) is unreachable: {e}. Start Redis, correct \
                 SHAFTSLAM__REDIS__URL, or leave it empty to run as a single process"
            ))
        };
        let mut commands =
            connection(settings, Duration::from_millis(settings.timeout_ms)).await.map_err(fail)?;
        redis::cmd("PING").query_async::<String>(&mut commands).await.map_err(fail)?;
        metrics.redis_up.set(1);
        let shared = Shared(Arc::new(Inner {
            commands,
            url,
            settings: settings.clone(),
            up: AtomicBool::new(true),
            metrics,
        }));
        let weak = Arc::downgrade(&shared.0);
        tokio::spawn(async move {
            loop {
                tokio::time::sleep(HEALTH_INTERVAL).await;
                let Some(inner) = weak.upgrade() else { return };
                let shared = Shared(inner);
                let mut conn = shared.commands.clone();
                let answered = redis::cmd("PING").query_async::<String>(&mut conn).await.is_ok();
                shared.record(answered, "health");
            }
        });
        Ok(shared)
    }

    /// A connection of its own for the queue's blocking reads (a blocked read would hold up
    /// every other command on a shared, multiplexed connection).
    pub async fn blocking_connection(&self, block: Duration) -> RedisResult<ConnectionManager> {
        connection(&self.settings, block + Duration::from_millis(self.settings.timeout_ms)).await
    }

    /// Whether Redis answered the last command.
    pub fn is_up(&self) -> bool {
        self.up.load(Ordering::Relaxed)
    }

    pub(super) fn record(&self, ok: bool, purpose: &'static str) {
        let was = self.up.swap(ok, Ordering::Relaxed);
        if !ok {
            self.metrics.redis_errors.get_or_create(&RedisLabels { purpose }).inc();
        }
        if was != ok {
            self.metrics.redis_up.set(i64::from(ok));
            if ok {
                tracing::info!(url = %self.url, "the shared store answers again");
            } else {
                tracing::warn!(url = %self.url, "the shared store is unreachable");
            }
        }
    }

    /// Runs `cmd` (a command, pipeline or script invocation), recording the outcome for
    /// `purpose` (`cache`, `jobs` or `queue`).
    pub async fn run<T: FromRedisValue + Send>(
        &self,
        purpose: &'static str,
        cmd: impl Command,
    ) -> RedisResult<T> {
        let mut conn = self.commands.clone();
        let out = cmd.run(&mut conn).await;
        // A reply that is an error (a script's, a wrong type) is not Redis being down.
        self.record(out.as_ref().map_or_else(|e| !is_unreachable(e), |_| true), purpose);
        out
    }

    /// The key `parts` joined under the prefix.
    pub fn key(&self, parts: &[&str]) -> String {
        let mut key = self.settings.key_prefix.clone();
        for part in parts {
            key.push(':');
            key.push_str(part);
        }
        key
    }
}

/// Whether `e` means Redis was not reached (as opposed to an error reply).
pub fn is_unreachable(e: &redis::RedisError) -> bool {
    e.is_io_error() || e.is_timeout() || e.is_connection_dropped() || e.is_connection_refusal()
}

/// Something [`Shared::run`] can send.
pub trait Command: Send {
    fn run<T: FromRedisValue + Send>(
        self,
        conn: &mut ConnectionManager,
    ) -> impl std::future::Future<Output = RedisResult<T>> + Send;
}

impl Command for &redis::Cmd {
    async fn run<T: FromRedisValue + Send>(self, conn: &mut ConnectionManager) -> RedisResult<T> {
        self.query_async(conn).await
    }
}

impl Command for &redis::Pipeline {
    async fn run<T: FromRedisValue + Send>(self, conn: &mut ConnectionManager) -> RedisResult<T> {
        self.query_async(conn).await
    }
}

impl Command for &redis::ScriptInvocation<'_> {
    async fn run<T: FromRedisValue + Send>(self, conn: &mut ConnectionManager) -> RedisResult<T> {
        self.invoke_async(conn).await
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn passwords_stay_out_of_messages() {
        assert_eq!(super::redacted("redis://:secret@redis:6379/0"), "redis://***@redis:6379/0");
        assert_eq!(super::redacted("redis://127.0.0.1:6379/0"), "redis://127.0.0.1:6379/0");
    }
}
