//! The crate's layering is a tested contract: every top-level module of `src/` sits in one layer
//! of [`LAYERS`], and may use only modules of layers below its own. So dependencies run one way
//! (no module imports one above it, no two modules import each other), and a new back edge fails
//! this test with the file and line that made it.
//!
//! `cargo test --test it architecture:: -- --nocapture` prints the import graph.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Bottom to top. A module may use modules of lower layers only (not its own layer's).
const LAYERS: &[(&str, &[&str])] = &[
    // A parameter's error, which every layer's constructors return.
    ("parameter errors", &["param"]),
    // How numbers and names are written for people; every layer's messages use it.
    ("text", &["text"]),
    ("leaves", &["numeric", "seeds", "stats"]),
    (
        "model",
        &["model", "reference", "integrate", "adaptive", "design"],
    ),
    ("control laws", &["control"]),
    ("closed loop", &["sim"]),
    ("rare events", &["rare"]),
    ("registry", &["registry", "paper", "build_info"]),
    ("experiment", &["experiment"]),
    ("columns", &["columns"]),
    ("store", &["store"]),
    ("execution", &["exec"]),
    ("analysis", &["analysis", "perf"]),
    ("operations", &["ops"]),
    ("command line", &["cli"]),
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|(_, ms)| ms.contains(&module))
}

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a line without its `//` comment (doc links name modules without using them).
fn code(line: &str) -> &str {
    match line.find("//") {
        Some(i) => &line[..i],
        None => line,
    }
}

/// Top-level modules a piece of code names through `crate::` paths, including grouped imports
/// (`use crate::{a::X, b}`), with the line of each.
fn named_modules(text: &str) -> Vec<(usize, String)> {
    // Comments out, lines joined (a group may span lines), each byte's line remembered.
    let mut joined = String::new();
    let mut line_of = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let c = code(raw);
        joined.push_str(c);
        joined.push(' ');
        line_of.extend(std::iter::repeat_n(n + 1, c.len() + 1));
    }
    let ident = |s: &str| -> String {
        s.trim_start()
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut found = Vec::new();
    for (i, _) in joined.match_indices("crate::") {
        let after = &joined[i + 7..];
        let Some(group) = after.strip_prefix('{') else {
            found.push((line_of[i], ident(after)));
            continue;
        };
        // The group's top-level items: split at commas outside nested braces.
        let (mut depth, mut item_start) = (0usize, 0usize);
        for (j, c) in group.char_indices() {
            match c {
                '{' => depth += 1,
                '}' if depth == 0 => {
                    found.push((line_of[i], ident(&group[item_start..j])));
                    break;
                }
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    found.push((line_of[i], ident(&group[item_start..j])));
                    item_start = j + 1;
                }
                _ => {}
            }
        }
    }
    found.retain(|(_, n)| !n.is_empty());
    found
}

/// `module → (used module → first place it is used)`.
fn graph() -> BTreeMap<String, BTreeMap<String, String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut g: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    for f in files {
        let rel = f.strip_prefix(&src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = first.trim_end_matches(".rs").to_string();
        if module == "lib" || module == "main" {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let entry = g.entry(module.clone()).or_default();
        for (line, used) in named_modules(&text) {
            if used != module && layer_of(&used).is_some() {
                entry
                    .entry(used)
                    .or_insert_with(|| format!("src/{}:{line}", rel.display()));
            }
        }
    }
    g
}

#[test]
fn every_module_has_a_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut missing = BTreeSet::new();
    for e in std::fs::read_dir(&src).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        let module = name.trim_end_matches(".rs");
        if module != "lib" && module != "main" && layer_of(module).is_none() {
            missing.insert(module.to_string());
        }
    }
    assert!(
        missing.is_empty(),
        "top-level modules without a layer in tests/architecture.rs: {missing:?}"
    );
}

#[test]
fn dependencies_run_one_way() {
    let g = graph();
    let mut back_edges = Vec::new();
    for (module, uses) in &g {
        println!(
            "{module} → {}",
            uses.keys().cloned().collect::<Vec<_>>().join(", ")
        );
        let Some(here) = layer_of(module) else {
            continue;
        };
        for (used, at) in uses {
            let there = layer_of(used).unwrap();
            if there >= here {
                back_edges.push(format!(
                    "{module} (layer '{}') uses {used} (layer '{}') at {at}",
                    LAYERS[here].0, LAYERS[there].0
                ));
            }
        }
    }
    assert!(
        back_edges.is_empty(),
        "imports that run up or sideways:\n  {}",
        back_edges.join("\n  ")
    );
}

