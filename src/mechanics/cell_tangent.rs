//! The cells' exact bulk tangent in the step (`integrator.tangent: exact_cells`).
//!
//! The scalar band of [`super::integrator`] bounds the cells' bulk term ½K(J − 1)² by a graph
//! Laplacian, stiff for every relative motion, although its true Gauss–Newton stiffness is rank
//! one per corner (only volume-changing motion is stiff). In the isochoric flow of a
//! contracting muscle that bound adds a numerical damping and inertia scaled by the bulk
//! instead of the shear modulus (docs/integrator-limits.md). Here the step matrix is 3n × 3n:
//!
//! A = (M(1 + hα) + h D̂ + h² K̂) ⊗ I₃ + h² Σ_corners (K/8)/det₀ · ∇det ∇detᵀ
//!
//! with K̂ every other element's scalar bound and only [`TANGENT_MARGIN`] of the cells' bulk
//! bound left in it. ∇det (the corner's triple-product gradient on its four points) is frozen
//! at the last refactorisation: A is refactorised (numerically, into preallocated storage; the
//! symbolic factorisation with its fill-reducing order is computed once) only when some
//! corner's gradient has moved by more than √[`TANGENT_REFRESH`] of its norm. The decision
//! depends only on the positions, so runs stay deterministic.
//!
//! Sliding attachments know their velocity along the line of action e: the unknowns are the
//! velocities in the frame (e, t₁, t₂), and the sliding points' e components are left out of
//! the factorised matrix, their share moved to the right-hand side. Kinematically driven points
//! move their share of the Gauss–Newton term to the right-hand side the same way.

use super::attachments::{Attachments, Dof};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Par, Side};
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;
use std::sync::Arc;

type V3 = Vector3<f64>;

/// Relative squared change ‖∇det − ∇det_frozen‖² / ‖∇det_frozen‖² of any one corner beyond
/// which the step matrix is refactorised at the current positions.
///
/// Stability of the linearly implicit step needs the step matrix to bound the true stiffness
/// by at least half. With ∇det = g₀ + δ, ½(∇det·u)² ≤ (g₀·u)² + (δ·u)², and since δ sums to 0
/// over the corner's points, (δ·u)² ≤ ‖δ‖²/4 · uᵀLu (L the unit Laplacian of the four
/// points). The frozen term covers (g₀·u)², and the isotropic margin must cover the rest:
/// [`TANGENT_MARGIN`] ≥ this threshold. 0.02 (a 14 % change of the gradient) refactorises a
/// few times in a contraction from rest to MVC, never in a steady state.
pub const TANGENT_REFRESH: f64 = 0.02;

/// Share of the cells' isotropic bulk bound (`elements::cell_volume::corner_bound`)
/// kept in the scalar part of the step matrix with the exact tangent: it covers the
/// frozen gradient's error (at least [`TANGENT_REFRESH`], see there) and the Gauss–Newton
/// tangent's neglected term K(J − 1)∇²det, whose relative size is |J − 1| (a few per cent
/// at 10 MPa under the fibres' 0.3 MPa); 0.05 leaves a factor of 2.5 on the first.
pub const TANGENT_MARGIN: f64 = 0.05;

/// No index.
const NONE: u32 = u32::MAX;

/// One lattice cell's bulk terms as the tangent needs them: its eight points in corner order
/// c = di + 2 dj + 4 dk and, per corner, (K/8)/det₀ (0 for a corner left out).
#[derive(Debug, Clone, Copy)]
pub(crate) struct VolumeCell {
    /// The cell's points (lattice indices).
    pub(crate) points: [usize; 8],
    /// (K/8)/det₀ of each corner: its Gauss–Newton stiffness is this times ∇det ∇detᵀ.
    pub(crate) weight: [f64; 8],
}

/// ∇det of a corner's triple product on its four points (c, c^1, c^2, c^4) from the cell's
/// eight positions `p`.
#[inline]
fn corner_gradient(p: &[V3; 8], c: usize) -> [V3; 4] {
    let o = p[c];
    let a = p[c ^ 1] - o;
    let b = p[c ^ 2] - o;
    let d = p[c ^ 4] - o;
    let g = [b.cross(&d), d.cross(&a), a.cross(&b)];
    [-(g[0] + g[1] + g[2]), g[0], g[1], g[2]]
}

