//! The direct method's Biot–Savart kernels: the value and its derivatives along every
//! direction of a [`Tangent`], pairwise, factored through the point-motion matrices,
//! and for lattice sets summed per vertex (formulas at [`add_induced_tangent`]).

use super::*;

/// [`add_induced_sets`] for the direct method's tangents, with the kernel's
/// derivatives derived by hand (paper Eqs 18–19, 27–28).
///
/// With `r1 = P − A`, `r2 = P − B`, `r0 = r1 − r2`, `P = |r1||r2|`, `S = r1·r2`,
/// `D = P (P + S) + δ² |r0|²`, `h = (|r1| + |r2|) / D`, the velocity is
/// `u = g h (r1 × r2)` with `g = Γ/(4π)`, and
///
/// ```text
/// ∇_r1 D = (2P + S) |r2| r1/|r1| + P r2 + 2δ² r0
/// ∇_r2 D = (2P + S) |r1| r2/|r2| + P r1 − 2δ² r0
/// ∇_ri h = (ri/|ri| − h ∇_ri D) / D
/// du = (dg h + g ∇_r1 h · dr1 + g ∇_r2 h · dr2) (r1 × r2) + g h (dr1 × r2 + r1 × dr2)
/// ```
///
/// with `dr1 = dP − dA`, `dr2 = dP − dB` for every direction. The value and the
/// gradients are computed once per segment–point pair. The target point's own motion
/// `dP` enters every pair through the same 3 x 3 matrix form,
/// `(c ⊗ (g∇_r1 h + g∇_r2 h) + [g h r0]×) dP` with `c = r1 × r2`, so those matrices are
/// summed over the segments first and applied once per point; per pair and direction
/// only the segment's motion is contracted:
/// `(dg h − g∇_r1 h · dA − g∇_r2 h · dB) c − g h (dA × r2 + r1 × dB)`.
/// For a lattice set (vertices recorded by [`Segments::push_lattice_edge`]) the
/// segment-motion terms are summed per vertex and per circulation before the
/// contraction (`tangent_kernel_lattice`), so the work per direction scales with the
/// vertices, not the segments. Where `|ri| = 0` the term `ri/|ri|` is taken as zero,
/// as `norm_from_squared` does for the value. Parallel over chunks of points like the
/// value kernel, with the same summation order whatever the chunking.
pub fn add_induced_tangent<const N: usize>(
    sets: &[&Segments<Tangent<N>>],
    pts: &Points<Tangent<N>>,
    core2: f64,
    out: &mut Velocities<Tangent<N>>,
) {
    let n = pts.len();
    debug_assert_eq!(out.u.len(), n);
    let pairs = n * sets.iter().map(|s| s.len()).sum::<usize>() * (1 + N / 4);
    let tasks = if pairs < SERIAL_PAIRS { 1 } else { 4 * rayon::current_num_threads() };
    // Whole blocks of the lattice kernel per chunk: no part-filled blocks but the last,
    // and a point's lane in its block does not depend on the number of threads.
    let chunk = (n.div_ceil(tasks).div_ceil(BLOCK) * BLOCK).max(MIN_CHUNK);
    // The lattices' vertex forms, once for all chunks (none for few points or
    // directions, where the pairwise and factored kernels are cheaper).
    let (forms, others) =
        if N >= LATTICE_FROM && n >= BLOCK { vertex_forms(sets) } else { (Vec::new(), (0..sets.len()).collect()) };
    out.u.par_chunks_mut(chunk).zip(out.v.par_chunks_mut(chunk)).zip(out.w.par_chunks_mut(chunk)).enumerate().for_each(
        |(k, ((u, v), w))| {
            let r = k * chunk..(k * chunk + u.len());
            let p = [&pts.x[r.clone()], &pts.y[r.clone()], &pts.z[r.clone()]];
            if forms.is_empty() && N < FACTOR_FROM {
                vectorized(
                    #[inline(always)]
                    || {
                        for segs in sets {
                            tangent_kernel_pairwise(segs, p, core2, [u, v, w]);
                        }
                    },
                );
                return;
            }
            let mut jacobian = vec![[0.0; 9]; u.len()];
            let mut scratch = BlockScratch::default();
            // The lattice kernel dispatches by itself (a function of its own).
            for form in &forms {
                tangent_kernel_lattice(form, p, core2, [&mut *u, &mut *v, &mut *w], &mut jacobian, &mut scratch);
            }
            vectorized(
                #[inline(always)]
                || {
                    for &set in &others {
                        if N < FACTOR_FROM {
                            tangent_kernel_pairwise(sets[set], p, core2, [u, v, w]);
                        } else {
                            tangent_kernel(sets[set], p, core2, [u, v, w], &mut jacobian);
                        }
                    }
                    apply_point_motion(p, &jacobian, [u, v, w]);
                },
            );
        },
    );
}

