//! The measurement updates of [`super::Eskf`]: the gated Joseph-form update, the GNSS,
//! motion-capture and heading models, and fusion of late measurements at their capture time
//! (see the parent module's docs for the equations).

use super::{Eskf, Snapshot, wrap};
use hitch_core::so3::{self, hat};
use hitch_core::{GnssSample, ImuSample, Measurement};
use nalgebra::{SMatrix, SVector, UnitQuaternion, Vector3};

/// Inverse of a symmetric positive-definite `M × M` matrix through its Cholesky factor
/// `S = L Lᵀ`: `S⁻¹ = L⁻ᵀ L⁻¹`, with `M` square roots and `M` divisions; `None` when `S` is not
/// positive definite (or not finite). For the small innovation covariances of the updates, a
/// third of the time of the general factorisation and solve.
// Triangular index arithmetic (rows i, columns j, inner k) reads as the textbook recurrences.
#[allow(clippy::needless_range_loop)]
pub(super) fn spd_inverse<const M: usize>(s: &SMatrix<f64, M, M>) -> Option<SMatrix<f64, M, M>> {
    let mut l = [[0.0; M]; M];
    let mut inv_diag = [0.0; M];
    for j in 0..M {
        let mut d = s[(j, j)];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        l[j][j] = d.sqrt();
        inv_diag[j] = 1.0 / l[j][j];
        for i in j + 1..M {
            let mut v = s[(i, j)];
            for k in 0..j {
                v -= l[i][k] * l[j][k];
            }
            l[i][j] = v * inv_diag[j];
        }
    }
    // L⁻¹, lower triangular.
    let mut li = [[0.0; M]; M];
    for j in 0..M {
        li[j][j] = inv_diag[j];
        for i in j + 1..M {
            let mut v = 0.0;
            for k in j..i {
                v -= l[i][k] * li[k][j];
            }
            li[i][j] = v * inv_diag[i];
        }
    }
    // L⁻ᵀ L⁻¹ on the upper triangle, mirrored: exactly symmetric.
    let mut g = SMatrix::<f64, M, M>::zeros();
    for b in 0..M {
        for a in 0..=b {
            g[(a, b)] = (b..M).map(|k| li[k][a] * li[k][b]).sum();
            g[(b, a)] = g[(a, b)];
        }
    }
    Some(g)
}

/// One 3-column block of a measurement Jacobian `H` (`M` rows), by its structure, so the
/// update does only the work the structure needs: zero (skipped), three rows of the identity
/// starting at `Rows(r0)` with the other rows zero (copies), or general.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Block<const M: usize> {
    Zero,
    Rows(usize),
    Dense(SMatrix<f64, M, 3>),
}

/// A measurement Jacobian `M × 15` as its five 3-column blocks (`δp, δv, δθ, δb_a, δb_g`).
pub(super) type Blocks<const M: usize> = [Block<M>; 5];

/// The blocks of a dense `H`, classified.
#[cfg(test)]
pub(super) fn blocks_of<const M: usize>(h: &SMatrix<f64, M, 15>) -> Blocks<M> {
    std::array::from_fn(|b| {
        let hb = h.fixed_columns::<3>(3 * b).into_owned();
        if hb.iter().all(|v| *v == 0.0) {
            return Block::Zero;
        }
        (0..M.saturating_sub(2)).find(|&r0| hb == rows_block::<M>(r0)).map_or(Block::Dense(hb), Block::Rows)
    })
}

/// The `M × 3` block with the identity in rows `r0..r0 + 3`.
fn rows_block<const M: usize>(r0: usize) -> SMatrix<f64, M, 3> {
    SMatrix::from_fn(|row, t| if row >= r0 && row - r0 == t { 1.0 } else { 0.0 })
}

/// The dense `H` of its blocks.
pub(super) fn dense_of<const M: usize>(blocks: &Blocks<M>) -> SMatrix<f64, M, 15> {
    let mut h = SMatrix::<f64, M, 15>::zeros();
    for (b, blk) in blocks.iter().enumerate() {
        match blk {
            Block::Zero => {}
            Block::Rows(r0) => h.fixed_columns_mut::<3>(3 * b).copy_from(&rows_block::<M>(*r0)),
            Block::Dense(m) => h.fixed_columns_mut::<3>(3 * b).copy_from(m),
        }
    }
    h
}

