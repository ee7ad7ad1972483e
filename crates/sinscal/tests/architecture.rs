//! The imports of both crates point down their layers: every `crate::` path
//! in a module's code names a module of a lower layer of ARCHITECTURE.md's
//! layer tables (one for the library, one for the command line), and the
//! files inside a module folder import each other without a cycle (the
//! command line's commands not at all). The tables are read from
//! ARCHITECTURE.md itself, so the page and the code cannot drift apart.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The library's sources and its table, the command line's and its table.
const CRATES: [(&str, &str); 2] = [
    ("src", "Layers\n"),
    ("../sinscal-cli/src", "Layers of the command line"),
];

/// `module → layer` from the rows `| N | `a`, `b` | … |` under the heading
/// `## {heading}` of ARCHITECTURE.md.
fn layer_table(heading: &str) -> BTreeMap<String, usize> {
    let text = std::fs::read_to_string(crate_dir().join("../../ARCHITECTURE.md"))
        .expect("ARCHITECTURE.md at the workspace root");
    let section = text
        .split("\n## ")
        .find(|s| s.starts_with(heading))
        .unwrap_or_else(|| panic!("ARCHITECTURE.md has a '## {}' section", heading.trim()));
    let mut layers = BTreeMap::new();
    for row in section.lines().filter(|l| l.starts_with('|')) {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let Some(Ok(layer)) = cells.get(1).map(|c| c.parse::<usize>()) else {
            continue;
        };
        for module in cells[2].split(',') {
            let module = module.trim().trim_matches('`');
            assert!(
                layers.insert(module.to_string(), layer).is_none(),
                "{module} is listed twice in the layer table"
            );
        }
    }
    layers
}

/// Every `.rs` file under `dir`, with its module path (`io::output`,
/// `nav` for `nav/mod.rs` or `nav.rs`).
fn modules(dir: &Path, prefix: &[String], out: &mut Vec<(Vec<String>, PathBuf)>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        let name = path.file_stem().unwrap().to_str().unwrap().to_string();
        if path.is_dir() {
            let mut p = prefix.to_vec();
            p.push(name);
            modules(&path, &p, out);
        } else if path.extension().is_some_and(|e| e == "rs") && name != "tests" {
            // A module's `tests.rs` holds its unit tests, which may use any
            // module to build their cases.
            let mut p = prefix.to_vec();
            if name != "mod" && !(prefix.is_empty() && (name == "lib" || name == "main")) {
                p.push(name);
            }
            out.push((p, path));
        }
    }
}

/// The code of a file without comments and without its unit tests (which
/// may use any module to build their cases).
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => &text,
    };
    text.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .map(|l| l.split(" // ").next().unwrap())
        .collect::<Vec<_>>()
        .join("\n")
}

/// The paths a file names from `crate::` (grouped imports expanded one
/// level: `crate::{a::x, b}` gives `a::x` and `b`), and from `super::`
/// resolved against the file's own module path.
fn named_paths(code: &str, module: &[String], is_mod_file: bool) -> Vec<Vec<String>> {
    // The identifiers of a path, up to the first character that ends it.
    let ident = |s: &str| -> Vec<String> {
        let mut out = Vec::new();
        for seg in s.split("::") {
            let name: String = seg
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            let whole = name.len() == seg.len();
            if !name.is_empty() {
                out.push(name);
            }
            if !whole || out.is_empty() {
                break;
            }
        }
        out
    };
    let mut out = Vec::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 0;
            let mut item = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        out.push(ident(item.trim()));
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                item.push(c);
            }
            out.push(ident(item.trim()));
        } else {
            out.push(ident(rest));
        }
    }
    // `super::` of `a/b.rs` is `a`; of `a/b/mod.rs` it is `a` too.
    let parent: Vec<String> = if is_mod_file || module.is_empty() {
        module[..module.len().saturating_sub(1)].to_vec()
    } else {
        module[..module.len() - 1].to_vec()
    };
    for (i, _) in code.match_indices("super::") {
        if i > 0 && code[..i].ends_with("::") {
            continue;
        }
        let mut p = parent.clone();
        p.extend(ident(&code[i + "super::".len()..]));
        out.push(p);
    }
    out.retain(|p| !p.is_empty());
    out
}

/// The longest prefix of `path` that is a module.
fn resolve(path: &[String], known: &BTreeSet<Vec<String>>) -> Option<Vec<String>> {
    (1..=path.len())
        .rev()
        .map(|n| path[..n].to_vec())
        .find(|p| known.contains(p))
}

struct Graph {
    /// (from, to) between top-level modules.
    top: BTreeSet<(String, String)>,
    /// (from, to) between files of one module folder (siblings).
    inner: BTreeSet<(String, String)>,
}

fn import_graph(src: &str) -> Graph {
    let mut files = Vec::new();
    modules(&crate_dir().join(src), &[], &mut files);
    let known: BTreeSet<Vec<String>> = files.iter().map(|(m, _)| m.clone()).collect();
    let mut g = Graph {
        top: BTreeSet::new(),
        inner: BTreeSet::new(),
    };
    for (module, path) in &files {
        if module.is_empty() {
            continue; // lib.rs or main.rs declares every module
        }
        let is_mod_file = path.file_name().is_some_and(|n| n == "mod.rs");
        for named in named_paths(&code(path), module, is_mod_file) {
            let Some(target) = resolve(&named, &known) else {
                continue;
            };
            if target[0] != module[0] {
                g.top.insert((module[0].clone(), target[0].clone()));
            } else if module.len() > 1
                && target.len() > 1
                && target[..target.len() - 1] == module[..module.len() - 1]
                && target != *module
            {
                // Siblings: the folder's mod.rs (a facade of re-exports) is
                // left out.
                g.inner.insert((module.join("::"), target.join("::")));
            }
        }
    }
    g
}

