//! Shared test helpers.
#![allow(dead_code)]

use helfand_engine::{Collision, Control, Observer, ObserverResult, State};

/// Records every collision.
#[derive(Default)]
pub struct Log(pub Vec<Collision>);

impl Observer for Log {
    fn collision(&mut self, c: &Collision, _: &State) -> ObserverResult {
        self.0.push(*c);
        Ok(Control::Continue)
    }
}

/// Checks every collision is at contact and every sample has no overlap; keeps the worst values.
pub struct ContactChecker {
    pub worst_contact_error: f64,
    pub closest_pair: f64,
    pub samples: u64,
}

impl Default for ContactChecker {
    fn default() -> Self {
        ContactChecker {
            worst_contact_error: 0.0,
            closest_pair: f64::INFINITY,
            samples: 0,
        }
    }
}

impl Observer for ContactChecker {
    fn collision(&mut self, c: &Collision, _: &State) -> ObserverResult {
        let d = (c.r_ij[0] * c.r_ij[0] + c.r_ij[1] * c.r_ij[1]).sqrt();
        self.worst_contact_error = self.worst_contact_error.max((d - 1.0).abs());
        Ok(Control::Continue)
    }
    fn sample(&mut self, state: &State) -> ObserverResult {
        self.samples += 1;
        self.closest_pair = self.closest_pair.min(state.closest_pair().0);
        Ok(Control::Continue)
    }
}
