//! Mixed-precision direct sums: every segment–point pair, its arithmetic in `f32`,
//! the sums carried in `f64`.
//!
//! For each block of [`VERTEX_BLOCK`] target points the points and the segment ends
//! are taken relative to the block's first point in `f64` and only then rounded to
//! `f32`, so the rounding is relative to the block's extent and the segments'
//! distances from it, not to the coordinates' size. The kernel is [`kernel_vertices`]'s formula (the same core
//! term, each end's distance computed once per point for a vertex group), with the
//! denominator's `|r1||r2| (|r1||r2| + r1·r2)` written as `|s|²/2`,
//! `s = |r2| r1 + |r1| r2`: equal in exact arithmetic, and beside a segment's middle
//! its cancellation is of order `L/h` (segment length over distance) where that of
//! `|r1||r2| + r1·r2` is of order `(L/h)²`, which `f32` would show. Each run of
//! [`END_RUN`] segments sums into `f32` accumulators that are then added to the `f64`
//! velocities, so the rounding of a long sum does not grow with the number of
//! segments. Twice the vector lanes of `f64` make it about 1.8 times as fast a pair;
//! the error is a few `f32` roundings a pair, relative (docs/performance.md, "Mixed
//! precision").
//!
//! Written in pulp's explicit vectors: for each vector of the block's points the
//! accumulators and the points stay in registers while a run's segments (their ends
//! and constants gathered into one array first) go past, so nothing but the
//! segments' data is loaded and nothing stored inside the loop. Fused multiply-adds
//! throughout, in every variant (pulp's generic code fuses in software), so the
//! variants give the same bits; the blocks start at multiples of [`VERTEX_BLOCK`]
//! whatever the split across threads (the tree's near field: its leaves, fixed by the
//! tree), so the thread count does not change them either.

use super::*;

const B: usize = VERTEX_BLOCK;

/// A thread's scratch for [`block`] (kept between sums, [`with_scratch`]): the
/// vertices of a group relative to the block's origin, each vertex's distance to each
/// point of the block, and a run's segments.
#[derive(Default)]
struct Scratch {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    norm: Vec<f32>,
    /// Per segment of the run: `A`, `B` (relative to the origin), `Γ/(4π)`, `δ²|r0|²`.
    geometry: Vec<[f32; 8]>,
    /// Per segment of the run: the offsets of its ends' distances in `norm`.
    ends: Vec<[usize; 2]>,
}

/// [`add_induced_sets`] for `f64` in mixed precision (module docs): the same pairs
/// and formula, each pair's arithmetic in `f32`, the sums in `f64`.
pub fn add_induced_sets_mixed(sets: &[&Segments<f64>], pts: &Points<f64>, core2: f64, out: &mut Velocities<f64>) {
    let n = pts.len();
    debug_assert_eq!(out.u.len(), n);
    let pairs = n * sets.iter().map(|s| s.len()).sum::<usize>();
    let passes = passes(sets, core2);
    let run = |r: std::ops::Range<usize>, u: &mut [f64], v: &mut [f64], w: &mut [f64]| {
        // The scratch is taken outside the dispatch: a closure inside it would be
        // compiled without the instruction set's features, its intrinsics not inlined.
        with_scratch(|scratch: &mut Scratch| {
            arch().dispatch(Blocks { passes: &passes, pts, r, out: [u, v, w], core2, scratch })
        });
    };
    in_block_chunks(pairs, out, run);
}

/// The points `r` of `pts` (whose velocities are `out`) block by block, in one
/// instruction set.
struct Blocks<'a, 'p, 'o> {
    passes: &'a [Pass<'p, f64>],
    pts: &'a Points<f64>,
    r: std::ops::Range<usize>,
    out: [&'o mut [f64]; 3],
    core2: f64,
    scratch: &'o mut Scratch,
}

impl pulp::WithSimd for Blocks<'_, '_, '_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let Blocks { passes, pts, r, out: [u, v, w], core2, scratch } = self;
        let mut i = r.start;
        while i < r.end {
            let e = (i + B).min(r.end);
            let l = i - r.start..e - r.start;
            block(
                simd,
                passes,
                [&pts.x[i..e], &pts.y[i..e], &pts.z[i..e]],
                [&mut u[l.clone()], &mut v[l.clone()], &mut w[l]],
                core2,
                scratch,
            );
            i = e;
        }
    }
}

