//! The embedded store of jobs (redb: one file, pure Rust, ACID): job records (JSON) and the
//! JSON of finished results, by job id. Each write is its own committed transaction, so what
//! a client was told survives a crash.

use std::path::Path;
use std::sync::Arc;

use bytes::Bytes;
use redb::{Database, ReadableTable, TableDefinition};

use super::jobs::JobRecord;

const RECORDS: TableDefinition<&str, &[u8]> = TableDefinition::new("job_records");
const RESULTS: TableDefinition<&str, &[u8]> = TableDefinition::new("job_results");

/// File name of the store inside the data directory.
pub const FILE_NAME: &str = "jobs.redb";

/// The store (cheap to clone).
#[derive(Clone)]
pub struct JobStore {
    db: Arc<Database>,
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

impl JobStore {
    /// Opens (or creates) the store in directory `dir` (created if missing).
    pub fn open(dir: &Path) -> Result<JobStore, StoreError> {
        std::fs::create_dir_all(dir).map_err(|e| StoreError(format!("creating {}: {e}", dir.display())))?;
        let path = dir.join(FILE_NAME);
        let db =
            Database::create(&path).map_err(|e| StoreError(format!("opening {}: {e}", path.display())))?;
        let txn = db.begin_write().map_err(err)?;
        txn.open_table(RECORDS).map_err(err)?;
        txn.open_table(RESULTS).map_err(err)?;
        txn.commit().map_err(err)?;
        Ok(JobStore { db: Arc::new(db) })
    }

    fn put(&self, table: TableDefinition<&str, &[u8]>, key: &str, value: &[u8]) -> Result<(), StoreError> {
        let txn = self.db.begin_write().map_err(err)?;
        txn.open_table(table).map_err(err)?.insert(key, value).map_err(err)?;
        txn.commit().map_err(err)
    }

    /// Writes a job record (a failure is logged: the job goes on in memory).
    pub fn put_record(&self, record: &JobRecord) {
        let json = serde_json::to_vec(record).expect("a job record serialises");
        if let Err(e) = self.put(RECORDS, &record.id, &json) {
            tracing::error!(job = %record.id, error = %e, "could not store a job record");
        }
    }

    /// Writes the result JSON of job `id`.
    pub fn put_result(&self, id: &str, json: &[u8]) {
        if let Err(e) = self.put(RESULTS, id, json) {
            tracing::error!(job = %id, error = %e, "could not store a job result");
        }
    }

    /// Every job record held.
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

    /// The result JSON of job `id`, if held.
    pub fn result(&self, id: &str) -> Option<Bytes> {
        let txn = self.db.begin_read().ok()?;
        let table = txn.open_table(RESULTS).ok()?;
        let value = table.get(id).ok()??;
        Some(Bytes::copy_from_slice(value.value()))
    }
}
