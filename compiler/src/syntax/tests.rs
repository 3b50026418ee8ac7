use super::ast::*;
use super::{MAX_EXPR_DEPTH, expr_depth, parse_module};
use crate::diag::Diagnostic;

pub(crate) const EXAMPLE: &str = r#"mission reach_avoid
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

fn parse_ok(text: &str) -> Module {
    let (m, diags) = parse_module(0, text);
    assert!(diags.is_empty(), "unexpected diagnostics for {text:?}: {diags:#?}");
    m
}

fn codes(text: &str) -> Vec<&'static str> {
    parse_module(0, text).1.iter().map(|d| d.code.as_str()).collect()
}

fn diags(text: &str) -> Vec<Diagnostic> {
    parse_module(0, text).1
}

/// The expression of a lone `spec = …`.
fn spec(src: &str) -> Expr {
    let m = parse_ok(&format!("spec = {src}"));
    match m.items.into_iter().next().map(|i| i.kind) {
        Some(ItemKind::Spec(e)) => e,
        other => panic!("not a spec: {other:?}"),
    }
}

/// A compact rendering of the tree, to compare structure without spans.
fn sexp(e: &Expr) -> String {
    let list = |es: &mut dyn Iterator<Item = &Expr>| es.map(sexp).collect::<Vec<_>>().join(" ");
    let iv = |i: &Interval| {
        format!(
            "{}{} {}{}",
            if i.lo_open { "(" } else { "[" },
            sexp(&i.lo),
            sexp(&i.hi),
            if i.hi_open { ")" } else { "]" }
        )
    };
    match &e.kind {
        ExprKind::Number { value, unit, .. } => match unit {
            Some(u) => format!("{value}{}", u.text),
            None => format!("{value}"),
        },
        ExprKind::Bool(b) => b.to_string(),
        ExprKind::Name(n) => n.name.clone(),
        ExprKind::Tuple(es) => format!("(tuple {})", list(&mut es.iter())),
        ExprKind::Range(a, b) => format!("(range {} {})", sexp(a), sexp(b)),
        ExprKind::List(es) => format!("(list {})", list(&mut es.iter())),
        ExprKind::Set(es) => format!("(set {})", list(&mut es.iter())),
        ExprKind::Paren(a) => format!("(paren {})", sexp(a)),
        ExprKind::Unary(UnOp::Not, a) => format!("(! {})", sexp(a)),
        ExprKind::Unary(UnOp::Neg, a) => format!("(neg {})", sexp(a)),
        ExprKind::Binary(op, a, b) => format!("({} {} {})", op.as_str(), sexp(a), sexp(b)),
        ExprKind::In(a, b) => format!("(in {} {})", sexp(a), sexp(b)),
        ExprKind::Field(a, f) => format!("(. {} {})", sexp(a), f.name),
        ExprKind::Index(a, i) => format!("(idx {} {})", sexp(a), sexp(i)),
        ExprKind::Call(f, args) => {
            let args: Vec<String> = args
                .iter()
                .map(|a| match &a.name {
                    Some(n) => format!("{}:{}", n.name, sexp(&a.value)),
                    None => sexp(&a.value),
                })
                .collect();
            format!("(call {} {})", f.name, args.join(" "))
        }
        ExprKind::Temporal(TemporalOp::Always, i, a) => format!("(G {} {})", iv(i), sexp(a)),
        ExprKind::Temporal(TemporalOp::Eventually, i, a) => format!("(F {} {})", iv(i), sexp(a)),
        ExprKind::Until(a, i, b) => format!("(U {} {} {})", sexp(a), iv(i), sexp(b)),
        ExprKind::Quant {
            q,
            vars,
            domain,
            filter,
            body,
        } => {
            let vars: Vec<&str> = vars.iter().map(|v| v.name.as_str()).collect();
            let filter = filter.as_ref().map(|f| format!(" | {}", sexp(f))).unwrap_or_default();
            format!(
                "({:?} {} in {}{filter}: {})",
                q,
                vars.join(","),
                sexp(domain),
                sexp(body)
            )
        }
        ExprKind::Error => "ERR".into(),
    }
}

fn s(src: &str) -> String {
    sexp(&spec(src))
}

