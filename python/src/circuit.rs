//! `qgail.Circuit`: a circuit spec (the format of `qgail circuit eval`,
//! `docs/circuit-spec.md`) with batched values, VJPs and Jacobians over numpy arrays.
//! The GIL is released while the simulator runs.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;
use pyo3::types::{PyAny, PyDict};
use qgail_core::quantum::record::Record;
use qgail_core::quantum::spec::CircuitSpec;
use qgail_core::quantum::{batch, jacobian, qasm, Circuit, GradMethod, Observable};

use crate::arrays::{f64_array, slice, to_numpy, F64Array};
use crate::errors::{cli_error, guard, value_error};

/// A built circuit, its spec's parameter values and input rows, and a gradient method.
#[pyclass(module = "qgail._native", name = "Circuit", frozen)]
pub struct PyCircuit {
    circuit: Arc<Circuit>,
    params: Vec<f64>,
    inputs: Vec<f64>,
    batch: usize,
    method: GradMethod,
    /// The forward pass of the last `expval(..., keep=True)` (adjoint method), which a
    /// `vjp` on the same parameters and inputs sweeps back instead of running it again.
    kept: Mutex<Option<Record>>,
}

/// Build `spec`, which may leave out `inputs` (the Python API passes them per call): a
/// spec without inputs gets one zero row for validation, which is then dropped.
fn build(mut spec: CircuitSpec) -> Result<(Circuit, Vec<f64>, Vec<f64>, usize), String> {
    let given = !spec.inputs.is_empty();
    let l = if given {
        spec.build()
    } else {
        // The input width is known only once built: the gate list's, or one per qubit for
        // the ansatz (none when it has no encoding layer).
        let width = match &spec.gates {
            Some(g) => spec
                .num_inputs
                .unwrap_or_else(|| g.iter().filter_map(|g| g.input).max().map_or(0, |m| m + 1)),
            None => spec.qubits,
        };
        spec.inputs = vec![vec![0.0; width]];
        spec.build().or_else(|e| {
            spec.inputs.clear();
            spec.build().map_err(|_| e)
        })
    }
    .map_err(|e| e.to_string())?;
    let (inputs, batch) = if given {
        (l.inputs, l.batch)
    } else {
        (Vec::new(), 0)
    };
    Ok((l.circuit, l.params, inputs, batch))
}

fn method_name(m: &GradMethod) -> String {
    match m {
        GradMethod::Adjoint => "adjoint".into(),
        GradMethod::ParamShift => "param-shift".into(),
        GradMethod::Shots { shots, seed } => format!("shots:{shots}:{seed}"),
    }
}

