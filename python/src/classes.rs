//! The classes `Plan` and `Unit`: a validated plan and a unit's
//! statistical description, with the getters Python reads.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use sinscal::imu::UnitSpec;
use sinscal::plan::Plan;

use crate::errors::lib_err;

/// A validated calibration plan.
#[pyclass(name = "Plan", module = "sinscal", frozen)]
#[derive(Clone)]
pub(crate) struct PyPlan {
    pub(crate) inner: Plan,
}

#[pymethods]
impl PyPlan {
    /// Reads and validates a plan file (TOML).
    #[staticmethod]
    fn from_path(path: PathBuf) -> PyResult<Self> {
        Plan::from_path(&path)
            .map(|inner| PyPlan { inner })
            .map_err(|e| lib_err(&e))
    }

    /// Parses and validates a plan from TOML text; `name` stands for the
    /// file in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn from_toml(text: &str, name: &str) -> PyResult<Self> {
        Plan::from_toml_str(text, name)
            .map(|inner| PyPlan { inner })
            .map_err(|e| lib_err(&e))
    }

    /// The built-in default 14-operation plan.
    #[staticmethod]
    fn default() -> Self {
        PyPlan {
            inner: Plan::default_plan(),
        }
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    #[getter]
    fn sample_rate_hz(&self) -> f64 {
        self.inner.sample_rate_hz
    }

    #[getter]
    fn output_rate_hz(&self) -> f64 {
        self.inner.output_rate_hz
    }

    /// Whether every operation carries its absolute start time.
    #[getter]
    fn has_times(&self) -> bool {
        self.inner.has_times()
    }

    /// The operations' names, in order.
    #[getter]
    fn operations(&self) -> Vec<String> {
        self.inner
            .operations
            .iter()
            .map(|o| o.name.clone())
            .collect()
    }

    /// Whether the unit's reference point lies on every turn axis (the
    /// velocity is then measured during turns too).
    #[getter]
    fn reference_on_axes(&self) -> bool {
        self.inner.reference_on_axes
    }

    /// End of the last operation (s; with times found in a log or given,
    /// the plan's absolute timeline).
    #[getter]
    fn end_s(&self) -> f64 {
        self.inner.end()
    }

    /// The steps of each operation (a turn, then a rest), one list per
    /// operation: `{"frame": "enu" | "body", "axis": [x, y, z],
    /// "enu_axis": [E, N, U], "angle_deg", "duration_s", "rest_s",
    /// "shape": "trapezoid" | "raised-cosine"}`.
    #[getter]
    fn steps<'py>(&self, py: Python<'py>) -> PyResult<Vec<Vec<Bound<'py, PyDict>>>> {
        use sinscal::motion::{Shape, TurnAxis};
        let mut out = Vec::with_capacity(self.inner.operations.len());
        for op in &self.inner.operations {
            let mut steps = Vec::with_capacity(op.steps.len());
            for st in &op.steps {
                let d = PyDict::new(py);
                let (frame, axis) = match &st.axis {
                    TurnAxis::Enu(a) => ("enu", a),
                    TurnAxis::Body(a) => ("body", a),
                };
                d.set_item("frame", frame)?;
                d.set_item("axis", axis.as_slice().to_vec())?;
                d.set_item("enu_axis", st.enu_axis.as_slice().to_vec())?;
                d.set_item("angle_deg", st.profile.angle.to_degrees())?;
                d.set_item("duration_s", st.profile.duration())?;
                d.set_item("rest_s", st.rest_s)?;
                let shape = match st.profile.shape {
                    Shape::Trapezoid => "trapezoid",
                    Shape::RaisedCosine => "raised-cosine",
                };
                d.set_item("shape", shape)?;
                steps.push(d);
            }
            out.push(steps);
        }
        Ok(out)
    }

    /// The plan as a TOML file (as `sinscal simulate` writes plan.toml).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    fn __repr__(&self) -> String {
        format!(
            "Plan(name={:?}, operations={}, sample_rate_hz={}, has_times={})",
            self.inner.name,
            self.inner.operations.len(),
            self.inner.sample_rate_hz,
            if self.inner.has_times() {
                "True"
            } else {
                "False"
            }
        )
    }
}

/// A unit's statistical description (prior σ, noise, alignment); SI.
#[pyclass(name = "Unit", module = "sinscal", frozen)]
#[derive(Clone)]
pub(crate) struct PyUnit {
    pub(crate) inner: UnitSpec,
}

#[pymethods]
impl PyUnit {
    /// A preset name (`nav`, `mems`, `ideal`, `nav-31`, `nav-46`,
    /// `mems-31`, `mems-46`) or the path of a unit file.
    #[staticmethod]
    fn load(arg: &str) -> PyResult<Self> {
        UnitSpec::load(arg)
            .map(|inner| PyUnit { inner })
            .map_err(|e| lib_err(&e))
    }

    /// A unit file's TOML text; `name` stands for the file in messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn from_toml(text: &str, name: &str) -> PyResult<Self> {
        UnitSpec::from_toml_str(text, name)
            .map(|inner| PyUnit { inner })
            .map_err(|e| lib_err(&e))
    }

    /// The built-in presets' names.
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        sinscal::imu::PRESETS.to_vec()
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Prior σ of each of the unit's parameters by name (SI; 27, 31 or 46
    /// entries, as its term set).
    #[getter]
    fn prior_sigma<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for p in self.inner.terms.params() {
            d.set_item(p.name(), self.inner.prior_sigma[p.index()])?;
        }
        Ok(d)
    }

    /// The number of parameters of the unit's model: 27, 31 or 46.
    #[getter]
    fn terms(&self) -> usize {
        self.inner.terms.n_params()
    }

    /// The unit's parameter names, in the library's order.
    #[getter]
    fn parameters(&self) -> Vec<&'static str> {
        self.inner.terms.params().iter().map(|p| p.name()).collect()
    }

    /// The extended groups the model adds to the 27 (unit-file `terms`
    /// keys: `k2`, `tau_ga`, `as`, `asg`, `gs`).
    #[getter]
    fn extended_groups(&self) -> Vec<&'static str> {
        self.inner
            .terms
            .extended_groups()
            .iter()
            .map(|g| g.key())
            .collect()
    }

    /// Velocity random walk (m/s/√s).
    #[getter]
    fn vrw(&self) -> f64 {
        self.inner.vrw
    }

    /// Angle random walk (rad/√s).
    #[getter]
    fn arw(&self) -> f64 {
        self.inner.arw
    }

    #[getter]
    fn alignment(&self) -> &'static str {
        self.inner.alignment.name()
    }

    #[getter]
    fn noise(&self) -> bool {
        self.inner.noise
    }

    fn __repr__(&self) -> String {
        format!(
            "Unit(name={:?}, terms={}, alignment={:?})",
            self.inner.name,
            self.inner.terms.n_params(),
            self.inner.alignment.name()
        )
    }
}
