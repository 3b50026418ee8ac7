//! Runs of structurally identical temporal-over-distance nodes, emitted as one loop over a
//! constant table instead of one loop per node.
//!
//! A *pair* is an `always`/`eventually` node `id + 1` whose child is the predicate `id`, a
//! distance between two drones referenced only by that parent. Consecutive pairs (in IR order)
//! with the same operator, window, evaluation times and predicate sign form a run; they differ
//! only in the drones' sample offsets, the predicate constant and the buffer bases, which go
//! into a table `(a, b, c, p, dst)`. The members are independent of each other, so the whole run
//! is evaluated where its first member would be (forward) and its last member (reverse). Every
//! value and adjoint is computed by the same expression, in the same order, as the per-node
//! code would compute it.

use super::{CodegenError, Gen, NORM_GUARD, lit, lit_us};
use crate::ir::{NodeKind, NormTarget, PredFn, Window};
use proc_macro2::TokenStream;
use quote::quote;

/// A run of at least [`MIN_RUN`] pairs `start, start + 1, …, start + 2 len - 1`.
#[derive(Clone, Debug)]
pub(super) struct Run {
    pub start: usize,
    pub len: usize,
}

/// Shorter runs keep the per-node code.
const MIN_RUN: usize = 2;

/// Everything that must agree between the members of a run.
#[derive(PartialEq)]
struct Key {
    always: bool,
    window: (usize, usize, Option<usize>),
    range: (usize, usize),
    pred_range: (usize, usize),
    negative: bool,
}

/// The pair's table entry: drone offsets, predicate constant.
struct Entry {
    a: usize,
    b: usize,
    c: f64,
}

