//! Replaying action sequences from given internal states (`qgail env replay`).
//!
//! A case is a JSON object `{"env": "CartPole-v1", "state": [...], "actions": [...]}`; the
//! episode starts from `state` with the step counter at 0 and runs until the first step that
//! terminates or truncates, or until the actions run out. The case comes back with
//! `observations`, `rewards`, `terminated`, `truncated` (one entry per step) and
//! `final_state` (the internal f64 state after the last step) added; any other fields are
//! kept. This is how a user checks us against Gymnasium, and how the fixture test does.

use serde_json::{Map, Value};
use thiserror::Error;

use super::{check_action, make_replayable, Action, EnvError};

/// The trajectory of one replayed case.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pub observations: Vec<Vec<f64>>,
    pub rewards: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// Internal state after the last step.
    pub final_state: Vec<f64>,
}

/// Replay `actions` in environment `id` from internal `state`. Every action is validated
/// before the first step; actions after the episode ends are not played.
pub fn replay(id: &str, state: &[f64], actions: &[Action]) -> Result<Trajectory, EnvError> {
    let mut env = make_replayable(id)?;
    let space = env.action_space();
    for (t, a) in actions.iter().enumerate() {
        check_action(id, &space, a).map_err(|e| EnvError::Other(format!("actions[{t}]: {e}")))?;
    }
    env.set_state(state)?;
    let mut traj = Trajectory {
        observations: Vec::new(),
        rewards: Vec::new(),
        terminated: Vec::new(),
        truncated: Vec::new(),
        final_state: env.state(),
    };
    for (t, a) in actions.iter().enumerate() {
        let step = env.step(a)?;
        let next = env.state();
        let bad = |what: &str, v: &[f64]| match v.iter().position(|x| !x.is_finite()) {
            Some(i) => Err(EnvError::Other(format!(
                "step {t}: {what} component {i} is {} (from state {state:?}): the state is \
                 too large for {id}'s dynamics or its float32 observations",
                v[i]
            ))),
            None => Ok(()),
        };
        bad("the observation", &step.observation)?;
        bad("the reward", &[step.reward])?;
        bad("the next state", &next)?;
        traj.observations.push(step.observation);
        traj.rewards.push(step.reward);
        traj.terminated.push(step.terminated);
        traj.truncated.push(step.truncated);
        if step.terminated || step.truncated {
            break;
        }
    }
    traj.final_state = env.state();
    Ok(traj)
}

/// A problem with one case of a replay file; the message names the case and the field.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("case {index}{label}: {reason}", label = name.as_ref().map(|n| format!(" (`{n}`)")).unwrap_or_default())]
pub struct ReplayError {
    pub index: usize,
    pub name: Option<String>,
    pub reason: String,
}

