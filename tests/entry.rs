//! The inputs stlc reads from its users, each as a function of arbitrary bytes: what the
//! libFuzzer targets in `fuzz/` run, and what the property tests of
//! `tests/tests/entry_points.rs` (and `frontend_fuzz.rs`) run without nightly.
//!
//! Each function must return for every input: no panic, no hang, no allocation beyond the
//! [`LIMITS`] it runs under. Beyond not crashing, each checks what its reader promises: every
//! diagnostic renders and points inside its file, an accepted input survives a round trip, an
//! accepted mission compiles into formulas the evaluator can evaluate.

use stlc::check::formula::Mission;
use stlc::diag::Diagnostic;
use stlc::limits::Limits;
use stlc::source::{SourceMap, Span};

/// Limits small enough that a fuzzer's inputs stay fast, and large enough for every example.
pub const LIMITS: Limits = Limits {
    samples: 100_000,
    segments: 10_000,
    formula_nodes: 100_000,
    trace_rows: 100_000,
    memory: 256 << 20,
};

/// Renders `d` (as text and JSON) and checks that every label lies inside its file on
/// character boundaries: rendering would panic, or point at the wrong place, otherwise.
fn check_diagnostic(d: &Diagnostic, sources: &SourceMap) {
    for l in &d.labels {
        let text = sources.text(l.span.file);
        let (start, end) = (l.span.start as usize, l.span.end as usize);
        assert!(
            start <= end && end <= text.len(),
            "label {start}..{end} outside its file"
        );
        assert!(
            text.is_char_boundary(start) && text.is_char_boundary(end),
            "label {start}..{end} splits a character"
        );
    }
    let _ = d.render(sources, false);
    let _ = serde_json::to_string(&d.to_json(sources)).expect("diagnostics serialise");
}

/// The mission front end on `data` as a mission file: parse, check, elaborate, the passes, and
/// for an accepted mission every printed form and one evaluation of both formulas.
pub fn mission(data: &[u8]) {
    let mut front = stlc::driver::check_bytes_limited("fuzz.fbl", data, &[], &LIMITS);
    let compiled = front.compile();
    for d in front.diagnostics.iter() {
        check_diagnostic(d, &front.sources);
    }
    assert_eq!(
        compiled.is_some(),
        !front.diagnostics.has_errors(),
        "a mission compiles exactly when it has no errors"
    );
    let (Some(c), Some(m)) = (compiled, front.mission.as_ref()) else {
        return;
    };
    let _ = stlc::check::print_mission(m);
    let _ = c.summary().to_string();
    let _ = c.phi.display(Some(&front.sources)).to_string();
    let _ = c.phi_s.display(Some(&front.sources)).to_string();
    evaluate_at_rest(&c, m);
}

/// Evaluates φ, φ_s and the smooth φ_s with every drone at the world's centre, as `stlc eval`
/// would on such a trace (within the memory limit, as the command line checks first).
fn evaluate_at_rest(c: &stlc::passes::Compiled, m: &Mission) {
    if stlc::limits::eval_bytes(c, c.info.samples(), c.info.uses_velocity) > LIMITS.memory {
        return;
    }
    let centre: [f64; 3] = std::array::from_fn(|a| 0.5 * (m.world.lo[a] + m.world.hi[a]));
    let mut ev = stlc::eval::Evaluator::new(c);
    let n = ev.required_samples();
    let pos: Vec<f64> = (0..c.info.drones.len() * n).flat_map(|_| centre).collect();
    let vel = if c.info.uses_velocity {
        vec![0.0; pos.len()]
    } else {
        Vec::new()
    };
    let s = stlc_runtime::spec::Samples { pos: &pos, vel: &vel };
    let rho = ev.robustness_on(s, n).expect("an accepted mission evaluates");
    let strict = ev
        .strict_robustness_on(s, n)
        .expect("its strictified formula evaluates");
    let smooth = ev.smooth_on(s, n, c.info.smoothing.k).expect("and smoothly");
    assert!(
        rho.is_finite() && strict.is_finite() && smooth.is_finite(),
        "{rho} {strict} {smooth}"
    );
    assert!(
        strict <= rho + 1e-9,
        "strictification can only lower robustness: {strict} > {rho}"
    );
}

/// The drones, sample period and text a trace input is read with: the first byte chooses the
/// fleet size (1 to 3) and whether the period is 50 ms or 0.1 s.
fn split_trace_input(data: &[u8]) -> (Vec<String>, f64, String) {
    let (head, rest) = data.split_first().map_or((0, &[][..]), |(h, r)| (*h, r));
    let names = (0..(head % 3) as usize + 1).map(|i| format!("drones[{i}]")).collect();
    let dt = if head & 0x80 == 0 { 0.05 } else { 0.1 };
    (names, dt, String::from_utf8_lossy(rest).into_owned())
}

/// The CSV trace reader (`stlc eval --trace`) on the bytes after the first (see
/// [`split_trace_input`]): an accepted trace has one value per drone, sample and axis and
/// survives a write/read round trip; an error points inside the text.
pub fn trace(data: &[u8]) {
    use stlc_runtime::trace::{parse_trace_limited, write_trace};
    let (names, dt, text) = split_trace_input(data);
    match parse_trace_limited(&text, &names, dt, LIMITS.trace_rows) {
        Ok(t) => {
            assert_eq!(t.layout.drones, names.len());
            assert_eq!(t.pos.len(), names.len() * t.len() * 3);
            assert!(t.vel.is_empty() || t.vel.len() == t.pos.len());
            assert!(t.pos.iter().chain(&t.vel).all(|v| v.is_finite()));
            let again = parse_trace_limited(&write_trace(&t, &names), &names, dt, LIMITS.trace_rows)
                .expect("a written trace reads back");
            assert_eq!(again, t, "the round trip changes the trace");
        }
        Err(e) => {
            let _ = e.to_string();
            if let Some(at) = &e.at {
                assert!(at.line >= 1 && at.column >= 1);
                let mut sources = SourceMap::new();
                let file = sources.add("fuzz.csv", text.clone());
                let d = Diagnostic::error(stlc::diag::Code::TraceBadNumber, e.kind.to_string())
                    .primary(Span::new(file, at.bytes.start, at.bytes.end), e.kind.label());
                check_diagnostic(&d, &sources);
                assert_eq!(sources.line_col(file, at.bytes.start).0, at.line, "{e:?}");
            }
        }
    }
}

/// The starts file reader (`stlc plan --starts`) for a fleet of three drones: an accepted file
/// has one finite start per drone; an error's location is inside the text.
pub fn starts(data: &[u8]) {
    let names: Vec<String> = ["drones[0]", "drones[1]", "solo"].map(String::from).to_vec();
    let text = String::from_utf8_lossy(data);
    match stlc::planning::parse_starts(&text, &names) {
        Ok(s) => {
            assert_eq!(s.len(), names.len());
            assert!(s.iter().flatten().all(|v| v.is_finite()));
        }
        Err(e) => {
            let _ = e.to_string();
            if let Some(r) = e.locate(&text) {
                let mut sources = SourceMap::new();
                let file = sources.add("starts.json", text.to_string());
                let d = Diagnostic::error(e.code(), e.to_string()).primary(Span::new(file, r.start, r.end), e.label());
                check_diagnostic(&d, &sources);
            }
        }
    }
}