/// The scanner itself: grouped imports and plain paths are both seen, comments are not.
#[test]
fn the_scanner_sees_grouped_and_plain_paths() {
    let text = "use crate::{store::Shard, exec};\n// crate::cli is a doc mention\nlet x = crate::stats::wilson(1, 2, 3.0);\nuse crate::{\n    analysis::group::{Key, Summary},\n    text,\n};\n";
    let names: Vec<String> = named_modules(text).into_iter().map(|(_, n)| n).collect();
    assert_eq!(names, ["store", "exec", "stats", "analysis", "text"]);
}

/// The longest a function in `src/` (or `python/src/`) may be, in lines (signature to closing brace).
const MAX_FUNCTION_LINES: usize = 80;

/// Functions allowed to be longer, with the most lines each may have: the hot loop (one
/// function on purpose: the compiler keeps its state in registers) and a table of published
/// coefficients. Nothing else may exceed the limit: split it.
const LONG_FUNCTIONS: &[(&str, &str, usize)] = &[
    ("src/sim/sampled_loop.rs", "simulate", 210),
    // Six tables of published coefficients (AS 241), one polynomial each: splitting them from
    // the three lines that use them would only scatter the algorithm.
    ("src/stats/intervals.rs", "normal_quantile", 90),
];

/// `(file, function, lines)` of every `fn` with a body in `text`: from the line of `fn` to the
/// closing brace at the same indentation (rustfmt's layout).
fn function_lengths(file: &str, text: &str) -> Vec<(String, String, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i];
        let trimmed = l.trim_start();
        let indent = l.len() - trimmed.len();
        let after_vis = ["pub(crate) ", "pub(super) ", "pub "]
            .iter()
            .find_map(|p| trimmed.strip_prefix(p))
            .unwrap_or(trimmed);
        let after_quals = ["const ", "unsafe ", "async "]
            .iter()
            .fold(after_vis, |s, q| s.strip_prefix(q).unwrap_or(s));
        let Some(rest) = after_quals.strip_prefix("fn ") else {
            i += 1;
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        // The body opens on the signature's last line; a declaration without one ends in `;`.
        let mut j = i;
        while j < lines.len() && !lines[j].trim_end().ends_with('{') {
            if lines[j].trim_end().ends_with(';') {
                break;
            }
            j += 1;
        }
        if j >= lines.len() || !lines[j].trim_end().ends_with('{') {
            i = j + 1;
            continue;
        }
        let close = format!("{}}}", " ".repeat(indent));
        let mut k = j + 1;
        while k < lines.len() && !lines[k].starts_with(&close) {
            k += 1;
        }
        out.push((file.to_string(), name, k - i + 1));
        i = j + 1; // nested functions are measured too
    }
    out
}

#[test]
fn no_function_grows_past_the_limit() {
    // The library, and the Python package's Rust half (python/src), under the same rule.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    rust_files(&root.join("python").join("src"), &mut files);
    let mut too_long = Vec::new();
    for f in files {
        let rel = f
            .strip_prefix(root)
            .unwrap()
            .display()
            .to_string()
            .replace('\\', "/");
        let text = std::fs::read_to_string(&f).unwrap();
        for (file, name, n) in function_lengths(&rel, &text) {
            let allowed = LONG_FUNCTIONS
                .iter()
                .find(|(f, fun, _)| *f == file && *fun == name)
                .map_or(MAX_FUNCTION_LINES, |e| e.2);
            if n > allowed {
                too_long.push(format!(
                    "{file}: fn {name} is {n} lines (at most {allowed})"
                ));
            }
        }
    }
    assert!(
        too_long.is_empty(),
        "split these functions (or, for a table, say why in LONG_FUNCTIONS):\n  {}",
        too_long.join("\n  ")
    );
}

