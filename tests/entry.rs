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

/// The CSV trace reader (`stlc eval --trace`) on the bytes after the first, which chooses the
/// fleet size (1 to 3) and the sample period (50 ms or 0.1 s): an accepted trace has one value
/// per drone, sample and axis and survives a write/read round trip; an error points inside the
/// text.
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

/// The plan-file reader (`stlc export`, `stlc fly`): an accepted plan writes back to a plan
/// that reads the same, samples within the limit the command line enforces, and builds the
/// flight scripts of every drone without panicking.
pub fn plan(data: &[u8]) {
    use stlc_runtime::crazyflie::script::{ScriptOptions, Via, script};
    use stlc_runtime::plan::Plan;
    let text = String::from_utf8_lossy(data);
    let p = match Plan::from_json(&text) {
        Ok(p) => p,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    let again = Plan::from_json(&p.to_json()).expect("a written plan reads back");
    assert_eq!(again, p, "the plan changes through a write and a read");
    let options = ScriptOptions::default();
    // What `read_plan` lets through: sampling at dt' and at the stream rate within the limit.
    let budget = LIMITS.samples as f64 / p.drones.len() as f64;
    let at_period = p.horizon / p.sample_period + 1.0;
    let streamed = (p.horizon + 60.0) * options.stream_rate + 1.0;
    if at_period <= budget
        && let Ok(t) = p.sample_trace(p.sample_period, true)
    {
        assert_eq!(t.pos.len(), p.drones.len() * t.len() * 3);
    }
    for d in 0..p.drones.len() {
        let _ = script(&p, d, Via::Hl, &options);
        if streamed <= budget {
            let _ = script(&p, d, Via::Stream, &options);
        }
    }
}

/// The Crazyflie decoders: the first byte picks one (high-level commander, setpoint, meta,
/// memory write on a packet with the decoder's own header, or, with the top bit set, the
/// header from the input; raw and compressed trajectory images). Whatever decodes and
/// encodes again must decode to the same command: the encoders are what flies.
pub fn crazyflie(data: &[u8]) {
    use stlc_runtime::crazyflie::crtp::port;
    use stlc_runtime::crazyflie::generic::{Meta, Setpoint};
    use stlc_runtime::crazyflie::hl::HlCommand;
    use stlc_runtime::crazyflie::memory::{MemoryWrite, decode_compressed, decode_raw};
    use stlc_runtime::crazyflie::{Firmware, Packet};
    let Some((&which, rest)) = data.split_first() else {
        return;
    };
    match which % 6 {
        kind @ 0..=3 => {
            let (own_port, own_channel) = [
                (port::HIGH_LEVEL_COMMANDER, 0),
                (port::GENERIC_COMMANDER, 0),
                (port::GENERIC_COMMANDER, 1),
                (port::MEMORY, 2),
            ][usize::from(kind)];
            let packet = if which & 0x80 != 0 {
                Packet::from_bytes(rest)
            } else {
                Packet::new(own_port, own_channel, rest.to_vec())
            };
            let Ok(p) = packet else { return };
            assert_eq!(Packet::from_bytes(&p.to_bytes()).as_ref(), Ok(&p), "header round trip");
            match kind {
                0 => {
                    if let Ok(c) = HlCommand::decode(&p) {
                        for fw in [Firmware::Current, Firmware::Before2024_10] {
                            if let Ok(e) = c.encode(fw) {
                                assert_eq!(HlCommand::decode(&e), Ok(c.clone()), "{c:?}");
                            }
                        }
                    }
                }
                1 => {
                    if let Ok(s) = Setpoint::decode(&p)
                        && let Ok(e) = s.encode()
                    {
                        let back = Setpoint::decode(&e).expect("an encoded setpoint decodes");
                        match (&s, &back) {
                            (
                                Setpoint::FullState {
                                    pos,
                                    vel,
                                    acc,
                                    quat,
                                    rates,
                                },
                                Setpoint::FullState {
                                    pos: p2,
                                    vel: v2,
                                    acc: a2,
                                    quat: q2,
                                    rates: r2,
                                },
                            ) => {
                                // Millimetre-quantised fields come back exactly; the compressed
                                // quaternion within its 9-bit resolution.
                                assert_eq!((pos, vel, acc, rates), (p2, v2, a2, r2), "{s:?}");
                                let dot: f64 = quat.iter().zip(q2).map(|(a, b)| a * b).sum();
                                assert!(dot.abs() > 1.0 - 1e-4, "{quat:?} → {q2:?}");
                            }
                            _ => assert_eq!(back, s),
                        }
                    }
                }
                2 => {
                    if let Ok(m) = Meta::decode(&p) {
                        let e = m.encode().expect("a decoded meta-command encodes");
                        assert_eq!(e, p, "{m:?}");
                    }
                }
                _ => {
                    if let Ok(w) = MemoryWrite::decode(&p)
                        && let Ok(e) = w.encode()
                    {
                        assert_eq!(e, p, "{w:?}");
                    }
                }
            }
        }
        4 => {
            if let Ok(pieces) = decode_raw(rest) {
                assert_eq!(pieces.len() * 132, rest.len());
            }
        }
        _ => {
            let _ = decode_compressed(rest);
        }
    }
}
