//! The parser as a fuzzer sees it: `parse_module` on arbitrary text never panics, every span
//! it reports lies within the text, and no expression it returns is deeper than the limit.

use proptest::prelude::*;
use stlc::diag::Diagnostic;
use stlc::syntax::ast::{Expr, ItemKind, Module};
use stlc::syntax::{MAX_EXPR_DEPTH, expr_depth, parse_module};

const EXAMPLE: &str = r#"mission reach_avoid
use std::reach_avoid
param D: int = 4
let T = 6 s
world  box(x: [-2, 2], y: [-2, 2], z: [0, 2])
region goal   = box(x: [1.5, 2], y: [1.5, 2], z: [0.5, 1])
region deliver = box(center: (4, 4, 2), half: 0.5)
region ring = ball(center: (0, 0, 1), radius: 0.3 m)
region wedge = polytope(x + y <= 1, -x <= 0, z <= 2 m)
fleet drones[D] { vmax = 1 m/s  amax = 2 m/s^2 }
fleet leader { vmax = 1 m/s; amax = 2 m/s^2; }
group all = drones + leader
plan { horizon = T  waypoint_period = 1 s  sample_period = 50 ms  motion = free_velocity  smoothing = lse(k: 50) }
def visit(d: drone, r: region, a: time, b: time) = eventually[a, b] (d in r)
spec =
  (forall d in drones: reach_avoid(d, goal, unsafe, T))
  && (forall d, e in all, d < e: always[0, T] dist(d, e) >= 0.1 m)
  && G[0, 1] (leader.z >= 0.5 m) && (drones[0].vx <= 0.5 m/s until (0, 2] leader in goal)
"#;

const SPELLINGS: &[&str] = &[
    "mission",
    "use",
    "param",
    "let",
    "world",
    "region",
    "fleet",
    "group",
    "plan",
    "def",
    "spec",
    "forall",
    "exists",
    "in",
    "always",
    "eventually",
    "until",
    "true",
    "false",
    "G",
    "F",
    "U",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "::",
    "=",
    "==",
    "!=",
    "<",
    "<=",
    ">",
    ">=",
    "+",
    "-",
    "*",
    "/",
    "^",
    "!",
    "&&",
    "||",
    "->",
    ".",
    ";",
    "//",
    "/*",
    "*/",
    "\n",
    "x",
    "d",
    "drones",
    "_a1",
    "s",
    "ms",
    "min",
    "m",
    "cm",
    "mm",
    "km",
    "m/s",
    "m/s^2",
    "0",
    "1",
    "42",
    "0.5",
    "1e3",
    "2.5E-3",
    "1e400",
    "1.",
    "$",
    "#",
    "@",
    "€",
    "≤",
    "\u{0}",
    "\u{7}",
    "\u{feff}",
    "\t",
    "\r\n",
    "\"",
];

fn check(text: &str) -> (Module, Vec<Diagnostic>) {
    let (module, diags) = parse_module(7, text);
    for d in &diags {
        assert!(!d.labels.is_empty(), "diagnostic without a label: {d:?}");
        for l in &d.labels {
            assert_eq!(l.span.file, 7);
            assert!(
                l.span.start <= l.span.end && text.get(l.span.range()).is_some(),
                "bad span {:?} in {d:?}",
                l.span
            );
        }
    }
    for item in &module.items {
        assert!(text.get(item.span.range()).is_some(), "bad item span {:?}", item.span);
        for e in item_exprs(&item.kind) {
            assert!(expr_depth(e) <= MAX_EXPR_DEPTH as usize);
            assert!(item.span.start <= e.span.start && e.span.end <= item.span.end);
        }
    }
    (module, diags)
}

fn item_exprs(kind: &ItemKind) -> Vec<&Expr> {
    match kind {
        ItemKind::Param { default: e, .. }
        | ItemKind::Let { value: e, .. }
        | ItemKind::World(e)
        | ItemKind::Region { shape: e, .. }
        | ItemKind::Regions { members: e, .. }
        | ItemKind::Group { members: e, .. }
        | ItemKind::Def { body: e, .. }
        | ItemKind::Spec(e)
        | ItemKind::Minimize(e)
        | ItemKind::Via(e) => vec![e],
        ItemKind::Fleet { size, props, .. } => size.iter().chain(props.iter().map(|p| &p.value)).collect(),
        ItemKind::Plan(props) => props.iter().map(|p| &p.value).collect(),
        ItemKind::Mission(_) | ItemKind::Use(_) | ItemKind::Error => vec![],
    }
}