/// One segment–point pair's terms shared by the tangent kernels: `r1`, `r2`, `h`,
/// `f = g h`, `g ∇_r1 h`, `g ∇_r2 h` and `c = r1 × r2` (formulas at
/// [`add_induced_tangent`]); `None` where the value kernel gives no velocity
/// (`den` not above `TINY`, a NaN included).
struct Pair {
    r1: [f64; 3],
    r2: [f64; 3],
    h: f64,
    f: f64,
    g1: [f64; 3],
    g2: [f64; 3],
    c: [f64; 3],
}

#[inline(always)]
fn pair(p: [f64; 3], a: [f64; 3], b: [f64; 3], r0: [f64; 3], core: f64, two_core: f64, g: f64) -> Option<Pair> {
    let (ok, terms) = pair_terms(p, a, b, r0, core, two_core, g);
    ok.then_some(terms)
}

/// [`pair`] without a branch (so that it vectorises over points): the terms, and
/// whether they count (`den > TINY`, false for a NaN). Where they do not, `h`, `f`,
/// `g1` and `g2` are zero for finite inputs, so every sum of [`lattice_lanes`] gets
/// zero from the pair; a NaN input gives NaN terms, which the lattice kernel passes
/// on as the value kernel does (`pair` skips the pair; either way the march's finite
/// checks stop the run). The one division needs `|r1| |r2| D` above the smallest
/// normal number, 2.2e-308 m⁶: short of it (a point within about 1e-100 of a segment's
/// length of its end, with no core) the pair's terms are infinite or NaN.
#[inline(always)]
fn pair_terms(p: [f64; 3], a: [f64; 3], b: [f64; 3], r0: [f64; 3], core: f64, two_core: f64, g: f64) -> (bool, Pair) {
    let r1 = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
    let r2 = [p[0] - b[0], p[1] - b[1], p[2] - b[2]];
    let sq1 = r1[0] * r1[0] + r1[1] * r1[1] + r1[2] * r1[2];
    let sq2 = r2[0] * r2[0] + r2[1] * r2[1] + r2[2] * r2[2];
    let r1n = norm_from_squared(sq1, 0.0);
    let r2n = norm_from_squared(sq2, 0.0);
    let pp = r1n * r2n;
    let ss = r1[0] * r2[0] + r1[1] * r2[1] + r1[2] * r2[2];
    let den = pp * (pp + ss) + core;
    let ok = den > TINY;
    // 1/D, 1/|r1| and 1/|r2| from one division (a division costs as much as a dozen
    // products here); r/|r| is taken as zero where |r| = 0 (norm_from_squared's zero
    // derivative), and 1/D as zero where the pair does not count.
    let (l1, l2, dd) =
        (if r1n > 0.0 { r1n } else { 1.0 }, if r2n > 0.0 { r2n } else { 1.0 }, if ok { den } else { 1.0 });
    let l12 = l1 * l2;
    let rec = 1.0 / (l12 * dd);
    let inv = if ok { l12 * rec } else { 0.0 };
    let i1 = if r1n > 0.0 { l2 * dd * rec } else { 0.0 };
    let i2 = if r2n > 0.0 { l1 * dd * rec } else { 0.0 };
    let h = (r1n + r2n) * inv;
    let q = 2.0 * pp + ss;
    let (a1, a2) = (i1 * q * r2n, i2 * q * r1n);
    let gi = g * inv;
    let g1 = std::array::from_fn(|k| gi * (-h).mul_add(r1[k] * a1 + r2[k] * pp + two_core * r0[k], r1[k] * i1));
    let g2 = std::array::from_fn(|k| gi * (-h).mul_add(r2[k] * a2 + r1[k] * pp - two_core * r0[k], r2[k] * i2));
    let c = [r1[1] * r2[2] - r1[2] * r2[1], r1[2] * r2[0] - r1[0] * r2[2], r1[0] * r2[1] - r1[1] * r2[0]];
    (ok, Pair { r1, r2, h, f: g * h, g1, g2, c })
}

