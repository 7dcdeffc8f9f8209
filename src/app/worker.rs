//! Background work, off the UI thread: loading a frame, its geometry and regions, inference
//! and the scene graph. Results come back through a channel; the UI asks for a repaint.

use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};

use support_graph::frame::{Dataset, Frame};
use support_graph::graph::SceneGraph;
use support_graph::graph::build::{GraphConfig, from_inference, from_truth};
use support_graph::learn::data::AnnotatedFrame;
use support_graph::regions::Region;
use support_graph::regions::truth::RegionSupporter;
use support_graph::support::energy::FrameInference;
use support_graph::support::{InferenceInput, Method, Models, SupportConfig, infer};

/// Everything the views show of one frame.
pub struct FrameResult {
    pub index: usize,
    pub frame: Frame,
    pub regions: Vec<Region>,
    /// The region under each pixel (`u32::MAX` for none).
    pub owner: Vec<u32>,
    pub truth: Vec<RegionSupporter>,
    pub inference: Option<FrameInference>,
    pub graph: Option<SceneGraph>,
    pub truth_graph: Option<SceneGraph>,
    pub camera_height: f64,
    /// Each pixel's point in room coordinates (NaN where depth is missing).
    pub room_points: Vec<[f32; 3]>,
    /// The camera's position in room coordinates.
    pub camera: [f32; 3],
}

pub enum Message {
    Loaded(Box<FrameResult>),
    Failed { index: usize, error: String },
}

/// Runs one job per request on its own thread.
pub struct Worker {
    dataset: Arc<dyn Dataset>,
    models: Option<Arc<Models>>,
    sender: Sender<Message>,
    pub receiver: Receiver<Message>,
}

impl Worker {
    pub fn new(dataset: Arc<dyn Dataset>, models: Option<Arc<Models>>) -> Self {
        let (sender, receiver) = channel();
        Self {
            dataset,
            models,
            sender,
            receiver,
        }
    }

    /// Starts loading frame `index`; `repaint` is called when the result is ready.
    pub fn request(&self, index: usize, repaint: impl Fn() + Send + 'static) {
        let dataset = Arc::clone(&self.dataset);
        let models = self.models.clone();
        let sender = self.sender.clone();
        std::thread::spawn(move || {
            let message = match load(dataset.as_ref(), models.as_deref(), index) {
                Ok(r) => Message::Loaded(Box::new(r)),
                Err(error) => Message::Failed { index, error },
            };
            // The receiver is gone only when the app closed: nothing to tell.
            let _ = sender.send(message);
            repaint();
        });
    }
}

fn load(
    dataset: &dyn Dataset,
    models: Option<&Models>,
    index: usize,
) -> Result<FrameResult, String> {
    let (frame, annotation) = dataset.load_annotated(index).map_err(|e| e.to_string())?;
    let f = AnnotatedFrame::prepare(index, frame, annotation.as_ref());
    let mut owner = vec![u32::MAX; f.frame.depth.metres.len()];
    for r in &f.regions {
        for &p in &r.pixels {
            owner[p as usize] = r.id as u32;
        }
    }
    let gcfg = GraphConfig::default();
    let (inference, graph) = match models {
        Some(m) => {
            let inf = infer(
                &InferenceInput {
                    scene: None,
                    frame: &f.frame,
                    analysis: &f.analysis,
                    regions: &f.regions,
                },
                m,
                &SupportConfig::default(),
                Method::Full,
            );
            let g = from_inference(&f.frame, &f.analysis, &f.regions, &inf, &gcfg);
            (Some(inf), Some(g))
        }
        None => (None, None),
    };
    let truth_graph = annotation.is_some().then(|| from_truth(&f, &gcfg));
    let room_points = f
        .analysis
        .cloud
        .points
        .iter()
        .map(|c| {
            if c[2].is_finite() {
                let r = f.analysis.alignment.to_room([
                    f64::from(c[0]),
                    f64::from(c[1]),
                    f64::from(c[2]),
                ]);
                [r[0] as f32, r[1] as f32, r[2] as f32]
            } else {
                [f32::NAN; 3]
            }
        })
        .collect();
    let cam = f.analysis.camera();
    Ok(FrameResult {
        camera: [cam[0] as f32, cam[1] as f32, cam[2] as f32],
        room_points,
        index,
        camera_height: f.analysis.alignment.camera_height,
        truth: f.supporters.clone(),
        frame: f.frame,
        regions: f.regions,
        owner,
        inference,
        graph,
        truth_graph,
    })
}
