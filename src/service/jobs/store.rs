//! The embedded store of jobs (redb: one file, pure Rust, ACID): job records (JSON) and the
//! JSON of finished results, by job id.
//!
//! Writes never run on the async workers: they go, in the order they were made, to one
//! writer thread of the store's own, which commits them (several at once when they queue up:
//! one durable transaction for the batch). Every write returns a [`Written`] that resolves
//! once its transaction is committed, so a caller that must not answer before the write is
//! durable (a 202 naming a new job) awaits it, and the others need not. One thread keeps the
//! order of a job's writes (queued → running → succeeded) without locks of its own; redb
//! allows one write transaction at a time anyway. Reads are MVCC snapshots and may run on any
//! thread (the service runs them with `spawn_blocking`).

use std::path::Path;
use std::sync::Arc;

use bytes::Bytes;
use redb::{Database, ReadableTable, TableDefinition};
use tokio::sync::oneshot;

use super::record::JobRecord;

const RECORDS: TableDefinition<&str, &[u8]> = TableDefinition::new("job_records");
const RESULTS: TableDefinition<&str, &[u8]> = TableDefinition::new("job_results");

/// File name of the store inside the data directory.
pub const FILE_NAME: &str = "jobs.redb";

/// Most writes committed in one transaction.
const MAX_BATCH: usize = 256;

/// The store (cheap to clone).
#[derive(Clone)]
pub struct JobStore {
    db: Arc<Database>,
    writes: crossbeam_channel::Sender<Write>,
}

/// A store that could not be opened.
#[derive(Debug)]
pub struct StoreError(pub String);

impl std::fmt::Display for StoreError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "job store: {}", self.0)
    }
}

impl std::error::Error for StoreError {}

fn err(e: impl std::fmt::Display) -> StoreError {
    StoreError(e.to_string())
}

/// One change to the store.
enum Change {
    Record {
        id: String,
        json: Vec<u8>,
    },
    Result {
        id: String,
        json: Bytes,
    },
    /// Removes the records and results of these jobs.
    Remove(Vec<String>),
}

struct Write {
    change: Change,
    committed: oneshot::Sender<()>,
}

/// A write handed to the store's writer thread; await [`Written::committed`] to know it is
/// durable. Dropping it does not cancel the write.
#[must_use = "await `committed()` where the write must be durable, or drop it explicitly"]
pub struct Written(Option<oneshot::Receiver<()>>);

impl Written {
    /// Resolves once the write is committed (or failed: failures are logged, the service
    /// goes on with the job in memory).
    pub async fn committed(self) {
        if let Some(rx) = self.0 {
            let _ = rx.await;
        }
    }

    /// Nothing to wait for.
    pub fn none() -> Self {
        Written(None)
    }
}

impl JobStore {
    /// Opens (or creates) the store in directory `dir` (created if missing) and starts its
    /// writer thread (it ends when the last clone of the store is dropped).
    pub fn open(dir: &Path) -> Result<JobStore, StoreError> {
        std::fs::create_dir_all(dir).map_err(|e| StoreError(format!("creating {}: {e}", dir.display())))?;
        let path = dir.join(FILE_NAME);
        let db =
            Database::create(&path).map_err(|e| StoreError(format!("opening {}: {e}", path.display())))?;
        let txn = db.begin_write().map_err(err)?;
        txn.open_table(RECORDS).map_err(err)?;
        txn.open_table(RESULTS).map_err(err)?;
        txn.commit().map_err(err)?;
        let db = Arc::new(db);
        let (writes, queue) = crossbeam_channel::unbounded();
        let writer = db.clone();
        std::thread::Builder::new()
            .name("shaftslam-store".into())
            .spawn(move || write_loop(&writer, &queue))
            .map_err(|e| StoreError(format!("starting the store's writer thread: {e}")))?;
        Ok(JobStore { db, writes })
    }

    fn send(&self, change: Change) -> Written {
        let (committed, rx) = oneshot::channel();
        match self.writes.send(Write { change, committed }) {
            Ok(()) => Written(Some(rx)),
            Err(_) => {
                tracing::error!("the job store's writer thread has stopped; a write is lost");
                Written(None)
            }
        }
    }

    /// Writes a job record.
    pub fn put_record(&self, record: &JobRecord) -> Written {
        let json = serde_json::to_vec(record).expect("a job record serialises");
        self.send(Change::Record { id: record.id.clone(), json })
    }

    /// Writes the result JSON of job `id`.
    pub fn put_result(&self, id: &str, json: Bytes) -> Written {
        self.send(Change::Result { id: id.to_string(), json })
    }

    /// Removes the records and results of jobs `ids`.
    pub fn remove(&self, ids: Vec<String>) -> Written {
        self.send(Change::Remove(ids))
    }

