//! The OpenQASM 2.0 parser (the subset described in [`super`]): statements split at `;`
//! with the line each starts on, one `qreg`, gates with constant angles.

use super::gate::gate;
use crate::quantum::circuit::Circuit;
use crate::quantum::gates::{Angle, Gate};
use crate::quantum::observable::Observable;
use crate::quantum::{QuantumError, MAX_QUBITS};

/// A parsed program: gates with constant angles, observables from the comments.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    pub qubits: usize,
    pub gates: Vec<Gate>,
    /// Texts of the `// observable K: TEXT` comments, in order.
    pub observables: Vec<String>,
    /// `measure q[i] -> c[j]` lines as (i, j).
    pub measured: Vec<(usize, usize)>,
}

impl Program {
    /// The circuit with the observables of the comments (an error if there are none).
    pub fn circuit(&self) -> Result<Circuit, QuantumError> {
        if self.observables.is_empty() {
            return Err(QuantumError::Invalid(
                "OpenQASM: no `// observable K: TEXT` comment; pass observables explicitly".into(),
            ));
        }
        self.circuit_with(self.commented_observables()?)
    }

    /// The circuit with the given observables (no parameters, no inputs).
    pub fn circuit_with(&self, observables: Vec<Observable>) -> Result<Circuit, QuantumError> {
        Circuit::from_gates(self.qubits, 0, 0, self.gates.clone(), observables, vec![])
    }

    /// The circuit with every constant angle turned into a trainable parameter, numbered
    /// in gate order, and the parameters' values (the program's angles): the starting
    /// point for training a circuit written elsewhere.
    pub fn trainable_with(
        &self,
        observables: Vec<Observable>,
    ) -> Result<(Circuit, Vec<f64>), QuantumError> {
        let mut params = Vec::new();
        let mut free = |angle: Angle| match angle {
            Angle::Const(v) => {
                params.push(v);
                Angle::Param(params.len() - 1)
            }
            other => other,
        };
        let gates: Vec<Gate> = self
            .gates
            .iter()
            .map(|g| match *g {
                Gate::Rot { axis, q, angle } => Gate::Rot {
                    axis,
                    q,
                    angle: free(angle),
                },
                Gate::Rzz(a, b, angle) => Gate::Rzz(a, b, free(angle)),
                Gate::Phase(q, angle) => Gate::Phase(q, free(angle)),
                Gate::Euler { q, angles } => Gate::Euler {
                    q,
                    angles: angles.map(&mut free),
                },
                Gate::Controlled { axis, c, t, angle } => Gate::Controlled {
                    axis,
                    c,
                    t,
                    angle: free(angle),
                },
                Gate::Ising { axis, a, b, angle } => Gate::Ising {
                    axis,
                    a,
                    b,
                    angle: free(angle),
                },
                other => other,
            })
            .collect();
        let c = Circuit::from_gates(self.qubits, 0, params.len(), gates, observables, vec![])?;
        Ok((c, params))
    }

    /// The observables of the `// observable K: TEXT` comments, parsed.
    pub fn commented_observables(&self) -> Result<Vec<Observable>, QuantumError> {
        self.observables
            .iter()
            .map(|t| Observable::parse(t, self.qubits))
            .collect()
    }
}

