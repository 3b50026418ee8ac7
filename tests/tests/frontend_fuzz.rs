//! The front end never panics: random token soup and random mutations of the examples, through
//! the mission fuzz target's entry point (`stlc_tests::entry::mission`).

use proptest::prelude::*;

const TOKENS: &[&str] = &[
    "mission",
    "use",
    "std",
    "::",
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
    "G",
    "F",
    "U",
    "true",
    "false",
    "box",
    "ball",
    "polytope",
    "dist",
    "drones",
    "d",
    "e",
    "x",
    "y",
    "z",
    "vx",
    "goal",
    "reach_avoid",
    "separation",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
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
    "0",
    "1",
    "2.5",
    "1e3",
    "6 s",
    "50 ms",
    "1 m/s",
    "2 m/s^2",
    "0.1 m",
    "int",
    "time",
    "drone",
    "region",
    "//",
    "/*",
    "*/",
    "\n",
    "é",
    "\u{0}",
    "#",
    "9999999999999999999999",
    "1e400",
];

fn examples() -> Vec<Vec<u8>> {
    let dir = format!("{}/../examples", env!("CARGO_MANIFEST_DIR"));
    let mut out: Vec<Vec<u8>> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "fbl"))
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    out.sort();
    out
}

/// The mission fuzz target's entry point: front end, passes, printing and evaluation.
fn check(bytes: &[u8]) {
    stlc_tests::entry::mission(bytes);
}

/// 300 cases per property, or `PROPTEST_CASES`.
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), .. ProptestConfig::default() })]

    #[test]
    fn token_soup_never_panics(picks in prop::collection::vec(0..TOKENS.len(), 0..120)) {
        let text: Vec<&str> = picks.iter().map(|&i| TOKENS[i]).collect();
        check(text.join(" ").as_bytes());
    }

    #[test]
    fn mutated_examples_never_panic(which in 0usize..16, edits in prop::collection::vec((0usize..4, any::<prop::sample::Index>(), any::<prop::sample::Index>(), any::<u8>()), 1..8)) {
        let all = examples();
        let mut bytes = all[which % all.len()].clone();
        for (kind, a, b, byte) in edits {
            if bytes.is_empty() { break; }
            let i = a.index(bytes.len());
            let j = (i + b.index(bytes.len() - i).min(40)).min(bytes.len());
            match kind {
                0 => { bytes.drain(i..j); }
                1 => bytes.insert(i, byte),
                2 => bytes[i] = byte,
                _ => { let slice = bytes[i..j].to_vec(); bytes.splice(i..i, slice); }
            }
        }
        check(&bytes);
    }
}