    /// Writes `records` and removes the jobs `removed` at once, on the calling thread
    /// (blocking: for start-up, before the server serves, so that what it then reports is
    /// already durable).
    pub fn apply_now(&self, records: &[JobRecord], removed: Vec<String>) {
        let mut changes: Vec<Change> = records
            .iter()
            .map(|r| Change::Record {
                id: r.id.clone(),
                json: serde_json::to_vec(r).expect("a job record serialises"),
            })
            .collect();
        changes.push(Change::Remove(removed));
        if let Err(e) = commit(&self.db, changes.iter()) {
            tracing::error!(error = %e, "could not update the job store at start-up");
        }
    }

    /// Every job record held (blocking: at start-up, or from a blocking thread).
    pub fn records(&self) -> Vec<JobRecord> {
        let read = || -> Result<Vec<JobRecord>, StoreError> {
            let txn = self.db.begin_read().map_err(err)?;
            let table = txn.open_table(RECORDS).map_err(err)?;
            let mut out = Vec::new();
            for entry in table.iter().map_err(err)? {
                let (key, value) = entry.map_err(err)?;
                match serde_json::from_slice::<JobRecord>(value.value()) {
                    Ok(record) => out.push(record),
                    Err(e) => {
                        tracing::error!(job = %key.value(), error = %e, "unreadable job record skipped")
                    }
                }
            }
            Ok(out)
        };
        read().unwrap_or_else(|e| {
            tracing::error!(error = %e, "could not read the job records");
            Vec::new()
        })
    }

    /// The result JSON of job `id`, if held (blocking: call it from a blocking thread).
    pub fn result(&self, id: &str) -> Option<Bytes> {
        let txn = self.db.begin_read().ok()?;
        let table = txn.open_table(RESULTS).ok()?;
        let value = table.get(id).ok()??;
        Some(Bytes::copy_from_slice(value.value()))
    }
}

/// The writer thread: takes the writes in order, commits each batch in one transaction, then
/// tells every writer of the batch.
fn write_loop(db: &Database, queue: &crossbeam_channel::Receiver<Write>) {
    while let Ok(first) = queue.recv() {
        let mut batch = vec![first];
        while batch.len() < MAX_BATCH {
            match queue.try_recv() {
                Ok(more) => batch.push(more),
                Err(_) => break,
            }
        }
        if let Err(e) = commit(db, batch.iter().map(|w| &w.change)) {
            tracing::error!(error = %e, writes = batch.len(), "could not write to the job store");
        }
        for write in batch {
            let _ = write.committed.send(());
        }
    }
}

fn commit<'a>(db: &Database, changes: impl Iterator<Item = &'a Change>) -> Result<(), StoreError> {
    let txn = db.begin_write().map_err(err)?;
    {
        let mut records = txn.open_table(RECORDS).map_err(err)?;
        let mut results = txn.open_table(RESULTS).map_err(err)?;
        for change in changes {
            match change {
                Change::Record { id, json } => {
                    records.insert(id.as_str(), json.as_slice()).map_err(err)?;
                }
                Change::Result { id, json } => {
                    results.insert(id.as_str(), json.as_ref()).map_err(err)?;
                }
                Change::Remove(ids) => {
                    for id in ids {
                        records.remove(id.as_str()).map_err(err)?;
                        results.remove(id.as_str()).map_err(err)?;
                    }
                }
            }
        }
    }
    txn.commit().map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::jobs::JobState;
    use crate::service::studies::StudyKind;

    fn record(id: &str, state: JobState) -> JobRecord {
        JobRecord {
            id: id.into(),
            kind: StudyKind::ImpactSweep,
            study_id: "s".into(),
            state,
            created_unix_s: 1.0,
            started_unix_s: None,
            finished_unix_s: None,
            events_done: 0,
            events_expected: 1,
            events_max: 1,
            elapsed_s: 0.0,
            error: None,
            result_bytes: None,
        }
    }

    #[tokio::test]
    async fn writes_land_in_order_and_removals_take_record_and_result() {
        let dir = std::env::temp_dir().join(format!("shaftslam-store-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let store = JobStore::open(&dir).unwrap();
        // Many writes of one record: the last one wins (they are applied in order).
        let mut last = Written::none();
        for state in [JobState::Queued, JobState::Running, JobState::Succeeded] {
            last = store.put_record(&record("a", state));
        }
        store.put_result("a", Bytes::from_static(b"{}")).committed().await;
        store.put_record(&record("b", JobState::Failed)).committed().await;
        last.committed().await;
        let records = store.records();
        assert_eq!(records.len(), 2);
        assert_eq!(records.iter().find(|r| r.id == "a").unwrap().state, JobState::Succeeded);
        assert_eq!(store.result("a").as_deref(), Some(&b"{}"[..]));
        store.remove(vec!["a".into()]).committed().await;
        assert_eq!(store.records().iter().map(|r| r.id.as_str()).collect::<Vec<_>>(), ["b"]);
        assert!(store.result("a").is_none());
        store.apply_now(&[record("c", JobState::Interrupted)], vec!["b".into()]);
        assert_eq!(store.records().iter().map(|r| r.id.as_str()).collect::<Vec<_>>(), ["c"]);
        drop(store);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
