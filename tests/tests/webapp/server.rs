//! The web app's HTTP API: what the page and scripts rely on, and what a hostile or broken
//! client must not be able to do.

use std::collections::BTreeSet;

use serde_json::json;

use super::{Server, drawing_json};
use crate::{l2d2, temp_dir};

fn stroke() -> Vec<[f64; 2]> {
    (0..40).map(|k| [500.0 + 4.0 * k as f64, 300.0 + 2.0 * k as f64]).collect()
}

fn files(dir: &std::path::Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .map(|r| r.filter_map(|e| e.ok()?.file_name().into_string().ok()).collect())
        .unwrap_or_default()
}

#[test]
fn the_api_saves_checked_drawings_and_refuses_bad_ones_with_the_engines_message() {
    let root = temp_dir("webapp-api");
    let data = root.join("lift");
    let d = data.display().to_string();
    let server = Server::start(&["--task", "lift", "--data", &d, "--images", "3", "--seed", "10"]);

    let (status, s) = server.json("GET", "/api/session", &json!(null));
    assert_eq!(status, 200);
    assert_eq!((s["task"].as_str(), s["camera"].as_str()), (Some("lift"), Some("overhead")));
    assert_eq!((s["image"]["width"].as_u64(), s["images"].as_u64()), (Some(1080), Some(3)));
    assert_eq!(s["methods"][0], "L2D2-A", "the page offers the default method first: {s}");
    let [u, v] = [s["gripper_pixel"][0].as_f64().unwrap(), s["gripper_pixel"][1].as_f64().unwrap()];
    assert!((0.0..1080.0).contains(&u) && (0.0..810.0).contains(&v), "gripper at ({u}, {v})");

    let (status, images) = server.json("GET", "/api/images", &json!(null));
    assert_eq!(status, 200);
    let ids: Vec<&str> = images.as_array().unwrap().iter().map(|i| i["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["lift-10", "lift-11", "lift-12"]);
    let (status, png) = server.request("GET", "/api/images/lift-11", b"");
    assert_eq!(status, 200);
    assert_eq!(png, std::fs::read(data.join("images/lift-11.png")).unwrap(), "the image is the folder's");

    // The page shows the stroke as the engine resamples it.
    let (status, p) = server.json("POST", "/api/drawings/preview", &drawing_json("lift-10", &stroke(), Some(20)));
    assert_eq!(status, 200, "{p}");
    let points = p["points"].as_array().unwrap();
    assert_eq!(points.len(), s["points"].as_u64().unwrap() as usize);
    assert!((points[0][0].as_f64().unwrap() - 500.0).abs() < 1.0);
    let closed: Vec<bool> = p["closed"].as_array().unwrap().iter().map(|c| c.as_bool().unwrap()).collect();
    assert!(!closed[0] && *closed.last().unwrap(), "closes half way");

    let (status, out) = server.json("POST", "/api/drawings", &drawing_json("lift-10", &stroke(), Some(20)));
    assert_eq!((status, out["name"].as_str()), (201, Some("lift-10")), "{out}");
    let saved = data.join("drawings/lift-10.json");
    let check = l2d2(&["drawing", "check", &saved.display().to_string(), "--json"]);
    assert_eq!(check.code, 0, "{}", check.stderr);
    assert_eq!(check.json()[0]["points"], 40);
    let text: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    assert_eq!((text["time_s"].as_f64(), text["gripper"][0]["index"].as_u64()), (Some(4.5), Some(20)));

    // A second drawing of the same image is refused; the first stays as it was.
    let (status, out) = server.json("POST", "/api/drawings", &drawing_json("lift-10", &stroke()[..5], None));
    assert_eq!(status, 409, "{out}");
    assert!(out["error"].as_str().unwrap().contains("exists already"), "{out}");
    assert_eq!(serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&saved).unwrap()).unwrap(), text);

    // Bad drawings get the engine's message, naming the field.
    let mut outside = stroke();
    outside.push([1200.0, 100.0]);
    for (body, needle) in [
        (
            drawing_json("lift-11", &outside, None),
            "`stroke[40]`: point (1200.0, 100.0) is outside the 1080 x 810 image",
        ),
        (drawing_json("lift-11", &stroke(), Some(40)), "`gripper[0].index`: 40 is out of range"),
        (drawing_json("lift-11", &[], None), "the stroke is empty"),
        (drawing_json("lift-99", &stroke(), None), "'lift-99' is not an image of this session"),
        (json!({"format": "l2d2-drawing"}), "missing field"),
    ] {
        let (status, out) = server.json("POST", "/api/drawings", &body);
        assert_eq!(status, 400, "{out}");
        let e = out["error"].as_str().unwrap();
        assert!(e.contains(needle), "expected `{needle}` in: {e}");
    }
    let (status, out) = server.request("POST", "/api/drawings", b"\xff\xfe not json");
    assert_eq!(status, 400, "{}", String::from_utf8_lossy(&out));
    assert_eq!(files(&data.join("drawings")), BTreeSet::from(["lift-10.json".to_string()]));

    let (status, list) = server.json("GET", "/api/drawings", &json!(null));
    assert_eq!(status, 200);
    assert_eq!(list[0]["name"], "lift-10");
    let (_, images) = server.json("GET", "/api/images", &json!(null));
    let drawn: Vec<bool> = images.as_array().unwrap().iter().map(|i| i["drawn"].as_bool().unwrap()).collect();
    assert_eq!(drawn, [true, false, false]);
}

