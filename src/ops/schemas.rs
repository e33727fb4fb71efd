//! The JSON Schemas of every command's output, derived from the result types: the files of
//! the repository's `schemas/` (a test keeps them equal to the types) and the README's table
//! of output keys. Apart from [`super::output`] because it names every command's result type,
//! and the commands use `output`.

use super::output::Output;

/// The file name of a schema in `schemas/`: `skidlab.compare/1` → `skidlab.compare.v1.json`.
pub fn schema_file_name(schema: &str) -> String {
    let (name, version) = schema.split_once('/').expect("a schema name has a version");
    format!("{name}.v{version}.json")
}

/// The JSON Schema of `T`'s output: its type's schema with the `schema` key added, required,
/// and fixed to [`Output::SCHEMA`].
pub fn schema_of<T: Output>() -> serde_json::Value {
    let generator = schemars::generate::SchemaSettings::draft2020_12()
        .for_serialize()
        .into_generator();
    let mut s = generator.into_root_schema_for::<T>().to_value();
    let o = s.as_object_mut().expect("a schema is an object");
    o.insert(
        "$id".into(),
        format!(
            "https://skidlab.invalid/schemas/{}",
            schema_file_name(T::SCHEMA)
        )
        .into(),
    );
    if let Some(serde_json::Value::Object(p)) = o.get_mut("properties") {
        let mut props = serde_json::Map::new();
        props.insert(
            "schema".into(),
            serde_json::json!({"const": T::SCHEMA, "description": "This output's schema name and version."}),
        );
        props.extend(std::mem::take(p));
        *p = props;
    }
    if let Some(serde_json::Value::Array(r)) = o.get_mut("required") {
        r.insert(0, "schema".into());
    }
    s
}

/// Every command's output schema: (schema name, JSON Schema), in the order the README lists
/// them.
pub fn schemas() -> Vec<(&'static str, serde_json::Value)> {
    fn one<T: Output>() -> (&'static str, serde_json::Value) {
        (T::SCHEMA, schema_of::<T>())
    }
    vec![
        one::<crate::ops::plan::PlanReport>(),
        one::<crate::ops::run::RunResult>(),
        one::<crate::ops::summarize::SummarizeReport>(),
        one::<crate::analysis::search_summary::RareEventSummary>(),
        one::<crate::analysis::search_summary::WorstCaseSummary>(),
        one::<crate::ops::check::CheckReport>(),
        one::<crate::store::search_state::SearchCheck>(),
        one::<crate::ops::compare::CompareReport>(),
        one::<crate::ops::sensitivity::SensitivityReport>(),
        one::<crate::ops::sensitivity::GivenDataReport>(),
        one::<crate::ops::simulate::SimulateResult>(),
        one::<crate::ops::simulate::ReplayResult>(),
        one::<crate::ops::paper::PaperReport>(),
        one::<crate::ops::bench::BenchReport>(),
    ]
}

/// The keys of every schema as Markdown, for the README's output section: per output, its
/// keys with their JSON types and descriptions (the types' doc comments), and those of the
/// objects it holds one level down (`cells[].probability`).
pub fn schema_keys_markdown() -> String {
    let mut md = String::new();
    for (name, s) in schemas() {
        md.push_str(&format!(
            "\n**`{name}`** (`schemas/{}`)\n\n| key | type | meaning |\n|---|---|---|\n",
            schema_file_name(name)
        ));
        key_rows(&mut md, &s, &s, "", 2);
    }
    md
}

/// The rows of [`schema_keys_markdown`] for the properties of `obj`, prefixed `prefix`, and
/// of their objects down to `depth` levels.
fn key_rows(
    md: &mut String,
    obj: &serde_json::Value,
    root: &serde_json::Value,
    prefix: &str,
    depth: u32,
) {
    let props = obj["properties"].as_object().cloned().unwrap_or_default();
    for (k, p) in props {
        let desc = p["description"]
            .as_str()
            .unwrap_or("")
            .replace('\n', " ")
            .replace('|', "\\|");
        let key = format!("{prefix}{k}");
        md.push_str(&format!("| `{key}` | {} | {desc} |\n", json_type(&p, root)));
        if depth > 1 {
            if let Some((inner, sep)) = object_of(&p, root) {
                key_rows(md, inner, root, &format!("{key}{sep}"), depth - 1);
            }
        }
    }
}

/// The object schema a property holds (itself, through a `$ref`, as an array's items or as
/// the non-null alternative), with the separator its keys get (`.` or `[].`).
fn object_of<'a>(
    p: &'a serde_json::Value,
    root: &'a serde_json::Value,
) -> Option<(&'a serde_json::Value, &'static str)> {
    let deref = |v: &'a serde_json::Value| -> &'a serde_json::Value {
        match v["$ref"].as_str() {
            Some(r) => &root["$defs"][r.rsplit('/').next().unwrap_or(r)],
            None => v,
        }
    };
    let v = deref(p);
    if v["properties"].is_object() {
        return Some((v, "."));
    }
    if v["items"].is_object() {
        let items = deref(&v["items"]);
        return items["properties"].is_object().then_some((items, "[]."));
    }
    let alts = v["anyOf"].as_array().or_else(|| v["oneOf"].as_array())?;
    alts.iter().find_map(|a| object_of(a, root))
}

/// A property's JSON type in a few words: `number`, `number or null`, `array of object`, ….
fn json_type(p: &serde_json::Value, root: &serde_json::Value) -> String {
    use serde_json::Value;
    if let Some(r) = p["$ref"].as_str() {
        let name = r.rsplit('/').next().unwrap_or(r);
        let target = &root["$defs"][name];
        return if target["enum"].is_array() || target["oneOf"].is_array() {
            "string (enum)".into()
        } else {
            "object".into()
        };
    }
    if p.get("const").is_some() {
        return "string".into();
    }
    if let Some(alts) = p["anyOf"].as_array().or_else(|| p["oneOf"].as_array()) {
        let names: Vec<String> = alts.iter().map(|a| json_type(a, root)).collect();
        return names.join(" or ");
    }
    match &p["type"] {
        Value::String(t) if t == "array" => format!("array of {}", json_type(&p["items"], root)),
        Value::String(t) if t == "integer" => "integer".into(),
        Value::String(t) => t.clone(),
        Value::Array(ts) => ts
            .iter()
            .filter_map(Value::as_str)
            .map(|t| {
                if t == "array" {
                    format!("array of {}", json_type(&p["items"], root))
                } else {
                    t.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join(" or "),
        _ => "any".into(),
    }
}
