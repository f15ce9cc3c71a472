//! Why an iteration of the planner added nothing (more): a failure kind, and the counts of each
//! over a run. None is fatal; they are outcomes the summary reports.

use crate::model::named_enum;

named_enum! {
    /// Why an extension or a regrasp added no node.
    pub enum PlanFailure ("plan failure") {
        /// The capped-command QP failed.
        Command = "command",
        /// Every rollout of the command failed.
        Rollout = "rollout",
        /// The smoothed linearization of the new state failed (not added).
        Linearization = "linearization",
        /// The regrasp found no configuration.
        Regrasp = "regrasp",
        /// The capped command was (almost) zero, nothing moved, or no untried node was left.
        NoProgress = "no_progress",
        /// The object left the object bounds, or the robot was pushed past its joint limits (not
        /// added).
        OutOfBounds = "out_of_bounds",
        /// Every rollout of the command pushed across a gap (`dynamics.gap_rule`; not added).
        Gap = "gap",
        /// Every rollout of the command squeezed a joint beyond its effort limit
        /// (`dynamics.effort_rule`; not added).
        Effort = "effort",
        /// The regrasp found a configuration, but no transition motion reaches it (lift off,
        /// collision-free move, close; not added).
        Transition = "transition",
    }
}

/// Counts of each [`PlanFailure`] over a run; serialized with the failures' names as keys.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PlanFailures {
    /// Capped-command QPs that failed.
    pub command: usize,
    /// Rollouts whose step failed.
    pub rollout: usize,
    /// New states whose smoothed linearization failed (not added).
    pub linearization: usize,
    /// Regrasps that found no configuration.
    pub regrasp: usize,
    /// Extensions skipped because the capped command was (almost) zero or nothing moved.
    pub no_progress: usize,
    /// Extensions whose object left the object bounds, or whose robot was pushed past its joint
    /// limits (not added).
    pub out_of_bounds: usize,
    /// Extensions whose every rollout pushed across a gap (`dynamics.gap_rule`; not added).
    pub gap: usize,
    /// Extensions whose every rollout squeezed a joint beyond its effort limit
    /// (`dynamics.effort_rule`; not added).
    pub effort: usize,
    /// Regrasps whose configuration no transition motion reaches (not added).
    pub transition: usize,
}

impl PlanFailures {
    /// The counter of failure `f`.
    fn counter(&mut self, f: PlanFailure) -> &mut usize {
        match f {
            PlanFailure::Command => &mut self.command,
            PlanFailure::Rollout => &mut self.rollout,
            PlanFailure::Linearization => &mut self.linearization,
            PlanFailure::Regrasp => &mut self.regrasp,
            PlanFailure::NoProgress => &mut self.no_progress,
            PlanFailure::OutOfBounds => &mut self.out_of_bounds,
            PlanFailure::Gap => &mut self.gap,
            PlanFailure::Effort => &mut self.effort,
            PlanFailure::Transition => &mut self.transition,
        }
    }

    /// Counts one failure `f` and returns it.
    pub fn record(&mut self, f: PlanFailure) -> PlanFailure {
        *self.counter(f) += 1;
        f
    }

    /// How many failures `f` were counted.
    pub fn count(&self, f: PlanFailure) -> usize {
        match f {
            PlanFailure::Command => self.command,
            PlanFailure::Rollout => self.rollout,
            PlanFailure::Linearization => self.linearization,
            PlanFailure::Regrasp => self.regrasp,
            PlanFailure::NoProgress => self.no_progress,
            PlanFailure::OutOfBounds => self.out_of_bounds,
            PlanFailure::Gap => self.gap,
            PlanFailure::Effort => self.effort,
            PlanFailure::Transition => self.transition,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_serialize_under_the_failure_names() {
        let mut c = PlanFailures::default();
        for (k, f) in PlanFailure::ALL.iter().enumerate() {
            for _ in 0..=k {
                c.record(*f);
            }
        }
        let v = serde_json::to_value(&c).unwrap();
        for (k, f) in PlanFailure::ALL.iter().enumerate() {
            assert_eq!(c.count(*f), k + 1);
            assert_eq!(v[f.as_str()], k + 1, "{f}");
        }
        assert_eq!(v.as_object().unwrap().len(), PlanFailure::ALL.len());
    }
}
