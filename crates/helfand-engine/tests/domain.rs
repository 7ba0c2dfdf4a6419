//! The domain-local prototype (docs/domain-local.md, steps 1–2) against the reference queue:
//! every collision's bits and the final checkpoint, at several domain sizes (the narrowest legal
//! one, wider ones, one domain = the whole box), ν = 0.3, 0.5, 0.7 and a few seeds, with disks
//! crossing domains and the periodic box edge.

mod common;

use common::Log;
use helfand_engine::{
    Checkpoint, Collision, DomainQueue, EdgeOrder, EngineOptions, Lattice, Limit, OnConflict,
    ReferenceQueue, Simulation, SystemConfig, MIN_DOMAIN_CELLS,
};

type Bits = [u64; 7];

fn bits(c: &Collision) -> Bits {
    c.to_bits()
}

/// A melted start: the triangular lattice after `per_disk` collisions per disk of the default
/// engine, and the collision rate per unit time it ran at.
fn melted(n: usize, nu: f64, seed: u64, per_disk: u64) -> (Checkpoint, f64) {
    let config = SystemConfig {
        n,
        nu,
        lattice: Lattice::Triangular,
        seed,
        cells: None,
    };
    let mut sim: Simulation =
        Simulation::from_state(&config.initial_state().unwrap(), EngineOptions::default()).unwrap();
    sim.advance(Limit::Collisions(per_disk * n as u64), None, &mut ())
        .unwrap();
    let rate = sim.state().collisions() as f64 / sim.state().time();
    (sim.checkpoint(), rate)
}

/// The checkpoint without the stall guard's bookkeeping (which events came at one instant in a
/// row depends on the order of execution, and it changes no trajectory).
fn trajectory_part(mut c: Checkpoint) -> Checkpoint {
    c.stall_time = 0.0;
    c.stall_events = 0;
    c
}

/// (domain column, row) of each disk's cell under domains of `side` cells.
fn domains(c: &Checkpoint, side: usize) -> Vec<(usize, usize)> {
    let count = c.cells.map(|k| (k as usize / side).max(1));
    c.cell
        .iter()
        .map(|&p| {
            let (cx, cy) = ((p & 0xffff) as usize, (p >> 16) as usize);
            ((cx / side).min(count[0] - 1), (cy / side).min(count[1] - 1))
        })
        .collect()
}

/// How a domain simulation is advanced to the end of the window.
#[derive(Clone, Copy, Debug)]
enum Scheduler {
    /// `Simulation::advance` through the domain calendars: global order.
    Global,
    /// `Simulation::advance_domains`: interior events domain by domain, edge events in global
    /// order (or among neighbouring domains only), a conflict replaying the window in global
    /// order.
    DomainLocal(EdgeOrder),
}

struct Outcome {
    collisions: usize,
    late_events: u64,
    conflicts: u64,
    replays: u64,
    interior_events: u64,
    first_difference: Option<usize>,
    same_final_state: bool,
    disks_changing_domain: usize,
    disks_wrapped: usize,
    /// The domain simulation's epoch at the end (> 0 once it rebased).
    epoch: f64,
}

/// Runs a window of about `per_disk` · N collisions (2 `per_disk` per disk) from `start` with the
/// reference queue and with domains of `side` cells, and compares.
fn compare(start: &Checkpoint, rate: f64, per_disk: f64, side: usize, how: Scheduler) -> Outcome {
    let n = start.n();
    let until = start.time() + per_disk * n as f64 / rate;
    let mut reference = Simulation::<ReferenceQueue>::from_checkpoint(start).unwrap();
    let mut lr = Log::default();
    reference
        .advance(Limit::Until(until), None, &mut lr)
        .unwrap();
    let mut domain = Simulation::<DomainQueue>::from_checkpoint(start).unwrap();
    domain.split_into_domains(side).unwrap();
    let mut ld = Log::default();
    match how {
        Scheduler::Global => {
            domain.advance(Limit::Until(until), None, &mut ld).unwrap();
        }
        Scheduler::DomainLocal(order) => {
            domain.set_edge_order(order);
            domain
                .advance_domains(until, OnConflict::Replay, &mut ld)
                .unwrap();
        }
    }
    let (a, b): (Vec<Bits>, Vec<Bits>) = (
        lr.0.iter().map(bits).collect(),
        ld.0.iter().map(bits).collect(),
    );
    let first_difference = (0..a.len().max(b.len())).find(|&k| a.get(k) != b.get(k));
    let (end_r, end_d) = (reference.checkpoint(), domain.checkpoint());
    let epoch = end_d.epoch;
    let same_final_state = trajectory_part(end_r.clone()) == trajectory_part(end_d.clone())
        && reference.event_counters() == domain.event_counters();
    let (from, to) = (domains(start, side), domains(&end_r, side));
    Outcome {
        collisions: a.len(),
        late_events: domain.domain_run().late_events,
        conflicts: domain.domain_run().conflicts,
        replays: domain.domain_run().replays,
        interior_events: domain.domain_run().interior_events,
        first_difference,
        same_final_state,
        disks_changing_domain: from.iter().zip(&to).filter(|(a, b)| a != b).count(),
        disks_wrapped: (0..n)
            .filter(|&k| {
                (start.image_x[k], start.image_y[k]) != (end_r.image_x[k], end_r.image_y[k])
            })
            .count(),
        epoch,
    }
}

