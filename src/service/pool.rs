//! The bounded blocking pool that runs simulations: `size` threads of its own take jobs from a
//! queue of at most `queue` waiting jobs; when the queue is full a job is refused at once
//! (the route answers 503 with Retry-After) instead of piling up. Async workers never run
//! simulations; under load the pool's threads go from one job to the next without parking.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

use crossbeam_channel::Sender;
use tokio::sync::{oneshot, Semaphore};

use super::metrics::{DecOnDrop, Metrics};

/// Why a computation did not return a value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PoolError {
    /// All threads busy and the queue full.
    Busy,
    /// The computation panicked (the panic message, when it was a string).
    Panicked(String),
}

type Job = Box<dyn FnOnce() + Send + 'static>;

/// The bounded blocking pool (cheap to clone; its threads end when the last clone is dropped).
#[derive(Clone)]
pub struct BlockingPool {
    jobs: Sender<Job>,
    /// One permit per job admitted (running or queued): `size + queue` in all.
    admitted: Arc<Semaphore>,
    metrics: Arc<Metrics>,
}

impl BlockingPool {
    /// A pool of `size` threads (at least 1) and a queue of `queue` waiting jobs (0: a job is
    /// taken only when a thread is idle).
    pub fn new(size: usize, queue: usize, metrics: Arc<Metrics>) -> Self {
        let size = size.max(1);
        let (tx, rx) = crossbeam_channel::unbounded::<Job>();
        for i in 0..size {
            let rx = rx.clone();
            std::thread::Builder::new()
                .name(format!("shaftslam-sim-{i}"))
                .spawn(move || {
                    while let Ok(job) = rx.recv() {
                        job();
                    }
                })
                .expect("spawning a pool thread");
        }
        BlockingPool { jobs: tx, admitted: Arc::new(Semaphore::new(size + queue)), metrics }
    }

    /// Runs `work` on one of the pool's threads. Refused at once with [`PoolError::Busy`] when
    /// every thread is busy and the queue is full. If the caller stops waiting, the work still
    /// runs to its end (its result is dropped), so the bound always holds.
    pub async fn run<T, F>(&self, work: F) -> Result<T, PoolError>
    where
        F: FnOnce() -> T + Send + 'static,
        T: Send + 'static,
    {
        let Ok(permit) = self.admitted.clone().try_acquire_owned() else {
            self.metrics.pool_rejected.inc();
            return Err(PoolError::Busy);
        };
        let (tx, rx) = oneshot::channel();
        let metrics = self.metrics.clone();
        // Counted as queued from now until a thread takes it.
        metrics.pool_queue_depth.inc();
        let job: Job = Box::new(move || {
            metrics.pool_queue_depth.dec();
            metrics.pool_running.inc();
            let running = DecOnDrop(&metrics.pool_running);
            let out = catch_unwind(AssertUnwindSafe(work)).map_err(|payload| {
                let msg = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "non-string panic payload".to_string());
                PoolError::Panicked(msg)
            });
            // Free the slot before answering, so whoever got the answer can be admitted again.
            drop(running);
            drop(permit);
            let _ = tx.send(out);
        });
        if self.jobs.send(job).is_err() {
            self.metrics.pool_queue_depth.dec();
            return Err(PoolError::Panicked("the pool's threads are gone".into()));
        }
        rx.await.unwrap_or_else(|_| Err(PoolError::Panicked("the pool thread went away".into())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn runs_refuses_when_full_and_survives_panics() {
        let pool = BlockingPool::new(1, 0, Arc::new(Metrics::new()));
        assert_eq!(pool.run(|| 2 + 2).await, Ok(4));
        let (hold_tx, hold_rx) = std::sync::mpsc::channel::<()>();
        let (started_tx, started_rx) = std::sync::mpsc::channel::<()>();
        let p = pool.clone();
        let held = tokio::spawn(async move {
            p.run(move || {
                started_tx.send(()).unwrap();
                hold_rx.recv().unwrap();
                1
            })
            .await
        });
        tokio::task::spawn_blocking(move || started_rx.recv().unwrap()).await.unwrap();
        assert_eq!(pool.run(|| 0).await, Err(PoolError::Busy));
        hold_tx.send(()).unwrap();
        assert_eq!(held.await.unwrap(), Ok(1));
        let r: Result<(), _> = pool.run(|| panic!("boom")).await;
        assert_eq!(r, Err(PoolError::Panicked("boom".into())));
        assert_eq!(pool.run(|| 5).await, Ok(5));
    }
}
