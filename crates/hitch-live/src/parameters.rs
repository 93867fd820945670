//! The controller's gains as protocol parameters: a viewer lists them, subscribes to them and
//! sets them while the run flies ([`hitch_sim::operator::ParameterLink`]).
//!
//! A `getParameters` is answered from the values the run last published (its controller's, at
//! the start and after every change). A `setParameters` waits for the run: its next control
//! update applies each value through the controller's own checks (the scenario file's: the
//! field, the value, the valid range) and answers then, with the value set, or with nothing and
//! a warning status naming why; every change is also sent to the parameters' subscribers and
//! logged as a `parameter_set` event.

use foxglove::websocket::{
    AnyClient, GetParametersResponder, Parameter, ParameterHandler, ParameterValue, SetParametersResponder,
    Status,
};
use hitch_sim::operator::{ParameterLink, ParameterRequest};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// What the viewers asked and what the run published.
#[derive(Default)]
pub(crate) struct Board {
    values: Vec<(String, f64)>,
    next_id: u64,
    asked: Vec<ParameterRequest>,
    /// Per request: its responder (one set request may carry several parameters).
    waiting: HashMap<u64, (Shared, String)>,
}

/// A set request's answers, shared by its parameters (`None` once answered).
type Shared = Arc<Mutex<Option<Pending>>>;

/// A set request's answers so far.
struct Pending {
    responder: Option<SetParametersResponder>,
    left: usize,
    applied: Vec<Parameter>,
    refused: Vec<String>,
}

fn lock(b: &Mutex<Board>) -> std::sync::MutexGuard<'_, Board> {
    b.lock().unwrap_or_else(|p| p.into_inner())
}

/// The server's side.
pub(crate) struct Handler {
    pub(crate) board: Arc<Mutex<Board>>,
    pub(crate) handle: crate::HandleCell,
}

impl ParameterHandler for Handler {
    fn get(
        &self,
        _client: AnyClient,
        names: Vec<String>,
        _request_id: Option<String>,
        responder: GetParametersResponder,
    ) {
        let b = lock(&self.board);
        let out = b
            .values
            .iter()
            .filter(|(n, _)| names.is_empty() || names.contains(n))
            .map(|(n, v)| Parameter::float64(n.clone(), *v))
            .collect();
        responder.respond(out);
    }

    fn set(
        &self,
        _client: AnyClient,
        parameters: Vec<Parameter>,
        _request_id: Option<String>,
        responder: SetParametersResponder,
    ) {
        let mut b = lock(&self.board);
        let mut refused = Vec::new();
        let mut asked = Vec::new();
        for p in parameters {
            match p.value {
                Some(ParameterValue::Float64(v)) => asked.push((p.name, v)),
                Some(ParameterValue::Integer(i)) => asked.push((p.name, i as f64)),
                other => refused.push(format!("{}: {other:?} is not a number", p.name)),
            }
        }
        let pending = Arc::new(Mutex::new(Some(Pending {
            responder: Some(responder),
            left: asked.len(),
            applied: Vec::new(),
            refused: refused.clone(),
        })));
        for (name, value) in asked {
            let id = b.next_id;
            b.next_id += 1;
            b.waiting.insert(id, (pending.clone(), name.clone()));
            b.asked.push(ParameterRequest { id, name, value });
        }
        drop(b);
        finish_if_done(&pending, &self.handle);
    }
}

/// Answer a set request once every parameter in it has been applied or refused.
fn finish_if_done(pending: &Shared, handle: &crate::HandleCell) {
    let mut g = pending.lock().unwrap_or_else(|p| p.into_inner());
    let done = g.as_ref().is_some_and(|p| p.left == 0);
    if !done {
        return;
    }
    let Some(mut p) = g.take() else { return };
    if let Some(r) = p.responder.take() {
        r.respond(std::mem::take(&mut p.applied));
    }
    if !p.refused.is_empty()
        && let Ok(h) = handle.lock()
        && let Some(h) = h.as_ref()
    {
        h.publish_status(Status::warning(format!("parameters refused: {}", p.refused.join("; "))));
    }
}

/// The run's side.
pub(crate) struct Link {
    pub(crate) board: Arc<Mutex<Board>>,
    pub(crate) handle: crate::HandleCell,
}

impl ParameterLink for Link {
    fn publish(&mut self, values: &[(String, f64)]) {
        lock(&self.board).values = values.to_vec();
        if let Ok(h) = self.handle.lock()
            && let Some(h) = h.as_ref()
        {
            h.publish_parameter_values(
                values.iter().map(|(n, v)| Parameter::float64(n.clone(), *v)).collect(),
            );
        }
    }

    fn requests(&mut self, _t: f64) -> Vec<ParameterRequest> {
        std::mem::take(&mut lock(&self.board).asked)
    }

    fn answer(&mut self, id: u64, result: Result<f64, String>) {
        let entry = lock(&self.board).waiting.remove(&id);
        let Some((pending, name)) = entry else { return };
        {
            let mut g = pending.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(p) = g.as_mut() {
                p.left = p.left.saturating_sub(1);
                match result {
                    Ok(v) => p.applied.push(Parameter::float64(name, v)),
                    Err(why) => p.refused.push(why),
                }
            }
        }
        finish_if_done(&pending, &self.handle);
    }
}
