//! One step of the control law, written once over [`Real`]: for one vehicle (`f64`, what
//! `TetherDfl::control` runs) and for four vehicles at once (`Lanes`, what
//! `TetherDfl`'s `Controller::update_lanes` runs when a campaign flies four runs side
//! by side). Every operation is IEEE's, lane by lane, and the functions without a lane form
//! (`atan2`, the angle wrap) run lane by lane through [`Real::each2`] and [`Real::each`], so
//! each lane is bit for bit its vehicle's `f64` step.
//!
//! `A = ∂Φ/∂q̈ = R_C J_q diag(M)` is inverted in closed form: `J_q`'s columns `[d, l ∂d/∂φ,
//! l ∂d/∂δ]` are orthogonal with norms `1, l cos δ, l`, so
//! `A⁻¹ b = diag(M)⁻¹ diag(1, (l cos δ)², l²)⁻¹ J_qᵀ R_Cᵀ b`, that is
//! `[d·u / M₀, ∂d/∂φ·u / (M₁ l cos²δ), ∂d/∂δ·u / (M₂ l)]` with `u = R_Cᵀ b`.

use hitch_core::lanes::{Real, V3, add, cross, mat_tr_vec, mat_vec, scale, sub};
use hitch_core::tether::{ORDER, SeriesModel, SeriesPlatform, ThrustSeries};

/// What one step of the law reads, per vehicle.
#[derive(Debug, Clone, Copy)]
pub(super) struct LawIn<S> {
    pub model: SeriesModel<S>,
    /// `diag(J_R)` of the model (kg·m²).
    pub inertia: V3<S>,
    /// Outer-loop gains `[k₀, k₁, k₂, k₃]` of `l, φ, δ`, and of the yaw `[k₀, k₁]`.
    pub k_q: [[S; 4]; 3],
    pub k_yaw: [S; 2],
    /// With integral action: `k_I` of `l, φ, δ` and `∫ξ` (`None`: the paper's law, no term).
    pub integral: Option<(V3<S>, V3<S>)>,
    /// `T`, `Ṫ` of the dynamic extension at this step.
    pub thrust: S,
    pub thrust_rate: S,
    /// The vehicle's attitude (rows of `R_R`) and body rate.
    pub rot: [V3<S>; 3],
    pub w: V3<S>,
    /// The link coordinates, their rates, and `((sin φ, cos φ), (sin δ, cos δ))`.
    pub q: V3<S>,
    pub q_dot: V3<S>,
    pub trig: ((S, S), (S, S)),
    pub pf: SeriesPlatform<S>,
    /// The reference: `y_q` to the 4th derivative, `ψ` to the 2nd.
    pub r_q: [V3<S>; ORDER],
    pub r_yaw: [S; 3],
}

/// What one step of the law gives, per vehicle.
#[derive(Debug, Clone, Copy)]
pub(super) struct LawOut<S> {
    /// `T̈` and the body torque.
    pub thrust_acc: S,
    pub torque: V3<S>,
    /// `ξ` of `l, φ, δ` to the 3rd derivative, of the yaw to the 1st.
    pub xi: [V3<S>; 4],
    pub xi_yaw: [S; 2],
    /// The model's `q̈`, `q⃛`, the virtual input `v` and the model's link force.
    pub q_dd: V3<S>,
    pub q_ddd: V3<S>,
    pub v: V3<S>,
    pub link_force: S,
    /// `∂ψ̇/∂ω_z`: the yaw row is singular where it vanishes (the caller checks).
    pub h_z: S,
}