/// From this many directions on, the point's motion is factored out of the pairs of a
/// set without vertices (measured: below it the summed matrices cost more than they
/// save).
pub(super) const FACTOR_FROM: usize = 8;

/// From this many directions on, lattice sets take the vertex form (measured on whole
/// gradients: at 2 directions 1.5x faster than the pairwise kernel, at 1 no
/// different).
pub(super) const LATTICE_FROM: usize = 2;

/// The serial tangent kernel for a set without vertices (or fewer than [`BLOCK`]
/// points) from [`FACTOR_FROM`] directions on: outer loop over
/// segments (each segment's tangents are read once per block of points), inner over
/// points, innermost (vectorised, fused multiply-adds) over the directions. Adds each pair's value and segment-motion terms to `u, v, w`, and
/// its point-motion matrix (row-major) to `jacobian`. Inlined into [`vectorized`]'s
/// variants.
#[inline(always)]
fn tangent_kernel<const N: usize>(
    segs: &Segments<Tangent<N>>,
    [px, py, pz]: [&[Tangent<N>]; 3],
    core2: f64,
    [u, v, w]: [&mut [Tangent<N>]; 3],
    jacobian: &mut [[f64; 9]],
) {
    let n = px.len();
    let (py, pz, u, v, w, jacobian) = (&py[..n], &pz[..n], &mut u[..n], &mut v[..n], &mut w[..n], &mut jacobian[..n]);
    let two_core = 2.0 * core2;
    for s in 0..segs.len() {
        let (a, b) = ([&segs.ax[s], &segs.ay[s], &segs.az[s]], [&segs.bx[s], &segs.by[s], &segs.bz[s]]);
        let g = segs.gamma[s].v * FOUR_PI_INV;
        let dg = segs.gamma[s].d.map(|x| x * FOUR_PI_INV);
        let r0 = [b[0].v - a[0].v, b[1].v - a[1].v, b[2].v - a[2].v];
        let core = core2 * (r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]);
        for i in 0..n {
            let p = [px[i].v, py[i].v, pz[i].v];
            let Some(Pair { r1, r2, h, f, g1, g2, c }) =
                pair(p, [a[0].v, a[1].v, a[2].v], [b[0].v, b[1].v, b[2].v], r0, core, two_core, g)
            else {
                continue;
            };
            // −g ∇_r1 h and −g ∇_r2 h (the signs of dr1 = −dA, dr2 = −dB).
            let (g1, g2) = (g1.map(|x| -x), g2.map(|x| -x));
            add_point_motion(&mut jacobian[i], c, g1, g2, f, r0);
            let (fr1, fr2) = ([f * r1[0], f * r1[1], f * r1[2]], [f * r2[0], f * r2[1], f * r2[2]]);
            let (nr1, nr2) = (fr1.map(|x| -x), fr2.map(|x| -x));
            let (ou, ov, ow) = (&mut u[i], &mut v[i], &mut w[i]);
            ou.v += f * c[0];
            ov.v += f * c[1];
            ow.v += f * c[2];
            // Fused multiply-adds: without them the compiler keeps every product and
            // sum apart (no reassociation in IEEE arithmetic), twice the instructions.
            for d in 0..N {
                let da = [a[0].d[d], a[1].d[d], a[2].d[d]];
                let db = [b[0].d[d], b[1].d[d], b[2].d[d]];
                let mut sc = dg[d] * h;
                for k in 0..3 {
                    sc = g1[k].mul_add(da[k], sc);
                    sc = g2[k].mul_add(db[k], sc);
                }
                // −f (dA × r2 + r1 × dB) = f r2 × dA + dB × f r1
                let x = c[0].mul_add(sc, ou.d[d]);
                let x = fr2[1].mul_add(da[2], nr2[2].mul_add(da[1], x));
                ou.d[d] = fr1[2].mul_add(db[1], nr1[1].mul_add(db[2], x));
                let y = c[1].mul_add(sc, ov.d[d]);
                let y = fr2[2].mul_add(da[0], nr2[0].mul_add(da[2], y));
                ov.d[d] = fr1[0].mul_add(db[2], nr1[2].mul_add(db[0], y));
                let z = c[2].mul_add(sc, ow.d[d]);
                let z = fr2[0].mul_add(da[1], nr2[1].mul_add(da[0], z));
                ow.d[d] = fr1[1].mul_add(db[0], nr1[0].mul_add(db[1], z));
            }
        }
    }
}

