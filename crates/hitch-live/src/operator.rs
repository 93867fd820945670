//! Commands from the viewer (client publish): Lichtblick's and Foxglove's Teleop panel
//! (`geometry_msgs/Twist` in JSON) or hitch's own `hitch.OperatorCommand`, checked, into a
//! mailbox the run polls ([`hitch_sim::operator::OperatorSource`]).
//!
//! Accepted payloads (JSON, at most [`MAX_PAYLOAD`] bytes), on any topic the client advertises
//! with the `json` encoding:
//!
//! ```json
//! {"linear": {"x": 0.5, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": 0.2}}
//! {"velocity": [0.5, 0.0, 0.0], "yaw_rate": 0.2}
//! ```
//!
//! the first a Teleop twist (`linear` the setpoint's velocity, world east/north/up, m/s;
//! `angular.z` its yaw rate, rad/s; missing components are 0), the second hitch's schema (both
//! fields required). Anything else (not JSON, another shape, a number that is not finite, too
//! long) is refused: a warning status to the viewers naming why, the run untouched.

use foxglove::websocket::Status;
use hitch_sim::operator::{OperatorInput, OperatorSource};
use nalgebra::Vector3;
use std::sync::{Arc, Mutex};

/// The longest command accepted (bytes).
pub const MAX_PAYLOAD: usize = 4096;

/// hitch's command schema (JSON schema), for clients that advertise it.
pub const OPERATOR_SCHEMA: &str = r#"{"title":"hitch.OperatorCommand","type":"object","properties":{"velocity":{"type":"array","items":{"type":"number"},"minItems":3,"maxItems":3},"yaw_rate":{"type":"number"}},"required":["velocity","yaw_rate"]}"#;

/// The newest command and how many came.
#[derive(Debug, Default)]
pub(crate) struct Mailbox {
    pub(crate) seq: u64,
    pub(crate) input: OperatorInput,
    pub(crate) refused: u64,
}

/// A command from a payload, or why not.
pub(crate) fn parse(payload: &[u8]) -> Result<OperatorInput, String> {
    if payload.len() > MAX_PAYLOAD {
        return Err(format!("operator command of {} bytes refused: at most {MAX_PAYLOAD}", payload.len()));
    }
    let v: serde_json::Value = serde_json::from_slice(payload).map_err(|e| {
        format!("operator command refused: not JSON ({e}); send a Twist or hitch.OperatorCommand")
    })?;
    let num = |x: &serde_json::Value, name: &str| -> Result<f64, String> {
        match x {
            serde_json::Value::Null => Ok(0.0),
            x => x
                .as_f64()
                .filter(|f| f.is_finite())
                .ok_or_else(|| format!("operator command refused: {name} = {x} is not a finite number")),
        }
    };
    let input = if let Some(lin) = v.get("linear") {
        if !lin.is_object() || v.get("angular").is_some_and(|a| !a.is_object()) {
            return Err(
                "operator command refused: a Twist's linear and angular are objects {\"x\", \"y\", \"z\"}"
                    .into(),
            );
        }
        let ang = v.get("angular").cloned().unwrap_or(serde_json::Value::Null);
        OperatorInput {
            velocity: Vector3::new(
                num(&lin["x"], "linear.x")?,
                num(&lin["y"], "linear.y")?,
                num(&lin["z"], "linear.z")?,
            ),
            yaw_rate: num(&ang["z"], "angular.z")?,
        }
    } else if let (Some(vel), Some(r)) = (v.get("velocity").and_then(|x| x.as_array()), v.get("yaw_rate")) {
        if vel.len() != 3 {
            return Err(format!("operator command refused: velocity has {} components, not 3", vel.len()));
        }
        if r.is_null() {
            return Err("operator command refused: yaw_rate is not a number".into());
        }
        OperatorInput {
            velocity: Vector3::new(
                num(&vel[0], "velocity[0]")?,
                num(&vel[1], "velocity[1]")?,
                num(&vel[2], "velocity[2]")?,
            ),
            yaw_rate: num(r, "yaw_rate")?,
        }
    } else {
        return Err(
            "operator command refused: neither a Twist ({\"linear\": …, \"angular\": …}) nor hitch.OperatorCommand ({\"velocity\": [x, y, z], \"yaw_rate\": r})".into(),
        );
    };
    Ok(input)
}

/// Take a payload into the mailbox, or the warning to send.
pub(crate) fn receive(mailbox: &Mutex<Mailbox>, payload: &[u8]) -> Option<Status> {
    let mut m = mailbox.lock().unwrap_or_else(|p| p.into_inner());
    match parse(payload) {
        Ok(u) => {
            m.seq += 1;
            m.input = u;
            None
        }
        Err(why) => {
            m.refused += 1;
            Some(Status::warning(why))
        }
    }
}

/// The run's side: the newest command not yet taken.
pub(crate) struct LiveOperator {
    pub(crate) mailbox: Arc<Mutex<Mailbox>>,
    pub(crate) seen: u64,
}

impl OperatorSource for LiveOperator {
    fn poll(&mut self, _t: f64) -> Option<OperatorInput> {
        let m = self.mailbox.lock().unwrap_or_else(|p| p.into_inner());
        (m.seq != self.seen).then(|| {
            self.seen = m.seq;
            m.input
        })
    }
}

#[cfg(test)]
mod tests {
    use super::parse;

    #[test]
    fn a_twist_and_hitchs_command_are_read_and_everything_else_is_refused_with_the_reason() {
        let t = parse(br#"{"linear":{"x":0.5,"y":-0.25},"angular":{"z":0.1}}"#).unwrap();
        assert_eq!((t.velocity.x, t.velocity.y, t.velocity.z, t.yaw_rate), (0.5, -0.25, 0.0, 0.1));
        let h = parse(br#"{"velocity":[0.0,1.0,0.5],"yaw_rate":-0.3}"#).unwrap();
        assert_eq!((h.velocity.y, h.velocity.z, h.yaw_rate), (1.0, 0.5, -0.3));
        for (bad, why) in [
            (&b"not json"[..], "not JSON"),
            (br#"{"linear":{"x":NaN}}"#, "not JSON"),
            (br#"{"linear":{"x":"fast"}}"#, "linear.x"),
            (br#"{"linear":{"x":1e400}}"#, "not JSON"),
            (br#"{"velocity":[1.0,2.0],"yaw_rate":0}"#, "3"),
            (br#"{"speed":1}"#, "neither"),
            (br#"{"linear":5}"#, "objects"),
        ] {
            let e = parse(bad).unwrap_err();
            assert!(e.contains(why), "{e}");
        }
        let long = format!(r#"{{"linear":{{"x":0.1}},"pad":"{}"}}"#, "x".repeat(5000));
        assert!(parse(long.as_bytes()).unwrap_err().contains("at most 4096"));
    }
}