impl Gen<'_> {
    fn pair(&self, id: usize, refs: &[usize]) -> Option<(Key, Entry)> {
        let node = self.ir.nodes.get(id + 1)?;
        let (always, w, c) = match &node.kind {
            NodeKind::Always(w, c) => (true, w, *c),
            NodeKind::Eventually(w, c) => (false, w, *c),
            _ => return None,
        };
        if c != id || refs[id] != 1 || self.fr.fused[id] {
            return None;
        }
        let NodeKind::Pred(p) = &self.ir.node(id).kind else {
            return None;
        };
        let PredFn::Norm {
            drone,
            target: NormTarget::Drone(e),
            sign,
            offset,
        } = &p.func
        else {
            return None;
        };
        let (range, pred_range) = (self.fr.range[id + 1]?, self.fr.range[id]?);
        let n = self.samples * 3;
        Some((
            Key {
                always,
                window: (w.lo, w.hi, w.clip),
                range,
                pred_range,
                negative: *sign < 0.0,
            },
            Entry {
                a: drone * n,
                b: e * n,
                c: offset - p.margin,
            },
        ))
    }

    /// The runs, in IR order.
    pub(super) fn find_runs(&self) -> Vec<Run> {
        let n = self.ir.len();
        let mut refs = vec![0usize; n];
        for node in &self.ir.nodes {
            for &c in node.children() {
                refs[c] += 1;
            }
        }
        let mut runs = Vec::new();
        let mut id = 0;
        while id < n {
            let Some((key, _)) = self.pair(id, &refs) else {
                id += 1;
                continue;
            };
            let mut len = 1;
            while let Some((k, _)) = self.pair(id + 2 * len, &refs) {
                if k != key {
                    break;
                }
                len += 1;
            }
            if len >= MIN_RUN {
                runs.push(Run { start: id, len });
                id += 2 * len;
            } else {
                id += 1;
            }
        }
        runs
    }

    fn run_table(&self, r: &Run) -> Result<(Key, TokenStream), CodegenError> {
        let refs = {
            let mut refs = vec![0usize; self.ir.len()];
            for node in &self.ir.nodes {
                for &c in node.children() {
                    refs[c] += 1;
                }
            }
            refs
        };
        let mut rows = Vec::new();
        let mut key = None;
        for i in 0..r.len {
            let id = r.start + 2 * i;
            let (k, e) = self.pair(id, &refs).expect("a run member is a pair");
            let (a, b) = (lit_us(e.a), lit_us(e.b));
            let c = lit(e.c, "a predicate offset")?;
            let (p, dst) = (lit_us(self.fr.base[id]), lit_us(self.fr.base[id + 1]));
            rows.push(quote!((#a, #b, #c, #p, #dst)));
            key.get_or_insert(k);
        }
        let n = lit_us(r.len);
        let key = key.expect("a run is not empty");
        Ok((
            key,
            quote!(const RUN: [(usize, usize, f64, usize, usize); #n] = [#(#rows),*];),
        ))
    }

    /// `base + time + plus - lo` without identity operations.
    fn run_index(base: TokenStream, time: TokenStream, plus: TokenStream, lo: usize) -> TokenStream {
        let mut e = quote!(#base + #time);
        if !plus.is_empty() {
            e = quote!(#e + #plus);
        }
        if lo > 0 {
            let lo = lit_us(lo);
            e = quote!(#e - #lo);
        }
        e
    }

    fn run_norm(&self) -> TokenStream {
        quote! {
            let d0: f64 = pos[3 * t + a] - pos[3 * t + b];
            let d1: f64 = pos[3 * t + a + 1] - pos[3 * t + b + 1];
            let d2: f64 = pos[3 * t + a + 2] - pos[3 * t + b + 2];
            let n = (d0 * d0 + d1 * d1 + d2 * d2).sqrt();
        }
    }

    fn times(lo: usize, hi: usize, body: TokenStream) -> TokenStream {
        if lo == hi {
            let lo = lit_us(lo);
            quote! { { let t: usize = #lo; #body } }
        } else {
            // A half-open range: `..=` keeps an exhausted flag that costs every iteration.
            let (lo, end) = (lit_us(lo), lit_us(hi + 1));
            quote! { for t in #lo..#end { #body } }
        }
    }

    /// The members' (shared) window.
    fn window_of(&self, r: &Run) -> Window {
        *self.ir.nodes[r.start + 1].window().expect("a run member is temporal")
    }

    /// The forward code of run `r`.
    pub(super) fn run_forward(&self, r: &Run) -> Result<TokenStream, CodegenError> {
        let (key, table) = self.run_table(r)?;
        let (plo, phi) = key.pred_range;
        let (alo, ahi) = key.range;
        let norm = self.run_norm();
        let val = if key.negative { quote!(-n + c) } else { quote!(n + c) };
        let _ = norm;
        // The positions of both drones at the predicate's times, three coordinates a chunk.
        let from = |d: TokenStream| {
            let (s, e) = (lit_us(3 * plo), lit_us(3 * (phi + 1)));
            if plo == 0 {
                quote!(pos[#d..#d + #e])
            } else {
                quote!(pos[#d + #s..#d + #e])
            }
        };
        let (xa, xb) = (from(quote!(a)), from(quote!(b)));
        let len = lit_us(phi - plo + 1);
        let pred = quote! {
            for ((x, y), out) in #xa.chunks_exact(3).zip(#xb.chunks_exact(3)).zip(v[p..p + #len].iter_mut()) {
                let d0: f64 = x[0] - y[0];
                let d1: f64 = x[1] - y[1];
                let d2: f64 = x[2] - y[2];
                let n = (d0 * d0 + d1 * d1 + d2 * d2).sqrt();
                *out = #val;
            }
        };
        let w = self.window_of(r);
        let (slice, ln) = match w.clip {
            None => {
                let (lo, hi) = (lit_us(w.lo), lit_us(w.hi));
                let lo = if w.lo == 0 { TokenStream::new() } else { quote!(#lo) };
                let hi = if w.hi == 0 { TokenStream::new() } else { quote!(#hi) };
                let s = Self::run_index(quote!(p), quote!(t), lo, plo);
                let e = Self::run_index(quote!(p), quote!(t), hi, plo);
                (quote!(&v[#s..=#e]), self.ln_m(w.count())?)
            }
            Some(_) => {
                let (bounds, _) = self.window_bounds(&w);
                let s = Self::run_index(quote!(p), quote!(t), quote!(jlo), plo);
                let e = Self::run_index(quote!(p), quote!(t), quote!(jhi), plo);
                (quote!({ #bounds &v[#s..=#e] }), self.ln_m_dyn(quote!(jhi - jlo + 1)))
            }
        };
        let di = Self::run_index(quote!(dst), quote!(t), TokenStream::new(), alo);
        let fold = if key.always {
            quote!(v[#di] = o.min(#slice);)
        } else {
            quote!(v[#di] = o.lme(#slice, #ln);)
        };
        let temporal = Self::times(alo, ahi, fold);
        Ok(quote! {
            {
                #table
                for &(a, b, c, p, dst) in RUN.iter() {
                    #pred
                    #temporal
                }
            }
        })
    }

    /// The reverse code of run `r` (members in reverse IR order, as the per-node code).
    pub(super) fn run_backward(&self, r: &Run) -> Result<TokenStream, CodegenError> {
        let (key, table) = self.run_table(r)?;
        let (plo, phi) = key.pred_range;
        let (alo, ahi) = key.range;
        let w = self.window_of(r);
        let (bounds, clipped) = self.window_bounds(&w);
        let s = Self::run_index(quote!(p), quote!(t), quote!(jlo), plo);
        let e = Self::run_index(quote!(p), quote!(t), quote!(jhi), plo);
        let shift = if key.always || !self.sound {
            TokenStream::new()
        } else if clipped {
            let ln = self.ln_m_dyn(quote!(jhi - jlo + 1));
            quote!(let val = val + #ln / k;)
        } else {
            let ln = self.ln_m(w.count())?;
            quote!(let val = val + #ln / k;)
        };
        let wf = if key.always { quote!(wmin) } else { quote!(wmax) };
        let di = Self::run_index(quote!(dst), quote!(t), TokenStream::new(), alo);
        let temporal = Self::times(
            alo,
            ahi,
            quote! {
                let g = adj[#di];
                if g != 0.0 {
                    #bounds
                    let val = v[#di];
                    #shift
                    for i in #s..#e + 1 {
                        adj[i] += g * #wf(k, v[i], val);
                    }
                }
            },
        );
        let norm = self.run_norm();
        let gs = if key.negative { quote!(-g) } else { quote!(g) };
        let guard = lit(NORM_GUARD, "the norm guard")?;
        let pi = Self::run_index(quote!(p), quote!(t), TokenStream::new(), plo);
        let grad = quote! {
            #norm
            if n >= #guard {
                let ga = #gs * d0 / n;
                gpos[3 * t + a] += ga;
                gpos[3 * t + b] -= ga;
                let ga = #gs * d1 / n;
                gpos[3 * t + a + 1] += ga;
                gpos[3 * t + b + 1] -= ga;
                let ga = #gs * d2 / n;
                gpos[3 * t + a + 2] += ga;
                gpos[3 * t + b + 2] -= ga;
            }
        };
        if alo == ahi {
            // One evaluation time: the predicate's adjoint at each sample is exactly its weight
            // times g (0 + x = x), so it goes straight into the samples, with no buffer.
            let fused = Self::times(
                alo,
                ahi,
                quote! {
                    let g = adj[#di];
                    if g != 0.0 {
                        #bounds
                        let val = v[#di];
                        #shift
                        let t0 = t;
                        for t in t0 + jlo..t0 + jhi + 1 {
                            let g = g * #wf(k, v[#pi], val);
                            if g != 0.0 {
                                #grad
                            }
                        }
                    }
                },
            );
            return Ok(quote! {
                {
                    #table
                    for &(a, b, _c, p, dst) in RUN.iter().rev() {
                        #fused
                    }
                }
            });
        }
        let pred = Self::times(
            plo,
            phi,
            quote! {
                let g = adj[#pi];
                if g != 0.0 {
                    #grad
                }
            },
        );
        Ok(quote! {
            {
                #table
                for &(a, b, _c, p, dst) in RUN.iter().rev() {
                    #temporal
                    #pred
                }
            }
        })
    }
}
