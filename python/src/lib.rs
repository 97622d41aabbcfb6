//! `embrace._embrace`: the Python module's native half. Each function hands its arguments to
//! the library's host entry points ([`embrace::api`]), which parse them with the command line's
//! own parser and run the command line's own code; this file only converts to and from Python
//! (NumPy arrays, dicts, exceptions) and releases the GIL while the library works.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use embrace::error::Error;
use embrace::film::{aov, Film, Sums};
use embrace::partial::Partial;
use embrace::Rgb;

create_exception!(_embrace, InputError, PyException, "Bad input: what the command line exits 2 on, with its message.");

/// The library's error as a Python exception: bad input → InputError, anything else → RuntimeError.
fn py_err(e: Error) -> PyErr {
    match e {
        Error::Input(m) => InputError::new_err(m),
        e => PyRuntimeError::new_err(e.to_string()),
    }
}

/// A float32 array of `values` with `shape` (C order).
fn array<'py>(py: Python<'py>, values: Vec<f32>, shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, values).reshape(shape)?.into_any())
}

fn rgb_array<'py>(py: Python<'py>, pixels: &[Rgb], w: usize, h: usize) -> PyResult<Bound<'py, PyAny>> {
    array(py, pixels.iter().flat_map(|p| p.to_array()).collect(), &[h, w, 3])
}

/// The dict that `embrace.Render` wraps: image, alpha, variance, spp_map, aov, stats (JSON text), partial.
fn results<'py>(
    py: Python<'py>,
    sums: &Sums,
    film: &Film,
    image: &[Rgb],
    aovs: aov::Aovs,
    stats: &serde_json::Value,
    partial: Option<Partial>,
) -> PyResult<Bound<'py, PyDict>> {
    let (w, h) = (sums.width as usize, sums.height as usize);
    let d = PyDict::new(py);
    d.set_item("image", rgb_array(py, image, w, h)?)?;
    d.set_item("alpha", array(py, aov::alpha(sums), &[h, w])?)?;
    d.set_item("variance", rgb_array(py, &film.variance, w, h)?)?;
    let counts: Vec<u32> = sums.pixels.iter().map(|p| p.count).collect();
    d.set_item("spp_map", PyArray1::from_vec(py, counts).reshape([h, w])?)?;
    // Layers by name, their channels (R, G, B or one) stacked last.
    let mut layers: BTreeMap<String, Vec<Vec<f32>>> = BTreeMap::new();
    for c in aov::layers(sums, film, aovs).map_err(py_err)? {
        let layer = c.name.split_once('.').map_or(c.name.as_str(), |(l, _)| l).to_string();
        layers.entry(layer).or_default().push(c.values);
    }
    let aov_dict = PyDict::new(py);
    for (name, channels) in layers {
        let k = channels.len();
        let mut values = Vec::with_capacity(w * h * k);
        for i in 0..w * h {
            values.extend(channels.iter().map(|c| c[i]));
        }
        let shape: Vec<usize> = if k == 1 { vec![h, w] } else { vec![h, w, k] };
        aov_dict.set_item(name, array(py, values, &shape)?)?;
    }
    d.set_item("aov", aov_dict)?;
    d.set_item("stats", serde_json::to_string(stats).map_err(|e| PyRuntimeError::new_err(e.to_string()))?)?;
    d.set_item("partial", partial.map(|p| PyPartial { inner: p }))?;
    Ok(d)
}

/// The exact sums of a range of a render's samples, as a partial file holds them.
#[pyclass(name = "Partial", module = "embrace", frozen)]
struct PyPartial {
    inner: Partial,
}

#[pymethods]
impl PyPartial {
    /// Writes the partial file (the bytes the command line's `--partial` writes).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.allow_threads(|| self.inner.write(&path)).map_err(py_err)
    }

    /// Image width in pixels.
    #[getter]
    fn width(&self) -> u32 {
        self.inner.header.width
    }

    /// Image height in pixels.
    #[getter]
    fn height(&self) -> u32 {
        self.inner.header.height
    }

    /// The sample ranges held, as [(a, b), …] (indices a ≤ i < b).
    #[getter]
    fn samples(&self) -> Vec<(u32, u32)> {
        self.inner.header.samples.0.clone()
    }

    fn __repr__(&self) -> String {
        let h = &self.inner.header;
        format!("<embrace.Partial {}×{}, samples {}>", h.width, h.height, h.samples.describe())
    }
}

/// `embrace render ARGV…` in memory: the results dict. Ctrl-C stops it at the next block.
#[pyfunction]
fn render<'py>(py: Python<'py>, argv: Vec<String>) -> PyResult<Bound<'py, PyDict>> {
    let args = embrace::api::parse_render(&argv).map_err(py_err)?;
    // A pending signal's exception (KeyboardInterrupt for Ctrl-C), raised once the render stops.
    let raised: Arc<Mutex<Option<PyErr>>> = Arc::default();
    let keep = Arc::clone(&raised);
    let poll = move || {
        Python::with_gil(|py| match py.check_signals() {
            Ok(()) => false,
            Err(e) => {
                if let Ok(mut slot) = keep.lock() {
                    *slot = Some(e);
                }
                true
            }
        })
    };
    let r = py.allow_threads(|| embrace::api::render(&args, poll)).map_err(py_err)?;
    if r.report.signal.is_some() {
        let e = raised.lock().ok().and_then(|mut s| s.take());
        return Err(e.unwrap_or_else(|| PyKeyboardInterrupt::new_err("render stopped")));
    }
    results(py, &r.sums, &r.film, &r.image, r.aovs, &r.report.stats, r.partial)
}

