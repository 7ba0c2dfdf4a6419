//! Would storing disks along a space-filling curve make the engine faster (issue 20, item 1)?
//! Measured without touching the engine: the engine stores disks in id order, so relabelling a
//! state so that ids follow a curve over the cell grid gives exactly the memory order a sorted
//! engine would have at that instant, with the same physics (a relabelled trajectory):
//!
//! `cargo run --release -p helfand-engine --example curve_order -- N NU ORDERS WARM_PER_DISK
//! TIMED_PER_DISK ROUNDS [CHECK_COLLISIONS]`
//!
//! The bench's start (triangular, seed 1) is warmed up for `WARM_PER_DISK` collisions per disk in
//! id order (the lattice is built row by row, so that is row-major over cells). Its snapshot is
//! then restarted once per order of `ORDERS` (a comma list of `id` — the snapshot as it is —,
//! `morton`, `hilbert`, `random`), the disks permuted by the curve key of their cell in the
//! engine's own grid (stable, so ties keep id order), and `TIMED_PER_DISK` collisions per disk
//! are timed by the thread's CPU clock in four equal segments (the order decays as disks move).
//! `ROUNDS` rounds interleave the orders (id, morton, …, id, morton, …), every restart from the
//! same snapshot, so load on the machine hits all of them alike.
//!
//! With `CHECK_COLLISIONS` > 0 each order is first checked against the id restart: both run that
//! many collisions, every collision of the permuted run is mapped back to the original ids and
//! compared bit for bit (a swapped pair with r_ij and dv_i negated is the same collision), and
//! both runs' Σ r_ij·dv_i (the virial, hence Z) and final time are printed.
//!
//! Under `valgrind --tool=cachegrind` run one order twice with different `TIMED_PER_DISK` and
//! divide the difference of the counts by the difference of the collisions: misses per
//! collision of the timed stretch, free of the start-up and the warm-up.
use helfand_engine::{
    Collision, EngineOptions, InitialState, Lattice, Limit, Observer, ObserverResult, Simulation,
    State, SystemConfig,
};
use rand::seq::SliceRandom;
use rand::SeedableRng;

#[path = "support/cpu_time.rs"]
mod cpu_time;
use cpu_time::thread_cpu_seconds;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Order {
    Id,
    Morton,
    Hilbert,
    Random,
}

impl Order {
    fn parse(s: &str) -> Option<Order> {
        match s {
            "id" => Some(Order::Id),
            "morton" => Some(Order::Morton),
            "hilbert" => Some(Order::Hilbert),
            "random" => Some(Order::Random),
            _ => None,
        }
    }
    fn name(self) -> &'static str {
        match self {
            Order::Id => "id",
            Order::Morton => "morton",
            Order::Hilbert => "hilbert",
            Order::Random => "random",
        }
    }
}

/// Cells per side and their width: the rule of the engine's `CellGrid::layout` (crate-private)
/// at the default occupancy, so the curve runs over the cells the engine scans.
fn engine_cells(box_size: [f64; 2], n: usize) -> ([usize; 2], [f64; 2]) {
    let occupancy = EngineOptions::default().cell_occupancy;
    let density = n as f64 / (box_size[0] * box_size[1]);
    let side = (occupancy / density).sqrt().max(1.0 + 1e-9);
    let cells = box_size.map(|l| ((l / side).floor() as usize).clamp(1, 1 << 15));
    (cells, [0, 1].map(|a| box_size[a] / cells[a] as f64))
}

/// Bits of `v` spread to the even positions (Morton interleave).
fn spread(v: u64) -> u64 {
    (0..32).fold(0, |out, bit| out | ((v >> bit) & 1) << (2 * bit))
}