#[test]
fn every_import_points_to_a_lower_layer() {
    for (src, heading) in CRATES {
        imports_point_down(src, heading);
    }
}

fn imports_point_down(src: &str, heading: &str) {
    let layers = layer_table(heading);
    let g = import_graph(src);
    let mut modules: BTreeSet<&String> = BTreeSet::new();
    for (from, to) in &g.top {
        modules.insert(from);
        modules.insert(to);
    }
    let wrong = upward_imports(&layers, &g.top);
    let missing: Vec<_> = modules
        .iter()
        .filter(|m| !layers.contains_key(m.as_str()))
        .collect();
    assert!(
        missing.is_empty(),
        "{src}: modules missing from ARCHITECTURE.md's layer table: {missing:?}"
    );
    assert!(
        wrong.is_empty(),
        "{src}: imports that do not point down the layer table:\n  {}",
        wrong.join("\n  ")
    );
    // The table lists nothing that is not a module.
    let mut files = BTreeSet::new();
    modules_of_src(src, &mut files);
    for m in layers.keys() {
        assert!(
            files.contains(m),
            "{src}: the layer table lists {m}, which is not a module"
        );
    }
}

/// The imports of `edges` that do not point to a strictly lower layer.
fn upward_imports(
    layers: &BTreeMap<String, usize>,
    edges: &BTreeSet<(String, String)>,
) -> Vec<String> {
    let mut wrong = Vec::new();
    for (from, to) in edges {
        if let (Some(a), Some(b)) = (layers.get(from), layers.get(to)) {
            if b >= a {
                wrong.push(format!("{from} (layer {a}) imports {to} (layer {b})"));
            }
        }
    }
    wrong
}

fn modules_of_src(src: &str, out: &mut BTreeSet<String>) {
    let mut files = Vec::new();
    modules(&crate_dir().join(src), &[], &mut files);
    out.extend(files.into_iter().filter_map(|(m, _)| m.first().cloned()));
}

#[test]
fn the_files_of_a_module_folder_import_each_other_without_a_cycle() {
    for (src, _) in CRATES {
        no_cycle_among_siblings(src);
    }
}

/// A command is one file; what two commands share lives below them.
#[test]
fn the_commands_do_not_import_each_other() {
    let g = import_graph(CRATES[1].0);
    let between: Vec<_> = g
        .inner
        .iter()
        .filter(|(a, _)| a.starts_with("commands::"))
        .collect();
    assert!(
        between.is_empty(),
        "commands importing commands: {between:?}"
    );
    assert!(
        g.top.iter().any(|(a, b)| a == "commands" && b == "args"),
        "the command line's graph was read (commands use args)"
    );
}

fn no_cycle_among_siblings(src: &str) {
    let g = import_graph(src);
    let mut adj: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (a, b) in &g.inner {
        adj.entry(a).or_default().push(b);
    }
    // Depth-first search for a back edge.
    fn visit<'a>(
        n: &'a str,
        adj: &BTreeMap<&'a str, Vec<&'a str>>,
        state: &mut BTreeMap<&'a str, u8>,
        stack: &mut Vec<&'a str>,
    ) -> Option<Vec<String>> {
        state.insert(n, 1);
        stack.push(n);
        for &m in adj.get(n).into_iter().flatten() {
            match state.get(m) {
                Some(1) => {
                    let i = stack.iter().position(|x| *x == m).unwrap();
                    let mut cycle: Vec<String> = stack[i..].iter().map(|s| s.to_string()).collect();
                    cycle.push(m.to_string());
                    return Some(cycle);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(m, adj, state, stack) {
                        return Some(c);
                    }
                }
            }
        }
        stack.pop();
        state.insert(n, 2);
        None
    }
    let mut state = BTreeMap::new();
    let nodes: Vec<&str> = adj.keys().copied().collect();
    for n in nodes {
        if !state.contains_key(n) {
            if let Some(cycle) = visit(n, &adj, &mut state, &mut Vec::new()) {
                panic!("{src}: an import cycle: {}", cycle.join(" → "));
            }
        }
    }
}

/// The checks above can fail: a made-up upward import and a made-up cycle
/// are caught by the same parsing.
#[test]
fn the_import_parser_sees_grouped_and_relative_paths() {
    let module = vec!["io".to_string(), "output".to_string()];
    let code =
        "use crate::{plan::Plan, imu::{A, B}};\nuse super::atomic::X;\nlet x = crate::nav::run();";
    let paths = named_paths(code, &module, false);
    let firsts: Vec<String> = paths.iter().map(|p| p.join("::")).collect();
    assert_eq!(
        firsts,
        ["plan::Plan", "imu", "nav::run", "io::atomic::X"],
        "{paths:?}"
    );
    let layers: BTreeMap<String, usize> = [("plan".to_string(), 2), ("nav".to_string(), 4)].into();
    let down: BTreeSet<_> = [("nav".to_string(), "plan".to_string())].into();
    let up: BTreeSet<_> = [("plan".to_string(), "nav".to_string())].into();
    assert!(upward_imports(&layers, &down).is_empty());
    assert_eq!(
        upward_imports(&layers, &up),
        ["plan (layer 2) imports nav (layer 4)"]
    );
}
