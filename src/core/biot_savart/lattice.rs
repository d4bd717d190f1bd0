//! The direct method's Biot–Savart kernel for lattice sets in vertex form: the
//! segment-motion terms summed per vertex and per circulation over a block of points,
//! then contracted with the tangents by two matrix products (formulas at
//! [`tangent_kernel_lattice`]).

use super::tangent::BLOCK;
use super::*;

/// Lattice sets in vertex form for [`tangent_kernel_lattice`]: the vertices they use,
/// renumbered from 0 with their tangents, each segment's local ends, and its
/// circulation slot (an image shares its segment's). Sets whose vertex numbers agree
/// (the same number, the same tangents: a lattice's spanwise and chordwise sets, the
/// wake's attached row) share one vertex table, so each vertex is contracted once.
pub(super) struct VertexForm<const N: usize> {
    /// The sets' indices among the kernel's sets.
    pub(super) sets: Vec<usize>,
    /// Their segments, contiguous for the block loop.
    segments: Vec<FormSegment>,
    /// Each vertex number's local index (`usize::MAX` where unused).
    local: Vec<usize>,
    /// Tangents of each vertex's x, y, z (the vertex itself, not its image).
    pub(super) dv: Vec<[[f64; N]; 3]>,
    /// Tangent of each slot's circulation.
    dg: Vec<[f64; N]>,
}

/// A segment in a [`VertexForm`]: `[A, B, [Γ/(4π), ±1 (−1 for an image), 0]]`, its
/// local ends and its circulation slot.
struct FormSegment {
    geometry: [[f64; 3]; 3],
    ends: [usize; 2],
    slot: usize,
}

/// Segment `s`'s end vertices: their numbers and the tangents of their x, y, z as
/// the segment's ends (an image's end moves as the vertex's image: its y tangent is
/// the vertex's negated).
fn segment_ends<const N: usize>(segs: &Segments<Tangent<N>>, s: usize) -> [(usize, [&[f64; N]; 3]); 2] {
    let [ia, ib] = segs.ends[s];
    [
        (ia as usize, [&segs.ax[s].d, &segs.ay[s].d, &segs.az[s].d]),
        (ib as usize, [&segs.bx[s].d, &segs.by[s].d, &segs.bz[s].d]),
    ]
}

/// Whether a vertex with tangents `dv` moves as an end with tangents `end` does
/// (`image`: the end is the vertex's image), bit for bit (so a NaN tangent agrees
/// with itself, and negation is exact).
fn moves_as<const N: usize>(dv: &[[f64; N]; 3], [x, y, z]: [&[f64; N]; 3], image: bool) -> bool {
    let same = |a: &[f64; N], b: &[f64; N], negate: bool| {
        a.iter().zip(b).all(|(a, b)| a.to_bits() == if negate { (-b).to_bits() } else { b.to_bits() })
    };
    same(&dv[0], x, false) && same(&dv[1], y, image) && same(&dv[2], z, false)
}

/// Whether a set can take the vertex form: lattice edges only, an image never first,
/// no segment with both ends at one vertex.
fn lattice_set<const N: usize>(segs: &Segments<Tangent<N>>) -> bool {
    !segs.loose && !segs.is_empty() && !segs.image[0] && segs.ends.iter().all(|[a, b]| a != b)
}

