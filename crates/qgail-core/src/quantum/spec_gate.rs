//! One gate of a circuit spec's explicit gate list ([`super::spec::GateSpec`]): its name,
//! qubits, angles and matrix, checked field by field (the messages name the field; the
//! caller adds the gate's index).

use serde::Deserialize;

use super::gates::{Angle, Axis, Fixed1, Gate, Scale};
use super::spec::GateSpec;

/// One angle of a multi-angle gate: the angle fields of [`GateSpec`].
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AngleSpec {
    pub angle: Option<f64>,
    pub param: Option<usize>,
    pub input: Option<usize>,
    pub scale: Option<f64>,
}

/// The gate names of an explicit gate list, with their qubit and angle counts.
const GATES: &[(&str, usize, usize)] = &[
    ("rx", 1, 1),
    ("ry", 1, 1),
    ("rz", 1, 1),
    ("p", 1, 1),
    ("rot", 1, 3),
    ("h", 1, 0),
    ("x", 1, 0),
    ("y", 1, 0),
    ("z", 1, 0),
    ("s", 1, 0),
    ("sdg", 1, 0),
    ("t", 1, 0),
    ("tdg", 1, 0),
    ("cz", 2, 0),
    ("cnot", 2, 0),
    ("cx", 2, 0),
    ("rzz", 2, 1),
    ("rxx", 2, 1),
    ("ryy", 2, 1),
    ("crx", 2, 1),
    ("cry", 2, 1),
    ("crz", 2, 1),
];

impl AngleSpec {
    /// The angle, raising `np`/`ni` to cover the parameter and input it reads.
    fn build(&self, np: &mut usize, ni: &mut usize) -> Result<Angle, String> {
        Ok(match (self.angle, self.param, self.input) {
            (Some(a), None, None) if self.scale.is_none() => Angle::Const(a),
            (None, Some(p), None) if self.scale.is_none() => {
                *np = (*np).max(p.saturating_add(1));
                Angle::Param(p)
            }
            (None, p, Some(input)) if !(p.is_some() && self.scale.is_some()) => {
                *ni = (*ni).max(input.saturating_add(1));
                let scale = match p {
                    Some(p) => {
                        *np = (*np).max(p.saturating_add(1));
                        Scale::Param(p)
                    }
                    None => Scale::Fixed(self.scale.unwrap_or(1.0)),
                };
                Angle::Input { input, scale }
            }
            _ => return Err(
                "give exactly one of `angle`, `param`, or `input` (with `param` or `scale` for λ)"
                    .into(),
            ),
        })
    }

    fn is_empty(&self) -> bool {
        self.angle.is_none() && self.param.is_none() && self.input.is_none() && self.scale.is_none()
    }
}

/// A `unitary` gate's matrix from its rows of `[re, im]` pairs (`d×d`).
fn matrix(rows: &[Vec<[f64; 2]>], d: usize) -> Result<Vec<num_complex::Complex64>, String> {
    if rows.len() != d || rows.iter().any(|r| r.len() != d) {
        return Err(format!(
            "`matrix` of a unitary on {} qubit(s) must be {d} rows of {d} [re, im] entries",
            d / 2
        ));
    }
    Ok(rows
        .iter()
        .flatten()
        .map(|&[re, im]| num_complex::Complex64::new(re, im))
        .collect())
}

