//! Biot–Savart law for straight vortex segments (paper Eq 18), with a regularised core.
//!
//! A segment from `A` to `B` of circulation `Γ` induces at `P`, with `r1 = P − A`,
//! `r2 = P − B`, `r0 = B − A`,
//!
//! ```text
//! u = Γ/(4π) · (|r1| + |r2|) (r1 × r2) / ( |r1||r2| (|r1||r2| + r1·r2) + δ² |r0|² )
//! ```
//!
//! With `δ = 0` this is exactly the classical form
//! `Γ/(4π) (r1×r2)/|r1×r2|² · r0·(r1/|r1| − r2/|r2|)` (multiply numerator and
//! denominator by `|r1||r2| − r1·r2` and use `|r1×r2|² = |r1|²|r2|² − (r1·r2)²`);
//! it needs two square roots and one division per pair. The core term `δ²|r0|²`
//! (van Garrel 2003, "Development of a wind turbine aerodynamics simulation module",
//! ECN-C--03-079, Eq 43) is smooth in every input, so the kernel stays differentiable
//! for the sensitivity analysis; at perpendicular distance `h` from the middle of a long
//! segment it reduces the velocity by a factor of about `h²/(h² + δ²)`. A point on a
//! segment's own end (a wake corner evaluating the segments that meet there) gets
//! exactly zero, since `r1 × r2 = 0`.
//!
//! Performance (docs/performance.md): inputs are structure-of-arrays; the inner loop
//! runs over target points, each owning its accumulators, so it vectorises; rayon
//! splits the targets into chunks for large problems. The kernels are compiled three
//! times, for AVX-512 (x86-64-v4), for AVX2 with FMA (v3) and for baseline x86-64, and
//! `vectorized` picks one at run time (pulp's dispatch): the binary runs on any
//! x86-64 machine and uses the widest vectors it has. The variants give the same bits:
//! no variant reassociates or fuses an operation the source does not (`mul_add` is a
//! fused multiply-add in each, by instruction or in software).

use super::real::Real;
use super::sensitivity::tangent::Tangent;
use super::vec3::Vec3;
use rayon::prelude::*;

/// Straight vortex segments, structure-of-arrays.
#[derive(Clone, Debug)]
pub struct Segments<T> {
    ax: Vec<T>,
    ay: Vec<T>,
    az: Vec<T>,
    bx: Vec<T>,
    by: Vec<T>,
    bz: Vec<T>,
    gamma: Vec<T>,
    /// Each segment's end vertices, numbered per set across the lattices pushed into
    /// it (see [`Segments::push_lattice_edge`]); `[0, 0]` for a plain [`Segments::push`].
    ends: Vec<[u32; 2]>,
    /// Whether segment `k` is a mirror image: its ends are the images in y = 0 of the
    /// vertices `ends[k]`, and it shares the circulation of segment `k − 1`.
    image: Vec<bool>,
    /// Vertices numbered so far: the next lattice's first vertex.
    vertices: u32,
    /// Whether some segment came from a plain push (no vertices recorded).
    loose: bool,
}

default_without_bound!(Segments { ax, ay, az, bx, by, bz, gamma, ends, image, vertices, loose });

