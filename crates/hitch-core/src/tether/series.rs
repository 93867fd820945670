//! `Φ`'s time derivatives order by order, for a controller that solves for one derivative of
//! `q` at each order (the dynamic feedback linearisation of `hitch-control::tether_dfl`).
//!
//! The controller needs `q̈` from `Φ = f`, then `q⃛` from `Φ̇ = ḟ`, then `Φ̈` with `q⁗ = 0`. Each
//! derivative is affine in its top input with the same matrix (the module docs of
//! [`super`]):
//!
//! ```text
//! Φ⁽ⁿ⁾ = ∂Φ/∂q̈ · q⁽ⁿ⁺²⁾ + Φ⁽ⁿ⁾|_{q⁽ⁿ⁺²⁾ = 0}
//! ```
//!
//! Three jet evaluations of 3, 4 and 5 coefficients give the three parts, and a product of jets
//! of `N` coefficients costs `N (N + 1)/2` coefficient products: 6 + 10 + 15 in all.
//! [`ThrustSeries`] evaluates the jets once, coefficient by coefficient (every jet recurrence
//! computes coefficient `k` from coefficients `≤ k` only, Griewank & Walther ch. 13): it
//! computes coefficient `k` of every intermediate with `q`'s coefficient `k` zero, hands back
//! `Φ⁽ᵏ⁻²⁾` without its top term, and when told `q⁽ᵏ⁾` adds that coefficient's part, which is
//! linear in it with coefficients fixed by the values at order 0:
//!
//! ```text
//! Δ(sin φ)ₖ = cos φ₀ Δφₖ,  Δ(cos φ)ₖ = −sin φ₀ Δφₖ   (likewise δ)
//! Δdₖ = ∂d/∂φ Δφₖ + ∂d/∂δ Δδₖ
//! Δ(R_C d)ₖ = R_C(t₀) Δdₖ,  Δ(p_R)ₖ = R_C(t₀) J_q Δqₖ,  Δ(f_L)ₖ₋₂ = J̄_W (k − 1) k Δlₖ
//! ```
//!
//! and, in the transport `u = R_C v` (the recursion of [`crate::jet::AttitudeJet`], `vⱼ₊₁ = ω
//! × vⱼ + v̇ⱼ`), `Δ(vⱼ)ₖ₋ⱼ = k!/(k − j)! Δdₖ`. The cost is one evaluation of 15 plus those
//! corrections. The results are the three jets' to round-off (a test holds them to each
//! other).

use super::{LinkTrig, ORDER, PlatformState, TetherModel};
use nalgebra::{Matrix3, Vector3};

/// `n!` for the orders used here.
const FACT: [f64; ORDER] = [1.0, 1.0, 2.0, 6.0, 24.0];

/// `Φ`'s derivatives for a controller that solves for `q`'s top derivative order by order
/// (see the [module docs](self)).
///
/// ```
/// use hitch_core::tether::{
///     LinkTrig, PlatformState, TetherModel, ThrustSeries, link_direction, thrust_sensitivity,
/// };
/// use nalgebra::{Matrix3, UnitQuaternion, Vector3};
///
/// let m = TetherModel::paper();
/// let pf = PlatformState::at_rest(Vector3::zeros(), UnitQuaternion::identity());
/// let (q, q_dot) = (Vector3::new(2.0, 1.2, 0.1), Vector3::zeros());
/// let a_inv = thrust_sensitivity(&m, &q, &Matrix3::identity()).try_inverse().unwrap();
/// let mut s = ThrustSeries::new(&m, &q, &q_dot, &LinkTrig::new(&q), &pf);
/// // The thrust vector f asks for q̈ = A⁻¹ (f − Φ|_{q̈=0}): weight and the winch's steady pull
/// // hold the link still.
/// let f = Vector3::z() * (m.mass * m.gravity) + link_direction(q.y, q.z) * m.steady_link_force();
/// let q_ddot = a_inv * (f - s.without_top());
/// assert!(q_ddot.norm() < 1e-12);
/// s.set_top(&q_ddot);
/// // Then Φ̇ without its q⃛ term: zero, nothing moves.
/// assert!(s.without_top().norm() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct ThrustSeries {
    /// `m`, `J̄_W`, `τ̄_W`, `g` of the model.
    mass: f64,
    jbar: f64,
    taubar: f64,
    gravity: f64,
    /// `R_C(t₀)` and `ω_C`'s Taylor coefficients (in `F_C`).
    r0: Matrix3<f64>,
    w: [Vector3<f64>; ORDER],
    /// `p_C`'s Taylor coefficients.
    p_c: [Vector3<f64>; ORDER],
    /// `q`'s Taylor coefficients known so far (zero beyond).
    q: [Vector3<f64>; ORDER],
    /// Taylor coefficients of `sin φ, cos φ, sin δ, cos δ`.
    sp: [f64; ORDER],
    cp: [f64; ORDER],
    sd: [f64; ORDER],
    cd: [f64; ORDER],
    /// `v[j][i]`: coefficient `i` of the transport's `vⱼ` (`v₀ = d_C`), for `i + j < ORDER`.
    v: [[Vector3<f64>; ORDER]; ORDER],
    /// `R_C d_C`, `p_R` and `f_L`, Taylor coefficients.
    d_w: [Vector3<f64>; ORDER],
    p_r: [Vector3<f64>; ORDER],
    f_l: [f64; ORDER],
    /// `∂d_C/∂φ`, `∂d_C/∂δ` at `t₀`.
    d_phi: Vector3<f64>,
    d_delta: Vector3<f64>,
    /// The coefficient of `q` to be found next (2, 3, 4; 5 when done), and whether its part
    /// without it is computed.
    k: usize,
    ready: bool,
}