/// The gate of `g`, raising `np`/`ni` to cover the parameters and inputs it reads.
pub(super) fn gate(g: &GateSpec, np: &mut usize, ni: &mut usize) -> Result<Gate, String> {
    let name = g.gate.to_ascii_lowercase();
    let name = match name.as_str() {
        "phase" | "u1" => "p".to_string(),
        _ => name,
    };
    let q = &g.qubits;
    if name == "unitary" {
        if !(1..=2).contains(&q.len()) {
            return Err(format!("`unitary` takes 1 or 2 qubits, got {}", q.len()));
        }
        let d = 1usize << q.len();
        let own = AngleSpec {
            angle: g.angle,
            param: g.param,
            input: g.input,
            scale: g.scale,
        };
        if !own.is_empty() || g.angles.is_some() {
            return Err("`unitary` has no angle".into());
        }
        let rows = g
            .matrix
            .as_deref()
            .ok_or_else(|| "`unitary` needs `matrix` (rows of [re, im] entries)".to_string())?;
        let m = matrix(rows, d)?;
        let g = if d == 2 {
            Gate::Unitary1 {
                q: q[0],
                m: std::array::from_fn(|k| m[k]),
            }
        } else {
            Gate::Unitary2 {
                a: q[0],
                b: q[1],
                m: std::array::from_fn(|k| m[k]),
            }
        };
        return Ok(g);
    }
    let Some(&(_, arity, n_angles)) = GATES.iter().find(|e| e.0 == name) else {
        let names: Vec<&str> = GATES.iter().map(|e| e.0).collect();
        return Err(format!(
            "unknown gate `{name}` (expected {}, unitary)",
            names.join(", ")
        ));
    };
    if g.qubits.len() != arity {
        return Err(format!(
            "`{name}` takes {arity} qubit(s), got {}",
            g.qubits.len()
        ));
    }
    if g.matrix.is_some() {
        return Err(format!("`{name}` takes no `matrix`"));
    }
    let own = AngleSpec {
        angle: g.angle,
        param: g.param,
        input: g.input,
        scale: g.scale,
    };
    let angles: Vec<Angle> = match (n_angles, &g.angles) {
        (0, None) if own.is_empty() => Vec::new(),
        (0, _) => return Err(format!("`{name}` has no angle")),
        (1, None) => vec![own.build(np, ni)?],
        (3, Some(list)) if own.is_empty() && list.len() == 3 => list
            .iter()
            .map(|a| a.build(np, ni))
            .collect::<Result<_, _>>()
            .map_err(|e| format!("angles: {e}"))?,
        (3, _) => {
            return Err(format!(
                "`{name}` takes `angles`, a list of 3 angles (φ, θ, ω), and no other angle field"
            ))
        }
        _ => return Err(format!("`{name}` takes one angle, not `angles`")),
    };
    let a = angles.first().copied().unwrap_or(Angle::Const(0.0));
    let rot = |axis| Gate::Rot {
        axis,
        q: q[0],
        angle: a,
    };
    let two = |axis, ctl: bool| {
        if ctl {
            Gate::Controlled {
                axis,
                c: q[0],
                t: q[1],
                angle: a,
            }
        } else {
            Gate::Ising {
                axis,
                a: q[0],
                b: q[1],
                angle: a,
            }
        }
    };
    let fixed = |f| Gate::Fixed(f, q[0]);
    Ok(match name.as_str() {
        "rx" => rot(Axis::X),
        "ry" => rot(Axis::Y),
        "rz" => rot(Axis::Z),
        "p" => Gate::Phase(q[0], a),
        "rot" => Gate::Euler {
            q: q[0],
            angles: [angles[0], angles[1], angles[2]],
        },
        "rzz" => Gate::Rzz(q[0], q[1], a),
        "rxx" => two(Axis::X, false),
        "ryy" => two(Axis::Y, false),
        "crx" => two(Axis::X, true),
        "cry" => two(Axis::Y, true),
        "crz" => two(Axis::Z, true),
        "h" => Gate::H(q[0]),
        "x" => Gate::X(q[0]),
        "y" => fixed(Fixed1::Y),
        "z" => fixed(Fixed1::Z),
        "s" => fixed(Fixed1::S),
        "sdg" => fixed(Fixed1::Sdg),
        "t" => fixed(Fixed1::T),
        "tdg" => fixed(Fixed1::Tdg),
        "cz" => Gate::Cz(q[0], q[1]),
        _ => Gate::Cnot(q[0], q[1]),
    })
}