impl<T: Real> Segments<T> {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }
    /// Remove all segments, keeping the storage.
    pub fn clear(&mut self) {
        for v in [&mut self.ax, &mut self.ay, &mut self.az, &mut self.bx, &mut self.by, &mut self.bz, &mut self.gamma] {
            v.clear();
        }
        self.ends.clear();
        self.image.clear();
        self.vertices = 0;
        self.loose = false;
    }
    /// Number of segments.
    pub fn len(&self) -> usize {
        self.gamma.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.gamma.is_empty()
    }
    /// Add the segment `a -> b` of circulation `gamma` (m²/s).
    pub fn push(&mut self, a: Vec3<T>, b: Vec3<T>, gamma: T) {
        self.push_with_ends(a, b, gamma, [0, 0], false);
        self.loose = true;
    }
    /// Number `count` new vertices (a lattice's nodes) and return the first one's
    /// number, for [`Segments::push_lattice_edge`].
    pub fn begin_lattice(&mut self, count: usize) -> u32 {
        let first = self.vertices;
        match u32::try_from(count).ok().and_then(|c| first.checked_add(c)) {
            Some(next) => self.vertices = next,
            // Past 2^32 vertices the numbers would repeat: the set is kernelled as
            // plain segments.
            None => self.loose = true,
        }
        first
    }
    /// Add the lattice edge from vertex `ia` at `a` to vertex `ib` at `b` and, if
    /// `mirror`, its image in y = 0 (as [`Segments::push_mirrored`]). Recording the
    /// vertices lets the tangent kernel sum each target point's sensitivity to a
    /// vertex over the segments that meet there before contracting it with the
    /// vertex's tangents (see [`add_induced_tangent`]).
    pub fn push_lattice_edge(&mut self, a: Vec3<T>, b: Vec3<T>, gamma: T, [ia, ib]: [u32; 2], mirror: bool) {
        debug_assert!(self.loose || (ia < self.vertices && ib < self.vertices), "vertex {ia} or {ib} not numbered");
        self.push_with_ends(a, b, gamma, [ia, ib], false);
        if mirror {
            self.push_with_ends(b.mirror_y(), a.mirror_y(), gamma, [ib, ia], true);
        }
    }
    fn push_with_ends(&mut self, a: Vec3<T>, b: Vec3<T>, gamma: T, ends: [u32; 2], image: bool) {
        self.ends.push(ends);
        self.image.push(image);
        self.ax.push(a.x);
        self.ay.push(a.y);
        self.az.push(a.z);
        self.bx.push(b.x);
        self.by.push(b.y);
        self.bz.push(b.z);
        self.gamma.push(gamma);
    }
    /// Move the first `k` segments into `front` (replacing its contents).
    pub fn split_front_into(&mut self, k: usize, front: &mut Segments<T>) {
        front.clear();
        for (dst, src) in [
            (&mut front.ax, &mut self.ax),
            (&mut front.ay, &mut self.ay),
            (&mut front.az, &mut self.az),
            (&mut front.bx, &mut self.bx),
            (&mut front.by, &mut self.by),
            (&mut front.bz, &mut self.bz),
            (&mut front.gamma, &mut self.gamma),
        ] {
            dst.extend(src.drain(..k));
        }
        front.ends.extend(self.ends.drain(..k));
        front.image.extend(self.image.drain(..k));
        debug_assert!(self.image.first() != Some(&true), "an image split from its segment");
        front.vertices = self.vertices;
        front.loose = self.loose;
    }
    /// Start point of segment `k`.
    pub fn a(&self, k: usize) -> Vec3<T> {
        Vec3::new(self.ax[k], self.ay[k], self.az[k])
    }
    /// End point of segment `k`.
    pub fn b(&self, k: usize) -> Vec3<T> {
        Vec3::new(self.bx[k], self.by[k], self.bz[k])
    }
    /// Circulation of segment `k`.
    pub fn gamma(&self, k: usize) -> T {
        self.gamma[k]
    }
    /// Add `a -> b` and, if `mirror`, its image in y = 0. Reflection reverses the
    /// sense of rotation, so the image runs `b' -> a'` with the same circulation.
    pub fn push_mirrored(&mut self, a: Vec3<T>, b: Vec3<T>, gamma: T, mirror: bool) {
        self.push(a, b, gamma);
        if mirror {
            self.push(b.mirror_y(), a.mirror_y(), gamma);
        }
    }
}

/// Target points, structure-of-arrays.
#[derive(Clone, Debug)]
pub struct Points<T> {
    /// X coordinates.
    pub x: Vec<T>,
    /// Y coordinates.
    pub y: Vec<T>,
    /// Z coordinates.
    pub z: Vec<T>,
}

default_without_bound!(Points { x, y, z });

impl<T: Real> Points<T> {
    /// Remove all points, keeping the storage.
    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
    }
    /// Add a point.
    pub fn push(&mut self, p: Vec3<T>) {
        self.x.push(p.x);
        self.y.push(p.y);
        self.z.push(p.z);
    }
    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Replace the contents by `pts`.
    pub fn assign(&mut self, pts: &[Vec3<T>]) {
        self.clear();
        for &p in pts {
            self.push(p);
        }
    }
}

/// Velocities at target points, structure-of-arrays (m/s).
#[derive(Clone, Debug)]
pub struct Velocities<T> {
    /// X components.
    pub u: Vec<T>,
    /// Y components.
    pub v: Vec<T>,
    /// Z components.
    pub w: Vec<T>,
}

default_without_bound!(Velocities { u, v, w });

