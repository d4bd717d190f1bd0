//! Reverse mode's Biot–Savart sums: one tape record per sum, values by the `f64`
//! kernels, and the hand-derived adjoint of every segment–point pair.
//!
//! With the terms of [`add_induced_tangent`] (`c = r1 × r2`, `f = g h`, `g1 = g∇_r1 h`,
//! `g2 = g∇_r2 h`, `g = Γ/(4π)`), a pair's velocity changes by
//! `du = (dΓ h/(4π)) c − (g1·dA) c − (g2·dB) c + f r2 × dA − f r1 × dB + (point motion)`,
//! and the point's own motion is the opposite of the two ends' together (the
//! velocity depends on `P − A` and `P − B`). So for an adjoint `ū` of the velocity,
//! with `cu = c·ū`:
//!
//! ```text
//! Γ̄ += h cu / (4π)
//! Ā += −g1 cu + f ū × r2
//! B̄ += −g2 cu − f ū × r1
//! P̄ −= (the two terms above)
//! ```
//!
//! for each of the functions swept back together.

#[cfg(test)]
use super::tangent::pair_terms;
use super::*;
use crate::core::sensitivity::reverse::{Adjoint, FUNCTIONS, Node, Rev, with_tape};

/// Reverse mode's sums: the `f64` kernels for the values, one record for the adjoint.
impl Induce for Rev {
    const TREE_IN_AUTO: bool = false;
    fn add_induced_sets(sets: &[&Segments<Self>], pts: &Points<Self>, core2: Self, out: &mut Velocities<Self>) {
        // The core radius is a constant of the case, never a design variable.
        debug_assert!(core2.is_constant(), "the vortex core carries a derivative");
        add_induced_reverse(sets, pts, core2.value(), out);
    }
}

/// The values of a set of reverse-mode segments (the same ends and images).
fn values(s: &Segments<Rev>) -> Segments<f64> {
    let v = |x: &[Rev]| x.iter().map(|x| x.value()).collect();
    Segments {
        ax: v(&s.ax),
        ay: v(&s.ay),
        az: v(&s.az),
        bx: v(&s.bx),
        by: v(&s.by),
        bz: v(&s.bz),
        gamma: v(&s.gamma),
        ends: s.ends.clone(),
        image: s.image.clone(),
        vertices: s.vertices,
        loose: s.loose,
    }
}

/// [`add_induced_sets`] for reverse mode: the `f64` sum (the same bits as the `f64`
/// run's) and a record of its inputs for the backward sweep.
pub fn add_induced_reverse(sets: &[&Segments<Rev>], pts: &Points<Rev>, core2: f64, out: &mut Velocities<Rev>) {
    let n = pts.len();
    debug_assert_eq!(out.u.len(), n);
    let count: usize = sets.iter().map(|s| s.len()).sum();
    if n == 0 || count == 0 {
        return;
    }
    let vsets: Vec<Segments<f64>> = sets.iter().map(|s| values(s)).collect();
    let refs: Vec<&Segments<f64>> = vsets.iter().collect();
    let v = |x: &[Rev]| x.iter().map(|x| x.value()).collect();
    let vpts = Points { x: v(&pts.x), y: v(&pts.y), z: v(&pts.z) };
    let mut vout = Velocities { u: v(&out.u), v: v(&out.v), w: v(&out.w) };
    <f64 as Induce>::add_induced_sets(&refs, &vpts, core2, &mut vout);
    with_tape(|t| {
        let mut segs = Vec::with_capacity(count);
        for s in sets {
            for k in 0..s.len() {
                let mut ids = [0; 7];
                for (id, x) in ids.iter_mut().zip([s.ax[k], s.ay[k], s.az[k], s.bx[k], s.by[k], s.bz[k], s.gamma[k]]) {
                    *id = t.var(x);
                }
                segs.push(ids);
            }
        }
        let points = (0..n).map(|i| [t.var(pts.x[i]), t.var(pts.y[i]), t.var(pts.z[i])]).collect();
        let values = (0..n).flat_map(|i| [vout.u[i], vout.v[i], vout.w[i]]);
        match t.node(Box::new(Sum { segs, points, core2 }), values) {
            Some(first) => {
                for i in 0..n {
                    let o = first + 3 * i as u32;
                    out.u[i] = t.add_to(out.u[i], o, vout.u[i]);
                    out.v[i] = t.add_to(out.v[i], o + 1, vout.v[i]);
                    out.w[i] = t.add_to(out.w[i], o + 2, vout.w[i]);
                }
            }
            // The tape is full: the run goes on in values, its gradient is refused.
            None => {
                for i in 0..n {
                    out.u[i] = Rev::constant(vout.u[i]);
                    out.v[i] = Rev::constant(vout.v[i]);
                    out.w[i] = Rev::constant(vout.w[i]);
                }
            }
        }
    });
}