/// `embrace merge PATHS… [--denoise]` in memory: the results dict.
#[pyfunction]
#[pyo3(signature = (paths, denoise = false, quiet = true))]
fn merge<'py>(py: Python<'py>, paths: Vec<PathBuf>, denoise: bool, quiet: bool) -> PyResult<Bound<'py, PyDict>> {
    let m = py.allow_threads(|| embrace::api::merge(paths, denoise, quiet)).map_err(py_err)?;
    let aovs = m.aovs;
    results(py, &m.partial.sums, &m.film, &m.image, aovs, &m.stats, Some(m.partial.clone()))
}

/// A partial file read and checked.
#[pyfunction]
fn load_partial(py: Python<'_>, path: PathBuf) -> PyResult<PyPartial> {
    py.allow_threads(|| embrace::api::read_partial(&path)).map(|inner| PyPartial { inner }).map_err(py_err)
}

/// `embrace compare ARGV…`: results.csv's text; with `write`, its files in --out too.
#[pyfunction]
fn compare(py: Python<'_>, argv: Vec<String>, write: bool) -> PyResult<String> {
    let args = embrace::api::parse_compare(&argv).map_err(py_err)?;
    py.allow_threads(|| embrace::api::compare(&args, write)).map_err(py_err)
}

/// `info --json` of a scene, as JSON text.
#[pyfunction]
fn scene_info(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    let v = py.allow_threads(|| embrace::api::scene_info(&path)).map_err(py_err)?;
    serde_json::to_string(&v).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

fn rows<const K: usize>(u: &PyReadonlyArray2<'_, f32>) -> PyResult<Vec<[f32; K]>> {
    if u.shape()[1] != K {
        return Err(PyValueError::new_err(format!("u: need shape (k, {K}), not {:?}", u.shape())));
    }
    let a = u.as_array();
    Ok(a.rows().into_iter().map(|r| std::array::from_fn(|i| r[i])).collect())
}

fn samples_out<'py>(py: Python<'py>, s: Vec<(glam::Vec3, f32)>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let k = s.len();
    let dirs = array(py, s.iter().flat_map(|(d, _)| d.to_array()).collect(), &[k, 3])?;
    let pdf = array(py, s.iter().map(|(_, p)| *p).collect(), &[k])?;
    Ok((dirs, pdf))
}

/// The Phong sampler's directions and pdfs (local frame, normal +z) for uniforms u (k, 3).
#[pyfunction]
fn phong<'py>(
    py: Python<'py>,
    wo: [f32; 3],
    n: f32,
    rho_d: [f32; 3],
    rho_s: [f32; 3],
    u: PyReadonlyArray2<'py, f32>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let u = rows::<3>(&u)?;
    let s = embrace::api::phong_samples(wo.into(), n, rho_d.into(), rho_s.into(), &u);
    samples_out(py, s)
}

/// The map's importance-sampled directions and pdfs (world frame) for uniforms u (k, 2).
#[pyfunction]
#[pyo3(signature = (path, u, mapping = None, filter = None))]
fn env<'py>(
    py: Python<'py>,
    path: PathBuf,
    u: PyReadonlyArray2<'py, f32>,
    mapping: Option<String>,
    filter: Option<String>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let u = rows::<2>(&u)?;
    let s = py
        .allow_threads(|| {
            let map = embrace::api::load_environment(&path, mapping.as_deref(), filter.as_deref())?;
            Ok::<_, Error>(embrace::api::environment_samples(&map, &u))
        })
        .map_err(py_err)?;
    samples_out(py, s)
}

/// Every channel of every layer of an OpenEXR file, by full name ("R", "albedo.R", …), as
/// float32 arrays (H, W); the header's text attributes under "attributes".
#[pyfunction]
fn read_exr<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    use exr::prelude::*;
    let image = py
        .allow_threads(|| {
            read()
                .no_deep_data()
                .largest_resolution_level()
                .all_channels()
                .all_layers()
                .all_attributes()
                .from_file(&path)
        })
        .map_err(|e| InputError::new_err(format!("{}: cannot read OpenEXR: {e}", path.display())))?;
    let d = PyDict::new(py);
    for layer in &image.layer_data {
        let (w, h) = (layer.size.width(), layer.size.height());
        let prefix = layer.attributes.layer_name.as_ref().map(|n| format!("{n}.")).unwrap_or_default();
        for c in &layer.channel_data.list {
            let values: Vec<f32> = c.sample_data.values_as_f32().collect();
            d.set_item(format!("{prefix}{}", c.name), array(py, values, &[h, w])?)?;
        }
    }
    let attributes = PyDict::new(py);
    let layers = image.layer_data.iter().flat_map(|l| l.attributes.other.iter());
    for (name, value) in image.attributes.other.iter().chain(layers) {
        if let AttributeValue::Text(t) = value {
            attributes.set_item(name.to_string(), t.to_string())?;
        }
    }
    d.set_item("attributes", attributes)?;
    Ok(d)
}

#[pymodule]
fn _embrace(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add_class::<PyPartial>()?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    m.add_function(wrap_pyfunction!(load_partial, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(scene_info, m)?)?;
    m.add_function(wrap_pyfunction!(phong, m)?)?;
    m.add_function(wrap_pyfunction!(env, m)?)?;
    m.add_function(wrap_pyfunction!(read_exr, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