impl<T: Real> Velocities<T> {
    /// Resize to `n` zeros.
    pub fn zeroed(&mut self, n: usize) {
        let z = T::from_f64(0.0);
        for c in [&mut self.u, &mut self.v, &mut self.w] {
            c.clear();
            c.resize(n, z);
        }
    }
    /// The velocity at point `i`.
    #[inline]
    pub fn get(&self, i: usize) -> Vec3<T> {
        Vec3::new(self.u[i], self.v[i], self.w[i])
    }
}

/// Velocity induced at `p` by one segment `a -> b` of circulation `gamma`, with core
/// radius squared `core2` (m²).
#[inline(always)]
pub fn segment_velocity<T: Real>(p: Vec3<T>, a: Vec3<T>, b: Vec3<T>, gamma: T, core2: T) -> Vec3<T> {
    let r0 = b - a;
    let r1 = p - a;
    let r2 = p - b;
    let zero = T::from_f64(0.0);
    let r1n = norm_from_squared(r1.dot(r1), zero);
    let r2n = norm_from_squared(r2.dot(r2), zero);
    let c = r1.cross(r2);
    let den = r1n * r2n * (r1n * r2n + r1.dot(r2)) + core2 * r0.dot(r0);
    let f =
        if den > T::from_f64(TINY) { gamma * T::from_f64(FOUR_PI_INV) * (r1n + r2n) / den } else { T::from_f64(0.0) };
    c * f
}

/// `sqrt(sq)`, with an exact zero (and a zero derivative) for a point on a segment's
/// own end: the velocity there is zero and smooth (the core), but the square root's
/// derivative at zero is infinite and would turn a dual number's tangent into NaN.
#[inline(always)]
fn norm_from_squared<T: Real>(sq: T, zero: T) -> T {
    if sq > zero { sq.sqrt() } else { zero }
}

const FOUR_PI_INV: f64 = 0.25 / std::f64::consts::PI;
/// Denominators below this (m⁴) mean the point sits on the segment with no core: no
/// velocity (the classical convention for a singular self-influence).
const TINY: f64 = 1e-300;

/// Run `f` compiled for the widest instruction set this CPU has: AVX-512
/// (x86-64-v4), AVX2 with FMA (v3), or baseline x86-64 (pulp's run-time dispatch,
/// detected once). Only what is inlined into `f` is compiled for the chosen set, so
/// the kernels called inside are `#[inline(always)]`.
#[inline(always)]
fn vectorized<R>(f: impl FnOnce() -> R) -> R {
    struct Op<F>(F);
    impl<R, F: FnOnce() -> R> pulp::WithSimd for Op<F> {
        type Output = R;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) -> R {
            (self.0)()
        }
    }
    arch().dispatch(Op(f))
}

/// The instruction set the kernels run with, detected once; `FLAPWING_SIMD=generic`
/// in the environment forces the baseline code (to compare the variants).
fn arch() -> pulp::Arch {
    static ARCH: std::sync::OnceLock<pulp::Arch> = std::sync::OnceLock::new();
    *ARCH.get_or_init(|| match std::env::var("FLAPWING_SIMD").as_deref() {
        Ok("generic") => pulp::Arch::Scalar,
        _ => pulp::Arch::new(),
    })
}

/// The instruction set the Biot–Savart kernels run with: `"x86-64-v4 (AVX-512)"`,
/// `"x86-64-v3 (AVX2, FMA)"`, or `"generic"` (baseline code).
pub fn instruction_set() -> &'static str {
    struct Which;
    impl pulp::WithSimd for Which {
        type Output = &'static str;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) -> &'static str {
            match std::any::type_name::<S>().rsplit("::").next() {
                Some("V4") => "x86-64-v4 (AVX-512)",
                Some("V3") => "x86-64-v3 (AVX2, FMA)",
                _ => "generic",
            }
        }
    }
    arch().dispatch(Which)
}

/// Fewest points per rayon task: below this the per-segment loop overhead dominates.
const MIN_CHUNK: usize = 16;
/// Work (segment–point pairs) below which one thread does it all.
const SERIAL_PAIRS: usize = 20_000;

/// Add the velocity that `segs` induce at `pts` into `out` (which must have
/// `pts.len()` entries). Runs in parallel over chunks of points when the work is large.
pub fn add_induced<T: Real>(segs: &Segments<T>, pts: &Points<T>, core2: T, out: &mut Velocities<T>) {
    add_induced_sets(&[segs], pts, core2, out);
}

