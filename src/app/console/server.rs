//! The console's HTTP side (axum on tokio): the page and its assets (embedded in the
//! binary: nothing to build, no CDN), the state as JSON, the actions (POST, JSON bodies),
//! the preview image, the runs' plots, and the live figures as server-sent events.
//!
//! Access: bound to 127.0.0.1 by default, where any local page may read it but the Host
//! header must name the loopback address (no DNS rebinding). Bound to any other address,
//! every request needs the access token printed at start, given once as `?token=` (kept
//! in a cookie for the page's own requests) or as `Authorization: token <t>`; without it
//! the answer is 401. Actions need a JSON body (`Content-Type: application/json`), which
//! a page of another site cannot send without the console's consent (CORS), so a
//! browser visiting another site cannot start, keep or discard a take.
//!
//! Every error is answered as `{"error": "<one line>"}`, axum's own too (a body that is
//! not the JSON an action takes, one over the length limit, no such route, a method the
//! route does not take).

use super::Console;
use axum::body::Body;
use axum::extract::{Query, Request, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde::Deserialize;
use std::collections::HashMap;
use std::convert::Infallible;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

/// The page.
const INDEX_HTML: &str = include_str!("assets/index.html");
/// Its script (plain JavaScript, no library).
const APP_JS: &str = include_str!("assets/app.js");
/// Its style sheet.
const STYLE_CSS: &str = include_str!("assets/style.css");

/// The name of the cookie that keeps the access token.
const TOKEN_COOKIE: &str = "omnitrack_token";

/// Who may use the console.
#[derive(Debug, Clone)]
pub struct Access {
    /// The address the server is bound to.
    pub bind: SocketAddr,
    /// The token every request needs (bound to an address other than loopback).
    pub token: Option<String>,
}

impl Access {
    /// The access of a server bound to `bind`: a fresh random token unless it is the
    /// loopback address (or `token` is given).
    pub fn new(bind: SocketAddr, token: Option<String>) -> Access {
        let token = token.or_else(|| (!bind.ip().is_loopback()).then(random_token));
        Access { bind, token }
    }

    /// The URL to open, with the token.
    pub fn url(&self, local: SocketAddr) -> String {
        let host = if local.ip().is_unspecified() {
            "127.0.0.1".to_string()
        } else {
            match local.ip() {
                std::net::IpAddr::V6(ip) => format!("[{ip}]"),
                ip => ip.to_string(),
            }
        };
        match &self.token {
            Some(t) => format!("http://{host}:{}/?token={t}", local.port()),
            None => format!("http://{host}:{}/", local.port()),
        }
    }
}

/// 32 hexadecimal digits from the operating system's random source.
fn random_token() -> String {
    use rand::RngCore;
    let mut b = [0u8; 16];
    rand::rngs::OsRng.fill_bytes(&mut b);
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// The shared state of the handlers.
#[derive(Clone)]
struct App {
    console: Arc<Console>,
    access: Arc<Access>,
}

/// The router of the console.
pub fn router(console: Arc<Console>, access: Access) -> Router {
    let app = App {
        console,
        access: Arc::new(access),
    };
    Router::new()
        .route("/", get(index))
        .route(
            "/app.js",
            get(|| async { asset(APP_JS, "text/javascript; charset=utf-8") }),
        )
        .route(
            "/style.css",
            get(|| async { asset(STYLE_CSS, "text/css; charset=utf-8") }),
        )
        .route("/api/state", get(state))
        .route("/api/events", get(events))
        .route("/api/preview.jpg", get(preview))
        .route("/api/uncertainty", get(uncertainty))
        .route("/api/plot", get(plot))
        .route("/api/groups", post(add_group))
        .route("/api/start", post(start))
        .route("/api/stop", post(stop))
        .route("/api/keep", post(keep))
        .route("/api/discard", post(discard))
        .fallback(no_route)
        .layer(axum::middleware::from_fn_with_state(app.clone(), guard))
        .with_state(app)
}

fn asset(body: &'static str, mime: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, mime),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

/// A one-line error as JSON, with its status.
fn error(status: StatusCode, msg: impl std::fmt::Display) -> Response {
    (
        status,
        Json(serde_json::json!({ "error": msg.to_string() })),
    )
        .into_response()
}

/// The token from the query, the cookie or the Authorization header.
fn given_token(req: &Request) -> Option<String> {
    let q = req.uri().query().unwrap_or("");
    let from_query = q
        .split('&')
        .find_map(|kv| kv.strip_prefix("token="))
        .map(str::to_string);
    let h = req.headers();
    let from_cookie = h
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .find_map(|c| {
            c.trim()
                .strip_prefix(&format!("{TOKEN_COOKIE}="))
                .map(str::to_string)
        });
    let from_header = h
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("token "))
        .map(str::to_string);
    from_query.or(from_header).or(from_cookie)
}

/// Compares two strings in time independent of where they differ.
fn same_secret(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

/// The access rules of the module doc, before every handler.
async fn guard(State(app): State<App>, req: Request, next: Next) -> Response {
    let via_query = req.uri().query().is_some_and(|q| q.contains("token="));
    match &app.access.token {
        Some(t) => {
            if !given_token(&req).is_some_and(|g| same_secret(&g, t)) {
                return error(
                    StatusCode::UNAUTHORIZED,
                    "this console needs its access token: open the URL omnitrack serve printed",
                );
            }
        }
        None => {
            let host = req
                .headers()
                .get(header::HOST)
                .and_then(|h| h.to_str().ok())
                .unwrap_or("");
            if !is_loopback_host(host) {
                return error(
                    StatusCode::FORBIDDEN,
                    "the console answers on the loopback address only",
                );
            }
        }
    }
    if req.method() == axum::http::Method::POST {
        let json = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| v.starts_with("application/json"));
        if !json {
            return error(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "actions take a JSON body",
            );
        }
    }
    let cookie = app
        .access
        .token
        .as_ref()
        .filter(|_| via_query)
        .and_then(|t| {
            HeaderValue::from_str(&format!(
                "{TOKEN_COOKIE}={t}; Path=/; HttpOnly; SameSite=Strict"
            ))
            .ok()
        });
    let asked = format!("{} {}", req.method(), super::runs::shown(req.uri().path()));
    let mut resp = as_json_error(next.run(req).await, &asked).await;
    if let Some(c) = cookie {
        resp.headers_mut().insert(header::SET_COOKIE, c);
    }
    resp
}

/// An error answer that is not JSON (axum's rejections: plain text, or an empty body for
/// 404 and 405) as `{"error": ...}`, its other headers (`Allow`) kept; `asked` is the
/// request (method and path), for an empty one.
async fn as_json_error(resp: Response, asked: &str) -> Response {
    let status = resp.status();
    let is_json = resp
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return resp;
    }
    let (mut parts, body) = resp.into_parts();
    let text = axum::body::to_bytes(body, 4096).await.unwrap_or_default();
    let text = String::from_utf8_lossy(&text).trim().to_string();
    let msg = if text.is_empty() {
        let reason = status.canonical_reason().unwrap_or("error");
        format!("{asked}: {}", reason.to_lowercase())
    } else {
        super::runs::shown(&text)
    };
    let mut out = error(status, msg);
    parts.headers.remove(header::CONTENT_TYPE);
    parts.headers.remove(header::CONTENT_LENGTH);
    for (k, v) in parts.headers.iter() {
        out.headers_mut().insert(k.clone(), v.clone());
    }
    out
}

/// Whether a Host header names the loopback address (`127.0.0.1`, `localhost`, `[::1]`,
/// with any port).
fn is_loopback_host(host: &str) -> bool {
    let name = match host.strip_prefix('[') {
        Some(r) => r.split(']').next().unwrap_or(""),
        None => host.rsplit_once(':').map_or(host, |(h, _)| h),
    };
    name == "localhost"
        || name
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// 404 for a path the console does not serve.
async fn no_route(req: Request) -> Response {
    error(
        StatusCode::NOT_FOUND,
        format!(
            "{} {}: no such page",
            req.method(),
            super::runs::shown(req.uri().path())
        ),
    )
}

async fn index() -> Response {
    asset(INDEX_HTML, "text/html; charset=utf-8")
}

async fn state(State(app): State<App>) -> Response {
    let c = app.console.clone();
    match tokio::task::spawn_blocking(move || c.view()).await {
        Ok(v) => Json(v).into_response(),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, e),
    }
}

async fn uncertainty(State(app): State<App>) -> Response {
    match &app.console.uncertainty {
        Some(u) => Json(u).into_response(),
        None => error(
            StatusCode::NOT_FOUND,
            "no uncertainty map: camera.yaml or ground.yaml has no covariance",
        ),
    }
}

/// The latest preview (JPEG); with `?seq=N`, only if it is preview N (410 Gone when a
/// newer one replaced it), so a page knows which frame it shows.
async fn preview(State(app): State<App>, Query(q): Query<HashMap<String, String>>) -> Response {
    let Some(p) = app.console.live().and_then(|l| l.preview()) else {
        return error(StatusCode::NOT_FOUND, "no preview yet");
    };
    if let Some(want) = q.get("seq") {
        if want.parse::<u64>().ok() != Some(p.seq) {
            return error(
                StatusCode::GONE,
                format!("preview {want} was replaced by {}", p.seq),
            );
        }
    }
    let mut h = HeaderMap::new();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static("image/jpeg"));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    if let Ok(v) = HeaderValue::from_str(&p.frame.to_string()) {
        h.insert("x-omnitrack-frame", v);
    }
    (h, Body::from(p.jpeg.clone())).into_response()
}

