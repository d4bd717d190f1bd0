//! The far-field approximation of the Biot–Savart sums: a treecode (Barnes–Hut over
//! target leaves) with Cartesian multipoles of the segments' vector strengths up to the
//! quadrupole, and the exact kernel (same core) in the near field.
//!
//! **Sources.** The segments are split into a binary tree by their midpoints (each
//! node halved at the median along its widest extent, down to [`LEAF_SEGMENTS`]). A
//! segment `A → B` of circulation `Γ` is the line vorticity `Γ dl` along `x(s) = m + s l`,
//! `l = B − A`, `m` its midpoint, `s ∈ [−½, ½]`; about a node's centre `c` (the mean of
//! its segments' midpoints) its moments are, with `d = m − c`,
//!
//! ```text
//! M0 = Γ l,   M1[j] = Γ l d_j,   M2[jk] = Γ l (d_j d_k + l_j l_k / 12)
//! ```
//!
//! (exact integrals of the polynomial along the segment), summed over the node's
//! segments (a parent's from its children's by the parallel-axis shifts).
//!
//! **Far field.** With `R = P − c`, `φ = 1/|R|`, the velocity `(1/4π) ∫ ∇φ(P − x) × Γ dl`
//! expanded to second order in `x − c` is
//!
//! ```text
//! u = (1/4π) [ R × X + q³ a(M1) + 3 q⁵ W R ],   q = 1/|R|,
//! X = −q³ M0 − 3 q⁵ S1 − 7.5 q⁷ S2 + 1.5 q⁵ tr,
//! S1 = Σ_j R_j M1[j],  S2 = Σ_jk R_j R_k M2[jk],  tr = Σ_j M2[jj],
//! a(M)_x = M[y]_z − M[z]_y (and cyclic),  (W R)_x = Σ_k R_k (M2[yk]_z − M2[zk]_y) (and cyclic)
//! ```
//!
//! The vortex core is left out of the far field: the kernel's core term `δ²|r0|²`
//! changes a pair at distance `r` by about `(δ |r0| / r²)²`, below the expansion's own
//! error wherever the expansion is used.
//!
//! **Targets.** The points are split the same way into leaves of at most
//! [`LEAF_POINTS`]; each leaf walks the source tree and takes a node's expansion when
//! `ρ_node + ρ_leaf < θ |c_node − c_leaf|` (the two bounding spheres' radii about their
//! centres), else opens it, down to source leaves, which go to the exact kernel
//! vectorised over the leaf's points (under `auto`, for `f64`, in mixed precision:
//! [`Induce::add_near_mixed`]). The error falls as about `θ³` (measured in
//! docs/performance.md); the cost per step grows as `N log N` in the wake size.
//!
//! **Derivatives.** The tree's structure (the split, the radii, which node is near or
//! far) is decided on the values alone, and the centres are smooth functions of the
//! segments (the mean of their midpoints), so within a structure the approximation is
//! a smooth function of the segments, circulations and points, and this one generic
//! code in the tangent's arithmetic gives its exact derivatives (dual numbers and the
//! direct method's tangent alike). Where a design change moves a point across a
//! decision the approximation jumps by about its own error.

use super::*;

/// How the Biot–Savart sums over the wake are evaluated (the case's
/// `biot_savart.method`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Exact direct sums in a run whose largest sum stays below [`MIXED_PAIRS`]
    /// segment–point pairs (estimated from its sizes; else until its roll-up reaches
    /// it); in larger plain simulations mixed precision from the first step, and from
    /// [`AUTO_PAIRS`] the tree where it pays;
    /// exact direct sums in gradient runs and optimizations (see
    /// [`Induce::TREE_IN_AUTO`]).
    #[default]
    Auto,
    /// Every pair exactly (bit for bit the sums of earlier versions).
    Direct,
    /// The tree for every sum over the wake, whatever its size.
    Tree,
    /// Every pair of every sum over the wake in mixed precision
    /// ([`add_induced_sets_mixed`]), whatever its size, in plain simulations; direct
    /// sums in gradient runs and optimizations.
    Mixed,
}

/// The far-field approximation's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FarField {
    /// Direct, tree, or chosen by size.
    pub method: Method,
    /// The opening ratio θ of the acceptance test (smaller: more accurate, slower).
    pub theta: f64,
}

impl Default for FarField {
    fn default() -> Self {
        Self { method: Method::Auto, theta: DEFAULT_THETA }
    }
}

/// The default opening ratio (docs/performance.md, "Far-field wake": the means of the
/// 12 x 20 / 80 cases within the accuracy targets with margin).
pub const DEFAULT_THETA: f64 = 0.3;

/// Fewest segment–point pairs for which `auto` tries the tree: on the real wakes
/// measured (docs/performance.md, "Mixed precision") the tree did not beat the
/// mixed-precision sums at these sizes, so below this `auto` does not pay for a try.
pub const AUTO_PAIRS: usize = 20_000_000;

