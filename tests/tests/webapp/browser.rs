//! The page in a real browser: Debian's headless Chromium driven over WebDriver
//! (chromedriver), with pen strokes, key presses and clicks as a person makes them. Screenshots
//! of each page go to `target/e2e-artifacts/`.

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use fantoccini::actions::{Actions, InputSource, KeyAction, KeyActions, PenActions, PointerAction, TouchActions};
use fantoccini::key::Key;
use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{Value, json};

use super::Server;
use crate::{l2d2, root, temp_dir};

/// A chromedriver process, stopped when dropped.
struct Driver {
    child: Child,
    url: String,
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn find(var: &str, default: &str) -> PathBuf {
    let path = std::env::var_os(var).map_or_else(|| PathBuf::from(default), PathBuf::from);
    assert!(
        path.is_file(),
        "{} not found: the browser tests need Debian's chromium and chromium-driver \
         (`apt-get install chromium chromium-driver`; scripts/test.sh installs them), or {var} set",
        path.display()
    );
    path
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).map(|a| a.port()).expect("a free port")
}

fn chromedriver() -> Driver {
    let exe = find("CHROMEDRIVER", "/usr/bin/chromedriver");
    let port = free_port();
    let child = Command::new(exe)
        .arg(format!("--port={port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start chromedriver");
    let url = format!("http://127.0.0.1:{port}");
    let start = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(start.elapsed() < Duration::from_secs(30), "chromedriver did not start on port {port}");
        std::thread::sleep(Duration::from_millis(100));
    }
    Driver { child, url }
}

async fn browser(driver: &Driver) -> Client {
    browser_as(driver, "desktop", None).await
}

/// A Chromium session; `phone` emulates a touch screen of that many CSS pixels (width,
/// height) at 3 device pixels each, as a phone's browser shows the page.
async fn browser_as(driver: &Driver, profile: &str, phone: Option<(u32, u32)>) -> Client {
    let chromium = find("CHROMIUM", "/usr/bin/chromium");
    let profile = temp_dir(&format!("webapp-chromium-{profile}"));
    let mut options = json!({
        "binary": chromium,
        // No network beyond localhost here: the background services would only fail.
        "args": [
            "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
            "--disable-quic", "--no-first-run", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--window-size=1500,1000",
            format!("--user-data-dir={}", profile.display()),
        ],
    });
    if let Some((width, height)) = phone {
        options["mobileEmulation"] =
            json!({"deviceMetrics": {"width": width, "height": height, "pixelRatio": 3.0, "touch": true}});
    }
    let caps = json!({ "goog:chromeOptions": options });
    let Value::Object(caps) = caps else { unreachable!() };
    ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
        .capabilities(caps)
        .connect(&driver.url)
        .await
        .expect("a Chromium session through chromedriver")
}

async fn screenshot(c: &Client, name: &str) {
    let dir = root().join("target/e2e-artifacts");
    std::fs::create_dir_all(&dir).unwrap();
    let png = c.screenshot().await.expect("screenshot");
    std::fs::write(dir.join(format!("{name}.png")), png).unwrap();
}

