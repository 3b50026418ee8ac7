//! Runs of the schedule ([`crate::passes::schedule::Run`]): structurally identical
//! temporal-over-distance pairs emitted as one loop over a constant table instead of one loop
//! per node.
//!
//! The members differ only in the drones' sample offsets, the predicate constant and the buffer
//! bases, which go into a table `(a, b, c, p, dst)`. They are independent of each other, so the
//! whole run is evaluated where its first member would be (forward) and its last member
//! (reverse). Every value and adjoint is computed by the same expression, in the same order, as
//! the per-node code would compute it.

use super::{CodegenError, Gen, lit, lit_us};
use crate::ir::{NodeKind, NormTarget, PredFn, Window};
use crate::passes::schedule::Run;
use proc_macro2::TokenStream;
use quote::quote;

/// What the run's members share, read off its first member.
struct Shared {
    always: bool,
    window: Window,
    range: (usize, usize),
    pred_range: (usize, usize),
    negative: bool,
}

impl Gen<'_> {
    fn shared(&self, r: &Run) -> Shared {
        let (always, window) = match &self.ir.node(r.start + 1).kind {
            NodeKind::Always(w, _) => (true, *w),
            NodeKind::Eventually(w, _) => (false, *w),
            _ => unreachable!("a run member is temporal"),
        };
        let negative = matches!(&self.ir.node(r.start).kind, NodeKind::Pred(p) if matches!(p.func, PredFn::Norm { sign, .. } if sign < 0.0));
        let range = |id: usize| self.sched.range[id].expect("run members are evaluated");
        Shared {
            always,
            window,
            range: range(r.start + 1),
            pred_range: range(r.start),
            negative,
        }
    }

    /// The table of the run's members: drone offsets, predicate constant, buffer bases.
    fn run_table(&self, r: &Run) -> Result<TokenStream, CodegenError> {
        let n = self.samples * 3;
        let mut rows = Vec::new();
        for id in r.predicates() {
            let NodeKind::Pred(p) = &self.ir.node(id).kind else {
                unreachable!("a run member's child is a predicate")
            };
            let PredFn::Norm {
                drone,
                target: NormTarget::Drone(e),
                offset,
                ..
            } = &p.func
            else {
                unreachable!("a run member's predicate is a drone–drone distance")
            };
            let (a, b) = (lit_us(drone * n), lit_us(e * n));
            let c = lit(offset - p.margin, "a predicate offset")?;
            let (p, dst) = (lit_us(self.sched.base[id]), lit_us(self.sched.base[id + 1]));
            rows.push(quote!((#a, #b, #c, #p, #dst)));
        }
        let n = lit_us(r.len);
        Ok(quote!(const RUN: [(usize, usize, f64, usize, usize); #n] = [#(#rows),*];))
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
            let n = kernels::norm([d0, d1, d2]);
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

    /// The forward code of run `r`.
    pub(super) fn run_forward(&self, r: &Run) -> Result<TokenStream, CodegenError> {
        let (key, table) = (self.shared(r), self.run_table(r)?);
        let (plo, phi) = key.pred_range;
        let (alo, ahi) = key.range;
        let val = if key.negative { quote!(-n + c) } else { quote!(n + c) };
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
                let n = kernels::norm([d0, d1, d2]);
                *out = #val;
            }
        };
        let w = key.window;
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
        let (key, table) = (self.shared(r), self.run_table(r)?);
        let (plo, phi) = key.pred_range;
        let (alo, ahi) = key.range;
        let w = key.window;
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
        let wf = if key.always {
            quote!(kernels::wmin)
        } else {
            quote!(kernels::wmax)
        };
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
        let pi = Self::run_index(quote!(p), quote!(t), TokenStream::new(), plo);
        let grad = quote! {
            #norm
            if let Some(ga) = kernels::norm_gradient([d0, d1, d2], n, #gs) {
                gpos[3 * t + a] += ga[0];
                gpos[3 * t + b] -= ga[0];
                gpos[3 * t + a + 1] += ga[1];
                gpos[3 * t + b + 1] -= ga[1];
                gpos[3 * t + a + 2] += ga[2];
                gpos[3 * t + b + 2] -= ga[2];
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