/// The brief's three densities, and a dilute one (cells wider than √2 σ, eight slots each).
const DENSITIES: [f64; 4] = [0.05, 0.3, 0.5, 0.7];
const SEEDS: [u64; 3] = [1, 2, 3];
/// The narrowest legal domain, wider ones (18 leaves some boxes one domain across on one axis
/// only), and one domain for the whole box.
const SIDES: [usize; 5] = [MIN_DOMAIN_CELLS, 10, 16, 18, 10_000];

#[test]
fn domain_calendars_in_global_order_are_the_reference_queue_bit_for_bit() {
    for nu in DENSITIES {
        let mut wrapped = 0;
        for seed in SEEDS {
            let (start, rate) = melted(1200, nu, seed, 5);
            for side in SIDES {
                let o = compare(&start, rate, 10.0, side, Scheduler::Global);
                let case = format!("nu {nu}, seed {seed}, domains of {side} cells");
                assert!(o.collisions > 10_000, "{case}: {} collisions", o.collisions);
                assert_eq!(o.first_difference, None, "{case}: collision streams differ");
                assert!(o.same_final_state, "{case}: final states differ");
                wrapped += o.disks_wrapped;
                if side < 100 {
                    assert!(
                        o.disks_changing_domain > 0,
                        "{case}: {} disks changed domain",
                        o.disks_changing_domain
                    );
                }
            }
        }
        assert!(wrapped > 0, "nu {nu}: no disk crossed the box edge");
    }
}

#[test]
fn domain_local_schedule_is_the_reference_queue_bit_for_bit() {
    let (mut late, mut interior, mut conflicts) = (0, 0, 0);
    for nu in DENSITIES {
        let mut wrapped = 0;
        for seed in SEEDS {
            let (start, rate) = melted(1200, nu, seed, 5);
            for (side, order) in SIDES.into_iter().flat_map(|side| {
                [EdgeOrder::Global, EdgeOrder::Neighbours].map(|order| (side, order))
            }) {
                let o = compare(&start, rate, 10.0, side, Scheduler::DomainLocal(order));
                let case = format!("nu {nu}, seed {seed}, domains of {side} cells, {order:?}");
                assert!(o.collisions > 10_000, "{case}: {} collisions", o.collisions);
                assert_eq!(o.first_difference, None, "{case}: collision streams differ");
                assert!(o.same_final_state, "{case}: final states differ");
                // each conflict gives up the window and replays it in global order
                assert_eq!(o.replays, o.conflicts, "{case}");
                if side < 100 {
                    assert!(
                        o.disks_changing_domain > 0,
                        "{case}: no disk changed domain"
                    );
                    assert!(
                        o.interior_events > o.collisions as u64 / 40,
                        "{case}: {} interior events",
                        o.interior_events
                    );
                    late += o.late_events;
                    conflicts += o.conflicts;
                } else {
                    // one domain: every event is interior, none late
                    assert_eq!((o.late_events, o.conflicts), (0, 0), "{case}");
                }
                interior += o.interior_events;
                wrapped += o.disks_wrapped;
            }
        }
        assert!(wrapped > 0, "nu {nu}: no disk crossed the box edge");
    }
    // the matrix meets what the design note did not foresee: events a domain receives after it
    // has run later ones; a few of them conflict, and their windows are replayed
    assert!(late > 20, "{late} late events in the whole matrix");
    assert!(
        interior > 100_000,
        "{interior} interior events in the whole matrix"
    );
    eprintln!("{late} late events, {conflicts} conflicts, {interior} interior events");
}