impl ThrustSeries {
    /// At the link coordinates `q`, `q̇` (their sines and cosines in `trig`, which must be
    /// [`LinkTrig::new`] of `q`) on the platform `pf`: the part of `Φ` known before `q̈`.
    pub fn new(
        model: &TetherModel,
        q: &Vector3<f64>,
        q_dot: &Vector3<f64>,
        trig: &LinkTrig,
        pf: &PlatformState,
    ) -> Self {
        let ((sp0, cp0), (sd0, cd0)) = (trig.phi, trig.delta);
        let mut w = [Vector3::zeros(); ORDER];
        for (k, wk) in w.iter_mut().enumerate().take(ORDER - 1) {
            *wk = pf.w_c[k] * (1.0 / FACT[k]);
        }
        let mut qs = [Vector3::zeros(); ORDER];
        qs[0] = *q;
        qs[1] = *q_dot;
        let mut s = Self {
            mass: model.mass,
            jbar: model.jbar(),
            taubar: model.taubar(),
            gravity: model.gravity,
            r0: pf.q_wc.to_rotation_matrix().into_inner(),
            w,
            p_c: std::array::from_fn(|k| pf.p_w[k] * (1.0 / FACT[k])),
            q: qs,
            sp: [sp0, 0.0, 0.0, 0.0, 0.0],
            cp: [cp0, 0.0, 0.0, 0.0, 0.0],
            sd: [sd0, 0.0, 0.0, 0.0, 0.0],
            cd: [cd0, 0.0, 0.0, 0.0, 0.0],
            v: [[Vector3::zeros(); ORDER]; ORDER],
            d_w: [Vector3::zeros(); ORDER],
            p_r: [Vector3::zeros(); ORDER],
            f_l: [0.0; ORDER],
            d_phi: Vector3::new(-cd0 * sp0, 0.0, cd0 * cp0),
            d_delta: Vector3::new(-sd0 * cp0, -cd0, -sd0 * sp0),
            k: 0,
            ready: false,
        };
        s.coefficient::<0>();
        s.coefficient::<1>();
        s.k = 2;
        s
    }