/// A corner with its step-matrix bookkeeping.
#[derive(Debug, Clone, Copy)]
struct Corner {
    /// The corner's index in its cell.
    corner: u8,
    /// h² (K/8)/det₀
    hw: f64,
    /// Free index of each of the four points, or NONE.
    free: [u32; 4],
    /// Which of the four points are kinematically driven.
    driven: [bool; 4],
    /// Block index of each ordered pair (x, y) = 4x + y with free[x] ≥ free[y], or NONE.
    blocks: [u32; 16],
}

/// A numeric work buffer for faer, sized once (clones get their own).
struct Scratch {
    req: StackReq,
    buf: MemBuffer,
}

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Self {
            req: self.req,
            buf: MemBuffer::new(self.req),
        }
    }
}

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scratch").field("req", &self.req).finish()
    }
}

/// The 3n × 3n step matrix with the cells' frozen Gauss–Newton tangent, its sparse Cholesky
/// factor and the solve's buffers.
#[derive(Debug, Clone)]
pub(crate) struct CellTangent {
    /// The solve's frame: columns (e, t₁, t₂) with sliding attachments, else the identity.
    basis: Matrix3<f64>,
    rotated: bool,
    /// Per free point: the kind of sliding (0 none, 1 origin, 2 insertion).
    slide_kind: Vec<u8>,
    n_unknown: usize,
    /// Point-block pattern of the lower triangle: (free i, free j), i ≥ j.
    pairs: Vec<(u32, u32)>,
    /// The scalar part of each block (times I₃).
    base: Vec<f64>,
    /// Each block's current value in the solve's frame.
    values: Vec<Matrix3<f64>>,
    /// Each block entry's (row-major 3r + c) position in `csc`, or NONE.
    to_csc: Vec<[u32; 9]>,
    /// Blocks with a sliding point (their known components' share goes to the right-hand side).
    known_blocks: Vec<u32>,
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    csc: Vec<f64>,
    symbolic: Arc<SymbolicCholesky<u32>>,
    factor: Vec<f64>,
    scratch: Scratch,
    corners: Vec<Corner>,
    /// Every cell's points, and where its corners start in `corners` (one more at the end).
    cells: Vec<[usize; 8]>,
    cell_start: Vec<u32>,
    /// Per corner: the threshold times ‖∇det_frozen‖².
    limit: Vec<f64>,
    /// Corners with a kinematically driven point.
    driven_corners: Vec<u32>,
    /// ∇det of every corner at the last factorisation, and a buffer for new ones.
    frozen: Vec<[V3; 4]>,
    fresh: Vec<[V3; 4]>,
    /// Per free point: the known velocity components (solve frame), and the solve's
    /// right-hand sides in the solve frame.
    known: Vec<V3>,
    work_r: Vec<V3>,
    work_g: Vec<V3>,
    /// Per free point and component (3f + c): its unknown's position in the factor's
    /// (fill-reducing) order, or NONE.
    slot: Vec<u32>,
    /// The factor L's columns (diagonal first), in the factor's order, and its runs of
    /// columns with nested patterns (see [`column_groups`]).
    l_col_ptr: Vec<u32>,
    l_row_idx: Vec<u32>,
    groups: Vec<(u32, u32)>,
    /// The two right-hand sides, interleaved per unknown, in the factor's order.
    flat: Vec<[f64; 2]>,
    refactorisations: u64,
    /// The factor is the one at the positions it was built from.
    at_build: bool,
}

/// The scalar step-matrix entries: diagonal (per free point) and couplings (free pairs).
pub(crate) struct ScalarPart<'a> {
    /// Per free point: M(1 + hα) + h² Σ diagonal terms + Σ its couplings' h c + h² k.
    pub(crate) diagonal: &'a [f64],
    /// (free a, free b, h c + h² k) of every coupling between free points.
    pub(crate) off_diagonal: &'a [(usize, usize, f64)],
}

/// The numeric factorisation failed: a pivot was not positive.
#[derive(Debug)]
pub(crate) struct NotPositive;