/// Smallest denominator (m⁴) taken as non-zero in `f32`: below it the point sits on the
/// segment with no core, and gets no velocity (as [`TINY`] in `f64`).
const TINY32: f32 = f32::MIN_POSITIVE;

/// `S`'s `f32` vector operations by short names.
#[derive(Clone, Copy)]
struct Ops<S>(S);

impl<S: pulp::Simd> Ops<S> {
    #[inline(always)]
    fn sp(self, x: f32) -> S::f32s {
        self.0.splat_f32s(x)
    }
    #[inline(always)]
    fn add(self, x: S::f32s, y: S::f32s) -> S::f32s {
        self.0.add_f32s(x, y)
    }
    #[inline(always)]
    fn sub(self, x: S::f32s, y: S::f32s) -> S::f32s {
        self.0.sub_f32s(x, y)
    }
    #[inline(always)]
    fn mul(self, x: S::f32s, y: S::f32s) -> S::f32s {
        self.0.mul_f32s(x, y)
    }
    /// `x y + z`, fused.
    #[inline(always)]
    fn fma(self, x: S::f32s, y: S::f32s, z: S::f32s) -> S::f32s {
        self.0.mul_add_f32s(x, y, z)
    }
    /// `|x|²`.
    #[inline(always)]
    fn sq(self, [x, y, z]: [S::f32s; 3]) -> S::f32s {
        self.fma(x, x, self.fma(y, y, self.mul(z, z)))
    }
}

/// A run of segments against the block, one vector of points at a time: `q` the
/// points relative to the block's origin, `geometry` the segments, `norms(k, v)` the
/// distances from vector `v`'s points to segment `k`'s two ends. Adds into `acc`.
#[inline(always)]
fn run_terms<S: pulp::Simd>(
    simd: S,
    q: &[[f32; B]; 3],
    geometry: &[[f32; 8]],
    norms: impl Fn(usize, usize, [S::f32s; 3], [S::f32s; 3]) -> (S::f32s, S::f32s),
    acc: &mut [[f32; B]; 3],
) {
    let o = Ops(simd);
    let (zero, tiny) = (o.sp(0.0), o.sp(TINY32));
    let (qx, qy, qz) = (S::as_simd_f32s(&q[0]).0, S::as_simd_f32s(&q[1]).0, S::as_simd_f32s(&q[2]).0);
    let [ax, ay, az] = acc;
    let (ux, uy, uz) = (S::as_mut_simd_f32s(ax).0, S::as_mut_simd_f32s(ay).0, S::as_mut_simd_f32s(az).0);
    for v in 0..qx.len() {
        let p = [qx[v], qy[v], qz[v]];
        let (mut u, mut w, mut z) = (ux[v], uy[v], uz[v]);
        for (k, &[a0, a1, a2, b0, b1, b2, g, core]) in geometry.iter().enumerate() {
            let r1 = [o.sub(p[0], o.sp(a0)), o.sub(p[1], o.sp(a1)), o.sub(p[2], o.sp(a2))];
            let r2 = [o.sub(p[0], o.sp(b0)), o.sub(p[1], o.sp(b1)), o.sub(p[2], o.sp(b2))];
            let (n1, n2) = norms(k, v, r1, r2);
            // |r1||r2| (|r1||r2| + r1·r2) = |s|²/2 with s = |r2| r1 + |r1| r2: the same
            // denominator with far less cancellation than |r1||r2| + r1·r2 beside a segment.
            let s = [
                o.fma(n2, r1[0], o.mul(n1, r2[0])),
                o.fma(n2, r1[1], o.mul(n1, r2[1])),
                o.fma(n2, r1[2], o.mul(n1, r2[2])),
            ];
            let den = o.fma(o.sp(0.5), o.sq(s), o.sp(core));
            let f = simd.select_f32s(
                simd.greater_than_f32s(den, tiny),
                simd.div_f32s(o.mul(o.sp(g), o.add(n1, n2)), den),
                zero,
            );
            u = o.fma(f, o.fma(r1[1], r2[2], simd.neg_f32s(o.mul(r1[2], r2[1]))), u);
            w = o.fma(f, o.fma(r1[2], r2[0], simd.neg_f32s(o.mul(r1[0], r2[2]))), w);
            z = o.fma(f, o.fma(r1[0], r2[1], simd.neg_f32s(o.mul(r1[1], r2[0]))), z);
        }
        (ux[v], uy[v], uz[v]) = (u, w, z);
    }
}

