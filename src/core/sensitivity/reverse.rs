//! Reverse mode: the adjoint of the whole time march, recorded on a tape.
//!
//! A run in [`Rev`] computes every value exactly as the `f64` run does and records,
//! for each operation, its inputs and its partial derivatives. Sweeping the record
//! backwards from the cycle means gives their gradients with respect to every design
//! variable at once: the cost is one simulation plus one backward sweep per function
//! (here three at once, mean C_L, C_T and C_P; the efficiency is their ratio), whatever
//! the number of variables. The direct method ([`super::tangent`]) costs one tangent
//! per variable instead.
//!
//! As in the direct method, the two costly parts of a step are not recorded operation
//! by operation:
//! - a Biot–Savart sum is one record (its segments' and points' variables, the core),
//!   computed by the `f64` kernel and swept back by a hand-derived kernel
//!   (`biot_savart::reverse`): the adjoint of each pair from the same terms as the
//!   direct method's tangent kernel;
//! - the circulation of Eq 4 is solved once in values, and its record keeps the LU
//!   factors: the backward sweep solves the transposed system with them (the adjoint
//!   of Eq 21).
//!
//! The tape is the calling thread's: a recording runs on one thread (the solver keeps
//! every recorded operation on it,
//! [`crate::core::lu::Factor::RECORDS`]), and recordings nest (a thread that
//! waits inside a recording's parallel `f64` sum may start another one; it ends
//! before the first goes on).

use crate::core::lu::{DenseLu, Factor, FaerLu, GaussLu};
use crate::core::real::Real;
use std::cell::RefCell;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// The functions swept back together: mean C_L, C_T, C_P.
pub const FUNCTIONS: usize = 3;

/// The adjoints of one variable, one per function.
pub type Adjoint = [f64; FUNCTIONS];

/// The index of a constant: no record.
pub(crate) const CONSTANT: u32 = u32::MAX;

/// A value and the index of its record on the thread's tape (none for a constant).
#[derive(Clone, Copy, Debug)]
pub struct Rev {
    /// The value.
    pub(crate) v: f64,
    /// Its variable on the tape.
    pub(crate) i: u32,
}

/// One variable's record: its parents and the partial derivatives towards them.
#[derive(Clone, Copy, Debug)]
enum Op {
    /// A design variable, or a constant recorded for a node's inputs.
    Leaf,
    Unary(u32, f64),
    Binary(u32, u32, f64, f64),
    /// An output of node `.0` (the node sweeps all of its outputs at its first one).
    Out(u32),
}

/// A record of many inputs and outputs (a Biot–Savart sum, a linear solve): it adds
/// its inputs' adjoints from its outputs'.
pub(crate) trait Node: Send {
    /// `first` is the index of the node's first output; `values` every variable's
    /// value; `adj` every variable's adjoints (the outputs' are final).
    fn backward(&self, first: u32, values: &[f64], adj: &mut [Adjoint]);
}

/// The record of one run.
#[derive(Default)]
pub(crate) struct Tape {
    ops: Vec<Op>,
    values: Vec<f64>,
    nodes: Vec<Box<dyn Node>>,
    /// Set when the variables no longer fit a `u32` index: the run is refused.
    full: bool,
}

impl Tape {
    fn push(&mut self, op: Op, v: f64) -> u32 {
        let i = self.ops.len();
        if i >= CONSTANT as usize - 1 {
            // An index past u32 would wrap: keep the run going as constants and
            // refuse its gradient at the end.
            self.full = true;
            return CONSTANT;
        }
        self.ops.push(op);
        self.values.push(v);
        i as u32
    }
    /// The variable of `x`, recording a constant as a leaf (a node's inputs are
    /// variables, read back by index).
    pub(crate) fn var(&mut self, x: Rev) -> u32 {
        if x.i == CONSTANT { self.push(Op::Leaf, x.v) } else { x.i }
    }
    /// Record `node` with outputs of values `values`; returns its first output's index.
    pub(crate) fn node(&mut self, node: Box<dyn Node>, values: impl IntoIterator<Item = f64>) -> Option<u32> {
        let k = self.nodes.len() as u32;
        self.nodes.push(node);
        let first = self.ops.len() as u32;
        for v in values {
            if self.push(Op::Out(k), v) == CONSTANT {
                return None;
            }
        }
        Some(first)
    }
    /// `a + b` where `b` is a fresh variable (a node's output), `a` anything: `b`
    /// itself where `a` is a constant.
    pub(crate) fn add_to(&mut self, a: Rev, b: u32, v: f64) -> Rev {
        if a.i == CONSTANT { Rev { v, i: b } } else { Rev { v, i: self.push(Op::Binary(a.i, b, 1.0, 1.0), v) } }
    }
    /// Variables recorded so far.
    pub(crate) fn len(&self) -> usize {
        self.ops.len()
    }
}