#[derive(Clone, Debug)]
enum Mutation {
    Delete(usize, usize),
    Insert(usize, Vec<u8>),
    Replace(usize, usize, Vec<u8>),
    Duplicate(usize, usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let bytes = prop::collection::vec(any::<u8>(), 0..8);
    prop_oneof![
        (any::<usize>(), 0..40usize).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (any::<usize>(), bytes.clone()).prop_map(|(a, b)| Mutation::Insert(a, b)),
        (any::<usize>(), 0..8usize, bytes).prop_map(|(a, n, b)| Mutation::Replace(a, n, b)),
        (any::<usize>(), 0..60usize, any::<usize>()).prop_map(|(a, n, at)| Mutation::Duplicate(a, n, at)),
    ]
}

fn apply(text: &mut Vec<u8>, m: &Mutation) {
    let len = text.len();
    let at = |a: usize| if len == 0 { 0 } else { a % (len + 1) };
    match m {
        Mutation::Delete(a, n) => {
            let a = at(*a);
            let b = (a + n).min(len);
            text.drain(a..b);
        }
        Mutation::Insert(a, bytes) => {
            let a = at(*a);
            text.splice(a..a, bytes.iter().copied());
        }
        Mutation::Replace(a, n, bytes) => {
            let a = at(*a);
            let b = (a + n).min(len);
            text.splice(a..b, bytes.iter().copied());
        }
        Mutation::Duplicate(a, n, to) => {
            let a = at(*a);
            let b = (a + n).min(len);
            let slice = text[a..b].to_vec();
            let to = at(*to);
            text.splice(to..to, slice);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn token_soup_never_panics(
        pieces in prop::collection::vec((prop::sample::select(SPELLINGS), prop::sample::select(&["", " ", "\n", "  "][..])), 0..120)
    ) {
        let text: String = pieces.iter().flat_map(|(p, sep)| [*p, *sep]).collect();
        check(&text);
    }

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
        check(&text);
    }

    #[test]
    fn mutated_example_never_panics(mutations in prop::collection::vec(mutation(), 1..6)) {
        let mut bytes = EXAMPLE.as_bytes().to_vec();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        check(&String::from_utf8_lossy(&bytes));
    }
}

#[test]
fn example_parses_cleanly() {
    let (m, diags) = check(EXAMPLE);
    assert!(diags.is_empty(), "{diags:#?}");
    assert_eq!(m.items.len(), 15);
}

/// The shipped examples and standard library are the largest real corpus.
#[test]
fn shipped_fbl_files_parse_cleanly() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut seen = 0;
    for dir in ["examples", "stdlib"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.extension().is_some_and(|e| e == "fbl") {
                let text = std::fs::read_to_string(&path).unwrap();
                let (_, diags) = check(&text);
                assert!(diags.is_empty(), "{}: {diags:#?}", path.display());
                seen += 1;
            }
        }
    }
    assert!(seen > 0 || !root.join("examples").exists());
}

#[test]
fn pathological_inputs_on_a_normal_thread() {
    let chain = vec!["a"; 100_000];
    for text in [
        "(".repeat(100_000),
        format!("spec = {}", "(".repeat(100_000)),
        format!("spec = {}x", "!".repeat(100_000)),
        format!("spec = {}x", "-".repeat(100_000)),
        format!("spec = {}", chain.join(" && ")),
        format!("spec = {} ]", chain.join(" || ")),
        format!("spec = {}{}", "!".repeat(100_000), ")".repeat(100_000)),
        format!("spec = {}", "f(x, ".repeat(1000)),
        "$".repeat(100_000),
        "/*".repeat(50_000),
    ] {
        let (_, diags) = check(&text);
        assert!(!diags.is_empty());
    }
}

/// About 1 MB of valid items; release builds take a few tens of milliseconds.
#[test]
fn one_megabyte_parses_quickly() {
    let mut text = String::new();
    let mut i = 0;
    while text.len() < 1_000_000 {
        text.push_str(&format!(
            "region r{i} = box(x: [{i}, {i}.5], y: [-1, 1], z: [0, 2 m])\nspec = always[0, 10 s] (d.x <= {i} m/s && !(d in r{i})) -> eventually(0, 5] d.z > 1\n"
        ));
        i += 1;
    }
    let t = std::time::Instant::now();
    let (m, diags) = parse_module(0, &text);
    let elapsed = t.elapsed();
    assert!(diags.is_empty());
    assert_eq!(m.items.len(), 2 * i);
    let limit = if cfg!(debug_assertions) { 20.0 } else { 1.0 };
    assert!(elapsed.as_secs_f64() < limit, "{elapsed:?}");
    // Garbage of the same size goes through recovery instead.
    let junk: String = text.chars().map(|c| if c == 'r' { '$' } else { c }).collect();
    let t = std::time::Instant::now();
    check(&junk);
    assert!(t.elapsed().as_secs_f64() < limit, "{:?}", t.elapsed());
}
