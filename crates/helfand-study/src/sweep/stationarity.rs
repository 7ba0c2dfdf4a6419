//! Stationarity over the blocks of a measurement: each task records Z and global Ψ₆ over
//! [`STATIONARITY_BLOCKS`] equal blocks of its measurement phase ([`super::ZHalvesObserver`],
//! [`super::Psi6HalvesObserver`]; `z_blocks`, `psi6_blocks` of [`super::TaskResult`]), finer than
//! the two halves of [`super::drift`], so that a slow relaxation through the run can be seen as
//! a trend rather than only as a difference of halves.

/// Equal blocks of a measurement phase whose Z and Ψ₆ a task records. 24: enough points for a
/// truncation search over the series (MSER) and a trend fit, blocks still long (a 500 t_E run
/// gives blocks of ~21 t_E, far past Z's correlation time in a fluid), and a multiple of 8 by
/// an odd number, so that the Ψ₆ halves' planned frames (j + ½)/8 are block middles
/// (3j + 1 + ½)/24 and cost no extra triangulation; even, so the halves are 12 blocks each.
pub const STATIONARITY_BLOCKS: usize = 24;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::{run_task, PlanAnalysis, Task, TaskResult};
    use helfand_engine::Lattice;
    use std::sync::atomic::AtomicBool;

    /// A task records B blocks of Z and Ψ₆; its file, written before the blocks, still reads.
    #[test]
    fn a_task_records_its_blocks_and_an_older_file_still_reads() {
        let task = Task {
            index: 0,
            n: 64,
            nu: 0.4,
            seed: 7,
            lattice: Lattice::Square,
            equilibrate_per_disk: 50.0,
            measure_collisions_per_disk: None,
            measure_time_te: Some(60.0),
            record: false,
        };
        let r = run_task(
            &task,
            &PlanAnalysis::default(),
            None,
            &AtomicBool::new(false),
        )
        .unwrap()
        .unwrap();
        let (z, psi6) = (r.z_blocks.clone().unwrap(), r.psi6_blocks.clone().unwrap());
        assert_eq!(
            (z.len(), psi6.len()),
            (STATIONARITY_BLOCKS, STATIONARITY_BLOCKS)
        );
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        let halves = r.z_halves.unwrap();
        let halves_mean = 0.5 * (halves.first.z + halves.second.z);
        assert!(
            (mean - halves_mean).abs() < 1e-9,
            "seed 7: {mean} {halves:?}"
        );
        let mut v = serde_json::to_value(&r).unwrap();
        let object = v.as_object_mut().unwrap();
        object.remove("z_blocks");
        object.remove("psi6_blocks");
        let old: TaskResult = serde_json::from_value(v).expect("an old task file reads");
        assert!(old.z_blocks.is_none() && old.psi6_blocks.is_none());
        assert_eq!(old.z_halves, r.z_halves);
    }
}
