//! The HTTP routes: the page's three files and the JSON API under `/api/`.
//!
//! | route | what |
//! |---|---|
//! | `GET /api/session` | task, scene, camera, image size, gripper pixel, counts, limits |
//! | `GET /api/images` | the queue: `[{"id", "width", "height", "scene_seed", "drawn"}]` |
//! | `GET /api/images/{id}` | the image (PNG) |
//! | `GET /api/drawings` | the saved drawings: `[{"name", "image", "points", "rotations", "gripper", "time_s"}]` |
//! | `POST /api/drawings` | a drawing (the drawing format) in; 201 `{"name"}`, 400/409 `{"error"}` |
//! | `POST /api/drawings/preview` | a drawing in; the stroke as the engine resamples it |
//! | `POST /api/teleop/start` | `{"seed"?}`: starts recording a physical demonstration |
//! | `POST /api/teleop/step` | `{"linear", "angular", "gripper", "steps"}`: drives the arm |
//! | `GET /api/teleop/frame` | the camera's view now (PNG) |
//! | `POST /api/teleop/finish` | saves the demonstration; 201 `{"name", "success"}` |
//! | `POST /api/teleop/discard` | drops it |
//! | `POST /api/train` | `{"method"}`: trains and rolls out in the background; 202 |
//! | `GET /api/train` | the job's status and, when done, the success table |
//! | `GET /api/train/rollouts/{seed}` | the animated rollout of a seed (GIF) |
//!
//! Errors are `{"error": "..."}` with 400 (bad input), 403 (another site's page, or a host
//! name other than an IP address or `localhost`: see [`super::guard`]), 404, 409 (conflict),
//! 413 (too large) or 415 (a request that changes something without a JSON content type).

use std::sync::Arc;

use axum::Router;
use axum::body::Bytes;
use axum::extract::{DefaultBodyLimit, Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde::Deserialize;
use serde_json::json;

use super::teleop::{LiveTeleop, TeleopCommand, TeleopError, TeleopLimits};
use super::training::{self, TrainStatus};
use super::{AppState, lock};
use l2d2_core::sketch::{Drawing, resample};
use l2d2_teach::method::Method;
use l2d2_teach::teaching::{TeachingError, check_name};
use l2d2_workcell::render::Renderer;

const INDEX_HTML: &str = include_str!("assets/index.html");
const APP_JS: &str = include_str!("assets/app.js");
const APP_CSS: &str = include_str!("assets/app.css");

/// The longest stroke a drawing may have, points (a minute of 120 Hz pen input is 7200).
const MAX_STROKE_POINTS: usize = 20_000;

type Shared = Arc<AppState>;

/// An error answer: `{"error": message}`.
struct ApiError(StatusCode, String);

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.0, axum::Json(json!({ "error": self.1 }))).into_response()
    }
}

fn bad(message: impl std::fmt::Display) -> ApiError {
    ApiError(StatusCode::BAD_REQUEST, message.to_string())
}

fn server(message: impl std::fmt::Display) -> ApiError {
    ApiError(StatusCode::INTERNAL_SERVER_ERROR, message.to_string())
}

fn not_found(message: impl std::fmt::Display) -> ApiError {
    ApiError(StatusCode::NOT_FOUND, message.to_string())
}

type ApiResult = Result<Response, ApiError>;

pub(super) fn router(state: Shared) -> Router {
    let limit = state.cfg.body_limit;
    Router::new()
        .route("/", get(|| async { ([(header::CONTENT_TYPE, "text/html; charset=utf-8")], INDEX_HTML) }))
        .route("/app.js", get(|| async { ([(header::CONTENT_TYPE, "text/javascript; charset=utf-8")], APP_JS) }))
        .route("/app.css", get(|| async { ([(header::CONTENT_TYPE, "text/css; charset=utf-8")], APP_CSS) }))
        .route("/api/session", get(session))
        .route("/api/images", get(images))
        .route("/api/images/{id}", get(image))
        .route("/api/drawings", get(drawings).post(save_drawing))
        .route("/api/drawings/preview", post(preview))
        .route("/api/teleop/start", post(teleop_start))
        .route("/api/teleop/step", post(teleop_step))
        .route("/api/teleop/frame", get(teleop_frame))
        .route("/api/teleop/finish", post(teleop_finish))
        .route("/api/teleop/discard", post(teleop_discard))
        .route("/api/train", get(train_status).post(train_start))
        .route("/api/train/rollouts/{seed}", get(rollout_gif))
        .route("/api/models", get(models))
        .fallback(|| async {
            not_found("no such page or API route (the API is listed in docs/teaching.md, 'The HTTP API')")
        })
        .layer(DefaultBodyLimit::max(limit))
        .layer(axum::middleware::from_fn(super::guard::layer))
        .with_state(state)
}

