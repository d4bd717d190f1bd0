//! The wing's influence matrix (`C1` of paper Eq 4) from its lattice's edges.
//!
//! Entry `(m, p)` is the velocity along normal `m` that unit ring `p` (and its image)
//! induces at collocation point `m`: the sum over the ring's four sides, each side
//! followed by its image. Neighbouring rings share a side, run the other way, and a
//! segment run backwards induces exactly the negated velocity (every product and sum of
//! [`segment_velocity`] is symmetric in its ends, and IEEE negation and subtraction are
//! exact), so each lattice edge and its image are evaluated once per collocation
//! point and each ring adds or subtracts them in its own side order: the same
//! operations, in the same order, as evaluating every side of every ring, so the matrix
//! is the same to the last bit, with about half the kernel evaluations. The edges run
//! over blocks of collocation points, compiled for the widest vectors the machine has
//! ([`vectorized`]), the blocks in parallel.

use super::super::lattice::Lattice;
use super::{Real, Vec3, segment_velocity, vectorized};
use rayon::prelude::*;

/// Collocation points per block: the block's edge velocities (three values an edge,
/// its image and point) stay in the core's cache while the rings are assembled.
const BLOCK: usize = 32;

/// `C1` of Eq 4, column-major (`matrix[p · n + m]`), for the lattice's `n` rings with
/// core radius squared `core2`, and their images in y = 0 if `mirror`.
pub fn influence_matrix<T: Real>(lat: &Lattice<T>, mirror: bool, core2: T, matrix: &mut Vec<T>) {
    let n = lat.panels();
    let (rows, cols) = (lat.rows, lat.cols);
    // Spanwise edge (r, j): corner (r, j) to (r, j + 1); chordwise edge (r, j): corner
    // (r, j) to (r + 1, j), numbered after all spanwise ones.
    let spanwise = rows * (cols - 1);
    let span = |r: usize, j: usize| r * (cols - 1) + j;
    let chord = |r: usize, j: usize| spanwise + r * cols + j;
    let mut edges = Vec::with_capacity(spanwise + (rows - 1) * cols);
    for r in 0..rows {
        for j in 0..cols - 1 {
            edges.push((lat.ring(r, j), lat.ring(r, j + 1)));
        }
    }
    for r in 0..rows - 1 {
        for j in 0..cols {
            edges.push((lat.ring(r, j), lat.ring(r + 1, j)));
        }
    }
    // Ring (i, j) circulates P1→P2→P3→P4 (lattice module docs): its sides are the edges
    // span(i, j) forwards, chord(i, j + 1) forwards, span(i + 1, j) and chord(i, j)
    // backwards.
    let sides: Vec<[(usize, bool); 4]> = (0..n)
        .map(|p| {
            let (i, j) = (p / (cols - 1), p % (cols - 1));
            [(span(i, j), true), (chord(i, j + 1), true), (span(i + 1, j), false), (chord(i, j), false)]
        })
        .collect();
    let copies = if mirror { 2 } else { 1 };
    let one = T::from_f64(1.0);
    let zero = T::from_f64(0.0);
    let blocks: Vec<Vec<T>> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let m0 = b * BLOCK;
            let len = BLOCK.min(n - m0);
            // The block's points, the last one repeated into unused lanes.
            let point = |i: usize| lat.colloc[m0 + i.min(len - 1)];
            let mut velocity = vec![zero; edges.len() * copies * 3 * BLOCK];
            let mut out = vec![zero; n * BLOCK];
            vectorized(
                #[inline(always)]
                || {
                    let px: [T; BLOCK] = std::array::from_fn(|i| point(i).x);
                    let py: [T; BLOCK] = std::array::from_fn(|i| point(i).y);
                    let pz: [T; BLOCK] = std::array::from_fn(|i| point(i).z);
                    for (e, &(a, b)) in edges.iter().enumerate() {
                        for c in 0..copies {
                            let (a, b) = if c == 0 { (a, b) } else { (b.mirror_y(), a.mirror_y()) };
                            let dst = &mut velocity[(e * copies + c) * 3 * BLOCK..][..3 * BLOCK];
                            let (x, rest) = dst.split_at_mut(BLOCK);
                            let (y, z) = rest.split_at_mut(BLOCK);
                            for i in 0..BLOCK {
                                let v = segment_velocity(Vec3::new(px[i], py[i], pz[i]), a, b, one, core2);
                                x[i] = v.x;
                                y[i] = v.y;
                                z[i] = v.z;
                            }
                        }
                    }
                    for (p, sides) in sides.iter().enumerate() {
                        let (mut vx, mut vy, mut vz) = ([zero; BLOCK], [zero; BLOCK], [zero; BLOCK]);
                        for &(e, forwards) in sides {
                            for c in 0..copies {
                                let src = &velocity[(e * copies + c) * 3 * BLOCK..][..3 * BLOCK];
                                let (x, y, z) = (&src[..BLOCK], &src[BLOCK..2 * BLOCK], &src[2 * BLOCK..]);
                                for i in 0..BLOCK {
                                    if forwards {
                                        vx[i] += x[i];
                                        vy[i] += y[i];
                                        vz[i] += z[i];
                                    } else {
                                        vx[i] -= x[i];
                                        vy[i] -= y[i];
                                        vz[i] -= z[i];
                                    }
                                }
                            }
                        }
                        let col = &mut out[p * BLOCK..][..BLOCK];
                        for i in 0..len {
                            col[i] = Vec3::new(vx[i], vy[i], vz[i]).dot(lat.normal[m0 + i]);
                        }
                    }
                },
            );
            out
        })
        .collect();
    matrix.clear();
    matrix.resize(n * n, zero);
    for (b, out) in blocks.iter().enumerate() {
        let m0 = b * BLOCK;
        let len = BLOCK.min(n - m0);
        for p in 0..n {
            matrix[p * n + m0..][..len].copy_from_slice(&out[p * BLOCK..][..len]);
        }
    }
}

/// [`influence_matrix`] by its definition, ring by ring and side by side (each side
/// followed by its image), one collocation point at a time: the reference that the
/// tests hold the production matrix to, bit for bit, and that the benchmark times it
/// against.
#[doc(hidden)]
pub fn influence_matrix_by_rings<T: Real>(lat: &Lattice<T>, mirror: bool, core2: T, matrix: &mut Vec<T>) {
    let n = lat.panels();
    matrix.clear();
    matrix.resize(n * n, T::from_f64(0.0));
    let one = T::from_f64(1.0);
    matrix.par_chunks_mut(n).enumerate().for_each(|(p, column)| {
        let c = lat.ring_corners(p);
        for m in 0..n {
            let mut v = Vec3::zero();
            for k in 0..4 {
                let (a, b) = (c[k], c[(k + 1) % 4]);
                v += segment_velocity(lat.colloc[m], a, b, one, core2);
                if mirror {
                    v += segment_velocity(lat.colloc[m], b.mirror_y(), a.mirror_y(), one, core2);
                }
            }
            column[m] = v.dot(lat.normal[m]);
        }
    });
}