/// Parse the subset of OpenQASM 2.0 described in the module docs.
pub fn parse(text: &str) -> Result<Program, QuantumError> {
    let mut p = Program {
        qubits: 0,
        gates: Vec::new(),
        observables: Vec::new(),
        measured: Vec::new(),
    };
    let (mut qreg, mut cregs): (Option<String>, Vec<(String, usize)>) = (None, Vec::new());
    for (i, (line, stmt)) in statements(text, &mut p.observables)?
        .into_iter()
        .enumerate()
    {
        let err = |why: String| QuantumError::Invalid(format!("OpenQASM line {line}: {why}"));
        let (name, rest) = split_name(&stmt);
        match name {
            "OPENQASM" if i == 0 => {
                if rest != "2.0" {
                    return Err(err(format!("version `{rest}`: only OpenQASM 2.0 is read")));
                }
            }
            "include" => {
                if rest != "\"qelib1.inc\"" {
                    return Err(err(format!("include {rest}: only \"qelib1.inc\" is known")));
                }
            }
            "qreg" | "creg" => {
                let (reg, size) = index(rest).map_err(err)?;
                if name == "creg" {
                    cregs.push((reg, size));
                } else if qreg.is_some() {
                    return Err(err(
                        "a second qreg (qgail reads one quantum register)".into()
                    ));
                } else {
                    check_qubit_count(size).map_err(err)?;
                    p.qubits = size;
                    qreg = Some(reg);
                }
            }
            "barrier" => {}
            "measure" => {
                let reg = qreg
                    .as_deref()
                    .ok_or_else(|| err("measure before qreg".into()))?;
                let (a, b) = rest
                    .split_once("->")
                    .ok_or_else(|| err("expected `measure q[i] -> c[j]`".into()))?;
                let q = operand(a, reg, p.qubits).map_err(err)?;
                let (cname, cj) = index(b).map_err(err)?;
                match cregs.iter().find(|(n, _)| *n == cname) {
                    Some((_, size)) if cj < *size => p.measured.push((q, cj)),
                    Some(_) => return Err(err(format!("{cname}[{cj}] is out of range"))),
                    None => return Err(err(format!("unknown classical register `{cname}`"))),
                }
            }
            _ => {
                let reg = qreg
                    .as_deref()
                    .ok_or_else(|| err("gate before qreg".into()))?;
                p.gates.push(gate(name, rest, reg, p.qubits).map_err(err)?);
            }
        }
    }
    if qreg.is_none() {
        return Err(QuantumError::Invalid(
            "OpenQASM: no qreg declaration".into(),
        ));
    }
    Ok(p)
}

/// Statements (text without `;`) with the line each starts on; collects observables.
fn statements(text: &str, obs: &mut Vec<String>) -> Result<Vec<(usize, String)>, QuantumError> {
    let (mut out, mut cur, mut start) = (Vec::new(), String::new(), 0);
    for (ln, line) in text.lines().enumerate() {
        let (code, comment) = match line.find("//") {
            Some(at) => (&line[..at], Some(&line[at + 2..])),
            None => (line, None),
        };
        if let Some(body) = comment.and_then(|c| c.trim().strip_prefix("observable ")) {
            let marker = format!("{}:", obs.len());
            if let Some(t) = body.strip_prefix(&marker) {
                obs.push(t.trim().to_string());
            }
        }
        for ch in code.chars() {
            if ch == ';' {
                out.push((start, cur.trim().to_string()));
                cur.clear();
            } else {
                if cur.trim().is_empty() && !ch.is_whitespace() {
                    start = ln + 1;
                }
                cur.push(ch);
            }
        }
        cur.push(' ');
    }
    if !cur.trim().is_empty() {
        return Err(QuantumError::Invalid(format!(
            "OpenQASM line {start}: statement without a closing `;`"
        )));
    }
    Ok(out)
}

fn split_name(stmt: &str) -> (&str, &str) {
    let end = stmt
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(stmt.len());
    (&stmt[..end], stmt[end..].trim())
}

fn check_qubit_count(n: usize) -> Result<(), String> {
    if n == 0 || n > MAX_QUBITS {
        return Err(format!(
            "qreg of {n} qubits: qgail simulates 1 to {MAX_QUBITS}"
        ));
    }
    Ok(())
}

/// `name[i]` → (name, i).
fn index(text: &str) -> Result<(String, usize), String> {
    let t = text.trim();
    let bad = || format!("expected NAME[INDEX], got `{t}`");
    let (name, rest) = t.split_once('[').ok_or_else(bad)?;
    let digits = rest.strip_suffix(']').ok_or_else(bad)?.trim();
    let name = name.trim();
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(bad());
    }
    let i = digits.parse().map_err(|_| bad())?;
    Ok((name.to_string(), i))
}

