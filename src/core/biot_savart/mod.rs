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
//! splits the targets into chunks for large problems. For `f64`, sets that share a
//! lattice's vertices are summed with each point's distance to each segment end
//! computed once (`kernel_vertices`), the same operations in the same order as the
//! per-segment `kernel`, so the same bits. The kernels are compiled three
//! times, for AVX-512 (x86-64-v4), for AVX2 with FMA (v3) and for baseline x86-64, and
//! `vectorized` picks one at run time (pulp's dispatch): the binary runs on any
//! x86-64 machine and uses the widest vectors it has. The variants give the same bits:
//! no variant reassociates or fuses an operation the source does not (`mul_add` is a
//! fused multiply-add in each, by instruction or in software).

use super::real::Real;
use super::sensitivity::tangent::Tangent;
use super::vec3::Vec3;
use rayon::prelude::*;
use std::ops::Range;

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
// A chunk of whole vertex blocks is never raised to MIN_CHUNK (blocks stay aligned).
const _: () = assert!(MIN_CHUNK <= VERTEX_BLOCK);
/// Work (segment–point pairs) below which one thread does it all.
const SERIAL_PAIRS: usize = 20_000;

/// Run `f` with this thread's scratch of type `S`, kept between calls: the kernels'
/// per-vertex distance buffers grow to a wake's size once and are then reused, not
/// allocated and zeroed again for every chunk of every sum (a kernel writes every
/// entry it reads, so what an earlier sum left there is never seen). A nested call
/// for the same type gets a fresh one.
fn with_scratch<S: Default + 'static, R>(f: impl FnOnce(&mut S) -> R) -> R {
    use std::any::Any;
    use std::cell::RefCell;
    thread_local! {
        static POOL: RefCell<Vec<Box<dyn Any>>> = const { RefCell::new(Vec::new()) };
    }
    let taken = POOL.with_borrow_mut(|pool| {
        let at = pool.iter().position(|b| b.is::<S>())?;
        pool.swap_remove(at).downcast::<S>().ok()
    });
    let mut scratch = taken.unwrap_or_default();
    let out = f(&mut scratch);
    POOL.with_borrow_mut(|pool| pool.push(scratch));
    out
}

/// How the Biot–Savart sums run for a scalar: in its own arithmetic (the default:
/// `f64`'s production kernel, the dual numbers' reference), or, for the direct
/// method's tangent, through the hand-derived kernel ([`add_induced_tangent`]).
pub trait Induce: Real {
    /// Whether `biot_savart.method = "auto"` may take the tree for this scalar: yes for
    /// `f64`; no for the direct method's tangent, whose hand-derived direct kernels are
    /// faster than the tree in tangent arithmetic at every size measured
    /// (docs/performance.md, "Far-field wake"), nor for the dual numbers that are its
    /// reference. `"tree"` takes it for every scalar.
    const TREE_IN_AUTO: bool = true;
    /// Add the velocity that `sets` induce at `pts` (see [`add_induced_sets`]).
    fn add_induced_sets(sets: &[&Segments<Self>], pts: &Points<Self>, core2: Self, out: &mut Velocities<Self>) {
        add_induced_sets_generic(sets, pts, core2, out);
    }
    /// The direct sums where `biot_savart.method` allows mixed precision: for `f64`
    /// [`add_induced_sets_mixed`], for the other scalars their own sums.
    fn add_induced_sets_mixed(sets: &[&Segments<Self>], pts: &Points<Self>, core2: Self, out: &mut Velocities<Self>) {
        Self::add_induced_sets(sets, pts, core2, out);
    }
    /// The near field of `auto`'s tree at one target leaf's points `p`: the segments
    /// `near` (ranges) of `segs`, added into `out`; for `f64` in mixed precision, for the
    /// other scalars exactly (as `"tree"` sums its near field).
    fn add_near_mixed(
        segs: &Segments<Self>,
        near: &[Range<usize>],
        p: [&[Self]; 3],
        core2: Self,
        out: [&mut [Self]; 3],
    ) {
        add_near_exact(segs, near, p, core2, out);
    }
}

/// The tree's near field at one target leaf's points `p`, exactly: the segments
/// `ranges` of `segs`, added into `out`.
fn add_near_exact<T: Real>(
    segs: &Segments<T>,
    ranges: &[Range<usize>],
    [px, py, pz]: [&[T]; 3],
    core2: T,
    [u, v, w]: [&mut [T]; 3],
) {
    vectorized(
        #[inline(always)]
        || {
            for r in ranges {
                kernel(segs, r.clone(), px, py, pz, core2, u, v, w);
            }
        },
    );
}