/// Every span of every node in `e`, paired with its node, via an explicit stack.
fn check_spans_nest(e: &Expr) {
    let mut stack = vec![e];
    while let Some(e) = stack.pop() {
        let mut children: Vec<&Expr> = Vec::new();
        match &e.kind {
            ExprKind::Tuple(es) => children.extend(es),
            ExprKind::Range(a, b) | ExprKind::Binary(_, a, b) | ExprKind::In(a, b) | ExprKind::Index(a, b) => {
                children.extend([&**a, &**b])
            }
            ExprKind::Paren(a) | ExprKind::Unary(_, a) | ExprKind::Field(a, _) => children.push(a),
            ExprKind::Call(_, args) => children.extend(args.iter().map(|a| &a.value)),
            ExprKind::Temporal(_, i, a) => children.extend([&*i.lo, &*i.hi, &**a]),
            ExprKind::Until(a, i, b) => children.extend([&**a, &*i.lo, &*i.hi, &**b]),
            ExprKind::Quant {
                domain, filter, body, ..
            } => {
                children.extend([&**domain, &**body]);
                children.extend(filter.as_deref());
            }
            _ => {}
        }
        for c in children {
            assert!(
                e.span.start <= c.span.start && c.span.end <= e.span.end,
                "{:?} not inside {:?}",
                c.span,
                e.span
            );
            stack.push(c);
        }
    }
}

#[test]
fn example_parses_with_expected_structure() {
    let m = parse_ok(EXAMPLE);
    let slice = |sp: crate::source::Span| &EXAMPLE[sp.range()];
    assert_eq!(m.items.len(), 15);
    let kinds: Vec<&str> = m
        .items
        .iter()
        .map(|i| match i.kind {
            ItemKind::Mission(_) => "mission",
            ItemKind::Use(_) => "use",
            ItemKind::Param { .. } => "param",
            ItemKind::Let { .. } => "let",
            ItemKind::World(_) => "world",
            ItemKind::Region { .. } => "region",
            ItemKind::Regions { .. } => "regions",
            ItemKind::Fleet { .. } => "fleet",
            ItemKind::Group { .. } => "group",
            ItemKind::Plan(_) => "plan",
            ItemKind::Def { .. } => "def",
            ItemKind::Spec(_) => "spec",
            ItemKind::Minimize(_) => "minimize",
            ItemKind::Via(_) => "via",
            ItemKind::Error => "error",
        })
        .collect();
    assert_eq!(
        kinds,
        [
            "mission", "use", "param", "let", "world", "region", "region", "region", "region", "fleet", "fleet",
            "group", "plan", "def", "spec"
        ]
    );
    assert_eq!(slice(m.items[0].span), "mission reach_avoid");
    let ItemKind::Use(path) = &m.items[1].kind else {
        unreachable!()
    };
    assert_eq!(
        path.segments.iter().map(|p| p.name.as_str()).collect::<Vec<_>>(),
        ["std", "reach_avoid"]
    );
    let ItemKind::Param { name, ty, default } = &m.items[2].kind else {
        unreachable!()
    };
    assert_eq!((name.name.as_str(), ty.as_ref().unwrap().name.as_str()), ("D", "int"));
    assert!(matches!(
        default.kind,
        ExprKind::Number {
            value: 4.0,
            is_int: true,
            unit: None
        }
    ));
    let ItemKind::Let { value, .. } = &m.items[3].kind else {
        unreachable!()
    };
    assert_eq!(sexp(value), "6s");
    assert_eq!(slice(value.span), "6 s");
    let ItemKind::World(w) = &m.items[4].kind else {
        unreachable!()
    };
    assert_eq!(
        sexp(w),
        "(call box x:(range (neg 2) 2) y:(range (neg 2) 2) z:(range 0 2))"
    );
    assert_eq!(slice(w.span), "box(x: [-2, 2], y: [-2, 2], z: [0, 2])");
    let ItemKind::Region { shape, .. } = &m.items[6].kind else {
        unreachable!()
    };
    assert_eq!(sexp(shape), "(call box center:(tuple 4 4 2) half:0.5)");
    let ItemKind::Region { shape, .. } = &m.items[8].kind else {
        unreachable!()
    };
    assert_eq!(sexp(shape), "(call polytope (<= (+ x y) 1) (<= (neg x) 0) (<= z 2m))");
    let ItemKind::Fleet { name, size, props } = &m.items[9].kind else {
        unreachable!()
    };
    assert_eq!(name.name, "drones");
    assert_eq!(sexp(size.as_ref().unwrap()), "D");
    assert_eq!(
        props
            .iter()
            .map(|p| (p.name.name.as_str(), sexp(&p.value)))
            .collect::<Vec<_>>(),
        [("vmax", "1m/s".to_string()), ("amax", "2m/s^2".to_string())]
    );
    assert_eq!(slice(props[1].span), "amax = 2 m/s^2");
    let ExprKind::Number { unit: Some(u), .. } = &props[1].value.kind else {
        unreachable!()
    };
    assert_eq!(slice(u.span), "m/s^2");
    let ItemKind::Fleet { size: None, props, .. } = &m.items[10].kind else {
        unreachable!()
    };
    assert_eq!(props.len(), 2);
    let ItemKind::Plan(props) = &m.items[12].kind else {
        unreachable!()
    };
    assert_eq!(props.len(), 5);
    assert_eq!(sexp(&props[4].value), "(call lse k:50)");
    assert_eq!(sexp(&props[2].value), "50ms");
    let ItemKind::Def { name, params, body } = &m.items[13].kind else {
        unreachable!()
    };
    assert_eq!(name.name, "visit");
    assert_eq!(
        params
            .iter()
            .map(|p| format!("{}:{}", p.name.name, p.ty.name))
            .collect::<Vec<_>>(),
        ["d:drone", "r:region", "a:time", "b:time"]
    );
    assert_eq!(sexp(body), "(F [a b] (paren (in d r)))");
    assert_eq!(slice(params[1].span), "r: region");
    let ItemKind::Spec(e) = &m.items[14].kind else {
        unreachable!()
    };
    assert_eq!(
        sexp(e),
        "(&& (&& (&& (paren (Forall d in drones: (call reach_avoid d goal unsafe T))) \
         (paren (Forall d,e in all | (< d e): (G [0 T] (>= (call dist d e) 0.1m))))) \
         (G [0 1] (paren (>= (. leader z) 0.5m)))) \
         (paren (U (<= (. (idx drones 0) vx) 0.5m/s) (0 2] (in leader goal))))"
    );
    assert!(slice(e.span).starts_with("(forall d in drones"));
    assert!(slice(e.span).ends_with("leader in goal)"));
    assert_eq!(
        slice(m.items[14].span),
        &EXAMPLE[EXAMPLE.find("spec =").unwrap()..EXAMPLE.len() - 1]
    );
    for item in &m.items {
        let (ItemKind::Spec(e)
        | ItemKind::World(e)
        | ItemKind::Region { shape: e, .. }
        | ItemKind::Def { body: e, .. }) = &item.kind
        else {
            continue;
        };
        check_spans_nest(e);
        assert!(item.span.start <= e.span.start && e.span.end <= item.span.end);
    }
}

