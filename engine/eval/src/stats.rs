//! Statistics for reports: means, standard errors, t-tests, one-way and repeated-measures ANOVA
//! (with the Greenhouse-Geisser correction), Holm-adjusted post-hoc comparisons and t-based
//! confidence intervals. Distribution functions come from `statrs`.
//!
//! The tests return `None` for inputs they cannot be computed on (too few values, NaN or
//! infinite data) rather than panicking. Sums of squares below 1e-20 of the data's raw sum
//! of squares count as zero, so constant data gives p = 1 (no difference) or p = 0 (a difference
//! with no noise) instead of a ratio of rounding errors.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};

/// A sum of squares at most this fraction of the raw sum of squares counts as zero: a standard
/// deviation 1e-10 of the data's magnitude, far above rounding error and far below real noise.
const REL_ZERO: f64 = 1e-20;

/// Mean of the values (NaN when empty).
pub fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample standard deviation (n - 1); 0 with fewer than two values.
pub fn std_dev(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    (ss_about(x, mean(x)) / (x.len() - 1) as f64).sqrt()
}

/// Standard error of the mean; 0 with fewer than two values.
pub fn sem(x: &[f64]) -> f64 {
    if x.len() < 2 { 0.0 } else { std_dev(x) / (x.len() as f64).sqrt() }
}

/// Result of a two-sample t-test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TTest {
    /// t statistic of mean(a) - mean(b); 0 or ±infinity when neither sample has any variance.
    pub t: f64,
    /// Degrees of freedom (fractional for Welch's test).
    pub df: f64,
    /// Two-sided p-value.
    pub p: f64,
}

/// Welch's (unequal-variance) two-sample t-test. `None` when a sample has fewer than two values
/// or any value is not finite. When neither sample has any variance, p is 1 if the means are
/// equal and 0 otherwise, and df is the pooled n_a + n_b - 2 (Welch's df is 0/0 there).
pub fn welch_t(a: &[f64], b: &[f64]) -> Option<TTest> {
    if a.len() < 2 || b.len() < 2 || !all_finite(a) || !all_finite(b) {
        return None;
    }
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (ma, mb) = (mean(a), mean(b));
    let (ssa, ssb) = (ss_about(a, ma), ss_about(b, mb));
    let diff = ma - mb;
    if negligible(ssa + ssb, raw_ss(a) + raw_ss(b)) {
        return Some(no_variance(diff, na + nb - 2.0, a, b));
    }
    let (va, vb) = (ssa / (na - 1.0) / na, ssb / (nb - 1.0) / nb);
    let t = diff / (va + vb).sqrt();
    let df = (va + vb).powi(2) / (va * va / (na - 1.0) + vb * vb / (nb - 1.0));
    Some(TTest { t, df, p: t_two_sided(t, df)? })
}

/// Two-sided p-value of Welch's t-test (see [`welch_t`]); NaN when the test is undefined (a
/// sample with fewer than two values, or non-finite data).
pub fn welch_p(a: &[f64], b: &[f64]) -> f64 {
    welch_t(a, b).map_or(f64::NAN, |r| r.p)
}

/// Student's independent two-sample t-test with pooled variance (df = n_a + n_b - 2). `None`
/// when a sample is empty, there are fewer than three values in all, or any value is not finite.
/// With no variance in either sample, p is 1 if the means are equal and 0 otherwise.
pub fn student_t_independent(a: &[f64], b: &[f64]) -> Option<TTest> {
    if a.is_empty() || b.is_empty() || a.len() + b.len() < 3 || !all_finite(a) || !all_finite(b) {
        return None;
    }
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (ma, mb) = (mean(a), mean(b));
    let ss = ss_about(a, ma) + ss_about(b, mb);
    let df = na + nb - 2.0;
    let diff = ma - mb;
    if negligible(ss, raw_ss(a) + raw_ss(b)) {
        return Some(no_variance(diff, df, a, b));
    }
    let t = diff / (ss / df * (1.0 / na + 1.0 / nb)).sqrt();
    Some(TTest { t, df, p: t_two_sided(t, df)? })
}

