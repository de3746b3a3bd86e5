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

/// What a task's expert does with the gripper, which picks the measured task an unmeasured
/// one is compared with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TaskKind {
    /// The gripper never closes (Push).
    NoGrasp,
    /// It closes and holds to the end (Lift).
    GraspAndHold,
    /// It closes and opens again (Pick-and-place, and the tasks built of such moves).
    GraspAndRelease,
}

impl TaskKind {
    /// The kind of a plan whose gripper commands are `closes` in order (true: close).
    pub fn of_gripper(closes: impl IntoIterator<Item = bool>) -> Self {
        let mut kind = Self::NoGrasp;
        for close in closes {
            kind = match (kind, close) {
                (_, true) => Self::GraspAndHold,
                (Self::GraspAndHold | Self::GraspAndRelease, false) => Self::GraspAndRelease,
                (Self::NoGrasp, false) => Self::NoGrasp,
            };
            if kind == Self::GraspAndRelease {
                break;
            }
        }
        kind
    }

    /// The kind of `task` from its expert plan on scene 0 (none when the plan fails).
    pub fn of_task(bench: &l2d2_workcell::workbench::Workbench, task: &str) -> Option<Self> {
        let mut env = bench.env(task).ok()?;
        let obs = env.reset(0).ok()?;
        let cell = *env.sim.workcell();
        let plan = env.task.expert_plan(&cell, &obs.robot, &obs.objects).ok()?;
        Some(Self::of_gripper(plan.iter().map(|k| k.gripper == l2d2_core::world::GripperAction::Close)))
    }

    /// The measured task of this kind.
    fn measured(self) -> &'static str {
        match self {
            Self::NoGrasp => "push",
            Self::GraspAndHold => "lift",
            Self::GraspAndRelease => "pick-place",
        }
    }

    fn says(self) -> &'static str {
        match self {
            Self::NoGrasp => "its expert never grasps",
            Self::GraspAndHold => "its expert grasps and holds",
            Self::GraspAndRelease => "its expert grasps and releases",
        }
    }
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

/// What a person reads about drawings whose reconstruction fails the task's test (L2D2-A), or
/// nothing when none did.
pub fn failing_note(failing: &l2d2_teach::method::FailingDrawings) -> Option<String> {
    const SHOWN: usize = 5;
    let images = &failing.images;
    if images.is_empty() {
        return None;
    }
    let mut ids = images.iter().take(SHOWN).map(String::as_str).collect::<Vec<_>>().join(", ");
    if images.len() > SHOWN {
        ids.push_str(&format!(" and {} more", images.len() - SHOWN));
    }
    let fate = if failing.left_out {
        "left out of training".to_string()
    } else {
        format!("kept (with fewer than {} passing, every approach counts)", l2d2_teach::method::MIN_PASSING)
    };
    Some(format!(
        "{} drawing(s) (on images {ids}) leave the task undone in the simulated workcell as \
         reconstructed (a push past the object's side, a grasp beside or above it), {fate}; \
         redrawing them through the objects' centres, or one more physical demonstration for \
         the heights, may help",
        images.len()
    ))
}

/// Advice for `drawings` and `physical` of `task` trained with `method` (a label). A task the
/// sweep did not measure is compared with the measured task of its `kind` (Lift when unknown).
pub fn advise(task: &str, kind: Option<TaskKind>, method: &str, drawings: usize, physical: usize) -> Option<Advice> {
    let t = table();
    let measured = |name: &str| t.cells.iter().any(|c| c.task == name);
    let borrowed = kind.filter(|k| measured(k.measured()));
    let measured_task = if measured(task) {
        task.to_string()
    } else {
        borrowed.map_or_else(|| "lift".to_string(), |k| k.measured().to_string())
    };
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
        match borrowed {
            _ if measured_task == task => String::new(),
            Some(k) => format!(" (on {measured_task}, the measured task most like {task}: {})", k.says()),
            None => format!(" (on {measured_task}: {task} was not measured)"),
        },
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
    fn failing_drawings_are_named_with_what_became_of_them() {
        use l2d2_teach::method::FailingDrawings;
        assert_eq!(failing_note(&FailingDrawings::default()), None);
        let images: Vec<String> = (0..7).map(|i| format!("push-{i}")).collect();
        let note = failing_note(&FailingDrawings { images: images.clone(), left_out: true }).unwrap();
        assert!(
            note.starts_with("7 drawing(s) (on images push-0, push-1, push-2, push-3, push-4 and 2 more)"),
            "{note}"
        );
        assert!(note.contains("left out of training") && note.contains("redrawing them"), "{note}");
        let note = failing_note(&FailingDrawings { images: images[..1].to_vec(), left_out: false }).unwrap();
        assert!(
            note.starts_with("1 drawing(s) (on images push-0)") && note.contains("kept (with fewer than 20"),
            "{note}"
        );
    }

    #[test]
    fn a_handful_of_drawings_is_told_what_helps_more() {
        // 6 drawings + 2 physical of lift: nearest the 0-drawing, 1-physical cell.
        let a = advise("lift", None, "L2D2-A", 6, 2).unwrap();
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
        let a = advise("lift", None, "L2D2-A", 50, 10).unwrap();
        assert_eq!((a.nearest.drawings, a.nearest.physical), (50, 10));
        assert!(a.more_drawings.is_none() && a.more_physical.is_none());
        assert!(a.text.ends_with("Nothing more was measured beyond it."), "{}", a.text);
    }

    #[test]
    fn an_unmeasured_task_borrows_the_measured_task_of_its_kind_and_says_so() {
        let a = advise("stack", Some(TaskKind::GraspAndRelease), "L2D2", 50, 5).unwrap();
        assert_eq!(a.measured_task, "pick-place");
        assert_eq!(a.nearest.method, "L2D2");
        assert!(
            a.text.contains("(on pick-place, the measured task most like stack: its expert grasps and releases)"),
            "{}",
            a.text
        );
        let n = advise("wipe", Some(TaskKind::NoGrasp), "L2D2-A", 10, 2).unwrap();
        assert_eq!(n.measured_task, "push");
        let u = advise("mystery", None, "L2D2-A", 10, 2).unwrap();
        assert!(u.measured_task == "lift" && u.text.contains("(on lift: mystery was not measured)"), "{}", u.text);
        // A physical-only method is compared on its own line, with drawings as the option.
        let t = advise("lift", None, "Teleop-min", 0, 10).unwrap();
        assert_eq!((t.nearest.method.as_str(), t.nearest.drawings), ("Teleop", 0));
        assert_eq!(t.more_drawings.map(|c| c.method), Some("L2D2-A".to_string()));
    }

    #[test]
    fn a_plans_gripper_commands_give_its_kind() {
        assert_eq!(TaskKind::of_gripper([false, false]), TaskKind::NoGrasp);
        assert_eq!(TaskKind::of_gripper([false, true, true]), TaskKind::GraspAndHold);
        assert_eq!(TaskKind::of_gripper([false, true, false, true]), TaskKind::GraspAndRelease);
    }

    #[test]
    fn every_measured_task_holds_the_teleop_line_and_a_drawing_line() {
        for task in ["lift", "push", "pick-place"] {
            let cells: Vec<&MeasuredCell> = table().cells.iter().filter(|c| c.task == task).collect();
            assert!(cells.iter().any(|c| c.method == "Teleop" && c.drawings == 0), "{task}");
            assert!(cells.iter().any(|c| c.method == "L2D2-A" && c.drawings > 0), "{task}");
        }
    }
}
