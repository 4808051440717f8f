//! The import graph of `src/` has no circles: no two modules under one parent reach each other through
//! `crate::` or `super::` paths (a parent using its children, and children using their parent, are not
//! circles). Guards against the circles issue 19 broke (`geometry` ↔ `scene`, `replay::metrics` ↔
//! `replay::record`, `eval::{cross, record, tracklets}`, `cli::bench` ↔ `cli::bench_ingest`) coming back.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

type Module = Vec<String>;

/// Every `.rs` file under `src/` as its module path (`src/eval/cross.rs` is `eval::cross`, `src/eval/mod.rs`
/// is `eval`, `src/lib.rs` and `src/main.rs` the root).
fn modules(src: &Path) -> BTreeMap<Module, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("src/ is readable") {
            let path = entry.expect("a directory entry").path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let relative = path.strip_prefix(src).expect("under src/").with_extension("");
            let mut module: Module = relative.iter().map(|c| c.to_string_lossy().into_owned()).collect();
            if module.last().is_some_and(|m| m == "mod") || module == ["lib"] || module == ["main"] {
                module.pop();
            }
            out.insert(module, path);
        }
    }
    out
}

/// The paths after each `crate::` or `super::` in `text`, `{a, b::c}` groups expanded, each starting with
/// `crate` or `super`.
fn paths(text: &str) -> Vec<Vec<String>> {
    fn ident(b: &[u8], mut i: usize) -> (usize, Option<String>) {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        let start = i;
        while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
            i += 1;
        }
        (
            i,
            (i > start).then(|| String::from_utf8_lossy(&b[start..i]).into_owned()),
        )
    }
    // Parses `ident(::ident)*` or a `{...}` group after `prefix`; returns where it stopped.
    fn parse(b: &[u8], mut i: usize, prefix: &[String], out: &mut Vec<Vec<String>>) -> usize {
        let mut path = prefix.to_vec();
        loop {
            let (j, name) = ident(b, i);
            if let Some(name) = name {
                path.push(name);
                i = j;
                if b[i..].starts_with(b"::") {
                    i += 2;
                    continue;
                }
                out.push(path);
                return i;
            }
            if b.get(j) == Some(&b'{') {
                i = j + 1;
                loop {
                    i = parse(b, i, &path, out);
                    while i < b.len() && (b[i].is_ascii_whitespace() || b[i] == b',') {
                        i += 1;
                    }
                    if i >= b.len() || b[i] == b'}' {
                        return i + 1;
                    }
                }
            }
            out.push(path);
            return j;
        }
    }
    let b = text.as_bytes();
    let mut out = Vec::new();
    for root in ["crate", "super"] {
        let needle = format!("{root}::");
        for (at, _) in text.match_indices(&needle) {
            let after_word = at == 0 || !(b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_');
            if after_word {
                parse(b, at + needle.len(), &[root.to_string()], &mut out);
            }
        }
    }
    out
}

/// Edges between sibling modules: `a::x -> a::y` where a file of `a::x` (or below) names an item of `a::y`
/// (or below). Test modules and comments are left out.
fn sibling_edges(modules: &BTreeMap<Module, PathBuf>) -> BTreeSet<(Module, Module)> {
    let mut edges = BTreeSet::new();
    for (module, file) in modules {
        let text = std::fs::read_to_string(file).expect("a source file");
        let code = text.split("#[cfg(test)]").next().expect("split gives one part");
        let code: String = code
            .lines()
            .map(|l| l.split("//").next().expect("split gives one part"))
            .collect::<Vec<_>>()
            .join("\n");
        for path in paths(&code) {
            let mut target: Module = if path[0] == "crate" {
                path[1..].to_vec()
            } else {
                let parent = &module[..module.len().saturating_sub(1)];
                parent.iter().cloned().chain(path[1..].iter().cloned()).collect()
            };
            while !target.is_empty() && !modules.contains_key(&target) {
                target.pop();
            }
            let common = module.iter().zip(&target).take_while(|(a, b)| a == b).count();
            if common == module.len() || common == target.len() {
                continue;
            }
            edges.insert((module[..=common].to_vec(), target[..=common].to_vec()));
        }
    }
    edges
}

/// The strongly connected components with more than one module (Tarjan's algorithm).
fn circles(edges: &BTreeSet<(Module, Module)>) -> Vec<Vec<Module>> {
    struct Tarjan<'a> {
        next: BTreeMap<&'a Module, Vec<&'a Module>>,
        index: BTreeMap<&'a Module, (usize, usize)>,
        stack: Vec<&'a Module>,
        found: Vec<Vec<Module>>,
    }
    impl<'a> Tarjan<'a> {
        fn visit(&mut self, v: &'a Module) {
            let n = self.index.len();
            self.index.insert(v, (n, n));
            self.stack.push(v);
            for w in self.next.get(v).cloned().unwrap_or_default() {
                let low = match self.index.get(w) {
                    None => {
                        self.visit(w);
                        self.index[w].1
                    }
                    Some(&(i, _)) if self.stack.contains(&w) => i,
                    Some(_) => continue,
                };
                let entry = self.index.get_mut(v).expect("visited");
                entry.1 = entry.1.min(low);
            }
            let (i, low) = self.index[v];
            if i == low {
                let at = self.stack.iter().rposition(|m| *m == v).expect("on the stack");
                let component: Vec<Module> = self.stack.drain(at..).cloned().collect();
                if component.len() > 1 {
                    self.found.push(component);
                }
            }
        }
    }
    let mut t = Tarjan {
        next: BTreeMap::new(),
        index: BTreeMap::new(),
        stack: Vec::new(),
        found: Vec::new(),
    };
    for (a, b) in edges {
        t.next.entry(a).or_default().push(b);
    }
    let starts: Vec<&Module> = t.next.keys().copied().collect();
    for v in starts {
        if !t.index.contains_key(v) {
            t.visit(v);
        }
    }
    t.found
}

#[test]
fn the_modules_of_src_import_each_other_without_circles() {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src");
    let modules = modules(&src);
    assert!(
        modules.contains_key(&vec!["eval".to_string(), "cross".to_string()]),
        "src/ was walked"
    );
    let edges = sibling_edges(&modules);
    let found: Vec<String> = circles(&edges)
        .iter()
        .map(|component| {
            let name = |m: &Module| m.join("::");
            let inside: Vec<String> = edges
                .iter()
                .filter(|(a, b)| component.contains(a) && component.contains(b))
                .map(|(a, b)| format!("{} -> {}", name(a), name(b)))
                .collect();
            inside.join(", ")
        })
        .collect();
    assert!(found.is_empty(), "circles in the import graph: {found:#?}");
}

#[test]
fn the_circle_check_finds_a_circle() {
    let edges: BTreeSet<(Module, Module)> = [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")]
        .into_iter()
        .map(|(a, b)| (vec![a.to_string()], vec![b.to_string()]))
        .collect();
    let found = circles(&edges);
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].len(), 3, "{found:?}");
    let grouped = paths("use crate::eval::{cross::{self, LinkCounts}, record};\nsuper::x::y()");
    let expected = [
        vec!["crate", "eval", "cross", "self"],
        vec!["crate", "eval", "cross", "LinkCounts"],
        vec!["crate", "eval", "record"],
        vec!["super", "x", "y"],
    ];
    let expected: Vec<Vec<String>> = expected
        .iter()
        .map(|p| p.iter().map(|s| s.to_string()).collect())
        .collect();
    assert_eq!(grouped, expected);
}
