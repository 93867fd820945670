//! A plant family hitch does not ship, written against hitch's public API only: a multirotor tied
//! to a fixed anchor by an elastic bungee that pulls only when stretched. It registers as hitch's
//! own families do, so scenario files, the CLI, campaigns and the validation suite know it:
//!
//! ```
//! let r = hitch_scenario::Registry::standard().with(hitch_example_bungee::BungeeFamily);
//! let run = r.load(r.scenario("bungee_hover").unwrap()).unwrap().run(Default::default()).unwrap();
//! assert!((run.metrics.get("stretch_m").unwrap() - 2.0 / 3.0).abs() < 1e-3); // m k_p D / (m k_p + k)
//! ```

use hitch_core::{Actuation, Environment, Plant, RigidBodyState, Wrench, error::*};
use hitch_dynamics::{Multirotor, MultirotorState, multirotor::MultirotorTangent};
use hitch_scenario::{Bound, CaseSpec, Family, LoadContext, MatrixSpec, Section, Setup};
use hitch_scenario::{PreparedRun, RunOptions, Scenario};
use hitch_sim::probe::{Probe, ProbeContext, ProbeLog};
use hitch_sim::{SimError, metrics::Metrics};
use nalgebra::Vector3;

/// `[bungee]`: the cord, from its anchor (world, m) to the vehicle's centre of mass.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct BungeeSpec {
    /// Anchor (m, world).
    pub anchor: [f64; 3],
    /// Unstretched length `L₀` (m).
    pub rest_length: f64,
    /// Stiffness `k` (N/m).
    pub stiffness: f64,
    /// Damping `c` (N·s/m), on the stretch rate while taut.
    #[serde(default)]
    pub damping: f64,
}

/// The vehicle on its bungee: tension `T = max(0, k (|d| − L₀) + c ḋ·u)` along `u = d/|d|`,
/// `d = p − anchor`, when `|d| > L₀`; zero when slack.
#[derive(Debug, Clone)]
pub struct Bungee {
    /// The vehicle.
    pub quad: Multirotor,
    /// The cord.
    pub cord: BungeeSpec,
}

impl Bungee {
    /// The cord's pull on the vehicle at `p` moving at `v` (force in the world frame, N).
    pub fn pull(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> Wrench {
        let (u, l) = nalgebra::Unit::new_and_get(p - Vector3::from(self.cord.anchor));
        let t = self.cord.stiffness * (l - self.cord.rest_length) + self.cord.damping * v.dot(&u);
        Wrench::force(if l > self.cord.rest_length { -t.max(0.0) * *u } else { Vector3::zeros() })
    }
}

impl Plant for Bungee {
    type State = MultirotorState;
    fn derivative(&self, t: f64, x: &MultirotorState, u: &Actuation, env: &Environment) -> MultirotorTangent {
        self.quad.derivative(t, x, u, &env.with_wrench(self.pull(&x.body.p_w, &x.body.v_w)))
    }
    fn vehicle(&self, x: &Self::State) -> RigidBodyState {
        self.quad.vehicle(x)
    }
    fn specific_force_b(&self, t: f64, x: &Self::State, u: &Actuation, env: &Environment) -> Vector3<f64> {
        self.quad.specific_force_b(t, x, u, &env.with_wrench(self.pull(&x.body.p_w, &x.body.v_w)))
    }
    fn attachment_wrench(&self, _: f64, x: &Self::State, _: &Actuation, _: &Environment) -> Option<Wrench> {
        Some(self.pull(&x.body.p_w, &x.body.v_w)) // logged on /attachment
    }
}
hitch_core::unbatched!(Bungee);

/// Scores the cord: its stretch and tension at the end (m, N).
#[derive(Debug, Default)]
pub struct CordProbe(f64, f64);

impl<R, D> Probe<Bungee, R, D> for CordProbe {
    fn step(
        &mut self,
        c: &ProbeContext<'_, Bungee, R, D>,
        _: Option<&mut ProbeLog<'_>>,
    ) -> Result<(), SimError> {
        let b = &c.x.body;
        self.0 = (b.p_w - Vector3::from(c.plant.cord.anchor)).norm() - c.plant.cord.rest_length;
        self.1 = c.plant.pull(&b.p_w, &b.v_w).force.norm();
        Ok(())
    }
    fn finish(&mut self, _: f64, m: &mut Metrics) {
        m.insert("stretch_m", self.0);
        m.insert("tension_n", self.1);
    }
}

/// The bungee family: `plant.kind = "bungee"`, `[bungee]`; every generic controller flies it.
#[derive(Debug, Clone, Copy)]
pub struct BungeeFamily;

impl Family for BungeeFamily {
    fn kind(&self) -> &'static str {
        "bungee"
    }
    fn summary(&self) -> &'static str {
        "a multirotor tied to a fixed anchor by an elastic bungee (examples/bungee)"
    }
    fn load(&self, cx: &LoadContext<'_>, section: Section<'_>) -> Result<Box<dyn Setup>, SimError> {
        let cord: BungeeSpec = section.require(self.kind())?;
        check_positive("bungee.rest_length", cord.rest_length)?;
        check_positive("bungee.stiffness", cord.stiffness)?;
        check_non_negative("bungee.damping", cord.damping)?;
        check_vec3("bungee.anchor", &Vector3::from(cord.anchor), false)?;
        let quad = Multirotor::new(cx.params.clone()).map_err(|e| SimError::Param(e.within("vehicle")))?;
        Ok(Box::new(BungeeSetup(Bungee { quad, cord })))
    }
    fn scenarios(&self) -> Vec<(&'static str, &'static str)> {
        vec![("bungee_hover", include_str!("../scenarios/bungee_hover.toml"))]
    }
    fn campaigns(&self) -> Vec<(&'static str, &'static str)> {
        vec![("bungee_stiffness", include_str!("../campaigns/bungee_stiffness.toml"))]
    }
    fn matrix(&self) -> Option<MatrixSpec> {
        Some(MatrixSpec { scenario: include_str!("../scenarios/bungee_hover.toml"), saturating: vec![] })
    }
    fn cases(&self) -> Vec<CaseSpec> {
        let src = "closed form s = m k_p D / (m k_p + k) = 2/3 m (m = 1 kg, k_p,z = 8 s^-2, k = 4 N/m, D = 1 m), within 1 mm";
        let c = |b| ("stretch_m".to_string(), b, src.to_string());
        vec![CaseSpec {
            id: "bungee.hover_stretch".into(),
            title: "SE(3) holds a 1 kg quad above its anchor against a 4 N/m bungee: the stretch SE(3)'s stiffness predicts".into(),
            scenario: "bungee_hover",
            criteria: vec![c(Bound::AtLeast(2.0 / 3.0 - 1e-3)), c(Bound::AtMost(2.0 / 3.0 + 1e-3))],
        }]
    }
}

/// A loaded `[bungee]` section.
#[derive(Debug)]
pub struct BungeeSetup(pub Bungee);

impl Setup for BungeeSetup {
    fn section(&self) -> Option<toml::Value> {
        toml::Value::try_from(&self.0.cord).ok()
    }
    fn prepare(&self, sc: &Scenario, opts: RunOptions) -> Result<Box<dyn PreparedRun>, SimError> {
        let x0 = self.0.quad.state_with_rotors_at_hover_under(sc.initial, sc.gravity);
        sc.generic_run(self.0.clone(), x0, sc.reference.clone(), CordProbe::default(), opts)
    }
    fn rest_force(&self, _: &Scenario, p: &Vector3<f64>) -> Option<Vector3<f64>> {
        Some(self.0.pull(p, &Vector3::zeros()).force)
    }
}