#[test]
fn the_server_limits_bodies_and_keeps_every_name_inside_the_folder() {
    let root = temp_dir("webapp-hostile");
    let data = root.join("lift");
    let d = data.display().to_string();
    let server = Server::start(&["--task", "lift", "--data", &d, "--images", "2", "--body-limit", "65536"]);
    // A body over the limit is refused before it is read.
    let big = vec![b' '; 200_000];
    let (status, body) = server.request("POST", "/api/drawings", &big);
    assert_eq!(status, 413);
    let body: serde_json::Value = serde_json::from_slice(&body).expect("the API's JSON error body");
    assert!(body["error"].as_str().is_some_and(|e| !e.is_empty()), "{body}");
    // A stroke within the body limit but absurdly long is refused by the engine's bound.
    let server_big = {
        drop(server);
        Server::start(&["--task", "lift", "--data", &d, "--images", "2"])
    };
    let long: Vec<[f64; 2]> = (0..25_000).map(|k| [100.0 + (k % 800) as f64, 200.0]).collect();
    let (status, out) = server_big.json("POST", "/api/drawings", &drawing_json("lift-0", &long, None));
    assert_eq!(status, 400);
    assert!(out["error"].as_str().unwrap().contains("at most 20000"), "{out}");

    // Names from the URL or the drawing never become paths outside the folder.
    std::fs::write(root.join("secret.png"), b"not for the page").unwrap();
    for path in [
        "/api/images/..%2Fsecret",
        "/api/images/..%2F..%2Fsecret",
        "/api/images/%2e%2e",
        "/api/images/lift-0%2F..%2F..%2Fsession",
        "/api/images/..",
        "/api/train/rollouts/..%2F..%2Fsession.json",
        "/api/../session.json",
    ] {
        let (status, body) = server_big.request("GET", path, b"");
        assert!(status == 404 || status == 400, "{path}: {status} {}", String::from_utf8_lossy(&body));
        assert!(!body.starts_with(b"not for"), "{path} leaked a file");
    }
    for id in ["../secret", "..", "lift-0/../../x", ".hidden", "a\\b"] {
        let (status, out) = server_big.json("POST", "/api/drawings", &drawing_json(id, &stroke(), None));
        assert_eq!(status, 400, "{id}: {out}");
    }
    assert!(files(&data.join("drawings")).is_empty());
    assert_eq!(files(&root), BTreeSet::from(["lift".to_string(), "secret.png".to_string()]));

    // Another site's page cannot drive the server: not by a form or fetch from its origin, not
    // by rebinding its own name to 127.0.0.1; nothing is saved and the answer is the API's JSON.
    let addr = server_big.addr.as_str();
    let body = drawing_json("lift-0", &stroke(), None).to_string();
    let own = format!("http://{addr}");
    for (headers, status, needle) in [
        (vec![("Host", addr), ("Content-Type", "application/json"), ("Origin", "http://evil.example")], 403, "origin"),
        (
            vec![("Host", addr), ("Content-Type", "application/json"), ("Sec-Fetch-Site", "cross-site")],
            403,
            "another site",
        ),
        (vec![("Host", addr), ("Content-Type", "text/plain"), ("Origin", own.as_str())], 415, "application/json"),
        (vec![("Host", "evil.example:8642"), ("Content-Type", "application/json")], 403, "DNS rebinding"),
    ] {
        let (got, out) = super::http_with(addr, "POST", "/api/drawings", &headers, body.as_bytes());
        let out: serde_json::Value = serde_json::from_slice(&out).expect("a JSON error body");
        assert_eq!(got, status, "{headers:?}: {out}");
        assert!(out["error"].as_str().unwrap().contains(needle), "{headers:?}: {out}");
    }
    let (got, _) = super::http_with(addr, "GET", "/api/session", &[("Host", "evil.example")], b"");
    assert_eq!(got, 403, "a foreign Host is not answered, reads included");
    assert!(files(&data.join("drawings")).is_empty());
    // The page itself (same origin, as a browser sends it) still saves.
    let page = [
        ("Host", addr),
        ("Content-Type", "application/json"),
        ("Origin", own.as_str()),
        ("Sec-Fetch-Site", "same-origin"),
    ];
    let (got, out) = super::http_with(addr, "POST", "/api/drawings", &page, body.as_bytes());
    assert_eq!(got, 201, "{}", String::from_utf8_lossy(&out));
}