#[test]
fn spans_slice_back_to_source() {
    let src = "spec = always[0, T] dist(d, e) >= 0.1 m";
    let (m, _) = parse_module(3, src);
    let ItemKind::Spec(e) = &m.items[0].kind else {
        unreachable!()
    };
    assert_eq!(e.span.file, 3);
    assert_eq!(&src[e.span.range()], "always[0, T] dist(d, e) >= 0.1 m");
    let ExprKind::Temporal(_, i, body) = &e.kind else {
        unreachable!()
    };
    assert_eq!(&src[i.span.range()], "[0, T]");
    assert_eq!(&src[body.span.range()], "dist(d, e) >= 0.1 m");
    let ExprKind::Binary(_, call, rhs) = &body.kind else {
        unreachable!()
    };
    assert_eq!(&src[call.span.range()], "dist(d, e)");
    assert_eq!(&src[rhs.span.range()], "0.1 m");
    let ExprKind::Call(f, args) = &call.kind else {
        unreachable!()
    };
    assert_eq!(&src[f.span.range()], "dist");
    assert_eq!(&src[args[1].span.range()], "e");
}

#[test]
fn precedence() {
    assert_eq!(
        s("always[0, T] dist(d, e) >= 0.1 m"),
        "(G [0 T] (>= (call dist d e) 0.1m))"
    );
    assert_eq!(
        s("eventually[0,10] (c in deliver) && eventually(10, 20) (c in base)"),
        "(&& (F [0 10] (paren (in c deliver))) (F (10 20) (paren (in c base))))"
    );
    assert_eq!(s("!(d in a || d in b)"), "(! (paren (|| (in d a) (in d b))))");
    assert_eq!(s("!d in R"), "(! (in d R))");
    assert_eq!(s("a -> b -> c"), "(-> a (-> b c))");
    assert_eq!(s("a || b && c || d"), "(|| (|| a (&& b c)) d)");
    assert_eq!(s("a && b -> c || d"), "(-> (&& a b) (|| c d))");
    assert_eq!(s("a + b * c - -d / e"), "(- (+ a (* b c)) (/ (neg d) e))");
    assert_eq!(s("- - x"), "(neg (neg x))");
    assert_eq!(s("x + 1 < y * 2"), "(< (+ x 1) (* y 2))");
    assert_eq!(s("a until[0, 1] b && c"), "(&& (U a [0 1] b) c)");
    assert_eq!(s("!a until[0, 1] always[0,1] b"), "(U (! a) [0 1] (G [0 1] b))");
    assert_eq!(s("d.pos.x[2].y"), "(. (idx (. (. d pos) x) 2) y)");
    assert_eq!(
        s("forall d in a + b: x -> y && z"),
        "(Forall d in (+ a b): (-> x (&& y z)))"
    );
    assert_eq!(
        s("exists d, e in g, d != e && p: forall f in g: q"),
        "(Exists d,e in g | (&& (!= d e) p): (Forall f in g: q))"
    );
    assert_eq!(s("(a, b, c,)"), "(tuple a b c)");
    assert_eq!(s("f()"), "(call f )");
    assert_eq!(s("f(a, k: b,)"), "(call f a k:b)");
    assert_eq!(s("true || false"), "(|| true false)");
    assert_eq!(s("[a, b]"), "(range a b)");
}

