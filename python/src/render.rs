//! `Scene.render`, `Scene.render_frames` and `raypack.Render`: frames traced by the library's
//! `Prepared` (as `raypack render` traces a batch) with the GIL released, on a thread of their
//! own so that the waiting thread can take Ctrl-C, and handed to numpy.

use std::path::PathBuf;
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

use numpy::prelude::*;
use numpy::{PyArrayDyn, PyReadonlyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use raypack::batch::FrameSpec;
use raypack::film::{self, Format, Framebuffer};
use raypack::render::{
    self as library, Accel, Aov, AovSet, Aovs, Backend, Prepared, Progress, RenderOptions, Rendered,
};
use raypack::scene::{Animation, RenderOverrides};

use crate::arrays::owned;

/// How often a thread waiting for a render looks for Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// The rendering arguments of `Scene.render` and `Scene.render_frames`, as Python gave them.
pub struct OptionArgs<'a, 'py> {
    pub spp: Option<u32>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub depth: Option<u32>,
    pub aovs: Option<&'a Bound<'py, PyAny>>,
    pub threads: usize,
    pub backend: &'a str,
    pub accel: &'a str,
}

/// How to render every frame, checked.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    overrides: RenderOverrides,
    backend: Backend,
    accel: Accel,
    threads: usize,
    aovs: AovSet,
}

impl OptionArgs<'_, '_> {
    /// The options, checked against the limits `raypack render`'s flags obey, or a
    /// `ValueError` that says which argument is wrong.
    pub fn validated(&self, animation: &Animation) -> PyResult<Options> {
        let overrides = RenderOverrides {
            width: self.width,
            height: self.height,
            recursion_depth: self.depth,
            samples: self.spp,
        };
        overrides
            .validate(animation.scene())
            .map_err(PyValueError::new_err)?;
        let backend = named("backend", self.backend, &Backend::ALL, Backend::name)?;
        let accel = named("accel", self.accel, &Accel::ALL, Accel::name)?;
        if self.threads > library::MAX_THREADS {
            return Err(PyValueError::new_err(format!(
                "threads must be from 0 (one per core) to {}, got {}",
                library::MAX_THREADS,
                self.threads
            )));
        }
        Ok(Options {
            overrides,
            backend,
            accel,
            threads: self.threads,
            aovs: self.aovs.map(aov_set).transpose()?.unwrap_or_default(),
        })
    }
}

/// The one of `all` called `value`, or a `ValueError` about `argument` that lists them.
fn named<T: Copy>(
    argument: &str,
    value: &str,
    all: &[T],
    name: fn(T) -> &'static str,
) -> PyResult<T> {
    all.iter()
        .copied()
        .find(|&item| name(item) == value)
        .ok_or_else(|| {
            let names: Vec<_> = all.iter().map(|&item| name(item)).collect();
            one_of(argument, value, &names)
        })
}

fn one_of(argument: &str, value: &str, names: &[&str]) -> PyErr {
    PyValueError::new_err(format!(
        "{argument} must be one of {}, got {value:?}",
        names.join(", ")
    ))
}

/// `aovs`: an iterable of AOV names, or one string of them separated by commas.
fn aov_set(aovs: &Bound<'_, PyAny>) -> PyResult<AovSet> {
    let names: Vec<String> = match aovs.cast::<PyString>() {
        Ok(text) => text
            .extract::<String>()?
            .split(',')
            .map(|name| name.trim().to_owned())
            .collect(),
        Err(_) => aovs
            .try_iter()?
            .map(|name| name?.extract::<String>())
            .collect::<PyResult<_>>()?,
    };
    names
        .iter()
        .map(|name| named("each of aovs", name, &Aov::ALL, Aov::name))
        .collect()
}

/// Frame `frame` of `animation`, rendered as `options` say.
pub fn render_frame(
    py: Python<'_>,
    animation: &Animation,
    name: &str,
    options: &Options,
    frame: u32,
) -> PyResult<Render> {
    let mut prepared = Prepared::new(animation, options.overrides, options.accel, options.backend);
    trace(py, &mut prepared, name, options, frame)
}

