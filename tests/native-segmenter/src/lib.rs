//! `native-color`: a native segmenter speaking the l2d2 C ABI v1. It finds pixels of the colour
//! a prompt names (red, blue, green, yellow) by the same hue rule as the `color` plugin, so
//! the tests can compare the two backends.

use std::ffi::{CStr, CString, c_char};

#[unsafe(no_mangle)]
pub extern "C" fn l2d2_segmenter_abi_version() -> u32 {
    1
}

#[unsafe(no_mangle)]
pub extern "C" fn l2d2_segmenter_name() -> *const c_char {
    c"native-color".as_ptr()
}

fn hsv(r: u8, g: u8, b: u8) -> (f32, f32, f32) {
    let (r, g, b) = (f32::from(r) / 255.0, f32::from(g) / 255.0, f32::from(b) / 255.0);
    let max = r.max(g).max(b);
    let d = max - r.min(g).min(b);
    let h = if d <= 1e-6 {
        0.0
    } else if max == r {
        60.0 * (((g - b) / d).rem_euclid(6.0))
    } else if max == g {
        60.0 * ((b - r) / d + 2.0)
    } else {
        60.0 * ((r - g) / d + 4.0)
    };
    (h, if max <= 1e-6 { 0.0 } else { d / max }, max)
}

/// Parses a JSON array of plain strings (no escapes beyond \" and \\).
fn parse_prompts(json: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let (mut inside, mut escape) = (false, false);
    for c in json.chars() {
        match (inside, escape, c) {
            (true, true, _) => {
                cur.push(c);
                escape = false;
            }
            (true, false, '\\') => escape = true,
            (true, false, '"') => {
                out.push(std::mem::take(&mut cur));
                inside = false;
            }
            (true, false, _) => cur.push(c),
            (false, _, '"') => inside = true,
            _ => {}
        }
    }
    out
}

fn hue_of(prompt: &str) -> Option<f32> {
    let p = prompt.to_lowercase();
    [("red", 0.0), ("yellow", 50.0), ("green", 130.0), ("blue", 224.0)]
        .iter()
        .find(|(w, _)| p.split(' ').any(|x| x == *w))
        .map(|(_, h)| *h)
}

/// # Safety
/// `rgba` must hold `width * height * 4` bytes; `prompts` must be a NUL-terminated string;
/// `out` must be writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn l2d2_segmenter_segment(
    rgba: *const u8,
    width: u32,
    height: u32,
    prompts: *const c_char,
    out: *mut *mut c_char,
) -> i32 {
    let (w, h) = (width as usize, height as usize);
    // SAFETY: the caller passes a buffer of w*h*4 bytes and a NUL-terminated prompt list.
    let pixels = unsafe { std::slice::from_raw_parts(rgba, w * h * 4) };
    let prompts = parse_prompts(&unsafe { CStr::from_ptr(prompts) }.to_string_lossy());
    let hsvs: Vec<(f32, f32, f32)> = pixels.chunks_exact(4).map(|p| hsv(p[0], p[1], p[2])).collect();
    let mut dets = Vec::new();
    for (k, prompt) in prompts.iter().enumerate() {
        let Some(target) = hue_of(prompt) else { continue };
        let mask: Vec<bool> = hsvs
            .iter()
            .map(|&(hh, s, v)| {
                let dh = (hh - target).abs();
                s >= 0.4 && v > 0.12 && dh.min(360.0 - dh) <= 18.0
            })
            .collect();
        // Largest 4-connected blob.
        let mut seen = vec![false; mask.len()];
        let mut best: Vec<usize> = Vec::new();
        for start in 0..mask.len() {
            if !mask[start] || seen[start] {
                continue;
            }
            let (mut blob, mut stack) = (Vec::new(), vec![start]);
            seen[start] = true;
            while let Some(i) = stack.pop() {
                blob.push(i);
                let (x, y) = (i % w, i / w);
                for (ok, j) in
                    [(x > 0, i.wrapping_sub(1)), (x + 1 < w, i + 1), (y > 0, i.wrapping_sub(w)), (y + 1 < h, i + w)]
                {
                    if ok && mask[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
            if blob.len() > best.len() {
                best = blob;
            }
        }
        if best.len() < 12 {
            continue;
        }
        best.sort_unstable();
        let n = best.len() as f64;
        let (su, sv) = best.iter().fold((0.0, 0.0), |(a, b), &i| (a + (i % w) as f64 + 0.5, b + (i / w) as f64 + 0.5));
        let (u0, u1) = best.iter().fold((w, 0), |(a, b), &i| (a.min(i % w), b.max(i % w + 1)));
        let (v0, v1) = (best[0] / w, best[best.len() - 1] / w + 1);
        let mut runs = Vec::new();
        let mut i = 0;
        while i < best.len() {
            let start = best[i];
            let mut len = 1;
            while i + len < best.len() && best[i + len] == start + len {
                len += 1;
            }
            runs.push(format!("{start},{len}"));
            i += len;
        }
        dets.push(format!(
            "{{\"prompt_index\":{k},\"label\":{:?},\"score\":{},\"centroid\":[{},{}],\"bbox\":[{u0},{v0},{u1},{v1}],\"mask_runs\":[{}]}}",
            prompt,
            1.0 - (-n / 150.0).exp(),
            su / n,
            sv / n,
            runs.join(",")
        ));
    }
    let json = CString::new(format!("[{}]", dets.join(","))).unwrap_or_default();
    // SAFETY: the caller passes a writable pointer; the string is freed by l2d2_segmenter_free.
    unsafe { *out = json.into_raw() };
    0
}

/// # Safety
/// `s` must come from `l2d2_segmenter_segment`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn l2d2_segmenter_free(s: *mut c_char) {
    if !s.is_null() {
        // SAFETY: the pointer came from CString::into_raw above.
        drop(unsafe { CString::from_raw(s) });
    }
}
