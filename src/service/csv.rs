//! CSV answers (`Accept: text/csv`) for engineers who open results in a spreadsheet.
//! Built from the JSON of a result, so it works the same for cached and fresh results; the
//! columns keep the order of the JSON document.

use std::fmt::{self, Write};
use std::marker::PhantomData;

use serde::de::{Deserialize, Deserializer, MapAccess, Visitor};
use serde_json::Value;

/// Media type of CSV answers.
pub const TEXT_CSV: &str = "text/csv; charset=utf-8; header=present";

/// An object's members in document order.
struct Ordered<V>(Vec<(String, V)>);

impl<'de, V: Deserialize<'de>> Deserialize<'de> for Ordered<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V2<V>(PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for V2<V> {
            type Value = Ordered<V>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, V>()? {
                    out.push((k, v));
                }
                Ok(Ordered(out))
            }
        }
        d.deserialize_map(V2(PhantomData))
    }
}

/// Any JSON value, objects keeping their members' order.
#[derive(serde::Deserialize)]
#[serde(untagged)]
enum Node {
    Object(Ordered<Node>),
    Leaf(Value),
}

#[derive(serde::Deserialize)]
struct ResultDoc {
    history: Option<Ordered<Value>>,
    history_si: Option<Ordered<Value>>,
    summary: Option<Ordered<Node>>,
    summary_si: Option<Ordered<Node>>,
}

#[derive(serde::Deserialize)]
struct ForceDeflectionDoc {
    curves: Vec<Ordered<Value>>,
}

/// Flattens nested objects into `outer.inner` names.
fn flatten<'a>(prefix: &str, obj: &'a Ordered<Node>, out: &mut Vec<(String, &'a Value)>) {
    for (k, v) in &obj.0 {
        let name = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            Node::Object(inner) => flatten(&name, inner, out),
            Node::Leaf(value) => out.push((name, value)),
        }
    }
}

/// CSV of a simulation result: one row per history point, the columns of `history` then those
/// of `history_si` (physical cases). A summary-only result (`history.points` = 0) gives one
/// row of `summary` (and `summary_si`) instead.
pub fn simulation(json: &[u8]) -> Result<String, String> {
    let doc: ResultDoc = serde_json::from_slice(json).map_err(|e| e.to_string())?;
    let mut cols = columns(doc.history.as_ref());
    if !cols.is_empty() {
        cols.extend(columns(doc.history_si.as_ref()));
        return Ok(write_columns(&cols));
    }
    let mut cells = Vec::new();
    for part in [&doc.summary, &doc.summary_si].into_iter().flatten() {
        flatten("", part, &mut cells);
    }
    let mut out = String::new();
    write_row(&mut out, cells.iter().map(|(n, _)| n.as_str()));
    let row: Vec<String> = cells.iter().map(|(_, v)| cell(v)).collect();
    write_row(&mut out, row.iter().map(String::as_str));
    Ok(out)
}

/// CSV of force–deflection curves: one row per point, the columns of each curve prefixed by
/// its model (`secondary_stiffening.displacement`, `linear.force`, ...).
pub fn force_deflection(json: &[u8]) -> Result<String, String> {
    let doc: ForceDeflectionDoc = serde_json::from_slice(json).map_err(|e| e.to_string())?;
    let mut cols: Vec<(String, &Vec<Value>)> = Vec::new();
    for (i, curve) in doc.curves.iter().enumerate() {
        let model = curve
            .0
            .iter()
            .find(|(k, _)| k == "model")
            .and_then(|(_, v)| v.as_str().map(str::to_string))
            .unwrap_or_else(|| format!("curve{i}"));
        for (name, col) in columns(Some(curve)) {
            cols.push((format!("{model}.{name}"), col));
        }
    }
    let named: Vec<(&str, &Vec<Value>)> = cols.iter().map(|(n, c)| (n.as_str(), *c)).collect();
    Ok(write_columns(&named))
}

fn columns(obj: Option<&Ordered<Value>>) -> Vec<(&str, &Vec<Value>)> {
    obj.map_or_else(Vec::new, |o| {
        o.0.iter()
            .filter_map(|(k, v)| match v {
                Value::Array(a) => Some((k.as_str(), a)),
                _ => None,
            })
            .collect()
    })
}

fn write_columns(cols: &[(&str, &Vec<Value>)]) -> String {
    let rows = cols.iter().map(|(_, c)| c.len()).max().unwrap_or(0);
    let mut out = String::with_capacity(rows * cols.len() * 20 + 64);
    write_row(&mut out, cols.iter().map(|(n, _)| *n));
    let mut line = Vec::with_capacity(cols.len());
    for i in 0..rows {
        line.clear();
        line.extend(cols.iter().map(|(_, c)| c.get(i).map(cell).unwrap_or_default()));
        write_row(&mut out, line.iter().map(String::as_str));
    }
    out
}

fn cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn write_row<'a>(out: &mut String, cells: impl Iterator<Item = &'a str>) {
    for (i, c) in cells.enumerate() {
        if i > 0 {
            out.push(',');
        }
        if c.contains([',', '"', '\n', '\r']) {
            let _ = write!(out, "\"{}\"", c.replace('"', "\"\""));
        } else {
            out.push_str(c);
        }
    }
    out.push_str("\r\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn history_columns_in_document_order_then_si() {
        let json = br#"{"history":{"tau":[0,0.5],"displacement":[0.5,0.6]},"history_si":{"t_s":[0,0.001]},"summary":{"a":1}}"#;
        assert_eq!(simulation(json).unwrap(), "tau,displacement,t_s\r\n0,0.5,0\r\n0.5,0.6,0.001\r\n");
    }

    #[test]
    fn summary_row_without_history() {
        let json = br#"{"history":null,"summary":{"b":1,"a":2.5},"summary_si":{"a_m":3}}"#;
        assert_eq!(simulation(json).unwrap(), "b,a,a_m\r\n1,2.5,3\r\n");
    }

    #[test]
    fn nested_summary_is_flattened() {
        let json = br#"{"summary":{"b":1,"locations":{"z":{"tau":2}}}}"#;
        assert_eq!(simulation(json).unwrap(), "b,locations.z.tau\r\n1,2\r\n");
    }

    #[test]
    fn force_deflection_curves_side_by_side() {
        let json = br#"{"xi":0.5,"p":0.5,"curves":[{"model":"a","continuity_factor":1,"y":[1,2],"f":[3,4]},{"model":"b","y":[5,6]}]}"#;
        assert_eq!(force_deflection(json).unwrap(), "a.y,a.f,b.y\r\n1,3,5\r\n2,4,6\r\n");
    }
}