#[inline(always)]
fn dot<S: Real>(a: &V3<S>, b: &V3<S>) -> S {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Wrap an angle to `(−π, π]`.
pub(super) fn wrap(a: f64) -> f64 {
    let t = (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    if t == -std::f64::consts::PI { std::f64::consts::PI } else { t }
}

/// `ψ = atan2(R₁₀, R₀₀)`, `ψ̇ = h·ω`, `ψ̈` with `ω̇ = 0`, and `h = ∂ψ̇/∂ω` (body rates; `h_x = 0`).
/// With `a = R₀₀`, `b = R₁₀` and a constant rate, `Ṙe₁ = R (ω × e₁)` and `R̈e₁ = R (ω × (ω ×
/// e₁))` give `ȧ, ḃ, ä, b̈`; then `ψ̇ = (a ḃ − b ȧ)/n` and `ψ̈ = (a b̈ − b ä)/n − ψ̇ ṅ/n` with `n =
/// a² + b²`, `ṅ = 2 (a ȧ + b ḃ)` (the test holds this to the attitude's jet and to finite
/// differences).
#[inline(always)]
pub(super) fn yaw_terms<S: Real>(rot: &[V3<S>; 3], w: &V3<S>) -> (S, S, S, S, S) {
    let (a, b) = (rot[0][0], rot[1][0]);
    let we1 = [S::splat(0.0), w[2], -w[1]];
    let wwe1 = [-(w[1] * w[1] + w[2] * w[2]), w[0] * w[1], w[0] * w[2]];
    let (ad, bd) = (dot(&rot[0], &we1), dot(&rot[1], &we1));
    let (add_, bdd) = (dot(&rot[0], &wwe1), dot(&rot[1], &wwe1));
    let n = a * a + b * b;
    let rate = (a * bd - b * ad) / n;
    let acc = (a * bdd - b * add_) / n - rate * S::splat(2.0) * (a * ad + b * bd) / n;
    let h_y = (rot[1][0] * rot[0][2] - rot[0][0] * rot[1][2]) / n;
    let h_z = (rot[0][0] * rot[1][1] - rot[1][0] * rot[0][1]) / n;
    (b.each2(a, f64::atan2), rate, acc, h_y, h_z)
}

/// One step of the law (the module docs of [`super`]).
#[inline(always)]
pub(super) fn law<S: Real>(i: &LawIn<S>) -> LawOut<S> {
    let m = &i.model;
    let ((sp, cp), (sd, cd)) = i.trig;
    let l = i.q[0];
    let z = S::splat(0.0);
    let d = [cd * cp, -sd, cd * sp];
    let d_phi = [-(cd * sp), z, cd * cp];
    let d_delta = [-(sd * cp), -cd, -(sd * sp)];
    let mm = [m.mass + m.jbar, m.mass, m.mass];
    let one = S::splat(1.0);
    let inv = [one / mm[0], one / (m.mass * l * cd * cd), one / (m.mass * l)];
    let r_c = &i.pf.r_c;
    let a_inv = |b: &V3<S>| {
        let u = mat_tr_vec(r_c, b);
        [dot(&d, &u) * inv[0], dot(&d_phi, &u) * inv[1], dot(&d_delta, &u) * inv[2]]
    };
    let a_mul = |v: &V3<S>| {
        let s = add(
            &add(&scale(&d, mm[0] * v[0]), &scale(&d_phi, l * (mm[1] * v[1]))),
            &scale(&d_delta, l * (mm[2] * v[2])),
        );
        mat_vec(r_c, &s)
    };
    let (rot, w) = (&i.rot, &i.w);
    let (tt, td) = (i.thrust, i.thrust_rate);
    // q̈ and q⃛ of the model at the current state, from Φ = f and Φ̇ = ḟ, each affine in its
    // top input through A: one series of Φ's jets, solved order by order.
    let mut series = ThrustSeries::new(m, &i.q, &i.q_dot, i.trig, &i.pf);
    let z_b = [rot[0][2], rot[1][2], rot[2][2]];
    let q_dd = a_inv(&sub(&scale(&z_b, tt), &series.without_top()));
    series.set_top(&q_dd);
    let wxe3 = [w[1], -w[0], z];
    let f_dot = mat_vec(rot, &add(&[z, z, td], &scale(&wxe3, tt)));
    let q_ddd = a_inv(&sub(&f_dot, &series.without_top()));
    series.set_top(&q_ddd);
    let f_dd0 = series.without_top();
    // Outer loop (eq. 13).
    let r = &i.r_q;
    let xi = [sub(&r[0], &i.q), sub(&r[1], &i.q_dot), sub(&r[2], &q_dd), sub(&r[3], &q_ddd)];
    let mut v = r[4];
    for c in 0..3 {
        let k = &i.k_q[c];
        v[c] += k[0] * xi[0][c] + k[1] * xi[1][c] + k[2] * xi[2][c] + k[3] * xi[3][c];
        if let Some((k_int, int)) = &i.integral {
            v[c] += k_int[c] * int[c];
        }
    }
    // The thrust vector's second derivative that gives q⁽⁴⁾ = v, in the body frame, less the
    // terms without ū: c_b = T̈ e₃ + T ω̇ × e₃.
    let f_dd = add(&a_mul(&v), &f_dd0);
    let cb =
        sub(&sub(&mat_tr_vec(rot, &f_dd), &scale(&wxe3, S::splat(2.0) * td)), &scale(&cross(w, &wxe3), tt));
    let (wd_x, wd_y) = (-cb[1] / tt, cb[0] / tt);
    // Yaw (ZYX): ψ̇ = h·ω, ψ̈ = h·ω̇ + ψ̈|_{ω̇=0}.
    let (psi, psi_rate, psi_acc0, h_y, h_z) = yaw_terms(rot, w);
    let xi_yaw = [(i.r_yaw[0] - psi).each(wrap), i.r_yaw[1] - psi_rate];
    let v4 = i.r_yaw[2] + i.k_yaw[0] * xi_yaw[0] + i.k_yaw[1] * xi_yaw[1];
    let wd_z = (v4 - psi_acc0 - h_y * wd_y) / h_z;
    let j = &i.inertia;
    let jw = [j[0] * w[0], j[1] * w[1], j[2] * w[2]];
    let torque = add(&[j[0] * wd_x, j[1] * wd_y, j[2] * wd_z], &cross(w, &jw));
    LawOut {
        thrust_acc: cb[2],
        torque,
        xi,
        xi_yaw,
        q_dd,
        q_ddd,
        v,
        link_force: m.jbar * q_dd[0] - m.taubar,
        h_z,
    }
}