/// One sum's record: each segment's seven variables (`A`, `B`, `Γ`), each point's
/// three, the core (radius², m²). Its outputs are the points' velocities, three a
/// point.
struct Sum {
    segs: Vec<[u32; 7]>,
    points: Vec<[u32; 3]>,
    core2: f64,
}

impl Node for Sum {
    fn backward(&self, first: u32, values: &[f64], adj: &mut [Adjoint]) {
        let n = self.points.len();
        let ubar: Vec<[Adjoint; 3]> = (0..n)
            .map(|i| {
                let o = first as usize + 3 * i;
                [adj[o], adj[o + 1], adj[o + 2]]
            })
            .collect();
        if ubar.iter().all(|u| u.iter().all(|a| a.iter().all(|x| *x == 0.0))) {
            return;
        }
        let segs: Vec<[f64; 7]> = self.segs.iter().map(|ids| ids.map(|i| values[i as usize])).collect();
        let points: Vec<[f64; 3]> = self.points.iter().map(|ids| ids.map(|i| values[i as usize])).collect();
        let (seg_adj, point_adj) = sum_adjoint(&segs, &points, &ubar, self.core2);
        for (ids, a) in self.segs.iter().zip(&seg_adj) {
            for (&i, x) in ids.iter().zip(a) {
                for k in 0..FUNCTIONS {
                    adj[i as usize][k] += x[k];
                }
            }
        }
        for (ids, a) in self.points.iter().zip(&point_adj) {
            for (&i, x) in ids.iter().zip(a) {
                for k in 0..FUNCTIONS {
                    adj[i as usize][k] += x[k];
                }
            }
        }
    }
}

/// The most chunks of points a backward sum is split into (a number fixed by the
/// points alone, so that the sums' order, and so their bits, do not depend on the
/// number of threads); each chunk keeps its own segment adjoints.
const CHUNKS: usize = 8;
/// Fewest points a chunk.
const CHUNK_POINTS: usize = 16;
/// Blocks of [`LANES`] segments a tile: a tile's inputs and adjoints (32 numbers a
/// segment, 256 B) stay in the core's cache while every point of a chunk runs over
/// them.
const TILE: usize = 16;
/// Segments a block: the widest vector's lanes (AVX-512's 8); a narrower vector takes
/// a block in several. A padding segment has `Γ = 0` and gives zero adjoints.
const LANES: usize = 8;
/// Inputs a segment: `A`, `B`, `r0 = B − A`, the core term `δ²|r0|²`, `Γ/(4π)`.
const INPUTS: usize = 11;
/// Adjoints a segment: `A`, `B`, `Γ` for each function.
const OUTPUTS: usize = 7 * FUNCTIONS;

/// A block's inputs, input by input, [`LANES`] each.
type InBlock = [f64; INPUTS * LANES];
/// A block's adjoints, `7 k + c` (A's x, y, z, B's, Γ of function k), [`LANES`] each.
type OutBlock = [f64; OUTPUTS * LANES];

