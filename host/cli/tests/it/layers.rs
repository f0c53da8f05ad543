//! The library's layers hold (ARCHITECTURE.md, "Layers of host/src"):
//! every file imports only modules of lower layers than its own, and no
//! file imports another that imports it back. The imports are read from
//! the source: `use` trees and `crate::` / `super::` / `self::` paths
//! outside comments and unit-test modules.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use crate::common::WORKSPACE;

/// The layer of each top-level module, as ARCHITECTURE.md lists them.
fn layers() -> BTreeMap<String, usize> {
    let path = Path::new(WORKSPACE).join("ARCHITECTURE.md");
    let text = std::fs::read_to_string(&path).unwrap();
    let start = text
        .find("<!-- layers:")
        .expect("ARCHITECTURE.md lists no layers");
    let end = text.find("<!-- end of layers -->").unwrap();
    let mut layers = BTreeMap::new();
    for line in text[start..end].lines().skip(1) {
        let (number, rest) = line.split_once(". ").expect("a layer line");
        let layer: usize = number.trim().parse().expect("a layer's number");
        let names = rest.split(':').next().unwrap();
        for name in names.split(',') {
            layers.insert(name.trim().trim_matches('`').to_string(), layer);
        }
    }
    layers
}

/// The crates, lowest first: `deformgen` re-exports the simulator crate's
/// modules under their own names and the binary brings the library's to
/// its root, so the three share one namespace of modules.
const SOURCES: [&str; 3] = ["host/sim/src", "host/src", "host/cli/src"];

/// Every module of the library's crates by its path (`sim::body`), with its file.
fn modules() -> BTreeMap<String, PathBuf> {
    fn walk(dir: &Path, prefix: &[String], out: &mut BTreeMap<String, PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_stem().unwrap().to_string_lossy().to_string();
            let mut here = prefix.to_vec();
            if path.is_dir() {
                here.push(name);
                walk(&path, &here, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                if name != "mod" {
                    here.push(name);
                }
                if here != ["lib"] && here != ["main"] {
                    out.insert(here.join("::"), path);
                }
            }
        }
    }
    let mut out = BTreeMap::new();
    for src in SOURCES {
        walk(&Path::new(WORKSPACE).join(src), &[], &mut out);
    }
    out
}

