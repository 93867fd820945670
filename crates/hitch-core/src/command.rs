//! Command levels, from high to low, and the actuation a plant consumes.
//!
//! Each level is its own type so a controller stack is checked at compile time: a layer that
//! lowers `AttitudeThrust` to `RatesThrust` can only follow a layer that produces
//! `AttitudeThrust`. [`VehicleCommand`] wraps any level for logs and for layers that accept
//! several.

use nalgebra::{UnitQuaternion, Vector3};

/// The most rotors a [`RotorThrusts`] command carries (octocopter).
pub const MAX_ROTORS: usize = 8;

/// Desired acceleration of the centre of mass (world frame) and heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelerationCmd {
    /// Desired acceleration, world frame, gravity not included (m/s²).
    pub a_w: Vector3<f64>,
    /// Desired yaw (rad).
    pub yaw: f64,
    /// Desired yaw rate (rad/s), used as feedforward.
    pub yaw_rate: f64,
}

/// Desired attitude and collective thrust.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeThrustCmd {
    /// Desired attitude, body to world.
    pub q_wb: UnitQuaternion<f64>,
    /// Collective thrust (N).
    pub thrust: f64,
    /// Body-rate feedforward (rad/s); zero when none.
    pub w_ff_b: Vector3<f64>,
}

/// Desired body rates and collective thrust.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RatesThrustCmd {
    /// Desired body rate (rad/s).
    pub w_b: Vector3<f64>,
    /// Collective thrust (N).
    pub thrust: f64,
}

/// Collective thrust along `+z_b` and body torque about the centre of mass.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ThrustTorqueCmd {
    /// Collective thrust (N).
    pub thrust: f64,
    /// Body torque (N·m).
    pub torque_b: Vector3<f64>,
}

/// Per-rotor thrust commands (N), in the order of the vehicle's rotor layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorThrusts {
    n: usize,
    f: [f64; MAX_ROTORS],
}

impl RotorThrusts {
    /// Thrusts from a slice; `None` if there are more than [`MAX_ROTORS`].
    pub fn from_slice(f: &[f64]) -> Option<Self> {
        if f.len() > MAX_ROTORS {
            return None;
        }
        let mut a = [0.0; MAX_ROTORS];
        a[..f.len()].copy_from_slice(f);
        Some(Self { n: f.len(), f: a })
    }
    /// `n` rotors, all at zero thrust (`n` is clamped to [`MAX_ROTORS`]).
    #[inline]
    pub fn zeros(n: usize) -> Self {
        Self { n: n.min(MAX_ROTORS), f: [0.0; MAX_ROTORS] }
    }
    /// Number of rotors.
    #[inline]
    pub fn len(&self) -> usize {
        self.n
    }
    /// True when there are no rotors.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
    /// The thrusts (N).
    #[inline]
    pub fn as_slice(&self) -> &[f64] {
        &self.f[..self.n]
    }
    /// The thrusts (N), mutable.
    #[inline]
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.f[..self.n]
    }
}

/// Any command level; what logs record and what multi-level layers accept.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum VehicleCommand {
    /// See [`AccelerationCmd`].
    Acceleration(AccelerationCmd),
    /// See [`AttitudeThrustCmd`].
    AttitudeThrust(AttitudeThrustCmd),
    /// See [`RatesThrustCmd`].
    RatesThrust(RatesThrustCmd),
    /// See [`ThrustTorqueCmd`].
    ThrustTorque(ThrustTorqueCmd),
    /// See [`RotorThrusts`].
    RotorThrusts(RotorThrusts),
}

impl VehicleCommand {
    /// Short name of the level, for logs.
    pub fn level(&self) -> &'static str {
        match self {
            Self::Acceleration(_) => "acceleration",
            Self::AttitudeThrust(_) => "attitude_thrust",
            Self::RatesThrust(_) => "rates_thrust",
            Self::ThrustTorque(_) => "thrust_torque",
            Self::RotorThrusts(_) => "rotor_thrusts",
        }
    }
}

macro_rules! into_vehicle_command {
    ($($t:ident => $v:ident),*) => {$(
        impl From<$t> for VehicleCommand {
            fn from(c: $t) -> Self { VehicleCommand::$v(c) }
        }
    )*};
}
into_vehicle_command!(AccelerationCmd => Acceleration, AttitudeThrustCmd => AttitudeThrust,
    RatesThrustCmd => RatesThrust, ThrustTorqueCmd => ThrustTorque, RotorThrusts => RotorThrusts);

/// What a plant consumes: the two lowest command levels.
///
/// A plant with a rotor model runs `Rotors` through its motors (lag, saturation) and treats
/// `ThrustTorque` as ideal actuation; a plant without one may map `Rotors` through its layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Actuation {
    /// Ideal collective thrust and body torque.
    ThrustTorque(ThrustTorqueCmd),
    /// Per-rotor thrust commands.
    Rotors(RotorThrusts),
}

impl Default for Actuation {
    fn default() -> Self {
        Actuation::ThrustTorque(ThrustTorqueCmd::default())
    }
}

impl From<ThrustTorqueCmd> for Actuation {
    fn from(c: ThrustTorqueCmd) -> Self {
        Actuation::ThrustTorque(c)
    }
}
impl From<RotorThrusts> for Actuation {
    fn from(c: RotorThrusts) -> Self {
        Actuation::Rotors(c)
    }
}
impl From<Actuation> for VehicleCommand {
    fn from(a: Actuation) -> Self {
        match a {
            Actuation::ThrustTorque(c) => c.into(),
            Actuation::Rotors(c) => c.into(),
        }
    }
}