/// Runs blocking engine work (rendering, simulation, file writes) off the async workers.
async fn blocking<T: Send + 'static>(f: impl FnOnce() -> Result<T, ApiError> + Send + 'static) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(f).await.map_err(|e| server(format!("a worker failed: {e}")))?
}

fn json_ok(status: StatusCode, value: serde_json::Value) -> ApiResult {
    Ok((status, axum::Json(value)).into_response())
}

fn teaching(e: TeachingError) -> ApiError {
    match e {
        TeachingError::Exists { .. } => ApiError(StatusCode::CONFLICT, e.to_string()),
        TeachingError::Io { .. } => server(e),
        _ => bad(e),
    }
}

fn parse_json<'a, T: Deserialize<'a>>(body: &'a [u8], what: &str) -> Result<T, ApiError> {
    serde_json::from_slice(body)
        .map_err(|e| bad(format!("{what}: {}", l2d2_core::files::json_error(&String::from_utf8_lossy(body), &e))))
}

async fn session(State(s): State<Shared>) -> ApiResult {
    let folder = s.clone();
    let (drawn, physical) = blocking(move || {
        let d = folder.folder.drawings().map_err(teaching)?.len();
        let p = folder.folder.physical().map_err(teaching)?.len();
        Ok((d, p))
    })
    .await?;
    let session = s.folder.session();
    let (width, height) = s.queue.first().map_or((0, 0), |q| (q.width, q.height));
    json_ok(
        StatusCode::OK,
        json!({
            "task": session.task,
            "scene": session.scene,
            "camera": session.camera,
            "data": s.folder.dir(),
            "engine_version": env!("CARGO_PKG_VERSION"),
            "image": { "width": width, "height": height },
            "gripper_pixel": [s.gripper_pixel.u, s.gripper_pixel.v],
            "home_rpy_rad": s.home_rpy,
            "images": s.queue.len(),
            "drawings": drawn,
            "physical": physical,
            "points": s.points,
            // The default first: the page offers them in this order.
            "methods": Method::product_order().map(|m| m.label()).collect::<Vec<_>>(),
            "teleop": TeleopLimits::default(),
            // How the page maps keys to the arm and shows height: base-frame x and y as image
            // directions (pixels per 0.1 m at the home pose), the heights the TCP works at.
            "screen": {
                "x_axis": s.screen.x_axis,
                "y_axis": s.screen.y_axis,
                "table_top_z": s.screen.table_top_z,
                "z_range": s.screen.z_range,
            },
            "needs_grasp": s.screen.needs_grasp,
            "rollout_seeds": s.cfg.rollout_seeds,
        }),
    )
}

async fn models(State(s): State<Shared>) -> ApiResult {
    let st = s.clone();
    let list = blocking(move || Ok(super::training::list_models(&st))).await?;
    json_ok(StatusCode::OK, json!(list))
}

async fn images(State(s): State<Shared>) -> ApiResult {
    let st = s.clone();
    let drawn = blocking(move || st.folder.drawings().map_err(teaching)).await?;
    let items: Vec<_> = s
        .queue
        .iter()
        .map(|q| {
            let done = drawn.iter().any(|d| d.drawing.image.id == q.id);
            json!({ "id": q.id, "width": q.width, "height": q.height, "scene_seed": q.scene_seed, "drawn": done })
        })
        .collect();
    json_ok(StatusCode::OK, json!(items))
}