/// Paired t-test of `a[i] - b[i]` (the same subjects under two conditions), df = n - 1. `None`
/// unless both have the same length of at least two and every value is finite. With no
/// variance in the differences, p is 1 if they are all zero and 0 otherwise.
pub fn paired_t(a: &[f64], b: &[f64]) -> Option<TTest> {
    if a.len() != b.len() || a.len() < 2 || !all_finite(a) || !all_finite(b) {
        return None;
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let n = d.len() as f64;
    let m = mean(&d);
    let ss = ss_about(&d, m);
    let df = n - 1.0;
    if negligible(ss, raw_ss(a) + raw_ss(b)) {
        return Some(no_variance(m, df, a, b));
    }
    let t = m / (ss / df / n).sqrt();
    Some(TTest { t, df, p: t_two_sided(t, df)? })
}

/// Result of a one-way (between-subjects) ANOVA.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Anova {
    /// F statistic (0 when no variance at all, infinity when only between-group variance).
    pub f: f64,
    /// Between-group degrees of freedom, k - 1.
    pub df_between: f64,
    /// Within-group degrees of freedom, N - k.
    pub df_within: f64,
    /// p-value of F.
    pub p: f64,
    /// Eta squared, SS_between / SS_total (0 when there is no variance at all).
    pub eta_squared: f64,
}

/// One-way ANOVA across the groups. `None` with fewer than two groups, an empty group, no
/// within-group degrees of freedom (every group a single value) or non-finite data.
pub fn one_way_anova(groups: &[&[f64]]) -> Option<Anova> {
    let k = groups.len();
    if k < 2 || groups.iter().any(|g| g.is_empty() || !all_finite(g)) {
        return None;
    }
    let n: usize = groups.iter().map(|g| g.len()).sum();
    if n <= k {
        return None;
    }
    let grand = groups.iter().flat_map(|g| g.iter()).sum::<f64>() / n as f64;
    let (mut ss_between, mut ss_within, mut raw) = (0.0, 0.0, 0.0);
    for g in groups {
        let m = mean(g);
        ss_between += g.len() as f64 * (m - grand).powi(2);
        ss_within += ss_about(g, m);
        raw += raw_ss(g);
    }
    let (df_between, df_within) = ((k - 1) as f64, (n - k) as f64);
    let (f, p, eta_squared) = if negligible(ss_within, raw) {
        degenerate_f(negligible(ss_between, raw))
    } else {
        let f = (ss_between / df_between) / (ss_within / df_within);
        (f, f_sf(f, df_between, df_within)?, ss_between / (ss_between + ss_within))
    };
    Some(Anova { f, df_between, df_within, p, eta_squared })
}

/// Holm-Bonferroni adjusted p-values, in the input order: the i-th smallest of m p-values is
/// multiplied by m - i + 1, made monotone (step-down) and capped at 1. NaN entries stay NaN and
/// do not count towards m (as R's `p.adjust`).
pub fn holm(p_values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..p_values.len()).filter(|&i| !p_values[i].is_nan()).collect();
    order.sort_by(|&i, &j| p_values[i].total_cmp(&p_values[j]));
    let m = order.len();
    let mut adjusted = vec![f64::NAN; p_values.len()];
    let mut running = 0.0_f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p_values[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

/// One post-hoc comparison between two groups.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pairwise {
    /// Name of the first group.
    pub a: String,
    /// Name of the second group.
    pub b: String,
    /// mean(a) - mean(b).
    pub mean_diff: f64,
    /// Welch's t statistic.
    pub t: f64,
    /// Welch's degrees of freedom.
    pub df: f64,
    /// Unadjusted two-sided p-value.
    pub p: f64,
    /// Holm-adjusted p-value over all the comparisons returned.
    pub p_holm: f64,
}

/// Post-hoc comparisons after an ANOVA: Welch's t-test for every pair (i < j, in input order),
/// with Holm-adjusted p-values. Pairs where Welch's test is undefined (a group with fewer than two
/// values, or non-finite data) are left out and do not count towards the Holm family.
pub fn pairwise_holm(groups: &[(&str, &[f64])]) -> Vec<Pairwise> {
    let mut out = Vec::new();
    for (i, (name_a, a)) in groups.iter().enumerate() {
        for (name_b, b) in &groups[i + 1..] {
            if let Some(r) = welch_t(a, b) {
                out.push(Pairwise {
                    a: (*name_a).to_owned(),
                    b: (*name_b).to_owned(),
                    mean_diff: mean(a) - mean(b),
                    t: r.t,
                    df: r.df,
                    p: r.p,
                    p_holm: f64::NAN,
                });
            }
        }
    }
    let adjusted = holm(&out.iter().map(|c| c.p).collect::<Vec<_>>());
    for (c, p) in out.iter_mut().zip(adjusted) {
        c.p_holm = p;
    }
    out
}