/// Add one pair's point-motion matrix `c ⊗ (g∇_r1 h + g∇_r2 h) + [f r0]×` (row-major)
/// to `jac`, given `g1 = −g∇_r1 h`, `g2 = −g∇_r2 h`.
#[inline(always)]
fn add_point_motion(jac: &mut [f64; 9], c: [f64; 3], g1: [f64; 3], g2: [f64; 3], f: f64, r0: [f64; 3]) {
    let gp = [-(g1[0] + g2[0]), -(g1[1] + g2[1]), -(g1[2] + g2[2])];
    let fr0 = [f * r0[0], f * r0[1], f * r0[2]];
    for (row, ck) in c.iter().enumerate() {
        for col in 0..3 {
            jac[3 * row + col] += ck * gp[col];
        }
    }
    jac[1] -= fr0[2];
    jac[2] += fr0[1];
    jac[3] += fr0[2];
    jac[5] -= fr0[0];
    jac[6] -= fr0[1];
    jac[7] += fr0[0];
}

/// Points per block of the lattice kernel: its per-vertex matrices for a block stay
/// in cache (about 0.3 MB for the paper case's wake).
const BLOCK: usize = 8;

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
struct BlockScratch {
    jv: Vec<[[f64; BLOCK]; 9]>,
    kv: Vec<[[f64; BLOCK]; 3]>,
    c: Vec<f64>,
}

/// The tangent kernel for lattice sets in one vertex form (from [`LATTICE_FROM`]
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
fn tangent_kernel_lattice<const N: usize>(
    form: &VertexForm<N>,
    p: [&[Tangent<N>]; 3],
    core2: f64,
    out: [&mut [Tangent<N>]; 3],
    jacobian: &mut [[f64; 9]],
    scratch: &mut BlockScratch,
) {
    vectorized(
        #[inline(always)]
        || lattice_blocks(form, p, core2, out, jacobian, scratch),
    );
}