impl Eskf {
    /// A gated Joseph-form update with residual `r`, dense Jacobian `h`, noise variances
    /// `rdiag`: [`Self::update_blocks`] with `h`'s blocks classified. Returns false when gated
    /// out.
    #[cfg(test)]
    pub(super) fn update<const M: usize>(
        &mut self,
        r: &SVector<f64, M>,
        h: &SMatrix<f64, M, 15>,
        rdiag: &SVector<f64, M>,
    ) -> bool {
        self.update_blocks(r, &blocks_of(h), rdiag)
    }

    /// A gated Joseph-form update with residual `r`, Jacobian `h` by its 3-column blocks,
    /// noise variances `rdiag`. Returns false when gated out.
    ///
    /// `H` is used by its non-zero blocks only (a GNSS fix without lever arm touches `p` and
    /// `v`, a heading `θ`). The covariance is Joseph's `(I − KH) P (I − KH)ᵀ + K R Kᵀ`
    /// for the gain actually used, `K = U G` (`U = PHᵀ`, `G` the computed `S⁻¹`), which is
    /// `P − U C Uᵀ` with `C = G + Gᵀ − G S Gᵀ` formed in the measurement space; evaluated on
    /// the upper triangle and mirrored, so the result is symmetric by construction.
    pub(super) fn update_blocks<const M: usize>(
        &mut self,
        r: &SVector<f64, M>,
        h: &Blocks<M>,
        rdiag: &SVector<f64, M>,
    ) -> bool {
        // Plain column arrays (`x[c][i]`: row i of column c) for the 15 × M products; P is
        // column-major, so its column j is `p[15 j .. 15 j + 15]`.
        let p: &[f64] = self.p.as_slice();
        let col = |j: usize| -> &[f64] { &p[15 * j..15 * j + 15] };
        // P Hᵀ and H P Hᵀ, block by block.
        let mut ph = [[0.0; 15]; M];
        let mut s = SMatrix::<f64, M, M>::from_diagonal(rdiag);
        for (b, blk) in h.iter().enumerate() {
            match blk {
                Block::Zero => {}
                Block::Rows(r0) => {
                    for t in 0..3 {
                        ph[r0 + t].copy_from_slice(col(3 * b + t));
                    }
                }
                Block::Dense(hb) => {
                    for (c, phc) in ph.iter_mut().enumerate() {
                        for t in 0..3 {
                            let w = hb[(c, t)];
                            if w != 0.0 {
                                for (o, x) in phc.iter_mut().zip(col(3 * b + t)) {
                                    *o += w * x;
                                }
                            }
                        }
                    }
                }
            }
        }
        for (b, blk) in h.iter().enumerate() {
            for c in 0..M {
                match blk {
                    Block::Zero => {}
                    Block::Rows(r0) => {
                        for t in 0..3 {
                            s[(r0 + t, c)] += ph[c][3 * b + t];
                        }
                    }
                    Block::Dense(hb) => {
                        for a in 0..M {
                            s[(a, c)] += (0..3).map(|t| hb[(a, t)] * ph[c][3 * b + t]).sum::<f64>();
                        }
                    }
                }
            }
        }
        // S⁻¹ once (M × M, through its Cholesky factor): the gain is then products.
        let Some(s_inv) = spd_inverse(&s) else { return false };
        let d2 = r.dot(&(s_inv * r));
        if d2.is_nan() || d2 > self.gates[M.min(6)] {
            return false;
        }
        // The gain is K = U G with U = P Hᵀ, G = S⁻¹ as computed. Joseph's covariance for that
        // gain, (I − KH) P (I − KH)ᵀ + K R Kᵀ = P − U C Uᵀ with C = G + Gᵀ − G S Gᵀ, formed in
        // the measurement space (M × M); an error E in G leaves C = S⁻¹ − E S Eᵀ: second order.
        // `spd_inverse` returns an exactly symmetric G, so C = 2G − G (S G), on the upper
        // triangle and mirrored.
        let sg = s * s_inv;
        let mut c = SMatrix::<f64, M, M>::zeros();
        for b in 0..M {
            for a in 0..=b {
                let gsg: f64 = (0..M).map(|k| s_inv[(a, k)] * sg[(k, b)]).sum();
                c[(a, b)] = 2.0 * s_inv[(a, b)] - gsg;
                c[(b, a)] = c[(a, b)];
            }
        }
        // V = U C, then P − V Uᵀ on the upper triangle, column by column (contiguous axpys,
        // which vectorise), mirrored.
        let mut v = [[0.0; 15]; M];
        for (col, vc) in v.iter_mut().enumerate() {
            for (m, um) in ph.iter().enumerate() {
                let a = c[(m, col)];
                for (o, x) in vc.iter_mut().zip(um) {
                    *o += a * x;
                }
            }
        }
        for (j, pc) in self.p.as_mut_slice().chunks_exact_mut(15).enumerate() {
            for m in 0..M {
                let a = ph[m][j];
                for (o, vm) in pc[..=j].iter_mut().zip(&v[m]) {
                    *o -= vm * a;
                }
            }
        }
        let pa: &mut [f64; 225] = self.p.as_mut_slice().try_into().expect("15 x 15");
        for j in 0..15 {
            for i in 0..j {
                pa[15 * i + j] = pa[15 * j + i];
            }
        }
        // δx = K r = U (G r).
        let gr = s_inv * r;
        let dx = SVector::<f64, 15>::from_fn(|i, _| (0..M).map(|m| ph[m][i] * gr[m]).sum());
        self.x = self.x.plus(&dx);
        true
    }