impl Induce for f64 {
    fn add_induced_sets(sets: &[&Segments<Self>], pts: &Points<Self>, core2: Self, out: &mut Velocities<Self>) {
        add_induced_sets_vertices(sets, pts, core2, out);
    }
    fn add_induced_sets_mixed(sets: &[&Segments<Self>], pts: &Points<Self>, core2: Self, out: &mut Velocities<Self>) {
        add_induced_sets_mixed(sets, pts, core2, out);
    }
    fn add_near_mixed(
        segs: &Segments<Self>,
        near: &[Range<usize>],
        p: [&[Self]; 3],
        core2: Self,
        out: [&mut [Self]; 3],
    ) {
        mixed::add_near_mixed(segs, near, p, core2, out);
    }
}

impl Induce for num_dual::Dual64 {
    const TREE_IN_AUTO: bool = false;
}

/// Add the velocity that `segs` induce at `pts` into `out` (which must have
/// `pts.len()` entries). Runs in parallel over chunks of points when the work is large.
pub fn add_induced<T: Induce>(segs: &Segments<T>, pts: &Points<T>, core2: T, out: &mut Velocities<T>) {
    add_induced_sets(&[segs], pts, core2, out);
}

/// [`add_induced`] for several segment sets in one pass over the points (one parallel
/// dispatch, each chunk's accumulators stay in cache across the sets). Each point's
/// sum runs over the sets and segments in the same order whatever the chunking, so
/// the result is bit-for-bit independent of the number of threads.
pub fn add_induced_sets<T: Induce>(sets: &[&Segments<T>], pts: &Points<T>, core2: T, out: &mut Velocities<T>) {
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
                    kernel(segs, 0..segs.len(), &pts.x, &pts.y, &pts.z, core2, &mut out.u, &mut out.v, &mut out.w);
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
                        kernel(
                            segs,
                            0..segs.len(),
                            &pts.x[r.clone()],
                            &pts.y[r.clone()],
                            &pts.z[r.clone()],
                            core2,
                            u,
                            v,
                            w,
                        );
                    }
                },
            );
        },
    );
}

/// The serial kernel: outer loop over segments, inner (vectorised) loop over points,
/// each point owning its accumulator. (Holding a block of points in registers while
/// looping over segments measured slower here: the leftover points run scalar.)
/// Inlined into [`vectorized`]'s variants. Sums the segments `range` of `segs`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn kernel<T: Real>(
    segs: &Segments<T>,
    range: std::ops::Range<usize>,
    px: &[T],
    py: &[T],
    pz: &[T],
    core2: T,
    u: &mut [T],
    v: &mut [T],
    w: &mut [T],
) {
    let n = px.len();
    let (px, py, pz) = (&px[..n], &py[..n], &pz[..n]);
    let (u, v, w) = (&mut u[..n], &mut v[..n], &mut w[..n]);
    let tiny = T::from_f64(TINY);
    let zero = T::from_f64(0.0);
    for s in range {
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

/// Points per block of the vertex-form kernel: each block's distances to every end of
/// a group are computed once and held (one value an end and point, in the core's
/// cache) while the group's segments run over the block.
const VERTEX_BLOCK: usize = 32;

/// A run of consecutive lattice sets that share their vertex numbers and positions
/// (a lattice's spanwise and chordwise sets, the wake's attached row), for
/// [`kernel_vertices`]: the distinct segment ends (a vertex and its image are two),
/// and per segment its ends' local indices, `Γ/(4π)` and core term.
struct VertexGroup<'a, T> {
    sets: Vec<&'a Segments<T>>,
    x: Vec<T>,
    y: Vec<T>,
    z: Vec<T>,
    /// Per set, per segment: local ends, `Γ/(4π)`, `δ²|r0|²`.
    segments: Vec<Vec<([u32; 2], T, T)>>,
    /// Per set, per run of [`END_RUN`] segments: how many ends (local indices from 0)
    /// the group's segments up to the run's last one use.
    known: Vec<Vec<u32>>,
}

/// Segments per run of [`kernel_vertices`]: before each run the distances to the ends
/// it is first to use are computed, so they are still in cache when it reads them.
const END_RUN: usize = 128;

/// How one pass of [`add_induced_sets_vertices`] sums: a plain set by [`kernel`], or a
/// vertex group by [`kernel_vertices`].
enum Pass<'a, T> {
    Plain(&'a Segments<T>),
    Vertices(VertexGroup<'a, T>),
}

/// Split `sets` into passes, in order: consecutive lattice sets whose shared vertex
/// numbers carry the same positions bit for bit form one vertex group; a set of
/// plain segments is a pass of its own.
fn passes<'a, T: Real>(sets: &[&'a Segments<T>], core2: T) -> Vec<Pass<'a, T>> {
    let mut out: Vec<Pass<'a, T>> = Vec::new();
    // Local index of each end key (2 × vertex + image), for the group being built.
    let mut local: Vec<u32> = Vec::new();
    for &segs in sets {
        if segs.loose || segs.is_empty() {
            out.push(Pass::Plain(segs));
            continue;
        }
        let keys = 2 * segs.vertices as usize;
        let fits = |g: &VertexGroup<'a, T>, local: &[u32]| {
            (0..segs.len()).all(|s| {
                let im = usize::from(segs.image[s]);
                let [ia, ib] = segs.ends[s];
                [(ia, segs.a(s)), (ib, segs.b(s))].into_iter().all(|(id, p)| {
                    let l = local.get(2 * id as usize + im).copied().unwrap_or(u32::MAX);
                    l == u32::MAX || {
                        let l = l as usize;
                        same_bits(g.x[l], p.x) && same_bits(g.y[l], p.y) && same_bits(g.z[l], p.z)
                    }
                })
            })
        };
        let joins = matches!(out.last(), Some(Pass::Vertices(g)) if fits(g, &local));
        if !joins {
            local.clear();
            out.push(Pass::Vertices(VertexGroup {
                sets: Vec::new(),
                x: Vec::new(),
                y: Vec::new(),
                z: Vec::new(),
                segments: Vec::new(),
                known: Vec::new(),
            }));
        }
        let Some(Pass::Vertices(g)) = out.last_mut() else { unreachable!("a vertex group was just pushed") };
        if local.len() < keys {
            local.resize(keys, u32::MAX);
        }
        let mut ends = Vec::with_capacity(segs.len());
        for s in 0..segs.len() {
            let im = usize::from(segs.image[s]);
            let mut slot = |id: u32, p: Vec3<T>| {
                let key = 2 * id as usize + im;
                if local[key] == u32::MAX {
                    local[key] = g.x.len() as u32;
                    g.x.push(p.x);
                    g.y.push(p.y);
                    g.z.push(p.z);
                }
                local[key]
            };
            let [ia, ib] = segs.ends[s];
            let la = slot(ia, segs.a(s));
            let lb = slot(ib, segs.b(s));
            let r0 = segs.b(s) - segs.a(s);
            let core = core2 * (r0.x * r0.x + r0.y * r0.y + r0.z * r0.z);
            ends.push(([la, lb], segs.gamma[s] * T::from_f64(FOUR_PI_INV), core));
        }
        let mut known = g.known.last().and_then(|k| k.last()).copied().unwrap_or(0);
        g.known.push(
            ends.chunks(END_RUN)
                .map(|run| {
                    known = run.iter().fold(known, |k, &([la, lb], _, _)| k.max(la.max(lb) + 1));
                    known
                })
                .collect(),
        );
        g.sets.push(segs);
        g.segments.push(ends);
    }
    out
}