impl PyCircuit {
    /// The kept forward pass (a poisoned lock, from a panic while it was held, still holds
    /// a valid `Option`).
    fn kept_lock(&self) -> std::sync::MutexGuard<'_, Option<Record>> {
        self.kept.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Parameter values: `None` means the spec's.
    fn params_of(&self, params: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<f64>> {
        match params {
            None => Ok(self.params.clone()),
            Some(p) if p.is_none() => Ok(self.params.clone()),
            Some(p) => Ok(slice(&f64_array(p, "params", 1)?)?.to_vec()),
        }
    }

    /// Inputs `[B, n_inputs]` as a flat vector and B. `None` is allowed without inputs.
    fn inputs_of(&self, inputs: Option<&Bound<'_, PyAny>>) -> PyResult<(Vec<f64>, usize)> {
        let ni = self.circuit.num_inputs();
        let Some(x) = inputs.filter(|x| !x.is_none()) else {
            if ni == 0 {
                return Ok((Vec::new(), 1));
            }
            return Err(value_error(format!(
                "inputs: the circuit reads {ni} values per sample; pass an array [batch, {ni}]"
            )));
        };
        let a = f64_array(x, "inputs", 2)?;
        let shape = a.shape().to_vec();
        if shape[1] != ni {
            return Err(value_error(format!(
                "inputs: expected rows of {ni} values, got shape {shape:?}"
            )));
        }
        Ok((slice(&a)?.to_vec(), shape[0]))
    }
}

#[pymethods]
impl PyCircuit {
    /// `spec`: a dict (the JSON form of a spec) or the path of a `.json`/`.toml` spec file.
    /// `method`: `adjoint`, `param-shift` or `shots:N[:SEED]`.
    #[new]
    #[pyo3(signature = (spec, method = "adjoint"))]
    fn new(spec: &Bound<'_, PyAny>, method: &str) -> PyResult<Self> {
        let method = GradMethod::parse(method).map_err(value_error)?;
        let (parsed, origin) = if spec.is_instance_of::<PyDict>() {
            let text: String = spec
                .py()
                .import("json")?
                .call_method1("dumps", (spec,))
                .map_err(|e| value_error(format!("circuit spec: {e}")))?
                .extract()?;
            let s = CircuitSpec::parse(&text, true).map_err(value_error)?;
            (s, None)
        } else {
            let path: PathBuf = spec.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "circuit spec: expected a dict or the path of a .json/.toml file, not {}",
                    spec.get_type()
                        .name()
                        .map_or_else(|_| "?".to_string(), |n| n.to_string())
                ))
            })?;
            let s = CircuitSpec::load(&path).map_err(cli_error)?;
            (s, Some(path))
        };
        let (circuit, params, inputs, batch) = guard(|| {
            build(parsed).map_err(|e| match &origin {
                Some(p) => value_error(format!("{}: {e}", p.display())),
                None => value_error(e),
            })
        })?;
        Ok(Self {
            circuit: Arc::new(circuit),
            params,
            inputs,
            batch,
            method,
            kept: Mutex::new(None),
        })
    }

    /// The same circuit with another gradient method.
    /// A circuit from OpenQASM 2.0 text (the subset `qgail circuit eval --qasm` reads):
    /// `observables` (Pauli words such as `"Z0 Z1"`) or, when `None`, the program's
    /// `// observable K: TEXT` comments. With `trainable`, every constant angle becomes a
    /// parameter starting at its value (`params`, in gate order); otherwise the circuit
    /// has no parameters.
    #[staticmethod]
    #[pyo3(signature = (text, observables = None, trainable = false, method = "adjoint"))]
    fn from_qasm(
        text: &str,
        observables: Option<Vec<String>>,
        trainable: bool,
        method: &str,
    ) -> PyResult<Self> {
        let method = GradMethod::parse(method).map_err(value_error)?;
        let program = qasm::parse(text).map_err(value_error)?;
        let obs = match observables {
            Some(list) => list
                .iter()
                .map(|t| Observable::parse(t, program.qubits))
                .collect::<Result<Vec<_>, _>>(),
            None if program.observables.is_empty() => {
                return Err(value_error(
                    "observables: the program has no `// observable K: TEXT` comment; \
                     pass observables=[...]",
                ))
            }
            None => program.commented_observables(),
        }
        .map_err(value_error)?;
        let (circuit, params) = guard(|| {
            if trainable {
                program.trainable_with(obs).map_err(value_error)
            } else {
                Ok((program.circuit_with(obs).map_err(value_error)?, Vec::new()))
            }
        })?;
        Ok(Self {
            circuit: Arc::new(circuit),
            params,
            inputs: Vec::new(),
            batch: 0,
            method,
            kept: Mutex::new(None),
        })
    }

    fn with_method(&self, method: &str) -> PyResult<Self> {
        Ok(Self {
            circuit: self.circuit.clone(),
            params: self.params.clone(),
            inputs: self.inputs.clone(),
            batch: self.batch,
            method: GradMethod::parse(method).map_err(value_error)?,
            kept: Mutex::new(None),
        })
    }

    #[getter]
    fn method(&self) -> String {
        method_name(&self.method)
    }
    #[getter]
    fn num_qubits(&self) -> usize {
        self.circuit.num_qubits()
    }
    #[getter]
    fn num_params(&self) -> usize {
        self.circuit.num_params()
    }
    #[getter]
    fn num_inputs(&self) -> usize {
        self.circuit.num_inputs()
    }
    #[getter]
    fn num_outputs(&self) -> usize {
        self.circuit.num_outputs()
    }
    /// Observables in text form, one per output column.
    #[getter]
    fn observables(&self) -> Vec<String> {
        let n = self.circuit.num_qubits();
        self.circuit
            .observables()
            .iter()
            .map(|o| o.to_text(n))
            .collect()
    }
    /// Parameter groups of the ansatz: name → (start, end) slice of `params`.
    #[getter]
    fn groups<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for g in self.circuit.groups() {
            d.set_item(&g.name, (g.range.start, g.range.end))?;
        }
        Ok(d)
    }
    /// The spec's parameter values (or those drawn with its `params_seed`).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<F64Array<'py>> {
        to_numpy(py, self.params.clone(), &[self.params.len()])
    }
    /// The spec's input rows `[B, n_inputs]` (B = 0 when it gave none).
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> PyResult<F64Array<'py>> {
        to_numpy(
            py,
            self.inputs.clone(),
            &[self.batch, self.circuit.num_inputs()],
        )
    }

    /// Expectation values `[B, K]` for `inputs` `[B, n_inputs]` (`params=None`: the spec's).
    /// With `keep` (adjoint method), the circuit keeps this forward pass (its states, up to
    /// 64 MiB; the previous kept pass is dropped), and the next `vjp` on the same parameters
    /// and inputs sweeps it back instead of running the forward pass again: the same result
    /// bit for bit, and a training step (`expval` then `vjp`) 1.02–1.22× faster from 2 to
    /// 8 qubits (`python python/bench.py --keep-sweep`, docs/python.md).
    #[pyo3(signature = (params, inputs = None, keep = false))]
    fn expval<'py>(
        &self,
        py: Python<'py>,
        params: Option<&Bound<'py, PyAny>>,
        inputs: Option<&Bound<'py, PyAny>>,
        keep: bool,
    ) -> PyResult<F64Array<'py>> {
        let p = self.params_of(params)?;
        let (x, b) = self.inputs_of(inputs)?;
        let k = self.circuit.num_outputs();
        let (c, m) = (&*self.circuit, &self.method);
        let keep = keep && matches!(m, GradMethod::Adjoint);
        let (out, record) = py.detach(|| {
            guard(|| {
                let mut out = vec![0.0; b * k];
                let record = if keep {
                    batch::forward_recorded(c, &p, &x, b, &mut out).map_err(value_error)?
                } else {
                    m.forward(c, &p, &x, b, &mut out).map_err(value_error)?;
                    None
                };
                Ok((out, record))
            })
        })?;
        if keep {
            *self.kept_lock() = record;
        }
        to_numpy(py, out, &[b, k])
    }

    /// The final state vector of every row, complex `[B, 2^n]` (`params=None`: the spec's).
    /// Amplitude `x` is the basis state whose qubit q is bit q of x (qubit 0 least
    /// significant; PennyLane's wire order is the reverse). The plain gate-by-gate
    /// simulator, not the fused kernels: for probabilities and samples, not for speed.
    #[pyo3(signature = (params, inputs = None))]
    fn state<'py>(
        &self,
        py: Python<'py>,
        params: Option<&Bound<'py, PyAny>>,
        inputs: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, numpy::PyArrayDyn<numpy::Complex64>>> {
        let p = self.params_of(params)?;
        let (x, b) = self.inputs_of(inputs)?;
        let c = &*self.circuit;
        let psi = py.detach(|| {
            guard(|| qgail_core::quantum::state::states(c, &p, &x, b).map_err(value_error))
        })?;
        let psi: Vec<numpy::Complex64> = psi
            .into_iter()
            .map(|a| numpy::Complex64::new(a.re, a.im))
            .collect();
        to_numpy(py, psi, &[b, 1 << c.num_qubits()])
    }

    /// The vector–Jacobian product of the batch: `(d_params [P], d_inputs [B, n_inputs])`
    /// for `cotangent` `[B, K]` (∂L/∂h); `d_params` is summed over the batch.
    #[pyo3(signature = (params, inputs, cotangent))]
    fn vjp<'py>(
        &self,
        py: Python<'py>,
        params: Option<&Bound<'py, PyAny>>,
        inputs: Option<&Bound<'py, PyAny>>,
        cotangent: &Bound<'py, PyAny>,
    ) -> PyResult<(F64Array<'py>, F64Array<'py>)> {
        let p = self.params_of(params)?;
        let (x, b) = self.inputs_of(inputs)?;
        let k = self.circuit.num_outputs();
        let cot_arr = f64_array(cotangent, "cotangent", 2)?;
        if cot_arr.shape() != [b, k] {
            return Err(value_error(format!(
                "cotangent: expected shape [{b}, {k}] (batch, observables), got {:?}",
                cot_arr.shape()
            )));
        }
        let cot = slice(&cot_arr)?;
        let (c, m) = (&*self.circuit, &self.method);
        // A kept forward pass is used once, and only for exactly these values.
        let kept = self.kept_lock().take().filter(|r| r.matches(&p, &x));
        let r = py.detach(|| {
            guard(|| match kept {
                Some(record) => batch::vjp_recorded(c, record, b, cot).map_err(value_error),
                None => m.vjp(c, &p, &x, b, cot).map_err(value_error),
            })
        })?;
        let ni = self.circuit.num_inputs();
        let np = r.dparams.len();
        Ok((
            to_numpy(py, r.dparams, &[np])?,
            to_numpy(py, r.dinputs, &[b, ni])?,
        ))
    }

    /// Per-sample Jacobians: `(h [B, K], dh/dparams [B, K, P], dh/dinputs [B, K, n_inputs])`.
    /// Shot runs give row i the seed `seed + 2i`, as `qgail circuit eval` does.
    #[pyo3(signature = (params, inputs = None))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        params: Option<&Bound<'py, PyAny>>,
        inputs: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(F64Array<'py>, F64Array<'py>, F64Array<'py>)> {
        let p = self.params_of(params)?;
        let (x, b) = self.inputs_of(inputs)?;
        let c = &*self.circuit;
        let (k, np, ni) = (c.num_outputs(), c.num_params(), c.num_inputs());
        // The Jacobians' size is known before any work: refuse what would not fit.
        qgail_core::limits::check_alloc("jacobian rows", (b * k) as f64, 8 * (1 + np + ni))
            .map_err(value_error)?;
        let method = &self.method;
        let (h, dp, dx) = py.detach(|| {
            guard(|| {
                let (mut h, mut dp, mut dx) = (Vec::new(), Vec::new(), Vec::new());
                for i in 0..b {
                    let m = match method {
                        GradMethod::Shots { shots, seed } => GradMethod::Shots {
                            shots: *shots,
                            seed: seed.wrapping_add(2 * i as u64),
                        },
                        m => m.clone(),
                    };
                    let j = jacobian(c, &p, &x[i * ni..(i + 1) * ni], &m).map_err(value_error)?;
                    h.extend(j.expectations);
                    dp.extend(j.d_params.into_iter().flatten());
                    dx.extend(j.d_inputs.into_iter().flatten());
                }
                Ok((h, dp, dx))
            })
        })?;
        Ok((
            to_numpy(py, h, &[b, k])?,
            to_numpy(py, dp, &[b, k, np])?,
            to_numpy(py, dx, &[b, k, ni])?,
        ))
    }

    /// OpenQASM 2.0 text of the circuit bound to `params` and one input row `[n_inputs]`.
    #[pyo3(signature = (params, input_row = None))]
    fn to_qasm(
        &self,
        params: Option<&Bound<'_, PyAny>>,
        input_row: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<String> {
        let p = self.params_of(params)?;
        let x = match input_row.filter(|x| !x.is_none()) {
            Some(x) => slice(&f64_array(x, "input_row", 1)?)?.to_vec(),
            None => Vec::new(),
        };
        let ni = self.circuit.num_inputs();
        if x.len() != ni {
            return Err(value_error(format!(
                "input_row: the circuit reads {ni} values, got {}",
                x.len()
            )));
        }
        guard(|| qasm::to_qasm(&self.circuit, &p, &x).map_err(value_error))
    }

    fn __repr__(&self) -> String {
        let c = &self.circuit;
        format!(
            "Circuit(qubits={}, params={}, inputs={}, observables={:?}, method='{}')",
            c.num_qubits(),
            c.num_params(),
            c.num_inputs(),
            self.observables(),
            method_name(&self.method)
        )
    }
}