/// [`add_induced`] for several segment sets in one pass over the points (one parallel
/// dispatch, each chunk's accumulators stay in cache across the sets). Each point's
/// sum runs over the sets and segments in the same order whatever the chunking, so
/// the result is bit-for-bit independent of the number of threads.
pub fn add_induced_sets<T: Real>(sets: &[&Segments<T>], pts: &Points<T>, core2: T, out: &mut Velocities<T>) {
    T::add_induced_sets(sets, pts, core2, out);
}

/// [`add_induced_sets`] in `T`'s own arithmetic (for `f64` the production kernel, for
/// a dual number the whole-simulation reference).
pub fn add_induced_sets_generic<T: Real>(sets: &[&Segments<T>], pts: &Points<T>, core2: T, out: &mut Velocities<T>) {
    let n = pts.len();
    debug_assert_eq!(out.u.len(), n);
    let pairs = n * sets.iter().map(|s| s.len()).sum::<usize>();
    if pairs < SERIAL_PAIRS {
        vectorized(
            #[inline(always)]
            || {
                for segs in sets {
                    kernel(segs, &pts.x, &pts.y, &pts.z, core2, &mut out.u, &mut out.v, &mut out.w);
                }
            },
        );
        return;
    }
    // About four tasks per thread, in whole SIMD widths.
    let tasks = 4 * rayon::current_num_threads();
    let chunk = (n.div_ceil(tasks).div_ceil(8) * 8).max(MIN_CHUNK);
    out.u.par_chunks_mut(chunk).zip(out.v.par_chunks_mut(chunk)).zip(out.w.par_chunks_mut(chunk)).enumerate().for_each(
        |(k, ((u, v), w))| {
            let r = k * chunk..(k * chunk + u.len());
            vectorized(
                #[inline(always)]
                || {
                    for segs in sets {
                        kernel(segs, &pts.x[r.clone()], &pts.y[r.clone()], &pts.z[r.clone()], core2, u, v, w);
                    }
                },
            );
        },
    );
}

/// The serial kernel: outer loop over segments, inner (vectorised) loop over points,
/// each point owning its accumulator. (Holding a block of points in registers while
/// looping over segments measured slower here: the leftover points run scalar.)
/// Inlined into [`vectorized`]'s variants.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn kernel<T: Real>(segs: &Segments<T>, px: &[T], py: &[T], pz: &[T], core2: T, u: &mut [T], v: &mut [T], w: &mut [T]) {
    let n = px.len();
    let (px, py, pz) = (&px[..n], &py[..n], &pz[..n]);
    let (u, v, w) = (&mut u[..n], &mut v[..n], &mut w[..n]);
    let tiny = T::from_f64(TINY);
    let zero = T::from_f64(0.0);
    for s in 0..segs.len() {
        let (ax, ay, az) = (segs.ax[s], segs.ay[s], segs.az[s]);
        let (bx, by, bz) = (segs.bx[s], segs.by[s], segs.bz[s]);
        let g = segs.gamma[s] * T::from_f64(FOUR_PI_INV);
        let (r0x, r0y, r0z) = (bx - ax, by - ay, bz - az);
        let core = core2 * (r0x * r0x + r0y * r0y + r0z * r0z);
        for i in 0..n {
            let (r1x, r1y, r1z) = (px[i] - ax, py[i] - ay, pz[i] - az);
            let (r2x, r2y, r2z) = (px[i] - bx, py[i] - by, pz[i] - bz);
            let r1n = norm_from_squared(r1x * r1x + r1y * r1y + r1z * r1z, zero);
            let r2n = norm_from_squared(r2x * r2x + r2y * r2y + r2z * r2z, zero);
            let r12 = r1n * r2n;
            let den = r12 * (r12 + r1x * r2x + r1y * r2y + r1z * r2z) + core;
            let f = if den > tiny { g * (r1n + r2n) / den } else { zero };
            u[i] += f * (r1y * r2z - r1z * r2y);
            v[i] += f * (r1z * r2x - r1x * r2z);
            w[i] += f * (r1x * r2y - r1y * r2x);
        }
    }
}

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
const FACTOR_FROM: usize = 8;