/// [`tangent_kernel_lattice`]'s work, inlined into [`vectorized`]'s variants.
#[inline(always)]
fn lattice_blocks<const N: usize>(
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
            lattice_lanes(&p, [a, b, [g, core2, ysign]], ka, kb, &mut kv[seg.slot], &mut sums);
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

/// One segment against a block of points, straight-line code over the lanes
/// (vectorised: the block's sums are a local of the caller, the second vertex's and
/// the circulation's are copied in and out, so that nothing written but `ka` may
/// alias; inlined, the function's arguments would not say so): the terms of `pair_terms`
/// (zero where `pair` gives `None`, for finite inputs), added to the point-motion
/// matrices and velocities, the two ends' matrices `ka`, `kb` and the circulation's
/// `kk`.
/// `segment` is `[A, B, [Γ/(4π), δ², ±1 (−1 for an image)]]`.
#[inline(always)]
fn lattice_lanes(
    p: &[[f64; BLOCK]; 3],
    [a, bb, [g, core2, ysign]]: [[f64; 3]; 3],
    ka: &mut [[f64; BLOCK]; 9],
    kb: &mut [[f64; BLOCK]; 9],
    kk: &mut [[f64; BLOCK]; 3],
    sums: &mut BlockSums,
) {
    // Local copies of the second vertex's and the circulation's sums: the compiled
    // variant (inlined, so without the arguments' no-alias promise) then sees that
    // nothing it writes but `ka` can alias, and vectorises.
    let (out_b, out_k) = (kb, kk);
    let (mut lb, mut lk) = (*out_b, *out_k);
    let (kb, kk) = (&mut lb, &mut lk);
    let two_core = 2.0 * core2;
    let r0 = [bb[0] - a[0], bb[1] - a[1], bb[2] - a[2]];
    let core = core2 * (r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]);
    for l in 0..BLOCK {
        // A pair that does not count has h = f = g1 = g2 = 0 (pair_terms): it adds zero.
        let (_, Pair { r1, r2, h, f, g1, g2, c }) =
            pair_terms([p[0][l], p[1][l], p[2][l]], a, bb, r0, core, two_core, g);
        // The point's motion: c ⊗ (g∇_r1 h + g∇_r2 h) + [f r0]× (add_point_motion's).
        let gp = [g1[0] + g2[0], g1[1] + g2[1], g1[2] + g2[2]];
        let fr0 = [f * r0[0], f * r0[1], f * r0[2]];
        let jac = &mut sums.jac;
        for row in 0..3 {
            for col in 0..3 {
                jac[3 * row + col][l] = c[row].mul_add(gp[col], jac[3 * row + col][l]);
            }
        }
        jac[1][l] -= fr0[2];
        jac[2][l] += fr0[1];
        jac[3][l] += fr0[2];
        jac[5][l] -= fr0[0];
        jac[6][l] -= fr0[1];
        jac[7][l] += fr0[0];
        let hk = h * FOUR_PI_INV;
        for row in 0..3 {
            sums.val[row][l] = f.mul_add(c[row], sums.val[row][l]);
            kk[row][l] = hk.mul_add(c[row], kk[row][l]);
        }
        // The ends: c ⊗ q + [r]× with q = −g∇_r1 h, r = f r2 at A and q = −g∇_r2 h,
        // r = −f r1 at B; the y column times ysign. Stored column by column (entry
        // `3 col + row`): a column is the product's.
        let at_a = ([-g1[0], -ysign * g1[1], -g1[2]], [f * r2[0], f * r2[1], f * r2[2]]);
        let at_b = ([-g2[0], -ysign * g2[1], -g2[2]], [-f * r1[0], -f * r1[1], -f * r1[2]]);
        for (m, (q, r)) in [(&mut *ka, at_a), (&mut *kb, at_b)] {
            let ry = [ysign * r[0], ysign * r[2]];
            m[0][l] = c[0].mul_add(q[0], m[0][l]);
            m[1][l] = c[1].mul_add(q[0], m[1][l] + r[2]);
            m[2][l] = c[2].mul_add(q[0], m[2][l] - r[1]);
            m[3][l] = c[0].mul_add(q[1], m[3][l] - ry[1]);
            m[4][l] = c[1].mul_add(q[1], m[4][l]);
            m[5][l] = c[2].mul_add(q[1], m[5][l] + ry[0]);
            m[6][l] = c[0].mul_add(q[2], m[6][l] + r[1]);
            m[7][l] = c[1].mul_add(q[2], m[7][l] - r[0]);
            m[8][l] = c[2].mul_add(q[2], m[8][l]);
        }
    }
    (*out_b, *out_k) = (lb, lk);
}