/// A sum's segments in blocks for the vector kernel.
fn blocks(segs: &[[f64; 7]], core2: f64) -> Vec<InBlock> {
    segs.chunks(LANES)
        .map(|chunk| {
            let mut b = [0.0; INPUTS * LANES];
            for (l, s) in chunk.iter().enumerate() {
                let r0 = [s[3] - s[0], s[4] - s[1], s[5] - s[2]];
                let core = core2 * (r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]);
                let inputs = [s[0], s[1], s[2], s[3], s[4], s[5], r0[0], r0[1], r0[2], core, s[6] * FOUR_PI_INV];
                for (f, x) in inputs.into_iter().enumerate() {
                    b[f * LANES + l] = x;
                }
            }
            b
        })
        .collect()
}

/// The adjoints of every segment's `A`, `B`, `Γ` and every point of one sum, from
/// the velocities' adjoints `ubar` (formulas in the module's documentation).
#[allow(clippy::type_complexity)]
fn sum_adjoint(
    segs: &[[f64; 7]],
    points: &[[f64; 3]],
    ubar: &[[Adjoint; 3]],
    core2: f64,
) -> (Vec<[Adjoint; 7]>, Vec<[Adjoint; 3]>) {
    let input = blocks(segs, core2);
    let zero = [0.0; FUNCTIONS];
    let mut point_adj = vec![[zero; 3]; points.len()];
    let chunk = points.len().div_ceil(CHUNKS).max(CHUNK_POINTS);
    let partial: Vec<Vec<OutBlock>> = point_adj
        .par_chunks_mut(chunk)
        .zip(points.par_chunks(chunk).zip(ubar.par_chunks(chunk)))
        .map(|(pa, (pts, ub))| {
            let mut out = vec![[0.0; OUTPUTS * LANES]; input.len()];
            chunk_kernel(&input, 2.0 * core2, pts, ub, &mut out, pa);
            out
        })
        .collect();
    let mut seg_adj = vec![[zero; 7]; segs.len()];
    for out in &partial {
        for (j, t) in seg_adj.iter_mut().enumerate() {
            let (b, l) = (&out[j / LANES], j % LANES);
            for (c, tc) in t.iter_mut().enumerate() {
                for (k, x) in tc.iter_mut().enumerate() {
                    *x += b[(7 * k + c) * LANES + l];
                }
            }
        }
    }
    (seg_adj, point_adj)
}

/// One chunk of points against every segment, in the widest vectors the machine has.
fn chunk_kernel(
    input: &[InBlock],
    two_core: f64,
    pts: &[[f64; 3]],
    ubar: &[[Adjoint; 3]],
    output: &mut [OutBlock],
    point_adj: &mut [[Adjoint; 3]],
) {
    struct Work<'a> {
        input: &'a [InBlock],
        two_core: f64,
        pts: &'a [[f64; 3]],
        ubar: &'a [[Adjoint; 3]],
        output: &'a mut [OutBlock],
        point_adj: &'a mut [[Adjoint; 3]],
    }
    impl pulp::WithSimd for Work<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) {
            chunk_lanes(simd, self.input, self.two_core, self.pts, self.ubar, self.output, self.point_adj);
        }
    }
    arch().dispatch(Work { input, two_core, pts, ubar, output, point_adj });
}