async fn image(State(s): State<Shared>, Path(id): Path<String>) -> ApiResult {
    check_name(&id).map_err(not_found)?;
    if !s.queue.iter().any(|q| q.id == id) {
        return Err(not_found(format!("image '{id}': not in this session's queue (GET /api/images)")));
    }
    let path = s.folder.dir().join("images").join(format!("{id}.png"));
    let bytes = blocking(move || std::fs::read(&path).map_err(|e| server(format!("{}: {e}", path.display())))).await?;
    Ok(([(header::CONTENT_TYPE, "image/png"), (header::CACHE_CONTROL, "no-cache")], bytes).into_response())
}

async fn drawings(State(s): State<Shared>) -> ApiResult {
    let list = blocking(move || s.folder.drawings().map_err(teaching)).await?;
    let out: Vec<_> = list
        .iter()
        .map(|d| {
            json!({
                "name": d.name,
                "image": d.drawing.image.id,
                "points": d.drawing.stroke.len(),
                "rotations": d.drawing.rotations.len(),
                "gripper": d.drawing.gripper.len(),
                "time_s": d.time_s,
            })
        })
        .collect();
    json_ok(StatusCode::OK, json!(out))
}

/// Parses and checks a posted drawing as `l2d2 drawing check` does, and against the queue.
fn checked_drawing(s: &AppState, body: &[u8]) -> Result<(Drawing, Option<f64>), ApiError> {
    let text = std::str::from_utf8(body).map_err(|_| bad("the posted drawing: expected UTF-8 JSON"))?;
    let (drawing, time_s) = Drawing::from_json_timed(text, "the posted drawing").map_err(bad)?;
    if drawing.stroke.len() > MAX_STROKE_POINTS {
        return Err(bad(format!(
            "the posted drawing: `stroke`: {} points, at most {MAX_STROKE_POINTS} are accepted",
            drawing.stroke.len()
        )));
    }
    let id = &drawing.image.id;
    let Some(item) = s.queue.iter().find(|q| &q.id == id) else {
        return Err(bad(format!(
            "the posted drawing: `image.id`: '{id}' is not an image of this session (GET /api/images)"
        )));
    };
    if (item.width, item.height) != (drawing.image.width, drawing.image.height) {
        return Err(bad(format!(
            "the posted drawing: `image`: {} is {} x {}, the drawing says {} x {}",
            id, item.width, item.height, drawing.image.width, drawing.image.height
        )));
    }
    Ok((drawing, time_s))
}

async fn save_drawing(State(s): State<Shared>, body: Bytes) -> ApiResult {
    let name = blocking(move || {
        let (drawing, time_s) = checked_drawing(&s, &body)?;
        let name = drawing.image.id.clone();
        let _one_at_a_time = lock(&s.save);
        s.folder.save_drawing(&name, &drawing, time_s).map_err(teaching)?;
        Ok(name)
    })
    .await?;
    json_ok(StatusCode::CREATED, json!({ "name": name }))
}