/// A window across the clock rebase at 64 time units (a barrier of the domain schedule).
#[test]
fn domain_local_schedule_rebases_where_the_global_loop_does() {
    let seed = 3;
    let (melted, rate) = melted(600, 0.3, seed, 5);
    let mut sim = Simulation::<ReferenceQueue>::from_checkpoint(&melted).unwrap();
    sim.advance(Limit::Until(63.5), None, &mut ()).unwrap();
    let start = sim.checkpoint();
    assert_eq!(start.epoch, 0.0, "seed {seed}");
    let o = compare(
        &start,
        rate,
        8.0,
        8,
        Scheduler::DomainLocal(EdgeOrder::Neighbours),
    );
    assert!(
        o.collisions > 4_000,
        "seed {seed}: {} collisions",
        o.collisions
    );
    assert!(
        o.epoch > 63.5,
        "seed {seed}: no rebase in the window (epoch {})",
        o.epoch
    );
    assert_eq!(
        o.first_difference, None,
        "seed {seed}: collision streams differ"
    );
    assert!(o.same_final_state, "seed {seed}: final states differ");
}

/// A long window (about 2·10⁶ collisions, N = 10⁴, ν = 0.5, domains of 10 cells) through the
/// domain schedule with replays: bitwise the reference queue's. Run by name; VALIDATION.md has the
/// counts it prints.
#[test]
#[ignore]
fn domain_local_schedule_long_window_is_the_reference_queue_bit_for_bit() {
    let seed = 1;
    let (start, rate) = melted(10_000, 0.5, seed, 10);
    for order in [EdgeOrder::Global, EdgeOrder::Neighbours] {
        let o = compare(&start, rate, 200.0, 10, Scheduler::DomainLocal(order));
        eprintln!(
            "{order:?}: {} collisions, {} interior events, {} late, {} conflicts, {} replays, {} disks changed domain, {} wrapped",
            o.collisions, o.interior_events, o.late_events, o.conflicts, o.replays, o.disks_changing_domain, o.disks_wrapped
        );
        assert!(
            o.collisions > 2_000_000,
            "seed {seed}, {order:?}: {} collisions",
            o.collisions
        );
        assert_eq!(
            o.first_difference, None,
            "seed {seed}, {order:?}: collision streams differ"
        );
        assert!(
            o.same_final_state,
            "seed {seed}, {order:?}: final states differ"
        );
    }
}

/// Bad input is refused with an error; an observer's stop is honoured at its collision.
#[test]
fn domain_schedule_refuses_bad_input_and_stops_where_asked() {
    let seed = 4;
    let (start, rate) = melted(1200, 0.5, seed, 5);
    let mut sim = Simulation::<DomainQueue>::from_checkpoint(&start).unwrap();
    let err = sim.split_into_domains(MIN_DOMAIN_CELLS - 1).unwrap_err();
    assert!(err.to_string().contains("at least 7 cells"), "{err}");
    sim.split_into_domains(10).unwrap();
    let err = sim
        .advance_domains(f64::NAN, OnConflict::Fail, &mut ())
        .unwrap_err();
    assert!(err.to_string().contains("NaN"), "{err}");

    /// Asks to stop at its `stop_at`-th collision.
    struct StopAt(Log, usize);
    impl helfand_engine::Observer for StopAt {
        fn collision(
            &mut self,
            c: &Collision,
            s: &helfand_engine::State,
        ) -> helfand_engine::ObserverResult {
            self.0.collision(c, s)?;
            Ok(if self.0 .0.len() == self.1 {
                helfand_engine::Control::Stop
            } else {
                helfand_engine::Control::Continue
            })
        }
    }
    let until = start.time() + 5000.0 / rate;
    let mut reference = Simulation::<ReferenceQueue>::from_checkpoint(&start).unwrap();
    let mut all = Log::default();
    reference
        .advance(Limit::Until(until), None, &mut all)
        .unwrap();
    let mut stop = StopAt(Log::default(), 1234);
    let how = sim
        .advance_domains(until, OnConflict::Fail, &mut stop)
        .unwrap();
    assert_eq!(
        how,
        helfand_engine::Advanced::StoppedByObserver,
        "seed {seed}"
    );
    assert_eq!(stop.0 .0.len(), 1234, "seed {seed}");
    let (a, b): (Vec<Bits>, Vec<Bits>) = (
        all.0[..1234].iter().map(bits).collect(),
        stop.0 .0.iter().map(bits).collect(),
    );
    assert!(a == b, "seed {seed}: the collisions before the stop differ");
}
