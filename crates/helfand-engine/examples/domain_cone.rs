//! How much of a run a square domain could compute from its own data alone: the measurement
//! behind docs/domain-local.md (issue 20).
//!
//! `cargo run --release -p helfand-engine --example domain_cone -- N NU D [COLLISIONS_PER_DISK]`
//!
//! Triangular start, seed 1, 20 collisions per disk of warm-up; then, from that instant T0, the
//! box is cut into domains of D × D cells of side ≈ σ and every collision is followed in the
//! engine's (global) order. A collision belongs to the domain of its first disk's cell. It reads
//! the 3 × 3 blocks of cells around both disks (what the predictions after it scan) and writes
//! the two disks' cells. It is *clean* when everything it reads is either untouched since T0 or
//! was written only by clean collisions of its own domain: such a collision could have been
//! computed by that domain alone, from the state at T0, in its own order, bit for bit as in the
//! global order. A collision that reads anything written by another domain, or by a collision
//! that did, is tainted, and so is what it writes. The output is, per stretch of one collision
//! per disk, the share of that stretch's collisions that are still clean: how far into the future
//! a domain can run before it needs its neighbours.
//!
//! Only collisions are followed (cell crossings and stale predictions change no velocity); a
//! domain-local engine also needs its crossings and predictions ordered, which this leaves out.
use helfand_engine::{
    Collision, Control, EngineOptions, Lattice, Limit, Observer, ObserverResult, Simulation, State,
    SystemConfig,
};

const UNTOUCHED: u32 = u32::MAX;
const TAINTED: u32 = u32::MAX - 1;

struct Cone {
    cells: [usize; 2],
    width: [f64; 2],
    domain_side: usize,
    domains_x: usize,
    /// Per cell: UNTOUCHED, TAINTED, or the domain whose clean collisions alone wrote it.
    origin: Vec<u32>,
    clean: u64,
    total: u64,
}

impl Cone {
    fn cell_of(&self, p: [f64; 2]) -> [usize; 2] {
        [0, 1].map(|a| ((p[a] / self.width[a]).floor().max(0.0) as usize).min(self.cells[a] - 1))
    }

    fn domain_of(&self, c: [usize; 2]) -> u32 {
        ((c[1] / self.domain_side) * self.domains_x + c[0] / self.domain_side) as u32
    }

    fn index(&self, c: [usize; 2]) -> usize {
        c[1] * self.cells[0] + c[0]
    }

    /// The 3 × 3 block around `c` (periodic).
    fn block(&self, c: [usize; 2]) -> impl Iterator<Item = [usize; 2]> + '_ {
        (0..9).map(move |k| {
            let o = [k % 3, k / 3];
            [0, 1].map(|a| (c[a] + self.cells[a] + o[a] - 1) % self.cells[a])
        })
    }
}

impl Observer for Cone {
    fn collision(&mut self, event: &Collision, state: &State) -> ObserverResult {
        let ci = self.cell_of(state.position(event.i as usize).0);
        let cj = self.cell_of(state.position(event.j as usize).0);
        let domain = self.domain_of(ci);
        let tainted = self.block(ci).chain(self.block(cj)).any(|c| {
            let o = self.origin[self.index(c)];
            o != UNTOUCHED && o != domain
        });
        let mark = if tainted { TAINTED } else { domain };
        for c in [ci, cj] {
            let at = self.index(c);
            self.origin[at] = mark;
        }
        self.total += 1;
        self.clean += u64::from(!tainted);
        Ok(Control::Continue)
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: domain_cone N NU D [COLLISIONS_PER_DISK]";
    let n: usize = args.first().expect(usage).parse().expect(usage);
    let nu: f64 = args.get(1).expect(usage).parse().expect(usage);
    let side: usize = args.get(2).expect(usage).parse().expect(usage);
    let per_disk: usize = args.get(3).map_or(Ok(10), |s| s.parse()).expect(usage);
    let config = SystemConfig {
        n,
        nu,
        lattice: Lattice::Triangular,
        seed: 1,
        cells: None,
    };
    let state = config.initial_state().expect("a valid state");
    let mut sim: Simulation =
        Simulation::from_state(&state, EngineOptions::default()).expect("a valid start");
    sim.advance(Limit::Collisions(10 * n as u64), None, &mut ())
        .expect("warm-up");
    let box_size = sim.state().box_size();
    let cells = box_size.map(|l| l.floor() as usize);
    let mut cone = Cone {
        cells,
        width: [box_size[0] / cells[0] as f64, box_size[1] / cells[1] as f64],
        domain_side: side,
        domains_x: cells[0].div_ceil(side),
        origin: vec![UNTOUCHED; cells[0] * cells[1]],
        clean: 0,
        total: 0,
    };
    println!(
        "N {n} nu {nu}: {} x {} cells, domains of {side} x {side} cells (~{:.0} disks each)",
        cells[0],
        cells[1],
        (side * side) as f64 * n as f64 / (cells[0] * cells[1]) as f64
    );
    let mut clean_so_far = 0;
    for k in 1..=per_disk {
        let before = cone.clean;
        sim.advance(Limit::Collisions(n as u64 / 2), None, &mut cone)
            .expect("a run");
        clean_so_far += cone.clean - before;
        println!(
            "after {k} collisions per disk: {:.1} % of the last stretch clean, {:.2} clean collisions per disk so far",
            100.0 * (cone.clean - before) as f64 / (n / 2) as f64,
            2.0 * clean_so_far as f64 / n as f64
        );
    }
}
