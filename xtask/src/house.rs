//! `cargo xtask house`: the shape of the workspace, checked.
//!
//! Two rules of the design (issue "Open the house"):
//!
//! - **No crate holds more than a quarter of the workspace's lines** of Rust (every `.rs` file of
//!   every member, tests, benches and examples included; `target/` and `fuzz/` excluded).
//! - **No two modules of a crate import each other**, directly or around a longer circle. A
//!   module's references to another (`crate::a::b`, `super::x`, `use` trees with braces) are read
//!   from its code, not its doc comments; a reference between a module and one of its own
//!   descendants does not count (a parent re-exporting its children, a child using its parent's
//!   types), and every other edge is lifted to the two siblings under the modules' lowest common
//!   ancestor, so a circle anywhere below two siblings is a circle between them.
//!
//! The check is textual (no `rustc`): a path spelled through a `use` alias of a sibling is
//! found through the `use` itself.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The largest share of the workspace's lines one crate may hold.
const MAX_SHARE: f64 = 0.25;

/// One member crate: its directory, its name and its `src/` modules.
struct Member {
    name: String,
    dir: PathBuf,
}

fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if p.is_dir() {
            if name != "target" && name != "fuzz" && !name.starts_with('.') {
                rs_files(&p, out);
            }
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
}

fn members(root: &Path) -> Result<Vec<Member>, String> {
    let text = std::fs::read_to_string(root.join("Cargo.toml")).map_err(|e| e.to_string())?;
    let start = text.find("members = [").ok_or("no workspace members in Cargo.toml")?;
    let list = &text[start..text[start..].find(']').map(|e| start + e).ok_or("unclosed members")?];
    let mut out = Vec::new();
    for dir in list.split('"').skip(1).step_by(2) {
        let manifest =
            std::fs::read_to_string(root.join(dir).join("Cargo.toml")).map_err(|e| e.to_string())?;
        let name = manifest
            .lines()
            .find_map(|l| l.strip_prefix("name = \"").and_then(|r| r.strip_suffix('"')))
            .ok_or(format!("{dir}/Cargo.toml has no package name"))?;
        out.push(Member { name: name.to_string(), dir: root.join(dir) });
    }
    Ok(out)
}

/// The module path of a source file under `src/` (`a/b.rs` and `a/b/mod.rs` are `a::b`).
fn module_of(src: &Path, file: &Path) -> Option<Vec<String>> {
    let rel = file.strip_prefix(src).ok()?;
    let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
    let last = parts.pop()?;
    let stem = last.strip_suffix(".rs")?;
    if parts.is_empty() && (stem == "lib" || stem == "main") {
        return Some(Vec::new());
    }
    if stem != "mod" {
        parts.push(stem.to_string());
    }
    Some(parts)
}