thread_local! {
    static TAPES: RefCell<Vec<Tape>> = const { RefCell::new(Vec::new()) };
}

/// Operations that ran on a thread with no recording (a bug: some stage moved a
/// recorded operation to another thread). A recording during which this grows
/// refuses its sweep ([`Recording::finish`] gives `None`), so no gradient is made of a
/// record with holes.
static ORPHANS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Run `f` on the thread's innermost recording (on a throwaway one, counted in
/// [`ORPHANS`], where the thread has none).
pub(crate) fn with_tape<R>(f: impl FnOnce(&mut Tape) -> R) -> R {
    TAPES.with_borrow_mut(|tapes| match tapes.last_mut() {
        Some(tape) => f(tape),
        None => {
            ORPHANS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            f(&mut Tape::default())
        }
    })
}

/// A recording on this thread; [`Recording::finish`] ends it (dropping it ends it too).
/// It stays on the thread that started it (not `Send`): its tape is that thread's.
pub struct Recording {
    depth: usize,
    /// [`ORPHANS`] when it started.
    orphans: usize,
    _thread: std::marker::PhantomData<*const ()>,
}

impl Recording {
    /// Start recording on this thread.
    pub fn start() -> Self {
        let depth = TAPES.with_borrow_mut(|tapes| {
            tapes.push(Tape::default());
            tapes.len()
        });
        Self { depth, orphans: ORPHANS.load(std::sync::atomic::Ordering::Relaxed), _thread: std::marker::PhantomData }
    }
    /// A design variable of value `v`, on this recording (while a recording started
    /// after it is open, the variable is a constant and this recording's sweep is
    /// refused: its inputs would be on the other's tape).
    pub fn input(&self, v: f64) -> Rev {
        if TAPES.with_borrow(|tapes| tapes.len()) != self.depth {
            ORPHANS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            return Rev::constant(v);
        }
        Rev { v, i: with_tape(|t| t.push(Op::Leaf, v)) }
    }
    /// End the recording and sweep it back from `outputs` (one seed per function):
    /// the adjoints of `inputs`, or `None` if the run outgrew the tape's indices or an
    /// operation ran where no recording was.
    pub fn finish(self, outputs: [Rev; FUNCTIONS], inputs: &[Rev]) -> Option<Vec<Adjoint>> {
        let tape = self.take()?;
        if tape.full || ORPHANS.load(std::sync::atomic::Ordering::Relaxed) != self.orphans {
            return None;
        }
        let n = tape.ops.len();
        // Numbers of another tape (or none) cannot be swept here.
        if outputs.iter().chain(inputs).any(|x| x.i != CONSTANT && x.i as usize >= n) {
            return None;
        }
        let mut adj = vec![[0.0; FUNCTIONS]; n];
        for (k, out) in outputs.iter().enumerate() {
            if out.i != CONSTANT {
                adj[out.i as usize][k] += 1.0;
            }
        }
        sweep(&tape, &mut adj);
        Some(inputs.iter().map(|x| if x.i == CONSTANT { [0.0; FUNCTIONS] } else { adj[x.i as usize] }).collect())
    }
    /// This recording's tape, if it is the innermost one (recordings end in the
    /// opposite order to their starts; a later one left open is dropped with it).
    fn take(&self) -> Option<Tape> {
        TAPES.with_borrow_mut(|tapes| {
            if tapes.len() < self.depth {
                return None;
            }
            tapes.truncate(self.depth);
            tapes.pop()
        })
    }
    /// Variables recorded so far.
    pub fn len(&self) -> usize {
        with_tape(|t| t.len())
    }
    /// Whether nothing has been recorded.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl Drop for Recording {
    fn drop(&mut self) {
        TAPES.with_borrow_mut(|tapes| tapes.truncate(self.depth.saturating_sub(1)));
    }
}

