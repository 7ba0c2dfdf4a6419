//! Counts of the domain-local prototype (docs/domain-local.md, issue 20): how many events a
//! domain runs as interior events between two of its edge events, and how many it receives late.
//!
//! `cargo run --release -p helfand-engine --example domain_runs -- N NU SIDE COLLISIONS_PER_DISK [neighbours] [check]`
//!
//! Triangular start, seed 1, 20 collisions per disk of warm-up with the default engine; then a
//! window of about COLLISIONS_PER_DISK collisions per disk through
//! `Simulation::advance_domains` with domains of SIDE × SIDE cells. Counts, not times: the same
//! on a loaded machine. With `neighbours` the edge events run in global order among neighbouring
//! domains only (`EdgeOrder::Neighbours`), else in global order. With `check`, the same window also runs through the reference queue and
//! the two collision streams and final states are compared bit for bit. Conflicts (an event
//! whose cells an event of a later time had already touched) are counted, not fatal
//! (`OnConflict::Count`), so after the first one the trajectory may leave the reference's.
use helfand_engine::{
    Collision, Control, DomainQueue, EdgeOrder, EngineOptions, Lattice, Limit, Observer,
    ObserverResult, OnConflict, ReferenceQueue, Simulation, State, SystemConfig,
};

#[derive(Default)]
struct Log(Vec<Collision>);

impl Observer for Log {
    fn collision(&mut self, c: &Collision, _: &State) -> ObserverResult {
        self.0.push(*c);
        Ok(Control::Continue)
    }
}

fn bits(c: &Collision) -> [u64; 7] {
    c.to_bits()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: domain_runs N NU SIDE COLLISIONS_PER_DISK [neighbours] [check]";
    let arg = |k: usize| args.get(k).expect(usage);
    let n: usize = arg(0).parse().expect(usage);
    let nu: f64 = arg(1).parse().expect(usage);
    let side: usize = arg(2).parse().expect(usage);
    let per_disk: f64 = arg(3).parse().expect(usage);
    let check = args[4..].iter().any(|a| a == "check");
    let order = if args[4..].iter().any(|a| a == "neighbours") {
        EdgeOrder::Neighbours
    } else {
        EdgeOrder::Global
    };
    let config = SystemConfig {
        n,
        nu,
        lattice: Lattice::Triangular,
        seed: 1,
        cells: None,
    };
    let init = config.initial_state().expect("a valid state");
    let mut warm: Simulation =
        Simulation::from_state(&init, EngineOptions::default()).expect("a valid start");
    warm.advance(Limit::Collisions(10 * n as u64), None, &mut ())
        .expect("warm-up");
    let rate = warm.state().collisions() as f64 / warm.state().time();
    let start = warm.checkpoint();
    // a collision is one for each of its two disks
    let until = start.time() + per_disk * n as f64 / 2.0 / rate;
    let mut sim = Simulation::<DomainQueue>::from_checkpoint(&start).expect("a checkpoint");
    sim.split_into_domains(side).expect("a legal domain size");
    sim.set_edge_order(order);
    let mut log = Log::default();
    sim.advance_domains(until, OnConflict::Count, &mut log)
        .expect("a run");
    let run = sim.domain_run();
    let collisions = log.0.len() as f64;
    let per = |x: u64| x as f64 * 1e5 / collisions;
    println!(
        "N {n} nu {nu}: {} domains of {side} cells (~{:.0} disks each), edge events in {order:?} order, {} collisions in the window",
        sim.domain_count(),
        n as f64 / sim.domain_count() as f64,
        log.0.len()
    );
    println!(
        "per 1e5 collisions: {:.0} interior events, {:.0} edge events ({:.1} % interior), {:.0} runs of interior events, {:.0} far partners, {:.1} late events, {:.1} conflicts",
        per(run.interior_events),
        per(run.edge_events),
        100.0 * run.interior_events as f64 / (run.interior_events + run.edge_events) as f64,
        per(run.interior_runs),
        per(run.far_partners),
        per(run.late_events),
        per(run.conflicts),
    );
    println!(
        "mean run: {:.2} interior events per edge event, {:.2} per non-empty run; in all {} late events, {} conflicts",
        run.interior_events as f64 / run.edge_events as f64,
        run.interior_events as f64 / run.interior_runs as f64,
        run.late_events,
        run.conflicts
    );
    println!(
        "visits (stretches of events of one domain): {:.0} per 1e5 collisions, {:.2} events each",
        per(run.visits),
        (run.interior_events + run.edge_events) as f64 / run.visits as f64
    );
    if check {
        let mut reference =
            Simulation::<ReferenceQueue>::from_checkpoint(&start).expect("a checkpoint");
        let mut rlog = Log::default();
        reference
            .advance(Limit::Until(until), None, &mut rlog)
            .expect("a run");
        let first = (0..rlog.0.len().max(log.0.len()))
            .find(|&k| rlog.0.get(k).map(bits) != log.0.get(k).map(bits));
        let mut a = reference.checkpoint();
        let mut b = sim.checkpoint();
        (a.stall_time, a.stall_events, b.stall_time, b.stall_events) = (0.0, 0, 0.0, 0);
        match first {
            None => println!(
                "check: every one of {} collisions bitwise the reference queue's; final state {}",
                rlog.0.len(),
                if a == b { "identical" } else { "DIFFERENT" }
            ),
            Some(k) => println!(
                "check: collision {k} of {} differs: reference {:?}, domains {:?}",
                rlog.0.len(),
                rlog.0.get(k),
                log.0.get(k)
            ),
        }
    }
}