/// Fewest segment–point pairs for which `auto` sums in mixed precision where it does
/// not take the tree (below, exact `f64` sums: every sum of the paper's case, 6 x 10
/// panels and 50 steps, whose largest, the last roll-up, is about 1.33e6 pairs). A run
/// whose largest sum is estimated at this size or more
/// ([`Estimate::largest_sum`](crate::core::estimate::Estimate::largest_sum)) sums all
/// its wake sums in mixed precision from its first step, and a run whose roll-up
/// reaches it anyway from then on ([`AutoChoice::set_large`]).
pub const MIXED_PAIRS: usize = 1_500_000;

// A sum too large for exact sums reaches the tree's tries, and falls back to mixed
// precision where the tree does not pay.
const _: () = assert!(AUTO_PAIRS >= MIXED_PAIRS);

/// Whether this CPU runs the mixed-precision kernel faster than the exact one: not in
/// the generic code (no AVX2 and FMA, or `FLAPWING_SIMD=generic`), whose vectors are
/// one lane and whose fused multiply-adds are library calls.
fn mixed_is_faster() -> bool {
    instruction_set() != "generic"
}

/// Segments longer than this many times the median length are summed exactly at
/// every point, outside the tree.
pub const LONG: f64 = 4.0;

/// The largest share of the direct sum's pairs that `auto`'s tree may count as its
/// own work (near pairs plus 4 pairs per expansion evaluated). `auto`'s tree sums its
/// near field in mixed precision ([`Induce::add_near_mixed`]), one segment at a time
/// in blocks of one leaf's points, where the mixed-precision direct sums that `auto`
/// otherwise takes share each vertex's distances; 0.3 to 0.5 made the same choices on
/// the runs measured (docs/performance.md, "Far-field wake"): the tree where the wake
/// stays a sheet, mixed precision where it rolls up and stretches.
pub const AUTO_WORK: f64 = 0.4;

/// Most segments in a source leaf.
pub const LEAF_SEGMENTS: usize = 32;
/// Most points in a target leaf.
pub const LEAF_POINTS: usize = 32;
// `auto`'s mixed-precision near field sums a leaf as one block of points.
const _: () = assert!(LEAF_POINTS <= VERTEX_BLOCK);

impl Method {
    /// The method that gives the same sums as this one's tangents and dual numbers:
    /// `direct` for `auto` and `mixed` (whose tangents run direct sums), else itself.
    pub fn for_derivatives(self) -> Self {
        match self {
            Method::Auto | Method::Mixed => Method::Direct,
            m => m,
        }
    }
}

impl FarField {
    /// Whether a sum of `sources` segments at `targets` points in scalar `T` runs on
    /// the tree.
    pub fn uses_tree<T: Induce>(&self, sources: usize, targets: usize) -> bool {
        match self.method {
            Method::Direct | Method::Mixed => false,
            Method::Tree => sources > LEAF_SEGMENTS && targets > 0,
            Method::Auto => T::TREE_IN_AUTO && sources > LEAF_SEGMENTS && sources.saturating_mul(targets) >= AUTO_PAIRS,
        }
    }
}

/// Add the velocity that `sets` induce at `pts` into `out`, by the tree or directly as
/// `far` says ([`add_induced_sets`] for the exact direct sums,
/// [`add_induced_sets_mixed`] for mixed precision). Under `auto` the tree is
/// tried on every call; [`induce_at`] remembers its verdict for a run.
pub fn induce<T: Induce>(far: &FarField, sets: &[&Segments<T>], pts: &Points<T>, core2: T, out: &mut Velocities<T>) {
    induce_at(far, &mut AutoChoice::default(), 0, sets, pts, core2, out);
}

/// `auto`'s verdict for one sum of a run: whether the tree paid when last tried, the
/// step from which to try again, and how many tries in a row it did not pay.
#[derive(Clone, Copy, Debug, Default)]
pub struct AutoChoice {
    tree: bool,
    retry: usize,
    misses: u32,
    large: bool,
}

impl AutoChoice {
    /// From now on, under `auto`, sum in mixed precision (where the tree does not
    /// take the sum) whatever this sum's size: the run's largest sum (its last roll-up,
    /// as estimated at its start, or its roll-up now) reaches [`MIXED_PAIRS`], so the
    /// run is past the exact sums' size, and its smaller sums (its first steps', those
    /// at the collocation points) take the same precision.
    pub fn set_large(&mut self) {
        self.large = true;
    }
}

/// Steps between `auto`'s tries of the tree for a sum it found to pay, and before
/// the second try of one it found not to: the wake changes little in so many steps,
/// and a try costs a build. Each further miss in a row doubles the wait, up to
/// [`AUTO_RETRY_MAX`] (a rolled-up wake stays rolled up).
pub const AUTO_RETRY: usize = 10;
/// The longest wait between `auto`'s tries of the tree.
pub const AUTO_RETRY_MAX: usize = 80;