/// Result of a one-way repeated-measures ANOVA.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RmAnova {
    /// F statistic of the condition effect (0 or infinity when the error term is zero).
    pub f: f64,
    /// Numerator degrees of freedom, k - 1.
    pub df1: f64,
    /// Denominator degrees of freedom, (k - 1)(n - 1).
    pub df2: f64,
    /// Uncorrected p-value.
    pub p: f64,
    /// Greenhouse-Geisser epsilon, in [1 / (k - 1), 1] (1 with two conditions or no error).
    pub epsilon_gg: f64,
    /// Corrected numerator degrees of freedom, epsilon * df1.
    pub df1_gg: f64,
    /// Corrected denominator degrees of freedom, epsilon * df2.
    pub df2_gg: f64,
    /// Greenhouse-Geisser corrected p-value.
    pub p_gg: f64,
    /// Partial eta squared, SS_conditions / (SS_conditions + SS_error).
    pub partial_eta_squared: f64,
}

/// One-way repeated-measures ANOVA: `data[subject][condition]`. `None` unless there are at least
/// two subjects, every row has the same number (at least two) of conditions and all values are
/// finite. Epsilon is computed from the double-centred sample covariance matrix of the
/// conditions: tr(D)^2 / ((k - 1) * sum of D_ij^2).
pub fn rm_anova(data: &[Vec<f64>]) -> Option<RmAnova> {
    let n = data.len();
    let k = data.first()?.len();
    if n < 2 || k < 2 || data.iter().any(|row| row.len() != k || !all_finite(row)) {
        return None;
    }
    let (nf, kf) = (n as f64, k as f64);
    let row_means: Vec<f64> = data.iter().map(|r| mean(r)).collect();
    let col_means: Vec<f64> = (0..k).map(|j| data.iter().map(|r| r[j]).sum::<f64>() / nf).collect();
    let grand = mean(&col_means);
    let ss_cond = nf * ss_about(&col_means, grand);
    let mut ss_err = 0.0;
    for (row, rm) in data.iter().zip(&row_means) {
        ss_err += row.iter().zip(&col_means).map(|(x, cm)| (x - rm - cm + grand).powi(2)).sum::<f64>();
    }
    let raw: f64 = data.iter().map(|r| raw_ss(r)).sum();
    let (df1, df2) = (kf - 1.0, (kf - 1.0) * (nf - 1.0));

    if negligible(ss_err, raw) {
        // No subject-by-condition noise: sphericity is moot, so epsilon is left at 1.
        let (f, p, partial_eta_squared) = degenerate_f(negligible(ss_cond, raw));
        return Some(RmAnova {
            f,
            df1,
            df2,
            p,
            epsilon_gg: 1.0,
            df1_gg: df1,
            df2_gg: df2,
            p_gg: p,
            partial_eta_squared,
        });
    }
    let f = (ss_cond / df1) / (ss_err / df2);
    let epsilon_gg = gg_epsilon(data, &col_means);
    let (df1_gg, df2_gg) = (epsilon_gg * df1, epsilon_gg * df2);
    Some(RmAnova {
        f,
        df1,
        df2,
        p: f_sf(f, df1, df2)?,
        epsilon_gg,
        df1_gg,
        df2_gg,
        p_gg: f_sf(f, df1_gg, df2_gg)?,
        partial_eta_squared: ss_cond / (ss_cond + ss_err),
    })
}

/// Mean and two-sided t-based confidence interval `(mean, lower, upper)` at `level` (e.g. 0.95)
/// for independent samples such as per-seed results. `None` with fewer than two values,
/// non-finite data or a level outside (0, 1).
pub fn mean_ci(x: &[f64], level: f64) -> Option<(f64, f64, f64)> {
    if x.len() < 2 || !all_finite(x) || !(level > 0.0 && level < 1.0) {
        return None;
    }
    let m = mean(x);
    let dist = StudentsT::new(0.0, 1.0, (x.len() - 1) as f64).ok()?;
    let half = dist.inverse_cdf(0.5 + level / 2.0) * sem(x);
    if !half.is_finite() {
        return None;
    }
    Some((m, m - half, m + half))
}

