//! Bounded admission to the blocking pool: at most `size` computations run at once, at most
//! `queue` more wait; beyond that a request is refused at once (503 with Retry-After).

use std::sync::Arc;

use tokio::sync::Semaphore;

use super::metrics::{DecOnDrop, Metrics};

/// Why a computation did not return a value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PoolError {
    /// Pool and queue are full.
    Busy,
    /// The computation panicked (the panic message, when it was a string).
    Panicked(String),
}

/// The bounded blocking pool.
#[derive(Clone)]
pub struct BlockingPool {
    admitted: Arc<Semaphore>,
    running: Arc<Semaphore>,
    metrics: Arc<Metrics>,
}

impl BlockingPool {
    pub fn new(size: usize, queue: usize, metrics: Arc<Metrics>) -> Self {
        let size = size.max(1);
        BlockingPool {
            admitted: Arc::new(Semaphore::new(size + queue)),
            running: Arc::new(Semaphore::new(size)),
            metrics,
        }
    }

    /// Runs `work` on a blocking thread once one of the pool's slots is free. The slot is held
    /// until `work` returns, even if the caller stops waiting, so the bound always holds.
    pub async fn run<T, F>(&self, work: F) -> Result<T, PoolError>
    where
        F: FnOnce() -> T + Send + 'static,
        T: Send + 'static,
    {
        let admitted = match self.admitted.clone().try_acquire_owned() {
            Ok(p) => p,
            Err(_) => {
                self.metrics.pool_rejected.inc();
                return Err(PoolError::Busy);
            }
        };
        let running = {
            self.metrics.pool_queue_depth.inc();
            let _queued = DecOnDrop(&self.metrics.pool_queue_depth);
            self.running.clone().acquire_owned().await.expect("the pool's semaphore is never closed")
        };
        let metrics = self.metrics.clone();
        metrics.pool_running.inc();
        let handle = tokio::task::spawn_blocking(move || {
            let _slots = (admitted, running);
            let _running = DecOnDrop(&metrics.pool_running);
            work()
        });
        match handle.await {
            Ok(v) => Ok(v),
            Err(e) if e.is_panic() => {
                let payload = e.into_panic();
                let msg = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "non-string panic payload".to_string());
                Err(PoolError::Panicked(msg))
            }
            Err(e) => Err(PoolError::Panicked(e.to_string())),
        }
    }
}