/// The measure itself, on a known text.
#[test]
fn function_lengths_count_signature_to_brace() {
    let text = "pub fn a(\n    x: u8,\n) -> u8 {\n    x\n}\nfn decl();\nimpl T {\n    pub(crate) fn b() {\n        let _ = 1;\n    }\n}\n";
    let got: Vec<(String, usize)> = function_lengths("f.rs", text)
        .into_iter()
        .map(|(_, n, l)| (n, l))
        .collect();
    assert_eq!(got, [("a".to_string(), 5), ("b".to_string(), 3)]);
}

/// The repository carries what Cargo.toml declares and what a citation needs, and keeps build
/// and example outputs out.
#[test]
fn licences_citation_and_ignored_outputs() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let cargo = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    assert!(cargo.contains(r#"license = "MIT OR Apache-2.0""#));
    let mit = std::fs::read_to_string(root.join("LICENSE-MIT")).unwrap();
    assert!(mit.contains("Permission is hereby granted"));
    let apache = std::fs::read_to_string(root.join("LICENSE-APACHE")).unwrap();
    assert!(apache.contains("Apache License") && apache.contains("Version 2.0"));
    let cff = std::fs::read_to_string(root.join("CITATION.cff")).unwrap();
    for needle in [
        "cff-version:",
        "Jun",
        "Caracciolo",
        "A robust trajectory tracking controller",
    ] {
        assert!(cff.contains(needle), "CITATION.cff lacks {needle}");
    }
    let ignore = std::fs::read_to_string(root.join(".gitignore")).unwrap();
    for pattern in ["*.egg-info/", "/figures/", "/*.html", "/out"] {
        assert!(
            ignore.lines().any(|l| l == pattern),
            ".gitignore lacks {pattern}"
        );
    }
    let req = std::fs::read_to_string(root.join("analysis/requirements.txt")).unwrap();
    assert!(req.contains("ipykernel") && req.contains("nbclient"));
}

/// The identifiers named right after `prefix` in `text` (comments out): `prefix::a`, and each
/// item of a group `prefix::{a, b::c}`. A prefix counts only where a path starts (not inside
/// `x::prefix::`), so `super::` does not match the second half of `super::super::`.
fn names_after(text: &str, prefix: &str) -> Vec<String> {
    let ident = |s: &str| -> String {
        s.trim_start()
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    for (i, _) in text.match_indices(prefix) {
        let before = text[..i].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        let after = &text[i + prefix.len()..];
        match after.strip_prefix('{') {
            None => out.push(ident(after)),
            Some(group) => {
                let (mut depth, mut start) = (0usize, 0usize);
                for (j, c) in group.char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' if depth == 0 => {
                            out.push(ident(&group[start..j]));
                            break;
                        }
                        '}' => depth -= 1,
                        ',' if depth == 0 => {
                            out.push(ident(&group[start..j]));
                            start = j + 1;
                        }
                        _ => {}
                    }
                }
            }
        }
    }
    out.retain(|n| !n.is_empty());
    out
}

/// A file's code without comments and without its test module (whose `super::` is the file
/// itself), its lines joined (a path or group may span lines).
fn code_of(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .take_while(|l| l.trim() != "#[cfg(test)]")
        .map(code)
        .collect::<Vec<_>>()
        .join(" ")
}

/// The `use` statements of `code` that re-export (`pub use …;`, `pub(crate) use …;`), each
/// as its text after `use`.
fn reexport_statements(code: &str) -> Vec<&str> {
    let mut out = Vec::new();
    for (i, _) in code.match_indices("use ") {
        let head = code[..i].trim_end();
        if !(head.ends_with("pub") || head.ends_with(')')) {
            continue;
        }
        if let Some(end) = code[i..].find(';') {
            out.push(&code[i + 4..i + end]);
        }
    }
    out
}

