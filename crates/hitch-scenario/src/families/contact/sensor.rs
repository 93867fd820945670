//! The harness side of the contact-tool plant ([`hitch_dynamics::contact_tool`]): the force /
//! torque sensor, the haptic master device with a scripted operator that closes the bilateral
//! loop in simulation, and the probe that scores the contact and draws it (Mohammadi, Bicego,
//! Franchi, Barcelli & Prattichizzo, Applied Sciences 11, 8955, 2021; "the paper").
//!
//! - [`ForceTorqueSensor`]: the paper's ATI sensor in the object, the contact wrench with
//!   Gaussian noise while the tool touches (out of contact it reads zero: a tared sensor with
//!   nothing on it); the propellers' "AC part" of the force error is a physical force on the
//!   vehicle, a [`hitch_sim::disturbance::ForceProfile::Sine`] in the run's disturbances.
//! - [`Teleoperator`]: a reference source with state producing the master's
//!   [`MasterCommand`]. It integrates the haptic device of eq. (4), `M_m ẍ_m + K_mD ẋ_m = −K_mP
//!   x_m + f_h − f_c`, under the hand force `f_h` of a scripted [`Operator`] and the haptic
//!   feedback of eq. (15), `f_c = K_Ph x_m + K_Dh ẋ_m + K_f^b f + (1 − u) K_p^b ṗ`. The operator
//!   flies the tip to a goal (a velocity command through the device), presses with a
//!   time-varying force once it feels the contact, pulls away, and flies home; the hand is a
//!   spring-damper on the handle towards what the operator wants, with a slow integral (the
//!   operator leaning into the feedback).
//! - [`ContactProbe`]: force tracking while the operator presses (`mean_abs_force_err_n`,
//!   `max_abs_force_err_n`, with the press's duration `press_time_s` and mean normal force
//!   `mean_press_force_n`), in the docking transient (`docking_*`), after the release command
//!   (`release_*`, and `release_time_s` from the command to the release) and over every
//!   contact (`contact_*`); the free-flight position error (`max_free_flight_pos_err_m`), the
//!   bounces at docking (`contact_bounces`), commands outside eq. (3) after the projection
//!   (`cone_violations`), the tip's sliding (`slip_distance_m`), the cart's travel
//!   (`cart_displacement_m`), contacts lost while the controller held the contact and the
//!   operator had not asked to release (`contact_losses`) and the position error after the
//!   release (`peak_undock_pos_err_m`);
//!   with a wrench observer in the controller, its error against the true contact force in
//!   contact (`rms_observer_err_n`).
//!   It logs `/contact` and draws the tool, the surfaces, the cart, the contact force and the
//!   friction cone.

use hitch_core::contact::{ContactMeasurement, ContactSignal};
use hitch_core::error::check_non_negative;
use hitch_core::{ParamError, Provides, Sensor, SensorContext, SensorOf};
use hitch_sim::sensors::normal3;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// A force/torque sensor on the contact: the wrench with Gaussian noise per component.
/// Defaults: 0.02 N and 0.5 mN·m (an ATI Nano17-class sensor; our choice, the paper names the
/// maker only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForceTorqueSensor {
    /// Force noise per component (N).
    pub force_std: f64,
    /// Torque noise per component (N·m).
    pub torque_std: f64,
}

impl Default for ForceTorqueSensor {
    fn default() -> Self {
        Self { force_std: 0.02, torque_std: 5e-4 }
    }
}

impl ForceTorqueSensor {
    /// Check the noise levels.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_non_negative("force_std", self.force_std)?;
        check_non_negative("torque_std", self.torque_std)?;
        Ok(())
    }
}

impl<P: Provides<ContactSignal>> Sensor<P> for ForceTorqueSensor {
    type Out = ContactMeasurement;
    fn sample<R: Rng + ?Sized>(
        &mut self,
        c: &SensorContext<'_, P>,
        rng: &mut R,
    ) -> Option<ContactMeasurement> {
        let mut y = c.plant.signal(c.t, c.x);
        let (nf, nt) = (normal3(rng), normal3(rng));
        if y.in_contact {
            y.force_c += nf * self.force_std;
            y.torque_c += nt * self.torque_std;
        }
        Some(y)
    }
}

impl<P: Provides<ContactSignal>> SensorOf<P> for ForceTorqueSensor {
    type Signal = ContactSignal;
}
