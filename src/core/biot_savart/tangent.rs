//! The direct method's Biot–Savart kernels: the value and its derivatives along every
//! direction of a [`Tangent`], pairwise, factored through the point-motion matrices,
//! and for lattice sets summed per vertex (formulas at [`add_induced_tangent`]).

use super::lattice::{BlockScratch, tangent_kernel_lattice, vertex_forms};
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
pub(super) struct Pair {
    pub(super) r1: [f64; 3],
    pub(super) r2: [f64; 3],
    pub(super) h: f64,
    pub(super) f: f64,
    pub(super) g1: [f64; 3],
    pub(super) g2: [f64; 3],
    pub(super) c: [f64; 3],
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
pub(super) fn pair_terms(
    p: [f64; 3],
    a: [f64; 3],
    b: [f64; 3],
    r0: [f64; 3],
    core: f64,
    two_core: f64,
    g: f64,
) -> (bool, Pair) {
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
pub(super) const BLOCK: usize = 8;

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