#[test]
fn non_associative_operators_reject_chains() {
    assert_eq!(codes("spec = a < b < c"), ["unexpected-token"]);
    assert_eq!(codes("spec = a in b in c"), ["unexpected-token"]);
    assert_eq!(codes("spec = a until[0,1] b until[0,1] c"), ["unexpected-token"]);
    assert_eq!(codes("spec = a && forall d in g: p"), ["unexpected-token"]);
}

#[test]
fn intervals_all_four_ends() {
    assert_eq!(s("always[0, 1] p"), "(G [0 1] p)");
    assert_eq!(s("always(0, 1] p"), "(G (0 1] p)");
    assert_eq!(s("always[0, 1) p"), "(G [0 1) p)");
    assert_eq!(s("always(0, 1) p"), "(G (0 1) p)");
    assert_eq!(s("p until(0, 2 s] q"), "(U p (0 2s] q)");
    let e = spec("eventually(1, 2) p");
    let ExprKind::Temporal(TemporalOp::Eventually, i, _) = e.kind else {
        unreachable!()
    };
    assert!(i.lo_open && i.hi_open);
}

#[test]
fn units_merged_or_not() {
    assert_eq!(s("x <= 2 m/s^2"), "(<= x 2m/s^2)");
    assert_eq!(s("x <= 30 cm/s"), "(<= x 30cm/s)");
    assert_eq!(s("x <= 5 km / t"), "(<= x (/ 5km t))");
    assert_eq!(
        s("forall s in scouts: s.z > 1 m"),
        "(Forall s in scouts: (> (. s z) 1m))"
    );
    // `4 mission` stays two tokens: the spec ends and a new item starts.
    let m = parse_ok("spec = 4 mission x");
    assert!(matches!(
        &m.items[0].kind,
        ItemKind::Spec(Expr {
            kind: ExprKind::Number { unit: None, .. },
            ..
        })
    ));
    assert!(matches!(&m.items[1].kind, ItemKind::Mission(_)));
    let e = spec("1.5 min");
    let ExprKind::Number {
        value,
        is_int,
        unit: Some(u),
    } = e.kind
    else {
        unreachable!()
    };
    assert_eq!((value, is_int, u.text.as_str()), (1.5, false, "min"));
    let ExprKind::Number { is_int, .. } = spec("1e3").kind else {
        unreachable!()
    };
    assert!(!is_int);
}

#[test]
fn temporal_aliases() {
    assert_eq!(s("G[0, 1] F(0, 2] p"), "(G [0 1] (F (0 2] p))");
    assert_eq!(s("p U[0, 1] q"), "(U p [0 1] q)");
    assert_eq!(s("G + F * U"), "(+ G (* F U))");
    assert_eq!(s("f(G, F)"), "(call f G F)");
}