impl CellTangent {
    /// Builds the pattern, the symbolic factorisation and the first numeric one at `x`.
    ///
    /// # Failures
    /// [`NotPositive`] when the step matrix is not positive definite.
    pub(crate) fn new(
        h: f64,
        att: &Attachments,
        scalar: ScalarPart<'_>,
        terms: &[VolumeCell],
        x: &[V3],
    ) -> Result<Self, NotPositive> {
        let nf = att.free.len();
        let any_sliding = att.free.iter().any(|&p| att.slide_kind[p] != 0);
        let e = att.line_of_action;
        let basis = if any_sliding {
            let helper = if e.x.abs() < 0.9 { V3::x() } else { V3::y() };
            let t1 = helper.cross(&e).normalize();
            Matrix3::from_columns(&[e, t1, e.cross(&t1)])
        } else {
            Matrix3::identity()
        };
        let slide_kind: Vec<u8> = att.free.iter().map(|&p| att.slide_kind[p]).collect();
        let mut unknown = vec![NONE; 3 * nf];
        let mut n_unknown = 0u32;
        for f in 0..nf {
            for c in 0..3 {
                if !(c == 0 && slide_kind[f] != 0) {
                    unknown[3 * f + c] = n_unknown;
                    n_unknown += 1;
                }
            }
        }
        // the point-block pattern
        let mut index: HashMap<(u32, u32), u32> = HashMap::new();
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        let mut base: Vec<f64> = Vec::new();
        let mut block = |i: u32, j: u32, pairs: &mut Vec<(u32, u32)>, base: &mut Vec<f64>| {
            let key = (i.max(j), i.min(j));
            *index.entry(key).or_insert_with(|| {
                pairs.push(key);
                base.push(0.0);
                (pairs.len() - 1) as u32
            })
        };
        for (f, &d) in scalar.diagonal.iter().enumerate() {
            let b = block(f as u32, f as u32, &mut pairs, &mut base);
            base[b as usize] += d;
        }
        for &(a, b, g) in scalar.off_diagonal {
            let k = block(a as u32, b as u32, &mut pairs, &mut base);
            base[k as usize] -= g;
        }
        let h2 = h * h;
        let mut corners = Vec::with_capacity(8 * terms.len());
        let mut cells = Vec::with_capacity(terms.len());
        let mut cell_start = vec![0u32];
        for t in terms {
            for c in 0..8 {
                if t.weight[c] <= 0.0 {
                    continue;
                }
                let points = [c, c ^ 1, c ^ 2, c ^ 4].map(|q| t.points[q]);
                let free = points.map(|p| match att.dof[p] {
                    Dof::Free(f) => f as u32,
                    _ => NONE,
                });
                let driven = points.map(|p| att.dof[p] == Dof::Driven);
                let mut blocks = [NONE; 16];
                for x in 0..4 {
                    for y in 0..4 {
                        if free[x] != NONE && free[y] != NONE && free[x] >= free[y] {
                            blocks[4 * x + y] = block(free[x], free[y], &mut pairs, &mut base);
                        }
                    }
                }
                corners.push(Corner {
                    corner: c as u8,
                    hw: h2 * t.weight[c],
                    free,
                    driven,
                    blocks,
                });
            }
            cells.push(t.points);
            cell_start.push(corners.len() as u32);
        }
        // the blocks, sorted by (column block, row block), into a lower-triangular CSC of
        // the unknowns
        let mut order: Vec<u32> = (0..pairs.len() as u32).collect();
        order.sort_by_key(|&b| (pairs[b as usize].1, pairs[b as usize].0));
        let nu = n_unknown as usize;
        let mut entries: Vec<Vec<(u32, u32, u8)>> = vec![Vec::new(); nu]; // per column: (row, block, entry)
        for &b in &order {
            let (i, j) = pairs[b as usize];
            for r in 0..3 {
                for c in 0..3 {
                    let (row, col) = (unknown[3 * i as usize + r], unknown[3 * j as usize + c]);
                    if row == NONE || col == NONE || row < col {
                        continue;
                    }
                    entries[col as usize].push((row, b, (3 * r + c) as u8));
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(nu + 1);
        let mut row_idx = Vec::new();
        let mut to_csc = vec![[NONE; 9]; pairs.len()];
        col_ptr.push(0u32);
        for col in entries.iter_mut() {
            col.sort_by_key(|&(row, _, _)| row);
            for &(row, b, e) in col.iter() {
                to_csc[b as usize][e as usize] = row_idx.len() as u32;
                row_idx.push(row);
            }
            col_ptr.push(row_idx.len() as u32);
        }
        let sym = SymbolicSparseColMatRef::new_checked(nu, nu, &col_ptr, None, &row_idx);
        // simplicial: the solve below runs on its columns (both right-hand sides in one pass)
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic =
            factorize_symbolic_cholesky(sym, Side::Lower, SymmetricOrdering::Amd, params)
                .map_err(|_| NotPositive)?;
        let req = symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default());
        let SymbolicCholeskyRaw::Simplicial(simplicial) = symbolic.raw() else {
            return Err(NotPositive);
        };
        let l_col_ptr = simplicial.col_ptr().to_vec();
        let l_row_idx = simplicial.row_idx().to_vec();
        // the fill-reducing order: unknown u sits at inv[u] in the factor's order
        let slot: Vec<u32> = match symbolic.perm() {
            Some(perm) => {
                let (_, inv) = perm.arrays();
                unknown
                    .iter()
                    .map(|&u| if u == NONE { NONE } else { inv[u as usize] })
                    .collect()
            }
            None => unknown.clone(),
        };
        let known_blocks = (0..pairs.len() as u32)
            .filter(|&b| {
                let (i, j) = pairs[b as usize];
                slide_kind[i as usize] != 0 || slide_kind[j as usize] != 0
            })
            .collect();
        let driven_corners = (0..corners.len() as u32)
            .filter(|&c| corners[c as usize].driven.iter().any(|&d| d))
            .collect();
        let nnz = row_idx.len();
        let mut t = Self {
            basis,
            rotated: any_sliding,
            slide_kind,
            n_unknown: nu,
            values: vec![Matrix3::zeros(); pairs.len()],
            to_csc,
            known_blocks,
            pairs,
            base,
            col_ptr,
            row_idx,
            csc: vec![0.0; nnz],
            factor: vec![0.0; symbolic.len_val()],
            symbolic: Arc::new(symbolic),
            scratch: Scratch {
                req,
                buf: MemBuffer::new(req),
            },
            driven_corners,
            frozen: vec![[V3::zeros(); 4]; corners.len()],
            fresh: vec![[V3::zeros(); 4]; corners.len()],
            limit: vec![0.0; corners.len()],
            corners,
            cells,
            cell_start,
            known: vec![V3::zeros(); nf],
            work_r: vec![V3::zeros(); nf],
            work_g: vec![V3::zeros(); nf],
            flat: vec![[0.0; 2]; nu],
            slot,
            groups: column_groups(&l_col_ptr, &l_row_idx),
            l_col_ptr,
            l_row_idx,
            refactorisations: 0,
            at_build: true,
        };
        t.fresh_gradients(x);
        std::mem::swap(&mut t.frozen, &mut t.fresh);
        t.factorise()?;
        t.set_limits();
        Ok(t)
    }

    /// Number of numeric refactorisations since the build (the first one not counted).
    pub(crate) fn refactorisations(&self) -> u64 {
        self.refactorisations
    }

    /// ∇det of every corner at `x` into `fresh`; false if one is not finite.
    fn fresh_gradients(&mut self, x: &[V3]) -> bool {
        let mut finite = true;
        for (ci, pts) in self.cells.iter().enumerate() {
            let p: [V3; 8] = pts.map(|i| x[i]);
            let range = self.cell_start[ci] as usize..self.cell_start[ci + 1] as usize;
            for (c, g) in self.corners[range.clone()]
                .iter()
                .zip(&mut self.fresh[range])
            {
                *g = corner_gradient(&p, c.corner as usize);
                finite &= g.iter().all(|v| v.iter().all(|s| s.is_finite()));
            }
        }
        finite
    }

    /// Each corner's refresh limit from its frozen gradient.
    fn set_limits(&mut self) {
        for (l, g) in self.limit.iter_mut().zip(&self.frozen) {
            *l = TANGENT_REFRESH * g.iter().map(|v| v.norm_squared()).sum::<f64>();
        }
    }

    /// Whether some corner's gradient at `x` has moved from its frozen one by more than the
    /// threshold (stops at the first cell that has one).
    fn needs_refresh(&self, x: &[V3]) -> bool {
        for (ci, pts) in self.cells.iter().enumerate() {
            let p: [V3; 8] = pts.map(|i| x[i]);
            let range = self.cell_start[ci] as usize..self.cell_start[ci + 1] as usize;
            for ((c, g0), &limit) in self.corners[range.clone()]
                .iter()
                .zip(&self.frozen[range.clone()])
                .zip(&self.limit[range])
            {
                let g = corner_gradient(&p, c.corner as usize);
                let d2: f64 = (0..4).map(|k| (g[k] - g0[k]).norm_squared()).sum();
                if d2 > limit {
                    return true;
                }
            }
        }
        false
    }

    /// Assembles the blocks from the scalar part and the frozen gradients and factorises.
    fn factorise(&mut self) -> Result<(), NotPositive> {
        for (v, &s) in self.values.iter_mut().zip(&self.base) {
            *v = Matrix3::identity() * s;
        }
        let bt = self.basis.transpose();
        for (c, g) in self.corners.iter().zip(&self.frozen) {
            let gr: [V3; 4] = if self.rotated { g.map(|v| bt * v) } else { *g };
            for x in 0..4 {
                for y in 0..4 {
                    let b = c.blocks[4 * x + y];
                    if b != NONE {
                        self.values[b as usize] += gr[x] * (gr[y].transpose() * c.hw);
                    }
                }
            }
        }
        for (v, pos) in self.values.iter().zip(&self.to_csc) {
            for r in 0..3 {
                for c in 0..3 {
                    let k = pos[3 * r + c];
                    if k != NONE {
                        self.csc[k as usize] = v[(r, c)];
                    }
                }
            }
        }
        let nu = self.n_unknown;
        let sym = SymbolicSparseColMatRef::new_checked(nu, nu, &self.col_ptr, None, &self.row_idx);
        let a = SparseColMatRef::new(sym, &self.csc);
        let stack = MemStack::new(&mut self.scratch.buf);
        self.symbolic
            .factorize_numeric_llt::<f64>(
                &mut self.factor,
                a,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map(|_| ())
            .map_err(|_| NotPositive)
    }

    /// Refactorises at `x` if some corner's gradient has turned past the threshold (or, with
    /// `force`, if the factor is not the one at build, i.e. after a reset to rest).
    pub(crate) fn refresh(&mut self, x: &[V3], force: bool) {
        let due = if force {
            !self.at_build
        } else {
            self.needs_refresh(x)
        };
        if !due || !self.fresh_gradients(x) {
            return;
        }
        std::mem::swap(&mut self.frozen, &mut self.fresh);
        if self.factorise().is_err() {
            // a non-positive pivot (cannot happen for finite positions: the scalar part is
            // positive definite and the Gauss–Newton term semi-definite): keep the old tangent
            std::mem::swap(&mut self.frozen, &mut self.fresh);
            let _ = self.factorise();
            return;
        }
        self.set_limits();
        self.refactorisations += 1;
        self.at_build = force;
    }

    /// Solves A z = `rhs` (and A y = `gf` when `pair`) in place, free points in the model
    /// frame. `rhs` comes with every scalar term; this adds the driven points' Gauss–Newton
    /// share and the sliding points' known components (their e velocity `c_of(kind)`, 0 in
    /// `gf`, whose e components must already be removed).
    pub(crate) fn solve(
        &mut self,
        driven_velocity: Option<V3>,
        c_of: impl Fn(u8) -> f64,
        rhs: &mut [V3],
        gf: &mut [V3],
        pair: bool,
    ) {
        // driven points' share of the Gauss–Newton term: −h² w g_f (Σ_driven g_d · v_d)
        if let Some(vd) = driven_velocity {
            for &c in &self.driven_corners {
                let (corner, g) = (&self.corners[c as usize], &self.frozen[c as usize]);
                let s: f64 = g
                    .iter()
                    .zip(&corner.driven)
                    .filter(|(_, &d)| d)
                    .map(|(gk, _)| gk.dot(&vd))
                    .sum();
                for (gk, &f) in g.iter().zip(&corner.free) {
                    if f != NONE {
                        rhs[f as usize] -= gk * (corner.hw * s);
                    }
                }
            }
        }
        let bt = self.basis.transpose();
        for f in 0..rhs.len() {
            let (r, g) = if self.rotated {
                (bt * rhs[f], bt * gf[f])
            } else {
                (rhs[f], gf[f])
            };
            self.work_r[f] = r;
            self.work_g[f] = g;
            self.known[f] = match self.slide_kind[f] {
                0 => V3::zeros(),
                kind => V3::new(c_of(kind), 0.0, 0.0),
            };
        }
        // the known components' share: r −= A k over the blocks that have one
        for &b in &self.known_blocks {
            let (i, j) = self.pairs[b as usize];
            let (i, j) = (i as usize, j as usize);
            let m = &self.values[b as usize];
            self.work_r[i] -= m * self.known[j];
            if i != j {
                self.work_r[j] -= m.transpose() * self.known[i];
            }
        }
        for f in 0..rhs.len() {
            for c in 0..3 {
                let u = self.slot[3 * f + c];
                if u != NONE {
                    self.flat[u as usize] = [self.work_r[f][c], self.work_g[f][c]];
                }
            }
        }
        let _ = pair; // both columns cost one pass over the factor
        solve_pair(
            &self.l_col_ptr,
            &self.l_row_idx,
            &self.groups,
            &self.factor,
            &mut self.flat,
        );
        for f in 0..rhs.len() {
            let (mut r, mut g) = (self.known[f], V3::zeros());
            for c in 0..3 {
                let u = self.slot[3 * f + c];
                if u != NONE {
                    [r[c], g[c]] = self.flat[u as usize];
                }
            }
            if self.rotated {
                rhs[f] = self.basis * r;
                gf[f] = self.basis * g;
            } else {
                rhs[f] = r;
                gf[f] = g;
            }
        }
    }
}

/// Widest run of columns [`solve_pair`] treats as one.
const MAX_GROUP: usize = 16;

/// Runs (first column, width ≤ [`MAX_GROUP`]) of consecutive columns of L (by columns,
/// diagonal first, rows sorted) whose patterns nest: column c + 1's rows are column c's after
/// its first off-diagonal row, which is c + 1. The columns of a run then share their rows
/// below the run, so the solve reads each of those rows once for the whole run. (A point's
/// three velocity components are such a run, and so are the fill-reducing order's separators.)
fn column_groups(col_ptr: &[u32], row_idx: &[u32]) -> Vec<(u32, u32)> {
    let n = col_ptr.len() - 1;
    let rows = |c: usize| &row_idx[col_ptr[c] as usize + 1..col_ptr[c + 1] as usize];
    let mut groups = Vec::new();
    let mut j = 0;
    while j < n {
        let mut w = 1;
        while j + w < n && w < MAX_GROUP {
            let (prev, next) = (rows(j + w - 1), rows(j + w));
            if prev.first() == Some(&((j + w) as u32)) && &prev[1..] == next {
                w += 1;
            } else {
                break;
            }
        }
        groups.push((j as u32, w as u32));
        j += w;
    }
    groups
}

/// Solves L Lᵀ x = b in place for two right-hand sides interleaved per row, L lower
/// triangular by columns with the diagonal first (`col_ptr`, `row_idx`, `l`) and `groups` its
/// runs of nested columns ([`column_groups`]): one pass over L in each direction for both
/// right-hand sides, each row below a run gathered or scattered once per run.
fn solve_pair(
    col_ptr: &[u32],
    row_idx: &[u32],
    groups: &[(u32, u32)],
    l: &[f64],
    x: &mut [[f64; 2]],
) {
    let mut offs = [0usize; MAX_GROUP];
    let mut xs = [[0.0f64; 2]; MAX_GROUP];
    for &(j, w) in groups {
        let (j, w) = (j as usize, w as usize);
        // the run's diagonal block
        for k in 0..w {
            let s = col_ptr[j + k] as usize;
            let d = l[s];
            let xk = [x[j + k][0] / d, x[j + k][1] / d];
            x[j + k] = xk;
            xs[k] = xk;
            for q in 1..w - k {
                let v = l[s + q];
                x[j + k + q][0] -= v * xk[0];
                x[j + k + q][1] -= v * xk[1];
            }
            offs[k] = s + w - k;
        }
        // the rows below it
        let m = col_ptr[j + 1] as usize - offs[0];
        for (t, &i) in row_idx[offs[0]..offs[0] + m].iter().enumerate() {
            let mut acc = [0.0; 2];
            for k in 0..w {
                let v = l[offs[k] + t];
                acc[0] += v * xs[k][0];
                acc[1] += v * xs[k][1];
            }
            let xi = &mut x[i as usize];
            xi[0] -= acc[0];
            xi[1] -= acc[1];
        }
    }
    for &(j, w) in groups.iter().rev() {
        let (j, w) = (j as usize, w as usize);
        for k in 0..w {
            offs[k] = col_ptr[j + k] as usize + w - k;
            xs[k] = x[j + k];
        }
        let m = col_ptr[j + 1] as usize - offs[0];
        for (t, &i) in row_idx[offs[0]..offs[0] + m].iter().enumerate() {
            let xi = x[i as usize];
            for k in 0..w {
                let v = l[offs[k] + t];
                xs[k][0] -= v * xi[0];
                xs[k][1] -= v * xi[1];
            }
        }
        for k in (0..w).rev() {
            let s = col_ptr[j + k] as usize;
            let mut acc = xs[k];
            for q in 1..w - k {
                let v = l[s + q];
                acc[0] -= v * x[j + k + q][0];
                acc[1] -= v * x[j + k + q][1];
            }
            let d = l[s];
            x[j + k] = [acc[0] / d, acc[1] / d];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::needless_range_loop)] // (i, j) read clearer as matrix indices
    fn pair_solve_matches_a_dense_cholesky() {
        // a lower-triangular L by columns, diagonal first, with two runs of nested columns
        let n = 7;
        let mut dense = vec![vec![0.0; n]; n];
        let (mut col_ptr, mut row_idx, mut l) = (vec![0u32], Vec::new(), Vec::new());
        let pattern: [&[usize]; 7] = [
            &[0, 1, 2, 4, 6],
            &[1, 2, 4, 6],
            &[2, 4, 6],
            &[3, 5],
            &[4, 5, 6],
            &[5, 6],
            &[6],
        ];
        for (j, rows) in pattern.iter().enumerate() {
            for i in j..n {
                if rows.contains(&i) {
                    let v = if i == j {
                        2.0 + j as f64
                    } else {
                        0.3 - 0.1 * i as f64
                    };
                    dense[i][j] = v;
                    row_idx.push(i as u32);
                    l.push(v);
                }
            }
            col_ptr.push(row_idx.len() as u32);
        }
        let z: Vec<[f64; 2]> = (0..n).map(|i| [i as f64 - 2.0, (i as f64).cos()]).collect();
        // b = L Lᵀ z
        let mut b = vec![[0.0; 2]; n];
        for i in 0..n {
            for j in 0..n {
                let a: f64 = (0..n).map(|k| dense[i][k] * dense[j][k]).sum();
                b[i][0] += a * z[j][0];
                b[i][1] += a * z[j][1];
            }
        }
        let groups = column_groups(&col_ptr, &row_idx);
        // columns 0–2 nest (rows below: 3, 6), and so do 4–6 (no pattern below)
        assert_eq!(groups, vec![(0, 3), (3, 1), (4, 3)]);
        let mut single = b.clone();
        solve_pair(&col_ptr, &row_idx, &groups, &l, &mut b);
        for (p, q) in b.iter().zip(&z) {
            assert!(
                (p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12,
                "{p:?} {q:?}"
            );
        }
        // the same with every column on its own
        let ones: Vec<(u32, u32)> = (0..n as u32).map(|c| (c, 1)).collect();
        solve_pair(&col_ptr, &row_idx, &ones, &l, &mut single);
        for (p, q) in single.iter().zip(&z) {
            assert!(
                (p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12,
                "{p:?} {q:?}"
            );
        }
    }

    #[test]
    fn corner_gradient_is_the_triple_products_derivative() {
        let x = [
            V3::new(0.0, 0.0, 0.0),
            V3::new(1.1, 0.1, -0.05),
            V3::new(0.05, 0.9, 0.1),
            V3::new(-0.1, 0.05, 1.2),
        ];
        // the cell's corner 0 with its neighbours 1, 2, 4 at x[0..4]
        let mut p = [V3::zeros(); 8];
        (p[0], p[1], p[2], p[4]) = (x[0], x[1], x[2], x[3]);
        let det = |x: &[V3]| (x[1] - x[0]).dot(&(x[2] - x[0]).cross(&(x[3] - x[0])));
        let g = corner_gradient(&p, 0);
        let h = 1e-7;
        for p in 0..4 {
            for c in 0..3 {
                let mut xp = x;
                xp[p][c] += h;
                let mut xm = x;
                xm[p][c] -= h;
                let fd = (det(&xp) - det(&xm)) / (2.0 * h);
                assert!((g[p][c] - fd).abs() < 1e-7, "{p} {c}: {} vs {fd}", g[p][c]);
            }
        }
        assert!(g.iter().sum::<V3>().norm() < 1e-15);
    }
}
