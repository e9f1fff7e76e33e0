//! Stop criterion (model.md §4.11; Granig et al. 2015): stop when a measure
//! of motion (total kinetic energy, or flowing mass) is at most `stop_crit`
//! times its running maximum.

use crate::params::StopCritType;

/// The stop criterion of one flow layer: the measure's running maximum and the fraction.
#[derive(Clone, Debug)]
pub struct StopCriterion {
    /// which measure (kinetic energy or flowing mass)
    pub kind: StopCritType,
    /// stop at or below this fraction of the running maximum [-]
    pub fraction: f64,
    /// running maximum of the measure
    pub peak: f64,
}

impl StopCriterion {
    /// A criterion of `kind` stopping at `fraction` of the running maximum, with no maximum yet.
    pub fn new(kind: StopCritType, fraction: f64) -> Self {
        StopCriterion { kind, fraction, peak: 0.0 }
    }
    /// Feed this step's value; true when the run must stop.
    pub fn update(&mut self, value: f64) -> bool {
        if value > self.peak {
            self.peak = value;
        }
        self.peak > 0.0 && value <= self.fraction * self.peak
    }
    /// Both parts (dense flow and powder snow) must meet the criterion in the same step.
    pub fn update_both(dense: &mut StopCriterion, dense_value: f64, powder: &mut StopCriterion, powder_value: f64) -> bool {
        let a = dense.update(dense_value);
        let b = powder.update(powder_value);
        a && b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn stops_at_first_value_below_fraction_of_running_max() {
        let mut s = StopCriterion::new(StopCritType::KinEnergy, 0.01);
        let vals = [1.0, 10.0, 100.0, 50.0, 2.0, 1.01, 0.99];
        let stops: Vec<bool> = vals.iter().map(|&v| s.update(v)).collect();
        assert_eq!(stops, vec![false, false, false, false, false, false, true]);
        assert_eq!(s.peak, 100.0);
    }
    #[test]
    fn both_parts_must_meet_it() {
        let mut a = StopCriterion::new(StopCritType::KinEnergy, 0.1);
        let mut b = StopCriterion::new(StopCritType::KinEnergy, 0.1);
        assert!(!StopCriterion::update_both(&mut a, 10.0, &mut b, 10.0));
        assert!(!StopCriterion::update_both(&mut a, 0.5, &mut b, 5.0));
        assert!(StopCriterion::update_both(&mut a, 0.5, &mut b, 0.5));
    }
}
