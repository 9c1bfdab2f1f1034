//! Single flight: concurrent identical requests share one computation.

use std::collections::HashMap;
use std::future::Future;
use std::sync::{Arc, Mutex};

use tokio::sync::OnceCell;

/// Coalesces concurrent computations by key.
pub struct SingleFlight<T> {
    flights: Mutex<HashMap<String, Arc<OnceCell<T>>>>,
}

impl<T> Default for SingleFlight<T> {
    fn default() -> Self {
        SingleFlight { flights: Mutex::new(HashMap::new()) }
    }
}

impl<T: Clone + Send + Sync> SingleFlight<T> {
    /// Runs `compute` unless a computation for `key` is already under way, in which case it
    /// waits for that one. Returns the value and whether this caller computed it. If the
    /// computing caller is cancelled, one of the waiters takes over.
    pub async fn run<F, Fut>(&self, key: &str, compute: F) -> (T, bool)
    where
        F: FnOnce() -> Fut,
        Fut: Future<Output = T>,
    {
        let cell = {
            let mut flights = self.flights.lock().expect("flights lock");
            flights.entry(key.to_string()).or_insert_with(|| Arc::new(OnceCell::new())).clone()
        };
        let _guard = Leave { flights: &self.flights, key, cell: &cell };
        let mut computed = false;
        let value = cell
            .get_or_init(|| {
                computed = true;
                compute()
            })
            .await
            .clone();
        (value, computed)
    }

    /// Computations under way.
    pub fn in_flight(&self) -> usize {
        self.flights.lock().expect("flights lock").len()
    }
}

/// Removes a flight from the map once it is done, or once its last caller went away without
/// finishing it (cancelled), so abandoned keys do not pile up.
struct Leave<'a, T> {
    flights: &'a Mutex<HashMap<String, Arc<OnceCell<T>>>>,
    key: &'a str,
    cell: &'a Arc<OnceCell<T>>,
}

impl<T> Drop for Leave<'_, T> {
    fn drop(&mut self) {
        let Ok(mut flights) = self.flights.lock() else {
            return;
        };
        let ours = flights.get(self.key).is_some_and(|c| Arc::ptr_eq(c, self.cell));
        // The map holds one reference and this caller one: nobody else is waiting.
        if ours && (self.cell.initialized() || Arc::strong_count(self.cell) <= 2) {
            flights.remove(self.key);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::time::Duration;

    #[tokio::test]
    async fn concurrent_calls_compute_once() {
        let sf = Arc::new(SingleFlight::<u32>::default());
        let runs = Arc::new(AtomicUsize::new(0));
        let mut tasks = Vec::new();
        for _ in 0..8 {
            let (sf, runs) = (sf.clone(), runs.clone());
            tasks.push(tokio::spawn(async move {
                sf.run("k", || async {
                    runs.fetch_add(1, Ordering::SeqCst);
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    7
                })
                .await
            }));
        }
        let mut leaders = 0;
        for t in tasks {
            let (v, led) = t.await.unwrap();
            assert_eq!(v, 7);
            leaders += led as usize;
        }
        assert_eq!(runs.load(Ordering::SeqCst), 1);
        assert_eq!(leaders, 1);
        assert_eq!(sf.in_flight(), 0);
    }
}