impl<const N: usize> VertexForm<N> {
    fn new() -> Self {
        Self { sets: Vec::new(), segments: Vec::new(), local: Vec::new(), dv: Vec::new(), dg: Vec::new() }
    }
    /// Whether every vertex of `segs` already in the table moves as it does there
    /// (then sharing the table is exact: the contraction is linear in the tangents).
    fn accepts(&self, segs: &Segments<Tangent<N>>) -> bool {
        (0..segs.len()).all(|s| {
            segment_ends(segs, s).into_iter().all(|(id, end)| match self.local.get(id) {
                Some(&l) if l != usize::MAX => moves_as(&self.dv[l], end, segs.image[s]),
                _ => true,
            })
        })
    }
    /// Add set number `set` (a [`lattice_set`] that the form [`accepts`](Self::accepts)).
    fn add(&mut self, set: usize, segs: &Segments<Tangent<N>>) {
        if self.local.len() < segs.vertices as usize {
            self.local.resize(segs.vertices as usize, usize::MAX);
        }
        self.segments.reserve(segs.len());
        for s in 0..segs.len() {
            let image = segs.image[s];
            if !image {
                self.dg.push(segs.gamma[s].d);
            }
            let ends = segment_ends(segs, s).map(|(id, end @ [x, y, z])| {
                if self.local[id] == usize::MAX {
                    self.local[id] = self.dv.len();
                    self.dv.push([*x, if image { y.map(|t| -t) } else { *y }, *z]);
                }
                debug_assert!(moves_as(&self.dv[self.local[id]], end, image), "vertex {id} moves two ways");
                self.local[id]
            });
            let geometry = [
                [segs.ax[s].v, segs.ay[s].v, segs.az[s].v],
                [segs.bx[s].v, segs.by[s].v, segs.bz[s].v],
                [segs.gamma[s].v * FOUR_PI_INV, if image { -1.0 } else { 1.0 }, 0.0],
            ];
            self.segments.push(FormSegment { geometry, ends, slot: self.dg.len() - 1 });
        }
        self.sets.push(set);
    }
}

/// The vertex forms of `sets` (each lattice set joins the first form whose vertices
/// it agrees with), and the indices of the sets that take the segment kernel.
pub(super) fn vertex_forms<const N: usize>(sets: &[&Segments<Tangent<N>>]) -> (Vec<VertexForm<N>>, Vec<usize>) {
    let (mut forms, mut others) = (Vec::<VertexForm<N>>::new(), Vec::new());
    for (k, segs) in sets.iter().enumerate() {
        if !lattice_set(segs) {
            others.push(k);
            continue;
        }
        match forms.iter_mut().find(|f| f.accepts(segs)) {
            Some(form) => form.add(k, segs),
            None => {
                let mut form = VertexForm::new();
                form.add(k, segs);
                forms.push(form);
            }
        }
    }
    (forms, others)
}

/// Mutable references to two different elements (`a != b`).
fn two_mut<T>(v: &mut [T], a: usize, b: usize) -> (&mut T, &mut T) {
    debug_assert_ne!(a, b);
    if a < b {
        let (x, y) = v.split_at_mut(b);
        (&mut x[a], &mut y[0])
    } else {
        let (x, y) = v.split_at_mut(a);
        (&mut y[0], &mut x[b])
    }
}

/// Per-chunk storage of [`tangent_kernel_lattice`]: a block's vertex and circulation
/// sums and its contracted rows.
#[derive(Default)]
pub(super) struct BlockScratch {
    jv: Vec<[[f64; BLOCK]; 9]>,
    kv: Vec<[[f64; BLOCK]; 3]>,
    c: Vec<f64>,
}

/// The tangent kernel for lattice sets in one vertex form (from [`LATTICE_FROM`](super::tangent::LATTICE_FROM)
/// directions on): the segment-motion terms of [`add_induced_tangent`] are linear in
/// the motion of the segment's two vertices,
/// `(c ⊗ (−g∇_r1 h) + [f r2]×) dA + (c ⊗ (−g∇_r2 h) − [f r1]×) dB`, and a wake or wing
/// vertex is the end of up to four segments in each of its lattice's spanwise and
/// chordwise sets, and of their mirror images. So for a block of points the 3 x 3
/// matrices are summed per vertex (and the circulation terms `h c dΓ/(4π)` per
/// circulation, an image sharing its segment's), then contracted with the vertices'
/// tangents: the product of the concatenated sums, `(3 components x 8 points) x (3 per
/// vertex + 1 per circulation)`, with the tangents, `(3 per vertex + 1 per
/// circulation) x N` (two faer matrix products). Per point and direction that is 9
/// operations per vertex and 3 per circulation (about two circulations a vertex, so
/// about 15), against 22 for each of the up to 16 segment ends, images included, that
/// meet at the vertex.
#[inline(never)]
pub(super) fn tangent_kernel_lattice<const N: usize>(
    form: &VertexForm<N>,
    p: [&[Tangent<N>]; 3],
    core2: f64,
    out: [&mut [Tangent<N>]; 3],
    jacobian: &mut [[f64; 9]],
    scratch: &mut BlockScratch,
) {
    /// The work for [`arch`]'s dispatch, which hands it the chosen instruction set.
    struct Blocks<'a, const N: usize> {
        form: &'a VertexForm<N>,
        p: [&'a [Tangent<N>]; 3],
        core2: f64,
        out: [&'a mut [Tangent<N>]; 3],
        jacobian: &'a mut [[f64; 9]],
        scratch: &'a mut BlockScratch,
    }
    impl<const N: usize> pulp::WithSimd for Blocks<'_, N> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) {
            lattice_blocks(simd, self.form, self.p, self.core2, self.out, self.jacobian, self.scratch);
        }
    }
    arch().dispatch(Blocks { form, p, core2, out, jacobian, scratch });
}

