//! `support_graph._native`: the Python extension module, a thin layer over the support-graph
//! library. It converts NumPy arrays and Python values to the library's types and back, and
//! the library's errors to Python exceptions; every stage of the method is the library's
//! (`support_graph::pipeline::infer_frame`, the one `support-graph infer` runs per frame).
//! The pure-Python part of the package (`support_graph/_convert.py`) adds the networkx and
//! PyTorch Geometric conversions on top.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use numpy::ndarray::Dimension;
use numpy::{
    Element, PyArray, PyArray1, PyArray2, PyArray3, PyArrayDescr, PyArrayDescrMethods,
    PyArrayMethods, PyReadonlyArray, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{
    PyFileNotFoundError, PyIndexError, PyOSError, PyRuntimeError, PyTypeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use support_graph::eval::SupportScore;
use support_graph::eval::compare::{CompareConfig, compare, ground_truth_problems};
use support_graph::frame::classes::ClassList;
use support_graph::frame::support::FrameAnnotation;
use support_graph::frame::{
    CropOffset, DepthMap, FrameError, FrameSource, InstanceMap, Intrinsics, LabelMap,
};
use support_graph::graph::file::{self, GraphError};
use support_graph::learn::{LearnError, ModelKind};
use support_graph::pipeline::{self, PipelineError, RegionChoice};
use support_graph::regions::ClassCondition;
use support_graph::regions::detections::{DetectionError, DetectionFile};
use support_graph::support::{Method, SupportConfig};

// Errors: the library's message, as the exception a Python program expects.

fn io_error(message: String, e: &std::io::Error) -> PyErr {
    if e.kind() == std::io::ErrorKind::NotFound {
        PyFileNotFoundError::new_err(message)
    } else {
        PyOSError::new_err(message)
    }
}

fn frame_error(e: FrameError) -> PyErr {
    match &e {
        FrameError::Io { source, .. } => io_error(e.to_string(), source),
        FrameError::IndexOutOfRange { .. } => PyIndexError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

fn graph_error(e: GraphError) -> PyErr {
    match &e {
        GraphError::Io { source, .. } => io_error(e.to_string(), source),
        _ => PyValueError::new_err(e.to_string()),
    }
}

fn learn_error(e: LearnError) -> PyErr {
    match e {
        LearnError::Frame(f) => frame_error(f),
        LearnError::Model { path, message } if !path.exists() => {
            PyFileNotFoundError::new_err(format!("{}: {message}", path.display()))
        }
        other => PyValueError::new_err(other.to_string()),
    }
}

fn detection_error(e: DetectionError) -> PyErr {
    match &e {
        DetectionError::Io { source, .. } => io_error(e.to_string(), source),
        DetectionError::Format { .. } => PyValueError::new_err(e.to_string()),
    }
}

fn pipeline_error(e: PipelineError) -> PyErr {
    match e {
        PipelineError::Frame(f) => frame_error(f),
        PipelineError::Panicked => PyRuntimeError::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// A Rust value as the Python value of its JSON form (dicts, lists, str, int, float).
fn to_python<'py, T: serde::Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

// The shipped models, compiled in so that a wheel needs no source tree.

const SHIPPED_DIR: &str = "support_graph (shipped models)";

fn shipped_text(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::Support => include_str!("../../assets/support-model.json"),
        ModelKind::Classes => include_str!("../../assets/classes-model.json"),
        ModelKind::Scenes => include_str!("../../assets/scenes-model.json"),
        ModelKind::Priors => include_str!("../../assets/priors-model.json"),
        ModelKind::Colours => include_str!("../../assets/colours-model.json"),
    }
}

fn shipped() -> PyResult<Arc<support_graph::support::Models>> {
    static SHIPPED: OnceLock<Result<Arc<support_graph::support::Models>, String>> = OnceLock::new();
    SHIPPED
        .get_or_init(|| {
            support_graph::support::Models::from_texts(Path::new(SHIPPED_DIR), |kind| {
                Ok(shipped_text(kind).to_owned())
            })
            .map(Arc::new)
            .map_err(|e| e.to_string())
        })
        .clone()
        .map_err(PyRuntimeError::new_err)
}

/// The five learned models of the energy (D_SP, P_C, D_SC, the priors, the colour
/// classifier), as `support_graph.load_models(folder)` reads them.
#[pyclass(module = "support_graph", frozen)]
struct Models {
    inner: Arc<support_graph::support::Models>,
    path: Option<PathBuf>,
}

#[pymethods]
impl Models {
    /// The folder they were read from (None for the shipped models).
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.path.clone()
    }

    fn __repr__(&self) -> String {
        match &self.path {
            Some(p) => format!("Models({:?})", p.display().to_string()),
            None => "Models(shipped)".to_owned(),
        }
    }
}

/// Reads the five `KIND-model.json` files of a folder (as `support-graph train all --out`
/// writes them); `None` gives the shipped models.
#[pyfunction]
#[pyo3(signature = (path=None))]
fn load_models(py: Python<'_>, path: Option<PathBuf>) -> PyResult<Models> {
    match path {
        None => Ok(Models {
            inner: shipped()?,
            path: None,
        }),
        Some(p) => {
            let inner = py
                .detach(|| support_graph::support::Models::load(&p))
                .map_err(learn_error)?;
            Ok(Models {
                inner: Arc::new(inner),
                path: Some(p),
            })
        }
    }
}

fn models_of(
    py: Python<'_>,
    models: Option<&Bound<'_, PyAny>>,
) -> PyResult<Arc<support_graph::support::Models>> {
    match models {
        None => shipped(),
        Some(m) if m.is_none() => shipped(),
        Some(m) => {
            if let Ok(m) = m.cast::<Models>() {
                return Ok(m.get().inner.clone());
            }
            let path: PathBuf = m.extract().map_err(|_| {
                PyTypeError::new_err("models: expected None, a folder path or support_graph.Models")
            })?;
            Ok(load_models(py, Some(path))?.inner)
        }
    }
}

// NumPy arrays in: dtype and shape checked with a message that says what was expected.

fn array<'py, T: Element, D: Dimension>(
    obj: &Bound<'py, PyAny>,
    what: &str,
    expected: &str,
) -> PyResult<PyReadonlyArray<'py, T, D>> {
    let py = obj.py();
    let untyped = obj.cast::<PyUntypedArray>().map_err(|_| {
        let kind = obj
            .get_type()
            .name()
            .map_or_else(|_| "?".to_owned(), |n| n.to_string());
        PyValueError::new_err(format!(
            "{what}: expected a NumPy array, {expected}; got {kind}"
        ))
    })?;
    let describe = |a: &Bound<'py, PyUntypedArray>| {
        let dtype = a
            .dtype()
            .str()
            .map_or_else(|_| "?".to_owned(), |s| s.to_string());
        format!("a {dtype} array of shape {:?}", a.shape())
    };
    let want = PyArrayDescr::of::<T>(py);
    let ndim = D::NDIM.unwrap_or(untyped.ndim());
    if !untyped.dtype().is_equiv_to(&want) || untyped.ndim() != ndim {
        return Err(PyValueError::new_err(format!(
            "{what}: expected {expected}; got {}",
            describe(untyped)
        )));
    }
    let typed = untyped
        .cast::<PyArray<T, D>>()
        .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))?;
    typed
        .try_readonly()
        .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

