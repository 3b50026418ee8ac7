//! Rust code generation: a compiled mission (φ and the smoothed, strictified φ_s in IR form)
//! becomes one self-contained Rust module implementing
//! [`Specification`](stlc_runtime::spec::Specification).
//!
//! What the generated code looks like, and why:
//! - One function per pass: exact forward of φ, a forward of φ_s generic over
//!   [`Semantics`](stlc_runtime::kernels::Semantics) (monomorphised for exact and smooth), and
//!   the reverse sweep of φ_s. Each IR node becomes one loop over the sample times of the shared
//!   `Schedule` (the reference evaluator interprets the same schedule), with every buffer
//!   offset, window, sample count, margin, region coefficient and LME constant ln(m) folded into
//!   literals.
//! - The arithmetic is not emitted: smooth min/max, softmax weights, the Until/Release running
//!   prefix and its reverse, norms and window clipping are calls into
//!   [`stlc_runtime::kernels`], the functions the reference evaluator calls. They are
//!   `#[inline]`, so the generated crate inlines them with the literals around them.
//! - Predicate bodies are unrolled (one face, one line). The predicates of a fused group (a
//!   box's faces) are computed in registers in the parent's loop and recomputed in its reverse
//!   step, with no buffer slot. Other ∧/∨ children are read into a stack array; temporal windows
//!   are slices of the child's value buffer.
//! - Runs of the schedule (the D² separation constraints) become one loop over a constant table
//!   of drone offsets, predicate constants and buffer bases (module `runs`) instead of one loop
//!   per node: a fraction of the code size.
//! - All buffers are allocated once in `new()`; evaluation never allocates.
//! - The generated code names runtime items only through the configurable runtime path, checks
//!   at compile time that the runtime has the interface version it was generated for, builds
//!   its [`MissionInfo`] through the constructor, has no `unsafe`, and emits no non-finite
//!   literal (a non-finite constant is a [`CodegenError`]).
//! - Output is deterministic: nodes are visited in IR order, no map is iterated.

mod runs;

use crate::ir::{Inner, Ir, NodeKind, NormTarget, PredFn, Predicate, SignalKind, Window};
use crate::passes::Compiled;
use crate::passes::schedule::Schedule;
use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};
use stlc_runtime::mission::{Cost, Guarantee, MissionInfo, Motion, Shape, SmoothingKind};
use stlc_runtime::structure::{MissionStructure, Task};
use thiserror::Error;

/// How to generate.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CodegenOptions {
    /// Named in the `@generated` header, e.g. `missions/patrol.fbl`.
    pub source_name: String,
    /// Path of the runtime crate in the generated code, e.g. `::stlc_runtime`.
    pub runtime_path: String,
    /// The generated module's name; `None` uses the mission name.
    pub module_name: Option<String>,
    /// The generated type's name.
    pub type_name: String,
    /// Pretty-print with prettyplease (otherwise one long line of tokens).
    pub format: bool,
}

impl Default for CodegenOptions {
    fn default() -> Self {
        CodegenOptions {
            source_name: "<mission>".into(),
            runtime_path: "::stlc_runtime".into(),
            module_name: None,
            type_name: "Mission".into(),
            format: true,
        }
    }
}

impl CodegenOptions {
    /// The options for a mission file, shared by `stlc FILE --emit rust` and [`crate::build`]:
    /// the header names the path as given, the module is the file stem. `None` without a stem.
    pub fn for_path(path: &std::path::Path) -> Option<CodegenOptions> {
        let stem = path.file_stem()?.to_string_lossy();
        Some(CodegenOptions {
            source_name: path.display().to_string(),
            module_name: Some(sanitize_ident(&stem)),
            ..CodegenOptions::default()
        })
    }
}