/// [`tangent_kernel_lattice`]'s work in `simd`'s instruction set.
#[inline(always)]
fn lattice_blocks<const N: usize, S: pulp::Simd>(
    simd: S,
    form: &VertexForm<N>,
    [px, py, pz]: [&[Tangent<N>]; 3],
    core2: f64,
    [u, v, w]: [&mut [Tangent<N>]; 3],
    jacobian: &mut [[f64; 9]],
    scratch: &mut BlockScratch,
) {
    use faer::linalg::matmul::matmul;
    use faer::{Accum, MatMut, MatRef, Par};
    let n = px.len();
    let (py, pz, u, v, w, jacobian) = (&py[..n], &pz[..n], &mut u[..n], &mut v[..n], &mut w[..n], &mut jacobian[..n]);
    let (nv, ns) = (3 * form.dv.len(), form.dg.len());
    let dv = MatRef::from_row_major_slice(form.dv.as_flattened().as_flattened(), nv, N);
    let dg = MatRef::from_row_major_slice(form.dg.as_flattened(), ns, N);
    let BlockScratch { jv, kv, c } = scratch;
    // The product's rows, overwritten by each block's product.
    c.clear();
    c.resize(3 * BLOCK * N, 0.0);
    for i0 in (0..n).step_by(BLOCK) {
        let lanes = BLOCK.min(n - i0);
        // The block's points across the lanes (a short last block repeats its last
        // point; those lanes are never read back).
        let lane = |l: usize| i0 + l.min(lanes - 1);
        let p: [[f64; BLOCK]; 3] = [
            std::array::from_fn(|l| px[lane(l)].v),
            std::array::from_fn(|l| py[lane(l)].v),
            std::array::from_fn(|l| pz[lane(l)].v),
        ];
        jv.clear();
        jv.resize(form.dv.len(), [[0.0; BLOCK]; 9]);
        kv.clear();
        kv.resize(form.dg.len(), [[0.0; BLOCK]; 3]);
        let mut sums = BlockSums { jac: [[0.0; BLOCK]; 9], val: [[0.0; BLOCK]; 3] };
        for seg in &form.segments {
            let [a, b, [g, ysign, _]] = seg.geometry;
            let (ka, kb) = two_mut(jv, seg.ends[0], seg.ends[1]);
            lattice_lanes(simd, &p, [a, b, [g, core2, ysign]], ka, kb, &mut kv[seg.slot], &mut sums);
        }
        // Row `row · 8 + lane` of the product is point `lane`'s velocity component
        // `row`; `jv` and `kv` hold the columns (vertex coordinate or circulation) of
        // 24 entries each.
        let mut cm = MatMut::from_row_major_slice_mut(c, 3 * BLOCK, N);
        let jm = MatRef::from_column_major_slice(jv.as_flattened().as_flattened(), 3 * BLOCK, nv);
        let km = MatRef::from_column_major_slice(kv.as_flattened().as_flattened(), 3 * BLOCK, ns);
        matmul(cm.as_mut(), Accum::Replace, jm, dv, 1.0, Par::Seq);
        matmul(cm.as_mut(), Accum::Add, km, dg, 1.0, Par::Seq);
        for ii in 0..lanes {
            let i = i0 + ii;
            for k in 0..9 {
                jacobian[i][k] += sums.jac[k][ii];
            }
            u[i].v += sums.val[0][ii];
            v[i].v += sums.val[1][ii];
            w[i].v += sums.val[2][ii];
            for (row, out) in [&mut u[i].d, &mut v[i].d, &mut w[i].d].into_iter().enumerate() {
                let r = (row * BLOCK + ii) * N;
                for (o, x) in out.iter_mut().zip(&c[r..r + N]) {
                    *o += x;
                }
            }
        }
    }
}