/// Waits until `script` (a function body) returns true.
async fn wait_until(c: &Client, what: &str, script: &str, timeout: Duration) {
    let start = Instant::now();
    loop {
        if c.execute(script, vec![]).await.expect("script").as_bool() == Some(true) {
            return;
        }
        if start.elapsed() > timeout {
            let msg = c.execute("return document.body.innerText", vec![]).await.unwrap_or_default();
            panic!("timed out waiting for {what}; the page says:\n{msg}");
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn text(c: &Client, id: &str) -> String {
    c.find(Locator::Id(id)).await.expect(id).text().await.expect("text")
}

async fn click(c: &Client, id: &str) {
    c.find(Locator::Id(id)).await.expect(id).click().await.expect("click");
}

async fn keys(c: &Client, id: &str, k: &str) {
    c.find(Locator::Id(id)).await.expect(id).send_keys(k).await.expect("keys");
}

/// The viewport position of image pixel `p` on the drawing canvas.
async fn viewport(c: &Client, p: [f64; 2]) -> (f64, f64) {
    let r = c
        .execute(
            "const c = document.getElementById('draw-canvas'), r = c.getBoundingClientRect();
             return [r.left + arguments[0] * r.width / c.width, r.top + arguments[1] * r.height / c.height];",
            vec![json!(p[0]), json!(p[1])],
        )
        .await
        .expect("canvas position");
    (r[0].as_f64().unwrap(), r[1].as_f64().unwrap())
}

/// A pen stroke through image pixels `path` (pressed at the first, lifted at the last).
async fn pen_stroke(c: &Client, path: &[[f64; 2]]) {
    let mut pen = PenActions::new("pen".into());
    for (k, p) in path.iter().enumerate() {
        let (x, y) = viewport(c, *p).await;
        pen = pen.then(PointerAction::MoveTo { duration: Some(Duration::from_millis(15)), x: x.round(), y: y.round() });
        if k == 0 {
            pen = pen.then(PointerAction::Down { button: 0 });
        }
    }
    pen = pen.then(PointerAction::Up { button: 0 });
    c.perform_actions(pen).await.expect("pen stroke");
}

async fn page_stroke(c: &Client) -> Vec<[f64; 2]> {
    let v = c.execute("return draw.stroke", vec![]).await.expect("stroke");
    serde_json::from_value(v).expect("stroke points")
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

fn lerp(a: [f64; 2], b: [f64; 2], n: usize) -> Vec<[f64; 2]> {
    (0..=n).map(|k| k as f64 / n as f64).map(|t| [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]).collect()
}

#[test]
fn a_person_draws_tele_operates_trains_and_watches_in_a_real_browser() {
    let driver = chromedriver();
    let root_dir = temp_dir("webapp-browser");
    let data = root_dir.join("lift");
    let d = data.display().to_string();
    let server = Server::start(&["--task", "lift", "--data", &d, "--images", "3", "--rollout-seeds", "1000..1002"]);
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    rt.block_on(async {
        let c = browser(&driver).await;
        c.goto(&server.url()).await.expect("open the page");
        wait_until(&c, "the page to load", "return document.body.dataset.ready === 'true'", Duration::from_secs(30)).await;
        let (_, session) = server.json("GET", "/api/session", &Value::Null);
        let gripper = [session["gripper_pixel"][0].as_f64().unwrap(), session["gripper_pixel"][1].as_f64().unwrap()];
        let home_z = session["home_rpy_rad"][2].as_f64().unwrap();
        assert!(text(&c, "progress").await.starts_with("image 1 of 3 (lift-0"));

        // Draw: from the gripper down to the cube (as segmentation found it), then up and aside.
        let meta = read_json(&data.join("images/lift-0.json"));
        let cube = [meta["object_pixels"][0]["pixel"][0].as_f64().unwrap(), meta["object_pixels"][0]["pixel"][1].as_f64().unwrap()];
        let above = [cube[0] + 80.0, cube[1] - 120.0];
        let mut path = lerp(gripper, cube, 15);
        path.extend(lerp(cube, above, 10).into_iter().skip(1));
        pen_stroke(&c, &path).await;
        wait_until(&c, "the engine's preview of the stroke", "return draw.preview !== null", Duration::from_secs(10)).await;
        let stroke = page_stroke(&c).await;
        assert!(stroke.len() > 15, "{} points", stroke.len());
        assert_eq!(stroke[0], gripper, "the path starts at the gripper");
        let last = stroke[stroke.len() - 1];
        assert!((last[0] - above[0]).abs() < 3.0 && (last[1] - above[1]).abs() < 3.0, "ends at {last:?}");

        // Undo removes the whole pen stroke, redo brings it back.
        click(&c, "undo").await;
        assert!(page_stroke(&c).await.is_empty());
        click(&c, "redo").await;
        assert_eq!(page_stroke(&c).await, stroke);

        // Rotation keyframes: the start as it is, the end turned 0.5 rad about z with the slider.
        keys(&c, "point", &Key::Home.to_string()).await;
        click(&c, "set-rotation").await;
        keys(&c, "point", &Key::End.to_string()).await;
        keys(&c, "rot-z", &Key::Right.to_string().repeat(50)).await;
        click(&c, "set-rotation").await;
        // Close where the stroke reaches the cube, open at the end.
        let at_cube = (0..stroke.len())
            .min_by(|&a, &b| {
                let d = |p: [f64; 2]| (p[0] - cube[0]).hypot(p[1] - cube[1]);
                d(stroke[a]).total_cmp(&d(stroke[b]))
            })
            .unwrap();
        keys(&c, "point", &format!("{}{}", Key::Home, Key::Right.to_string().repeat(at_cube))).await;
        click(&c, "mark-close").await;
        keys(&c, "point", &Key::End.to_string()).await;
        click(&c, "mark-open").await;
        wait_until(&c, "the preview", "return draw.preview !== null", Duration::from_secs(10)).await;
        screenshot(&c, "webapp-draw").await;
        click(&c, "save").await;
        wait_until(&c, "the save", "return document.getElementById('message').textContent.startsWith('saved lift-0')", Duration::from_secs(10)).await;

        // What was written is what was drawn, and the engine's own check accepts it.
        let file = data.join("drawings/lift-0.json");
        let saved = read_json(&file);
        let points: Vec<[f64; 2]> = serde_json::from_value(saved["stroke"].clone()).unwrap();
        assert_eq!(points, stroke, "points in the order drawn");
        let n = stroke.len() as u64 - 1;
        let rot = saved["rotations"].as_array().unwrap();
        assert_eq!(rot.len(), 2, "{saved}");
        assert_eq!((rot[0]["index"].as_u64(), rot[1]["index"].as_u64()), (Some(0), Some(n)));
        let turn = rot[1]["rpy_rad"][2].as_f64().unwrap() - home_z;
        assert!((turn - 0.5).abs() < 0.011, "turned {turn} rad");
        assert_eq!(
            saved["gripper"],
            json!([{"index": at_cube, "action": "close"}, {"index": n, "action": "open"}]),
        );
        assert!(saved["time_s"].as_f64().unwrap() > 0.0);
        let check = l2d2(&["drawing", "check", &file.display().to_string(), "--json"]);
        assert_eq!(check.code, 0, "{}", check.stderr);

        // The next image comes up; a drawing the engine refuses shows its message.
        assert!(text(&c, "progress").await.starts_with("image 2 of 3 (lift-1"));
        pen_stroke(&c, &lerp(gripper, cube, 5)).await;
        c.execute("draw.stroke.push([5000, 10])", vec![]).await.unwrap();
        // First the page's own warnings (a point off the image, no Close mark on a lift), then
        // Save anyway gets the engine's refusal.
        click(&c, "save").await;
        let msg = text(&c, "message").await;
        assert!(msg.contains("is outside the image") && msg.contains("no Close mark"), "{msg}");
        assert_eq!(text(&c, "save").await, "Save anyway");
        click(&c, "save").await;
        wait_until(&c, "the error", "return document.getElementById('message').className === 'error'", Duration::from_secs(10)).await;
        let msg = text(&c, "message").await;
        assert!(msg.contains("is outside the 1080 x 810 image"), "{msg}");
        assert!(!data.join("drawings/lift-1.json").exists());

        // Tele-operate: down with F, close with Space, up with R, then save.
        click(&c, "tab-teleop").await;
        click(&c, "teleop-start").await;
        wait_until(&c, "recording", "return document.getElementById('teleop-status').textContent.startsWith('recording')", Duration::from_secs(10)).await;
        let hold = |k: char, ms: u64| {
            KeyActions::new("keys".into())
                .then(KeyAction::Down { value: k })
                .pause(Duration::from_millis(ms))
                .then(KeyAction::Up { value: k })
        };
        c.perform_actions(hold('f', 1500)).await.unwrap();
        c.perform_actions(hold(' ', 50)).await.unwrap();
        tokio::time::sleep(Duration::from_millis(800)).await;
        c.perform_actions(hold('r', 1000)).await.unwrap();
        wait_until(&c, "a camera frame", "const i = document.getElementById('teleop-frame'); return i.complete && i.naturalWidth > 0", Duration::from_secs(10)).await;
        screenshot(&c, "webapp-teleop").await;
        click(&c, "teleop-finish").await;
        wait_until(&c, "the saved demonstration", "return document.getElementById('teleop-message').textContent.startsWith('saved person-lift-')", Duration::from_secs(20)).await;
        let demos: Vec<PathBuf> = std::fs::read_dir(data.join("physical")).unwrap().map(|e| e.unwrap().path()).collect();
        assert_eq!(demos.len(), 1);
        let demo = read_json(&demos[0]);
        let z: Vec<f64> = demo["frames"].as_array().unwrap().iter().map(|f| f["tcp"]["xyz"][2].as_f64().unwrap()).collect();
        let lowest = z.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(z[0] - lowest > 0.04, "went down from {} to {lowest}", z[0]);
        assert!(z[z.len() - 1] - lowest > 0.02, "and up again to {}", z[z.len() - 1]);
        let closed: Vec<bool> = demo["frames"].as_array().unwrap().iter().map(|f| f["closed"].as_bool().unwrap()).collect();
        assert!(!closed[0] && closed[closed.len() - 1], "the gripper closed on Space");

        // Train the default method (L2D2-A) on the one drawing and the one demonstration, and
        // watch the rollouts.
        click(&c, "tab-train").await;
        assert_eq!(c.execute("return document.getElementById('method').value", vec![]).await.unwrap(), "L2D2-A");
        click(&c, "train").await;
        wait_until(&c, "training and rollouts", "return document.getElementById('train-status').textContent.includes('success')", Duration::from_secs(400)).await;
        wait_until(&c, "the animations", "const im = [...document.querySelectorAll('#rollouts img')]; return im.length === 2 && im.every(i => i.complete && i.naturalWidth > 0)", Duration::from_secs(20)).await;
        let rows = c.execute("return document.querySelectorAll('#train-table tbody tr').length", vec![]).await.unwrap();
        assert_eq!(rows, 2);
        let advice = text(&c, "train-advice").await;
        assert!(advice.contains("nearest measured setting") && advice.contains("In the sweep,"), "{advice}");
        screenshot(&c, "webapp-train").await;
        assert!(data.join("models/l2d2-a/rollouts/rollout-1001.gif").is_file());
        c.close().await.unwrap();
    });
}

/// A touch stroke through image pixels `path` (a finger down at the first, lifted at the last).
async fn touch_stroke(c: &Client, path: &[[f64; 2]]) {
    let mut finger = TouchActions::new("finger".into());
    for (k, p) in path.iter().enumerate() {
        let (x, y) = viewport(c, *p).await;
        finger = finger.then(PointerAction::MoveTo {
            duration: Some(Duration::from_millis(15)),
            x: x.round(),
            y: y.round(),
        });
        if k == 0 {
            finger = finger.then(PointerAction::Down { button: 0 });
        }
    }
    finger = finger.then(PointerAction::Up { button: 0 });
    c.perform_actions(finger).await.expect("touch stroke");
}

/// The page scrolls sideways only if something is wider than the screen.
async fn fits_the_width(c: &Client, page: &str) {
    let w =
        c.execute("return [document.documentElement.scrollWidth, window.innerWidth]", vec![]).await.expect("widths");
    let (scroll, inner) = (w[0].as_f64().unwrap(), w[1].as_f64().unwrap());
    assert!(scroll <= inner, "{page}: the page is {scroll} px wide on a {inner} px screen");
}

#[test]
fn on_a_phone_the_page_fits_and_a_finger_draws_marks_and_turns_the_gripper() {
    let driver = chromedriver();
    let data = temp_dir("webapp-phone").join("lift");
    let d = data.display().to_string();
    let server = Server::start(&["--task", "lift", "--data", &d, "--images", "2", "--rollout-seeds", "1000..1001"]);
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    rt.block_on(async {
        let c = browser_as(&driver, "phone", Some((390, 844))).await;
        c.goto(&server.url()).await.expect("open the page");
        wait_until(&c, "the page to load", "return document.body.dataset.ready === 'true'", Duration::from_secs(30)).await;
        let inner = c.execute("return window.innerWidth", vec![]).await.unwrap().as_f64().unwrap();
        assert_eq!(inner, 390.0, "the emulated phone's width");
        fits_the_width(&c, "draw").await;
        // The image takes the screen's width, and the instruction is above it.
        let (canvas_w, instr_top, canvas_top) = {
            let v = c
                .execute(
                    "const r = document.getElementById('draw-canvas').getBoundingClientRect();
                     return [r.width, document.querySelector('#page-draw .instructions').getBoundingClientRect().top, r.top]",
                    vec![],
                )
                .await
                .unwrap();
            (v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap())
        };
        assert!(canvas_w >= 360.0, "the image is {canvas_w} px wide on a 390 px screen");
        assert!(instr_top < canvas_top, "the instruction sits above the image");

        // A finger draws from the gripper to the cube and up.
        let (_, session) = server.json("GET", "/api/session", &Value::Null);
        let gripper = [session["gripper_pixel"][0].as_f64().unwrap(), session["gripper_pixel"][1].as_f64().unwrap()];
        let home_z = session["home_rpy_rad"][2].as_f64().unwrap();
        let meta = read_json(&data.join("images/lift-0.json"));
        let cube = [meta["object_pixels"][0]["pixel"][0].as_f64().unwrap(), meta["object_pixels"][0]["pixel"][1].as_f64().unwrap()];
        let mut path = lerp(gripper, cube, 12);
        path.extend(lerp(cube, [cube[0], cube[1] - 100.0], 6).into_iter().skip(1));
        touch_stroke(&c, &path).await;
        let stroke = page_stroke(&c).await;
        assert!(stroke.len() > 10, "{} points", stroke.len());
        assert_eq!(stroke[0], gripper);

        // Save warns first: a lift without a Close mark.
        click(&c, "save").await;
        let msg = text(&c, "message").await;
        assert!(msg.contains("no Close mark"), "{msg}");
        assert!(!data.join("drawings/lift-0.json").exists());

        // Close by tapping the stroke at the cube.
        c.find(Locator::Css("input[name=tap-mode][value=close]")).await.unwrap().click().await.unwrap();
        let at_cube = (0..stroke.len())
            .min_by(|&a, &b| {
                let d = |p: [f64; 2]| (p[0] - cube[0]).hypot(p[1] - cube[1]);
                d(stroke[a]).total_cmp(&d(stroke[b]))
            })
            .unwrap();
        touch_stroke(&c, &[stroke[at_cube]]).await;
        let marks = c.execute("return draw.gripper", vec![]).await.unwrap();
        assert_eq!(marks, json!([{"index": at_cube, "action": "close"}]), "a tap marks the nearest stroke point");
        assert_eq!(page_stroke(&c).await, stroke, "a tap in mark mode does not draw");
        c.execute("window.scrollTo(0, 0)", vec![]).await.unwrap();
        screenshot(&c, "webapp-phone-marked").await;

        // Two fingers spreading apart zoom the image, and neither draws nor marks.
        let centre = [stroke[at_cube][0] + 60.0, stroke[at_cube][1] + 60.0];
        let mut fingers = Vec::new();
        for (id, dir) in [("f1", -1.0), ("f2", 1.0)] {
            let a = viewport(&c, [centre[0] + dir * 15.0, centre[1]]).await;
            let b = viewport(&c, [centre[0] + dir * 60.0, centre[1]]).await;
            fingers.push(
                TouchActions::new(id.into())
                    .then(PointerAction::MoveTo { duration: None, x: a.0.round(), y: a.1.round() })
                    .then(PointerAction::Down { button: 0 })
                    .then(PointerAction::MoveTo {
                        duration: Some(Duration::from_millis(300)),
                        x: b.0.round(),
                        y: b.1.round(),
                    })
                    .then(PointerAction::Up { button: 0 }),
            );
        }
        let f2 = fingers.pop().unwrap();
        let f1 = fingers.pop().unwrap();
        c.perform_actions(Actions::from(f1).and(f2)).await.expect("a pinch");
        let zoom = c.execute("return draw.zoom", vec![]).await.unwrap().as_f64().unwrap();
        assert!(zoom > 1.5, "the pinch zoomed to {zoom}");
        assert_eq!(page_stroke(&c).await, stroke, "a pinch draws nothing");
        assert_eq!(c.execute("return draw.gripper.length", vec![]).await.unwrap(), 1, "nor marks");
        c.execute("setZoom(1)", vec![]).await.unwrap();
        fits_the_width(&c, "draw, zoomed back").await;

        // Turn the gripper at the last point with the slider alone (no Set rotation button).
        keys(&c, "point", &Key::End.to_string()).await;
        keys(&c, "rot-z", &Key::Right.to_string().repeat(30)).await;
        screenshot(&c, "webapp-phone-draw").await;
        click(&c, "save").await;
        wait_until(&c, "the save", "return document.getElementById('message').textContent.startsWith('saved lift-0')", Duration::from_secs(10)).await;
        let saved = read_json(&data.join("drawings/lift-0.json"));
        let rot = saved["rotations"].as_array().unwrap();
        assert_eq!(rot.len(), 1, "{saved}");
        assert_eq!(rot[0]["index"].as_u64(), Some(stroke.len() as u64 - 1));
        let turn = rot[0]["rpy_rad"][2].as_f64().unwrap() - home_z;
        assert!((turn - 0.3).abs() < 0.011, "turned {turn} rad");

        // The other tabs fit too; before Start the tele-op view is a placeholder, not a broken image.
        click(&c, "tab-teleop").await;
        fits_the_width(&c, "tele-operate").await;
        // As drawn, not only as marked: a rule's display must not undo `hidden`.
        let shown = c
            .execute(
                "const on = (id) => getComputedStyle(document.getElementById(id)).display !== 'none';
                 return [on('teleop-frame'), on('teleop-placeholder')]",
                vec![],
            )
            .await
            .unwrap();
        assert_eq!(shown, json!([false, true]), "before Start: the placeholder, not a broken image");
        screenshot(&c, "webapp-phone-teleop").await;
        click(&c, "tab-train").await;
        fits_the_width(&c, "train").await;

        // The server stops: the page says so (within its 5 s check).
        drop(server);
        wait_until(&c, "the stopped server to be noticed", "return !document.getElementById('offline').hidden", Duration::from_secs(15)).await;
        let banner = text(&c, "offline").await;
        assert!(banner.contains("server stopped"), "{banner}");
        c.close().await.unwrap();
    });
}
