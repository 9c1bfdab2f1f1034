//! Result cache by case id. Values are the already-serialised JSON of a result, so a hit is
//! answered without re-serialising. [`ResultCache`] is small on purpose: a shared cache
//! (Redis, memcached) can replace [`MemoryCache`] without touching the routes.

use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;

use bytes::Bytes;

/// A boxed future, as the object-safe trait methods return.
pub type BoxFuture<'a, T> = Pin<Box<dyn Future<Output = T> + Send + 'a>>;

/// Size of a cache at one moment.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CacheStats {
    /// Entries held.
    pub entries: u64,
    /// Bytes held, as counted against the cache's bound.
    pub bytes: u64,
}

/// Where computed results are kept, by id.
pub trait ResultCache: Send + Sync + 'static {
    /// The JSON of the result with this id, if held.
    fn get<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Option<Bytes>>;
    /// Keeps the JSON of a result under its id (the cache may drop it at any time later).
    fn insert(&self, id: String, json: Bytes) -> BoxFuture<'_, ()>;
    /// Current size (brought up to date first where the cache keeps its books lazily).
    fn stats(&self) -> BoxFuture<'_, CacheStats>;

    /// Whether a lookup is cheap next to an event (~20–80 µs), so that a study may look up
    /// each of its events (see [`crate::studies::events`]). True in memory; a cache across
    /// the network says no (a round trip per event would cost as much as the event).
    fn event_lookups(&self) -> bool {
        true
    }

    /// Claims the computation of `id` for this process for at most `ttl`, so that identical
    /// large computations on other replicas wait for this one instead of repeating it:
    /// `None` when another process holds the claim. A process-local cache has no one to
    /// share with and always grants it (its single flight already coalesces within the
    /// process). The claim ends by itself after `ttl`, so a replica that dies holding it
    /// delays the others by at most that.
    fn claim<'a>(&'a self, _id: &'a str, _ttl: Duration) -> BoxFuture<'a, Option<Claim>> {
        Box::pin(async { Some(Claim::default()) })
    }
}

/// A computation claimed with [`ResultCache::claim`]; release it with [`Claim::release`]
/// (dropping it leaves the claim to expire).
#[derive(Default)]
pub struct Claim {
    /// What releases the claim (none for a process-local cache).
    pub release: Option<BoxFuture<'static, ()>>,
}

impl Claim {
    /// Releases the claim now.
    pub async fn release(self) {
        if let Some(release) = self.release {
            release.await;
        }
    }
}

/// In-memory cache (moka), bounded by the bytes of JSON it holds.
pub struct MemoryCache {
    inner: moka::future::Cache<Arc<str>, Bytes>,
    max_bytes: u64,
}

impl MemoryCache {
    /// A cache holding at most `max_bytes` of JSON; entries unused for `idle` are dropped.
    pub fn new(max_bytes: u64, idle: Option<Duration>) -> Self {
        let mut builder =
            moka::future::Cache::builder().max_capacity(max_bytes).weigher(|id: &Arc<str>, json: &Bytes| {
                u32::try_from(id.len() + json.len() + ENTRY_OVERHEAD).unwrap_or(u32::MAX)
            });
        if let Some(idle) = idle {
            builder = builder.time_to_idle(idle);
        }
        MemoryCache { inner: builder.build(), max_bytes }
    }
}

/// Rough per-entry bookkeeping bytes counted on top of key and value.
const ENTRY_OVERHEAD: usize = 96;

impl ResultCache for MemoryCache {
    fn get<'a>(&'a self, id: &'a str) -> BoxFuture<'a, Option<Bytes>> {
        Box::pin(async move { self.inner.get(id).await })
    }

    fn insert(&self, id: String, json: Bytes) -> BoxFuture<'_, ()> {
        Box::pin(async move {
            // What could never fit is not stored at all (moka would evict it only later).
            if (id.len() + json.len() + ENTRY_OVERHEAD) as u64 <= self.max_bytes {
                self.inner.insert(Arc::from(id), json).await
            }
        })
    }

    fn stats(&self) -> BoxFuture<'_, CacheStats> {
        Box::pin(async move {
            self.inner.run_pending_tasks().await;
            CacheStats { entries: self.inner.entry_count(), bytes: self.inner.weighted_size() }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn stores_and_bounds_by_bytes() {
        let cache = MemoryCache::new(10_000, None);
        cache.insert("a".into(), Bytes::from_static(b"{}")).await;
        assert_eq!(cache.get("a").await.as_deref(), Some(&b"{}"[..]));
        assert!(cache.get("b").await.is_none());
        for i in 0..100 {
            cache.insert(format!("k{i}"), Bytes::from(vec![b'x'; 1000])).await;
        }
        let stats = cache.stats().await;
        assert!(stats.bytes <= 10_000 && stats.entries > 0, "{stats:?}");
    }
}