#[test]
fn a_hundred_concurrent_saves_lose_nothing_and_a_restart_resumes_the_session() {
    let root = temp_dir("webapp-concurrent");
    let data = root.join("push");
    let d = data.display().to_string();
    let server = Server::start(&["--task", "push", "--data", &d, "--images", "100"]);
    let addr = server.addr.clone();
    // 100 people (or tabs) saving 100 different images at once, and 10 more racing for one.
    let mut threads = Vec::new();
    for k in 0..110 {
        let addr = addr.clone();
        threads.push(std::thread::spawn(move || {
            let id = if k < 100 { format!("push-{k}") } else { "push-7".to_string() };
            let body = drawing_json(&id, &stroke(), Some(k % 40)).to_string();
            super::http(&addr, "POST", "/api/drawings", body.as_bytes()).0
        }));
    }
    let statuses: Vec<u16> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    assert!(statuses[..100].iter().all(|&s| s == 201 || s == 409), "{statuses:?}");
    let created = statuses.iter().filter(|&&s| s == 201).count();
    assert_eq!(created, 100, "one save per image succeeds: {statuses:?}");
    let saved = files(&data.join("drawings"));
    assert_eq!(saved.len(), 100);
    assert!(saved.iter().all(|f| !f.starts_with('.')), "no temporary file left");
    // Every saved file is whole.
    for f in &saved {
        let check = l2d2(&["drawing", "check", &data.join("drawings").join(f).display().to_string()]);
        assert_eq!(check.code, 0, "{f}: {}", check.stderr);
    }
    let image_time = std::fs::metadata(data.join("images/push-3.png")).unwrap().modified().unwrap();
    server.stop();

    // Started again (one more image), the app resumes: the images are reused, not rendered
    // again, the drawings are marked, and only the new image waits for a drawing.
    let server = Server::start(&["--task", "push", "--data", &d, "--images", "101"]);
    assert_eq!(std::fs::metadata(data.join("images/push-3.png")).unwrap().modified().unwrap(), image_time);
    let (_, s) = server.json("GET", "/api/session", &json!(null));
    assert_eq!((s["drawings"].as_u64(), s["images"].as_u64()), (Some(100), Some(101)));
    let (_, images) = server.json("GET", "/api/images", &json!(null));
    let waiting: Vec<&str> = images
        .as_array()
        .unwrap()
        .iter()
        .filter(|i| !i["drawn"].as_bool().unwrap())
        .map(|i| i["id"].as_str().unwrap())
        .collect();
    assert_eq!(waiting, ["push-100"]);
    // Another task's folder is refused with a clear message.
    drop(server);
    let r = l2d2(&["teach", "--task", "lift", "--data", &d, "--port", "0"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("this folder teaches task 'push'"), "{}", r.stderr);
}

#[test]
fn a_person_tele_operates_trains_and_watches_through_the_api() {
    let root = temp_dir("webapp-teleop");
    let data = root.join("lift");
    let d = data.display().to_string();
    // Drawings from the simulated drawer, so training has data; the physical demonstration
    // is driven through the API as the page drives it.
    let r = l2d2(&["draw", "--task", "lift", "--data", &d, "-n", "12", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let server = Server::start(&["--task", "lift", "--data", &d, "--images", "12", "--rollout-seeds", "1000..1002"]);
    let (status, out) = server.json("POST", "/api/teleop/step", &json!({"gripper": "open", "steps": 1}));
    assert_eq!(status, 409, "no recording yet: {out}");
    let (status, start) = server.json("POST", "/api/teleop/start", &json!({"seed": 3}));
    assert_eq!(status, 200, "{start}");
    let (status, again) = server.json("POST", "/api/teleop/start", &json!({"seed": 4}));
    assert_eq!(status, 409, "a second start while recording: {again}");
    assert!(again["error"].as_str().unwrap().contains("finish it"), "{again}");
    let z0 = start["tcp"][2].as_f64().unwrap();
    for _ in 0..10 {
        let (status, st) = server.json(
            "POST",
            "/api/teleop/step",
            &json!({"linear": [0.0, 0.0, -0.1], "gripper": "open", "steps": 10}),
        );
        assert_eq!(status, 200, "{st}");
    }
    let (status, st) = server.json("POST", "/api/teleop/step", &json!({"gripper": "close", "steps": 20}));
    assert_eq!(status, 200);
    assert!(st["closed"].as_bool().unwrap());
    assert!(z0 - st["tcp"][2].as_f64().unwrap() > 0.05, "went down: {st}");
    let (status, png) = server.request("GET", "/api/teleop/frame", b"");
    assert_eq!((status, &png[1..4]), (200, &b"PNG"[..]));
    let (status, bad) = server.json("POST", "/api/teleop/step", &json!({"gripper": "open", "steps": 500}));
    assert_eq!(status, 400);
    assert!(bad["error"].as_str().unwrap().contains("steps: expected 1..=50"), "{bad}");
    let (status, saved) = server.json("POST", "/api/teleop/finish", &json!(null));
    assert_eq!(status, 201, "{saved}");
    assert_eq!(saved["name"], "person-lift-3-1");
    assert_eq!(saved["frames"], 1 + 120 + 30);
    let demo: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("physical/person-lift-3-1.json")).unwrap()).unwrap();
    assert_eq!((demo["format"].as_str(), demo["scene_seed"].as_u64()), (Some("l2d2-physical-demo"), Some(3)));

    // Train: a bad method, then L2D2 on the 12 drawings and the one physical demonstration.
    let (status, out) = server.json("POST", "/api/train", &json!({"method": "magic"}));
    assert_eq!(status, 400);
    assert!(out["error"].as_str().unwrap().contains("no method named 'magic'"), "{out}");
    let (status, out) = server.json("POST", "/api/train", &json!({"method": "L2D2"}));
    assert_eq!(status, 202, "{out}");
    let (status, _) = server.json("POST", "/api/train", &json!({"method": "Teleop"}));
    assert_eq!(status, 409, "one job at a time");
    let done = loop {
        std::thread::sleep(std::time::Duration::from_millis(500));
        let (_, st) = server.json("GET", "/api/train", &json!(null));
        if st["state"] != "running" {
            break st;
        }
    };
    assert_eq!(done["state"], "done", "{done}");
    assert_eq!((done["drawings"].as_u64(), done["physical"].as_u64()), (Some(12), Some(1)));
    let rows = done["rollouts"].as_array().unwrap();
    assert_eq!(rows.iter().map(|r| r["seed"].as_u64().unwrap()).collect::<Vec<_>>(), [1000, 1001]);
    for seed in [1000, 1001] {
        let (status, gif) = server.request("GET", &format!("/api/train/rollouts/{seed}"), b"");
        assert_eq!((status, &gif[..6]), (200, &b"GIF89a"[..]));
        let frames = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(gif)).unwrap();
        let n = image::AnimationDecoder::into_frames(frames).count();
        assert!(n > 20, "seed {seed}: {n} frames");
    }
    assert!(data.join("models/l2d2/model.json").is_file());
    // The model the button trained rolls out from the command line too.
    let model = data.join("models/l2d2").display().to_string();
    let r = l2d2(&["rollout", "--model", &model, "--seeds", "1000..1002", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let cli: Vec<f64> =
        r.json()["rollouts"].as_array().unwrap().iter().map(|x| x["success"].as_f64().unwrap()).collect();
    let web: Vec<f64> = rows.iter().map(|x| x["success"].as_f64().unwrap()).collect();
    assert_eq!(cli, web, "the same policy and seeds give the same scores");
}