/// The file-level import graph of one folder of `src/` (`module` its path, `a::b`): its
/// files and subfolders as units, and its `mod.rs` as the unit `mod`. A unit uses another
/// when it names it (`super::x`, `crate::a::b::x`), or an item `mod.rs` re-exports from it;
/// any other item named there belongs to `mod`. `mod.rs`'s own `mod x;` declarations and
/// re-exports are not uses.
fn folder_graph(dir: &Path, module: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut units = BTreeSet::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        if p.is_dir() || (p.extension().is_some_and(|x| x == "rs") && name != "mod") {
            units.insert(name);
        }
    }
    let mod_code = code_of(&dir.join("mod.rs"));
    // Re-exported item → the unit it comes from.
    let mut from: BTreeMap<String, String> = BTreeMap::new();
    for stmt in reexport_statements(&mod_code) {
        let stmt = stmt.trim().trim_start_matches("self::");
        let head: String = stmt
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if !units.contains(&head) {
            continue;
        }
        for word in stmt[head.len()..].split(|c: char| !(c.is_alphanumeric() || c == '_')) {
            if !word.is_empty() {
                from.insert(word.to_string(), head.clone());
            }
        }
    }
    let resolve = |name: &str| -> Option<String> {
        match name {
            "self" | "super" | "crate" => None,
            n if units.contains(n) => Some(n.to_string()),
            n => Some(from.get(n).cloned().unwrap_or_else(|| "mod".to_string())),
        }
    };
    let abs = format!("crate::{module}::");
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    // mod.rs: without its declarations and re-exports.
    let mut own = mod_code.clone();
    for stmt in reexport_statements(&mod_code) {
        own = own.replace(stmt, "");
    }
    let mut names = names_after(&own, &abs);
    names.extend(names_after(&own, "self::"));
    for u in &units {
        if !names_after(&own, &format!("{u}::")).is_empty() {
            names.push(u.clone());
        }
    }
    g.insert(
        "mod".into(),
        names
            .iter()
            .filter_map(|n| resolve(n))
            .filter(|u| u != "mod")
            .collect(),
    );
    for u in &units {
        let mut files = vec![];
        let single = dir.join(format!("{u}.rs"));
        if single.is_file() {
            files.push((single, 0));
        }
        if dir.join(u).is_dir() {
            let mut inner = vec![];
            rust_files(&dir.join(u), &mut inner);
            for f in inner {
                let rel = f.strip_prefix(dir.join(u)).unwrap();
                let mut depth = rel.components().count();
                if f.file_name().unwrap() == "mod.rs" {
                    depth -= 1;
                }
                files.push((f, depth));
            }
        }
        let mut uses = BTreeSet::new();
        for (f, depth) in files {
            let text = code_of(&f);
            let mut names = names_after(&text, &abs);
            names.extend(names_after(&text, &"super::".repeat(depth + 1)));
            uses.extend(names.iter().filter_map(|n| resolve(n)));
        }
        uses.remove(u);
        g.insert(u.clone(), uses);
    }
    for uses in g.values_mut() {
        uses.retain(|v| v == "mod" || units.contains(v));
    }
    g
}

