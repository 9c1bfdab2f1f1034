//! The result cache in Redis: every replica reads and writes the same entries, so a result
//! computed on one is a hit, with the same bytes and the same ETag, on every other.
//!
//! Entries are `<prefix>:result:<id>` strings holding the result JSON, each with a TTL
//! (`redis.cache_ttl_s`). The bound in bytes is Redis's own: an operator sets `maxmemory`
//! with `maxmemory-policy volatile-lru`, which evicts only keys with a TTL — these entries,
//! never job records or the queue (deploy/README.md).
//!
//! While Redis is unreachable every lookup is a miss and every insert is dropped, at once:
//! single cases go on being computed (`x-cache: miss`); nothing half-written can be read back,
//! since an entry is one `SET`.

use std::time::Duration;

use bytes::Bytes;

use super::Shared;
use crate::service::cache::{BoxFuture, CacheStats, Claim, ResultCache};

/// The shared result cache.
pub struct RedisCache {
    shared: Shared,
}

impl RedisCache {
    pub fn new(shared: Shared) -> Self {
        RedisCache { shared }
    }

    fn key(&self, id: &str) -> String {
        self.shared.key(&["result", id])
    }
}

/// Deletes a claim only if it is still the one this replica set (it may have expired and been
/// taken by another meanwhile).
const RELEASE: &str =
    r#"if redis.call('GET', KEYS[1]) == ARGV[1] then return redis.call('DEL', KEYS[1]) end return 0"#;

impl ResultCache for RedisCache {
    fn get<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Option<Bytes>> {
        Box::pin(async move {
            if !self.shared.is_up() {
                return None;
            }
            let json: Option<Vec<u8>> =
                self.shared.run("cache", &redis::cmd("GET").arg(self.key(id)).to_owned()).await.ok()?;
            json.map(Bytes::from)
        })
    }

    fn insert(&self, id: String, json: Bytes) -> BoxFuture<'_, ()> {
        Box::pin(async move {
            if !self.shared.is_up() {
                return;
            }
            let mut cmd = redis::cmd("SET");
            cmd.arg(self.key(&id)).arg(json.as_ref());
            if self.shared.settings.cache_ttl_s > 0 {
                cmd.arg("EX").arg(self.shared.settings.cache_ttl_s);
            }
            let _: Result<(), _> = self.shared.run("cache", &cmd).await;
        })
    }

    /// The size of the whole Redis database (`DBSIZE` keys, `used_memory` bytes): Redis,
    /// not this replica, holds the cache, and counting only its entries would need a scan.
    fn stats(&self) -> BoxFuture<'_, CacheStats> {
        Box::pin(async move {
            if !self.shared.is_up() {
                return CacheStats::default();
            }
            let entries: u64 = self.shared.run("cache", &redis::cmd("DBSIZE")).await.unwrap_or(0);
            let info: String = self
                .shared
                .run("cache", &redis::cmd("INFO").arg("memory").to_owned())
                .await
                .unwrap_or_default();
            let bytes = info
                .lines()
                .find_map(|l| l.strip_prefix("used_memory:"))
                .and_then(|v| v.trim().parse().ok())
                .unwrap_or(0);
            CacheStats { entries, bytes }
        })
    }

    /// A round trip per event would cost as much as the event: studies do not look their
    /// events up here.
    fn event_lookups(&self) -> bool {
        false
    }

    fn claim<'a>(&'a self, id: &'a str, ttl: Duration) -> BoxFuture<'a, Option<Claim>> {
        Box::pin(async move {
            // Unreachable: nobody can be told, compute here (the result will not be shared
            // anyway).
            if !self.shared.is_up() {
                return Some(Claim::default());
            }
            let key = self.shared.key(&["claim", id]);
            let token = format!("{}-{}", std::process::id(), crate::service::jobs::record::now_unix_s());
            let set: Result<Option<String>, _> = self
                .shared
                .run(
                    "cache",
                    &redis::cmd("SET")
                        .arg(&key)
                        .arg(&token)
                        .arg("NX")
                        .arg("PX")
                        .arg(ttl.as_millis() as u64)
                        .to_owned(),
                )
                .await;
            match set {
                Ok(Some(_)) => {
                    let shared = self.shared.clone();
                    Some(Claim {
                        release: Some(Box::pin(async move {
                            let script = redis::Script::new(RELEASE);
                            let mut release = script.key(&key);
                            release.arg(&token);
                            let _: Result<i64, _> = shared.run("cache", &release).await;
                        })),
                    })
                }
                Ok(None) => None,
                Err(_) => Some(Claim::default()),
            }
        })
    }
}