/// The backward sweep: every variable from the last to the first, adding its
/// adjoints into its parents'.
fn sweep(tape: &Tape, adj: &mut [Adjoint]) {
    for i in (0..tape.ops.len()).rev() {
        match tape.ops[i] {
            Op::Leaf => {}
            Op::Unary(a, da) => {
                let x = adj[i];
                if x != [0.0; FUNCTIONS] {
                    for k in 0..FUNCTIONS {
                        adj[a as usize][k] += da * x[k];
                    }
                }
            }
            Op::Binary(a, b, da, db) => {
                let x = adj[i];
                if x != [0.0; FUNCTIONS] {
                    for k in 0..FUNCTIONS {
                        adj[a as usize][k] += da * x[k];
                        adj[b as usize][k] += db * x[k];
                    }
                }
            }
            Op::Out(node) => {
                // A node's outputs are consecutive; it runs once, at its first.
                if i == 0 || !matches!(tape.ops[i - 1], Op::Out(k) if k == node) {
                    tape.nodes[node as usize].backward(i as u32, &tape.values, adj);
                }
            }
        }
    }
}

impl Rev {
    /// A constant.
    #[inline(always)]
    pub fn constant(v: f64) -> Self {
        Self { v, i: CONSTANT }
    }
    /// Whether this is a constant (no record).
    pub fn is_constant(&self) -> bool {
        self.i == CONSTANT
    }
    #[inline(always)]
    fn unary(self, v: f64, da: f64) -> Self {
        if self.i == CONSTANT {
            Self::constant(v)
        } else {
            Self { v, i: with_tape(|t| t.push(Op::Unary(self.i, da), v)) }
        }
    }
    #[inline(always)]
    fn binary(self, o: Self, v: f64, da: f64, db: f64) -> Self {
        match (self.i == CONSTANT, o.i == CONSTANT) {
            (true, true) => Self::constant(v),
            (false, true) => Self { v, i: with_tape(|t| t.push(Op::Unary(self.i, da), v)) },
            (true, false) => Self { v, i: with_tape(|t| t.push(Op::Unary(o.i, db), v)) },
            (false, false) => Self { v, i: with_tape(|t| t.push(Op::Binary(self.i, o.i, da, db), v)) },
        }
    }
}

impl PartialEq for Rev {
    fn eq(&self, other: &Self) -> bool {
        self.v == other.v
    }
}

impl PartialOrd for Rev {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        self.v.partial_cmp(&other.v)
    }
}