    /// Coefficient `K` of every intermediate from `q`'s coefficients `≤ K` as they stand (the
    /// order a constant, so that every loop unrolls).
    #[inline(always)]
    fn coefficient<const K: usize>(&mut self) {
        let k = K;
        if k > 0 {
            // The sine-cosine recurrence of crate::jet, for φ and δ at once.
            let (mut a_p, mut b_p, mut a_d, mut b_d) = (0.0, 0.0, 0.0, 0.0);
            for j in 1..=k {
                let (up, ud) = (j as f64 * self.q[j].y, j as f64 * self.q[j].z);
                a_p += up * self.cp[k - j];
                b_p += up * self.sp[k - j];
                a_d += ud * self.cd[k - j];
                b_d += ud * self.sd[k - j];
            }
            let inv = 1.0 / k as f64;
            self.sp[k] = a_p * inv;
            self.cp[k] = -b_p * inv;
            self.sd[k] = a_d * inv;
            self.cd[k] = -b_d * inv;
        }
        let (mut dx, mut dz) = (0.0, 0.0);
        for i in 0..=k {
            dx += self.cd[i] * self.cp[k - i];
            dz += self.cd[i] * self.sp[k - i];
        }
        self.v[0][k] = Vector3::new(dx, -self.sd[k], dz);
        // The transport's diagonal j + i = k: vⱼ's coefficient i = Σₘ ωₘ × vⱼ₋₁,ᵢ₋ₘ + (i + 1)
        // vⱼ₋₁,ᵢ₊₁.
        for j in 1..=k {
            let i = k - j;
            let mut s = self.v[j - 1][i + 1] * (i + 1) as f64;
            for m in 0..=i {
                s += self.w[m].cross(&self.v[j - 1][i - m]);
            }
            self.v[j][i] = s;
        }
        self.d_w[k] = self.r0 * self.v[k][0] * (1.0 / FACT[k]);
        let mut p = self.p_c[k];
        for i in 0..=k {
            p += self.d_w[k - i] * self.q[i].x;
        }
        self.p_r[k] = p;
    }

    /// `f_L`'s coefficient `n = k − 2` from `l`'s coefficient `k` as it stands.
    #[inline(always)]
    fn link_force(&mut self, n: usize) {
        let nn = ((n + 1) * (n + 2)) as f64;
        self.f_l[n] = self.jbar * nn * self.q[n + 2].x - if n == 0 { self.taubar } else { 0.0 };
    }

    /// `Φ⁽ⁿ⁾` with `q⁽ⁿ⁺²⁾ = 0`, for the next order `n` (0, 1, 2 in turn: the first call gives
    /// `Φ` without its `q̈` term; after [`Self::set_top`] the next gives `Φ̇` without `q⃛`'s).
    /// Calling it again before `set_top` gives the same value.
    ///
    /// # Panics
    /// After `Φ̈`'s order is set: the series holds no higher order.
    pub fn without_top(&mut self) -> Vector3<f64> {
        match self.k {
            2 => self.without_top_at::<2>(),
            3 => self.without_top_at::<3>(),
            4 => self.without_top_at::<4>(),
            _ => panic!("ThrustSeries holds Φ to its 2nd derivative only"),
        }
    }

    /// [`Self::without_top`] at `q`'s coefficient `K`.
    #[inline(always)]
    fn without_top_at<const K: usize>(&mut self) -> Vector3<f64> {
        let k = K;
        if !self.ready {
            self.coefficient::<K>();
            self.ready = true;
        }
        let n = k - 2;
        let nn = ((n + 1) * (n + 2)) as f64;
        self.link_force(n);
        let mut phi = self.p_r[k] * (self.mass * nn);
        if n == 0 {
            phi.z += self.mass * self.gravity;
        }
        for i in 0..=n {
            phi += self.d_w[n - i] * self.f_l[i];
        }
        phi * FACT[n]
    }

    /// Set `q⁽ⁿ⁺²⁾` (the top input of the order [`Self::without_top`] gave last): the series
    /// moves on to the next order.
    ///
    /// # Panics
    /// As [`Self::without_top`].
    pub fn set_top(&mut self, q_top: &Vector3<f64>) {
        match self.k {
            2 => self.set_top_at::<2>(q_top),
            3 => self.set_top_at::<3>(q_top),
            4 => self.set_top_at::<4>(q_top),
            _ => panic!("ThrustSeries holds Φ to its 2nd derivative only"),
        }
    }

    /// [`Self::set_top`] at `q`'s coefficient `K`.
    #[inline(always)]
    fn set_top_at<const K: usize>(&mut self, q_top: &Vector3<f64>) {
        let k = K;
        if !self.ready {
            self.coefficient::<K>();
        }
        let dq = q_top * (1.0 / FACT[k]);
        let (dl, dphi, ddelta) = (dq.x, dq.y, dq.z);
        self.q[k] = dq;
        self.sp[k] += dphi * self.cp[0];
        self.cp[k] -= dphi * self.sp[0];
        self.sd[k] += ddelta * self.cd[0];
        self.cd[k] -= ddelta * self.sd[0];
        let dd = self.d_phi * dphi + self.d_delta * ddelta;
        let mut f = 1.0;
        for j in 0..=k {
            self.v[j][k - j] += dd * f;
            f *= (k - j) as f64;
        }
        let dd_w = self.r0 * dd;
        self.d_w[k] += dd_w;
        self.p_r[k] += dd_w * self.q[0].x + self.d_w[0] * dl;
        self.link_force(k - 2);
        self.k += 1;
        self.ready = false;
    }
}