/// A block's point-motion matrices and velocities, lane by lane.
struct BlockSums {
    jac: [[f64; BLOCK]; 9],
    val: [[f64; BLOCK]; 3],
}

/// Lane `v`'s vector of `x` (a block of points, `S`'s vectors across it).
#[inline(always)]
fn load<S: pulp::Simd>(x: &[f64; BLOCK], v: usize) -> S::f64s {
    S::as_simd_f64s(x).0[v]
}

/// Store lane vector `v` of `x`.
#[inline(always)]
fn store<S: pulp::Simd>(x: &mut [f64; BLOCK], v: usize, value: S::f64s) {
    S::as_mut_simd_f64s(x).0[v] = value;
}

/// `S`'s vector operations by short names, each inlined into the caller's variant.
#[derive(Clone, Copy)]
struct Ops<S>(S);

impl<S: pulp::Simd> Ops<S> {
    #[inline(always)]
    fn sp(self, x: f64) -> S::f64s {
        self.0.splat_f64s(x)
    }
    #[inline(always)]
    fn add(self, x: S::f64s, y: S::f64s) -> S::f64s {
        self.0.add_f64s(x, y)
    }
    #[inline(always)]
    fn sub(self, x: S::f64s, y: S::f64s) -> S::f64s {
        self.0.sub_f64s(x, y)
    }
    #[inline(always)]
    fn mul(self, x: S::f64s, y: S::f64s) -> S::f64s {
        self.0.mul_f64s(x, y)
    }
    /// `x y + z`, fused.
    #[inline(always)]
    fn fma(self, x: S::f64s, y: S::f64s, z: S::f64s) -> S::f64s {
        self.0.mul_add_f64s(x, y, z)
    }
}