fn values<T: Element + Copy, D: Dimension>(a: &PyReadonlyArray<'_, T, D>) -> Vec<T> {
    match a.as_slice() {
        Ok(s) => s.to_vec(),
        // Not contiguous (a slice, a transposed view): copied in row-major order.
        Err(_) => a.as_array().iter().copied().collect(),
    }
}

/// The frame's arrays, checked against each other: RGB (H, W, 3) uint8, depth (H, W)
/// float32 metres, labels and instances (H, W) uint16.
struct Arrays {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
    depth: Vec<f32>,
    labels: Option<Vec<u16>>,
    instances: Option<Vec<u16>>,
}

fn optional<'a, 'py>(obj: Option<&'a Bound<'py, PyAny>>) -> Option<&'a Bound<'py, PyAny>> {
    obj.filter(|o| !o.is_none())
}

fn arrays(
    rgb: &Bound<'_, PyAny>,
    depth: &Bound<'_, PyAny>,
    labels: Option<&Bound<'_, PyAny>>,
    instances: Option<&Bound<'_, PyAny>>,
) -> PyResult<Arrays> {
    let rgb = array::<u8, numpy::Ix3>(rgb, "rgb", "uint8 of shape (H, W, 3)")?;
    let shape = rgb.shape();
    let (h, w) = (shape[0], shape[1]);
    if shape[2] != 3 || h == 0 || w == 0 {
        return Err(PyValueError::new_err(format!(
            "rgb: expected uint8 of shape (H, W, 3); got shape {shape:?}"
        )));
    }
    let size = |what: &str, a: &[usize]| {
        if a == [h, w] {
            Ok(())
        } else {
            Err(PyValueError::new_err(format!(
                "{what}: shape {a:?} differs from the RGB image's ({h}, {w})"
            )))
        }
    };
    let depth = array::<f32, numpy::Ix2>(
        depth,
        "depth",
        "float32 metres of shape (H, W), NaN where missing (millimetres: depth.astype(numpy.float32) / 1000)",
    )?;
    size("depth", depth.shape())?;
    let mut maps = [None, None];
    for (k, (what, obj)) in [("labels", labels), ("instances", instances)]
        .into_iter()
        .enumerate()
    {
        if let Some(obj) = optional(obj) {
            let a = array::<u16, numpy::Ix2>(obj, what, "uint16 of shape (H, W), 0 = none")?;
            size(what, a.shape())?;
            maps[k] = Some(values(&a));
        }
    }
    let [labels, instances] = maps;
    let too_big = |_| PyValueError::new_err(format!("rgb: an image of {w}x{h} is too large"));
    Ok(Arrays {
        width: u32::try_from(w).map_err(too_big)?,
        height: u32::try_from(h).map_err(too_big)?,
        rgb: values(&rgb),
        depth: values(&depth),
        labels,
        instances,
    })
}