/// Brings `prepared` to `frame` and traces it, on a thread of its own while this one waits
/// with the GIL released and looks for Ctrl-C.
fn trace(
    py: Python<'_>,
    prepared: &mut Prepared<'_>,
    name: &str,
    options: &Options,
    frame: u32,
) -> PyResult<Render> {
    let render_options = RenderOptions {
        frame,
        aovs: options.aovs,
        ..RenderOptions::new(options.backend, options.accel)
    };
    let traced = interruptible(py, |progress| {
        let mut work = || {
            let times = prepared.update(frame)?;
            let rendered = prepared.render(&times, &render_options, progress)?;
            Ok((rendered, rayon::current_num_threads()))
        };
        match options.threads {
            // Rayon's global pool: the same for every render of the process.
            0 => work(),
            threads => library::with_threads(threads, work)?,
        }
    })?;
    let (rendered, threads) = traced.map_err(|error| crate::to_python(py, error))?;
    let mut stats = rendered
        .stats
        .figures(prepared.render_settings(), options.backend, threads);
    stats.insert("scene".to_owned(), name.into());
    stats.insert("frame".to_owned(), frame.into());
    let metadata = film::Metadata {
        scene: name.to_owned(),
        frame,
        samples: rendered.stats.samples,
        render_time: None,
    };
    Render::new(py, rendered, metadata, &stats)
}

/// Runs `work` on a thread of its own, whose renders count into the progress it is passed,
/// and waits for it with the GIL released, looking for signals every [`SIGNAL_POLL`]: on
/// Ctrl-C the progress is cancelled (tracing stops at its next row), the thread joined, and
/// KeyboardInterrupt raised.
fn interruptible<T: Send>(py: Python<'_>, work: impl FnOnce(&Progress) -> T + Send) -> PyResult<T> {
    let progress = &Progress::new();
    std::thread::scope(|scope| {
        let (sender, receiver) = mpsc::channel();
        let worker = scope.spawn(move || {
            // Nothing waits any more if the sending fails.
            let _ = sender.send(work(progress));
        });
        // What runs without the GIL must be `Send`, so it can borrow only `Sync` values: a
        // receiver is not, a mutex around it is.
        let receiver = Mutex::new(receiver);
        let outcome = loop {
            let received = py.detach(|| match receiver.lock() {
                Ok(receiver) => receiver.recv_timeout(SIGNAL_POLL),
                Err(_) => Err(mpsc::RecvTimeoutError::Disconnected),
            });
            match received {
                Ok(value) => break Ok(Some(value)),
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(interrupt) = py.check_signals() {
                        progress.cancel();
                        break Err(interrupt);
                    }
                }
                // The worker panicked: its join below says why.
                Err(mpsc::RecvTimeoutError::Disconnected) => break Ok(None),
            }
        };
        let joined = py.detach(|| worker.join());
        if let Err(panic) = joined {
            std::panic::resume_unwind(panic);
        }
        outcome.map(|value| value.expect("a worker that did not panic sent its result"))
    })
}

/// A rendered frame, as numpy arrays that own the library's buffers.
#[pyclass(module = "raypack", frozen)]
pub struct Render {
    /// (H, W, 3) uint8: the image, the bytes of its PNG (each channel clamped to 0..255 and
    /// rounded half to even).
    #[pyo3(get)]
    rgb: Py<PyArrayDyn<u8>>,
    /// (H, W, 3) float32: the unclamped colours, from 0 to 255 where the image is not
    /// saturated.
    #[pyo3(get)]
    framebuffer: Py<PyArrayDyn<f32>>,
    /// (H, W) float32, when asked for: camera-space depth of the hit, +inf on the background.
    #[pyo3(get)]
    depth: Option<Py<PyArrayDyn<f32>>>,
    /// (H, W, 3) float32, when asked for: the world-space unit normal, 0 on the background.
    #[pyo3(get)]
    normal: Option<Py<PyArrayDyn<f32>>>,
    /// (H, W) uint32, when asked for: 0 on the background, k + 1 for sphere k in scene order.
    #[pyo3(get)]
    id: Option<Py<PyArrayDyn<u32>>>,
    /// (H, W, 3) float32, when asked for: the sphere's colour / 255, 0 on the background.
    #[pyo3(get)]
    albedo: Option<Py<PyArrayDyn<f32>>>,
    /// The figures of the render, by the names of `raypack render --stats json`.
    #[pyo3(get)]
    stats: Py<PyDict>,
    /// The frame number.
    #[pyo3(get)]
    frame: u32,
    width: u32,
    height: u32,
    /// What `save` records in the image, as `raypack render` does.
    metadata: film::Metadata,
}