/// [`PairVectors`]: `pair_terms` for one vector of points `p` against segment `A`, `B`
/// (`r0 = B − A`; `core = δ² |r0|²`, `two_core = 2 δ²`, `g = Γ/(4π)`), operation for
/// operation.
#[inline(always)]
fn pair_vectors<S: pulp::Simd>(
    simd: S,
    p: [S::f64s; 3],
    [a, bb, r0]: [[f64; 3]; 3],
    [core, two_core, g]: [f64; 3],
) -> PairVectors<S> {
    let o = Ops(simd);
    let (zero, one) = (o.sp(0.0), o.sp(1.0));
    let pv = p;
    let r1 = [o.sub(pv[0], o.sp(a[0])), o.sub(pv[1], o.sp(a[1])), o.sub(pv[2], o.sp(a[2]))];
    let r2 = [o.sub(pv[0], o.sp(bb[0])), o.sub(pv[1], o.sp(bb[1])), o.sub(pv[2], o.sp(bb[2]))];
    let dot =
        |x: &[S::f64s; 3], y: &[S::f64s; 3]| o.add(o.add(o.mul(x[0], y[0]), o.mul(x[1], y[1])), o.mul(x[2], y[2]));
    let (sq1, sq2) = (dot(&r1, &r1), dot(&r2, &r2));
    let norm = |sq| simd.select_f64s(simd.greater_than_f64s(sq, zero), simd.sqrt_f64s(sq), zero);
    let (r1n, r2n) = (norm(sq1), norm(sq2));
    let pp = o.mul(r1n, r2n);
    let ss = dot(&r1, &r2);
    let den = o.add(o.mul(pp, o.add(pp, ss)), o.sp(core));
    let ok = simd.greater_than_f64s(den, o.sp(TINY));
    let (has1, has2) = (simd.greater_than_f64s(r1n, zero), simd.greater_than_f64s(r2n, zero));
    let (l1, l2, dd) =
        (simd.select_f64s(has1, r1n, one), simd.select_f64s(has2, r2n, one), simd.select_f64s(ok, den, one));
    let l12 = o.mul(l1, l2);
    let rec = simd.div_f64s(one, o.mul(l12, dd));
    let inv = simd.select_f64s(ok, o.mul(l12, rec), zero);
    let i1 = simd.select_f64s(has1, o.mul(o.mul(l2, dd), rec), zero);
    let i2 = simd.select_f64s(has2, o.mul(o.mul(l1, dd), rec), zero);
    let h = o.mul(o.add(r1n, r2n), inv);
    let q = o.add(o.mul(o.sp(2.0), pp), ss);
    let (a1, a2) = (o.mul(o.mul(i1, q), r2n), o.mul(o.mul(i2, q), r1n));
    let gi = o.mul(o.sp(g), inv);
    let nh = simd.neg_f64s(h);
    let grad1 = |k: usize| {
        o.mul(gi, o.fma(nh, o.add(o.add(o.mul(r1[k], a1), o.mul(r2[k], pp)), o.sp(two_core * r0[k])), o.mul(r1[k], i1)))
    };
    let grad2 = |k: usize| {
        o.mul(gi, o.fma(nh, o.sub(o.add(o.mul(r2[k], a2), o.mul(r1[k], pp)), o.sp(two_core * r0[k])), o.mul(r2[k], i2)))
    };
    let (g1, g2) = ([grad1(0), grad1(1), grad1(2)], [grad2(0), grad2(1), grad2(2)]);
    let c = [
        o.sub(o.mul(r1[1], r2[2]), o.mul(r1[2], r2[1])),
        o.sub(o.mul(r1[2], r2[0]), o.mul(r1[0], r2[2])),
        o.sub(o.mul(r1[0], r2[1]), o.mul(r1[1], r2[0])),
    ];
    let f = o.mul(o.sp(g), h);
    PairVectors { r1, r2, h, f, g1, g2, c }
}

/// `pair_terms`' `Pair` in vectors of `S` (one pair per lane).
struct PairVectors<S: pulp::Simd> {
    r1: [S::f64s; 3],
    r2: [S::f64s; 3],
    h: S::f64s,
    f: S::f64s,
    g1: [S::f64s; 3],
    g2: [S::f64s; 3],
    c: [S::f64s; 3],
}