/// `text` without its unit-test module, its comments and the insides of
/// its string and character literals.
fn code(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(at) => &text[..at],
        None => text,
    };
    let chars: Vec<char> = text.chars().collect();
    let (mut out, mut i) = (String::new(), 0);
    while i < chars.len() {
        let next = chars.get(i + 1).copied();
        match chars[i] {
            '/' if next == Some('/') => {
                while i < chars.len() && chars[i] != '\n' {
                    i += 1;
                }
            }
            '/' if next == Some('*') => {
                while i + 1 < chars.len() && !(chars[i] == '*' && chars[i + 1] == '/') {
                    i += 1;
                }
                i += 2;
            }
            'r' if matches!(next, Some('"' | '#'))
                && !chars[..i]
                    .last()
                    .is_some_and(|c| c.is_alphanumeric() || *c == '_') =>
            {
                let hashes = chars[i + 1..].iter().take_while(|c| **c == '#').count();
                let closing: String = std::iter::once('"')
                    .chain("#".repeat(hashes).chars())
                    .collect();
                let body: String = chars[i + 2 + hashes..].iter().collect();
                let end = body
                    .find(&closing)
                    .map_or(body.len(), |at| at + closing.len());
                i += 2 + hashes + body[..end].chars().count();
                out.push_str("\"\"");
            }
            '"' => {
                i += 1;
                while i < chars.len() && chars[i] != '"' {
                    i += if chars[i] == '\\' { 2 } else { 1 };
                }
                i += 1;
                out.push_str("\"\"");
            }
            '\'' if next == Some('\\') => {
                i += 2;
                while i < chars.len() && chars[i] != '\'' {
                    i += 1;
                }
                i += 1;
            }
            '\'' if chars.get(i + 2) == Some(&'\'') => i += 3,
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    out
}

/// The paths a `use` tree names, each as its segments.
fn expand(tree: &str) -> Vec<Vec<String>> {
    let tree = tree.trim();
    let Some(open) = tree.find('{') else {
        let path = tree.split(" as ").next().unwrap();
        return vec![path.split("::").map(|s| s.trim().to_string()).collect()];
    };
    let prefix: Vec<String> = tree[..open]
        .trim_end_matches(':')
        .split("::")
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().to_string())
        .collect();
    let inner = &tree[open + 1..tree.rfind('}').unwrap()];
    let (mut items, mut depth, mut start) = (Vec::new(), 0, 0);
    for (i, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(&inner[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    items.push(&inner[start..]);
    items
        .into_iter()
        .filter(|item| !item.trim().is_empty())
        .flat_map(expand)
        .map(|path| prefix.iter().cloned().chain(path).collect())
        .collect()
}

/// The paths of `code`: its `use` trees and the `crate::`, `super::` and
/// `self::` paths written inline.
fn paths(code: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for (at, _) in code.match_indices("use ") {
        let before = code[..at].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        if let Some(end) = code[at..].find(';') {
            out.extend(expand(&code[at + 4..at + end]));
        }
    }
    for root in ["crate::", "super::", "self::"] {
        for (at, _) in code.match_indices(root) {
            let before = code[..at].chars().next_back();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            let rest = &code[at..];
            let end = rest
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .unwrap_or(rest.len());
            out.push(
                rest[..end]
                    .split("::")
                    .filter(|s| !s.is_empty())
                    .map(String::from)
                    .collect(),
            );
        }
    }
    out
}

/// The module `path` names from inside module `from`, if it is one of
/// `modules` (the longest prefix of the path that is).
fn resolve(from: &str, path: &[String], modules: &BTreeMap<String, PathBuf>) -> Option<String> {
    let mut full: Vec<String> = from.split("::").map(String::from).collect();
    let mut rest = path;
    match rest.first().map(String::as_str) {
        Some("crate") => {
            full.clear();
            rest = &rest[1..];
        }
        Some("self") => rest = &rest[1..],
        Some("super") => {
            while rest.first().is_some_and(|s| s == "super") {
                full.pop();
                rest = &rest[1..];
            }
        }
        _ => return None,
    }
    full.extend(rest.iter().cloned());
    (1..=full.len())
        .rev()
        .map(|n| full[..n].join("::"))
        .find(|m| modules.contains_key(m))
}

/// Whether one module holds the other.
fn nested(a: &str, b: &str) -> bool {
    a.starts_with(&format!("{b}::")) || b.starts_with(&format!("{a}::"))
}

/// Each module's imports of other modules.
fn imports(modules: &BTreeMap<String, PathBuf>) -> BTreeMap<String, BTreeSet<String>> {
    modules
        .iter()
        .map(|(module, file)| {
            let text = code(&std::fs::read_to_string(file).unwrap());
            let targets = paths(&text)
                .iter()
                .filter_map(|p| resolve(module, p, modules))
                .filter(|target| target != module)
                .collect();
            (module.clone(), targets)
        })
        .collect()
}

/// The groups of modules that import each other round (Tarjan's strongly
/// connected components of more than one module).
fn cycles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct Search<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        found: Vec<Vec<String>>,
    }
    impl<'a> Search<'a> {
        fn visit(&mut self, v: &'a str) {
            let n = self.index.len();
            self.index.insert(v, n);
            self.low.insert(v, n);
            self.stack.push(v);
            for w in &self.edges[v] {
                if !self.index.contains_key(w.as_str()) {
                    self.visit(w);
                    let low = self.low[v].min(self.low[w.as_str()]);
                    self.low.insert(v, low);
                } else if self.stack.contains(&w.as_str()) {
                    let low = self.low[v].min(self.index[w.as_str()]);
                    self.low.insert(v, low);
                }
            }
            if self.low[v] == self.index[v] {
                let at = self.stack.iter().rposition(|m| *m == v).unwrap();
                let group: Vec<String> = self.stack.drain(at..).map(String::from).collect();
                if group.len() > 1 {
                    self.found.push(group);
                }
            }
        }
    }
    let mut search = Search {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        found: Vec::new(),
    };
    for v in edges.keys() {
        if !search.index.contains_key(v.as_str()) {
            search.visit(v);
        }
    }
    search.found
}

#[test]
fn every_import_goes_down_a_layer() {
    let layers = layers();
    let modules = modules();
    let mut upward = Vec::new();
    for (module, targets) in imports(&modules) {
        let top = module.split("::").next().unwrap();
        let Some(&layer) = layers.get(top) else {
            panic!("module `{top}` is in no layer: add it to ARCHITECTURE.md's list");
        };
        for target in targets {
            let to = target.split("::").next().unwrap();
            if to != top && layers[to] >= layer {
                upward.push(format!("{module} -> {target}"));
            }
        }
    }
    assert!(
        upward.is_empty(),
        "imports that do not go down a layer:\n{}",
        upward.join("\n")
    );
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    let modules = modules();
    let edges: BTreeMap<String, BTreeSet<String>> = imports(&modules)
        .into_iter()
        .map(|(module, targets)| {
            let others = targets
                .into_iter()
                .filter(|t| !nested(&module, t))
                .collect();
            (module, others)
        })
        .collect();
    let found = cycles(&edges);
    assert!(
        found.is_empty(),
        "modules that import each other round: {found:?}"
    );
}

#[test]
fn the_reader_sees_use_trees_and_inline_paths_and_finds_a_cycle() {
    let tree = expand("crate::sim::{body::{Body, ParticleState}, simd as s}");
    assert_eq!(
        tree,
        [
            ["crate", "sim", "body", "Body"].map(String::from).to_vec(),
            ["crate", "sim", "body", "ParticleState"]
                .map(String::from)
                .to_vec(),
            ["crate", "sim", "simd"].map(String::from).to_vec(),
        ]
    );
    let found = paths("let x = crate::io::npy::open(p);\npub use super::table::Table;");
    assert!(found.contains(&["super", "table", "Table"].map(String::from).to_vec()));
    assert!(found.contains(&["crate", "io", "npy", "open"].map(String::from).to_vec()));
    let modules: BTreeMap<String, PathBuf> = ["experiment", "experiment::table", "io::npy", "io"]
        .into_iter()
        .map(|m| (m.to_string(), PathBuf::new()))
        .collect();
    let path = |p: &[&str]| p.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let from = "experiment::seeds";
    assert_eq!(
        resolve(from, &path(&["super", "table", "Table"]), &modules).as_deref(),
        Some("experiment::table")
    );
    assert_eq!(
        resolve("experiment", &path(&["self", "table"]), &modules).as_deref(),
        Some("experiment::table")
    );
    assert_eq!(
        resolve(from, &path(&["crate", "io", "npy", "open"]), &modules).as_deref(),
        Some("io::npy")
    );
    let edges: BTreeMap<String, BTreeSet<String>> = [
        ("a", vec!["b"]),
        ("b", vec!["c"]),
        ("c", vec!["a"]),
        ("d", vec!["a"]),
    ]
    .into_iter()
    .map(|(m, t)| (m.to_string(), t.into_iter().map(String::from).collect()))
    .collect();
    let mut found = cycles(&edges);
    found[0].sort();
    assert_eq!(found, [["a", "b", "c"].map(String::from).to_vec()]);
}