/// Why a mission could not be turned into Rust.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum CodegenError {
    /// A module or type name (argument 0) that is not an identifier; argument 1 says which.
    #[error("`{0}` is not a valid Rust identifier for the generated {1}")]
    InvalidIdent(String, &'static str),
    /// A runtime path that is not a Rust path.
    #[error("`{0}` is not a valid runtime path (expected e.g. `::stlc_runtime`)")]
    InvalidRuntimePath(String),
    /// A non-finite constant (a bound, coordinate or sharpness) in the compiled mission.
    #[error("{what} is {value}, which cannot be written as a Rust literal")]
    NonFinite {
        /// Which constant.
        what: String,
        /// Its value.
        value: f64,
    },
    /// A formula whose horizon is longer than the plan.
    #[error("{formula} reads sample {need} but the plan has only {have} samples per drone")]
    ReadsPastPlan {
        /// Which formula (φ or φ_s).
        formula: &'static str,
        /// The last sample it reads.
        need: usize,
        /// Samples per drone in the plan.
        have: usize,
    },
    /// φ or φ_s has no nodes.
    #[error("{0} is empty")]
    EmptyFormula(&'static str),
    /// A bug: the tokens generated do not parse as Rust.
    #[error("internal error: the generated code does not parse: {0}")]
    Unparsable(String),
}

/// Generates the Rust module for `compiled`. The CLI (`--emit rust`) and [`crate::build`] both
/// call this, so they produce the same bytes.
pub fn generate(compiled: &Compiled, opts: &CodegenOptions) -> Result<String, CodegenError> {
    let tokens = generate_tokens(compiled, opts)?;
    let body = if opts.format {
        let file: syn::File = syn::parse2(tokens).map_err(|e| CodegenError::Unparsable(e.to_string()))?;
        prettyplease::unparse(&file)
    } else {
        let mut s = tokens.to_string();
        s.push('\n');
        s
    };
    Ok(format!("{}{body}", header(compiled, opts)))
}

fn header(c: &Compiled, opts: &CodegenOptions) -> String {
    // Single-line comment text: a source name with a newline must not end the comment.
    let src: String = opts
        .source_name
        .chars()
        .map(|c| if c.is_control() { '?' } else { c })
        .collect();
    format!(
        "// @generated by stlc {} from `{src}` (mission `{}`). Do not edit: regenerate with\n\
         // `stlc {src} --emit rust` or `stlc::build`.\n\n",
        env!("CARGO_PKG_VERSION"),
        c.info.name.replace(|ch: char| ch.is_control(), "?"),
    )
}

/// A valid identifier from a mission name: non-identifier characters become `_`.
pub(crate) fn sanitize_ident(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    if syn::parse_str::<Ident>(&s).is_err() {
        // A keyword such as `loop`: a raw-free suffix keeps it readable.
        s.push('_');
    }
    s
}

fn ident(s: &str, what: &'static str) -> Result<Ident, CodegenError> {
    syn::parse_str::<Ident>(s).map_err(|_| CodegenError::InvalidIdent(s.to_string(), what))
}

/// A float literal; negative values as an explicit negation (a negative literal token may be
/// split by the tokenizer anyway).
fn lit(x: f64, what: &str) -> Result<TokenStream, CodegenError> {
    if !x.is_finite() {
        return Err(CodegenError::NonFinite {
            what: what.to_string(),
            value: x,
        });
    }
    let l = Literal::f64_suffixed(x.abs());
    Ok(if x.is_sign_negative() {
        quote!((-#l))
    } else {
        quote!(#l)
    })
}

fn lit_us(x: usize) -> Literal {
    Literal::usize_unsuffixed(x)
}

fn lits(xs: &[f64], what: &str) -> Result<TokenStream, CodegenError> {
    let v = xs.iter().map(|&x| lit(x, what)).collect::<Result<Vec<_>, _>>()?;
    Ok(quote!([#(#v),*]))
}

/// `Some([lo, hi])` or `None`: a vertical range.
fn z_range(z: &Option<[f64; 2]>) -> Result<TokenStream, CodegenError> {
    Ok(match z {
        Some(z) => {
            let z = lits(z, "a z range")?;
            quote!(::core::option::Option::Some(#z))
        }
        None => quote!(::core::option::Option::None),
    })
}

/// The formula-specific part: one IR, its schedule, and how to read signals.
struct Gen<'a> {
    ir: &'a Ir,
    sched: Schedule,
    samples: usize,
    sound: bool,
}

impl<'a> Gen<'a> {
    fn new(ir: &'a Ir, samples: usize, sound: bool, what: &'static str) -> Result<Gen<'a>, CodegenError> {
        if ir.is_empty() {
            return Err(CodegenError::EmptyFormula(what));
        }
        let sched = Schedule::new(ir);
        if sched.reads > samples {
            return Err(CodegenError::ReadsPastPlan {
                formula: what,
                need: sched.reads - 1,
                have: samples,
            });
        }
        Ok(Gen {
            ir,
            sched,
            samples,
            sound,
        })
    }

    /// Index expression of node `n`'s value at time `time + plus`, where `time` is a `usize`
    /// expression with `time + plus` inside the node's range (so nothing underflows).
    fn at(&self, n: usize, time: &TokenStream, plus: usize) -> TokenStream {
        let (lo, _) = self.sched.range[n].unwrap_or((0, 0));
        let off = (self.sched.base[n] + plus) as i64 - lo as i64;
        match off {
            0 => quote!(#time),
            o if o > 0 => {
                let o = lit_us(o as usize);
                quote!(#time + #o)
            }
            o => {
                let o = lit_us((-o) as usize);
                quote!(#time - #o)
            }
        }
    }

    /// `(jlo, jhi)` of a window at time `t`: constants, or the kernel's clipped window.
    fn window_bounds(&self, w: &Window) -> (TokenStream, bool) {
        let (lo, hi) = (lit_us(w.lo), lit_us(w.hi));
        match w.clip {
            None => (quote!(let (jlo, jhi): (usize, usize) = (#lo, #hi);), false),
            Some(last) => {
                let last = lit_us(last);
                (
                    quote!(let (jlo, jhi): (usize, usize) = kernels::clipped_window(t, #lo, #hi, #last);),
                    true,
                )
            }
        }
    }

    /// ln(m) for an LME over `m` arguments (0 in paper mode, where max is plain LSE).
    fn ln_m(&self, m: usize) -> Result<TokenStream, CodegenError> {
        lit(if self.sound { (m as f64).ln() } else { 0.0 }, "ln(m)")
    }

    fn ln_m_dyn(&self, m: TokenStream) -> TokenStream {
        if self.sound {
            quote!(((#m) as f64).ln())
        } else {
            quote!(0.0)
        }
    }

    /// Wraps `body` (which uses `t`) in the loop over node `n`'s evaluation times.
    fn over_times(&self, n: usize, body: TokenStream) -> TokenStream {
        let Some((lo, hi)) = self.sched.range[n] else {
            return TokenStream::new();
        };
        if lo == hi {
            let lo = lit_us(lo);
            quote! { { let t: usize = #lo; #body } }
        } else {
            // A half-open range: `..=` keeps an exhausted flag that costs every iteration.
            let (lo, end) = (lit_us(lo), lit_us(hi + 1));
            quote! { for t in #lo..#end { #body } }
        }
    }

    fn signal(&self, drone: usize, kind: SignalKind) -> TokenStream {
        let (slice, axis) = match kind {
            SignalKind::Pos(a) => (quote!(pos), a as usize),
            SignalKind::Vel(a) => (quote!(vel), a as usize),
        };
        let off = drone * self.samples * 3 + axis;
        if off == 0 {
            quote!(#slice[3 * t])
        } else {
            let off = lit_us(off);
            quote!(#slice[3 * t + #off])
        }
    }

    fn pos_index(&self, drone: usize, axis: usize) -> TokenStream {
        let off = drone * self.samples * 3 + axis;
        if off == 0 {
            quote!(3 * t)
        } else {
            let off = lit_us(off);
            quote!(3 * t + #off)
        }
    }

    /// `let d0 = ..; let d1 = ..; let d2 = ..; let n = ‖d‖;` for a norm predicate (`d2 = 0`
    /// for a planar one).
    fn norm_parts(&self, drone: usize, target: &NormTarget, planar: bool) -> Result<TokenStream, CodegenError> {
        let mut lets = Vec::new();
        for a in 0..3 {
            if planar && a == 2 {
                lets.push(quote!(let d2: f64 = 0.0;));
                continue;
            }
            let p = self.signal(drone, SignalKind::Pos(a as u8));
            let d = format_ident!("d{a}");
            let rhs = match target {
                NormTarget::Drone(e) => {
                    let q = self.signal(*e, SignalKind::Pos(a as u8));
                    quote!(#p - #q)
                }
                NormTarget::Point(q) if q[a] == 0.0 && q[a].is_sign_positive() => quote!(#p),
                NormTarget::Point(q) => {
                    let c = lit(q[a], "a point coordinate")?;
                    quote!(#p - #c)
                }
            };
            lets.push(quote!(let #d: f64 = #rhs;));
        }
        Ok(quote! { #(#lets)* let n = kernels::norm([d0, d1, d2]); })
    }

    fn pred_value(&self, p: &Predicate) -> Result<TokenStream, CodegenError> {
        match &p.func {
            PredFn::Affine { terms, constant } => {
                let mut e = TokenStream::new();
                for (i, (sig, c)) in terms.iter().enumerate() {
                    let x = self.signal(sig.drone, sig.kind);
                    let mag = c.abs();
                    let term = if mag == 1.0 {
                        x
                    } else {
                        let m = lit(mag, "a predicate coefficient")?;
                        quote!(#m * #x)
                    };
                    let neg = c.is_sign_negative();
                    e = match (i, neg) {
                        (0, false) => term,
                        (0, true) => quote!(-#term),
                        (_, false) => quote!(#e + #term),
                        (_, true) => quote!(#e - #term),
                    };
                }
                let k = constant - p.margin;
                Ok(add_const(e, k, "a predicate constant")?)
            }
            PredFn::Norm {
                drone,
                target,
                sign,
                offset,
                planar,
            } => {
                let parts = self.norm_parts(*drone, target, *planar)?;
                let n = if *sign < 0.0 { quote!(-n) } else { quote!(n) };
                let v = add_const(n, offset - p.margin, "a predicate offset")?;
                Ok(quote!({ #parts #v }))
            }
        }
    }

    fn pred_grad(&self, p: &Predicate) -> Result<TokenStream, CodegenError> {
        match &p.func {
            PredFn::Affine { terms, .. } => {
                let mut out = Vec::new();
                for (sig, c) in terms {
                    let (slice, axis) = match sig.kind {
                        SignalKind::Pos(a) => (quote!(gpos), a as usize),
                        SignalKind::Vel(a) => (quote!(gvel), a as usize),
                    };
                    let i = self.pos_index(sig.drone, axis);
                    out.push(if *c == 1.0 {
                        quote!(#slice[#i] += g;)
                    } else if *c == -1.0 {
                        quote!(#slice[#i] -= g;)
                    } else {
                        let c = lit(*c, "a predicate coefficient")?;
                        quote!(#slice[#i] += g * #c;)
                    });
                }
                Ok(quote!(#(#out)*))
            }
            PredFn::Norm {
                drone,
                target,
                sign,
                planar,
                ..
            } => {
                let parts = self.norm_parts(*drone, target, *planar)?;
                let gs = if *sign < 0.0 { quote!(-g) } else { quote!(g) };
                let mut upd = Vec::new();
                // A planar norm's z gradient is 0 · g / n: nothing to add.
                for a in 0..if *planar { 2 } else { 3 } {
                    let i = self.pos_index(*drone, a);
                    let ga = lit_us(a);
                    upd.push(quote!(gpos[#i] += ga[#ga];));
                    if let NormTarget::Drone(e) = target {
                        let j = self.pos_index(*e, a);
                        upd.push(quote!(gpos[#j] -= ga[#ga];));
                    }
                }
                Ok(quote! { #parts if let Some(ga) = kernels::norm_gradient([d0, d1, d2], n, #gs) { #(#upd)* } })
            }
        }
    }

    fn chain_args(&self, until: bool, inner: Inner, pair: [usize; 2]) -> TokenStream {
        let [lhs, rhs] = pair;
        let side = |n: usize| match self.sched.range[n] {
            Some((lo, _)) => {
                let lo = lit_us(lo);
                let b = match self.sched.base[n] {
                    0 => quote!(t),
                    b => {
                        let b = lit_us(b);
                        quote!(#b + t)
                    }
                };
                (b, quote!(#lo))
            }
            // Never read: the Until's inner window is empty at every needed time.
            None => (quote!(0), quote!(0)),
        };
        let ((lb, llo), (rb, rlo)) = (side(lhs), side(rhs));
        let extra = lit_us(inner.extra());
        let sound = self.sound;
        quote! {
            &kernels::Chain { lhs: #lb, lhs_lo: #llo, rhs: #rb, rhs_lo: #rlo, jlo, jhi, extra: #extra, until: #until, sound: #sound }
        }
    }

    /// `let aI: f64 = ..;` per child predicate of a group node, and the names `aI`.
    fn group_values(&self, k: &[usize]) -> Result<(Vec<TokenStream>, Vec<Ident>), CodegenError> {
        let mut lets = Vec::new();
        let mut names = Vec::new();
        for (i, &c) in k.iter().enumerate() {
            let NodeKind::Pred(p) = &self.ir.node(c).kind else {
                unreachable!("a group's children are predicates")
            };
            let a = format_ident!("a{i}");
            let val = self.pred_value(p)?;
            lets.push(quote!(let #a: f64 = #val;));
            names.push(a);
        }
        Ok((lets, names))
    }

    /// The forward sweep: every node's values, in topological order.
    fn forward(&self) -> Result<TokenStream, CodegenError> {
        let t = quote!(t);
        let mut out = Vec::new();
        for (id, node) in self.ir.nodes.iter().enumerate() {
            if let Some(r) = self.sched.run_starting_at(id) {
                out.push(self.run_forward(r)?);
                continue;
            }
            if self.sched.fused[id] || self.sched.in_run(id) {
                continue;
            }
            let dst = self.at(id, &t, 0);
            let body = match &node.kind {
                NodeKind::And(k) | NodeKind::Or(k) if self.sched.group[id] => {
                    let (lets, args) = self.group_values(k)?;
                    let arr = quote!([#(#args),*]);
                    if matches!(node.kind, NodeKind::And(_)) {
                        quote!(#(#lets)* v[#dst] = o.min(&#arr);)
                    } else {
                        let ln = self.ln_m(k.len())?;
                        quote!(#(#lets)* v[#dst] = o.lme(&#arr, #ln);)
                    }
                }
                NodeKind::Pred(p) => {
                    let v = self.pred_value(p)?;
                    quote!(v[#dst] = #v;)
                }
                NodeKind::And(k) | NodeKind::Or(k) => {
                    let args = k.iter().map(|&c| {
                        let i = self.at(c, &t, 0);
                        quote!(v[#i])
                    });
                    let arr = quote!([#(#args),*]);
                    if matches!(node.kind, NodeKind::And(_)) {
                        quote!(v[#dst] = o.min(&#arr);)
                    } else {
                        let ln = self.ln_m(k.len())?;
                        quote!(v[#dst] = o.lme(&#arr, #ln);)
                    }
                }
                NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => {
                    let always = matches!(node.kind, NodeKind::Always(..));
                    let (slice, ln) = match w.clip {
                        None => {
                            let (s, e) = (self.at(*c, &t, w.lo), self.at(*c, &t, w.hi));
                            (quote!(&v[#s..=#e]), self.ln_m(w.count())?)
                        }
                        Some(_) => {
                            let (bounds, _) = self.window_bounds(w);
                            let (s, e) = (self.at(*c, &quote!(t + jlo), 0), self.at(*c, &quote!(t + jhi), 0));
                            let ln = self.ln_m_dyn(quote!(jhi - jlo + 1));
                            (quote!({ #bounds &v[#s..=#e] }), ln)
                        }
                    };
                    if always {
                        quote!(v[#dst] = o.min(#slice);)
                    } else {
                        quote!(v[#dst] = o.lme(#slice, #ln);)
                    }
                }
                NodeKind::Until { window, inner, pair } | NodeKind::Release { window, inner, pair } => {
                    let until = matches!(node.kind, NodeKind::Until { .. });
                    let (bounds, clipped) = self.window_bounds(window);
                    let args = self.chain_args(until, *inner, *pair);
                    let ln = if clipped {
                        self.ln_m_dyn(quote!(m))
                    } else {
                        self.ln_m(window.count())?
                    };
                    let fold = if until {
                        quote!(o.lme(&sc.inner[..m], #ln))
                    } else {
                        quote!(o.min(&sc.inner[..m]))
                    };
                    quote! {
                        #bounds
                        let m = kernels::chain(o, v, #args, sc);
                        v[#dst] = #fold;
                    }
                }
            };
            out.push(self.over_times(id, body));
        }
        Ok(quote!(#(#out)*))
    }

    /// The reverse sweep over φ_s: adjoints from the root down, then into the samples.
    fn backward(&self) -> Result<TokenStream, CodegenError> {
        let t = quote!(t);
        let mut out = Vec::new();
        for (id, node) in self.ir.nodes.iter().enumerate().rev() {
            if let Some(r) = self.sched.run_ending_at(id) {
                out.push(self.run_backward(r)?);
                continue;
            }
            if self.sched.fused[id] || self.sched.in_run(id) {
                continue;
            }
            let me = self.at(id, &t, 0);
            let body = match &node.kind {
                NodeKind::And(k) | NodeKind::Or(k) if self.sched.group[id] => {
                    let and = matches!(node.kind, NodeKind::And(_));
                    let w = if and {
                        quote!(kernels::wmin)
                    } else {
                        quote!(kernels::wmax)
                    };
                    let (lets, args) = self.group_values(k)?;
                    let mut upd = Vec::new();
                    for (&c, a) in k.iter().zip(&args) {
                        let NodeKind::Pred(p) = &self.ir.node(c).kind else {
                            unreachable!("a group's children are predicates")
                        };
                        let grad = self.pred_grad(p)?;
                        upd.push(quote!({ let g = g * #w(k, #a, val); if g != 0.0 { #grad } }));
                    }
                    let shift = if !and && self.sound && k.len() > 1 {
                        let ln = self.ln_m(k.len())?;
                        quote!(let val = val + #ln / k;)
                    } else {
                        TokenStream::new()
                    };
                    quote!(#(#lets)* let val = v[#me]; #shift #(#upd)*)
                }
                NodeKind::Pred(p) => self.pred_grad(p)?,
                NodeKind::And(k) | NodeKind::Or(k) => {
                    let and = matches!(node.kind, NodeKind::And(_));
                    let w = if and {
                        quote!(kernels::wmin)
                    } else {
                        quote!(kernels::wmax)
                    };
                    let upd = k.iter().map(|&c| {
                        let i = self.at(c, &t, 0);
                        quote!(adj[#i] += g * #w(k, v[#i], val);)
                    });
                    let shift = if !and && self.sound && k.len() > 1 {
                        let ln = self.ln_m(k.len())?;
                        quote!(let val = val + #ln / k;)
                    } else {
                        TokenStream::new()
                    };
                    quote!(let val = v[#me]; #shift #(#upd)*)
                }
                NodeKind::Always(w, c) | NodeKind::Eventually(w, c) => {
                    let always = matches!(node.kind, NodeKind::Always(..));
                    let (bounds, clipped) = self.window_bounds(w);
                    let (s, e) = (self.at(*c, &quote!(t + jlo), 0), self.at(*c, &quote!(t + jhi), 0));
                    let shift = if always || !self.sound {
                        TokenStream::new()
                    } else if clipped {
                        let ln = self.ln_m_dyn(quote!(jhi - jlo + 1));
                        quote!(let val = val + #ln / k;)
                    } else {
                        let ln = self.ln_m(w.count())?;
                        quote!(let val = val + #ln / k;)
                    };
                    let w = if always {
                        quote!(kernels::wmin)
                    } else {
                        quote!(kernels::wmax)
                    };
                    quote! {
                        #bounds
                        let val = v[#me];
                        #shift
                        for i in #s..#e + 1 {
                            adj[i] += g * #w(k, v[i], val);
                        }
                    }
                }
                NodeKind::Until { window, inner, pair } | NodeKind::Release { window, inner, pair } => {
                    let until = matches!(node.kind, NodeKind::Until { .. });
                    let (bounds, _) = self.window_bounds(window);
                    let args = self.chain_args(until, *inner, *pair);
                    quote! {
                        #bounds
                        kernels::chain_back(k, v, adj, #args, g, v[#me], sc);
                    }
                }
            };
            let body = quote! {
                let g = adj[#me];
                if g != 0.0 { #body }
            };
            out.push(self.over_times(id, body));
        }
        Ok(quote!(#(#out)*))
    }

    fn has_chain(&self) -> bool {
        self.ir
            .nodes
            .iter()
            .any(|n| matches!(n.kind, NodeKind::Until { .. } | NodeKind::Release { .. }))
    }
    fn root_index(&self) -> Literal {
        lit_us(self.sched.base[self.ir.root()])
    }
}

/// `e + k`, `e - |k|` or `e`; `e` alone may be empty (a constant predicate).
fn add_const(e: TokenStream, k: f64, what: &str) -> Result<TokenStream, CodegenError> {
    if e.is_empty() {
        return lit(k, what);
    }
    if k == 0.0 {
        return Ok(e);
    }
    let m = lit(k.abs(), what)?;
    Ok(if k < 0.0 { quote!(#e - #m) } else { quote!(#e + #m) })
}

fn motion_tokens(m: Motion, rt: &TokenStream) -> TokenStream {
    match m {
        Motion::StopAndGo => quote!(#rt::mission::Motion::StopAndGo),
        Motion::FreeVelocity => quote!(#rt::mission::Motion::FreeVelocity),
    }
}

fn opt3(x: Option<[f64; 3]>, what: &str) -> Result<TokenStream, CodegenError> {
    Ok(match x {
        Some(p) => {
            let p = lits(&p, what)?;
            quote!(::core::option::Option::Some(#p))
        }
        None => quote!(::core::option::Option::None),
    })
}

fn opt1(x: Option<f64>, what: &str) -> Result<TokenStream, CodegenError> {
    Ok(match x {
        Some(v) => {
            let v = lit(v, what)?;
            quote!(::core::option::Option::Some(#v))
        }
        None => quote!(::core::option::Option::None),
    })
}

/// A literal expression constructing `info`.
fn info_tokens(info: &MissionInfo, rt: &TokenStream) -> Result<TokenStream, CodegenError> {
    let name = &info.name;
    let mut drones = Vec::new();
    for d in &info.drones {
        let n = &d.name;
        let vmax = lits(&d.vmax, "a speed bound")?;
        let amax = lits(&d.amax, "an acceleration bound")?;
        let start = opt3(d.start, "a start position")?;
        let speed = opt1(d.speed, "a speed bound")?;
        let accel = opt1(d.accel, "an acceleration bound")?;
        let altitude = opt1(d.altitude, "an altitude")?;
        drones.push(quote! {
            #rt::mission::DroneInfo::new(#n, #vmax, #amax)
                .with_start(#start)
                .with_speed(#speed)
                .with_accel(#accel)
                .with_altitude(#altitude)
        });
    }
    let aabb = |b: &stlc_runtime::mission::Aabb, what: &str| -> Result<TokenStream, CodegenError> {
        let (lo, hi) = (lits(&b.lo, what)?, lits(&b.hi, what)?);
        Ok(quote!(#rt::mission::Aabb { lo: #lo, hi: #hi }))
    };
    let world = aabb(&info.world, "the world box")?;
    let mut regions = Vec::new();
    for r in &info.regions {
        let n = &r.name;
        let shape = shape_tokens(&r.shape, rt)?;
        regions.push(quote!(#rt::mission::RegionInfo { name: ::std::string::String::from(#n), shape: #shape }));
    }
    let structure = structure_tokens(&info.structure, rt)?;
    let g = &info.grid;
    let (tf, dt, horizon) = (
        lit(g.waypoint_period(), "the waypoint period")?,
        lit(g.sample_period(), "the sample period")?,
        lit(g.horizon(), "the plan horizon")?,
    );
    let motion = motion_tokens(info.motion, rt);
    let uses_velocity = info.uses_velocity;
    let s = &info.smoothing;
    let kind = match s.kind {
        SmoothingKind::Sound => quote!(#rt::mission::SmoothingKind::Sound),
        SmoothingKind::LogSumExp => quote!(#rt::mission::SmoothingKind::LogSumExp),
    };
    let (k, lp, up) = (
        lit(s.k, "the sharpness k")?,
        lit(s.lower_path, "a smoothing bound")?,
        lit(s.upper_path, "a smoothing bound")?,
    );
    let max_sep = lit(info.max_separation, "the separation bound")?;
    let tvz = info.terminal_velocity_zero;
    let guarantee = match info.guarantee {
        Guarantee::Continuous => quote!(),
        Guarantee::Samples => quote!(.with_guarantee(#rt::mission::Guarantee::Samples)),
    };
    let objective = match &info.objective {
        None => quote!(),
        Some(o) => {
            let cost = match o.cost {
                Cost::Effort => quote!(#rt::mission::Cost::Effort),
                Cost::Distance => quote!(#rt::mission::Cost::Distance),
            };
            let weight = opt1(o.weight, "a cost weight")?;
            quote!(.with_objective(::core::option::Option::Some(#rt::mission::Objective { cost: #cost, weight: #weight })))
        }
    };
    // The grid passed the runtime's rule when this module was generated; the same runtime
    // interface (checked at compile time) accepts it again.
    Ok(quote! {
        #rt::mission::MissionInfo::new(
            #name,
            ::std::vec![#(#drones),*],
            #world,
            match #rt::mission::SampleGrid::new(#tf, #dt, #horizon) {
                ::core::result::Result::Ok(grid) => grid,
                ::core::result::Result::Err(e) => ::core::panic!("stlc: the runtime rejects the generated sample grid: {e}"),
            },
            #motion,
            #rt::mission::SmoothingInfo { kind: #kind, k: #k, lower_path: #lp, upper_path: #up },
        )
        .with_uses_velocity(#uses_velocity)
        .with_regions(::std::vec![#(#regions),*])
        .with_max_separation(#max_sep)
        .with_terminal_velocity_zero(#tvz)
        .with_structure(#structure)
        #guarantee
        #objective
    })
}

fn shape_tokens(shape: &Shape, rt: &TokenStream) -> Result<TokenStream, CodegenError> {
    Ok(match shape {
        Shape::Box(b) => {
            let (lo, hi) = (lits(&b.lo, "a region box")?, lits(&b.hi, "a region box")?);
            quote!(#rt::mission::Shape::Box(#rt::mission::Aabb { lo: #lo, hi: #hi }))
        }
        Shape::Ball { center, radius } => {
            let (c, r) = (lits(center, "a ball centre")?, lit(*radius, "a ball radius")?);
            quote!(#rt::mission::Shape::Ball { center: #c, radius: #r })
        }
        Shape::Polytope { normals, offsets } => {
            let ns = normals
                .iter()
                .map(|n| lits(n, "a polytope normal"))
                .collect::<Result<Vec<_>, _>>()?;
            let os = lits(offsets, "a polytope offset")?;
            quote!(#rt::mission::Shape::Polytope { normals: ::std::vec![#(#ns),*], offsets: ::std::vec::Vec::from(#os) })
        }
        Shape::PlanarBox { lo, hi } => {
            let (lo, hi) = (lits(lo, "a region corner")?, lits(hi, "a region corner")?);
            quote!(#rt::mission::Shape::PlanarBox { lo: #lo, hi: #hi })
        }
        Shape::Cylinder { center, radius, z } => {
            let (c, r) = (lits(center, "a cylinder centre")?, lit(*radius, "a cylinder radius")?);
            let z = z_range(z)?;
            quote!(#rt::mission::Shape::Cylinder { center: #c, radius: #r, z: #z })
        }
        Shape::Prism { points, z } => {
            let ps = points
                .iter()
                .map(|p| lits(p, "a prism vertex"))
                .collect::<Result<Vec<_>, _>>()?;
            let z = z_range(z)?;
            quote!(#rt::mission::Shape::Prism { points: ::std::vec![#(#ps),*], z: #z })
        }
    })
}

/// The formula's task structure (`stlc_runtime::structure`), so that generated code gives the
/// planner's initialiser what the reference evaluator gives it.
fn structure_tokens(st: &MissionStructure, rt: &TokenStream) -> Result<TokenStream, CodegenError> {
    let regions = st
        .regions
        .iter()
        .map(|s| shape_tokens(s, rt))
        .collect::<Result<Vec<_>, _>>()?;
    let opt_task = |t: &Option<Task>| -> Result<TokenStream, CodegenError> {
        Ok(match t {
            Some(t) => {
                let t = task_tokens(t, rt)?;
                quote!(::core::option::Option::Some(#t))
            }
            None => quote!(::core::option::Option::None),
        })
    };
    let (task, hints) = (opt_task(&st.task)?, opt_task(&st.hints)?);
    Ok(quote!(#rt::structure::MissionStructure { regions: ::std::vec![#(#regions),*], task: #task, hints: #hints }))
}

fn task_tokens(t: &Task, rt: &TokenStream) -> Result<TokenStream, CodegenError> {
    let tk = quote!(#rt::structure::Task);
    let boxed = |t: &Task| -> Result<TokenStream, CodegenError> {
        let t = task_tokens(t, rt)?;
        Ok(quote!(::std::boxed::Box::new(#t)))
    };
    Ok(match t {
        Task::All(ts) | Task::Any(ts) => {
            let ts = ts.iter().map(|t| task_tokens(t, rt)).collect::<Result<Vec<_>, _>>()?;
            if matches!(t, Task::All(_)) {
                quote!(#tk::All(::std::vec![#(#ts),*]))
            } else {
                quote!(#tk::Any(::std::vec![#(#ts),*]))
            }
        }
        Task::In { drone, region } | Task::Out { drone, region } => {
            let (d, r) = (lit_us(*drone), lit_us(*region));
            if matches!(t, Task::In { .. }) {
                quote!(#tk::In { drone: #d, region: #r })
            } else {
                quote!(#tk::Out { drone: #d, region: #r })
            }
        }
        Task::Always { lo, hi, task } | Task::Eventually { lo, hi, task } => {
            let (l, h, c) = (lit(*lo, "a window")?, lit(*hi, "a window")?, boxed(task)?);
            if matches!(t, Task::Always { .. }) {
                quote!(#tk::Always { lo: #l, hi: #h, task: #c })
            } else {
                quote!(#tk::Eventually { lo: #l, hi: #h, task: #c })
            }
        }
        Task::Until { lo, hi, hold, reach } => {
            let (l, h) = (lit(*lo, "a window")?, lit(*hi, "a window")?);
            let (a, b) = (boxed(hold)?, boxed(reach)?);
            quote!(#tk::Until { lo: #l, hi: #h, hold: #a, reach: #b })
        }
        Task::Other => quote!(#tk::Other),
    })
}

/// The generated module as tokens (unformatted).
pub(crate) fn generate_tokens(c: &Compiled, opts: &CodegenOptions) -> Result<TokenStream, CodegenError> {
    let rt: TokenStream = syn::parse_str::<syn::Path>(&opts.runtime_path)
        .map_err(|_| CodegenError::InvalidRuntimePath(opts.runtime_path.clone()))
        .map(|p| quote!(#p))?;
    let module = ident(
        &opts.module_name.clone().unwrap_or_else(|| sanitize_ident(&c.info.name)),
        "module name",
    )?;
    let ty = ident(&opts.type_name, "type name")?;
    let info = &c.info;
    let samples = info.samples();
    let sound = info.smoothing.kind == SmoothingKind::Sound;
    let phi = Gen::new(&c.phi, samples, sound, "the formula")?;
    let phi_s = Gen::new(&c.phi_s, samples, sound, "the strictified formula")?;
    let info_expr = info_tokens(info, &rt)?;

    let len = lit_us(info.drones.len() * samples * 3);
    let vals_len = lit_us(phi.sched.total.max(phi_s.sched.total));
    let adj_len = lit_us(phi_s.sched.total);
    let uses_vel = info.uses_velocity;
    let (root_phi, root_s) = (phi.root_index(), phi_s.root_index());
    let fwd_phi = phi.forward()?;
    let fwd_s = phi_s.forward()?;
    let back_s = phi_s.backward()?;
    let chains = phi.has_chain() || phi_s.has_chain();
    let longest = lit_us(phi.sched.longest.max(phi_s.sched.longest) + 1);

    let (sc_field, sc_init, sc_param, sc_arg) = if chains {
        (
            quote!(sc: kernels::ChainScratch,),
            quote!(sc: kernels::ChainScratch::new(#longest),),
            quote!(sc: &mut kernels::ChainScratch),
            quote!(&mut self.sc),
        )
    } else {
        (
            TokenStream::new(),
            TokenStream::new(),
            quote!(_sc: &mut ()),
            quote!(&mut ()),
        )
    };
    let vel_check = if uses_vel {
        quote! {
            assert_eq!(s.vel.len(), LEN, "stlc: the velocity slice has the wrong length");
        }
    } else {
        TokenStream::new()
    };
    let gvel_check = if uses_vel {
        quote! {
            assert_eq!(grad.vel.len(), LEN, "stlc: the velocity gradient has the wrong length");
        }
    } else {
        TokenStream::new()
    };
    let doc = format!(
        " The generated specification of mission `{}`: {} drone{}, {} samples per drone at dt' = {} s, \
         φ with {} nodes, φ_s with {} nodes, {} smoothing, final k = {}.",
        info.name,
        info.drones.len(),
        if info.drones.len() == 1 { "" } else { "s" },
        samples,
        info.grid.sample_period(),
        c.phi.len(),
        c.phi_s.len(),
        if sound { "sound (SMIN/LME)" } else { "paper (LSE)" },
        info.smoothing.k
    );
    let ty_doc = format!(
        " Mission `{}`; implements `Specification`. Create once, evaluate many times.",
        info.name
    );
    let interface = Literal::u32_unsuffixed(stlc_runtime::mission::GENERATED_CODE_VERSION);
    let mismatch = format!(
        "this module was generated by stlc {} for stlc-runtime interface version {}, but the \
         stlc-runtime it is built with has a different version: build with the stlc-runtime of \
         the same release as the stlc that generated it, or regenerate",
        env!("CARGO_PKG_VERSION"),
        stlc_runtime::mission::GENERATED_CODE_VERSION
    );
    Ok(quote! {
        #[doc = #doc]
        // Literals are ln(m) constants and coordinates computed by the compiler; some happen to
        // equal well-known constants (ln 2). Loops index several buffers at constant offsets.
        #[allow(clippy::approx_constant, clippy::needless_range_loop, clippy::excessive_precision, clippy::unreadable_literal)]
        pub mod #module {
            use #rt::kernels;
            use #rt::spec::{SampleGradient, Samples, Specification};

            // Generated for one runtime interface; another fails here, by name, at compile time.
            const _: () = ::core::assert!(#rt::mission::GENERATED_CODE_VERSION == #interface, #mismatch);

            /// Values per position (and velocity) slice: drones × samples × 3.
            const LEN: usize = #len;

            #[doc = #ty_doc]
            #[derive(Clone, Debug)]
            pub struct #ty {
                info: #rt::mission::MissionInfo,
                vals: ::std::vec::Vec<f64>,
                adj: ::std::vec::Vec<f64>,
                #sc_field
            }

            impl #ty {
                /// Allocates the evaluation buffers (once).
                pub fn new() -> #ty {
                    #ty {
                        info: #info_expr,
                        vals: ::std::vec![0.0; #vals_len],
                        adj: ::std::vec![0.0; #adj_len],
                        #sc_init
                    }
                }
            }

            impl ::core::default::Default for #ty {
                fn default() -> #ty { #ty::new() }
            }

            impl Specification for #ty {
                fn info(&self) -> &#rt::mission::MissionInfo { &self.info }
                fn robustness(&mut self, s: Samples<'_>) -> f64 {
                    check(&s);
                    phi(&kernels::Exact, &mut self.vals, s.pos, s.vel, #sc_arg);
                    self.vals[#root_phi]
                }
                fn strict_robustness(&mut self, s: Samples<'_>) -> f64 {
                    check(&s);
                    phi_s(&kernels::Exact, &mut self.vals, s.pos, s.vel, #sc_arg);
                    self.vals[#root_s]
                }
                fn smooth_robustness(&mut self, s: Samples<'_>, k: f64) -> f64 {
                    check(&s);
                    check_k(k);
                    phi_s(&kernels::Smooth { k }, &mut self.vals, s.pos, s.vel, #sc_arg);
                    self.vals[#root_s]
                }
                fn smooth_gradient(&mut self, s: Samples<'_>, k: f64, grad: SampleGradient<'_>) -> f64 {
                    check(&s);
                    check_k(k);
                    assert_eq!(grad.pos.len(), LEN, "stlc: the position gradient has the wrong length");
                    #gvel_check
                    phi_s(&kernels::Smooth { k }, &mut self.vals, s.pos, s.vel, #sc_arg);
                    grad.pos.fill(0.0);
                    grad.vel.fill(0.0);
                    self.adj.fill(0.0);
                    self.adj[#root_s] = 1.0;
                    phi_s_back(k, &self.vals, &mut self.adj, s.pos, s.vel, grad.pos, grad.vel, #sc_arg);
                    self.vals[#root_s]
                }
            }

            /// The trait allows panics on wrongly sized slices; callers check the layout once.
            fn check(s: &Samples<'_>) {
                assert_eq!(s.pos.len(), LEN, "stlc: the position slice has the wrong length");
                #vel_check
            }

            fn check_k(k: f64) {
                assert!(k.is_finite() && k > 0.0, "stlc: the smoothing sharpness must be positive and finite, got {k}");
            }

            /// Exact robustness of φ: every node at the times its parents need.
            fn phi<O: kernels::Semantics>(o: &O, v: &mut [f64], pos: &[f64], vel: &[f64], #sc_param) {
                let _ = (o, &vel);
                #fwd_phi
            }

            /// φ_s, exact or smooth.
            fn phi_s<O: kernels::Semantics>(o: &O, v: &mut [f64], pos: &[f64], vel: &[f64], #sc_param) {
                let _ = (o, &vel);
                #fwd_s
            }

            /// Reverse sweep of smooth φ_s: softmax-weighted adjoints, then the samples.
            #[allow(clippy::too_many_arguments)]
            fn phi_s_back(k: f64, v: &[f64], adj: &mut [f64], pos: &[f64], vel: &[f64], gpos: &mut [f64], gvel: &mut [f64], #sc_param) {
                let _ = (k, v, &pos, &vel, &gpos, &gvel);
                #back_s
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literals_refuse_non_finite_and_negate_explicitly() {
        assert!(matches!(lit(f64::INFINITY, "x"), Err(CodegenError::NonFinite { .. })));
        assert!(matches!(lit(f64::NAN, "x"), Err(CodegenError::NonFinite { .. })));
        assert_eq!(lit(-1.5, "x").unwrap().to_string(), "(- 1.5f64)");
        assert_eq!(lit(0.05, "x").unwrap().to_string(), "0.05f64");
    }

    #[test]
    fn identifiers_are_sanitised() {
        assert_eq!(sanitize_ident("reach-avoid"), "reach_avoid");
        assert_eq!(sanitize_ident("3d"), "_3d");
        assert_eq!(sanitize_ident("loop"), "loop_");
        // `_` alone is not an identifier.
        assert_eq!(sanitize_ident(""), "__");
    }
}