/// [`chunk_kernel`] in `simd`'s vectors: lanes are segments, one point at a time,
/// tile by tile of [`TILE`] blocks.
#[inline(always)]
fn chunk_lanes<S: pulp::Simd>(
    simd: S,
    input: &[InBlock],
    two_core: f64,
    pts: &[[f64; 3]],
    ubar: &[[Adjoint; 3]],
    output: &mut [OutBlock],
    point_adj: &mut [[Adjoint; 3]],
) {
    let sp = |x: f64| simd.splat_f64s(x);
    let (zero, one, tiny) = (sp(0.0), sp(1.0), sp(TINY));
    let two = sp(2.0);
    let tc = sp(two_core);
    let k4 = sp(FOUR_PI_INV);
    let (add, sub, mul) = (|x, y| simd.add_f64s(x, y), |x, y| simd.sub_f64s(x, y), |x, y| simd.mul_f64s(x, y));
    let fma = |x, y, z| simd.mul_add_f64s(x, y, z);
    let neg = |x| simd.neg_f64s(x);
    // Vectors a block's input or adjoint takes.
    let per = S::as_simd_f64s(&[0.0; LANES]).0.len();
    for (tile_in, tile_out) in input.chunks(TILE).zip(output.chunks_mut(TILE)) {
        for ((p, ub), pa) in pts.iter().zip(ubar).zip(point_adj.iter_mut()) {
            let (px, py, pz) = (sp(p[0]), sp(p[1]), sp(p[2]));
            // (`std::array::from_fn` would call its closure out of line, without the
            // instruction set: every vector operation a function call.)
            let mut u = [[zero; 3]; FUNCTIONS];
            for (k, u) in u.iter_mut().enumerate() {
                *u = [sp(ub[0][k]), sp(ub[1][k]), sp(ub[2][k])];
            }
            let mut acc = [[zero; 3]; FUNCTIONS];
            for (bin, bout) in tile_in.iter().zip(tile_out.iter_mut()) {
                let x = S::as_simd_f64s(bin).0;
                let y = S::as_mut_simd_f64s(bout).0;
                for v in 0..per {
                    let at = |f: usize| x[f * per + v];
                    let r1 = [sub(px, at(0)), sub(py, at(1)), sub(pz, at(2))];
                    let r2 = [sub(px, at(3)), sub(py, at(4)), sub(pz, at(5))];
                    let r0 = [at(6), at(7), at(8)];
                    let (core, gs) = (at(9), at(10));
                    let dot = |x: &[S::f64s; 3], y: &[S::f64s; 3]| {
                        add(add(mul(x[0], y[0]), mul(x[1], y[1])), mul(x[2], y[2]))
                    };
                    let (sq1, sq2) = (dot(&r1, &r1), dot(&r2, &r2));
                    let (has1, has2) = (simd.greater_than_f64s(sq1, zero), simd.greater_than_f64s(sq2, zero));
                    let r1n = simd.select_f64s(has1, simd.sqrt_f64s(sq1), zero);
                    let r2n = simd.select_f64s(has2, simd.sqrt_f64s(sq2), zero);
                    let pp = mul(r1n, r2n);
                    let ss = dot(&r1, &r2);
                    let den = fma(pp, add(pp, ss), core);
                    let ok = simd.greater_than_f64s(den, tiny);
                    let l1 = simd.select_f64s(has1, r1n, one);
                    let l2 = simd.select_f64s(has2, r2n, one);
                    let dd = simd.select_f64s(ok, den, one);
                    let l12 = mul(l1, l2);
                    let rec = simd.div_f64s(one, mul(l12, dd));
                    let inv = simd.select_f64s(ok, mul(l12, rec), zero);
                    let ddr = mul(dd, rec);
                    let i1 = simd.select_f64s(has1, mul(l2, ddr), zero);
                    let i2 = simd.select_f64s(has2, mul(l1, ddr), zero);
                    let h = mul(add(r1n, r2n), inv);
                    let q = fma(two, pp, ss);
                    let (a1, a2) = (mul(mul(i1, q), r2n), mul(mul(i2, q), r1n));
                    let gi = mul(gs, inv);
                    let nh = neg(h);
                    // −g ∇_r1 h and −g ∇_r2 h (`pair_terms`' g1, g2, negated).
                    let ngi = neg(gi);
                    let e1 =
                        |d: usize| mul(ngi, fma(nh, fma(tc, r0[d], fma(r1[d], a1, mul(r2[d], pp))), mul(r1[d], i1)));
                    let e2 = |d: usize| {
                        mul(ngi, fma(nh, sub(fma(r2[d], a2, mul(r1[d], pp)), mul(tc, r0[d])), mul(r2[d], i2)))
                    };
                    let (n1, n2) = ([e1(0), e1(1), e1(2)], [e2(0), e2(1), e2(2)]);
                    let c = [
                        sub(mul(r1[1], r2[2]), mul(r1[2], r2[1])),
                        sub(mul(r1[2], r2[0]), mul(r1[0], r2[2])),
                        sub(mul(r1[0], r2[1]), mul(r1[1], r2[0])),
                    ];
                    let f = mul(gs, h);
                    let (fr1, fr2) =
                        ([mul(f, r1[0]), mul(f, r1[1]), mul(f, r1[2])], [mul(f, r2[0]), mul(f, r2[1]), mul(f, r2[2])]);
                    let hk = mul(h, k4);
                    for (k, u) in u.iter().enumerate() {
                        let cu = fma(c[2], u[2], fma(c[1], u[1], mul(c[0], u[0])));
                        // ū × f r2 and f r1 × ū.
                        let x2 = [
                            sub(mul(u[1], fr2[2]), mul(u[2], fr2[1])),
                            sub(mul(u[2], fr2[0]), mul(u[0], fr2[2])),
                            sub(mul(u[0], fr2[1]), mul(u[1], fr2[0])),
                        ];
                        let x1 = [
                            sub(mul(fr1[1], u[2]), mul(fr1[2], u[1])),
                            sub(mul(fr1[2], u[0]), mul(fr1[0], u[2])),
                            sub(mul(fr1[0], u[1]), mul(fr1[1], u[0])),
                        ];
                        for d in 0..3 {
                            let da = fma(n1[d], cu, x2[d]);
                            let db = fma(n2[d], cu, x1[d]);
                            let (ia, ib) = ((7 * k + d) * per + v, (7 * k + 3 + d) * per + v);
                            y[ia] = add(y[ia], da);
                            y[ib] = add(y[ib], db);
                            acc[k][d] = sub(acc[k][d], add(da, db));
                        }
                        let ig = (7 * k + 6) * per + v;
                        y[ig] = fma(hk, cu, y[ig]);
                    }
                }
            }
            for (k, a) in acc.iter().enumerate() {
                for d in 0..3 {
                    pa[d][k] += simd.reduce_sum_f64s(a[d]);
                }
            }
        }
    }
}

