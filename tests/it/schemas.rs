//! The JSON Schemas in `schemas/` are the types' (derived by schemars, [`skidlab::ops::output`])
//! and the README lists their keys: a renamed, retyped or removed key fails here until the
//! files are re-minted on purpose (`SKIDLAB_BLESS=1 cargo test --test it schemas::`), and the
//! schema's version is bumped where a reader would break.

use skidlab::ops::schemas::{schema_file_name, schema_keys_markdown, schemas};
use std::path::Path;

fn bless() -> bool {
    std::env::var_os("SKIDLAB_BLESS").is_some()
}

#[test]
fn schema_files_are_the_types() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas");
    let mut stale = vec![];
    let mut names = vec![];
    for (name, schema) in schemas() {
        let file = dir.join(schema_file_name(name));
        names.push(schema_file_name(name));
        let text = serde_json::to_string_pretty(&schema).unwrap() + "\n";
        if bless() {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&file, &text).unwrap();
        } else if std::fs::read_to_string(&file).ok().as_deref() != Some(text.as_str()) {
            stale.push(file.display().to_string());
        }
    }
    assert!(
        stale.is_empty(),
        "{stale:?} differ from the types: bump the schema's version if a key was renamed, retyped or removed, then SKIDLAB_BLESS=1 cargo test --test it schemas::"
    );
    // No schema file that no output has any more.
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    on_disk.sort();
    names.sort();
    assert_eq!(on_disk, names, "schemas/ holds a file no output has");
}

/// Schema names are unique and versioned (`skidlab.<command>[.<kind>]/<n>`).
#[test]
fn schema_names_are_unique_and_versioned() {
    let all = schemas();
    let mut names: Vec<&str> = all.iter().map(|(n, _)| *n).collect();
    for n in &names {
        let (stem, v) = n.split_once('/').unwrap();
        assert!(
            stem.starts_with("skidlab.") && v.parse::<u32>().is_ok(),
            "{n}"
        );
    }
    names.sort();
    names.dedup();
    assert_eq!(names.len(), all.len());
}

#[test]
fn readme_lists_every_output_key() {
    const BEGIN: &str =
        "<!-- output-keys:begin (generated from schemas/ by tests/it/schemas.rs) -->\n";
    const END: &str = "<!-- output-keys:end -->";
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
    let readme = std::fs::read_to_string(&path).unwrap();
    let (Some(b), Some(e)) = (readme.find(BEGIN), readme.find(END)) else {
        panic!("README.md has no output-keys block: add\n{BEGIN}{END}\nwhere the keys belong");
    };
    let want = schema_keys_markdown();
    let have = &readme[b + BEGIN.len()..e];
    if bless() {
        let new = format!("{}{want}{}", &readme[..b + BEGIN.len()], &readme[e..]);
        std::fs::write(&path, new).unwrap();
    } else {
        assert!(
            have == want,
            "README.md's output keys are not the schemas': SKIDLAB_BLESS=1 cargo test --test it schemas::"
        );
    }
}