/// Code without comments (line comments, doc comments, block comments) or string literals.
fn code_of(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == b'*' && b.get(i + 1) == Some(&b'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

/// Every path the code names that starts at `crate`, `super` or `self`, with `use` trees
/// expanded (`use crate::{a, b::{c, d}}` names `crate::a`, `crate::b::c`, `crate::b::d`).
fn paths_in(code: &str) -> Vec<Vec<String>> {
    let chars: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    while i < chars.len() {
        if ident(chars[i]) && (i == 0 || !(ident(chars[i - 1]) || chars[i - 1] == ':')) {
            let mut j = i;
            while j < chars.len() && ident(chars[j]) {
                j += 1;
            }
            let word: String = chars[i..j].iter().collect();
            if matches!(word.as_str(), "crate" | "super" | "self") && chars.get(j) == Some(&':') {
                let (paths, end) = tree(&chars, i);
                out.extend(paths);
                i = end.max(i + 1);
                continue;
            }
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// Parse a path or `use` tree starting at `i`; returns the expanded paths and where it ended.
fn tree(chars: &[char], mut i: usize) -> (Vec<Vec<String>>, usize) {
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    let skip_ws = |i: &mut usize| {
        while *i < chars.len() && chars[*i].is_whitespace() {
            *i += 1;
        }
    };
    let mut prefix = Vec::new();
    loop {
        skip_ws(&mut i);
        if i < chars.len() && chars[i] == '{' {
            i += 1;
            let mut all = Vec::new();
            loop {
                skip_ws(&mut i);
                if i >= chars.len() {
                    break;
                }
                if chars[i] == '}' {
                    i += 1;
                    break;
                }
                if chars[i] == ',' {
                    i += 1;
                    continue;
                }
                let start = i;
                let (sub, end) = tree(chars, i);
                for s in sub {
                    let mut p: Vec<String> = prefix.clone();
                    p.extend(s);
                    all.push(p);
                }
                i = if end > start { end } else { i + 1 };
            }
            return (all, i);
        }
        let s = i;
        while i < chars.len() && ident(chars[i]) {
            i += 1;
        }
        if i == s {
            return (vec![prefix], i);
        }
        prefix.push(chars[s..i].iter().collect());
        skip_ws(&mut i);
        if i + 1 < chars.len() && chars[i] == ':' && chars[i + 1] == ':' {
            i += 2;
            continue;
        }
        // `a as b`: the alias does not change the target.
        return (vec![prefix], i);
    }
}

/// The module a path lands in: the longest prefix that is a module of the crate.
fn resolve(from: &[String], path: &[String], modules: &BTreeSet<Vec<String>>) -> Option<Vec<String>> {
    let mut base: Vec<String> = Vec::new();
    let mut rest = path;
    match rest.first().map(String::as_str) {
        Some("crate") => rest = &rest[1..],
        Some("self") => {
            base = from.to_vec();
            rest = &rest[1..];
        }
        Some("super") => {
            base = from.to_vec();
            while rest.first().map(String::as_str) == Some("super") {
                base.pop()?;
                rest = &rest[1..];
            }
        }
        _ => return None,
    }
    let mut best = base.clone();
    let mut cur = base;
    for seg in rest {
        cur.push(seg.clone());
        if modules.contains(&cur) {
            best = cur.clone();
        } else {
            break;
        }
    }
    Some(best)
}

/// The report: per crate, its lines and the circles among its modules.
pub fn run() -> Result<bool, String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().ok_or("no workspace root")?.to_path_buf();
    let members = members(&root)?;
    let mut lines = BTreeMap::new();
    let mut total = 0usize;
    let mut ok = true;
    let mut circles = Vec::new();
    for m in &members {
        let mut files = Vec::new();
        rs_files(&m.dir, &mut files);
        // A member's own directory only: a nested member (tests/signals) counts for itself.
        let nested: Vec<&PathBuf> =
            members.iter().filter(|o| o.dir != m.dir && o.dir.starts_with(&m.dir)).map(|o| &o.dir).collect();
        files.retain(|f| !nested.iter().any(|d| f.starts_with(d)));
        let mut n = 0;
        let src = m.dir.join("src");
        let mut modules = BTreeMap::new();
        for f in &files {
            let text = std::fs::read_to_string(f).map_err(|e| format!("{}: {e}", f.display()))?;
            n += text.lines().count();
            if let Some(module) = module_of(&src, f) {
                modules.insert(module, code_of(&text));
            }
        }
        total += n;
        lines.insert(m.name.clone(), n);
        let known: BTreeSet<Vec<String>> = modules.keys().cloned().collect();
        // Edges lifted to siblings under the lowest common ancestor.
        let mut edges: BTreeMap<Vec<String>, BTreeSet<(String, String)>> = BTreeMap::new();
        for (from, code) in &modules {
            for p in paths_in(code) {
                let Some(to) = resolve(from, &p, &known) else { continue };
                let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
                if common == from.len() || common == to.len() {
                    continue; // ancestor and descendant
                }
                edges
                    .entry(from[..common].to_vec())
                    .or_default()
                    .insert((from[common].clone(), to[common].clone()));
            }
        }
        for (scope, es) in &edges {
            for cycle in cycles(es) {
                let at = if scope.is_empty() { String::new() } else { format!("{}::", scope.join("::")) };
                let inside: Vec<String> = es
                    .iter()
                    .filter(|(a, b)| cycle.contains(a) && cycle.contains(b))
                    .map(|(a, b)| format!("{at}{a} -> {at}{b}"))
                    .collect();
                circles.push(format!(
                    "{}: {{{}}}, through {}",
                    m.name,
                    cycle[..cycle.len() - 1].join(", "),
                    inside.join(", ")
                ));
            }
        }
    }
    println!("lines of Rust per crate ({total} in the workspace; at most {:.0} % each):", MAX_SHARE * 100.0);
    for (name, n) in &lines {
        let share = *n as f64 / total as f64;
        let flag = if share > MAX_SHARE { "  <-- above the limit" } else { "" };
        println!("  {name:<24} {n:>6}  {:>5.1} %{flag}", share * 100.0);
        ok &= share <= MAX_SHARE;
    }
    if circles.is_empty() {
        println!("no module imports one that imports it back");
    } else {
        ok = false;
        println!("modules that import each other:");
        for c in &circles {
            println!("  {c}");
        }
    }
    Ok(ok)
}

/// The circles of a directed graph: one per strongly connected component of more than one
/// node, printed as a closed walk through it.
fn cycles(edges: &BTreeSet<(String, String)>) -> Vec<Vec<String>> {
    let nodes: BTreeSet<&String> = edges.iter().flat_map(|(a, b)| [a, b]).collect();
    let reach = |from: &String| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from.clone()];
        while let Some(n) = stack.pop() {
            for (a, b) in edges {
                if *a == n && seen.insert(b.clone()) {
                    stack.push(b.clone());
                }
            }
        }
        seen
    };
    let mut done = BTreeSet::new();
    let mut out = Vec::new();
    for n in nodes {
        if done.contains(n) {
            continue;
        }
        let fwd = reach(n);
        if !fwd.contains(n) {
            continue;
        }
        let scc: Vec<String> = fwd.iter().filter(|m| reach(m).contains(n)).cloned().collect();
        done.extend(scc.iter().cloned());
        let mut walk = vec![n.clone()];
        walk.extend(scc.iter().filter(|m| *m != n).cloned());
        walk.push(n.clone());
        out.push(walk);
    }
    out
}