impl Render {
    fn new(
        py: Python<'_>,
        rendered: Rendered,
        metadata: film::Metadata,
        stats: &serde_json::Map<String, serde_json::Value>,
    ) -> PyResult<Render> {
        let Rendered {
            framebuffer, aovs, ..
        } = rendered;
        let (width, height) = (framebuffer.width(), framebuffer.height());
        let (w, h) = (width as usize, height as usize);
        let rgb = owned(py, framebuffer.to_rgb8().into_raw(), &[h, w, 3])?;
        let vectors =
            |plane: Vec<glam::Vec3>| owned(py, bytemuck::allocation::cast_vec(plane), &[h, w, 3]);
        let asked = |aov: Aov| aovs.set.contains(aov);
        let Aovs {
            depth,
            normal,
            id,
            albedo,
            ..
        } = aovs;
        Ok(Render {
            rgb,
            framebuffer: vectors(framebuffer.into_pixels())?,
            depth: asked(Aov::Depth)
                .then(|| owned(py, depth, &[h, w]))
                .transpose()?,
            normal: asked(Aov::Normal).then(|| vectors(normal)).transpose()?,
            id: asked(Aov::Id).then(|| owned(py, id, &[h, w])).transpose()?,
            albedo: asked(Aov::Albedo).then(|| vectors(albedo)).transpose()?,
            stats: python_dict(py, stats)?,
            frame: metadata.frame,
            width,
            height,
            metadata,
        })
    }

    /// The framebuffer and the AOVs as the library holds them, from the arrays (as they are
    /// now, should Python have changed them).
    fn library_buffers(&self, py: Python<'_>) -> PyResult<(Framebuffer, Aovs)> {
        let vectors = |array: &Py<PyArrayDyn<f32>>| -> PyResult<Vec<glam::Vec3>> {
            let values = borrowed(py, array)?;
            Ok(values
                .as_slice()?
                .chunks_exact(3)
                .map(glam::Vec3::from_slice)
                .collect())
        };
        let framebuffer =
            Framebuffer::from_pixels(self.width, self.height, vectors(&self.framebuffer)?)
                .ok_or_else(|| PyValueError::new_err("the framebuffer's shape has changed"))?;
        let mut aovs = Aovs::default();
        if let Some(depth) = &self.depth {
            aovs.depth = borrowed(py, depth)?.as_slice()?.to_vec();
            aovs.set = aovs.set.with(Aov::Depth);
        }
        if let Some(normal) = &self.normal {
            aovs.normal = vectors(normal)?;
            aovs.set = aovs.set.with(Aov::Normal);
        }
        if let Some(id) = &self.id {
            aovs.id = borrowed(py, id)?.as_slice()?.to_vec();
            aovs.set = aovs.set.with(Aov::Id);
        }
        if let Some(albedo) = &self.albedo {
            aovs.albedo = vectors(albedo)?;
            aovs.set = aovs.set.with(Aov::Albedo);
        }
        Ok((framebuffer, aovs))
    }
}

/// `array` borrowed for reading.
fn borrowed<'py, T: numpy::Element>(
    py: Python<'py>,
    array: &Py<PyArrayDyn<T>>,
) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    Ok(array.bind(py).try_readonly()?)
}

#[pymethods]
impl Render {
    /// Writes the render to `path` as `raypack render -o` writes it, in the format of its
    /// extension: .png or .ppm (the 8-bit image), or .exr (float32 colours as linear light,
    /// with the AOVs as channels Z, N.X/Y/Z, id, albedo.R/G/B), with the metadata it records
    /// (scene, frame, samples). The file appears whole or not at all. Raises OSError if it
    /// cannot be written, ValueError for another extension.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let format = Format::from_path(&path).map_err(|error| crate::to_python(py, error))?;
        let (framebuffer, mut aovs) = self.library_buffers(py)?;
        // The 8-bit formats have no channels for them.
        if format != Format::Exr {
            aovs = Aovs::default();
        }
        py.detach(|| film::write(&framebuffer, &aovs, &path, &self.metadata))
            .map_err(|error| crate::to_python(py, error))
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let seconds = self
            .stats
            .bind(py)
            .get_item("seconds")
            .ok()
            .flatten()
            .and_then(|seconds| seconds.extract::<f64>().ok())
            .unwrap_or_default();
        format!(
            "<raypack.Render {}x{}, frame {}, traced in {seconds:.3} s>",
            self.width, self.height, self.frame
        )
    }
}