/// [`induce`] at step `step` of a run, `choice` this sum's verdict so far: under
/// `auto` (and above [`AUTO_PAIRS`]) the tree is tried, counting its work, when
/// `step` reaches the choice's retry step, and the verdict kept for [`AUTO_RETRY`]
/// steps (longer after misses in a row, see [`AutoChoice`]): the tree sums without
/// counting while it pays, the mixed-precision direct sums
/// ([`add_induced_sets_mixed`]) run while it does not, so a sum the tree does not help
/// costs a build once in ten to eighty steps.
#[allow(clippy::too_many_arguments)]
pub fn induce_at<T: Induce>(
    far: &FarField,
    choice: &mut AutoChoice,
    step: usize,
    sets: &[&Segments<T>],
    pts: &Points<T>,
    core2: T,
    out: &mut Velocities<T>,
) {
    if far.method == Method::Mixed {
        T::add_induced_sets_mixed(sets, pts, core2, out);
        return;
    }
    let sources = sets.iter().map(|s| s.len()).sum::<usize>();
    let pairs = sources.saturating_mul(pts.len());
    if far.uses_tree::<T>(sources, pts.len()) {
        if far.method != Method::Auto {
            add_induced_tree(sets, pts, core2, far.theta, out);
            return;
        }
        // `auto`'s tree sums its near field in mixed precision where that is faster.
        let near = if mixed_is_faster() { Near::Mixed } else { Near::Exact };
        if choice.tree && step < choice.retry {
            let done = tree_sum(sets, pts, core2, far.theta, None, near, out);
            debug_assert!(done, "a sum without a work limit is always done");
            return;
        }
        if step >= choice.retry {
            // `auto` sums on the tree only where the tree's count of its own work is
            // well below the direct sum's (a tangled or stretched wake keeps most
            // pairs near).
            choice.tree = tree_sum(sets, pts, core2, far.theta, Some(AUTO_WORK), near, out);
            choice.misses = if choice.tree { 0 } else { choice.misses.saturating_add(1) };
            let wait = AUTO_RETRY << choice.misses.saturating_sub(1).min(16);
            choice.retry = step + wait.min(AUTO_RETRY_MAX);
            if choice.tree {
                return;
            }
        }
    }
    if far.method == Method::Auto && (pairs >= MIXED_PAIRS || choice.large) && mixed_is_faster() {
        // Too large for exact `f64` sums to be cheap, too small or too tangled for the
        // tree (the tangents and dual numbers have no mixed-precision sums: their hook
        // runs their own).
        T::add_induced_sets_mixed(sets, pts, core2, out);
        return;
    }
    add_induced_sets(sets, pts, core2, out);
}

/// A node of a binary split: items `lo..hi` of the split's order, children at
/// `child` and `child + 1` (0: a leaf).
#[derive(Clone, Copy, Debug)]
struct Node {
    lo: usize,
    hi: usize,
    child: usize,
}

/// Split `keys` into a binary tree (each node halved across the middle of its widest
/// extent, down to `leaf` items): the order of the items and the nodes, the root first,
/// each parent before its children.
fn split(keys: &[[f64; 3]], leaf: usize, median: bool) -> (Vec<usize>, Vec<Node>) {
    let mut order: Vec<usize> = (0..keys.len()).collect();
    let mut nodes = vec![Node { lo: 0, hi: keys.len(), child: 0 }];
    let mut k = 0;
    while k < nodes.len() {
        let Node { lo, hi, .. } = nodes[k];
        if hi - lo > leaf {
            let ids = &mut order[lo..hi];
            let (mut min, mut max) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for &i in ids.iter() {
                for d in 0..3 {
                    min[d] = min[d].min(keys[i][d]);
                    max[d] = max[d].max(keys[i][d]);
                }
            }
            let extent = |d: usize| max[d] - min[d];
            let axis = (0..3).max_by(|&a, &b| extent(a).total_cmp(&extent(b))).unwrap_or(0);
            // At the middle of the widest extent (cells as near cubes as the items
            // allow, whatever their spacing along each axis), or at the median where
            // that leaves a side empty.
            let cut = 0.5 * (min[axis] + max[axis]);
            let mut mid = if median { 0 } else { partition_in_place(ids, |&i| keys[i][axis] < cut) };
            if mid == 0 || mid == ids.len() {
                mid = ids.len() / 2;
                ids.select_nth_unstable_by(mid, |&a, &b| keys[a][axis].total_cmp(&keys[b][axis]).then(a.cmp(&b)));
            }
            nodes[k].child = nodes.len();
            nodes.push(Node { lo, hi: lo + mid, child: 0 });
            nodes.push(Node { lo: lo + mid, hi, child: 0 });
        }
        k += 1;
    }
    (order, nodes)
}

/// Reorder `ids` so that those for which `left` holds come first (in their order),
/// the others after them; returns how many hold.
fn partition_in_place(ids: &mut [usize], left: impl Fn(&usize) -> bool) -> usize {
    let (l, r): (Vec<usize>, Vec<usize>) = ids.iter().partition(|i| left(i));
    let n = l.len();
    for (dst, src) in ids.iter_mut().zip(l.into_iter().chain(r)) {
        *dst = src;
    }
    n
}

/// A source node's expansion (all moments already times 1/(4π)): its centre, the
/// moments of the module docs and the combinations the evaluation uses.
#[derive(Clone, Copy, Debug)]
struct Moments<T> {
    c: [T; 3],
    m0: [T; 3],
    /// `m1[j][i]`: component `i` of `M1[j]`.
    m1: [[T; 3]; 3],
    /// `m2[jk][i]`, `jk` in the order xx, yy, zz, xy, xz, yz.
    m2: [[T; 3]; 6],
    /// `a(M1)`.
    a1: [T; 3],
    /// `Σ_j M2[jj]`.
    tr: [T; 3],
    /// `w[b][k]`: `(W R)_b = Σ_k w[b][k] R_k`.
    w: [[T; 3]; 3],
}