#[test]
fn items_with_semicolons_and_optional_parts() {
    let m = parse_ok("mission m; let x = 1; fleet a; fleet b[2]; fleet c { }; def f() = true; param p = 1;");
    assert_eq!(m.items.len(), 7);
    assert!(matches!(&m.items[2].kind, ItemKind::Fleet { size: None, props, .. } if props.is_empty()));
    assert!(matches!(&m.items[5].kind, ItemKind::Def { params, .. } if params.is_empty()));
    assert!(matches!(&m.items[6].kind, ItemKind::Param { ty: None, .. }));
    parse_ok("def f(a: drone,) = a.x > 0");
    let m = parse_ok("def f(r: region, g: group, f: fleet) = true param p: region = box()");
    let ItemKind::Def { params, .. } = &m.items[0].kind else {
        unreachable!()
    };
    assert_eq!(
        params.iter().map(|p| p.ty.name.as_str()).collect::<Vec<_>>(),
        ["region", "group", "fleet"]
    );
    parse_ok("plan { a = 1, b = 2; c = 3 }");
    parse_ok("// only a comment\n/* and another */");
}

#[test]
fn unexpected_token_diagnostic() {
    let ds = diags("region r = box(x: [1, 2] y: [0, 1])");
    assert_eq!(ds.len(), 1);
    let d = &ds[0];
    assert_eq!(d.code, "unexpected-token");
    assert_eq!(d.message, "unexpected `y`");
    assert_eq!(d.primary_span().unwrap().range(), 25..26);
    assert!(d.notes[0].starts_with("expected one of "), "{:?}", d.notes);
    assert!(
        d.notes[0].contains("`,`") && d.notes[0].contains("`)`"),
        "{:?}",
        d.notes
    );
}

#[test]
fn expected_names_are_readable() {
    let ds = diags("region = 1");
    assert_eq!(ds[0].notes, ["expected identifier"]);
    let ds = diags("spec = ");
    assert_eq!(ds[0].code, "unexpected-eof");
    let note = &ds[0].notes[0];
    assert!(
        note.contains("identifier") && note.contains("number") && note.contains("`(`") && note.contains("`[`"),
        "{note}"
    );
    assert!(!note.contains('"') && !note.contains("invalid"), "{note}");
}

#[test]
fn unexpected_eof_diagnostic() {
    let text = "spec = a && // trailing\n";
    let ds = diags(text);
    assert_eq!(ds.len(), 1);
    assert_eq!(ds[0].code, "unexpected-eof");
    assert_eq!(ds[0].primary_span().unwrap().range(), text.len()..text.len());
}

#[test]
fn temporal_help() {
    let ds = diags("spec = always p");
    assert_eq!(ds[0].code, "unexpected-token");
    assert_eq!(ds[0].notes, ["expected one of `(`, `[`"]);
    assert!(ds[0].help[0].contains("bounded interval"));
    assert!(diags("spec = eventually")[0].help[0].contains("bounded interval"));
    assert!(diags("spec = a until b")[0].help[0].contains("bounded interval"));
    assert!(diags("spec = a + b c")[0].help.is_empty());
}

#[test]
fn invalid_character_reported_once() {
    let ds = diags("spec = a && $$ b\nlet x = 1");
    assert_eq!(ds.iter().map(|d| d.code).collect::<Vec<_>>(), ["invalid-character"]);
    assert_eq!(ds[0].primary_span().unwrap().range(), 12..14);
    assert_eq!(ds[0].message, "invalid characters `$$`");
    let ds = diags("spec = a ≤ b");
    assert_eq!(ds.len(), 1);
    assert_eq!(ds[0].help, ["write `<=` instead of `≤`"]);
    assert_eq!(codes("let x = \0\u{1}\u{7f}"), ["invalid-character"]);
}

#[test]
fn invalid_number() {
    let (m, ds) = parse_module(0, "let x = 1e400 m\nlet y = 2");
    assert_eq!(ds.iter().map(|d| d.code).collect::<Vec<_>>(), ["invalid-number"]);
    assert_eq!(ds[0].primary_span().unwrap().range(), 8..13);
    assert!(matches!(
        &m.items[0].kind,
        ItemKind::Let {
            value: Expr {
                kind: ExprKind::Error,
                ..
            },
            ..
        }
    ));
    assert_eq!(m.items.len(), 2);
    assert_eq!(codes(&format!("let x = {}", "9".repeat(400))), ["invalid-number"]);
}