/// Greenhouse-Geisser epsilon from the double-centred covariance matrix of the conditions.
fn gg_epsilon(data: &[Vec<f64>], col_means: &[f64]) -> f64 {
    let k = col_means.len();
    if k == 2 {
        return 1.0;
    }
    let denom = (data.len() - 1) as f64;
    let mut cov = vec![vec![0.0; k]; k];
    for (j, cj) in cov.iter_mut().enumerate() {
        for (l, c) in cj.iter_mut().enumerate() {
            *c = data.iter().map(|r| (r[j] - col_means[j]) * (r[l] - col_means[l])).sum::<f64>() / denom;
        }
    }
    // Covariance is symmetric, so row and column means coincide.
    let line_means: Vec<f64> = cov.iter().map(|r| mean(r)).collect();
    let all_mean = mean(&line_means);
    let (mut trace, mut sum_sq) = (0.0, 0.0);
    for (j, row) in cov.iter().enumerate() {
        for (l, c) in row.iter().enumerate() {
            let d = c - line_means[j] - line_means[l] + all_mean;
            sum_sq += d * d;
            if j == l {
                trace += d;
            }
        }
    }
    let lower = 1.0 / (k - 1) as f64;
    // Clamped only against rounding; the bounds hold exactly in theory.
    (trace * trace / ((k - 1) as f64 * sum_sq)).clamp(lower, 1.0)
}

/// Two-sided p-value of t with `df` degrees of freedom.
fn t_two_sided(t: f64, df: f64) -> Option<f64> {
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    let p = (2.0 * dist.sf(t.abs())).min(1.0);
    p.is_finite().then_some(p)
}

/// Upper tail of F(d1, d2) at `f`.
fn f_sf(f: f64, d1: f64, d2: f64) -> Option<f64> {
    let p = FisherSnedecor::new(d1, d2).ok()?.sf(f).clamp(0.0, 1.0);
    p.is_finite().then_some(p)
}

/// (F, p, eta squared) when the error sum of squares is zero.
fn degenerate_f(no_effect: bool) -> (f64, f64, f64) {
    if no_effect { (0.0, 1.0, 0.0) } else { (f64::INFINITY, 0.0, 1.0) }
}

/// t-test result when neither sample has any variance.
fn no_variance(diff: f64, df: f64, a: &[f64], b: &[f64]) -> TTest {
    let scale = raw_ss(a) / a.len() as f64 + raw_ss(b) / b.len() as f64;
    if negligible(diff * diff, scale) {
        TTest { t: 0.0, df, p: 1.0 }
    } else {
        TTest { t: f64::INFINITY.copysign(diff), df, p: 0.0 }
    }
}

fn negligible(ss: f64, raw: f64) -> bool {
    ss <= REL_ZERO * raw
}

fn all_finite(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite())
}

fn ss_about(x: &[f64], m: f64) -> f64 {
    x.iter().map(|v| (v - m).powi(2)).sum()
}