/// The groups of units of `g` that reach one another (the cycles), each sorted.
fn cycles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    let reach = |from: &str| -> BTreeSet<String> {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from.to_string()];
        while let Some(u) = stack.pop() {
            for v in g.get(&u).into_iter().flatten() {
                if seen.insert(v.clone()) {
                    stack.push(v.clone());
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<&String, BTreeSet<String>> = g.keys().map(|u| (u, reach(u))).collect();
    let mut out: Vec<Vec<String>> = vec![];
    for u in g.keys() {
        if !reaches[u].contains(u) || out.iter().any(|c| c.contains(u)) {
            continue;
        }
        let c: Vec<String> = g
            .keys()
            .filter(|v| reaches[u].contains(*v) && reaches[*v].contains(u))
            .cloned()
            .collect();
        out.push(c);
    }
    out
}

/// Every folder of `src/` with a `mod.rs`, as `(directory, module path)`.
fn folders() -> Vec<(PathBuf, String)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = vec![];
    rust_files(&src, &mut files);
    let mut out: Vec<(PathBuf, String)> = files
        .iter()
        .filter(|f| f.file_name().unwrap() == "mod.rs")
        .map(|f| {
            let dir = f.parent().unwrap().to_path_buf();
            let module = dir
                .strip_prefix(&src)
                .unwrap()
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("::");
            (dir, module)
        })
        .collect();
    out.sort();
    out
}

/// Folders whose files still import one another around a loop: debt, each to be untied. The
/// list may only shrink: a new loop fails the test, and so does a listed one that is gone
/// (take it off the list).
const KNOWN_FOLDER_CYCLES: &[(&str, &[&str])] = &[];

/// Inside each folder too, the files form layers: no two files import each other, directly
/// or around a loop (`mod.rs` counts as a file; an item it re-exports counts as the file it
/// comes from).
#[test]
fn the_files_of_each_folder_form_layers() {
    let mut found: Vec<(String, Vec<String>)> = vec![];
    for (dir, module) in folders() {
        for c in cycles(&folder_graph(&dir, &module)) {
            found.push((module.clone(), c));
        }
    }
    let known: Vec<(String, Vec<String>)> = KNOWN_FOLDER_CYCLES
        .iter()
        .map(|(m, c)| (m.to_string(), c.iter().map(|s| s.to_string()).collect()))
        .collect();
    let new: Vec<String> = found
        .iter()
        .filter(|f| !known.contains(f))
        .map(|(m, c)| format!("src/{}: {}", m.replace("::", "/"), c.join(" ↔ ")))
        .collect();
    let gone: Vec<String> = known
        .iter()
        .filter(|k| !found.contains(k))
        .map(|(m, c)| format!("{m}: {}", c.join(", ")))
        .collect();
    assert!(
        new.is_empty() && gone.is_empty(),
        "files that import each other (move what both need into a file both use):\n  {}\nuntied, so take them off KNOWN_FOLDER_CYCLES:\n  {}",
        new.join("\n  "),
        gone.join("\n  ")
    );
}

/// The folder scanner on a known folder: the planted loop through a re-export is seen, the
/// one-way file is not in it.
#[test]
fn the_folder_scanner_sees_loops_through_reexports() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    std::fs::write(
        d.join("mod.rs"),
        "mod a;\nmod b;\nmod c;\npub use a::Alpha;\n// b::nothing in a comment\nfn f() -> c::Gamma { todo!() }\n",
    )
    .unwrap();
    std::fs::write(d.join("a.rs"), "use super::b::Beta;\npub struct Alpha;\n").unwrap();
    std::fs::write(
        d.join("b.rs"),
        "use crate::m::Alpha;\nuse super::super::other::X;\npub struct Beta;\n",
    )
    .unwrap();
    std::fs::write(d.join("c.rs"), "pub struct Gamma;\n").unwrap();
    let g = folder_graph(d, "m");
    assert_eq!(g["a"], BTreeSet::from(["b".to_string()]));
    assert_eq!(g["b"], BTreeSet::from(["a".to_string()]));
    assert_eq!(g["mod"], BTreeSet::from(["c".to_string()]));
    assert_eq!(cycles(&g), vec![vec!["a".to_string(), "b".to_string()]]);
}

/// Inside the crate, paths name an item where it lives: an import through a root re-export
/// (`crate::Registry`) would hide which layer it comes from from
/// [`dependencies_run_one_way`].
#[test]
fn no_import_goes_through_a_root_reexport() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib = code_of(&src.join("lib.rs"));
    let mut exported = BTreeSet::new();
    for stmt in reexport_statements(&lib) {
        for word in stmt.split(|c: char| !(c.is_alphanumeric() || c == '_')) {
            if word.chars().next().is_some_and(char::is_uppercase) {
                exported.insert(word.to_string());
            }
        }
    }
    let mut files = vec![];
    rust_files(&src, &mut files);
    let mut through = vec![];
    for f in files.iter().filter(|f| !f.ends_with("lib.rs")) {
        for name in names_after(&code_of(f), "crate::") {
            if exported.contains(&name) {
                through.push(format!(
                    "{}: crate::{name}",
                    f.strip_prefix(&src).unwrap().display()
                ));
            }
        }
    }
    through.sort();
    through.dedup();
    assert!(
        through.is_empty(),
        "name these items by the module they live in:\n  {}",
        through.join("\n  ")
    );
}

/// Readers of a directory take its format from `store`, not from the code that writes it:
/// `analysis` (tables, figures, reports of what is on disk) never names `exec`.
#[test]
fn readers_take_the_format_from_store() {
    let g = graph();
    let uses = g.get("analysis").cloned().unwrap_or_default();
    assert!(
        !uses.contains_key("exec"),
        "analysis uses exec at {}: read the on-disk types from store",
        uses.get("exec").map_or("", String::as_str)
    );
}