#[test]
fn unterminated_comment() {
    let ds = diags("let x = 1 /* never closed\nlet y = 2");
    assert_eq!(ds.iter().map(|d| d.code).collect::<Vec<_>>(), ["unterminated-comment"]);
    assert_eq!(ds[0].primary_span().unwrap().range(), 10..12);
    // The unexpected end of file it causes is not reported on top.
    assert_eq!(codes("spec = a && /* x"), ["unterminated-comment"]);
}

#[test]
fn extra_token_and_internal_error_are_mapped() {
    use super::lexer::Tok;
    use lalrpop_util::ParseError;
    let report = super::lexer::LexReport::default();
    let conv = super::Converter {
        file: 0,
        text: "a b",
        report: &report,
    };
    let d = conv
        .convert(ParseError::ExtraToken {
            token: (2, Tok::Ident("b".into()), 3),
        })
        .unwrap();
    assert_eq!(
        (d.code.as_str(), d.primary_span().unwrap().range()),
        ("extra-token", 2..3)
    );
    let d = conv.convert(ParseError::InvalidToken { location: 1 }).unwrap();
    assert_eq!(d.code, "internal-error");
}

#[test]
fn recovery_reports_independent_errors_and_keeps_good_items() {
    let text = "mission m\n\
                region a = box(x: [0, 1] y)\n\
                let good1 = 1\n\
                fleet f[ { }\n\
                let good2 = 2 s\n\
                spec = always p\n\
                let good3 = x.y";
    let (m, ds) = parse_module(0, text);
    assert_eq!(
        ds.iter().map(|d| d.code).collect::<Vec<_>>(),
        ["unexpected-token"; 3],
        "{ds:#?}"
    );
    let lines: Vec<usize> = ds
        .iter()
        .map(|d| text[..d.primary_span().unwrap().start as usize].lines().count())
        .collect();
    assert_eq!(lines, [2, 4, 6]);
    let names: Vec<&str> = m
        .items
        .iter()
        .map(|i| match &i.kind {
            ItemKind::Let { name, .. } => name.name.as_str(),
            ItemKind::Mission(_) => "mission",
            ItemKind::Error => "error",
            _ => "other",
        })
        .collect();
    assert_eq!(names, ["mission", "error", "good1", "error", "good2", "error", "good3"]);
    assert_eq!(&text[m.items[1].span.range()], "region a = box(x: [0, 1] y)");
}

#[test]
fn inner_recovery_in_args_props_and_parens() {
    let (m, ds) = parse_module(
        0,
        "region r = box(a, , b)\nfleet f { vmax = , amax = 2 }\nspec = (a +) && b",
    );
    assert_eq!(ds.len(), 3, "{ds:#?}");
    assert_eq!(m.items.len(), 3);
    let ItemKind::Region { shape, .. } = &m.items[0].kind else {
        panic!("{:?}", m.items[0])
    };
    assert_eq!(sexp(shape), "(call box a ERR b)");
    let ItemKind::Fleet { props, .. } = &m.items[1].kind else {
        panic!("{:?}", m.items[1])
    };
    assert_eq!(props.iter().map(|p| sexp(&p.value)).collect::<Vec<_>>(), ["ERR", "2"]);
    let ItemKind::Spec(e) = &m.items[2].kind else {
        panic!("{:?}", m.items[2])
    };
    assert_eq!(sexp(e), "(&& (paren ERR) b)");
}

fn assert_single_depth_error(text: &str) {
    let (m, ds) = parse_module(0, text);
    assert_eq!(ds.iter().map(|d| d.code).collect::<Vec<_>>(), ["nesting-too-deep"]);
    for item in &m.items {
        if let ItemKind::Spec(e) = &item.kind {
            assert!(expr_depth(e) <= MAX_EXPR_DEPTH as usize);
        }
    }
}

