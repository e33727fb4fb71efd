//! The verdict table of the last hostile pass (`tests/hostile/verdicts.md`) stays true: every
//! test it names exists, and every case that was not handled well is fixed (or mitigated) with
//! a test, documented with where, or open with why, so that none comes back unnoticed.

use std::collections::BTreeSet;

/// `module::function` of every `#[test]` in `tests/it/`.
fn test_names() -> BTreeSet<String> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/it");
    let mut names = BTreeSet::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let path = e.unwrap().path();
        let Some(module) = path.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        let text = std::fs::read_to_string(&path).unwrap();
        let mut is_test = false;
        for line in text.lines().map(str::trim) {
            if line.starts_with("#[test]") {
                is_test = true;
            } else if is_test && line.starts_with("fn ") {
                let name = line[3..].split(['(', '<']).next().unwrap().trim();
                names.insert(format!("{module}::{name}"));
                is_test = false;
            }
        }
    }
    names
}

#[test]
fn every_hostile_case_is_kept_by_a_test_or_says_why_not() {
    let table = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/hostile/verdicts.md"
    ))
    .unwrap();
    let tests = test_names();
    let mut problems = vec![];
    let mut cases = 0;
    for line in table.lines() {
        let cols: Vec<&str> = line.split(" | ").collect();
        let is_case = cols.len() == 7
            && cols[0].len() >= 2
            && cols[0].as_bytes()[0].is_ascii_uppercase()
            && cols[0][1..].bytes().all(|b| b.is_ascii_digit());
        if !is_case {
            continue;
        }
        cases += 1;
        let (id, then, now, named) = (cols[0], cols[4], cols[5], cols[6]);
        let named: Vec<&str> = named
            .split(", ")
            .map(str::trim)
            .filter(|t| *t != "—")
            .collect();
        for t in &named {
            if !tests.contains(*t) {
                problems.push(format!("{id}: no test {t}"));
            }
        }
        let state = now.split(':').next().unwrap();
        let ok = match state {
            "handled" => then.starts_with("handled"),
            "fixed" | "mitigated" => !named.is_empty(),
            "documented" | "open" => now.len() > state.len() + 10,
            _ => false,
        };
        if !ok {
            problems.push(format!(
                "{id}: was \"{then}\", now \"{now}\" with tests {named:?}: a defect needs a test (fixed, mitigated), where it is documented, or why it is open"
            ));
        }
    }
    assert!(cases >= 170, "{cases} cases read: is the table intact?");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