async fn plot(State(app): State<App>, Query(q): Query<HashMap<String, String>>) -> Response {
    let Some(run) = q.get("run").cloned() else {
        return error(StatusCode::BAD_REQUEST, "give ?run=<file name>");
    };
    let c = app.console.clone();
    match tokio::task::spawn_blocking(move || c.run_plot(&run)).await {
        Ok(Ok(svg)) => ([(header::CONTENT_TYPE, "image/svg+xml")], svg).into_response(),
        Ok(Err(e)) => error(StatusCode::NOT_FOUND, format!("{e:#}")),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, e),
    }
}

/// Runs an action on a blocking thread; 200 with its JSON, or 409 with its one-line
/// error.
async fn act<T: serde::Serialize + Send + 'static>(
    f: impl FnOnce() -> anyhow::Result<T> + Send + 'static,
) -> Response {
    match tokio::task::spawn_blocking(f).await {
        Ok(Ok(v)) => Json(v).into_response(),
        Ok(Err(e)) => error(StatusCode::CONFLICT, format!("{e:#}")),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, e),
    }
}

#[derive(Deserialize)]
struct NewGroup {
    trajectory_angle_deg: f64,
    correction: bool,
}

async fn add_group(State(app): State<App>, Json(g): Json<NewGroup>) -> Response {
    let c = app.console.clone();
    act(move || {
        c.add_group(g.trajectory_angle_deg, g.correction)
            .map(|id| serde_json::json!({ "group": id }))
    })
    .await
}