fn intrinsics_of(obj: &Bound<'_, PyAny>) -> PyResult<Intrinsics> {
    let bad = || {
        PyValueError::new_err(
            "intrinsics: expected (fx, fy, cx, cy), a dict with fx, fy, cx and cy, or a 3x3 camera matrix",
        )
    };
    if let Ok(d) = obj.cast::<PyDict>() {
        let get = |k: &str| -> PyResult<f64> {
            d.get_item(k)?
                .ok_or_else(|| PyValueError::new_err(format!("intrinsics: no {k:?}")))?
                .extract()
        };
        return Ok(Intrinsics {
            fx: get("fx")?,
            fy: get("fy")?,
            cx: get("cx")?,
            cy: get("cy")?,
        });
    }
    if let Ok(m) = obj.extract::<Vec<Vec<f64>>>() {
        if m.len() == 3 && m.iter().all(|r| r.len() == 3) {
            return Ok(Intrinsics {
                fx: m[0][0],
                fy: m[1][1],
                cx: m[0][2],
                cy: m[1][2],
            });
        }
        return Err(bad());
    }
    match obj.extract::<Vec<f64>>() {
        Ok(v) if v.len() == 4 => Ok(Intrinsics {
            fx: v[0],
            fy: v[1],
            cx: v[2],
            cy: v[3],
        }),
        _ => Err(bad()),
    }
}

fn method_of(name: &str) -> PyResult<Method> {
    match name {
        "full" => Ok(Method::Full),
        "structure" => Ok(Method::Structure),
        "nearest" => Ok(Method::Nearest),
        _ => Err(PyValueError::new_err(format!(
            "method: {name:?}; expected \"full\", \"structure\" or \"nearest\""
        ))),
    }
}

fn classes_of(name: &str) -> PyResult<ClassCondition> {
    match name {
        "inferred" => Ok(ClassCondition::Inferred),
        "given" => Ok(ClassCondition::Given),
        _ => Err(PyValueError::new_err(format!(
            "classes: {name:?}; expected \"inferred\" or \"given\""
        ))),
    }
}