/// Replay every case of a parsed replay file and return it with the results added.
pub fn replay_cases(cases: &Value) -> Result<Value, ReplayError> {
    let Value::Array(cases) = cases else {
        return Err(ReplayError {
            index: 0,
            name: None,
            reason: format!(
                "the file must hold a JSON array of cases, got {}",
                kind(cases)
            ),
        });
    };
    let mut out = Vec::with_capacity(cases.len());
    for (index, case) in cases.iter().enumerate() {
        let name = case.get("name").and_then(Value::as_str).map(str::to_string);
        let fail = |reason: String| ReplayError {
            index,
            name: name.clone(),
            reason,
        };
        let Value::Object(fields) = case else {
            return Err(fail(format!("expected an object, got {}", kind(case))));
        };
        let (id, state, actions) = parse_case(fields).map_err(fail)?;
        let traj = replay(&id, &state, &actions).map_err(|e| fail(e.to_string()))?;
        let mut fields = fields.clone();
        let rows = |v: &[Vec<f64>]| {
            Value::from(v.iter().map(|r| Value::from(r.clone())).collect::<Vec<_>>())
        };
        fields.insert("observations".into(), rows(&traj.observations));
        fields.insert("rewards".into(), Value::from(traj.rewards));
        fields.insert("terminated".into(), Value::from(traj.terminated));
        fields.insert("truncated".into(), Value::from(traj.truncated));
        fields.insert("final_state".into(), Value::from(traj.final_state));
        out.push(Value::Object(fields));
    }
    Ok(Value::Array(out))
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn parse_case(fields: &Map<String, Value>) -> Result<(String, Vec<f64>, Vec<Action>), String> {
    let field = |key: &str| {
        fields
            .get(key)
            .ok_or_else(|| format!("missing field `{key}`"))
    };
    let id = match field("env")? {
        Value::String(s) => s.clone(),
        other => return Err(format!("field `env` must be a string, got {}", kind(other))),
    };
    let Value::Array(state) = field("state")? else {
        return Err("field `state` must be an array of numbers".into());
    };
    let state = state
        .iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_f64()
                .ok_or_else(|| format!("state[{i}] must be a number, got {}", kind(x)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let Value::Array(actions) = field("actions")? else {
        return Err("field `actions` must be an array of integers".into());
    };
    let actions = actions
        .iter()
        .enumerate()
        .map(|(t, a)| match a.as_u64() {
            Some(a) => Ok(Action::Discrete(a as usize)),
            None => Err(format!(
                "actions[{t}] must be a non-negative integer, got {a}"
            )),
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((id, state, actions))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn err(v: Value) -> String {
        replay_cases(&v).unwrap_err().to_string()
    }

    #[test]
    fn adds_results_and_stops_at_the_end() {
        let cases = json!([{"env": "CartPole-v1", "state": [0.0, 0.0, 0.0, 0.0],
                            "actions": vec![1; 40], "note": "kept"}]);
        let out = replay_cases(&cases).unwrap();
        let case = &out[0];
        let n = case["rewards"].as_array().unwrap().len();
        assert!(n < 40 && case["terminated"][n - 1] == true && case["note"] == "kept");
        assert_eq!(case["observations"].as_array().unwrap().len(), n);
        assert_eq!(case["final_state"].as_array().unwrap().len(), 4);
    }

    #[test]
    fn bad_cases_give_one_clear_line() {
        assert_eq!(
            err(json!([{"env": "Pong-v5", "state": [0.0], "actions": []}])),
            "case 0: unknown environment id `Pong-v5` (known: CartPole-v1, MountainCar-v0, Acrobot-v1)"
        );
        assert_eq!(
            err(
                json!([{"name": "a", "env": "MountainCar-v0", "state": [0.0, 0.0], "actions": [1, 1.5]}])
            ),
            "case 0 (`a`): actions[1] must be a non-negative integer, got 1.5"
        );
        assert_eq!(
            err(json!([{"env": "MountainCar-v0", "state": [0.0, 0.0], "actions": [0, 3]}])),
            "case 0: actions[1]: invalid action for MountainCar-v0: action 3 is out of range 0..3"
        );
        assert_eq!(
            err(json!([{"env": "MountainCar-v0", "state": [0.0, 0.0], "actions": ["left"]}])),
            "case 0: actions[0] must be a non-negative integer, got \"left\""
        );
        assert_eq!(
            err(json!([{"env": "Acrobot-v1", "state": [0.0, 0.0], "actions": [0]}])),
            "case 0: invalid state for Acrobot-v1: expected 4 components, got 2"
        );
        assert_eq!(
            err(json!([{"env": "Acrobot-v1", "state": [0.0, null, 0.0, 0.0], "actions": [0]}])),
            "case 0: state[1] must be a number, got null"
        );
        assert_eq!(
            err(json!([{"state": [], "actions": []}])),
            "case 0: missing field `env`"
        );
        assert!(err(json!({"env": "CartPole-v1"})).contains("JSON array of cases"));
        // A finite state whose observation overflows float32 is an error, not `null`.
        let e =
            err(json!([{"env": "CartPole-v1", "state": [1e308, 0.0, 0.0, 0.0], "actions": [0]}]));
        assert!(
            e.starts_with("case 0: step 0: the observation component 0 is inf (from state [1e308"),
            "{e}"
        );
    }
}