/// The index of the symmetric pair `(j, k)` in [`Moments::m2`].
const fn sym(j: usize, k: usize) -> usize {
    match (j, k) {
        (0, 0) => 0,
        (1, 1) => 1,
        (2, 2) => 2,
        (0, 1) | (1, 0) => 3,
        (0, 2) | (2, 0) => 4,
        _ => 5,
    }
}

impl<T: Real> Moments<T> {
    fn zero(c: [T; 3]) -> Self {
        let z = T::from_f64(0.0);
        Self { c, m0: [z; 3], m1: [[z; 3]; 3], m2: [[z; 3]; 6], a1: [z; 3], tr: [z; 3], w: [[z; 3]; 3] }
    }
    /// Add segment `s` of `segs` (the moments about `self.c`).
    fn add_segment(&mut self, segs: &Segments<T>, s: usize) {
        let (a, b) = (segs.a(s), segs.b(s));
        let half = T::from_f64(0.5);
        let twelfth = T::from_f64(1.0 / 12.0);
        let l = b - a;
        let m = (a + b) * half;
        let d = [m.x - self.c[0], m.y - self.c[1], m.z - self.c[2]];
        let l = [l.x, l.y, l.z];
        let g = segs.gamma[s] * T::from_f64(FOUR_PI_INV);
        let gl = l.map(|x| g * x);
        for i in 0..3 {
            self.m0[i] += gl[i];
            for j in 0..3 {
                self.m1[j][i] += gl[i] * d[j];
            }
        }
        for j in 0..3 {
            for k in j..3 {
                let dd = d[j] * d[k] + l[j] * l[k] * twelfth;
                for i in 0..3 {
                    self.m2[sym(j, k)][i] += gl[i] * dd;
                }
            }
        }
    }
    /// Add a child's moments, shifted from its centre to `self.c`.
    fn add_shifted(&mut self, child: &Moments<T>) {
        let t = [child.c[0] - self.c[0], child.c[1] - self.c[1], child.c[2] - self.c[2]];
        for i in 0..3 {
            self.m0[i] += child.m0[i];
            for j in 0..3 {
                self.m1[j][i] += child.m1[j][i] + t[j] * child.m0[i];
            }
        }
        for j in 0..3 {
            for k in j..3 {
                for i in 0..3 {
                    self.m2[sym(j, k)][i] += child.m2[sym(j, k)][i]
                        + t[j] * child.m1[k][i]
                        + t[k] * child.m1[j][i]
                        + t[j] * t[k] * child.m0[i];
                }
            }
        }
    }
    /// Fill the combinations `a1`, `tr`, `w` from the moments.
    fn finish(&mut self) {
        let (m1, m2) = (&self.m1, &self.m2);
        self.a1 = [m1[1][2] - m1[2][1], m1[2][0] - m1[0][2], m1[0][1] - m1[1][0]];
        self.tr = std::array::from_fn(|i| m2[0][i] + m2[1][i] + m2[2][i]);
        // (b, c, e): (W R)_b = Σ_k R_k (M2[c k]_e − M2[e k]_c) with (b, c, e) cyclic.
        for (b, c, e) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)] {
            self.w[b] = std::array::from_fn(|k| m2[sym(c, k)][e] - m2[sym(e, k)][c]);
        }
    }
}