    /// The GNSS measurement model at the current state: the predicted antenna position and
    /// velocity `[p + R l, v + R (ω̃ × l)]` and their Jacobian `H` (6 × 15; the first three rows
    /// are the position's); see the module docs.
    pub fn gnss_model(&self) -> (SVector<f64, 6>, SMatrix<f64, 6, 15>) {
        let (z, blocks) = self.gnss_blocks();
        (z, dense_of(&blocks))
    }

    /// [`Self::gnss_model`] with `H` by its blocks (the lever-arm blocks are zero without a
    /// lever arm).
    fn gnss_blocks(&self) -> (SVector<f64, 6>, Blocks<6>) {
        let r_wb = self.x.q.to_rotation_matrix().into_inner();
        let l = self.params.gnss_lever_arm_b;
        let wl = self.rate().cross(&l);
        let (p, v) = (self.x.p + r_wb * l, self.x.v + r_wb * wl);
        let z = SVector::<f64, 6>::from_iterator(p.iter().chain(v.iter()).copied());
        if l == Vector3::zeros() {
            return (z, [Block::Rows(0), Block::Rows(3), Block::Zero, Block::Zero, Block::Zero]);
        }
        let mut h_theta = SMatrix::<f64, 6, 3>::zeros();
        h_theta.fixed_rows_mut::<3>(0).copy_from(&(-(r_wb * hat(&l))));
        h_theta.fixed_rows_mut::<3>(3).copy_from(&(-(r_wb * hat(&wl))));
        let mut h_bg = SMatrix::<f64, 6, 3>::zeros();
        h_bg.fixed_rows_mut::<3>(3).copy_from(&(r_wb * hat(&l)));
        (z, [Block::Rows(0), Block::Rows(3), Block::Dense(h_theta), Block::Zero, Block::Dense(h_bg)])
    }

    /// Gated update with a GNSS fix: position (3) and, when present, velocity (3).
    fn gnss_update(&mut self, g: &GnssSample) -> bool {
        let pr = &self.params;
        let sp = g.std_p_w.unwrap_or(Vector3::new(
            pr.gnss_horizontal_std,
            pr.gnss_horizontal_std,
            pr.gnss_vertical_std,
        ));
        let s2 = sp.map(|s| s * s);
        let (z_hat, h) = self.gnss_blocks();
        let rp: Vector3<f64> = g.p_w - z_hat.fixed_rows::<3>(0);
        match g.v_w {
            None => {
                // The position rows: the velocity block drops out.
                let h3 = h.map(|b| match b {
                    Block::Rows(0) => Block::Rows(0),
                    Block::Dense(m) if m.fixed_rows::<3>(0).iter().any(|v| *v != 0.0) => {
                        Block::Dense(m.fixed_rows::<3>(0).into_owned())
                    }
                    _ => Block::Zero,
                });
                self.update_blocks(&rp, &h3, &s2)
            }
            Some(v) => {
                let sv = g.std_v.unwrap_or(pr.gnss_velocity_std);
                let rv: Vector3<f64> = v - z_hat.fixed_rows::<3>(3);
                let r = SVector::<f64, 6>::from_iterator(rp.iter().chain(rv.iter()).copied());
                let rd = SVector::<f64, 6>::from_iterator(s2.iter().copied().chain([sv * sv; 3]));
                self.update_blocks(&r, &h, &rd)
            }
        }
    }

