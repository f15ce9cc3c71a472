//! Descent updates: plain gradient descent and Adam.

use super::settings::{Optimizer, SamplerSettings};

/// Per-sample optimizer state.
#[derive(Clone, Debug)]
pub struct Descent {
    kind: Optimizer,
    step_size: f64,
    beta1: f64,
    beta2: f64,
    epsilon: f64,
    m: Vec<f64>,
    v: Vec<f64>,
    t: i32,
}

impl Descent {
    /// A fresh state for `n` coordinates.
    pub fn new(settings: &SamplerSettings, n: usize) -> Self {
        Descent {
            kind: settings.optimizer,
            step_size: settings.step_size,
            beta1: settings.adam_beta1,
            beta2: settings.adam_beta2,
            epsilon: settings.adam_epsilon,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// The step to subtract from the configuration for gradient `g`.
    pub fn step(&mut self, g: &[f64], out: &mut [f64]) {
        match self.kind {
            Optimizer::Gd => {
                for (o, gi) in out.iter_mut().zip(g) {
                    *o = self.step_size * gi;
                }
            }
            Optimizer::Adam => {
                self.t += 1;
                let (b1, b2) = (self.beta1, self.beta2);
                let c1 = 1.0 - b1.powi(self.t);
                let c2 = 1.0 - b2.powi(self.t);
                for i in 0..g.len() {
                    self.m[i] = b1 * self.m[i] + (1.0 - b1) * g[i];
                    self.v[i] = b2 * self.v[i] + (1.0 - b2) * g[i] * g[i];
                    out[i] = self.step_size * (self.m[i] / c1) / ((self.v[i] / c2).sqrt() + self.epsilon);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adam_first_step_has_the_learning_rate_as_size() {
        let s = SamplerSettings { optimizer: Optimizer::Adam, step_size: 0.05, ..Default::default() };
        let mut d = Descent::new(&s, 2);
        let mut out = [0.0; 2];
        d.step(&[10.0, -0.001], &mut out);
        assert!((out[0] - 0.05).abs() < 1e-6 && (out[1] + 0.05).abs() < 1e-3, "{out:?}");
        let s = SamplerSettings { optimizer: Optimizer::Gd, step_size: 0.5, ..Default::default() };
        let mut d = Descent::new(&s, 1);
        d.step(&[3.0], &mut out[..1]);
        assert_eq!(out[0], 1.5);
    }
}