/// Add the far-field velocity of `m` at the points (written out component by
/// component so that the loop over points vectorises).
#[inline(always)]
fn far_field<T: Real>(m: &Moments<T>, px: &[T], py: &[T], pz: &[T], u: &mut [T], v: &mut [T], w: &mut [T]) {
    let n = px.len();
    let (py, pz, u, v, w) = (&py[..n], &pz[..n], &mut u[..n], &mut v[..n], &mut w[..n]);
    let (one, two, three, c15, c75) =
        (T::from_f64(1.0), T::from_f64(2.0), T::from_f64(3.0), T::from_f64(1.5), T::from_f64(7.5));
    let [c0, c1, c2] = m.c;
    let [m1x, m1y, m1z] = m.m1;
    let [xx, yy, zz, xy, xz, yz] = m.m2;
    let tr = m.tr.map(|t| c15 * t);
    let (m0, a1, wm) = (m.m0, m.a1, m.w);
    for i in 0..n {
        let (rx, ry, rz) = (px[i] - c0, py[i] - c1, pz[i] - c2);
        let q = one / (rx * rx + ry * ry + rz * rz).sqrt();
        let q2 = q * q;
        let q3 = q * q2;
        let q5 = q3 * q2;
        let q7 = q5 * q2;
        let (rxx, ryy, rzz) = (rx * rx, ry * ry, rz * rz);
        let (rxy, rxz, ryz) = (two * rx * ry, two * rx * rz, two * ry * rz);
        let s1x = rx * m1x[0] + ry * m1y[0] + rz * m1z[0];
        let s1y = rx * m1x[1] + ry * m1y[1] + rz * m1z[1];
        let s1z = rx * m1x[2] + ry * m1y[2] + rz * m1z[2];
        let s2x = rxx * xx[0] + ryy * yy[0] + rzz * zz[0] + rxy * xy[0] + rxz * xz[0] + ryz * yz[0];
        let s2y = rxx * xx[1] + ryy * yy[1] + rzz * zz[1] + rxy * xy[1] + rxz * xz[1] + ryz * yz[1];
        let s2z = rxx * xx[2] + ryy * yy[2] + rzz * zz[2] + rxy * xy[2] + rxz * xz[2] + ryz * yz[2];
        let q77 = c75 * q7;
        let xx_ = q5 * (tr[0] - three * s1x) - q3 * m0[0] - q77 * s2x;
        let xy_ = q5 * (tr[1] - three * s1y) - q3 * m0[1] - q77 * s2y;
        let xz_ = q5 * (tr[2] - three * s1z) - q3 * m0[2] - q77 * s2z;
        let q53 = three * q5;
        let wrx = wm[0][0] * rx + wm[0][1] * ry + wm[0][2] * rz;
        let wry = wm[1][0] * rx + wm[1][1] * ry + wm[1][2] * rz;
        let wrz = wm[2][0] * rx + wm[2][1] * ry + wm[2][2] * rz;
        u[i] += ry * xz_ - rz * xy_ + q3 * a1[0] + q53 * wrx;
        v[i] += rz * xx_ - rx * xz_ + q3 * a1[1] + q53 * wry;
        w[i] += rx * xy_ - ry * xx_ + q3 * a1[2] + q53 * wrz;
    }
}

/// A node's bounding sphere (values): centre and radius.
#[derive(Clone, Copy, Debug)]
struct Sphere {
    c: [f64; 3],
    r: f64,
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn value3<T: Real>(p: Vec3<T>) -> [f64; 3] {
    [p.x.value(), p.y.value(), p.z.value()]
}

/// The source tree: the segments in tree order, the nodes, their spheres and moments.
struct Sources<T> {
    /// The tree's segments in its order, then the long ones.
    segs: Segments<T>,
    /// The long segments (summed exactly at every point).
    long: std::ops::Range<usize>,
    nodes: Vec<Node>,
    spheres: Vec<Sphere>,
    moments: Vec<Moments<T>>,
}

impl<T: Real> Sources<T> {
    fn new(sets: &[&Segments<T>]) -> Self {
        let index: Vec<(usize, usize)> =
            sets.iter().enumerate().flat_map(|(k, s)| (0..s.len()).map(move |i| (k, i))).collect();
        let half = T::from_f64(0.5);
        // Segments much longer than most (a stretched wake's) would make every node
        // holding one large: they are summed exactly for every point instead.
        let length = |&(k, i): &(usize, usize)| distance(value3(sets[k].a(i)), value3(sets[k].b(i)));
        let mut lengths: Vec<f64> = index.iter().map(length).collect();
        let mid = lengths.len() / 2;
        let limit = LONG * *lengths.select_nth_unstable_by(mid, f64::total_cmp).1;
        // (A NaN length is not long: its segment stays in the tree, and its NaN reaches
        // the velocities through the node's moments.)
        let long_segment = |s: &(usize, usize)| length(s) > limit;
        let (long, index): (Vec<_>, Vec<_>) = index.into_iter().partition(long_segment);
        let keys: Vec<[f64; 3]> = index.iter().map(|&(k, i)| value3((sets[k].a(i) + sets[k].b(i)) * half)).collect();
        let (order, nodes) = split(&keys, LEAF_SEGMENTS, false);
        let mut segs = Segments::new();
        for (k, i) in order.iter().map(|&o| index[o]).chain(long.iter().copied()) {
            segs.push_with_ends(sets[k].a(i), sets[k].b(i), sets[k].gamma(i), [0, 0], false);
        }
        let long = index.len()..segs.len();
        let zero = T::from_f64(0.0);
        let mut spheres = vec![Sphere { c: [0.0; 3], r: 0.0 }; nodes.len()];
        let mut moments = vec![Moments::zero([zero; 3]); nodes.len()];
        // Children after parents: sum bottom-up.
        for k in (0..nodes.len()).rev() {
            let Node { lo, hi, child } = nodes[k];
            let mut c = [zero; 3];
            for s in lo..hi {
                let m = (segs.a(s) + segs.b(s)) * half;
                c[0] += m.x;
                c[1] += m.y;
                c[2] += m.z;
            }
            let inv = T::from_f64(1.0 / (hi - lo) as f64);
            let c = c.map(|x| x * inv);
            let cv = c.map(|x| x.value());
            let mut mo = Moments::zero(c);
            let r = if child == 0 {
                for s in lo..hi {
                    mo.add_segment(&segs, s);
                }
                (lo..hi)
                    .map(|s| distance(value3(segs.a(s)), cv).max(distance(value3(segs.b(s)), cv)))
                    .fold(0.0, f64::max)
            } else {
                let mut r = 0.0_f64;
                for ch in [child, child + 1] {
                    mo.add_shifted(&moments[ch]);
                    r = r.max(distance(spheres[ch].c, cv) + spheres[ch].r);
                }
                r
            };
            mo.finish();
            moments[k] = mo;
            spheres[k] = Sphere { c: cv, r };
        }
        Self { segs, nodes, spheres, moments, long }
    }

