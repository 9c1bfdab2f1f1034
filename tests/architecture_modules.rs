//! The crate's modules import one another without circles (ARCHITECTURE.md, "Invariants").
//!
//! A circle (`a` uses `b`, `b` uses `a`, directly or through others) means that neither module
//! can be understood, tested or moved without the other: the two are one module in two files.
//! This test reads the sources, takes every path a module names through `crate::`, `super::`
//! or `self::` (in `use` items and in code; comments and `#[cfg(test)]` modules left out),
//! resolves it to the deepest module it names, and looks for strongly connected components
//! of the graph. A module naming its own ancestor or descendant is not an edge: a child is
//! part of its parent's implementation (`sustained` re-exports its children's types, its
//! children use its error type).
//!
//! Text, not the compiler's resolution: a path through a re-export counts as an edge to the
//! module that re-exports, which is the dependency a reader sees.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::Path;

type Module = Vec<String>;

/// Every `.rs` file under `dir` as its module path (`src/a/b.rs` and `src/a/b/mod.rs` are
/// `a::b`; `lib.rs` and `main.rs` the root) and its text.
fn modules(root: &Path, dir: &Path, found: &mut BTreeMap<Module, String>) {
    for entry in fs::read_dir(dir).expect("the source directory is readable") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            modules(root, &path, found);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let relative = path.strip_prefix(root).expect("under the root").with_extension("");
            let mut module: Module = relative.iter().map(|s| s.to_string_lossy().into_owned()).collect();
            if matches!(module.last().map(String::as_str), Some("mod" | "lib" | "main")) {
                module.pop();
            }
            found.insert(module, fs::read_to_string(&path).expect("a source file is readable"));
        }
    }
}

/// The text of a file without its comments and its `#[cfg(test)]` module (tests may reach
/// anywhere).
fn code_of(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => text,
    };
    text.lines()
        .filter(|line| !line.trim_start().starts_with("//"))
        .map(|line| match line.find(" // ") {
            Some(i) => &line[..i],
            None => line,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The paths starting at `crate`, `super` or `self` in `code`, as their segments; a group
/// `a::{b, c::d}` gives `a::b` and `a::c::d`, enough to tell which modules are named.
fn paths_in(code: &str) -> Vec<Vec<String>> {
    let bytes = code.as_bytes();
    let is_ident = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let mut paths = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if !is_ident(bytes[i]) || (i > 0 && (is_ident(bytes[i - 1]) || bytes[i - 1] == b':')) {
            i += 1;
            continue;
        }
        let start = i;
        while i < bytes.len() && is_ident(bytes[i]) {
            i += 1;
        }
        let first = &code[start..i];
        if !matches!(first, "crate" | "super" | "self") {
            continue;
        }
        let mut segments = vec![first.to_string()];
        loop {
            if code[i..].starts_with("::{") {
                // A group: each member continues the path so far (one level is enough to
                // name the modules inside it).
                let close = code[i..].find('}').map_or(code.len(), |c| i + c);
                for member in code[i + 3..close].split(',') {
                    let mut path = segments.clone();
                    path.extend(
                        member
                            .split("::")
                            .map(|s| s.trim().trim_matches(|c: char| !is_ident(c as u8)).to_string())
                            .filter(|s| !s.is_empty() && s != "self"),
                    );
                    paths.push(path);
                }
                i = close;
                break;
            }
            if !code[i..].starts_with("::") {
                paths.push(segments.clone());
                break;
            }
            let s = i + 2;
            let mut e = s;
            while e < bytes.len() && is_ident(bytes[e]) {
                e += 1;
            }
            if e == s {
                paths.push(segments.clone());
                break;
            }
            segments.push(code[s..e].to_string());
            i = e;
        }
    }
    paths
}

/// The deepest module `path`, named inside `current`, reaches.
fn resolve(current: &Module, path: &[String], known: &BTreeSet<Module>) -> Option<Module> {
    let mut base = current.clone();
    let mut rest = path;
    match path.first().map(String::as_str) {
        Some("crate") => {
            base.clear();
            rest = &path[1..];
        }
        Some("self") => rest = &path[1..],
        Some("super") => {
            while rest.first().map(String::as_str) == Some("super") {
                base.pop()?;
                rest = &rest[1..];
            }
        }
        _ => return None,
    }
    let mut module = base;
    for segment in rest {
        module.push(segment.clone());
        if !known.contains(&module) {
            module.pop();
            break;
        }
    }
    Some(module)
}

/// The crate's import graph: module → the modules it names (neither itself nor an ancestor or
/// descendant).
fn graph() -> BTreeMap<Module, BTreeSet<Module>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut sources = BTreeMap::new();
    modules(&root, &root, &mut sources);
    let known: BTreeSet<Module> = sources.keys().cloned().collect();
    let mut edges = BTreeMap::new();
    for (module, text) in &sources {
        let targets: &mut BTreeSet<Module> = edges.entry(module.clone()).or_default();
        for path in paths_in(&code_of(text)) {
            let Some(target) = resolve(module, &path, &known) else { continue };
            let related = target.starts_with(module) || module.starts_with(&target);
            if !related {
                targets.insert(target);
            }
        }
    }
    edges
}

