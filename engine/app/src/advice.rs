//! What to teach next: a folder's amount of data set against the measured data-efficiency
//! sweep (`reproduce --experiment data-efficiency`, docs/reproducing.md), so `l2d2 train` and
//! the web app's Train button can say how this much data did in the sweep and whether more
//! drawings or more physical demonstrations helped more there.
//!
//! The table ships with the binary (`assets/measured/data-efficiency.json`, the sweep's cells
//! with their provenance); it is measured data, not a model of any folder, and the advice
//! says which measured setting it compares with.

use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

const TABLE: &str = include_str!("../assets/measured/data-efficiency.json");

/// One measured cell of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasuredCell {
    /// The task.
    pub task: String,
    /// The method's label (Teleop is the 0-drawings line).
    pub method: String,
    /// Physical demonstrations.
    pub physical: usize,
    /// Drawings.
    pub drawings: usize,
    /// Success across master seeds (the mean of their means).
    pub success_mean: f64,
    /// Its 95% interval, when there were two or more master seeds.
    pub ci95: Option<(f64, f64)>,
}

#[derive(Debug, Deserialize)]
struct Table {
    format: String,
    source: String,
    cells: Vec<MeasuredCell>,
}

fn table() -> &'static Table {
    static T: OnceLock<Table> = OnceLock::new();
    T.get_or_init(|| {
        // Compiled in and checked by this module's tests: a broken table is a build defect.
        let t: Table = serde_json::from_str(TABLE).expect("assets/measured/data-efficiency.json parses");
        assert_eq!(t.format, "l2d2-data-efficiency-table");
        t
    })
}

/// How this much data did in the sweep, and what helped more from there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Advice {
    /// The task whose measurements are used (this one, or the measured task nearest it).
    pub measured_task: String,
    /// The measured setting nearest the folder's data.
    pub nearest: MeasuredCell,
    /// The measured setting with more drawings (at the nearest physical count), if any.
    pub more_drawings: Option<MeasuredCell>,
    /// The measured setting with more physical demonstrations (same drawings), if any.
    pub more_physical: Option<MeasuredCell>,
    /// All of it in a sentence or three, for people.
    pub text: String,
    /// Where the measurements come from.
    pub source: String,
}

/// The drawing method whose measured cells a method's data is compared with (every line's
/// 0-drawings cells are Teleop's): a physical-only method sees the default drawing method's,
/// to show what drawings would add.
fn drawing_line(method: &str) -> &str {
    if method == "L2D2" { "L2D2" } else { "L2D2-A" }
}

