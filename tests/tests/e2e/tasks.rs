//! The tasks through the command line: the expert solves every one, images render.

use crate::{l2d2, temp_dir};

#[test]
fn the_expert_solves_every_task() {
    for task in ["lift", "push", "pick-place", "scoop", "set-table"] {
        let r = l2d2(&["expert", "--task", task, "--seeds", "0..20", "--json"]);
        assert_eq!(r.code, 0, "{task}: {}", r.stderr);
        let j = r.json();
        assert_eq!(j["task"], task);
        let runs = j["runs"].as_array().unwrap();
        assert_eq!(runs.len(), 20);
        let perfect = runs.iter().filter(|r| r["success"].as_f64().unwrap() > 0.999).count();
        assert!(perfect >= 19, "{task}: the expert scores 1.0 on only {perfect} of 20 seeds: {}", r.stdout);
        for run in runs {
            assert!(run["segments"].as_object().unwrap().values().all(|v| (0.0..=1.0).contains(&v.as_f64().unwrap())));
        }
    }
}

#[test]
fn tasks_are_listed_with_prompts() {
    let r = l2d2(&["tasks", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let lift = j.as_array().unwrap().iter().find(|t| t["name"] == "lift").unwrap();
    assert_eq!(lift["prompts"][0], "red cube");
    assert_eq!(lift["dynamics"][0], "grasp-attach");
    assert!(lift["description"].as_str().unwrap().contains("lift"));
}

#[test]
fn render_writes_an_image_of_the_camera_size() {
    let dir = crate::temp_dir("render");
    let out = dir.join("push.png");
    let r = l2d2(&[
        "render",
        "--task",
        "push",
        "--seed",
        "4",
        "-o",
        out.to_str().unwrap(),
        "--overlay-expert",
        "--overlay-region",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let img = image::open(&out).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (1080, 810));
    // The blue bowl is in the picture.
    let blue = img.pixels().filter(|p| p[2] > 150 && p[0] < 80 && p[1] < 110).count();
    assert!(blue > 300, "{blue} blue pixels");
    let r = l2d2(&["render", "--task", "no-such-task", "-o", out.to_str().unwrap()]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("no task plugin named 'no-such-task'"), "{}", r.stderr);
}

#[test]
fn seed_ranges_are_checked_before_they_are_built() {
    for (seeds, needle) in [
        ("0..18446744073709551615", "gives 18446744073709551615 seeds; expected 1 to 100000"),
        ("5..=4", "gives 0 seeds"),
        ("0..=100000", "gives 100001 seeds"),
        ("a..b", "expected N, A..B, A..=B or a,b,c"),
    ] {
        let r = l2d2(&["expert", "--task", "lift", "--seeds", seeds]);
        assert_eq!(r.code, 2, "{seeds}: {}", r.stderr);
        assert!(r.stderr.contains(needle), "{seeds}: {}", r.stderr);
    }
}

#[test]
fn expert_strip_shows_the_episode_from_start_to_end() {
    let dir = temp_dir("strip");
    let out = dir.join("strip.png");
    let r = l2d2(&["expert", "--task", "pick-place", "--seeds", "2,3", "--strip", out.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let img = image::open(&out).unwrap().to_rgb8();
    // 4 x 2 tiles of 480 x 360 with 4-pixel gutters.
    assert_eq!((img.width(), img.height()), (4 * 480 + 3 * 4, 2 * 360 + 4));
    let tile = |i: u32| {
        let (x0, y0) = ((i % 4) * 484, (i / 4) * 364);
        (0..360).flat_map(move |y| (0..480).map(move |x| (x0 + x, y0 + y))).collect::<Vec<_>>()
    };
    let differ = |a: u32, b: u32| {
        tile(a).iter().zip(tile(b)).filter(|(p, q)| img.get_pixel(p.0, p.1) != img.get_pixel(q.0, q.1)).count()
    };
    // The arm moves between the first frame and the last, and between neighbours.
    assert!(differ(0, 7) > 2000, "first and last frames differ in {} pixels", differ(0, 7));
    assert!(differ(0, 1) > 500);
    // The gutter is white; each tile's time stamp sits on a light box at its top left, over the
    // grey floor.
    assert_eq!(img.get_pixel(481, 100), &image::Rgb([255, 255, 255]));
    for i in [0, 7] {
        let (x0, y0) = ((i % 4) * 484, (i / 4) * 364);
        let p = img.get_pixel(x0 + 8, y0 + 8);
        assert!(p.0.iter().all(|&c| c > 200), "tile {i}: {p:?} under the stamp");
        let floor = img.get_pixel(x0 + 8, y0 + 200);
        assert!(floor.0.iter().all(|&c| c < 180), "tile {i}: the floor is {floor:?}");
    }
}