/// The figures as a dict of ints, floats and strings.
fn python_dict(
    py: Python<'_>,
    figures: &serde_json::Map<String, serde_json::Value>,
) -> PyResult<Py<PyDict>> {
    use serde_json::Value;
    let dict = PyDict::new(py);
    for (key, value) in figures {
        match value {
            Value::Number(number) => match (number.as_u64(), number.as_f64()) {
                (Some(integer), _) => dict.set_item(key, integer)?,
                (None, Some(real)) => dict.set_item(key, real)?,
                (None, None) => dict.set_item(key, number.to_string())?,
            },
            Value::String(text) => dict.set_item(key, text)?,
            Value::Bool(flag) => dict.set_item(key, flag)?,
            Value::Null => dict.set_item(key, py.None())?,
            other => dict.set_item(key, other.to_string())?,
        }
    }
    Ok(dict.unbind())
}

/// A scene prepared for its frames: the animation and the preparation that borrows it.
mod prepared_scene {
    use std::sync::Arc;

    use raypack::render::Prepared;
    use raypack::scene::Animation;

    self_cell::self_cell!(
        pub struct PreparedScene {
            owner: Arc<Animation>,
            #[covariant]
            dependent: Prepared,
        }
    );
}
use prepared_scene::PreparedScene;

/// The generator of `Scene.render_frames`: one `Render` per frame, in the order asked.
#[pyclass(module = "raypack")]
pub struct Frames {
    prepared: PreparedScene,
    name: String,
    options: Options,
    frames: Vec<u32>,
    next: usize,
}

impl Frames {
    pub fn new(
        animation: Arc<Animation>,
        name: String,
        options: Options,
        frames: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Frames> {
        let count = animation.frames();
        let frames: Vec<u32> = match frames {
            None => (0..count).collect(),
            Some(spec) => match spec.cast::<PyString>() {
                Ok(spec) => FrameSpec::parse(&spec.extract::<String>()?)
                    .map_err(|error| PyValueError::new_err(format!("frames: {error}")))?
                    .frames()
                    .iter()
                    .collect(),
                Err(_) => spec
                    .try_iter()?
                    .map(|frame| frame?.extract::<u32>())
                    .collect::<PyResult<_>>()?,
            },
        };
        if let Some(&past) = frames.iter().find(|&&frame| frame >= count) {
            return Err(PyValueError::new_err(format!(
                "frames: {past} is past the scene's last frame, {}",
                count - 1
            )));
        }
        let prepared = PreparedScene::new(animation, |animation| {
            Prepared::new(animation, options.overrides, options.accel, options.backend)
        });
        Ok(Frames {
            prepared,
            name,
            options,
            frames,
            next: 0,
        })
    }
}

#[pymethods]
impl Frames {
    fn __iter__(this: PyRef<'_, Self>) -> PyRef<'_, Self> {
        this
    }

    /// The next frame's `Render`. An exception (a bad per-frame sphere file, Ctrl-C) ends the
    /// generator, as it ends one written in Python.
    fn __next__(&mut self, py: Python<'_>) -> PyResult<Option<Render>> {
        let Some(&frame) = self.frames.get(self.next) else {
            return Ok(None);
        };
        let (name, options) = (&self.name, &self.options);
        let render = self
            .prepared
            .with_dependent_mut(|_, prepared| trace(py, prepared, name, options, frame));
        self.next = match render {
            Ok(_) => self.next + 1,
            Err(_) => self.frames.len(),
        };
        render.map(Some)
    }

    /// The frames still to come.
    fn __len__(&self) -> usize {
        self.frames.len() - self.next
    }
}