/// The distance from each point of the block to `p` (relative to the block's origin).
#[inline(always)]
fn norms<S: pulp::Simd>(simd: S, q: &[[f32; B]; 3], p: [f32; 3], out: &mut [f32]) {
    let o = Ops(simd);
    let (qx, qy, qz) = (S::as_simd_f32s(&q[0]).0, S::as_simd_f32s(&q[1]).0, S::as_simd_f32s(&q[2]).0);
    let out = S::as_mut_simd_f32s(&mut out[..B]).0;
    for v in 0..qx.len() {
        let r = [o.sub(qx[v], o.sp(p[0])), o.sub(qy[v], o.sp(p[1])), o.sub(qz[v], o.sp(p[2]))];
        out[v] = simd.sqrt_f32s(o.sq(r));
    }
}

/// Add the `f32` sums of `acc` into the block's velocities and clear them.
#[inline(always)]
fn flush(acc: &mut [[f32; B]; 3], [u, v, w]: &mut [&mut [f64]; 3]) {
    for (c, out) in acc.iter_mut().zip([&mut **u, &mut **v, &mut **w]) {
        for (o, a) in out.iter_mut().zip(c.iter()) {
            *o += f64::from(*a);
        }
        *c = [0.0; B];
    }
}

/// A block's origin (its first point) and its points relative to it in `f32` (at
/// most [`B`], at least one); lanes past them repeat the origin: computed, never added.
#[inline(always)]
fn block_points([px, py, pz]: [&[f64]; 3]) -> ([f64; 3], [[f32; B]; 3]) {
    let n = px.len();
    debug_assert!(n <= B && n > 0);
    let o = [px[0], py[0], pz[0]];
    let mut q = [[0.0f32; B]; 3];
    for i in 0..n {
        (q[0][i], q[1][i], q[2][i]) = ((px[i] - o[0]) as f32, (py[i] - o[1]) as f32, (pz[i] - o[2]) as f32);
    }
    (o, q)
}

/// The segments `ranges` of `segs`, one by one (two distances a pair), over the block
/// of points `q` (relative to `origin`), in runs of [`END_RUN`] segments across the
/// ranges, each run's `f32` sums added into `out`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn plain_segments<S: pulp::Simd>(
    simd: S,
    q: &[[f32; B]; 3],
    origin: [f64; 3],
    segs: &Segments<f64>,
    ranges: &[std::ops::Range<usize>],
    core2: f64,
    s: &mut Scratch,
    acc: &mut [[f32; B]; 3],
    out: &mut [&mut [f64]; 3],
) {
    let ops = Ops(simd);
    let o = origin;
    let rel = |p: [f64; 3]| [(p[0] - o[0]) as f32, (p[1] - o[1]) as f32, (p[2] - o[2]) as f32];
    let norms = |_, _, r1, r2| (simd.sqrt_f32s(ops.sq(r1)), simd.sqrt_f32s(ops.sq(r2)));
    s.geometry.clear();
    for k in ranges.iter().flat_map(|r| r.clone()) {
        let (a, b) = (segs.a(k), segs.b(k));
        let r0 = b - a;
        let core = (core2 * (r0.x * r0.x + r0.y * r0.y + r0.z * r0.z)) as f32;
        let (a, b) = (rel([a.x, a.y, a.z]), rel([b.x, b.y, b.z]));
        let g = (segs.gamma[k] * FOUR_PI_INV) as f32;
        s.geometry.push([a[0], a[1], a[2], b[0], b[1], b[2], g, core]);
        if s.geometry.len() == END_RUN {
            run_terms(simd, q, &s.geometry, norms, acc);
            flush(acc, out);
            s.geometry.clear();
        }
    }
    if !s.geometry.is_empty() {
        run_terms(simd, q, &s.geometry, norms, acc);
        flush(acc, out);
    }
}

