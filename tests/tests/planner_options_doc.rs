//! The planner options table in docs/language.md §13 lists exactly the keys of
//! `PlannerOptions` with their real defaults, and its example file is accepted.

use serde_json::Value;
use stlc_runtime::optimize::PlannerOptions;

const HEADING: &str = "### Planner options file";

fn section() -> String {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/language.md")).unwrap();
    let start = doc.find(HEADING).expect("the section exists");
    let rest = &doc[start + HEADING.len()..];
    let end = rest.find("\n#").map_or(rest.len(), |i| i);
    rest[..end].to_string()
}

/// Every leaf of the serialised defaults as (dotted key, value).
fn leaves(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(m) => {
            for (k, v) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(&key, v, out);
            }
        }
        v => out.push((prefix.to_string(), v.clone())),
    }
}

/// A default as the table writes it: `null`, `true`, `"robust"`, 25, 1e-4.
fn cell_value(cell: &str) -> Value {
    serde_json::from_str(cell.trim_matches('`')).unwrap_or_else(|e| panic!("default `{cell}`: {e}"))
}

#[test]
fn the_table_lists_every_option_with_its_default() {
    let text = section();
    let mut documented: Vec<(String, Value)> = text
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            (cells[1].trim_matches('`').to_string(), cell_value(cells[2]))
        })
        .collect();
    let mut actual = Vec::new();
    leaves(
        "",
        &serde_json::to_value(PlannerOptions::default()).unwrap(),
        &mut actual,
    );
    documented.sort_by(|a, b| a.0.cmp(&b.0));
    actual.sort_by(|a, b| a.0.cmp(&b.0));
    let keys = |v: &[(String, Value)]| v.iter().map(|(k, _)| k.clone()).collect::<Vec<_>>();
    assert_eq!(
        keys(&documented),
        keys(&actual),
        "the table's keys are the options' keys"
    );
    for ((key, doc), (_, real)) in documented.iter().zip(&actual) {
        let same = match (doc.as_f64(), real.as_f64()) {
            (Some(a), Some(b)) => a == b,
            _ => doc == real,
        };
        assert!(same, "`{key}`: the table says {doc}, the default is {real}");
    }
}

#[test]
fn the_example_file_is_accepted() {
    let text = section();
    let start = text.find("```json\n").expect("an example") + "```json\n".len();
    let end = start + text[start..].find("```").unwrap();
    let options: PlannerOptions = serde_json::from_str(&text[start..end]).unwrap();
    options.validate().unwrap();
    assert_ne!(options, PlannerOptions::default());
}