/// The regions argument: None (labels where the frame has them, else automatic), "labels",
/// "automatic", "detections" (the simulated detector, from the labels) or a detection file.
fn regions_of(obj: Option<&Bound<'_, PyAny>>, source: &FrameSource) -> PyResult<RegionChoice> {
    let Some(obj) = optional(obj) else {
        return Ok(RegionChoice::LabelsOrAutomatic);
    };
    if let Ok(name) = obj.extract::<String>() {
        match name.as_str() {
            "labels" => return Ok(RegionChoice::Labels),
            "automatic" => return Ok(RegionChoice::automatic()),
            "detections" => return Ok(RegionChoice::simulated()),
            _ => {}
        }
    }
    let path: PathBuf = obj.extract().map_err(|_| {
        PyTypeError::new_err(
            "regions: expected \"labels\", \"automatic\", \"detections\" or a detection file's path",
        )
    })?;
    let file = DetectionFile::read(&path, None).map_err(detection_error)?;
    let dets = file
        .for_frame(&path, &source.name, source.index)
        .map_err(detection_error)?;
    Ok(RegionChoice::detections(dets.clone()))
}

#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    index: usize,
    frame: support_graph::frame::Frame,
    annotation: Option<FrameAnnotation>,
    classes: &str,
    regions: Option<&Bound<'_, PyAny>>,
    models: Option<&Bound<'_, PyAny>>,
    method: &str,
    exact: bool,
) -> PyResult<SceneGraph> {
    let classes = classes_of(classes)?;
    let method = method_of(method)?;
    let regions = regions_of(regions, &frame.source)?;
    if let RegionChoice::Detections { detections: d, .. } = &regions {
        d.check_size(Path::new(&frame.source.name), frame.width(), frame.height())
            .map_err(detection_error)?;
    }
    let models = models_of(py, models)?;
    let cfg = SupportConfig {
        exact,
        ..SupportConfig::default()
    };
    let run = py
        .detach(move || {
            pipeline::infer_frame(
                index,
                frame,
                annotation.as_ref(),
                &models,
                &cfg,
                pipeline::FrameOptions {
                    method,
                    classes,
                    regions,
                    truth_graph: false,
                },
            )
        })
        .map_err(pipeline_error)?;
    Ok(SceneGraph {
        inner: run.graph,
        flags: run.inference.flags,
    })
}

/// Runs the method on a frame given as NumPy arrays and returns its scene graph.
#[pyfunction]
#[pyo3(signature = (rgb, depth, intrinsics, labels=None, instances=None, *, classes="inferred", regions=None, models=None, method="full", exact=false, name="frame"))]
#[allow(clippy::too_many_arguments)]
fn infer(
    py: Python<'_>,
    rgb: &Bound<'_, PyAny>,
    depth: &Bound<'_, PyAny>,
    intrinsics: &Bound<'_, PyAny>,
    labels: Option<&Bound<'_, PyAny>>,
    instances: Option<&Bound<'_, PyAny>>,
    classes: &str,
    regions: Option<&Bound<'_, PyAny>>,
    models: Option<&Bound<'_, PyAny>>,
    method: &str,
    exact: bool,
    name: &str,
) -> PyResult<SceneGraph> {
    let a = arrays(rgb, depth, labels, instances)?;
    let intrinsics = intrinsics_of(intrinsics)?;
    let source = FrameSource {
        dataset: "arrays".to_owned(),
        index: 0,
        name: name.to_owned(),
    };
    let frame = support_graph::frame::Frame::from_buffers(
        a.width,
        a.height,
        a.rgb,
        a.depth,
        a.labels,
        a.instances,
        intrinsics,
        source,
    )
    .map_err(frame_error)?;
    run(py, 0, frame, None, classes, regions, models, method, exact)
}

// Datasets and their frames.

/// A dataset opened by `support_graph.open`: `len()`, indexing (negative too) and iteration
/// give its frames.
#[pyclass(module = "support_graph", frozen, sequence)]
struct Dataset {
    inner: Box<dyn support_graph::frame::Dataset>,
}

/// Opens a dataset as the command line takes it: a NYUv2 labeled `.mat`, the NYUv2 sample
/// folder, a folder of frame folders or one frame folder, `builtin`, or `synth:SEED:COUNT`.
#[pyfunction]
#[pyo3(signature = (path, support=None))]
fn open(py: Python<'_>, path: PathBuf, support: Option<PathBuf>) -> PyResult<Dataset> {
    let inner = py
        .detach(|| support_graph::open_dataset_with_support(&path, support.as_deref()))
        .map_err(frame_error)?;
    Ok(Dataset { inner })
}