/// From this many directions on, lattice sets take the vertex form (measured on whole
/// gradients: at 2 directions 1.5x faster than the pairwise kernel, at 1 no
/// different).
const LATTICE_FROM: usize = 2;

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
struct VertexForm<const N: usize> {
    /// The sets' indices among the kernel's sets.
    sets: Vec<usize>,
    /// Their segments, contiguous for the block loop.
    segments: Vec<FormSegment>,
    /// Each vertex number's local index (`usize::MAX` where unused).
    local: Vec<usize>,
    /// Tangents of each vertex's x, y, z (the vertex itself, not its image).
    dv: Vec<[[f64; N]; 3]>,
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
fn vertex_forms<const N: usize>(sets: &[&Segments<Tangent<N>>]) -> (Vec<VertexForm<N>>, Vec<usize>) {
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

#[cfg(test)]
mod tests {
    //! Kernel identities (docs/method.md, "The validation ladder", first rung).
    use super::*;
    use std::f64::consts::PI;

    fn v3(x: f64, y: f64, z: f64) -> Vec3<f64> {
        Vec3::new(x, y, z)
    }

    /// A long straight segment approaches the infinite line: |u| = Γ/(2πh) (Katz &
    /// Plotkin, Low-Speed Aerodynamics, Eq 2.68 with both angles → 0, π). Half-length
    /// 1e4 h: the finite-length error is below 1e-8 relative.
    #[test]
    fn long_segment_matches_infinite_line() {
        let h = 0.3;
        let u = segment_velocity(v3(0.0, 0.0, h), v3(-3e3, 0.0, 0.0), v3(3e3, 0.0, 0.0), 2.0, 0.0);
        let exact = 2.0 / (2.0 * PI * h);
        // r0 along +x, P above: (r1 × r2) points along −y by the right-hand rule.
        assert!((u.y + exact).abs() < 1e-8 * exact, "{u:?} vs {exact}");
        assert!(u.x.abs() < 1e-12 && u.z.abs() < 1e-12);
    }

    /// Finite segment against the angle form Γ/(4πh)(cos β1 − cos β2) (K&P Eq 2.68).
    #[test]
    fn finite_segment_matches_angle_form() {
        let (a, b, p) = (v3(0.0, 0.0, 0.0), v3(1.0, 0.0, 0.0), v3(0.2, 0.5, 0.0));
        let h = 0.5;
        let cos1 = 0.2 / (0.2f64 * 0.2 + 0.25).sqrt();
        let cos2 = -0.8 / (0.8f64 * 0.8 + 0.25).sqrt();
        let exact = (cos1 - cos2) / (4.0 * PI * h);
        let u = segment_velocity(p, a, b, 1.0, 0.0);
        assert!((u.z - exact).abs() < 1e-14, "{} vs {exact}", u.z);
    }

    /// A square ring of side L induces 2√2 Γ/(πL) at its centre, along its normal
    /// (four segments of Eq 2.68 with β = 45°, 135°).
    #[test]
    fn square_ring_centre() {
        let l = 0.7;
        let c = [v3(0.0, 0.0, 0.0), v3(l, 0.0, 0.0), v3(l, l, 0.0), v3(0.0, l, 0.0)];
        let mut segs = Segments::new();
        for k in 0..4 {
            segs.push(c[k], c[(k + 1) % 4], 1.0);
        }
        let mut pts = Points::default();
        pts.push(v3(l / 2.0, l / 2.0, 0.0));
        let mut out = Velocities::default();
        out.zeroed(1);
        add_induced(&segs, &pts, 0.0, &mut out);
        let exact = 2.0 * 2f64.sqrt() / (PI * l);
        assert!((out.w[0] - exact).abs() < 1e-13 * exact, "{} vs {exact}", out.w[0]);
    }

    /// The image of a segment is its mirror with reversed direction: the y-velocity
    /// of a segment and its image cancels on the symmetry plane, the x and z add.
    #[test]
    fn mirror_image_keeps_symmetry_plane_free_of_crossflow() {
        let mut segs = Segments::new();
        segs.push_mirrored(v3(0.1, 0.3, 0.2), v3(0.9, 0.7, -0.1), 1.3, true);
        let mut pts = Points::default();
        pts.push(v3(0.4, 0.0, 0.5));
        let mut out = Velocities::default();
        out.zeroed(1);
        add_induced(&segs, &pts, 0.0, &mut out);
        assert!(out.v[0].abs() < 1e-15, "crossflow {}", out.v[0]);
        assert!(out.u[0].abs() > 1e-3 || out.w[0].abs() > 1e-3);
    }

    /// The parallel path and the serial kernel agree bit for bit (each point's sum
    /// runs over segments in the same order).
    #[test]
    fn parallel_equals_serial() {
        let mut segs = Segments::new();
        for k in 0..200 {
            let t = k as f64 * 0.1;
            segs.push(
                v3(t.cos(), t.sin(), 0.1 * t),
                v3((t + 0.1).cos(), (t + 0.1).sin(), 0.1 * t + 0.01),
                0.5 + 0.01 * t,
            );
        }
        let mut pts = Points::default();
        for k in 0..300 {
            let t = k as f64 * 0.037;
            pts.push(v3(0.5 * t.sin(), 0.3 * t.cos(), 0.05 * t));
        }
        let mut par = Velocities::default();
        par.zeroed(pts.len());
        add_induced(&segs, &pts, 1e-4, &mut par);
        let mut ser = Velocities::default();
        ser.zeroed(pts.len());
        kernel(&segs, &pts.x, &pts.y, &pts.z, 1e-4, &mut ser.u, &mut ser.v, &mut ser.w);
        assert_eq!(par.u, ser.u);
        assert_eq!(par.w, ser.w);
    }

    /// A value with made-up, smooth tangents (`salt` tells the coordinates apart).
    fn test_tangent<const N: usize>(v: f64, salt: f64) -> Tangent<N> {
        let mut x = Tangent::<N>::constant(v);
        x.d = std::array::from_fn(|d| ((d as f64 + 1.0) * v + salt).sin());
        x
    }

    /// A curved `rows` x `cols` lattice moving along every direction, and its rings'
    /// circulations.
    fn test_lattice<const N: usize>(rows: usize, cols: usize) -> (Vec<Vec3<Tangent<N>>>, Vec<Tangent<N>>) {
        let t = test_tangent::<N>;
        let corners = (0..rows * cols)
            .map(|k| {
                let (i, j) = ((k / cols) as f64, (k % cols) as f64);
                Vec3::new(t(0.3 * i + 0.02 * j, 0.0), t(0.25 * j + 0.1, 1.0), t(0.05 * (i * j).sin(), 2.0))
            })
            .collect();
        let gamma = (0..(rows - 1) * (cols - 1)).map(|k| t(0.4 + 0.1 * k as f64, 3.0)).collect();
        (corners, gamma)
    }

    /// The tangent kernel gives the same bits on 1 and on 3 threads (chunks of 32 and
    /// 16 points, and the points' blocks with them): a lattice with images and enough
    /// pairs to split the points. (It passes with the chunks not rounded to whole
    /// blocks, too: faer sums every row of the product in the same order.)
    #[test]
    fn tangent_kernel_does_not_depend_on_thread_count() {
        use crate::core::lattice::push_lattice_segments;
        const N: usize = 9;
        let (rows, cols) = (8, 9);
        let t = test_tangent::<N>;
        let (corners, gamma) = test_lattice::<N>(rows, cols);
        let (mut span, mut chord) = (Segments::new(), Segments::new());
        push_lattice_segments(&corners, &gamma, rows, cols, true, Some(&mut span), Some(&mut chord));
        let mut pts = Points::default();
        for k in 0..101 {
            let x = k as f64;
            pts.push(Vec3::new(t(0.03 * x - 0.2, 4.0), t(0.02 * x - 0.6, 5.0), t(0.2 + 0.001 * x, 6.0)));
        }
        assert!(pts.len() * (span.len() + chord.len()) * (1 + N / 4) >= SERIAL_PAIRS, "several chunks");
        let on = |threads: usize| {
            let mut out = Velocities::default();
            out.zeroed(pts.len());
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
            pool.install(|| add_induced_tangent(&[&span, &chord], &pts, 1e-3, &mut out));
            out
        };
        let (one, three) = (on(1), on(3));
        for i in 0..pts.len() {
            for (a, b) in [(&one.u[i], &three.u[i]), (&one.v[i], &three.v[i]), (&one.w[i], &three.w[i])] {
                assert_eq!(a.v.to_bits(), b.v.to_bits(), "point {i} value");
                assert!(a.d.iter().zip(&b.d).all(|(x, y)| x.to_bits() == y.to_bits()), "point {i} tangents");
            }
        }
    }

    /// The hand-derived kernel derivatives (Eqs 18–19) against forward-mode dual
    /// numbers of the value kernel, one direction at a time: points, both ends and the
    /// circulation all moving, with and without a core, including a point on a
    /// segment's end (zero velocity, the `r/|r|` convention) and one inside the core.
    /// 1e-10 relative: both are exact up to roundoff in different operation orders.
    /// Three directions run the pairwise kernel, nine the factored one.
    #[test]
    fn tangent_kernel_matches_dual_numbers() {
        const { assert!(3 < FACTOR_FROM && 9 >= FACTOR_FROM) };
        tangent_kernel_matches_dual_numbers_along::<3>();
        tangent_kernel_matches_dual_numbers_along::<9>();
    }

    fn tangent_kernel_matches_dual_numbers_along<const N: usize>() {
        use num_dual::Dual64;
        let seg = |k: usize| {
            let t = k as f64 * 0.37;
            (v3(t.cos(), t.sin(), 0.1 * t), v3((t + 0.4).cos(), (t + 0.3).sin(), 0.1 * t - 0.05), 0.5 + 0.1 * t)
        };
        let pt = |k: usize| {
            let t = k as f64 * 0.23;
            v3(0.5 * t.sin(), 0.3 * t.cos(), 0.05 * t)
        };
        // Tangent along direction d of every input: a smooth made-up field.
        let dir = |d: usize, x: f64, salt: f64| ((d as f64 + 1.0) * x + salt).sin();
        let lift = |x: Vec3<f64>, salt: f64| {
            let c = |v: f64, s: f64| {
                let mut t = Tangent::<N>::constant(v);
                for d in 0..N {
                    t.d[d] = dir(d, v, s);
                }
                t
            };
            Vec3::new(c(x.x, salt), c(x.y, salt + 1.0), c(x.z, salt + 2.0))
        };
        let lift_dual = |x: Vec3<f64>, salt: f64, d: usize| {
            let c = |v: f64, s: f64| Dual64::new(v, dir(d, v, s));
            Vec3::new(c(x.x, salt), c(x.y, salt + 1.0), c(x.z, salt + 2.0))
        };
        for core2 in [0.0, 1e-3] {
            let (mut segs, mut pts) = (Segments::<Tangent<N>>::new(), Points::default());
            for k in 0..40 {
                let (a, b, g) = seg(k);
                let mut gt = Tangent::<N>::constant(g);
                gt.d = std::array::from_fn(|d| dir(d, g, 7.0));
                segs.push(lift(a, 0.0), lift(b, 3.0), gt);
            }
            for k in 0..30 {
                pts.push(lift(pt(k), 5.0));
            }
            // On segment 0's start (moving with it) and inside segment 1's core.
            pts.push(segs.a(0));
            let (a1, b1, _) = seg(1);
            pts.push(lift((a1 + b1) * 0.5 + v3(0.0, 0.0, 1e-2), 9.0));
            let mut out = Velocities::default();
            out.zeroed(pts.len());
            add_induced_tangent(&[&segs], &pts, core2, &mut out);
            for d in 0..N {
                let (mut ds, mut dp) = (Segments::<Dual64>::new(), Points::default());
                for k in 0..40 {
                    let (a, b, g) = seg(k);
                    ds.push(lift_dual(a, 0.0, d), lift_dual(b, 3.0, d), Dual64::new(g, dir(d, g, 7.0)));
                }
                for k in 0..30 {
                    dp.push(lift_dual(pt(k), 5.0, d));
                }
                dp.push(ds.a(0));
                dp.push(lift_dual((a1 + b1) * 0.5 + v3(0.0, 0.0, 1e-2), 9.0, d));
                let mut dout = Velocities::default();
                dout.zeroed(dp.len());
                add_induced_sets_generic(&[&ds], &dp, Dual64::from_re(core2), &mut dout);
                for i in 0..dp.len() {
                    for (t, r) in [(&out.u[i], &dout.u[i]), (&out.v[i], &dout.v[i]), (&out.w[i], &dout.w[i])] {
                        let scale = r.eps.abs().max(1e-3);
                        assert!((t.v - r.re).abs() < 1e-12 * r.re.abs().max(1.0), "value {i}: {} vs {}", t.v, r.re);
                        assert!(
                            (t.d[d] - r.eps).abs() < 1e-10 * scale,
                            "core2 {core2} point {i} dir {d}: {} vs {}",
                            t.d[d],
                            r.eps
                        );
                    }
                }
            }
        }
    }

    /// The lattice kernel (vertex sums) equals the factored kernel on the same
    /// segments pushed one by one: a mirrored lattice, split as the wake's attached
    /// row is, against 13 points (a short last block) that include a lattice vertex and
    /// an image vertex. 1e-12 relative: the same terms summed in another order.
    /// At 3 directions against the pairwise kernel, at 9 against the factored one.
    #[test]
    fn lattice_kernel_equals_segment_kernel() {
        const { assert!(3 >= LATTICE_FROM && 3 < FACTOR_FROM && 9 >= FACTOR_FROM) };
        lattice_kernel_equals_segment_kernel_along::<3>();
        lattice_kernel_equals_segment_kernel_along::<9>();
    }

    fn lattice_kernel_equals_segment_kernel_along<const N: usize>() {
        use crate::core::lattice::push_lattice_segments;
        let (rows, cols) = (4, 5);
        let t = test_tangent::<N>;
        let (corners, gamma) = test_lattice::<N>(rows, cols);
        let (mut span, mut chord, mut front) = (Segments::new(), Segments::new(), Segments::new());
        push_lattice_segments(&corners, &gamma, rows, cols, true, Some(&mut span), Some(&mut chord));
        span.split_front_into(2 * (cols - 1), &mut front);
        // The same segments, pushed plainly.
        let loose = |s: &Segments<Tangent<N>>| {
            let mut l = Segments::new();
            for k in 0..s.len() {
                l.push(s.a(k), s.b(k), s.gamma(k));
            }
            l
        };
        let (lspan, lchord, lfront) = (loose(&span), loose(&chord), loose(&front));
        // A second lattice numbered from 0 as well, moving otherwise: its own table.
        let other: Vec<Vec3<Tangent<N>>> =
            corners.iter().map(|c| Vec3::new(c.x, c.y, t(c.z.v + 0.3 * c.x.v + 0.4, 7.0))).collect();
        let mut ospan = Segments::new();
        push_lattice_segments(&other, &gamma, rows, cols, true, Some(&mut ospan), None);
        let lospan = loose(&ospan);
        let (forms, others) = vertex_forms(&[&front, &ospan, &span, &chord, &lspan]);
        let members: Vec<Vec<usize>> = forms.iter().map(|f| f.sets.clone()).collect();
        assert_eq!(members, [vec![0, 2, 3], vec![1]], "one lattice's sets share a table, the other's apart");
        assert_eq!(forms[0].dv.len(), rows * cols, "each vertex of the shared table once");
        assert_eq!(others, [4], "plain pushes keep the segment kernel");
        let mut pts = Points::default();
        for k in 0..11 {
            let x = k as f64;
            pts.push(Vec3::new(t(0.1 * x - 0.2, 4.0), t(0.13 * x - 0.6, 5.0), t(0.2 + 0.01 * x, 6.0)));
        }
        pts.push(corners[7]);
        pts.push(corners[12].mirror_y());
        for core2 in [0.0, 1e-3] {
            let (mut a, mut b) = (Velocities::default(), Velocities::default());
            a.zeroed(pts.len());
            b.zeroed(pts.len());
            add_induced_tangent(&[&front, &ospan, &span, &chord], &pts, core2, &mut a);
            add_induced_tangent(&[&lfront, &lospan, &lspan, &lchord], &pts, core2, &mut b);
            for i in 0..pts.len() {
                for (x, y) in [(&a.u[i], &b.u[i]), (&a.v[i], &b.v[i]), (&a.w[i], &b.w[i])] {
                    let scale = y.d.iter().fold(y.v.abs(), |m, d| m.max(d.abs())).max(1e-3);
                    assert!((x.v - y.v).abs() < 1e-12 * scale, "point {i} value: {} vs {}", x.v, y.v);
                    for d in 0..N {
                        assert!((x.d[d] - y.d[d]).abs() < 1e-12 * scale, "point {i} dir {d}: {} vs {}", x.d[d], y.d[d]);
                    }
                }
            }
        }
    }

    /// The point at a segment's own end gets zero, and the core term keeps a point on
    /// the segment's interior finite.
    #[test]
    fn self_influence_is_zero_and_core_is_finite() {
        let (a, b) = (v3(0.0, 0.0, 0.0), v3(1.0, 0.0, 0.0));
        assert_eq!(segment_velocity(a, a, b, 1.0, 1e-4), Vec3::zero());
        let on = segment_velocity(v3(0.5, 0.0, 0.0), a, b, 1.0, 1e-4);
        assert!(on.norm().is_finite());
        let near = segment_velocity(v3(0.5, 0.0, 1e-6), a, b, 1.0, 1e-4);
        assert!(near.norm() < 1.0, "core bounds the velocity: {near:?}");
    }
}
