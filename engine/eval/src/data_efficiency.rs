//! The data-efficiency experiment (beyond the paper): where drawings pay off. Success against
//! the number of physical demonstrations, one line per number of drawings, for Teleop (the
//! physical demonstrations alone) and the drawing methods (L2D2, L2D2-A), judged across master
//! seeds. Each cell is the short-horizon protocol run with that cell's data counts.

use std::path::Path;

use plotters::prelude::*;
use serde::Serialize;

use crate::experiment::{ExperimentConfig, run};
use crate::plot::{PlotError, render_png};
use crate::stats::mean_ci;
use l2d2_teach::error::EngineError;
use l2d2_teach::method::{Method, MethodId};
use l2d2_workcell::workbench::Workbench;

/// What the experiment sweeps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DataEfficiencyConfig {
    /// The protocol every cell runs (tasks, seeds, training settings, perception); each cell
    /// sets its own methods and data counts.
    pub base: ExperimentConfig,
    /// Physical demonstration counts (the x axis).
    pub physical: Vec<usize>,
    /// Drawing counts (one line each; 0 is Teleop, the physical demonstrations alone).
    pub drawings: Vec<usize>,
    /// The drawing methods (each drawing count above 0 runs each of them).
    pub methods: Vec<Method>,
}

impl DataEfficiencyConfig {
    /// The full sweep: Lift and Pick-and-place, physical {1, 2, 5, 10} x drawings {0, 10, 25,
    /// 50}, L2D2 and L2D2-A, under the short-horizon protocol (3 training seeds, 10 held-out
    /// configurations, image perception).
    pub fn full() -> Self {
        let mut base = ExperimentConfig::short_horizon();
        base.experiment = "data-efficiency".into();
        base.tasks = vec!["lift".into(), "pick-place".into()];
        base.perception_check = false;
        base.image_check = false;
        Self {
            base,
            physical: vec![1, 2, 5, 10],
            drawings: vec![0, 10, 25, 50],
            methods: vec![Method::L2d2, Method::L2d2Anchored],
        }
    }

    /// A first look in minutes: Lift only, physical {1, 5, 10} x drawings {0, 50}, one training
    /// seed of the quick protocol (fewer steps, projected perception).
    pub fn quick() -> Self {
        let mut c = Self::full();
        c.base = c.base.quickened();
        c.base.train_seeds = 1;
        c.base.tasks = vec!["lift".into()];
        c.physical = vec![1, 5, 10];
        c.drawings = vec![0, 50];
        c
    }

    /// The cells in run order: (physical, drawings, methods).
    pub fn cells(&self) -> Vec<(usize, usize, Vec<MethodId>)> {
        let mut out = Vec::new();
        for &p in &self.physical {
            for &d in &self.drawings {
                let methods: Vec<MethodId> =
                    if d == 0 { vec![Method::Teleop.into()] } else { self.methods.iter().map(|&m| m.into()).collect() };
                out.push((p, d, methods));
            }
        }
        out
    }

    /// The protocol of one cell.
    pub fn cell_config(&self, physical: usize, drawings: usize, methods: Vec<MethodId>) -> ExperimentConfig {
        ExperimentConfig { methods, drawings, physical_few: physical, physical_all: physical, ..self.base.clone() }
    }

    /// Work units [`run_sweep`] reports through its tick.
    pub fn ticks(&self) -> u64 {
        self.cells().into_iter().map(|(p, d, m)| crate::experiment::ticks(&self.cell_config(p, d, m))).sum()
    }
}

/// One method with one cell's data on one task.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// Task.
    pub task: String,
    /// Method (Teleop for the physical demonstrations alone).
    pub method: String,
    /// Physical demonstrations.
    pub physical: usize,
    /// Drawings.
    pub drawings: usize,
    /// Mean success over every rollout.
    pub success_mean: f64,
    /// Mean success per master seed.
    pub per_seed: Vec<f64>,
    /// 95% interval of the mean across master seeds (Student's t; None with one seed).
    pub ci95: Option<(f64, f64)>,
}

/// What the sweep measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DataEfficiencyReport {
    /// "data-efficiency".
    pub experiment: String,
    /// The sweep.
    pub config: DataEfficiencyConfig,
    /// Every cell.
    pub cells: Vec<Cell>,
    /// Wall-clock seconds.
    pub wall_s: f64,
}