async fn preview(State(s): State<Shared>, body: Bytes) -> ApiResult {
    let (drawing, _) = checked_drawing(&s, &body)?;
    let r = resample(&drawing, s.points, &s.smoothing);
    json_ok(
        StatusCode::OK,
        json!({
            "points": r.points.iter().map(|p| [p.u, p.v]).collect::<Vec<_>>(),
            "rotations": r.rotations,
            "closed": r.closed,
        }),
    )
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StartBody {
    seed: Option<u64>,
}

async fn teleop_start(State(s): State<Shared>, body: Bytes) -> ApiResult {
    let start: StartBody = if body.is_empty() { StartBody { seed: None } } else { parse_json(&body, "body")? };
    let state = blocking(move || {
        if lock(&s.teleop).is_some() {
            return Err(ApiError(
                StatusCode::CONFLICT,
                "a tele-operation is being recorded: finish it (POST /api/teleop/finish) or discard it \
                 (POST /api/teleop/discard) before starting another"
                    .into(),
            ));
        }
        let seed = match start.seed {
            Some(seed) => seed,
            None => s.cfg.teleop_first_seed + s.folder.physical().map_err(teaching)?.len() as u64,
        };
        let env = s.bench.env(&s.folder.session().task).map_err(server)?;
        let (_, camera) = s.bench.drawing_camera().map_err(server)?;
        let live = LiveTeleop::start(env, Renderer::new(s.bench.scene(), camera), seed, TeleopLimits::default())
            .map_err(server)?;
        let st = live.state();
        *lock(&s.teleop) = Some(live);
        Ok(st)
    })
    .await?;
    json_ok(StatusCode::OK, json!(state))
}

fn no_recording() -> ApiError {
    ApiError(StatusCode::CONFLICT, "no tele-operation is being recorded (POST /api/teleop/start)".into())
}

async fn teleop_step(State(s): State<Shared>, body: Bytes) -> ApiResult {
    let cmd: TeleopCommand = parse_json(&body, "the tele-operation command")?;
    let state = blocking(move || {
        let mut g = lock(&s.teleop);
        let live = g.as_mut().ok_or_else(no_recording)?;
        live.step(&cmd).map_err(|e| match e {
            TeleopError::Command(m) => bad(m),
            TeleopError::Engine(e) => server(e),
        })
    })
    .await?;
    json_ok(StatusCode::OK, json!(state))
}

async fn teleop_frame(State(s): State<Shared>) -> ApiResult {
    let png = blocking(move || {
        let g = lock(&s.teleop);
        let live = g.as_ref().ok_or_else(no_recording)?;
        live.frame_png().map_err(server)
    })
    .await?;
    Ok(([(header::CONTENT_TYPE, "image/png"), (header::CACHE_CONTROL, "no-store")], png).into_response())
}

async fn teleop_finish(State(s): State<Shared>) -> ApiResult {
    let out = blocking(move || {
        let live = lock(&s.teleop).take().ok_or_else(no_recording)?;
        let seed = live.seed();
        let demo = live.finish().map_err(server)?;
        let task = &s.folder.session().task;
        let _one_at_a_time = lock(&s.save);
        let taken = s.folder.physical().map_err(teaching)?;
        let name = (1..)
            .map(|k| format!("person-{task}-{seed}-{k}"))
            .find(|n| !taken.iter().any(|(t, _)| t == n))
            .unwrap_or_default();
        s.folder.save_physical(&name, &demo, Some(seed)).map_err(teaching)?;
        Ok(json!({ "name": name, "success": demo.success, "frames": demo.frames.len(), "robot_time_s": demo.robot_time_s }))
    })
    .await?;
    json_ok(StatusCode::CREATED, out)
}

async fn teleop_discard(State(s): State<Shared>) -> ApiResult {
    let had = lock(&s.teleop).take().is_some();
    json_ok(StatusCode::OK, json!({ "discarded": had }))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TrainBody {
    method: String,
}

async fn train_start(State(s): State<Shared>, body: Bytes) -> ApiResult {
    let req: TrainBody = parse_json(&body, "body")?;
    let method = Method::from_name(&req.method).ok_or_else(|| {
        let known: Vec<&str> = Method::ALL.iter().map(|m| m.label()).collect();
        bad(format!("method: no method named '{}' (methods: {})", req.method, known.join(", ")))
    })?;
    {
        let mut g = lock(&s.train);
        if g.running() {
            return Err(ApiError(StatusCode::CONFLICT, "a training job is running (GET /api/train)".into()));
        }
        *g = TrainStatus::Running {
            method: method.label().into(),
            stage: "mapping".into(),
            rolled_out: 0,
            rollouts: s.cfg.rollout_seeds.len(),
        };
    }
    training::start(s.clone(), method);
    json_ok(StatusCode::ACCEPTED, json!(*lock(&s.train)))
}

async fn train_status(State(s): State<Shared>) -> ApiResult {
    json_ok(StatusCode::OK, json!(*lock(&s.train)))
}

async fn rollout_gif(State(s): State<Shared>, Path(seed): Path<String>) -> ApiResult {
    let seed: u64 = seed.parse().map_err(|_| not_found(format!("rollout '{seed}': expected a seed number")))?;
    let dir = match &*lock(&s.train) {
        TrainStatus::Done { model, .. } => model.join("rollouts"),
        _ => return Err(not_found("no rollouts yet: train a method first (POST /api/train)")),
    };
    let path = dir.join(format!("rollout-{seed}.gif"));
    let bytes =
        blocking(move || std::fs::read(&path).map_err(|_| not_found(format!("no rollout of seed {seed}")))).await?;
    Ok(([(header::CONTENT_TYPE, "image/gif"), (header::CACHE_CONTROL, "no-cache")], bytes).into_response())
}