/// The near field of `auto`'s tree at one target leaf in mixed precision: the
/// segments `ranges` of `segs` at the points `p` (at most [`VERTEX_BLOCK`], one
/// block), each pair as [`add_induced_sets_mixed`] sums a plain set, added into `out`.
pub(super) fn add_near_mixed(
    segs: &Segments<f64>,
    ranges: &[std::ops::Range<usize>],
    p: [&[f64]; 3],
    core2: f64,
    out: [&mut [f64]; 3],
) {
    /// The work for [`arch`]'s dispatch.
    struct Near<'a, 'o> {
        segs: &'a Segments<f64>,
        ranges: &'a [std::ops::Range<usize>],
        p: [&'a [f64]; 3],
        core2: f64,
        out: [&'o mut [f64]; 3],
        scratch: &'o mut Scratch,
    }
    impl pulp::WithSimd for Near<'_, '_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) {
            let Near { segs, ranges, p, core2, mut out, scratch } = self;
            if p[0].is_empty() {
                return;
            }
            let (o, q) = block_points(p);
            let mut acc = [[0.0f32; B]; 3];
            plain_segments(simd, &q, o, segs, ranges, core2, scratch, &mut acc, &mut out);
        }
    }
    with_scratch(|scratch: &mut Scratch| arch().dispatch(Near { segs, ranges, p, core2, out, scratch }));
}

/// Every pass over one block of at most [`B`] points (module docs).
#[inline(always)]
fn block<S: pulp::Simd>(
    simd: S,
    passes: &[Pass<'_, f64>],
    [px, py, pz]: [&[f64]; 3],
    mut out: [&mut [f64]; 3],
    core2: f64,
    s: &mut Scratch,
) {
    debug_assert!(!px.is_empty());
    let (o, q) = block_points([px, py, pz]);
    let rel = |p: [f64; 3]| [(p[0] - o[0]) as f32, (p[1] - o[1]) as f32, (p[2] - o[2]) as f32];
    let mut acc = [[0.0f32; B]; 3];
    for pass in passes {
        match pass {
            Pass::Plain(segs) => {
                plain_segments(simd, &q, o, segs, std::slice::from_ref(&(0..segs.len())), core2, s, &mut acc, &mut out)
            }
            Pass::Vertices(g) => {
                let m = g.x.len();
                // Grown, never shrunk: every entry used is written first.
                for buf in [&mut s.x, &mut s.y, &mut s.z] {
                    if buf.len() < m {
                        buf.resize(m, 0.0);
                    }
                }
                if s.norm.len() < m * B {
                    s.norm.resize(m * B, 0.0);
                }
                let mut done = 0;
                for (segments, known) in g.segments.iter().zip(&g.known) {
                    for (run, &known) in segments.chunks(END_RUN).zip(known) {
                        let known = known as usize;
                        for l in done..known {
                            let p = rel([g.x[l], g.y[l], g.z[l]]);
                            (s.x[l], s.y[l], s.z[l]) = (p[0], p[1], p[2]);
                            norms(simd, &q, p, &mut s.norm[l * B..]);
                        }
                        done = done.max(known);
                        s.geometry.clear();
                        s.ends.clear();
                        for &([la, lb], gs, core) in run {
                            let (la, lb) = (la as usize, lb as usize);
                            s.geometry.push([
                                s.x[la],
                                s.y[la],
                                s.z[la],
                                s.x[lb],
                                s.y[lb],
                                s.z[lb],
                                gs as f32,
                                core as f32,
                            ]);
                            s.ends.push([la * B, lb * B]);
                        }
                        let (norm, ends) = (&s.norm, &s.ends);
                        let norms = |k: usize, v: usize, _, _| {
                            let [ea, eb] = ends[k];
                            let row = |e: usize| S::as_simd_f32s(&norm[e..e + B]).0[v];
                            (row(ea), row(eb))
                        };
                        run_terms(simd, &q, &s.geometry, norms, &mut acc);
                        flush(&mut acc, &mut out);
                    }
                }
            }
        }
    }
}
