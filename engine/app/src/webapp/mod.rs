//! `l2d2 teach`: the web app through which a person teaches. A local HTTP server (axum) serves
//! a single page, embedded in the binary, where the person draws on the task's images (stroke,
//! rotation keyframes, gripper marks), tele-operates the simulated arm for the few physical
//! demonstrations, and trains a method on what they made and watches its rollouts. Everything
//! is written into a teaching folder ([`l2d2_teach::teaching`]) in the formats the simulated
//! teachers write, so `l2d2 train` reads a person's folder as it reads theirs.
//!
//! The page talks to the engine through a small JSON API under `/api/` (see [`api`]); tests and
//! scripts can call it too. A restarted server resumes from the folder: the images already
//! rendered are reused and the first image without a drawing comes up.

mod api;
pub mod guard;
mod queue;
mod teleop;
mod training;

use std::net::{SocketAddr, TcpListener};
use std::sync::{Arc, Mutex, MutexGuard};

use l2d2_core::camera::Pixel;
use l2d2_core::sketch::Smoothing;
use l2d2_teach::error::EngineError;
use l2d2_teach::teaching::{TeachingError, TeachingFolder};
use l2d2_workcell::workbench::Workbench;

pub use queue::QueueItem;
pub use teleop::{LiveTeleop, TeleopCommand, TeleopLimits, TeleopState};
pub use training::TrainStatus;

/// How the app is set up.
#[derive(Debug, Clone)]
pub struct AppConfig {
    /// Images in the queue: the task's scenes of seeds `first_seed..first_seed + images`.
    pub images: usize,
    /// The first image's scene seed.
    pub first_seed: u64,
    /// The segmenter that finds the objects in each image.
    pub segmenter: String,
    /// Largest request body, bytes.
    pub body_limit: usize,
    /// The scene seeds the train button rolls the policy out on.
    pub rollout_seeds: Vec<u64>,
    /// Scene seeds of tele-operated demonstrations start here (apart from the drawings').
    pub teleop_first_seed: u64,
    /// The images in the queue: the scenes rendered, or synthetic variations of the first.
    pub images_from: l2d2_teach::scenes::ImageSource,
}

impl Default for AppConfig {
    fn default() -> Self {
        Self {
            images: 20,
            first_seed: 0,
            segmenter: "color".into(),
            body_limit: 2 * 1024 * 1024,
            rollout_seeds: (1000..1005).collect(),
            teleop_first_seed: 500,
            images_from: l2d2_teach::scenes::ImageSource::Rendered,
        }
    }
}

/// The app could not start.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// The teaching folder could not be used.
    #[error(transparent)]
    Teaching(#[from] TeachingError),
    /// Rendering or segmenting the images failed.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The server could not listen.
    #[error("cannot serve on {addr}: {message}")]
    Listen {
        /// The address.
        addr: String,
        /// Why.
        message: String,
    },
}

/// What the handlers share.
struct AppState {
    bench: Workbench,
    folder: TeachingFolder,
    cfg: AppConfig,
    queue: Vec<QueueItem>,
    /// Where the gripper starts in every image (the stroke starts there).
    gripper_pixel: Pixel,
    /// The gripper's start orientation as slider angles.
    home_rpy: [f64; 3],
    /// The workcell as the image shows it (key directions, heights).
    screen: queue::ScreenFacts,
    /// The engine's resampling of strokes (the page previews it).
    points: usize,
    smoothing: Smoothing,
    /// One save at a time, so two saves of one image cannot both succeed.
    save: Mutex<()>,
    teleop: Mutex<Option<LiveTeleop>>,
    train: Arc<Mutex<TrainStatus>>,
}

/// Locks a mutex; a poisoned one (a handler panicked) still holds consistent data here, as
/// every update is a single assignment.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The app: the folder, its image queue and the engine behind the page.
pub struct App {
    state: Arc<AppState>,
}

impl App {
    /// Prepares the image queue in `folder` (rendering and segmenting the images not there yet;
    /// `progress` hears each) for the workbench's task scene and drawing camera.
    pub fn new(
        bench: Workbench,
        folder: TeachingFolder,
        cfg: AppConfig,
        progress: &mut dyn FnMut(usize),
    ) -> Result<Self, AppError> {
        let prepared = queue::prepare(&bench, &folder, &cfg, progress)?;
        let exp = l2d2_teach::training::TrainSettings::default();
        let state = AppState {
            bench,
            folder,
            queue: prepared.items,
            gripper_pixel: prepared.gripper_pixel,
            home_rpy: prepared.home_rpy,
            screen: prepared.screen,
            points: exp.points,
            smoothing: exp.smoothing,
            cfg,
            save: Mutex::new(()),
            teleop: Mutex::new(None),
            train: Arc::new(Mutex::new(TrainStatus::Idle)),
        };
        Ok(Self { state: Arc::new(state) })
    }

    /// The images to draw on.
    pub fn queue(&self) -> &[QueueItem] {
        &self.state.queue
    }

    /// The HTTP routes (the page and `/api/`).
    pub fn router(&self) -> axum::Router {
        api::router(self.state.clone())
    }

    /// Serves on `listener` until the process ends; `ready` hears the address once the
    /// server accepts connections.
    pub fn serve(self, listener: TcpListener, ready: impl FnOnce(SocketAddr)) -> Result<(), AppError> {
        let addr = listener.local_addr().map(|a| a.to_string()).unwrap_or_default();
        let fail = |e: std::io::Error| AppError::Listen { addr: addr.clone(), message: e.to_string() };
        listener.set_nonblocking(true).map_err(fail)?;
        let local = listener.local_addr().map_err(fail)?;
        let runtime =
            tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_io().build().map_err(fail)?;
        let router = self.router();
        runtime.block_on(async move {
            let listener = tokio::net::TcpListener::from_std(listener).map_err(fail)?;
            ready(local);
            axum::serve(listener, router).await.map_err(fail)
        })
    }
}

#[cfg(test)]
mod tests;