    /// The source nodes a target sphere takes as expansions and the source leaves it
    /// sums exactly.
    fn lists(&self, target: Sphere, theta: f64, far: &mut Vec<usize>, near: &mut Vec<usize>) {
        far.clear();
        near.clear();
        let mut stack = vec![0];
        while let Some(k) = stack.pop() {
            let s = self.spheres[k];
            if s.r + target.r < theta * distance(s.c, target.c) {
                far.push(k);
            } else if self.nodes[k].child == 0 {
                near.push(k);
            } else {
                stack.push(self.nodes[k].child + 1);
                stack.push(self.nodes[k].child);
            }
        }
    }
}

/// [`add_induced_sets`] by the treecode with opening ratio `theta` (module docs): the
/// near field by the exact kernel with core `core2`, the far field by the expansions.
/// Each point's sum runs in an order fixed by the tree, so the result does not depend
/// on the number of threads.
pub fn add_induced_tree<T: Induce>(
    sets: &[&Segments<T>],
    pts: &Points<T>,
    core2: T,
    theta: f64,
    out: &mut Velocities<T>,
) {
    let done = tree_sum(sets, pts, core2, theta, None, Near::Exact, out);
    debug_assert!(done, "a sum without a work limit is always done");
}

/// The work of a far-field evaluation in segment–point pairs of the exact kernel
/// (about three times its operations; measured as the best fit of the tree's times).
const FAR_COST: usize = 4;

/// How the tree sums its near field: exactly in the scalar's arithmetic (`"tree"`),
/// or as [`Induce::add_near_mixed`] does (`auto`: mixed precision for `f64`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Near {
    Exact,
    Mixed,
}