pub(super) fn operand(text: &str, reg: &str, n: usize) -> Result<usize, String> {
    let (name, i) = index(text)?;
    if name != reg {
        return Err(format!("unknown quantum register `{name}`"));
    }
    if i >= n {
        return Err(format!("{name}[{i}] is out of range for {n} qubits"));
    }
    Ok(i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_expressions_registers_and_measurements() {
        let text = "OPENQASM 2.0;\ninclude \"qelib1.inc\";\n// observable 0: Z0 Z1\n\
            qreg r[2]; creg c[2];\nrx(-pi/2) r[0];\nrzz(2*(0.25+0.25)) r[1],\n r[0];\n\
            cx r[0],r[1]; barrier r[0],r[1];\nmeasure r[1] -> c[0];\n";
        let p = parse(text).unwrap();
        assert_eq!(p.qubits, 2);
        assert_eq!(p.observables, vec!["Z0 Z1".to_string()]);
        assert_eq!(p.measured, vec![(1, 0)]);
        let Gate::Rot {
            angle: Angle::Const(a),
            ..
        } = p.gates[0]
        else {
            panic!()
        };
        assert_eq!(a, -std::f64::consts::FRAC_PI_2);
        assert_eq!(p.gates[1], Gate::Rzz(1, 0, Angle::Const(1.0)));
        assert_eq!(p.gates[2], Gate::Cnot(0, 1));
        assert_eq!(p.circuit().unwrap().num_outputs(), 1);
    }

    #[test]
    fn trainable_circuit_starts_at_the_programs_angles() {
        use crate::quantum::batch;
        let text = "OPENQASM 2.0;\nqreg q[2];\nh q[0];\nry(0.3) q[0];\ncx q[0],q[1];\n\
            rzz(-0.7) q[0],q[1];\nrx(1.1) q[1];\n";
        let p = parse(text).unwrap();
        let obs = vec![
            Observable::parse("Z0 Z1", 2).unwrap(),
            Observable::parse("X1", 2).unwrap(),
        ];
        let fixed = p.circuit_with(obs.clone()).unwrap();
        let (c, params) = p.trainable_with(obs).unwrap();
        assert_eq!(params, vec![0.3, -0.7, 1.1]);
        assert_eq!((c.num_params(), c.num_inputs()), (3, 0));
        let (mut a, mut b) = (vec![0.0; 2], vec![0.0; 2]);
        batch::forward(&fixed, &[], &[], 1, &mut a).unwrap();
        batch::forward(&c, &params, &[], 1, &mut b).unwrap();
        assert_eq!(a, b);
        // The parameters are live: moving one moves the expectations.
        batch::forward(&c, &[0.3, -0.7, 0.1], &[], 1, &mut b).unwrap();
        assert_ne!(a, b);
    }

    #[test]
    fn errors_name_the_line() {
        let err = |t: &str| parse(t).unwrap_err().to_string();
        assert!(err("qreg q[2];\nccx q[0],q[1];").contains("line 2: gate `ccx` is not in"));
        assert!(err("qreg q[2];\nu3(1,2) q[0];").contains("`u3` takes 3 angles, got 2"));
        assert!(err("qreg q[2];\nh q[2];").contains("line 2: q[2] is out of range"));
        assert!(err("qreg q[2];\nrx q[0];").contains("`rx` needs an angle"));
        assert!(err("qreg q[2];\ncz q[1],q[1];").contains("acts twice on qubit 1"));
        assert!(err("qreg q[2];\nh q[0]").contains("without a closing `;`"));
        assert!(err("qreg q[40];").contains("qreg of 40 qubits"));
        assert!(err("OPENQASM 3.0;").contains("only OpenQASM 2.0"));
        assert!(err("qreg q[1];\nrx(1/0) q[0];").contains("not finite"));
        assert!(err(&format!(
            "qreg q[1];\nrx({}1{}) q[0];",
            "(".repeat(500),
            ")".repeat(500)
        ))
        .contains("nested deeper"));
        assert!(err("h q[0];").contains("gate before qreg"));
    }
}