#[pymethods]
impl Dataset {
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __getitem__(&self, py: Python<'_>, index: isize) -> PyResult<Frame> {
        let n = self.inner.len();
        let k = if index < 0 { index + n as isize } else { index };
        if k < 0 || k as usize >= n {
            return Err(PyIndexError::new_err(format!(
                "frame index {index} is out of range (the dataset has {n} frames)"
            )));
        }
        let k = k as usize;
        let inner = &self.inner;
        let (frame, annotation) = py.detach(|| inner.load_annotated(k)).map_err(frame_error)?;
        Frame::of(py, k, frame, annotation)
    }

    fn __iter__(slf: Bound<'_, Self>) -> DatasetIter {
        DatasetIter {
            dataset: slf.unbind(),
            next: std::sync::atomic::AtomicUsize::new(0),
        }
    }

    /// The frames' names, in order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner.frames().iter().map(|f| f.name.clone()).collect()
    }

    fn __repr__(&self) -> String {
        format!("<support_graph.Dataset {}>", self.inner.describe())
    }
}

/// The frames of a dataset, one after another, each loaded when it is reached.
#[pyclass(module = "support_graph", frozen)]
struct DatasetIter {
    dataset: Py<Dataset>,
    next: std::sync::atomic::AtomicUsize,
}

#[pymethods]
impl DatasetIter {
    fn __iter__(slf: Bound<'_, Self>) -> Bound<'_, Self> {
        slf
    }

    fn __next__(&self, py: Python<'_>) -> PyResult<Option<Frame>> {
        let k = self.next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dataset = self.dataset.get();
        if k >= dataset.inner.len() {
            return Ok(None);
        }
        dataset.__getitem__(py, k as isize).map(Some)
    }
}

/// One RGB-D frame of a dataset: its arrays (the loaded frame's own memory, no copy), camera,
/// scene type and source.
#[pyclass(module = "support_graph", frozen)]
struct Frame {
    index: usize,
    rgb: Py<PyArray3<u8>>,
    depth: Py<PyArray2<f32>>,
    labels: Option<Py<PyArray2<u16>>>,
    instances: Option<Py<PyArray2<u16>>>,
    instances_derived: bool,
    intrinsics: Intrinsics,
    crop: CropOffset,
    scene_type: Option<usize>,
    source: FrameSource,
    annotation: Option<FrameAnnotation>,
}

fn map_array(py: Python<'_>, m: LabelMap) -> PyResult<Py<PyArray2<u16>>> {
    let (h, w) = (m.height as usize, m.width as usize);
    Ok(PyArray1::from_vec(py, m.values).reshape([h, w])?.unbind())
}

impl Frame {
    fn of(
        py: Python<'_>,
        index: usize,
        f: support_graph::frame::Frame,
        annotation: Option<FrameAnnotation>,
    ) -> PyResult<Self> {
        let (w, h) = (f.width() as usize, f.height() as usize);
        let rgb = PyArray1::from_vec(py, f.rgb.into_raw())
            .reshape([h, w, 3])?
            .unbind();
        let depth = PyArray1::from_vec(py, f.depth.metres)
            .reshape([f.depth.height as usize, f.depth.width as usize])?
            .unbind();
        let labels = f.labels.map(|m| map_array(py, m)).transpose()?;
        let instances_derived = f.instances.as_ref().is_some_and(|i| i.derived);
        let instances = f.instances.map(|i| map_array(py, i.map)).transpose()?;
        Ok(Self {
            index,
            rgb,
            depth,
            labels,
            instances,
            instances_derived,
            intrinsics: f.intrinsics,
            crop: f.crop,
            scene_type: f.scene_type,
            source: f.source,
            annotation,
        })
    }