    /// The heading Jacobian row `∂ψ/∂δθ` at attitude `q`.
    pub fn heading_jacobian(q: &UnitQuaternion<f64>) -> Vector3<f64> {
        let r = q.to_rotation_matrix().into_inner();
        let n = r[(0, 0)].powi(2) + r[(1, 0)].powi(2);
        Vector3::new(
            0.0,
            (r[(1, 0)] * r[(0, 2)] - r[(0, 0)] * r[(1, 2)]) / n,
            (r[(0, 0)] * r[(1, 1)] - r[(1, 0)] * r[(0, 1)]) / n,
        )
    }

    /// Fuse `y` at the current state; returns whether it was accepted.
    pub(super) fn fuse(&mut self, y: &Measurement) -> bool {
        let ok = match y {
            Measurement::Gnss(g) => {
                let ok = self.gnss_update(g);
                self.last_gnss_rejected = !ok;
                if ok {
                    self.counters.gnss_fused += 1
                } else {
                    self.counters.gnss_rejected += 1
                }
                ok
            }
            Measurement::Mocap(m) => {
                let h = [Block::Rows(0), Block::Zero, Block::Rows(3), Block::Zero, Block::Zero];
                let rp = m.p_w - self.x.p;
                let rt = so3::log(&(self.x.q.inverse() * m.q_wb));
                let r = SVector::<f64, 6>::from_iterator(rp.iter().chain(rt.iter()).copied());
                let (sp, sa) =
                    (self.params.mocap_position_std.powi(2), self.params.mocap_attitude_std.powi(2));
                let rd = SVector::<f64, 6>::from_column_slice(&[sp, sp, sp, sa, sa, sa]);
                let ok = self.update_blocks(&r, &h, &rd);
                if ok {
                    self.counters.mocap_fused += 1
                } else {
                    self.counters.mocap_rejected += 1
                }
                ok
            }
            Measurement::Heading(hd) => {
                let r_wb = self.x.q.to_rotation_matrix().into_inner();
                let psi = r_wb[(1, 0)].atan2(r_wb[(0, 0)]);
                let hb = Block::Dense(Self::heading_jacobian(&self.x.q).transpose());
                let h = [Block::Zero, Block::Zero, hb, Block::Zero, Block::Zero];
                let r = SVector::<f64, 1>::new(wrap(hd.yaw - psi));
                let ok = self.update_blocks(&r, &h, &SVector::<f64, 1>::new(self.params.heading_std.powi(2)));
                if ok {
                    self.counters.heading_fused += 1
                } else {
                    self.counters.heading_rejected += 1
                }
                ok
            }
            _ => false,
        };
        if ok {
            self.last_aiding_t = self.last_aiding_t.max(y.t());
        }
        ok
    }

    /// Go back to `t_m`, fuse `y` there and re-propagate to the present with the stored IMU
    /// samples. False when `t_m` is older than the history.
    pub(super) fn fuse_late(&mut self, y: &Measurement, t_m: f64) -> bool {
        let Some(i) = self.history.iter().rposition(|s| s.t <= t_m + 1e-12) else {
            self.counters.too_old += 1;
            return false;
        };
        let s = self.history[i].clone();
        let later: Vec<ImuSample> = self.history.iter().skip(i + 1).map(|s| s.imu).collect();
        self.history.truncate(i + 1);
        self.x = s.x;
        self.p = s.p;
        let mut prev = s.imu;
        // The part of the next interval up to t_m, with the sample interpolated linearly; the
        // fused state at t_m becomes a snapshot of its own, so a later measurement in the same
        // interval keeps this one's correction.
        let mut partial = false;
        if let Some(next) = later.first()
            && t_m > s.t + 1e-12
        {
            let f = (t_m - s.t) / (next.t - s.t);
            let mid = ImuSample {
                t: t_m,
                gyro_b: prev.gyro_b + (next.gyro_b - prev.gyro_b) * f,
                accel_b: prev.accel_b + (next.accel_b - prev.accel_b) * f,
            };
            self.step(&prev, &mid);
            prev = mid;
            partial = true;
        }
        let ok = self.fuse(y);
        if partial {
            self.history.push_back(Snapshot { t: prev.t, x: self.x, p: self.p, imu: prev });
        } else if let Some(b) = self.history.back_mut() {
            b.x = self.x;
            b.p = self.p;
        }
        for imu in later {
            self.step(&prev, &imu);
            self.push_history(imu);
            prev = imu;
        }
        self.last_imu = Some(prev);
        self.counters.late_fused += 1;
        ok
    }
}