fn raw_ss(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    // Student (1908) / R `sleep`: extra hours of sleep under two drugs, ten subjects.
    const SLEEP_1: [f64; 10] = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0];
    const SLEEP_2: [f64; 10] = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4];

    // R `PlantGrowth`: dried plant weight under a control and two treatments.
    const CTRL: [f64; 10] = [4.17, 5.58, 5.18, 6.11, 4.50, 4.61, 5.17, 4.53, 5.33, 5.14];
    const TRT1: [f64; 10] = [4.81, 4.17, 4.41, 3.59, 5.87, 3.83, 6.03, 4.89, 4.32, 4.69];
    const TRT2: [f64; 10] = [6.31, 5.12, 5.54, 5.50, 5.37, 5.29, 4.92, 6.15, 5.80, 5.26];

    #[track_caller]
    fn close(got: f64, want: f64, rel: f64) {
        assert!((got - want).abs() <= rel * want.abs().max(1e-300), "got {got}, want {want}");
    }

    #[test]
    fn descriptive_statistics() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(mean(&a), 3.0);
        close(std_dev(&a), 2.5f64.sqrt(), 1e-14);
        close(sem(&a), 2.5f64.sqrt() / 5f64.sqrt(), 1e-14);
        assert!(mean(&[]).is_nan());
        assert_eq!(std_dev(&[1.0]), 0.0);
        assert_eq!(sem(&[]), 0.0);
    }

    #[test]
    fn paired_t_is_a_one_sample_test_of_the_differences() {
        // Differences 1, 2, 3: t = 2 sqrt(3), df 2, and for df 2 the two-sided p is
        // 1 - t / sqrt(2 + t^2) in closed form.
        let (a, b) = ([2.0, 4.0, 6.0], [1.0, 2.0, 3.0]);
        let r = paired_t(&a, &b).unwrap();
        let t = 2.0 * 3f64.sqrt();
        close(r.t, t, 1e-12);
        assert_eq!(r.df, 2.0);
        close(r.p, 1.0 - t / (2.0 + t * t).sqrt(), 1e-9);
        assert_eq!(paired_t(&a, &a).unwrap().p, 1.0);
        assert!(paired_t(&a, &b[..2]).is_none());
    }

    #[test]
    fn welch_matches_scipy() {
        // scipy.stats.ttest_ind(a, b, equal_var=False): t = -3.36269122990683,
        // df = 8.98936170212766, p = 0.00836738015279211.
        let (a, b) = ([1.0, 2.0, 3.0, 4.0, 5.0], [4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
        let r = welch_t(&a, &b).unwrap();
        close(r.t, -3.36269122990683, 1e-10);
        close(r.df, 8.98936170212766, 1e-10);
        close(r.p, 0.00836738015279211, 1e-8);
        close(welch_p(&a, &b), 0.00836738015279211, 1e-8);
        assert_eq!(welch_p(&a, &a), 1.0);
    }

    #[test]
    fn sleep_t_tests_match_r() {
        // R: t.test(extra ~ group, data = sleep): t = -1.8608, df = 17.776, p = 0.07939;
        // full digits from scipy.stats.ttest_ind(equal_var=False).
        let w = welch_t(&SLEEP_1, &SLEEP_2).unwrap();
        close(w.t, -1.8608134674868526, 1e-10);
        close(w.df, 17.776473516178488, 1e-10);
        close(w.p, 0.0793941401873583, 1e-8);
        // R: t.test(extra ~ group, data = sleep, var.equal = TRUE): t = -1.8608, df = 18,
        // p = 0.07919; scipy.stats.ttest_ind(equal_var=True): p = 0.07918671421593822.
        let s = student_t_independent(&SLEEP_1, &SLEEP_2).unwrap();
        close(s.t, -1.8608134674868524, 1e-10);
        assert_eq!(s.df, 18.0);
        close(s.p, 0.07918671421593822, 1e-8);
    }

    #[test]
    fn plant_growth_anova_matches_r() {
        // R: summary(aov(weight ~ group, PlantGrowth)): F = 4.846 on 2 and 27 df, p = 0.0159.
        // scipy.stats.f_oneway: F = 4.846087862380135, p = 0.015909958325622912;
        // pingouin.anova(detailed=True): SS 3.76634 / 10.49209, np2 = 0.264148.
        let a = one_way_anova(&[&CTRL, &TRT1, &TRT2]).unwrap();
        close(a.f, 4.846087862380135, 1e-10);
        assert_eq!((a.df_between, a.df_within), (2.0, 27.0));
        close(a.p, 0.015909958325622912, 1e-8);
        close(a.eta_squared, 0.2641482968321198, 1e-10);
    }

    #[test]
    fn two_group_anova_is_student_t_squared() {
        // scipy.stats.f_oneway(sleep1, sleep2): F = 3.4626267607804455, p = 0.07918671421593801.
        let a = one_way_anova(&[&SLEEP_1, &SLEEP_2]).unwrap();
        let s = student_t_independent(&SLEEP_1, &SLEEP_2).unwrap();
        close(a.f, 3.4626267607804455, 1e-10);
        close(a.f, s.t * s.t, 1e-12);
        close(a.p, 0.07918671421593801, 1e-8);
        close(a.p, s.p, 1e-10);
    }

    #[test]
    fn holm_matches_statsmodels() {
        // statsmodels multipletests([.01, .04, .03, .005, .2], method="holm")[1].
        let got = holm(&[0.01, 0.04, 0.03, 0.005, 0.2]);
        for (g, w) in got.iter().zip([0.04, 0.09, 0.09, 0.025, 0.2]) {
            close(*g, w, 1e-12);
        }
        // Ties and the cap at 1: multipletests([.02, .001, .5, .04, .03, .02], method="holm").
        let got = holm(&[0.02, 0.001, 0.5, 0.04, 0.03, 0.02]);
        for (g, w) in got.iter().zip([0.1, 0.006, 0.5, 0.1, 0.1, 0.1]) {
            close(*g, w, 1e-12);
        }
        assert_eq!(holm(&[0.3, 0.8]), vec![0.6, 0.8]);
        assert!(holm(&[]).is_empty());
        // NaN stays NaN and is not counted, as R's p.adjust(c(0.01, NA, 0.02), "holm").
        let got = holm(&[0.01, f64::NAN, 0.02]);
        assert!(got[1].is_nan());
        close(got[0], 0.02, 1e-12);
        close(got[2], 0.02, 1e-12);
    }

    #[test]
    fn plant_growth_pairwise_matches_pingouin() {
        // pingouin.pairwise_tests(dv="weight", between="group", correction=True, padjust="holm")
        // = scipy ttest_ind(equal_var=False) + statsmodels multipletests(method="holm").
        let got = pairwise_holm(&[("ctrl", &CTRL), ("trt1", &TRT1), ("trt2", &TRT2)]);
        let want = [
            ("ctrl", "trt1", 0.371, 1.191260381848701, 16.5235850568593, 0.2503825085875489, 0.2503825085875489),
            ("ctrl", "trt2", -0.494, -2.1340204531240654, 16.785764482605718, 0.04789925560196889, 0.09579851120393779),
            (
                "trt1",
                "trt2",
                -0.865,
                -3.0100985421243616,
                14.103569122760339,
                0.009298404717269842,
                0.027895214151809525,
            ),
        ];
        assert_eq!(got.len(), 3);
        for (g, (a, b, diff, t, df, p, p_holm)) in got.iter().zip(want) {
            assert_eq!((g.a.as_str(), g.b.as_str()), (a, b));
            close(g.mean_diff, diff, 1e-12);
            close(g.t, t, 1e-10);
            close(g.df, df, 1e-10);
            close(g.p, p, 1e-8);
            close(g.p_holm, p_holm, 1e-8);
        }
        // A group too small to test is left out of the comparisons and the Holm family.
        let got = pairwise_holm(&[("ctrl", &CTRL), ("one", &[5.0]), ("trt1", &TRT1)]);
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].p, got[0].p_holm);
        assert!(pairwise_holm(&[("ctrl", &CTRL)]).is_empty());
    }

    #[test]
    fn rm_anova_matches_pingouin_docs() {
        // pingouin.rm_anova(read_dataset("rm_anova_wide")) docs, complete cases (9 subjects):
        // F = 5.200652 on 3 and 24 df, p = 0.006557, eps = 0.694329; full digits and
        // p_GG_corr / np2 from pingouin 0.7.0 rm_anova(correction=True, effsize="np2").
        // statsmodels AnovaRM agrees on F = 5.2007, p = 0.0066.
        let data = vec![
            vec![4.3, 5.3, 4.8, 6.3],
            vec![3.9, 2.3, 5.6, 4.3],
            vec![5.1, 4.2, 6.0, 6.3],
            vec![3.8, 3.6, 4.8, 6.8],
            vec![3.8, 5.4, 5.1, 6.3],
            vec![4.5, 3.0, 7.7, 5.8],
            vec![3.7, 7.1, 5.5, 4.8],
            vec![4.4, 4.7, 4.2, 5.5],
            vec![3.7, 3.0, 4.0, 7.1],
        ];
        let r = rm_anova(&data).unwrap();
        close(r.f, 5.2006515511785985, 1e-10);
        assert_eq!((r.df1, r.df2), (3.0, 24.0));
        close(r.p, 0.006557141894471566, 1e-8);
        close(r.epsilon_gg, 0.6943293313020846, 1e-10);
        close(r.df1_gg, 3.0 * 0.6943293313020846, 1e-10);
        close(r.df2_gg, 24.0 * 0.6943293313020846, 1e-10);
        close(r.p_gg, 0.016699307336850492, 1e-7);
        close(r.partial_eta_squared, 0.3939693075766602, 1e-10);
    }

    #[test]
    fn gg_epsilon_matches_pingouin_epsilon_docs() {
        // pingouin.epsilon docs, columns A, B, C: GG = 0.56 (0.5587754577585025 in full);
        // pingouin rm_anova: F = 2.153754398520904 on 2 and 8 df, p = 0.17851689668122667,
        // p_GG_corr = 0.21169225514307777, np2 = 0.3499903081992634.
        let (a, b, c) = ([2.2, 3.1, 4.3, 4.1, 7.2], [1.1, 2.5, 4.1, 5.2, 6.4], [8.2, 4.5, 3.4, 6.2, 7.2]);
        let data: Vec<Vec<f64>> = (0..5).map(|i| vec![a[i], b[i], c[i]]).collect();
        let r = rm_anova(&data).unwrap();
        close(r.epsilon_gg, 0.5587754577585025, 1e-10);
        close(r.f, 2.153754398520904, 1e-10);
        close(r.p, 0.17851689668122667, 1e-8);
        close(r.p_gg, 0.21169225514307777, 1e-7);
        close(r.partial_eta_squared, 0.3499903081992634, 1e-10);
    }

    #[test]
    fn two_condition_rm_anova_is_paired_t_squared() {
        // R: t.test(extra ~ group, data = sleep, paired = TRUE): t = -4.0621, df = 9,
        // p = 0.002833; scipy.stats.ttest_rel: t^2 = 16.50088131609871, p = 0.002832890197384273.
        let data: Vec<Vec<f64>> = SLEEP_1.iter().zip(&SLEEP_2).map(|(a, b)| vec![*a, *b]).collect();
        let r = rm_anova(&data).unwrap();
        close(r.f, 16.50088131609871, 1e-10);
        assert_eq!((r.df1, r.df2, r.epsilon_gg), (1.0, 9.0, 1.0));
        close(r.p, 0.002832890197384273, 1e-8);
        assert_eq!(r.p_gg, r.p);
        // pingouin.rm_anova(effsize="np2"): np2 = 0.6470710212545362.
        close(r.partial_eta_squared, 0.6470710212545362, 1e-10);
    }

    #[test]
    fn mean_ci_matches_r_and_scipy() {
        // R: t.test(extra ~ group, data = sleep, paired = TRUE): 95 percent confidence interval
        // of group 1 - group 2 is (-2.4598858, -0.7001142); here of 2 - 1, from
        // scipy.stats.t.interval(0.95, 9, loc, scale=sem): (0.7001142367230176, 2.4598857632769824).
        let d: Vec<f64> = SLEEP_2.iter().zip(&SLEEP_1).map(|(b, a)| b - a).collect();
        let (m, lo, hi) = mean_ci(&d, 0.95).unwrap();
        close(m, 1.58, 1e-12);
        close(lo, 0.7001142367230176, 1e-8);
        close(hi, 2.4598857632769824, 1e-8);
        // scipy.stats.t.interval(level, 5, loc=mean, scale=sem) of six seeds' success rates.
        let x = [0.62, 0.71, 0.58, 0.66, 0.74, 0.69];
        let (m, lo, hi) = mean_ci(&x, 0.95).unwrap();
        close(m, 0.6666666666666666, 1e-12);
        close(lo, 0.6045221160682793, 1e-8);
        close(hi, 0.7288112172650539, 1e-8);
        let (_, lo, hi) = mean_ci(&x, 0.99).unwrap();
        close(lo, 0.5691884575749675, 1e-8);
        close(hi, 0.7641448757583658, 1e-8);
    }

    #[test]
    fn invalid_inputs_give_none_or_nan() {
        let nan = [1.0, f64::NAN, 3.0];
        let inf = [1.0, f64::INFINITY, 3.0];
        assert!(welch_t(&[1.0], &[1.0, 2.0]).is_none());
        assert!(welch_t(&nan, &CTRL).is_none());
        assert!(welch_t(&CTRL, &inf).is_none());
        assert!(welch_p(&[], &[]).is_nan());
        assert!(welch_p(&nan, &CTRL).is_nan());
        assert!(student_t_independent(&[], &CTRL).is_none());
        assert!(student_t_independent(&[1.0], &[2.0]).is_none());
        assert!(student_t_independent(&nan, &CTRL).is_none());
        assert!(student_t_independent(&[1.0], &[2.0, 3.0]).is_some());

        assert!(one_way_anova(&[]).is_none());
        assert!(one_way_anova(&[&CTRL]).is_none());
        assert!(one_way_anova(&[&CTRL, &[]]).is_none());
        assert!(one_way_anova(&[&[1.0], &[2.0]]).is_none());
        assert!(one_way_anova(&[&CTRL, &nan]).is_none());
        assert!(one_way_anova(&[&[1.0], &[2.0, 3.0]]).is_some());

        assert!(rm_anova(&[]).is_none());
        assert!(rm_anova(&[vec![1.0, 2.0]]).is_none());
        assert!(rm_anova(&[vec![1.0], vec![2.0]]).is_none());
        assert!(rm_anova(&[vec![1.0, 2.0], vec![2.0]]).is_none());
        assert!(rm_anova(&[vec![1.0, 2.0], vec![2.0, f64::NAN]]).is_none());

        assert!(mean_ci(&[1.0], 0.95).is_none());
        assert!(mean_ci(&nan, 0.95).is_none());
        for level in [0.0, 1.0, -0.5, 1.5, f64::NAN] {
            assert!(mean_ci(&CTRL, level).is_none(), "{level}");
        }
    }

    #[test]
    fn constant_data_is_sane() {
        // 0.1 is inexact, so the "zero" variances here are rounding noise, not exact zeros.
        let (a, b, c) = ([0.1; 3], [0.1; 4], [0.3; 5]);
        let same = TTest { t: 0.0, df: 5.0, p: 1.0 };
        assert_eq!(welch_t(&a, &b).unwrap(), same);
        assert_eq!(student_t_independent(&a, &b).unwrap(), same);
        assert_eq!(welch_p(&a, &b), 1.0);
        let diff = welch_t(&a, &c).unwrap();
        assert_eq!((diff.t, diff.p), (f64::NEG_INFINITY, 0.0));
        assert_eq!(welch_p(&[0.0, 0.0], &[1.0, 1.0]), 0.0);
        // One constant sample against a noisy one is an ordinary test.
        assert!(welch_p(&a, &CTRL) < 1.0);

        let all_same = one_way_anova(&[&a, &b]).unwrap();
        assert_eq!((all_same.f, all_same.p, all_same.eta_squared), (0.0, 1.0, 0.0));
        let separated = one_way_anova(&[&a, &b, &c]).unwrap();
        assert_eq!((separated.f, separated.p, separated.eta_squared), (f64::INFINITY, 0.0, 1.0));
        // No variance at all in one group still leaves within-group variance from the others.
        assert!(one_way_anova(&[&a, &CTRL]).unwrap().p.is_finite());

        let flat = rm_anova(&[vec![0.1; 3], vec![0.1; 3], vec![0.1; 3]]).unwrap();
        assert_eq!((flat.f, flat.p, flat.p_gg, flat.epsilon_gg), (0.0, 1.0, 1.0, 1.0));
        // Subjects differ by a constant offset only: a pure condition effect without error.
        let additive = rm_anova(&[vec![0.1, 0.2, 0.4], vec![1.1, 1.2, 1.4]]).unwrap();
        assert_eq!((additive.f, additive.p, additive.partial_eta_squared), (f64::INFINITY, 0.0, 1.0));
        // Subject differences alone are no condition effect.
        let subjects_only = rm_anova(&[vec![0.2, 0.2, 0.2], vec![0.7, 0.7, 0.7]]).unwrap();
        assert_eq!((subjects_only.f, subjects_only.p), (0.0, 1.0));

        let (m, lo, hi) = mean_ci(&[0.5; 4], 0.95).unwrap();
        assert_eq!((m, lo, hi), (0.5, 0.5, 0.5));
    }
}