/// Index of cell (x, y) along the Hilbert curve over a `side` × `side` grid, side a power of two
/// (the classic rotate-and-reflect walk from the top bit down).
fn hilbert(side: u64, mut x: u64, mut y: u64) -> u64 {
    let mut d = 0;
    let mut s = side / 2;
    while s > 0 {
        let rx = u64::from(x & s > 0);
        let ry = u64::from(y & s > 0);
        d += s * s * ((3 * rx) ^ ry);
        if ry == 0 {
            if rx == 1 {
                x = side - 1 - x;
                y = side - 1 - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
        s /= 2;
    }
    d
}

/// `perm[k]` = the old id of the disk that gets id k.
fn permutation(state: &InitialState, order: Order) -> Vec<usize> {
    let n = state.positions.len();
    let mut perm: Vec<usize> = (0..n).collect();
    let (cells, width) = engine_cells(state.box_size, n);
    let cell = |p: &[f64; 2]| {
        [0, 1].map(|a| ((p[a] / width[a]).floor().max(0.0) as u64).min(cells[a] as u64 - 1))
    };
    // the curves are drawn on the smallest power-of-two square holding the grid (a grid that is
    // not such a square leaves gaps in the keys, which does not change the order's locality)
    let side = cells[0].max(cells[1]).next_power_of_two() as u64;
    match order {
        Order::Id => {}
        Order::Morton => perm.sort_by_key(|&i| {
            let [cx, cy] = cell(&state.positions[i]);
            spread(cx) | spread(cy) << 1
        }),
        Order::Hilbert => perm.sort_by_key(|&i| {
            let [cx, cy] = cell(&state.positions[i]);
            hilbert(side, cx, cy)
        }),
        Order::Random => perm.shuffle(&mut rand_chacha::ChaCha20Rng::seed_from_u64(1)),
    }
    perm
}

fn permuted(state: &InitialState, perm: &[usize]) -> InitialState {
    InitialState {
        box_size: state.box_size,
        positions: perm.iter().map(|&i| state.positions[i]).collect(),
        velocities: perm.iter().map(|&i| state.velocities[i]).collect(),
    }
}

/// How far apart in memory a disk and its grid neighbours (the 8 cells around its own and its
/// own, periodic) are: the median |id difference| in disks, and the fraction of neighbours
/// within 32 ids (a disk is 64 bytes, so within about one 4 KiB page): what the order is meant
/// to shrink.
fn neighbour_id_distance(state: &InitialState) -> (u64, f64) {
    let n = state.positions.len();
    let (cells, width) = engine_cells(state.box_size, n);
    let mut members = vec![Vec::new(); cells[0] * cells[1]];
    let cell_of = |p: &[f64; 2]| {
        [0, 1].map(|a| ((p[a] / width[a]).floor().max(0.0) as usize).min(cells[a] - 1))
    };
    for (i, p) in state.positions.iter().enumerate() {
        let [cx, cy] = cell_of(p);
        members[cy * cells[0] + cx].push(i);
    }
    let mut distances = Vec::new();
    for (i, p) in state.positions.iter().enumerate() {
        let [cx, cy] = cell_of(p);
        for dy in [cells[1] - 1, 0, 1] {
            for dx in [cells[0] - 1, 0, 1] {
                let c = ((cy + dy) % cells[1]) * cells[0] + (cx + dx) % cells[0];
                distances.extend(
                    members[c]
                        .iter()
                        .filter(|&&j| j != i)
                        .map(|&j| i.abs_diff(j)),
                );
            }
        }
    }
    let near = distances.iter().filter(|&&d| d <= 32).count() as f64 / distances.len() as f64;
    let middle = distances.len() / 2;
    (*distances.select_nth_unstable(middle).1 as u64, near)
}

/// Keeps every collision (for the check).
struct Keep(Vec<Collision>);

impl Observer for Keep {
    fn collision(&mut self, event: &Collision, _: &State) -> ObserverResult {
        self.0.push(*event);
        Ok(helfand_engine::Control::Continue)
    }
}

fn run_kept(state: &InitialState, collisions: u64) -> (Vec<Collision>, f64) {
    let mut sim: Simulation =
        Simulation::from_state(state, EngineOptions::default()).expect("a valid state");
    let mut keep = Keep(Vec::with_capacity(collisions as usize));
    sim.advance(Limit::Collisions(collisions), None, &mut keep)
        .expect("check run");
    (keep.0, sim.state().time())
}

/// The permuted run against the id run: collisions identical bit for bit after mapping the ids
/// back, and the two virials and end times.
fn check(base: &InitialState, perm: &[usize], order: Order, collisions: u64) {
    let (reference, t_reference) = run_kept(base, collisions);
    let (relabelled, t_relabelled) = run_kept(&permuted(base, perm), collisions);
    let neg = |v: [f64; 2]| [-v[0], -v[1]];
    let same = |a: &Collision, b: &Collision| {
        let (i, j) = (perm[b.i as usize] as u32, perm[b.j as usize] as u32);
        let mapped = if (i, j) == (a.i, a.j) {
            Collision { i, j, ..*b }
        } else if (j, i) == (a.i, a.j) {
            Collision {
                i: j,
                j: i,
                r_ij: neg(b.r_ij),
                dv_i: neg(b.dv_i),
                ..*b
            }
        } else {
            return false;
        };
        mapped.to_bits() == a.to_bits()
    };
    let identical = reference
        .iter()
        .zip(&relabelled)
        .take_while(|(a, b)| same(a, b))
        .count();
    let virial = |cs: &[Collision]| -> f64 {
        cs.iter()
            .map(|c| c.r_ij[0] * c.dv_i[0] + c.r_ij[1] * c.dv_i[1])
            .sum()
    };
    println!(
        "check {}: {identical} of {collisions} collisions identical bit for bit after relabelling; \
         virial sum {:.12e} vs {:.12e} (id), end time {:.15} vs {:.15} (id)",
        order.name(),
        virial(&relabelled),
        virial(&reference),
        t_relabelled,
        t_reference
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: curve_order N NU ORDERS WARM_PER_DISK TIMED_PER_DISK ROUNDS \
                 [CHECK_COLLISIONS]  (ORDERS: comma list of id, morton, hilbert, random)";
    let fail = |what: &str| -> ! {
        eprintln!("curve_order: {what}\n{usage}");
        std::process::exit(2)
    };
    if args.len() < 6 || args.len() > 7 {
        fail("wrong number of arguments");
    }
    let n: usize = args[0].parse().unwrap_or_else(|_| fail("N"));
    let nu: f64 = args[1].parse().unwrap_or_else(|_| fail("NU"));
    let orders: Vec<Order> = args[2]
        .split(',')
        .map(|s| Order::parse(s).unwrap_or_else(|| fail("ORDERS")))
        .collect();
    let per_disk = |s: &str| -> u64 {
        match s.parse::<f64>() {
            Ok(c) if c >= 0.0 && c.is_finite() => (c * n as f64 / 2.0) as u64,
            _ => fail("collisions per disk"),
        }
    };
    let warm = per_disk(&args[3]);
    let timed = per_disk(&args[4]);
    let rounds: u32 = args[5].parse().unwrap_or_else(|_| fail("ROUNDS"));
    let check_collisions: u64 = args
        .get(6)
        .map_or(Ok(0), |s| s.parse())
        .unwrap_or_else(|_| fail("CHECK_COLLISIONS"));
    let config = SystemConfig {
        n,
        nu,
        lattice: Lattice::Triangular,
        seed: 1,
        cells: None,
    };
    let start = config
        .initial_state()
        .unwrap_or_else(|e| fail(&e.to_string()));
    let base = {
        let mut sim: Simulation =
            Simulation::from_state(&start, EngineOptions::default()).expect("a valid start");
        drop(start);
        sim.advance(Limit::Collisions(warm), None, &mut ())
            .expect("warm-up");
        let snapshot = sim.state().snapshot();
        InitialState {
            box_size: snapshot.box_size,
            positions: snapshot.positions,
            velocities: snapshot.velocities,
        }
    };
    let (cells, _) = engine_cells(base.box_size, n);
    println!(
        "N {n} nu {nu}: cells {} x {}, warm-up {warm} collisions, timed {timed} per restart",
        cells[0], cells[1]
    );
    let perms: Vec<Vec<usize>> = orders.iter().map(|&o| permutation(&base, o)).collect();
    for (&order, perm) in orders.iter().zip(&perms) {
        let (median, near) = neighbour_id_distance(&permuted(&base, perm));
        println!(
            "order {:>7}: grid neighbours' ids median {median} apart, {:.1} % within 32",
            order.name(),
            100.0 * near
        );
        if check_collisions > 0 && order != Order::Id {
            check(&base, perm, order, check_collisions);
        }
    }
    let mut rates: Vec<Vec<f64>> = vec![Vec::new(); orders.len()];
    let segment = timed / 4;
    for round in 0..rounds {
        for (k, (&order, perm)) in orders.iter().zip(&perms).enumerate() {
            let mut sim: Simulation =
                Simulation::from_state(&permuted(&base, perm), EngineOptions::default())
                    .expect("a valid state");
            let mut segments = Vec::new();
            let mut seconds = 0.0;
            for _ in 0..4 {
                let t0 = thread_cpu_seconds();
                sim.advance(Limit::Collisions(segment), None, &mut ())
                    .expect("timed stretch");
                let dt = thread_cpu_seconds() - t0;
                seconds += dt;
                segments.push(format!("{:.3}", segment as f64 / dt / 1e6));
            }
            let rate = 4.0 * segment as f64 / seconds / 1e6;
            rates[k].push(rate);
            println!(
                "round {round} {:>7}: {rate:.3} M collisions/CPU s (quarters {})",
                order.name(),
                segments.join(" ")
            );
            if round + 1 == rounds {
                // how much of the order the timed stretch left (disks moved, ids did not)
                let end = sim.state().snapshot();
                let (median, near) = neighbour_id_distance(&InitialState {
                    box_size: end.box_size,
                    positions: end.positions,
                    velocities: end.velocities,
                });
                println!(
                    "after the timed stretch {:>7}: grid neighbours' ids median {median} apart, \
                     {:.1} % within 32",
                    order.name(),
                    100.0 * near
                );
            }
        }
    }
    if rounds == 0 {
        return;
    }
    let best = |r: &[f64]| r.iter().cloned().fold(0.0, f64::max);
    let reference = orders
        .iter()
        .position(|&o| o == Order::Id)
        .map(|k| best(&rates[k]));
    for (&order, r) in orders.iter().zip(&rates) {
        let worst = r.iter().cloned().fold(f64::INFINITY, f64::min);
        let ratio = reference.map_or(String::new(), |b| format!(", {:.3} of id", best(r) / b));
        println!(
            "summary N {n} nu {nu} {:>7}: best {:.3}, worst {worst:.3} M/s over {rounds} rounds{ratio}",
            order.name(),
            best(r)
        );
    }
}