/// The strongly connected components with more than one module (Tarjan's algorithm).
fn circles(edges: &BTreeMap<Module, BTreeSet<Module>>) -> Vec<Vec<Module>> {
    struct Search<'a> {
        edges: &'a BTreeMap<Module, BTreeSet<Module>>,
        index: BTreeMap<&'a Module, usize>,
        low: BTreeMap<&'a Module, usize>,
        stack: Vec<&'a Module>,
        found: Vec<Vec<Module>>,
    }
    impl<'a> Search<'a> {
        fn visit(&mut self, v: &'a Module) {
            let n = self.index.len();
            self.index.insert(v, n);
            self.low.insert(v, n);
            self.stack.push(v);
            let edges = self.edges;
            for w in edges.get(v).into_iter().flatten() {
                if !self.index.contains_key(w) {
                    self.visit(w);
                    let low = self.low[v].min(self.low[w]);
                    self.low.insert(v, low);
                } else if self.stack.contains(&w) {
                    let low = self.low[v].min(self.index[w]);
                    self.low.insert(v, low);
                }
            }
            if self.low[v] == self.index[v] {
                let mut component = Vec::new();
                while let Some(w) = self.stack.pop() {
                    component.push(w.clone());
                    if w == v {
                        break;
                    }
                }
                if component.len() > 1 {
                    self.found.push(component);
                }
            }
        }
    }
    let mut search =
        Search { edges, index: BTreeMap::new(), low: BTreeMap::new(), stack: Vec::new(), found: Vec::new() };
    for v in edges.keys() {
        if !search.index.contains_key(v) {
            search.visit(v);
        }
    }
    search.found
}

fn name(module: &Module) -> String {
    if module.is_empty() {
        "crate".to_string()
    } else {
        module.join("::")
    }
}

#[test]
fn no_two_modules_import_each_other() {
    let edges = graph();
    let found = circles(&edges);
    let described: Vec<String> = found
        .iter()
        .map(|component| {
            let members: BTreeSet<&Module> = component.iter().collect();
            let arrows: Vec<String> = component
                .iter()
                .flat_map(|a| {
                    edges[a]
                        .iter()
                        .filter(|b| members.contains(b))
                        .map(move |b| format!("{} → {}", name(a), name(b)))
                })
                .collect();
            arrows.join(", ")
        })
        .collect();
    assert!(described.is_empty(), "modules importing each other (in a circle): {}", described.join("; "));
}

/// The reader above sees the edges it must: the test would fail on a real circle.
#[test]
fn the_reader_finds_the_imports_of_known_modules() {
    let edges = graph();
    let of = |m: &str| -> Vec<String> {
        let module: Module = m.split("::").map(String::from).collect();
        edges[&module].iter().map(name).collect()
    };
    // `use super::request::{NormalisedSustained, SustainedModel};`, a plain `use`.
    assert!(of("sustained::run").contains(&"sustained::request".to_string()), "{:?}", of("sustained::run"));
    // `use super::segment::{…}` in a private module.
    assert!(of("sustained::maxima").contains(&"sustained::segment".to_string()));
    // A path in code, not in a `use`: `crate::sustained::simulate(…)` in the service.
    assert!(of("service::studies").contains(&"sustained".to_string()), "{:?}", of("service::studies"));
    // And a circle made of two of them is reported.
    let mut with_circle = edges.clone();
    with_circle
        .get_mut(&vec!["sustained".to_string(), "request".to_string()])
        .expect("sustained::request is a module")
        .insert(vec!["sustained".to_string(), "run".to_string()]);
    assert_eq!(circles(&with_circle).len(), 1);
}