/// Runs every cell; `tick` is called as work completes (see [`DataEfficiencyConfig::ticks`]).
pub fn run_sweep(
    bench: &Workbench,
    cfg: &DataEfficiencyConfig,
    tick: &(dyn Fn() + Sync),
) -> Result<DataEfficiencyReport, EngineError> {
    let started = std::time::Instant::now();
    let mut cells = Vec::new();
    for (physical, drawings, methods) in cfg.cells() {
        let outcome = run(bench, &cfg.cell_config(physical, drawings, methods), tick)?;
        for r in outcome.results {
            let per_seed: Vec<f64> = r.seeds.iter().map(|s| s.success_mean).collect();
            let all: Vec<f64> = r.rollouts.iter().map(|o| o.success).collect();
            cells.push(Cell {
                task: r.task.clone(),
                method: r.method.label().to_string(),
                physical,
                drawings,
                success_mean: crate::stats::mean(&all),
                ci95: mean_ci(&per_seed, 0.95).map(|(_, lo, hi)| (lo, hi)),
                per_seed,
            });
        }
    }
    Ok(DataEfficiencyReport {
        experiment: "data-efficiency".into(),
        config: cfg.clone(),
        cells,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// A line of the chart and the tables: a method with a drawing count.
fn line_label(c: &Cell) -> String {
    if c.drawings == 0 {
        "Teleop (physical only)".to_string()
    } else {
        format!("{} + {} drawings", c.method, c.drawings)
    }
}

impl DataEfficiencyReport {
    /// The lines of one task, in first-appearance order.
    fn lines(&self, task: &str) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for c in self.cells.iter().filter(|c| c.task == task) {
            let l = line_label(c);
            if !out.contains(&l) {
                out.push(l);
            }
        }
        out
    }

    fn tasks(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for c in &self.cells {
            if !out.contains(&c.task) {
                out.push(c.task.clone());
            }
        }
        out
    }

    fn cell(&self, task: &str, line: &str, physical: usize) -> Option<&Cell> {
        self.cells.iter().find(|c| c.task == task && line_label(c) == line && c.physical == physical)
    }

    /// The report as Markdown: per task a table of success by physical demonstrations, one row
    /// per line, and what the drawings add over the physical demonstrations alone.
    pub fn markdown(&self) -> String {
        let seeds = self.config.base.master_seeds.max(1);
        let mut md = format!(
            "# Data efficiency\n\nSuccess against the number of physical demonstrations, one row per number of drawings \
             ({} master seed(s) x {} training seed(s), {} held-out configurations each; {}; {:.0} s). Each cell runs the \
             short-horizon protocol with its own data counts; Teleop is the physical demonstrations alone. Across seeds: \
             the mean of the master seeds' means with its 95% interval.\n",
            seeds,
            self.config.base.train_seeds,
            self.config.base.eval_configs,
            self.config.base.perception_label,
            self.wall_s
        );
        for task in self.tasks() {
            md.push_str(&format!("\n## {task}\n\n| drawings | method |"));
            for p in &self.config.physical {
                md.push_str(&format!(" {p} physical |"));
            }
            md.push_str("\n|---|---|");
            md.push_str(&"---|".repeat(self.config.physical.len()));
            md.push('\n');
            for line in self.lines(&task) {
                let first = self.cells.iter().find(|c| c.task == task && line_label(c) == line);
                let (d, m) = first.map_or((0, String::new()), |c| (c.drawings, c.method.clone()));
                md.push_str(&format!("| {d} | {} |", if d == 0 { "Teleop".into() } else { m }));
                for &p in &self.config.physical {
                    match self.cell(&task, &line, p) {
                        Some(c) => match c.ci95 {
                            Some((lo, hi)) => md.push_str(&format!(" {:.2} [{lo:.2}, {hi:.2}] |", c.success_mean)),
                            None => md.push_str(&format!(" {:.2} |", c.success_mean)),
                        },
                        None => md.push_str(" - |"),
                    }
                }
                md.push('\n');
            }
            md.push_str("\nWhat the drawings add over the physical demonstrations alone (difference of mean success over every rollout):\n\n");
            for line in self.lines(&task).into_iter().filter(|l| !l.starts_with("Teleop")) {
                let gains: Vec<String> = self
                    .config
                    .physical
                    .iter()
                    .filter_map(|&p| {
                        let with = self.cell(&task, &line, p)?;
                        let alone = self.cell(&task, "Teleop (physical only)", p)?;
                        Some(format!("{p} physical {:+.2}", with.success_mean - alone.success_mean))
                    })
                    .collect();
                md.push_str(&format!("- {line}: {}\n", gains.join(", ")));
            }
        }
        md.push_str("\n![success](success.png)\n");
        md
    }

    /// The chart: one panel per task, success against physical demonstrations, one line per
    /// method and drawing count, with across-seed intervals where there are several seeds.
    pub fn chart(&self, path: &Path) -> Result<(), PlotError> {
        let tasks = self.tasks();
        let physical = self.config.physical.clone();
        let colours = crate::plot::PALETTE;
        let width = 520 * tasks.len().max(1) as u32;
        render_png(path, width, 480, |root| {
            root.fill(&WHITE)?;
            let panels = root.split_evenly((1, tasks.len().max(1)));
            for (task, panel) in tasks.iter().zip(panels.iter()) {
                // Physical counts at evenly spaced positions, labelled with their values.
                let n = physical.len().max(1);
                let mut chart = ChartBuilder::on(panel)
                    .caption(format!("{task}: success by physical demonstrations"), ("sans-serif", 18))
                    .margin(12)
                    .x_label_area_size(36)
                    .y_label_area_size(44)
                    .build_cartesian_2d(-0.3f64..(n as f64 - 0.7), 0.0f64..1.05)?;
                let labels = physical.clone();
                chart
                    .configure_mesh()
                    .x_labels(n)
                    .x_label_formatter(&|x| {
                        let i = x.round();
                        if (x - i).abs() < 1e-6 && i >= 0.0 {
                            labels.get(i as usize).map_or(String::new(), |p| p.to_string())
                        } else {
                            String::new()
                        }
                    })
                    .x_desc("physical demonstrations")
                    .y_desc("success")
                    .draw()?;
                for (li, line) in self.lines(task).iter().enumerate() {
                    let colour = colours[li % colours.len()];
                    let points: Vec<(f64, &Cell)> = physical
                        .iter()
                        .enumerate()
                        .filter_map(|(i, &p)| self.cell(task, line, p).map(|c| (i as f64, c)))
                        .collect();
                    chart
                        .draw_series(LineSeries::new(
                            points.iter().map(|(x, c)| (*x, c.success_mean)),
                            colour.stroke_width(2),
                        ))?
                        .label(line.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
                    chart.draw_series(
                        points.iter().map(|(x, c)| Circle::new((*x, c.success_mean), 4, colour.filled())),
                    )?;
                    chart.draw_series(points.iter().filter_map(|(x, c)| {
                        c.ci95.map(|(lo, hi)| {
                            ErrorBar::new_vertical(
                                *x,
                                lo.max(0.0),
                                c.success_mean,
                                hi.min(1.05),
                                colour.stroke_width(1),
                                8,
                            )
                        })
                    }))?;
                }
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::LowerRight)
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .draw()?;
            }
            Ok(())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report() -> DataEfficiencyReport {
        let mut config = DataEfficiencyConfig::quick();
        config.base.master_seeds = 2;
        let cell = |method: &str, physical, drawings, per_seed: Vec<f64>| Cell {
            task: "lift".into(),
            method: method.into(),
            physical,
            drawings,
            success_mean: per_seed.iter().sum::<f64>() / per_seed.len() as f64,
            ci95: mean_ci(&per_seed, 0.95).map(|(_, lo, hi)| (lo, hi)),
            per_seed,
        };
        let cells = vec![
            cell("Teleop", 1, 0, vec![0.2, 0.3]),
            cell("L2D2", 1, 50, vec![0.3, 0.3]),
            cell("L2D2-A", 1, 50, vec![0.8, 0.9]),
            cell("Teleop", 5, 0, vec![0.6, 0.7]),
            cell("L2D2", 5, 50, vec![0.6, 0.6]),
            cell("L2D2-A", 5, 50, vec![0.9, 1.0]),
        ];
        DataEfficiencyReport { experiment: "data-efficiency".into(), config, cells, wall_s: 12.0 }
    }

    #[test]
    fn the_sweep_runs_teleop_once_per_physical_count_and_each_drawing_method_per_cell() {
        let c = DataEfficiencyConfig::full();
        let cells = c.cells();
        assert_eq!(cells.len(), 16);
        assert_eq!(cells.iter().filter(|(_, d, _)| *d == 0).count(), 4);
        assert!(cells.iter().filter(|(_, d, _)| *d == 0).all(|(_, _, m)| m == &vec![MethodId::from(Method::Teleop)]));
        let one = c.cell_config(2, 25, vec![Method::L2d2Anchored.into()]);
        assert_eq!((one.physical_few, one.physical_all, one.drawings), (2, 2, 25));
        assert_eq!(one.tasks, vec!["lift".to_string(), "pick-place".to_string()]);
    }

    #[test]
    fn the_report_tables_every_line_and_says_what_drawings_add() {
        let md = report().markdown();
        assert!(md.contains("| 0 | Teleop | 0.25 ["), "{md}");
        assert!(md.contains("| 50 | L2D2-A | 0.85 ["), "{md}");
        assert!(md.contains("- L2D2-A + 50 drawings: 1 physical +0.60, 5 physical +0.30"), "{md}");
        assert!(md.contains("- L2D2 + 50 drawings: 1 physical +0.05, 5 physical -0.05"), "{md}");
        let dir = std::env::temp_dir().join(format!("l2d2-data-efficiency-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let png = dir.join("success.png");
        report().chart(&png).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        assert_eq!((&bytes[1..4], be(16), be(20)), (&b"PNG"[..], 520, 480), "a PNG of one 520 x 480 panel");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
