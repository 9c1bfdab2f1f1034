//! CSV form of study results: one header line, one line per row of the study, the columns of
//! the JSON tables side by side (comparison and amplification columns prefixed). Numbers are
//! written in Rust's shortest round-trip form (reading them back gives the same `f64`);
//! a missing value (`k_bar` without axial springs) is an empty cell.

use super::table::{RatioTable, SummaryTable, SummaryTableSi};

/// Columns being assembled into CSV text.
#[derive(Debug, Default)]
pub(crate) struct Csv {
    headers: Vec<String>,
    columns: Vec<Vec<String>>,
}

impl Csv {
    /// Adds a column of numbers.
    pub(crate) fn numbers(&mut self, header: impl Into<String>, values: &[f64]) -> &mut Self {
        self.text(header, values.iter().map(|v| v.to_string()))
    }

    /// Adds a column of optional numbers (empty cell for `None`).
    pub(crate) fn optional_numbers(
        &mut self,
        header: impl Into<String>,
        values: &[Option<f64>],
    ) -> &mut Self {
        self.text(header, values.iter().map(|v| v.map_or_else(String::new, |v| v.to_string())))
    }

    /// Adds a column of text cells (the callers only pass names and booleans: no quoting
    /// needed).
    pub(crate) fn text(
        &mut self,
        header: impl Into<String>,
        cells: impl IntoIterator<Item = String>,
    ) -> &mut Self {
        self.headers.push(header.into());
        self.columns.push(cells.into_iter().collect());
        self
    }

    /// Adds every column of a summary table, headers prefixed.
    pub(crate) fn summary(&mut self, prefix: &str, table: &SummaryTable) -> &mut Self {
        for (name, column) in table.columns() {
            self.numbers(format!("{prefix}{name}"), column);
        }
        self
    }

    /// Adds every column of an SI summary table, if present, headers prefixed.
    pub(crate) fn summary_si(&mut self, prefix: &str, table: Option<&SummaryTableSi>) -> &mut Self {
        for (name, column) in table.map(SummaryTableSi::columns).unwrap_or_default() {
            self.numbers(format!("{prefix}{name}"), column);
        }
        self
    }

    /// Adds every column of a ratio table, if present, headers prefixed.
    pub(crate) fn ratios(&mut self, prefix: &str, table: Option<&RatioTable>) -> &mut Self {
        for (name, column) in table.map(RatioTable::columns).unwrap_or_default() {
            self.numbers(format!("{prefix}{name}"), column);
        }
        self
    }

    /// The CSV text (`\n` line ends, trailing newline).
    pub(crate) fn finish(&self) -> String {
        let rows = self.columns.first().map_or(0, Vec::len);
        assert!(self.columns.iter().all(|c| c.len() == rows), "CSV columns of different lengths");
        let mut out = self.headers.join(",");
        out.push('\n');
        for i in 0..rows {
            let line: Vec<&str> = self.columns.iter().map(|c| c[i].as_str()).collect();
            out.push_str(&line.join(","));
            out.push('\n');
        }
        out
    }
}
