//! A progress bar on stderr for runs longer than about a second; hidden when stderr is not a
//! terminal (indicatif's stderr target checks that itself).

use helfand_engine::{Collision, Control, Observer, ObserverResult, State};
use indicatif::{ProgressBar, ProgressStyle};
use std::time::{Duration, Instant};

/// What the bar counts towards.
pub enum Goal {
    Collisions(u64),
    Time(f64),
}

pub struct Progress {
    goal: Goal,
    start_collisions: u64,
    start_time: f64,
    started: Instant,
    bar: Option<ProgressBar>,
    since_check: u32,
}

impl Progress {
    /// `goal` counts from the start of a fresh simulation (no collisions, time 0).
    pub fn new(goal: Goal) -> Self {
        Progress {
            goal,
            start_collisions: 0,
            start_time: 0.0,
            started: Instant::now(),
            bar: None,
            since_check: 0,
        }
    }

    fn update(&mut self, state: &State) {
        if self.bar.is_none() && self.started.elapsed() > Duration::from_secs(1) {
            let bar = ProgressBar::new(1000);
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {wide_bar} {percent}% eta {eta}",
                )
                .expect("valid template"),
            );
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            let fraction = match self.goal {
                Goal::Collisions(c) => {
                    (state.collisions() - self.start_collisions) as f64 / c as f64
                }
                Goal::Time(t) => (state.time() - self.start_time) / t,
            };
            bar.set_position((fraction.clamp(0.0, 1.0) * 1000.0) as u64);
        }
    }
}

impl Observer for Progress {
    #[inline]
    fn collision(&mut self, _: &Collision, state: &State) -> ObserverResult {
        self.since_check += 1;
        if self.since_check >= 1 << 16 {
            self.since_check = 0;
            self.update(state);
        }
        Ok(Control::Continue)
    }

    fn finished(&mut self, _: &State) -> Result<(), helfand_engine::ObserverError> {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
        Ok(())
    }
}

/// A bar over a count known in advance (the events `analyse` replays), shown once the work has
/// taken about a second: a replay with a tiny `--dt` evaluates many sample points per event
/// and can take minutes.
pub struct CountProgress {
    total: u64,
    done: u64,
    started: Instant,
    bar: Option<ProgressBar>,
}

impl CountProgress {
    pub fn new(total: u64) -> Self {
        CountProgress {
            total: total.max(1),
            done: 0,
            started: Instant::now(),
            bar: None,
        }
    }

    /// One more unit done; the clock is read every 1024 units.
    #[inline]
    pub fn tick(&mut self) {
        self.done += 1;
        if self.done % 1024 == 0 {
            self.update();
        }
    }

    /// Fraction done, in [0, 1].
    pub fn fraction(&self) -> f64 {
        (self.done as f64 / self.total as f64).clamp(0.0, 1.0)
    }

    fn update(&mut self) {
        if self.bar.is_none() && self.started.elapsed() > Duration::from_secs(1) {
            let bar = ProgressBar::new(1000);
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {wide_bar} {percent}% eta {eta} (replaying)",
                )
                .expect("valid template"),
            );
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            bar.set_position((self.fraction() * 1000.0) as u64);
        }
    }

    pub fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::CountProgress;

    #[test]
    fn the_count_bar_reaches_one_at_its_total_and_stays_there() {
        let mut p = CountProgress::new(4096);
        for _ in 0..2048 {
            p.tick();
        }
        assert_eq!(p.fraction(), 0.5);
        for _ in 0..4096 {
            p.tick();
        }
        assert_eq!(p.fraction(), 1.0);
        p.finish();
    }
}