/// The serial tangent kernel for few directions (below [`FACTOR_FROM`]): outer loop
/// over segments (each segment's tangents are read once per block of points), inner
/// over points, innermost over the directions, each pair contracted with
/// `dr1 = dP − dA`, `dr2 = dP − dB` in full.
#[inline(always)]
fn tangent_kernel_pairwise<const N: usize>(
    segs: &Segments<Tangent<N>>,
    [px, py, pz]: [&[Tangent<N>]; 3],
    core2: f64,
    [u, v, w]: [&mut [Tangent<N>]; 3],
) {
    let n = px.len();
    let (py, pz, u, v, w) = (&py[..n], &pz[..n], &mut u[..n], &mut v[..n], &mut w[..n]);
    let two_core = 2.0 * core2;
    for s in 0..segs.len() {
        let (a, b) = ([segs.ax[s], segs.ay[s], segs.az[s]], [segs.bx[s], segs.by[s], segs.bz[s]]);
        let g = segs.gamma[s].v * FOUR_PI_INV;
        let dg = segs.gamma[s].d.map(|x| x * FOUR_PI_INV);
        let r0 = [b[0].v - a[0].v, b[1].v - a[1].v, b[2].v - a[2].v];
        let core = core2 * (r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]);
        for i in 0..n {
            let p = [&px[i], &py[i], &pz[i]];
            let Some(Pair { r1, r2, h, f, g1, g2, c }) = pair(
                [p[0].v, p[1].v, p[2].v],
                [a[0].v, a[1].v, a[2].v],
                [b[0].v, b[1].v, b[2].v],
                r0,
                core,
                two_core,
                g,
            ) else {
                continue;
            };
            let (ou, ov, ow) = (&mut u[i], &mut v[i], &mut w[i]);
            ou.v += f * c[0];
            ov.v += f * c[1];
            ow.v += f * c[2];
            for d in 0..N {
                let dr1 = [p[0].d[d] - a[0].d[d], p[1].d[d] - a[1].d[d], p[2].d[d] - a[2].d[d]];
                let dr2 = [p[0].d[d] - b[0].d[d], p[1].d[d] - b[1].d[d], p[2].d[d] - b[2].d[d]];
                let sc = dg[d] * h
                    + g1[0] * dr1[0]
                    + g1[1] * dr1[1]
                    + g1[2] * dr1[2]
                    + g2[0] * dr2[0]
                    + g2[1] * dr2[1]
                    + g2[2] * dr2[2];
                // dr1 × r2 + r1 × dr2
                let x = [
                    dr1[1] * r2[2] - dr1[2] * r2[1] + r1[1] * dr2[2] - r1[2] * dr2[1],
                    dr1[2] * r2[0] - dr1[0] * r2[2] + r1[2] * dr2[0] - r1[0] * dr2[2],
                    dr1[0] * r2[1] - dr1[1] * r2[0] + r1[0] * dr2[1] - r1[1] * dr2[0],
                ];
                ou.d[d] += c[0] * sc + f * x[0];
                ov.d[d] += c[1] * sc + f * x[1];
                ow.d[d] += c[2] * sc + f * x[2];
            }
        }
    }
}

/// Add each point's summed point-motion matrix times its own tangents.
#[inline(always)]
fn apply_point_motion<const N: usize>(
    [px, py, pz]: [&[Tangent<N>]; 3],
    jacobian: &[[f64; 9]],
    [u, v, w]: [&mut [Tangent<N>]; 3],
) {
    for (i, j) in jacobian.iter().enumerate() {
        let (x, y, z) = (&px[i].d, &py[i].d, &pz[i].d);
        let (ou, ov, ow) = (&mut u[i], &mut v[i], &mut w[i]);
        for d in 0..N {
            ou.d[d] = j[0].mul_add(x[d], j[1].mul_add(y[d], j[2].mul_add(z[d], ou.d[d])));
            ov.d[d] = j[3].mul_add(x[d], j[4].mul_add(y[d], j[5].mul_add(z[d], ov.d[d])));
            ow.d[d] = j[6].mul_add(x[d], j[7].mul_add(y[d], j[8].mul_add(z[d], ow.d[d])));
        }
    }
}