    /// The library's frame from the arrays as they are now.
    fn frame(&self, py: Python<'_>) -> PyResult<support_graph::frame::Frame> {
        let a = arrays(
            self.rgb.bind(py).as_any(),
            self.depth.bind(py).as_any(),
            self.labels.as_ref().map(|l| l.bind(py).as_any()),
            self.instances.as_ref().map(|l| l.bind(py).as_any()),
        )?;
        let map = |values| LabelMap {
            width: a.width,
            height: a.height,
            values,
        };
        let frame = support_graph::frame::Frame {
            rgb: image::RgbImage::from_raw(a.width, a.height, a.rgb)
                .ok_or_else(|| PyValueError::new_err("rgb: buffer and size differ"))?,
            depth: DepthMap {
                width: a.width,
                height: a.height,
                metres: a.depth,
            },
            labels: a.labels.map(map),
            instances: a.instances.map(|values| InstanceMap {
                map: map(values),
                derived: self.instances_derived,
            }),
            intrinsics: self.intrinsics,
            crop: self.crop,
            scene_type: self.scene_type,
            source: self.source.clone(),
        };
        frame
            .validate(Path::new(&self.source.name))
            .map_err(frame_error)?;
        Ok(frame)
    }
}

#[pymethods]
impl Frame {
    /// RGB, uint8 of shape (H, W, 3).
    #[getter]
    fn rgb(&self, py: Python<'_>) -> Py<PyArray3<u8>> {
        self.rgb.clone_ref(py)
    }

    /// Depth in metres, float32 of shape (H, W), NaN where the sensor gave none.
    #[getter]
    fn depth(&self, py: Python<'_>) -> Py<PyArray2<f32>> {
        self.depth.clone_ref(py)
    }

    /// Working class id per pixel, uint16 of shape (H, W), 0 = unlabeled
    /// (`support_graph.CLASSES[id]` names it), or None.
    #[getter]
    fn labels(&self, py: Python<'_>) -> Option<Py<PyArray2<u16>>> {
        self.labels.as_ref().map(|a| a.clone_ref(py))
    }

    /// Instance id per pixel, uint16 of shape (H, W), 0 = none, or None.
    #[getter]
    fn instances(&self, py: Python<'_>) -> Option<Py<PyArray2<u16>>> {
        self.instances.as_ref().map(|a| a.clone_ref(py))
    }

    /// Whether the instances were derived from the labels (connected components) rather
    /// than annotated.
    #[getter]
    fn instances_derived(&self) -> bool {
        self.instances_derived
    }

    /// The camera: {"fx", "fy", "cx", "cy"} in pixels, for this (possibly cropped) image.
    #[getter]
    fn intrinsics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.intrinsics)
    }

    /// The annotated scene type's name, or None.
    #[getter]
    fn scene_type(&self) -> Option<String> {
        self.scene_type
            .and_then(|k| ClassList::builtin().scene_types.get(k).cloned())
    }

    /// The frame's name (such as `nyu-0001` or a folder's name).
    #[getter]
    fn name(&self) -> String {
        self.source.name.clone()
    }

    /// The frame's position in its dataset.
    #[getter]
    fn index(&self) -> usize {
        self.index
    }

    /// Whether the frame came with a support annotation (the ground truth of `truth()`).
    #[getter]
    fn annotated(&self) -> bool {
        self.annotation.is_some()
    }

    /// Runs the method on this frame, as `support-graph infer DATASET --frames INDEX --out`
    /// does: the same graph, byte for byte in `to_json()`.
    #[pyo3(signature = (*, classes="inferred", regions=None, models=None, method="full", exact=false))]
    fn infer(
        &self,
        py: Python<'_>,
        classes: &str,
        regions: Option<&Bound<'_, PyAny>>,
        models: Option<&Bound<'_, PyAny>>,
        method: &str,
        exact: bool,
    ) -> PyResult<SceneGraph> {
        let frame = self.frame(py)?;
        run(
            py,
            self.index,
            frame,
            self.annotation.clone(),
            classes,
            regions,
            models,
            method,
            exact,
        )
    }

    /// The ground-truth scene graph of the frame's annotation (as `infer --truth-out`
    /// writes it), or None for a frame without one.
    fn truth(&self, py: Python<'_>) -> PyResult<Option<SceneGraph>> {
        let Some(annotation) = self.annotation.clone() else {
            return Ok(None);
        };
        let frame = self.frame(py)?;
        let index = self.index;
        let graph = py.detach(move || {
            let f = pipeline::PreparedFrame::prepare(index, frame, Some(&annotation));
            pipeline::truth_graph(&f, &support_graph::graph::GraphConfig::default())
        });
        Ok(Some(SceneGraph {
            inner: graph,
            flags: Vec::new(),
        }))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "<support_graph.Frame {} ({}), {:?}>",
            self.index,
            self.source.name,
            self.rgb.bind(py).shape()
        )
    }
}