#[cfg(test)]
mod tests {
    use super::super::{thrust_sensitivity_at, thrust_vector_at};
    use super::*;
    use crate::jet::Jet;
    use nalgebra::UnitQuaternion;

    /// A platform in motion and link coordinates from a small deterministic sequence.
    fn case(i: usize) -> (PlatformState, [Vector3<f64>; ORDER]) {
        let mut s = 0.1234 + i as f64 * 0.618;
        let mut r = || {
            s = (s * 9301.0 + 0.49297).fract();
            2.0 * s - 1.0
        };
        let q_wc = UnitQuaternion::from_euler_angles(0.3 * r(), 0.3 * r(), 3.0 * r());
        let mut v = |a: f64| Vector3::new(r() * a, r() * a, r() * a);
        let pf = PlatformState {
            p_w: [v(3.0), v(1.0), v(1.0), v(0.5), v(0.2)],
            q_wc,
            w_c: [v(0.5), v(0.3), v(0.1), v(0.05)],
        };
        let mut q = [v(1.0), v(0.5), v(0.5), v(0.5), v(0.5)];
        q[0].x = 1.0 + 2.0 * q[0].x.abs();
        (pf, q)
    }

    #[test]
    fn the_series_order_by_order_is_the_three_jets() {
        // The controller's old path: Φ from jets of 3, 4, 5 coefficients with the top input
        // zero; the series must give the same three vectors, and the top term must enter
        // through ∂Φ/∂q̈ (measured: within 7e-16 and 9e-16 relative over these 200 cases).
        let m = TetherModel::paper();
        for i in 0..200 {
            let (pf, q) = case(i);
            let trig = LinkTrig::new(&q[0]);
            let z = Vector3::zeros();
            let (p5, r5) = (pf.position_jet(), pf.attitude_jet::<ORDER>());
            let (p3, r3) = (p5.truncate::<3>(), pf.attitude_jet::<3>());
            let (p4, r4) = (p5.truncate::<4>(), pf.attitude_jet::<4>());
            let j0 = thrust_vector_at(&m, &Jet::from_derivatives([q[0], q[1], z]), &trig, &p3, &r3);
            let j1 = thrust_vector_at(&m, &Jet::from_derivatives([q[0], q[1], q[2], z]), &trig, &p4, &r4);
            let j2 =
                thrust_vector_at(&m, &Jet::from_derivatives([q[0], q[1], q[2], q[3], z]), &trig, &p5, &r5);
            let full = thrust_vector_at(&m, &Jet::from_derivatives(q), &trig, &p5, &r5);
            let a = thrust_sensitivity_at(&m, q[0].x, &trig, &pf.q_wc.to_rotation_matrix().into_inner());
            let mut s = ThrustSeries::new(&m, &q[0], &q[1], &trig, &pf);
            let expect = [j0.thrust.value(), j1.thrust.derivative(1), j2.thrust.derivative(2)];
            let whole = [full.thrust.value(), full.thrust.derivative(1), full.thrust.derivative(2)];
            for n in 0..3 {
                let b = s.without_top();
                assert_eq!(b, s.without_top(), "case {i}: asking twice changes nothing");
                let scale = 1.0 + expect[n].norm();
                assert!((b - expect[n]).norm() < 4e-15 * scale, "case {i}, order {n}: {b} vs {}", expect[n]);
                let with_top = b + a * q[n + 2];
                assert!((with_top - whole[n]).norm() < 4e-15 * scale, "case {i}, order {n}: top term");
                s.set_top(&q[n + 2]);
            }
        }
    }

    #[test]
    #[should_panic(expected = "2nd derivative only")]
    fn the_series_ends_at_the_second_derivative() {
        let (pf, q) = case(0);
        let mut s = ThrustSeries::new(&TetherModel::paper(), &q[0], &q[1], &LinkTrig::new(&q[0]), &pf);
        for n in 0..3 {
            s.set_top(&q[n + 2]);
        }
        s.without_top();
    }
}