/// One segment against a block of points, in `S`'s vectors (pulp's explicit SIMD, so
/// it vectorises whatever the compiler can prove about aliasing): the terms of
/// `pair_terms`, operation for operation (the same products, sums, fused
/// multiply-adds, selects, one division and two square roots per pair, so every
/// instruction set gives the bits the scalar code gives; zero where `pair` gives
/// `None`, for finite inputs), added to the point-motion matrices and velocities, the
/// two ends' matrices `ka`, `kb` and the circulation's `kk`.
/// `segment` is `[A, B, [Γ/(4π), δ², ±1 (−1 for an image)]]`.
#[inline(always)]
fn lattice_lanes<S: pulp::Simd>(
    simd: S,
    p: &[[f64; BLOCK]; 3],
    [a, bb, [g, core2, ysign]]: [[f64; 3]; 3],
    ka: &mut [[f64; BLOCK]; 9],
    kb: &mut [[f64; BLOCK]; 9],
    kk: &mut [[f64; BLOCK]; 3],
    sums: &mut BlockSums,
) {
    let two_core = 2.0 * core2;
    let r0 = [bb[0] - a[0], bb[1] - a[1], bb[2] - a[2]];
    let core = core2 * (r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]);
    let o = Ops(simd);
    // Whole vectors: 1, 2, 4 or 8 lanes divide the block.
    let vectors = S::as_simd_f64s(&p[0]).0.len();
    debug_assert!(S::as_simd_f64s(&p[0]).1.is_empty());
    for v in 0..vectors {
        let pv = [load::<S>(&p[0], v), load::<S>(&p[1], v), load::<S>(&p[2], v)];
        let PairVectors { r1, r2, h, f, g1, g2, c } = pair_vectors(simd, pv, [a, bb, r0], [core, two_core, g]);
        // The point's motion: c ⊗ (g∇_r1 h + g∇_r2 h) + [f r0]× (add_point_motion's).
        let gp = [o.add(g1[0], g2[0]), o.add(g1[1], g2[1]), o.add(g1[2], g2[2])];
        let fr0 = [o.mul(f, o.sp(r0[0])), o.mul(f, o.sp(r0[1])), o.mul(f, o.sp(r0[2]))];
        let jac = &mut sums.jac;
        for row in 0..3 {
            for col in 0..3 {
                let e = &mut jac[3 * row + col];
                store::<S>(e, v, o.fma(c[row], gp[col], load::<S>(e, v)));
            }
        }
        for (e, d, plus) in [(1, 2, false), (2, 1, true), (3, 2, true), (5, 0, false), (6, 1, false), (7, 0, true)] {
            let x = load::<S>(&jac[e], v);
            store::<S>(&mut jac[e], v, if plus { o.add(x, fr0[d]) } else { o.sub(x, fr0[d]) });
        }
        let hk = o.mul(h, o.sp(FOUR_PI_INV));
        for row in 0..3 {
            let (val, k) = (load::<S>(&sums.val[row], v), load::<S>(&kk[row], v));
            store::<S>(&mut sums.val[row], v, o.fma(f, c[row], val));
            store::<S>(&mut kk[row], v, o.fma(hk, c[row], k));
        }
        // The ends: c ⊗ q + [r]× with q = −g∇_r1 h, r = f r2 at A and q = −g∇_r2 h,
        // r = −f r1 at B; the y column times ysign. Stored column by column (entry
        // `3 col + row`): a column is the product's.
        let neg = |x| simd.neg_f64s(x);
        let nf = neg(f);
        let at_a =
            ([neg(g1[0]), o.mul(o.sp(-ysign), g1[1]), neg(g1[2])], [o.mul(f, r2[0]), o.mul(f, r2[1]), o.mul(f, r2[2])]);
        let at_b = (
            [neg(g2[0]), o.mul(o.sp(-ysign), g2[1]), neg(g2[2])],
            [o.mul(nf, r1[0]), o.mul(nf, r1[1]), o.mul(nf, r1[2])],
        );
        for (m, (q, r)) in [(&mut *ka, at_a), (&mut *kb, at_b)] {
            let ry = [o.mul(o.sp(ysign), r[0]), o.mul(o.sp(ysign), r[2])];
            let mut upd = |e: usize, cq: (S::f64s, S::f64s), plus: Option<S::f64s>, minus: Option<S::f64s>| {
                let mut x = load::<S>(&m[e], v);
                if let Some(y) = plus {
                    x = o.add(x, y);
                }
                if let Some(y) = minus {
                    x = o.sub(x, y);
                }
                store::<S>(&mut m[e], v, o.fma(cq.0, cq.1, x));
            };
            upd(0, (c[0], q[0]), None, None);
            upd(1, (c[1], q[0]), Some(r[2]), None);
            upd(2, (c[2], q[0]), None, Some(r[1]));
            upd(3, (c[0], q[1]), None, Some(ry[1]));
            upd(4, (c[1], q[1]), None, None);
            upd(5, (c[2], q[1]), Some(ry[0]), None);
            upd(6, (c[0], q[2]), Some(r[1]), None);
            upd(7, (c[1], q[2]), None, Some(r[0]));
            upd(8, (c[2], q[2]), None, None);
        }
    }
}