// Scene graphs.

/// A scene graph in the project's graph format (`*.graph.json`): the root (the scene type),
/// floor, walls, ceiling, hidden supports and objects, support edges with their type, and
/// relative positions.
#[pyclass(module = "support_graph", frozen, eq)]
struct SceneGraph {
    inner: support_graph::graph::SceneGraph,
    flags: Vec<String>,
}

impl PartialEq for SceneGraph {
    fn eq(&self, other: &Self) -> bool {
        self.inner == other.inner
    }
}

fn graph_of(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<support_graph::graph::SceneGraph> {
    obj.cast::<SceneGraph>()
        .map(|g| g.get().inner.clone())
        .map_err(|_| PyTypeError::new_err(format!("{what}: expected a support_graph.SceneGraph")))
}

#[pymethods]
impl SceneGraph {
    /// The frame it describes: {"dataset", "index", "name"}.
    #[getter]
    fn frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.frame)
    }

    /// The scene type (the root vertex's class).
    #[getter]
    fn scene_type(&self) -> String {
        self.inner.scene_type.clone()
    }

    /// The vertices as dicts (id, kind, class, and where known colour, region, instance,
    /// bbox, z_range, box_min, box_max, neighbours), numbered by position.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.vertices)
    }

    /// The support edges as dicts: supporter, supported, type ("below" or "behind"),
    /// structural (only where true).
    #[getter]
    fn supports<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.supports)
    }

    /// Further ground-truth supporters (NYUv2 objects with several), as `supports`.
    #[getter]
    fn other_supports<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.other_supports)
    }

    /// The relative positions as dicts: subject, relation, object.
    #[getter]
    fn relations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.relations)
    }

    /// Who or what made the graph, with which models and settings.
    #[getter]
    fn provenance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner.provenance)
    }

    /// Why the inference is doubtful, where it is (no usable depth, solver trouble, an
    /// oracle's input); empty for a graph read from a file.
    #[getter]
    fn flags(&self) -> Vec<String> {
        self.flags.clone()
    }

    /// The adjacency matrix's row and column labels: the vertices' classes, the root first.
    #[getter]
    fn labels(&self) -> Vec<String> {
        self.inner.labels()
    }

    /// The adjacency matrix as the paper's tables draw it, uint8 of shape (N, N): rows
    /// supported, columns supporting (1 below, 2 behind).
    #[getter]
    fn adjacency<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let m = self.inner.adjacency();
        let n = m.len();
        PyArray1::from_vec(py, m.into_iter().flatten().collect()).reshape([n, n])
    }

    fn __len__(&self) -> usize {
        self.inner.vertices.len()
    }

    /// A networkx `DiGraph`: the vertices with their attributes, an edge supporter ->
    /// supported per support (`support` "below" or "behind", `structural`), and each
    /// relative position subject -> object in the edge's `relations` list (pure Python,
    /// `support_graph._convert`).
    fn to_networkx<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        slf.py()
            .import("support_graph._convert")?
            .call_method1("to_networkx", (slf,))
    }

    /// PyTorch Geometric arrays (`edge_index`, `edge_type`, `x`, `node_class`, ...): a
    /// `torch_geometric.data.Data` where that package is installed (or `data=True`), else a
    /// dict of NumPy arrays (or `data=False`).
    #[pyo3(signature = (data=None))]
    fn to_pyg<'py>(slf: &Bound<'py, Self>, data: Option<bool>) -> PyResult<Bound<'py, PyAny>> {
        slf.py()
            .import("support_graph._convert")?
            .call_method1("to_pyg", (slf, data))
    }

    /// The graph file's text, exactly as `support-graph infer --out` writes it.
    fn to_json(&self) -> String {
        file::to_json(&self.inner)
    }

    /// A graph from a graph file's text, checked as a file is.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        let inner = file::parse(text, Path::new("<json>")).map_err(graph_error)?;
        Ok(Self {
            inner,
            flags: Vec::new(),
        })
    }

    /// Reads a `*.graph.json` file.
    #[staticmethod]
    fn read(path: PathBuf) -> PyResult<Self> {
        let inner = file::load(&path).map_err(graph_error)?;
        Ok(Self {
            inner,
            flags: Vec::new(),
        })
    }

    /// Writes the graph file atomically.
    fn write(&self, path: PathBuf) -> PyResult<()> {
        file::save(&self.inner, &path).map_err(graph_error)
    }

    fn __repr__(&self) -> String {
        format!(
            "<support_graph.SceneGraph {} ({}): {} vertices, {} supports, {} relations>",
            self.inner.frame.name,
            self.inner.scene_type,
            self.inner.vertices.len(),
            self.inner.supports.len(),
            self.inner.relations.len()
        )
    }
}