/// The tree's sum, or nothing if `limit` is given and the tree's own count of its
/// work (near pairs plus [`FAR_COST`] per expansion evaluated) exceeds that fraction
/// of the direct sum's pairs; returns whether it summed.
fn tree_sum<T: Induce>(
    sets: &[&Segments<T>],
    pts: &Points<T>,
    core2: T,
    theta: f64,
    limit: Option<f64>,
    near_field: Near,
    out: &mut Velocities<T>,
) -> bool {
    let n = pts.len();
    debug_assert_eq!(out.u.len(), n);
    if n == 0 || sets.iter().all(|s| s.is_empty()) {
        return true;
    }
    let sources = Sources::new(sets);
    let keys: Vec<[f64; 3]> = (0..n).map(|i| [pts.x[i].value(), pts.y[i].value(), pts.z[i].value()]).collect();
    let (order, nodes) = split(&keys, LEAF_POINTS, false);
    let leaves: Vec<Node> = nodes.into_iter().filter(|l| l.child == 0).collect();
    let lists: Vec<(Vec<usize>, Vec<usize>)> = leaves
        .par_iter()
        .map(|leaf| {
            let ids = &order[leaf.lo..leaf.hi];
            let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for &i in ids {
                for d in 0..3 {
                    lo[d] = lo[d].min(keys[i][d]);
                    hi[d] = hi[d].max(keys[i][d]);
                }
            }
            let c = std::array::from_fn(|d| 0.5 * (lo[d] + hi[d]));
            let r = ids.iter().map(|&i| distance(keys[i], c)).fold(0.0, f64::max);
            let (mut far, mut near) = (Vec::new(), Vec::new());
            sources.lists(Sphere { c, r }, theta, &mut far, &mut near);
            (far, near)
        })
        .collect();
    if let Some(limit) = limit {
        let work: usize = leaves
            .iter()
            .zip(&lists)
            .map(|(leaf, (far, near))| {
                let near: usize = near.iter().map(|&k| sources.nodes[k].hi - sources.nodes[k].lo).sum();
                (leaf.hi - leaf.lo) * (sources.long.len() + near + FAR_COST * far.len())
            })
            .sum();
        if work as f64 > limit * (n * sources.segs.len()) as f64 {
            return false;
        }
    }
    let sums: Vec<[Vec<T>; 3]> = leaves
        .par_iter()
        .zip(&lists)
        .map(|(leaf, (far, near))| {
            let ids = &order[leaf.lo..leaf.hi];
            let gather = |x: &[T]| ids.iter().map(|&i| x[i]).collect::<Vec<T>>();
            let (px, py, pz) = (gather(&pts.x), gather(&pts.y), gather(&pts.z));
            let zero = T::from_f64(0.0);
            let [mut u, mut v, mut w] = [vec![zero; ids.len()], vec![zero; ids.len()], vec![zero; ids.len()]];
            // The long segments, then the near leaves (consecutive ones as one range; the
            // long ones lie past every leaf).
            let mut ranges = vec![sources.long.clone()];
            for &k in near {
                let Node { lo, hi, .. } = sources.nodes[k];
                match ranges.last_mut() {
                    Some(last) if last.end == lo => last.end = hi,
                    _ => ranges.push(lo..hi),
                }
            }
            let (p, out) = ([&px[..], &py[..], &pz[..]], [&mut u[..], &mut v[..], &mut w[..]]);
            match near_field {
                Near::Exact => add_near_exact(&sources.segs, &ranges, p, core2, out),
                Near::Mixed => T::add_near_mixed(&sources.segs, &ranges, p, core2, out),
            }
            vectorized(
                #[inline(always)]
                || {
                    for &k in far {
                        far_field(&sources.moments[k], &px, &py, &pz, &mut u, &mut v, &mut w);
                    }
                },
            );
            [u, v, w]
        })
        .collect();
    for (leaf, [u, v, w]) in leaves.iter().zip(sums) {
        for (k, &i) in order[leaf.lo..leaf.hi].iter().enumerate() {
            out.u[i] += u[k];
            out.v[i] += v[k];
            out.w[i] += w[k];
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rolled-up-looking sheet: `rows x cols` rings on a wavy surface, circulations
    /// varying smoothly, each ring's four edges (with the jumps' cancellation left to
    /// the sum, as the solver's lattices have it) and their mirror images.
    fn sheet(rows: usize, cols: usize) -> Segments<f64> {
        let mut segs = Segments::new();
        let at = |i: usize, j: usize| {
            let (x, y) = (0.05 * i as f64, 0.1 * j as f64);
            Vec3::new(x, y, 0.2 * (3.0 * x).sin() * (1.0 + y))
        };
        for i in 0..rows {
            for j in 0..cols {
                let g = (1.0 + i as f64 * 0.01) * (j as f64 * 0.3).sin();
                let c = [at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)];
                for k in 0..4 {
                    segs.push_mirrored(c[k], c[(k + 1) % 4], g, true);
                }
            }
        }
        segs
    }

    fn points(segs: &Segments<f64>) -> Points<f64> {
        let mut pts = Points::default();
        for k in (0..segs.len()).step_by(3) {
            pts.push(segs.a(k) + Vec3::new(0.001, 0.002, 0.003));
        }
        pts
    }

    fn both(segs: &Segments<f64>, pts: &Points<f64>, theta: f64) -> (Velocities<f64>, Velocities<f64>) {
        let (mut d, mut t) = (Velocities::default(), Velocities::default());
        d.zeroed(pts.len());
        t.zeroed(pts.len());
        add_induced(segs, pts, 1e-4, &mut d);
        add_induced_tree(&[segs], pts, 1e-4, theta, &mut t);
        (d, t)
    }

    /// The largest velocity error relative to the largest velocity.
    fn error(d: &Velocities<f64>, t: &Velocities<f64>) -> f64 {
        let (mut e, mut m) = (0.0_f64, 0.0_f64);
        for i in 0..d.u.len() {
            e = e.max((d.get(i) - t.get(i)).norm());
            m = m.max(d.get(i).norm());
        }
        e / m
    }

    #[test]
    fn a_zero_opening_ratio_is_the_direct_sum() {
        // θ = 0 opens every node: every pair exact, summed leaf by leaf, so the sums
        // agree to roundoff (1e-13 of the largest velocity: a few hundred terms).
        let segs = sheet(20, 12);
        let pts = points(&segs);
        let (d, t) = both(&segs, &pts, 0.0);
        assert!(error(&d, &t) < 1e-13, "{:e}", error(&d, &t));
    }

    #[test]
    fn the_error_falls_with_the_opening_ratio_as_its_cube() {
        // Quadrupole truncation: the error of a far node goes as (ρ/r)³, so halving θ
        // should divide the error by about 8; asked: by at least 4 per halving (the
        // near field grows in steps, not smoothly), and small at the default.
        let segs = sheet(60, 16);
        let pts = points(&segs);
        let errors: Vec<f64> = [0.8, 0.4, 0.2]
            .iter()
            .map(|&t| {
                let (d, tr) = both(&segs, &pts, t);
                error(&d, &tr)
            })
            .collect();
        assert!(errors[0] > 4.0 * errors[1] && errors[1] > 4.0 * errors[2], "{errors:?}");
        assert!(errors[1] < 1e-3, "{errors:?}");
    }

    #[test]
    fn one_far_segment_matches_its_expansion_to_third_order() {
        // One segment whose ends lie within ρ = 0.079 of the centre: truncated after
        // the quadrupole, the expansion errs by O((ρ/r)³) relative, so below (ρ/r)³ at
        // r ≈ 10, and doubling the distance divides the error by about 8 (asked:
        // between 6 and 10, the next order's share).
        let mut segs = Segments::new();
        segs.push(Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.06, 0.08, 0.0), 2.0);
        let mut m = Moments::zero([0.01, 0.02, -0.01]);
        m.add_segment(&segs, 0);
        m.finish();
        let err = |p: Vec3<f64>| {
            let exact = segment_velocity(p, segs.a(0), segs.b(0), 2.0, 0.0);
            let (mut u, mut v, mut w) = ([0.0], [0.0], [0.0]);
            far_field(&m, &[p.x], &[p.y], &[p.z], &mut u, &mut v, &mut w);
            (Vec3::new(u[0], v[0], w[0]) - exact).norm() / exact.norm()
        };
        let p = Vec3::new(3.0, -8.0, 5.5);
        let (near, far) = (err(p), err(p * 2.0));
        assert!(near < (0.079_f64 / p.norm()).powi(3), "{near:e}");
        assert!((6.0..10.0).contains(&(near / far)), "{near:e} {far:e}");
    }

    #[test]
    fn a_run_past_the_exact_sums_size_sums_its_small_sums_in_mixed_precision() {
        // A sum below MIXED_PAIRS: `auto` gives the exact sums, bit for bit, until the
        // solver marks the sum's choice large (the run's estimated largest sum, at its
        // start, or its roll-up reached MIXED_PAIRS), then
        // the mixed-precision sums, bit for bit (the exact ones on a CPU where mixed
        // precision is not faster).
        let segs = sheet(10, 8);
        let pts = points(&segs);
        assert!(pts.len() * segs.len() < MIXED_PAIRS);
        let auto = FarField::default();
        let sum = |choice: &mut AutoChoice| {
            let mut out = Velocities::default();
            out.zeroed(pts.len());
            induce_at(&auto, choice, 0, &[&segs], &pts, 1e-4, &mut out);
            out
        };
        let (mut exact, mut mixed) = (Velocities::default(), Velocities::default());
        exact.zeroed(pts.len());
        mixed.zeroed(pts.len());
        add_induced(&segs, &pts, 1e-4, &mut exact);
        add_induced_sets_mixed(&[&segs], &pts, 1e-4, &mut mixed);
        assert!(exact.u != mixed.u, "the two sums differ in their last bits");
        let small = sum(&mut AutoChoice::default());
        assert!(small.u == exact.u && small.v == exact.v && small.w == exact.w);
        let mut large = AutoChoice::default();
        large.set_large();
        let large = sum(&mut large);
        let want = if mixed_is_faster() { &mixed } else { &exact };
        assert!(large.u == want.u && large.v == want.v && large.w == want.w);
    }

    #[test]
    fn auto_takes_the_tree_where_it_saves_and_mixed_or_exact_sums_where_it_does_not() {
        // A smooth sheet of 19200 segments at 6400 points (1.2e8 pairs): the tree
        // counts a fraction of the pairs as its work and sums (close to, not equal to,
        // the direct sum). A tangle of as many segments inside a ball of one segment's
        // length keeps every pair near: auto takes the mixed-precision direct sums, bit
        // for bit.
        let auto = FarField::default();
        let segs = sheet(150, 16);
        let pts = points(&segs);
        let (direct, tree) = both(&segs, &pts, DEFAULT_THETA);
        let mut out = Velocities::default();
        out.zeroed(pts.len());
        induce(&auto, &[&segs], &pts, 1e-4, &mut out);
        assert!(out.u != direct.u && error(&direct, &out) < 1e-3, "{:e}", error(&direct, &out));
        // It is `"tree"`'s sum with the near field in mixed precision: within a few `f32`
        // roundings a pair of it (mixed precision's largest errors on a sheet are 3e-7 to
        // 7e-7 of the largest velocity, docs/performance.md; asked 1e-5), not equal;
        // the same sum where mixed precision is not faster.
        if mixed_is_faster() {
            assert!(out.u != tree.u && error(&tree, &out) < 1e-5, "{:e}", error(&tree, &out));
        } else {
            assert!(out.u == tree.u && out.v == tree.v && out.w == tree.w);
        }
        let mut tangle = Segments::new();
        for k in 0..segs.len() {
            let t = k as f64;
            let a = Vec3::new((1.3 * t).sin(), (2.1 * t).cos(), (0.7 * t).sin()) * 0.5;
            tangle.push(a, a * -1.0 + Vec3::new(0.01, 0.0, 0.0), 1.0 + (t * 0.1).sin());
        }
        let pts = points(&tangle);
        let mut mixed = Velocities::default();
        mixed.zeroed(pts.len());
        add_induced_sets_mixed(&[&tangle], &pts, 1e-4, &mut mixed);
        let mut out = Velocities::default();
        out.zeroed(pts.len());
        induce(&auto, &[&tangle], &pts, 1e-4, &mut out);
        // (The exact sums where mixed precision is not faster.)
        let mut exact = Velocities::default();
        exact.zeroed(pts.len());
        add_induced(&tangle, &pts, 1e-4, &mut exact);
        let want = if mixed_is_faster() { &mixed } else { &exact };
        assert!(out.u == want.u && out.v == want.v && out.w == want.w, "{:e}", error(want, &out));
        // Below `MIXED_PAIRS` auto is the exact direct sum, bit for bit.
        let few = Points { x: pts.x[..50].to_vec(), y: pts.y[..50].to_vec(), z: pts.z[..50].to_vec() };
        assert!(few.len() * tangle.len() < MIXED_PAIRS);
        let (mut exact, mut out) = (Velocities::default(), Velocities::default());
        exact.zeroed(few.len());
        out.zeroed(few.len());
        add_induced(&tangle, &few, 1e-4, &mut exact);
        induce(&auto, &[&tangle], &few, 1e-4, &mut out);
        assert!(out.u == exact.u && out.v == exact.v && out.w == exact.w, "{:e}", error(&exact, &out));
    }
}