/// Advice for `drawings` and `physical` of `task` trained with `method` (a label).
pub fn advise(task: &str, method: &str, drawings: usize, physical: usize) -> Option<Advice> {
    let t = table();
    let measured_task =
        if t.cells.iter().any(|c| c.task == task) { task.to_string() } else { t.cells.first()?.task.clone() };
    let drawn = drawing_line(method);
    let cells: Vec<&MeasuredCell> = t
        .cells
        .iter()
        .filter(|c| {
            c.task == measured_task && (c.method == "Teleop" && c.drawings == 0 || c.method == drawn && c.drawings > 0)
        })
        .collect();
    // Nearest by counts on a log scale (1 and 2 physical are far apart, 40 and 50 drawings not).
    let far = |a: usize, b: usize| ((a as f64 + 1.0).ln() - (b as f64 + 1.0).ln()).abs();
    let nearest_of = |values: Vec<usize>, to: usize| {
        values.into_iter().min_by(|&a, &b| far(a, to).total_cmp(&far(b, to)).then(a.cmp(&b)))
    };
    let mut physicals: Vec<usize> = cells.iter().map(|c| c.physical).collect();
    physicals.sort_unstable();
    physicals.dedup();
    let p = nearest_of(physicals.clone(), physical)?;
    let drawing_counts = |p: usize| {
        let mut v: Vec<usize> = cells.iter().filter(|c| c.physical == p).map(|c| c.drawings).collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    let drawn_counts = if method.starts_with("Teleop") { vec![0] } else { drawing_counts(p) };
    let d = nearest_of(drawn_counts, drawings)?;
    let at = |p: usize, d: usize| cells.iter().find(|c| c.physical == p && c.drawings == d).map(|c| (*c).clone());
    let nearest = at(p, d)?;
    let more_drawings = drawing_counts(p).into_iter().find(|&x| x > d).and_then(|x| at(p, x));
    let more_physical = physicals.iter().copied().find(|&x| x > p).and_then(|x| at(x, d));
    let setting = |c: &MeasuredCell| {
        let who = if c.drawings == 0 { "physical demonstrations alone".to_string() } else { c.method.clone() };
        format!("{} drawing(s) + {} physical ({who}): {:.2}", c.drawings, c.physical, c.success_mean)
    };
    let mut text = format!(
        "You trained {method} on {drawings} drawing(s) and {physical} physical demonstration(s) of {task}. The nearest measured setting{} is {}.",
        if measured_task == task { String::new() } else { format!(" (on {measured_task}, the only task measured)") },
        setting(&nearest)
    );
    let gain = |c: &Option<MeasuredCell>| c.as_ref().map(|c| c.success_mean - nearest.success_mean);
    match (gain(&more_drawings), gain(&more_physical)) {
        (None, None) => text.push_str(" Nothing more was measured beyond it."),
        (g_d, g_p) => {
            let mut parts = Vec::new();
            if let (Some(g), Some(c)) = (g_d, &more_drawings) {
                parts.push(format!("{} drawings: {g:+.2} ({})", c.drawings, setting(c)));
            }
            if let (Some(g), Some(c)) = (g_p, &more_physical) {
                parts.push(format!("{} physical: {g:+.2} ({})", c.physical, setting(c)));
            }
            text.push_str(&format!(" Measured from there: {}.", parts.join("; ")));
            let best = match (g_d, g_p) {
                (Some(a), Some(b)) if (a - b).abs() < 0.05 => "about the same either way",
                (Some(a), Some(b)) if a > b => "more drawings helped more",
                (Some(_), Some(_)) => "more physical demonstrations helped more",
                (Some(_), None) => "more drawings is what was measured",
                (None, _) => "more physical demonstrations is what was measured",
            };
            text.push_str(&format!(" In the sweep, {best}."));
        }
    }
    Some(Advice { measured_task, nearest, more_drawings, more_physical, text, source: t.source.clone() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_parses_and_holds_the_teleop_line() {
        let t = table();
        assert!(t.cells.iter().any(|c| c.method == "Teleop" && c.drawings == 0));
        assert!(t.cells.iter().all(|c| (0.0..=1.0).contains(&c.success_mean)));
    }

    #[test]
    fn a_handful_of_drawings_is_told_what_helps_more() {
        // 6 drawings + 2 physical of lift: nearest the 0-drawing, 1-physical cell.
        let a = advise("lift", "L2D2-A", 6, 2).unwrap();
        assert_eq!((a.nearest.drawings, a.nearest.physical, a.nearest.method.as_str()), (0, 1, "Teleop"));
        let (d, p) = (a.more_drawings.clone().unwrap(), a.more_physical.clone().unwrap());
        assert_eq!((d.drawings, d.physical, d.method.as_str()), (50, 1, "L2D2-A"));
        assert_eq!((p.drawings, p.physical), (0, 5));
        // Whatever the table says, the text says it with the numbers.
        assert!(a.text.contains(&format!("{:+.2}", d.success_mean - a.nearest.success_mean)), "{}", a.text);
        assert!(a.text.contains("In the sweep,"), "{}", a.text);
    }

    #[test]
    fn the_most_data_measured_says_nothing_more_was_measured() {
        let a = advise("lift", "L2D2-A", 50, 10).unwrap();
        assert_eq!((a.nearest.drawings, a.nearest.physical), (50, 10));
        assert!(a.more_drawings.is_none() && a.more_physical.is_none());
        assert!(a.text.ends_with("Nothing more was measured beyond it."), "{}", a.text);
    }

    #[test]
    fn an_unmeasured_task_borrows_the_measured_one_and_says_so() {
        let a = advise("stack", "L2D2", 50, 5).unwrap();
        assert_eq!(a.measured_task, "lift");
        assert_eq!(a.nearest.method, "L2D2");
        assert!(a.text.contains("(on lift, the only task measured)"), "{}", a.text);
        // A physical-only method is compared on its own line, with drawings as the option.
        let t = advise("lift", "Teleop-min", 0, 10).unwrap();
        assert_eq!((t.nearest.method.as_str(), t.nearest.drawings), ("Teleop", 0));
        assert_eq!(t.more_drawings.map(|c| c.method), Some("L2D2-A".to_string()));
    }
}