/// Compares predicted graphs with ground-truth graphs as `support-graph eval` does.
#[pyfunction]
#[pyo3(signature = (pred, gt, *, iou=0.5, either_wall=false, lonely_hidden=false))]
fn eval<'py>(
    py: Python<'py>,
    pred: &Bound<'py, PyAny>,
    gt: &Bound<'py, PyAny>,
    iou: f64,
    either_wall: bool,
    lonely_hidden: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if !(iou > 0.0 && iou <= 1.0) {
        return Err(PyValueError::new_err(format!(
            "iou {iou}: the box IoU threshold must be in (0, 1]"
        )));
    }
    let cfg = CompareConfig {
        iou_threshold: iou,
        either_wall,
        lonely_hidden,
    };
    let single = pred.cast::<SceneGraph>().is_ok();
    let (preds, gts) = if single {
        (vec![graph_of(pred, "pred")?], vec![graph_of(gt, "gt")?])
    } else {
        let list = |obj: &Bound<'py, PyAny>, what: &str| -> PyResult<Vec<_>> {
            obj.try_iter()
                .map_err(|_| {
                    PyTypeError::new_err(format!(
                        "{what}: expected a SceneGraph or a sequence of them"
                    ))
                })?
                .map(|g| graph_of(&g?, what))
                .collect()
        };
        (list(pred, "pred")?, list(gt, "gt")?)
    };
    if preds.len() != gts.len() {
        return Err(PyValueError::new_err(format!(
            "pred has {} graphs and gt {}: they are compared pairwise",
            preds.len(),
            gts.len()
        )));
    }
    for (k, g) in gts.iter().enumerate() {
        let problems = ground_truth_problems(g);
        if !problems.is_empty() {
            return Err(PyValueError::new_err(format!(
                "gt[{k}] ({}) is not usable ground truth: {}",
                g.frame.name,
                problems.join("; ")
            )));
        }
    }
    let comparisons = py.detach(|| {
        preds
            .iter()
            .zip(&gts)
            .map(|(p, g)| compare(p, g, &cfg))
            .collect::<Vec<_>>()
    });
    let report = |score: SupportScore, frame: Bound<'py, PyAny>| -> PyResult<Bound<'py, PyAny>> {
        let d = frame.cast_into::<PyDict>()?;
        d.set_item("support_accuracy", score.accuracy())?;
        d.set_item("support_accuracy_with_type", score.accuracy_with_type())?;
        Ok(d.into_any())
    };
    if single {
        let c = &comparisons[0];
        return report(c.support, to_python(py, c)?);
    }
    let mut total = SupportScore::default();
    let frames = PyList::empty(py);
    for c in &comparisons {
        total.add(c.support);
        frames.append(report(c.support, to_python(py, c)?)?)?;
    }
    let out = report(
        total,
        to_python(py, &serde_json::json!({ "support": total }))?,
    )?;
    out.set_item("frames", frames)?;
    Ok(out)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let classes = ClassList::builtin();
    let names: Vec<String> = std::iter::once("unlabeled".to_owned())
        .chain(classes.working.iter().map(|c| c.name.clone()))
        .collect();
    m.add("CLASSES", names)?;
    m.add("SCENE_TYPES", classes.scene_types.clone())?;
    m.add("COLOURS", classes.colours.clone())?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Dataset>()?;
    m.add_class::<Frame>()?;
    m.add_class::<SceneGraph>()?;
    m.add_class::<Models>()?;
    m.add_function(wrap_pyfunction!(open, m)?)?;
    m.add_function(wrap_pyfunction!(infer, m)?)?;
    m.add_function(wrap_pyfunction!(eval, m)?)?;
    m.add_function(wrap_pyfunction!(load_models, m)?)?;
    Ok(())
}