impl Add for Rev {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.binary(o, self.v + o.v, 1.0, 1.0)
    }
}
impl Sub for Rev {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.binary(o, self.v - o.v, 1.0, -1.0)
    }
}
impl Mul for Rev {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.binary(o, self.v * o.v, o.v, self.v)
    }
}
impl Div for Rev {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.v;
        let q = self.v * inv;
        // The value as `f64` division gives it; the partials as the tangent's.
        self.binary(o, self.v / o.v, inv, -q * inv)
    }
}
impl Neg for Rev {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.unary(-self.v, -1.0)
    }
}
impl AddAssign for Rev {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl SubAssign for Rev {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl MulAssign for Rev {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

impl Real for Rev {
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        Self::constant(v)
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self.v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.unary(s, 0.5 / s)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.unary(self.v.sin(), self.v.cos())
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.unary(self.v.cos(), -self.v.sin())
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        let r2 = self.v * self.v + x.v * x.v;
        self.binary(x, self.v.atan2(x.v), x.v / r2, -self.v / r2)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.unary(e, e)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        self.unary(self.v.ln(), 1.0 / self.v)
    }
}

/// The circulation's record: `Γ = C1⁻¹ r` with `C1`'s factors kept, for the
/// transposed solves of the backward sweep.
struct Solve {
    lu: FaerLu,
    inputs: Vec<u32>,
}

impl Node for Solve {
    fn backward(&self, first: u32, _values: &[f64], adj: &mut [Adjoint]) {
        let n = self.inputs.len();
        let out = &adj[first as usize..first as usize + n];
        let mut columns = vec![0.0; n * FUNCTIONS];
        for (m, a) in out.iter().enumerate() {
            for k in 0..FUNCTIONS {
                columns[k * n + m] = a[k];
            }
        }
        for column in columns.chunks_mut(n) {
            if column.iter().any(|x| *x != 0.0) {
                self.lu.solve_transpose_in_place(column);
            }
        }
        for (m, &i) in self.inputs.iter().enumerate() {
            for k in 0..FUNCTIONS {
                adj[i as usize][k] += columns[k * n + m];
            }
        }
    }
}

/// Reverse mode solves the value system once and records the solve (Eq 21's
/// adjoint); its matrix and wake sums run on the recording's thread.
impl Factor for Rev {
    type Lu = GaussLu<Self>;
    const DIRECT: bool = true;
    const RECORDS: bool = true;
    fn factor(a: &[Self], n: usize) -> Option<Self::Lu> {
        GaussLu::new(a, n)
    }
    fn direct_circulation(lu: FaerLu, gamma: &[f64], r: &[Self], out: &mut [Self]) {
        with_tape(|t| {
            let inputs: Vec<u32> = r.iter().map(|&x| t.var(x)).collect();
            match t.node(Box::new(Solve { lu, inputs }), gamma.iter().copied()) {
                Some(first) => {
                    for (m, (o, &g)) in out.iter_mut().zip(gamma).enumerate() {
                        *o = Rev { v: g, i: first + m as u32 };
                    }
                }
                None => {
                    for (o, &g) in out.iter_mut().zip(gamma) {
                        *o = Rev::constant(g);
                    }
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    /// Every operation's derivative against the dual numbers' on the same expression.
    #[test]
    fn arithmetic_matches_dual_numbers() {
        fn expr<T: Real>(x: T, y: T) -> T {
            let a = (x * y + x / y - y).sqrt() * x.sin() + y.cos();
            let mut b = a.atan2(x - y) * (x * T::from_f64(0.3)).exp() + (y * y).ln();
            b -= -x;
            b *= y;
            b + T::from_f64(2.0) / x
        }
        let (x0, y0) = (1.3, 0.7);
        let rec = Recording::start();
        let (x, y) = (rec.input(x0), rec.input(y0));
        let e = expr(x, y);
        let v = e.v;
        let adj = rec.finish([e, Rev::constant(0.0), e * e], &[x, y]).expect("a small tape");
        let dx = expr(Dual64::new(x0, 1.0), Dual64::from_re(y0));
        let dy = expr(Dual64::from_re(x0), Dual64::new(y0, 1.0));
        assert_eq!(v, expr(x0, y0), "values as in f64");
        for (k, d) in [(0, dx.eps), (1, dy.eps)] {
            assert!((adj[k][0] - d).abs() < 1e-13 * d.abs().max(1.0), "{} vs {d}", adj[k][0]);
            assert_eq!(adj[k][1], 0.0);
            assert!((adj[k][2] - 2.0 * v * d).abs() < 1e-12 * d.abs().max(1.0));
        }
    }

    /// A recording started while another is open (as a rayon worker may, waiting in
    /// a parallel sum) has its own tape, and the outer one goes on afterwards.
    #[test]
    fn recordings_nest() {
        let outer = Recording::start();
        let x = outer.input(2.0);
        let y = x * x;
        {
            let inner = Recording::start();
            let z = inner.input(3.0);
            let w = z * z * z;
            let adj = inner.finish([w, w, w], &[z]).expect("small");
            assert_eq!(adj[0], [27.0; 3]);
        }
        let y = y * x;
        let adj = outer.finish([y, y, y], &[x]).expect("small");
        assert_eq!(adj[0], [12.0; 3]);
    }
}
