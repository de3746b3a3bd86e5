//! The simulated height typist: RT-Traj asks the teacher to type the real-world height of the
//! tool at key points of the drawing. A person judges those heights from the image, and the
//! paper's users found it unclear ("specifying the height of keypoints is not clear"), so
//! every typed height carries a personal bias (the same for all of one person's
//! demonstrations), a per-point error, and is rounded as people type numbers. The model only
//! sees the heights the person meant (their plan), never a measured depth.

use serde::{Deserialize, Serialize};

use l2d2_core::rng::Rng;

/// How well a person judges heights from an image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HeightProfile {
    /// Per-point error, m (standard deviation).
    pub noise_m: f64,
    /// Spread of a person's constant bias, m (standard deviation across people).
    pub bias_m: f64,
    /// Heights are typed rounded to this step, m (0: not rounded).
    pub round_m: f64,
}

impl HeightProfile {
    /// Someone used to the workcell and to typing heights: about a centimetre off.
    pub fn expert() -> Self {
        Self { noise_m: 0.01, bias_m: 0.005, round_m: 0.005 }
    }

    /// A first-time user: several centimetres off, and consistently so.
    pub fn novice() -> Self {
        Self { noise_m: 0.03, bias_m: 0.02, round_m: 0.01 }
    }

    /// A person's bias, drawn once per person.
    pub fn person_bias(&self, rng: &mut Rng) -> f64 {
        self.bias_m * rng.normal()
    }

    /// A typist `level` of the way from this profile to `other` (0: this one, 1: `other`; above
    /// 1 worse than `other`).
    pub fn toward(&self, other: &Self, level: f64) -> Self {
        let l = |a: f64, b: f64| (a + level * (b - a)).max(0.0);
        Self {
            noise_m: l(self.noise_m, other.noise_m),
            bias_m: l(self.bias_m, other.bias_m),
            round_m: l(self.round_m, other.round_m),
        }
    }
}

/// The heights a person types at the key points `intended` ((stroke point, height above the
/// table they meant, m)), with their `bias`. Heights are never typed below the table.
pub fn type_heights(profile: &HeightProfile, intended: &[(usize, f64)], bias: f64, rng: &mut Rng) -> Vec<(usize, f64)> {
    intended
        .iter()
        .map(|&(index, h)| {
            let mut typed = h + bias + profile.noise_m * rng.normal();
            if profile.round_m > 0.0 {
                typed = (typed / profile.round_m).round() * profile.round_m;
            }
            (index, typed.max(0.0))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn novices_type_heights_much_further_off_than_experts() {
        let intended: Vec<(usize, f64)> = (0..400).map(|i| (i, 0.02 + 0.001 * (i % 100) as f64)).collect();
        let error = |p: HeightProfile| -> f64 {
            let mut rng = Rng::new(7);
            let mut sum = 0.0;
            for _ in 0..20 {
                let bias = p.person_bias(&mut rng);
                let typed = type_heights(&p, &intended, bias, &mut rng);
                sum += typed.iter().zip(&intended).map(|(t, i)| (t.1 - i.1).abs()).sum::<f64>();
            }
            sum / (20 * intended.len()) as f64
        };
        let (expert, novice) = (error(HeightProfile::expert()), error(HeightProfile::novice()));
        // Mean absolute error of a normal is 0.8 sigma: expert sqrt(1^2+0.5^2) cm, novice
        // sqrt(3^2+2^2) cm (less where the table clips a height).
        assert!((0.006..0.012).contains(&expert), "expert {expert}");
        assert!((0.02..0.035).contains(&novice), "novice {novice}");
        let mut rng = Rng::new(1);
        let typed = type_heights(&HeightProfile::novice(), &[(0, 0.0), (3, 0.1)], -0.05, &mut rng);
        assert!(typed.iter().all(|t| t.1 >= 0.0 && ((t.1 * 100.0).round() - t.1 * 100.0).abs() < 1e-9), "{typed:?}");
        assert_eq!(typed.iter().map(|t| t.0).collect::<Vec<_>>(), vec![0, 3]);
    }
}