#[test]
fn deep_prefix_chains_become_errors() {
    for op in ["!", "-", "always[0,1] "] {
        let text = format!("spec = {}p\nlet x = 1", op.repeat(100_000));
        let (m, ds) = parse_module(0, &text);
        assert_eq!(
            ds.iter().map(|d| d.code).collect::<Vec<_>>(),
            ["nesting-too-deep"],
            "{op}"
        );
        assert!(matches!(
            &m.items[0].kind,
            ItemKind::Spec(Expr {
                kind: ExprKind::Error,
                ..
            })
        ));
        assert!(matches!(&m.items[1].kind, ItemKind::Let { .. }));
    }
}

#[test]
fn deep_binary_chains_become_errors() {
    let chain = vec!["a"; 100_000];
    assert_single_depth_error(&format!("spec = {}", chain.join(" && ")));
    assert_single_depth_error(&format!("spec = {}", chain.join(" -> ")));
    assert_single_depth_error(&format!("spec = {}", chain.join(" + ")));
    // A deep expression abandoned by error recovery is dropped without overflowing.
    let (_, ds) = parse_module(0, &format!("spec = {} )", chain.join(" && ")));
    assert_eq!(
        ds.iter().map(|d| d.code).collect::<Vec<_>>(),
        ["nesting-too-deep", "unexpected-token"]
    );
    let (_, ds) = parse_module(0, &format!("spec = {}a )", "!".repeat(100_000)));
    assert_eq!(
        ds.iter().map(|d| d.code).collect::<Vec<_>>(),
        ["nesting-too-deep", "unexpected-token"]
    );
}

#[test]
fn depth_limit_is_exact() {
    // `!` × (MAX − 1) around a name is exactly MAX deep.
    let n = MAX_EXPR_DEPTH as usize - 1;
    let e = spec(&format!("{}p", "!".repeat(n)));
    assert_eq!(expr_depth(&e), MAX_EXPR_DEPTH as usize);
    assert_eq!(codes(&format!("spec = {}p", "!".repeat(n + 1))), ["nesting-too-deep"]);
}

#[test]
fn deep_brackets_stop_the_lexer() {
    for open in ["(", "[", "{", "f(", "!("] {
        let (_, ds) = parse_module(0, &format!("spec = {}", open.repeat(100_000)));
        assert_eq!(
            ds.iter().map(|d| d.code).collect::<Vec<_>>(),
            ["nesting-too-deep"],
            "{open}"
        );
    }
    // `}` cannot start an expression: the syntax error comes first, the lexer still stops.
    let (_, ds) = parse_module(0, &format!("spec = }}{}", "(".repeat(100_000)));
    assert_eq!(
        ds.iter().map(|d| d.code).collect::<Vec<_>>(),
        ["unexpected-token", "nesting-too-deep"]
    );
    // Deep but allowed: 150 parens, each adding one level.
    parse_ok(&format!("spec = {}a{}", "(".repeat(150), ")".repeat(150)));
}

#[test]
fn unbalanced_garbage_after_deep_stack_is_fast() {
    // Recovery scans the parser stack once per error, not once per skipped token.
    let text = format!("spec = {}{}", "!".repeat(100_000), ")".repeat(100_000));
    let t = std::time::Instant::now();
    let (_, ds) = parse_module(0, &text);
    assert_eq!(ds.len(), 1);
    assert!(t.elapsed().as_secs() < 10);
}

#[test]
fn bounds_objectives_and_hints_parse() {
    let src = "fleet d { vmax = 2 m/s  amax = 3 m/s^2  speed <= 1 m/s  accel <= 2 m/s^2  altitude = 1 m }\n\
               minimize 0.01 * effort\n\
               via eventually[0, 2] (d in gate)\n";
    let m = parse_ok(src);
    assert_eq!(m.items.len(), 3);
    let ItemKind::Fleet { props, .. } = &m.items[0].kind else {
        panic!("{:?}", m.items[0].kind)
    };
    let rel: Vec<(&str, bool)> = props.iter().map(|p| (p.name.name.as_str(), p.at_most)).collect();
    assert_eq!(
        rel,
        [
            ("vmax", false),
            ("amax", false),
            ("speed", true),
            ("accel", true),
            ("altitude", false)
        ]
    );
    let ItemKind::Minimize(e) = &m.items[1].kind else {
        panic!("{:?}", m.items[1].kind)
    };
    assert!(matches!(e.kind, ExprKind::Binary(BinOp::Mul, ..)));
    assert_eq!(&src[m.items[2].span.range()], "via eventually[0, 2] (d in gate)");
}