#[derive(Deserialize)]
struct StartTake {
    group: u64,
}

async fn start(State(app): State<App>, Json(b): Json<StartTake>) -> Response {
    let c = app.console.clone();
    act(move || {
        c.start(b.group)
            .map(|name| serde_json::json!({ "take": name }))
    })
    .await
}

async fn stop(State(app): State<App>) -> Response {
    let c = app.console.clone();
    act(move || c.stop().map(|name| serde_json::json!({ "take": name }))).await
}

#[derive(Deserialize)]
struct Named {
    name: String,
}

async fn keep(State(app): State<App>, Json(b): Json<Named>) -> Response {
    let c = app.console.clone();
    act(move || {
        c.keep(&b.name)
            .map(|()| serde_json::json!({ "kept": b.name }))
    })
    .await
}

async fn discard(State(app): State<App>, Json(b): Json<Named>) -> Response {
    let c = app.console.clone();
    act(move || {
        c.discard(&b.name)
            .map(|to| serde_json::json!({ "discarded": b.name, "moved_to": to }))
    })
    .await
}

/// What one connection of the page has been sent.
struct Cursor {
    console: Arc<Console>,
    version: u64,
    points: usize,
    live: Option<Arc<super::live::LiveView>>,
    tick: u64,
}

/// Server-sent events, every 200 ms: `live` (the figures, the trajectory points the
/// connection has not had yet, the latest preview's number) and `state` (the state's
/// version, when it changed: the page then reads /api/state).
async fn events(
    State(app): State<App>,
) -> Sse<impl futures_util::Stream<Item = Result<Event, Infallible>>> {
    let start = Cursor {
        console: app.console.clone(),
        version: 0,
        points: 0,
        live: None,
        tick: 0,
    };
    let stream = futures_util::stream::unfold(start, |mut c| async move {
        if c.tick > 0 {
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
        c.tick += 1;
        let ev = next_event(&mut c);
        Some((Ok(ev), c))
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

/// The next event of a connection.
fn next_event(c: &mut Cursor) -> Event {
    let v = c.console.version();
    if v != c.version {
        c.version = v;
        return Event::default().event("state").data(v.to_string());
    }
    let live = c.console.live();
    let same = match (&live, &c.live) {
        (Some(a), Some(b)) => Arc::ptr_eq(a, b),
        (None, None) => true,
        _ => false,
    };
    if !same {
        c.live = live.clone();
        c.points = 0;
    }
    let Some(l) = live else {
        return Event::default().comment("idle");
    };
    let (points, total) = l.trajectory_from(c.points);
    let from = c.points;
    c.points = total;
    let body = serde_json::json!({
        "figures": l.figures(),
        "from": from,
        "points": points,
        "preview": l.preview().map(|p| serde_json::json!({ "seq": p.seq, "frame": p.frame })),
        "preview_cost": l.preview_cost(),
    });
    Event::default().event("live").data(body.to_string())
}
