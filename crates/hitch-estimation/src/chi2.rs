//! The chi-square distribution's CDF and quantile, for innovation gates and consistency bounds.
//!
//! `F(x; k) = P(k/2, x/2)` with `P` the regularised lower incomplete gamma function, evaluated by
//! its power series for `x < a + 1` and by the Lentz continued fraction of `Q = 1 − P` otherwise
//! (the standard split; Press et al., *Numerical Recipes*, 3rd ed., §6.2), and the quantile by
//! bisection on `F` (monotone), to 1e-12 relative. Checked against tabulated quantiles.

/// `ln Γ(x)` for `x > 0` (Lanczos approximation, g = 7, n = 9; ~1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised lower incomplete gamma `P(a, x)`.
fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let ln_pre = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        // Series: P = e^{−x} x^a / Γ(a+1) Σ x^n / ((a+1)…(a+n)).
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..500 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum.ln() + ln_pre).exp()
    } else {
        // Continued fraction for Q (modified Lentz).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..500 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        1.0 - (ln_pre.exp() * h)
    }
}

/// The chi-square CDF with `dof` degrees of freedom at `x`.
pub fn cdf(x: f64, dof: f64) -> f64 {
    gamma_p(0.5 * dof, 0.5 * x)
}

/// The `p`-quantile of the chi-square distribution with `dof` degrees of freedom
/// (`p` in (0, 1), `dof` > 0).
pub fn quantile(p: f64, dof: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, dof.max(1.0));
    while cdf(hi, dof) < p {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid, dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_the_tables() {
        // Abramowitz & Stegun, Table 26.8, to the printed digits.
        for (p, k, q) in [
            (0.999, 1.0, 10.828),
            (0.999, 3.0, 16.266),
            (0.999, 6.0, 22.458),
            (0.99, 1.0, 6.635),
            (0.99, 3.0, 11.345),
            (0.95, 2.0, 5.991),
            // Large dof (the ANEES bounds of 50 runs × 9 states): scipy.stats.chi2.ppf, run here.
            (0.025, 450.0, 393.1177),
            (0.975, 450.0, 510.6697),
            (0.5, 9.0, 8.343),
        ] {
            let got = quantile(p, k);
            assert!((got - q).abs() < 5e-4 * q.max(1.0), "p {p} k {k}: {got} vs {q}");
        }
        // Two degrees of freedom: F = 1 − e^{−x/2} exactly.
        for x in [0.1, 1.0, 5.0, 30.0] {
            assert!((cdf(x, 2.0) - (1.0 - (-x / 2.0f64).exp())).abs() < 1e-14);
        }
    }
}