/// Equal to the last bit (for `f64`, the only scalar the vertex form serves).
fn same_bits<T: Real>(a: T, b: T) -> bool {
    a.value().to_bits() == b.value().to_bits()
}

/// [`add_induced_sets`] for `f64`: the same sums as [`add_induced_sets_generic`], bit
/// for bit, with the distance from each point to each segment end of a vertex group
/// computed once ([`kernel_vertices`]); sets of plain segments by [`kernel`].
fn add_induced_sets_vertices<T: Real>(sets: &[&Segments<T>], pts: &Points<T>, core2: T, out: &mut Velocities<T>) {
    let n = pts.len();
    debug_assert_eq!(out.u.len(), n);
    let pairs = n * sets.iter().map(|s| s.len()).sum::<usize>();
    let passes = passes(sets, core2);
    let run = |r: std::ops::Range<usize>, u: &mut [T], v: &mut [T], w: &mut [T]| {
        with_scratch(|buf: &mut Vec<T>| {
            vectorized(
                #[inline(always)]
                || {
                    let mut i = r.start;
                    while i < r.end {
                        let e = (i + VERTEX_BLOCK).min(r.end);
                        let l = i - r.start..e - r.start;
                        let p = [&pts.x[i..e], &pts.y[i..e], &pts.z[i..e]];
                        for pass in &passes {
                            match pass {
                                Pass::Plain(segs) => kernel(
                                    segs,
                                    0..segs.len(),
                                    p[0],
                                    p[1],
                                    p[2],
                                    core2,
                                    &mut u[l.clone()],
                                    &mut v[l.clone()],
                                    &mut w[l.clone()],
                                ),
                                Pass::Vertices(g) => kernel_vertices(
                                    g,
                                    p,
                                    [&mut u[l.clone()], &mut v[l.clone()], &mut w[l.clone()]],
                                    buf,
                                ),
                            }
                        }
                        i = e;
                    }
                },
            )
        })
    };
    in_block_chunks(pairs, out, run);
}