/// The backward kernel's formulas pair by pair, in scalars (the vector kernel's
/// reference in the tests).
#[cfg(test)]
fn chunk_reference(
    segs: &[[f64; 7]],
    pts: &[[f64; 3]],
    ubar: &[[Adjoint; 3]],
    core2: f64,
) -> (Vec<[Adjoint; 7]>, Vec<[Adjoint; 3]>) {
    let zero = [0.0; FUNCTIONS];
    let (mut seg_adj, mut point_adj) = (vec![[zero; 7]; segs.len()], vec![[zero; 3]; pts.len()]);
    let two_core = 2.0 * core2;
    for ((p, ub), pa) in pts.iter().zip(ubar).zip(point_adj.iter_mut()) {
        for (s, sa) in segs.iter().zip(seg_adj.iter_mut()) {
            let (a, b) = ([s[0], s[1], s[2]], [s[3], s[4], s[5]]);
            let g = s[6] * FOUR_PI_INV;
            let r0 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let core = core2 * (r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]);
            let (_, t) = pair_terms(*p, a, b, r0, core, two_core, g);
            let hk = t.h * FOUR_PI_INV;
            for k in 0..FUNCTIONS {
                let u = [ub[0][k], ub[1][k], ub[2][k]];
                let cu = t.c[0] * u[0] + t.c[1] * u[1] + t.c[2] * u[2];
                let ur2 =
                    [u[1] * t.r2[2] - u[2] * t.r2[1], u[2] * t.r2[0] - u[0] * t.r2[2], u[0] * t.r2[1] - u[1] * t.r2[0]];
                let ur1 =
                    [u[1] * t.r1[2] - u[2] * t.r1[1], u[2] * t.r1[0] - u[0] * t.r1[2], u[0] * t.r1[1] - u[1] * t.r1[0]];
                for d in 0..3 {
                    let da = t.f * ur2[d] - t.g1[d] * cu;
                    let db = -(t.f * ur1[d]) - t.g2[d] * cu;
                    sa[d][k] += da;
                    sa[3 + d][k] += db;
                    pa[d][k] -= da + db;
                }
                sa[6][k] += hk * cu;
            }
        }
    }
    (seg_adj, point_adj)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vector kernel against the scalar formulas, and both against central
    /// differences of the value kernel: segments of a small lattice and a loose one,
    /// with a core, points near and far and one on a segment's end.
    #[test]
    fn backward_pairs_match_differences_of_the_velocity() {
        let core2 = 0.01;
        let mut segs = Vec::new();
        for i in 0..13 {
            let x = i as f64 * 0.37;
            segs.push([x, 0.1 * x, -0.2, x + 0.3, 0.5, 0.1 * i as f64, 0.7 - 0.1 * x]);
        }
        let mut pts: Vec<[f64; 3]> = (0..21).map(|i| [0.2 * i as f64 - 1.0, 0.3, 0.05 * i as f64]).collect();
        pts.push([segs[4][0], segs[4][1], segs[4][2]]);
        let ubar: Vec<[Adjoint; 3]> = (0..pts.len())
            .map(|i| {
                let x = i as f64;
                [[1.0, 0.3 * x, -0.2], [0.5, -x, 0.1], [0.25 * x, 0.7, 1.5]]
            })
            .collect();
        let (sa, pa) = sum_adjoint(&segs, &pts, &ubar, core2);
        let (sr, pr) = chunk_reference(&segs, &pts, &ubar, core2);
        let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-12 * scale.max(1.0);
        for (a, b) in sa
            .iter()
            .zip(&sr)
            .flat_map(|(a, b)| a.iter().zip(b))
            .chain(pa.iter().zip(&pr).flat_map(|(a, b)| a.iter().zip(b)))
        {
            for k in 0..FUNCTIONS {
                assert!(close(a[k], b[k], b[k].abs()), "{} vs {}", a[k], b[k]);
            }
        }
        // L = Σ_i ū_i · u_i (function 0): its derivative along a segment's coordinate.
        let objective = |segs: &[[f64; 7]], pts: &[[f64; 3]]| {
            let mut l = 0.0;
            for (p, ub) in pts.iter().zip(&ubar) {
                for s in segs {
                    let v = segment_velocity(
                        Vec3::new(p[0], p[1], p[2]),
                        Vec3::new(s[0], s[1], s[2]),
                        Vec3::new(s[3], s[4], s[5]),
                        s[6],
                        core2,
                    );
                    l += ub[0][0] * v.x + ub[1][0] * v.y + ub[2][0] * v.z;
                }
            }
            l
        };
        // Central differences at h = 1e-6 agree to 1e-6 relative (their h² error here).
        let h = 1e-6;
        let check = |moved: &dyn Fn(f64) -> f64, analytic: f64, what: &str| {
            let fd = (moved(h) - moved(-h)) / (2.0 * h);
            assert!((fd - analytic).abs() < 1e-6 * fd.abs().max(1.0), "{what}: {fd} vs {analytic}");
        };
        for (j, c) in [(0, 0), (3, 4), (7, 6), (12, 2)] {
            let moved = |d: f64| {
                let mut s = segs.clone();
                s[j][c] += d;
                objective(&s, &pts)
            };
            check(&moved, sa[j][c][0], &format!("segment {j} input {c}"));
        }
        for i in [0, 10, 20] {
            for d in 0..3 {
                let moved = |x: f64| {
                    let mut p = pts.clone();
                    p[i][d] += x;
                    objective(&segs, &p)
                };
                check(&moved, pa[i][d][0], &format!("point {i} axis {d}"));
            }
        }
    }
}