/// Call `run(points, u, v, w)` for the points' velocities in `out`: all at once below
/// [`SERIAL_PAIRS`] segment–point pairs, else in parallel over about four chunks a
/// thread, each a whole number of [`VERTEX_BLOCK`]s (so blocks start at the same
/// points whatever the thread count).
fn in_block_chunks<T: Send>(
    pairs: usize,
    out: &mut Velocities<T>,
    run: impl Fn(std::ops::Range<usize>, &mut [T], &mut [T], &mut [T]) + Sync,
) {
    let n = out.u.len();
    if pairs < SERIAL_PAIRS {
        run(0..n, &mut out.u, &mut out.v, &mut out.w);
        return;
    }
    let tasks = 4 * rayon::current_num_threads();
    let chunk = (n.div_ceil(tasks).div_ceil(VERTEX_BLOCK) * VERTEX_BLOCK).max(MIN_CHUNK);
    out.u
        .par_chunks_mut(chunk)
        .zip(out.v.par_chunks_mut(chunk))
        .zip(out.w.par_chunks_mut(chunk))
        .enumerate()
        .for_each(|(k, ((u, v), w))| run(k * chunk..(k * chunk + u.len()), u, v, w));
}

/// [`kernel`] over one vertex group for a block of at most [`VERTEX_BLOCK`] points:
/// the segments in order, each reading its two ends' distances to the points, each
/// end's computed once, before the first run of [`END_RUN`] segments that uses it (one
/// square root per end and point, where the plain kernel takes two per segment and
/// point: about four times fewer on a lattice with its image). Every operation is the plain kernel's, in its order, so the
/// sums are the same to the last bit.
#[inline(always)]
fn kernel_vertices<T: Real>(
    g: &VertexGroup<'_, T>,
    [px, py, pz]: [&[T]; 3],
    [u, v, w]: [&mut [T]; 3],
    buf: &mut Vec<T>,
) {
    const B: usize = VERTEX_BLOCK;
    let n = px.len();
    debug_assert!(n <= B);
    let (py, pz) = (&py[..n], &pz[..n]);
    let (u, v, w) = (&mut u[..n], &mut v[..n], &mut w[..n]);
    let zero = T::from_f64(0.0);
    let tiny = T::from_f64(TINY);
    let need = g.x.len() * B;
    if buf.len() < need {
        buf.resize(need, zero);
    }
    let mut done = 0;
    for ((segs, segments), known) in g.sets.iter().zip(&g.segments).zip(&g.known) {
        for (run, (segments, &known)) in segments.chunks(END_RUN).zip(known).enumerate() {
            let known = known as usize;
            if known > done {
                for (l, norm) in buf[done * B..known * B].chunks_exact_mut(B).enumerate() {
                    let l = done + l;
                    let (vx, vy, vz) = (g.x[l], g.y[l], g.z[l]);
                    let norm = &mut norm[..n];
                    for i in 0..n {
                        let (rx, ry, rz) = (px[i] - vx, py[i] - vy, pz[i] - vz);
                        norm[i] = norm_from_squared(rx * rx + ry * ry + rz * rz, zero);
                    }
                }
                done = known;
            }
            for (k, &([la, lb], gs, core)) in segments.iter().enumerate() {
                let s = run * END_RUN + k;
                let (ax, ay, az) = (segs.ax[s], segs.ay[s], segs.az[s]);
                let (bx, by, bz) = (segs.bx[s], segs.by[s], segs.bz[s]);
                let r1n = &buf[la as usize * B..][..n];
                let r2n = &buf[lb as usize * B..][..n];
                for i in 0..n {
                    let (r1x, r1y, r1z) = (px[i] - ax, py[i] - ay, pz[i] - az);
                    let (r2x, r2y, r2z) = (px[i] - bx, py[i] - by, pz[i] - bz);
                    let r12 = r1n[i] * r2n[i];
                    let den = r12 * (r12 + r1x * r2x + r1y * r2y + r1z * r2z) + core;
                    let f = if den > tiny { gs * (r1n[i] + r2n[i]) / den } else { zero };
                    u[i] += f * (r1y * r2z - r1z * r2y);
                    v[i] += f * (r1z * r2x - r1x * r2z);
                    w[i] += f * (r1x * r2y - r1y * r2x);
                }
            }
        }
    }
}

mod lattice;
mod matrix;
mod mixed;
mod reverse;
pub use matrix::{influence_matrix, influence_matrix_by_rings};
pub use mixed::add_induced_sets_mixed;
mod tangent;
mod tree;
pub use reverse::add_induced_reverse;
pub use tangent::add_induced_tangent;
pub use tree::{
    AUTO_PAIRS, AUTO_RETRY, AUTO_RETRY_MAX, AUTO_WORK, AutoChoice, DEFAULT_THETA, FarField, LEAF_POINTS, LEAF_SEGMENTS,
    MIXED_PAIRS, Method, add_induced_tree, induce, induce_at,
};

#[cfg(test)]
mod tests;
