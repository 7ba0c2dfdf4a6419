//! Structure of one configuration (positions folded into the periodic box, reduced units σ = 1):
//! Voronoi/Delaunay neighbours of the periodic configuration, bond-orientational order ψ₆, the
//! pair correlation g(r) and the orientational correlation g₆(r); and [`ConfigurationReplay`],
//! the configurations at chosen times from a starting snapshot and the collisions after it.
//!
//! **Neighbour rule.** Two disks are neighbours when their Voronoi cells share an edge of nonzero
//! length, i.e. they are joined by a Delaunay edge whose two triangles have distinct circumcentres
//! (the Voronoi edge is the segment between them). The periodic configuration is triangulated
//! (`spade`) as the N disks plus every periodic image lying within a margin around the box; the
//! neighbours of a disk are read off its original vertex only, with the bond vector to the image
//! actually joined (so bonds across the seam have their minimum-image length). The margin is
//! [`NEIGHBOUR_MARGIN_SPACINGS`] mean spacings √(A/N) (capped at a whole box length); if the
//! resulting relation is not symmetric (a disk's cell reached the truncated edge of the images,
//! only possible in very sparse or very inhomogeneous configurations) the margin is doubled and
//! the triangulation redone, up to all eight neighbouring boxes. A Voronoi edge shorter than
//! [`DEGENERATE_VORONOI_EDGE`] mean spacings counts as absent: four co-circular points (a perfect
//! square lattice) give a Delaunay diagonal whose Voronoi edge has zero length, so such a lattice
//! has its 4 axis neighbours, as its Voronoi cell (a square) has 4 edges.

use helfand_engine::{Collision, FreeFlight, Snapshot};
use nalgebra::{Complex, Matrix3, Vector2, Vector3};
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};
use std::f64::consts::PI;

/// Margin of periodic images around the box, in mean interparticle spacings √(A/N): a Delaunay
/// neighbour of a disk in a dense fluid or solid is within about 2 spacings, so 4 leaves room.
pub const NEIGHBOUR_MARGIN_SPACINGS: f64 = 4.0;

/// A Voronoi edge shorter than this many mean spacings is treated as a point (degenerate
/// co-circular Delaunay edge, see the module docs); round-off on a lattice is ~1e-15.
pub const DEGENERATE_VORONOI_EDGE: f64 = 1e-9;

/// Half-width, in σ, of the contact window fitted by [`PairCorrelation::contact_value`].
pub const CONTACT_FIT_WIDTH: f64 = 0.1;

/// What goes wrong in a structure computation.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StructureError {
    /// The configuration cannot be analysed (array lengths, a non-finite value, a bad box).
    #[error("configuration: {0}")]
    Configuration(String),
    /// The Delaunay triangulation (spade) refused the points.
    #[error("triangulation failed: {0}")]
    Triangulation(String),
    /// A collision of the stream does not fit the replay (bad disks, a time before the last).
    #[error("collision stream: {0}")]
    Stream(String),
}

/// A Delaunay/Voronoi neighbour: its disk index and the bond vector from the disk to it (to the
/// periodic image actually adjacent).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bond {
    /// The neighbour's disk index.
    pub disk: usize,
    /// Bond vector from the disk to the neighbour's adjacent image, σ.
    pub vector: Vector2<f64>,
}

/// Triangulation vertex: a disk or one of its periodic images.
struct Site {
    position: Point2<f64>,
    disk: usize,
    original: bool,
}

impl HasPosition for Site {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.position
    }
}

fn check_configuration(positions: &[[f64; 2]], box_size: [f64; 2]) -> Result<(), StructureError> {
    let [lx, ly] = box_size;
    if !(lx > 0.0 && ly > 0.0 && lx.is_finite() && ly.is_finite()) {
        return Err(StructureError::Configuration(format!(
            "box {box_size:?} is not positive and finite"
        )));
    }
    if positions.len() < 3 {
        return Err(StructureError::Configuration(format!(
            "need at least 3 disks, got {}",
            positions.len()
        )));
    }
    for (k, p) in positions.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(StructureError::Configuration(format!(
                "disk {k} has a non-finite position"
            )));
        }
    }
    Ok(())
}

/// Mean interparticle spacing √(A/N).
fn mean_spacing(n: usize, box_size: [f64; 2]) -> f64 {
    (box_size[0] * box_size[1] / n as f64).sqrt()
}

/// The Voronoi neighbours of every disk of the periodic configuration (module docs: the rule, the
/// margin). `positions` are folded into [0, L) (values slightly outside are fine).
pub fn delaunay_neighbours(
    positions: &[[f64; 2]],
    box_size: [f64; 2],
) -> Result<Vec<Vec<Bond>>, StructureError> {
    check_configuration(positions, box_size)?;
    let spacing = mean_spacing(positions.len(), box_size);
    let full = box_size[0].max(box_size[1]);
    let mut margin = (NEIGHBOUR_MARGIN_SPACINGS * spacing).min(full);
    loop {
        let neighbours = neighbours_with_margin(positions, box_size, margin, spacing)?;
        if is_symmetric(&neighbours) || margin >= full {
            return Ok(neighbours);
        }
        margin = (2.0 * margin).min(full);
    }
}

fn neighbours_with_margin(
    positions: &[[f64; 2]],
    box_size: [f64; 2],
    margin: f64,
    spacing: f64,
) -> Result<Vec<Vec<Bond>>, StructureError> {
    let [lx, ly] = box_size;
    let n = positions.len();
    let mut sites = Vec::with_capacity(n * 2);
    for (disk, p) in positions.iter().enumerate() {
        for sx in [-1.0, 0.0, 1.0] {
            for sy in [-1.0, 0.0, 1.0] {
                let x = p[0] + sx * lx;
                let y = p[1] + sy * ly;
                let inside = x >= -margin && x < lx + margin && y >= -margin && y < ly + margin;
                let original = sx == 0.0 && sy == 0.0;
                if original || inside {
                    sites.push(Site {
                        position: Point2::new(x, y),
                        disk,
                        original,
                    });
                }
            }
        }
    }
    let triangulation = DelaunayTriangulation::<Site>::bulk_load(sites)
        .map_err(|e| StructureError::Triangulation(format!("{e:?}")))?;
    let min_voronoi_edge = DEGENERATE_VORONOI_EDGE * spacing;
    let mut neighbours = vec![Vec::new(); n];
    for vertex in triangulation.vertices() {
        let site = vertex.data();
        if !site.original {
            continue;
        }
        let from = site.position;
        for edge in vertex.out_edges() {
            // both triangles exist for an original disk (images surround it); an outer face means
            // the margin was too small, which the symmetry check catches: keep the bond
            let left = edge.face().as_inner().map(|f| f.circumcenter());
            let right = edge.rev().face().as_inner().map(|f| f.circumcenter());
            if let (Some(a), Some(b)) = (left, right) {
                if (a.x - b.x).hypot(a.y - b.y) < min_voronoi_edge {
                    continue;
                }
            }
            let to = edge.to();
            let p = to.data().position;
            neighbours[site.disk].push(Bond {
                disk: to.data().disk,
                vector: Vector2::new(p.x - from.x, p.y - from.y),
            });
        }
    }
    Ok(neighbours)
}

/// Every bond i → j with vector b has its twin j → i with vector −b (to round-off).
fn is_symmetric(neighbours: &[Vec<Bond>]) -> bool {
    neighbours.iter().enumerate().all(|(i, bonds)| {
        bonds.iter().all(|b| {
            neighbours[b.disk]
                .iter()
                .any(|t| t.disk == i && (t.vector + b.vector).norm() <= 1e-9 * b.vector.norm())
        })
    })
}

/// Per-disk ψ₆ = (1/n_b) Σ_bonds exp(6iθ_bond), θ the bond angle to the x axis; 0 for a disk with
/// no bonds.
pub fn psi6(neighbours: &[Vec<Bond>]) -> Vec<Complex<f64>> {
    neighbours
        .iter()
        .map(|bonds| {
            if bonds.is_empty() {
                return Complex::new(0.0, 0.0);
            }
            let sum: Complex<f64> = bonds
                .iter()
                .map(|b| Complex::from_polar(1.0, 6.0 * b.vector.y.atan2(b.vector.x)))
                .sum();
            sum / bonds.len() as f64
        })
        .collect()
}

/// How a disk's ψ₆ is shown (the `structure --png` picture and the Rerun viewer, `helfand view`): the hue in degrees
/// in [0, 360) is arg ψ₆ (arg 0 red, 120° green, −120° blue; arg ψ₆ = 6θ, so one turn of hue is
/// 60° of lattice rotation and crystallites of different orientation differ in colour), the
/// brightness in [0, 1] is |ψ₆| (black: no 6-fold order).
pub fn psi6_hue_brightness(psi6: Complex<f64>) -> (f64, f64) {
    let brightness = psi6.norm().clamp(0.0, 1.0);
    if brightness == 0.0 {
        // arg 0 is atan2's answer too; said here so a black disk has a defined hue
        return (0.0, 0.0);
    }
    let hue_degrees = psi6.im.atan2(psi6.re).to_degrees().rem_euclid(360.0);
    // rem_euclid can round −tiny up to exactly 360
    (
        if hue_degrees >= 360.0 {
            0.0
        } else {
            hue_degrees
        },
        brightness,
    )
}

/// [`psi6_hue_brightness`] as 8-bit RGB: full saturation, value = |ψ₆|.
pub fn psi6_colour(psi6: Complex<f64>) -> [u8; 3] {
    let (hue_degrees, value) = psi6_hue_brightness(psi6);
    let sector = hue_degrees / 60.0;
    // the standard HSV hexcone with saturation 1: one channel at `value`, one at 0, one ramping
    let ramp = value * (1.0 - (sector.rem_euclid(2.0) - 1.0).abs());
    let (r, g, b) = match sector as u32 {
        0 => (value, ramp, 0.0),
        1 => (ramp, value, 0.0),
        2 => (0.0, value, ramp),
        3 => (0.0, ramp, value),
        4 => (ramp, 0.0, value),
        _ => (value, 0.0, ramp),
    };
    let byte = |x: f64| (x * 255.0).round().clamp(0.0, 255.0) as u8;
    [byte(r), byte(g), byte(b)]
}

/// g(r) and g₆(r) in bins of width `bin_width` from r = 0 to min(L_x, L_y)/2 (minimum image).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PairCorrelation {
    /// Width of the r bins, σ.
    pub bin_width: f64,
    /// Bin centres.
    pub r: Vec<f64>,
    /// g(r) = 2 · pairs / (N ρ' π (r₊² − r₋²)) with ρ' = (N − 1)/A, so an ideal gas gives 1.
    pub g: Vec<f64>,
    /// g₆(r) = mean of Re ψ₆(i) ψ₆*(j) over the pairs in the bin (0 where a bin has no pairs):
    /// 1 for a perfect crystal, ~0 at distances where orientations are uncorrelated.
    pub g6: Vec<f64>,
    /// Unordered pairs counted in each bin.
    pub pairs: Vec<u64>,
}

impl PairCorrelation {
    /// Position and height of the highest bin of g(r) (for hard disks the first shell, at or just
    /// above contact in a fluid, is the highest). `None` if every bin is empty.
    pub fn first_peak(&self) -> Option<(f64, f64)> {
        let (k, &g) = self
            .g
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))?;
        (g > 0.0).then(|| (self.r[k], g))
    }

    /// g(σ⁺): the least-squares quadratic in (r − σ) through the bins whose centres lie in
    /// (σ, σ + [`CONTACT_FIT_WIDTH`]], evaluated at r = σ (a quadratic, since g falls steeply and
    /// curves over a tenth of σ in a dense fluid). `None` if fewer than 3 bins lie there.
    pub fn contact_value(&self) -> Option<f64> {
        let mut normal = Matrix3::<f64>::zeros();
        let mut rhs = Vector3::<f64>::zeros();
        let mut bins = 0;
        for (&r, &g) in self.r.iter().zip(&self.g) {
            let x = r - 1.0;
            if x > 0.0 && x <= CONTACT_FIT_WIDTH {
                let basis = Vector3::new(1.0, x, x * x);
                normal += basis * basis.transpose();
                rhs += basis * g;
                bins += 1;
            }
        }
        if bins < 3 {
            return None;
        }
        normal.lu().solve(&rhs).map(|c| c[0])
    }

    /// Bin-by-bin mean of several correlations of the same binning (configurations of one run):
    /// g averaged, g₆ weighted by the pairs, pairs summed.
    pub fn mean(all: &[PairCorrelation]) -> Option<PairCorrelation> {
        let first = all.first()?;
        let bins = first.r.len();
        if all
            .iter()
            .any(|c| c.r.len() != bins || c.bin_width != first.bin_width)
        {
            return None;
        }
        let mut out = PairCorrelation {
            bin_width: first.bin_width,
            r: first.r.clone(),
            g: vec![0.0; bins],
            g6: vec![0.0; bins],
            pairs: vec![0; bins],
        };
        for c in all {
            for k in 0..bins {
                out.g[k] += c.g[k] / all.len() as f64;
                out.g6[k] += c.g6[k] * c.pairs[k] as f64;
                out.pairs[k] += c.pairs[k];
            }
        }
        for k in 0..bins {
            if out.pairs[k] > 0 {
                out.g6[k] /= out.pairs[k] as f64;
            }
        }
        Some(out)
    }
}

/// g(r) and g₆(r) of a configuration over all pairs (minimum image), out to min(L)/2.
pub fn pair_correlation(
    positions: &[[f64; 2]],
    box_size: [f64; 2],
    psi6: &[Complex<f64>],
    bin_width: f64,
) -> Result<PairCorrelation, StructureError> {
    check_configuration(positions, box_size)?;
    if psi6.len() != positions.len() {
        return Err(StructureError::Configuration(format!(
            "{} ψ₆ values for {} disks",
            psi6.len(),
            positions.len()
        )));
    }
    if !(bin_width > 0.0 && bin_width.is_finite()) {
        return Err(StructureError::Configuration(format!(
            "bin width {bin_width:?} is not positive and finite"
        )));
    }
    let [lx, ly] = box_size;
    let r_max = 0.5 * lx.min(ly);
    let bins = (r_max / bin_width).floor() as usize;
    if bins == 0 {
        return Err(StructureError::Configuration(format!(
            "bin width {bin_width:?} is larger than half the box"
        )));
    }
    let mut pairs = vec![0u64; bins];
    let mut orient = vec![0.0f64; bins];
    let inv_dr = 1.0 / bin_width;
    for i in 0..positions.len() {
        let [xi, yi] = positions[i];
        for j in (i + 1)..positions.len() {
            let mut dx = positions[j][0] - xi;
            let mut dy = positions[j][1] - yi;
            dx -= lx * (dx / lx).round();
            dy -= ly * (dy / ly).round();
            let r = (dx * dx + dy * dy).sqrt();
            let k = (r * inv_dr) as usize;
            if k < bins {
                pairs[k] += 1;
                orient[k] += (psi6[i] * psi6[j].conj()).re;
            }
        }
    }
    let n = positions.len() as f64;
    let density = (n - 1.0) / (lx * ly);
    let mut r = Vec::with_capacity(bins);
    let mut g = Vec::with_capacity(bins);
    let mut g6 = Vec::with_capacity(bins);
    for k in 0..bins {
        let lo = k as f64 * bin_width;
        let hi = lo + bin_width;
        r.push(lo + 0.5 * bin_width);
        let ideal = 0.5 * n * density * PI * (hi * hi - lo * lo);
        g.push(pairs[k] as f64 / ideal);
        g6.push(if pairs[k] > 0 {
            orient[k] / pairs[k] as f64
        } else {
            0.0
        });
    }
    Ok(PairCorrelation {
        bin_width,
        r,
        g,
        g6,
        pairs,
    })
}

/// Binning of a structure analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StructureOptions {
    /// Bin width of g(r) and g₆(r), in σ.
    pub bin_width: f64,
    /// Number of bins of the |ψ₆| histogram over [0, 1].
    pub psi6_bins: usize,
}

impl Default for StructureOptions {
    fn default() -> Self {
        StructureOptions {
            bin_width: 0.02,
            psi6_bins: 20,
        }
    }
}

/// The structure of one configuration.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Structure {
    /// Global bond-orientational order Ψ₆ = |(1/N) Σ ψ₆(i)|.
    pub global_psi6: f64,
    /// Fraction of disks with exactly 6 Voronoi neighbours.
    pub six_fold_fraction: f64,
    /// Mean number of Voronoi neighbours (6 for any planar periodic tiling by Euler's formula,
    /// up to degenerate vertices: a check of the triangulation).
    pub mean_coordination: f64,
    /// Counts of |ψ₆(i)| in `psi6_bins` equal bins over [0, 1] (|ψ₆| = 1 in the last).
    pub psi6_abs_histogram: Vec<u64>,
    /// Per-disk ψ₆ as (re, im).
    #[serde(skip)]
    pub psi6: Vec<Complex<f64>>,
    /// g(r) and g₆(r).
    pub pair_correlation: PairCorrelation,
}

/// Neighbours, ψ₆, Ψ₆, the |ψ₆| histogram, the 6-fold fraction, g(r) and g₆(r) of a configuration.
pub fn analyse_structure(
    positions: &[[f64; 2]],
    box_size: [f64; 2],
    options: &StructureOptions,
) -> Result<Structure, StructureError> {
    if options.psi6_bins == 0 {
        return Err(StructureError::Configuration(
            "the |ψ₆| histogram needs at least one bin".into(),
        ));
    }
    let order = orientational_order(positions, box_size)?;
    let mut histogram = vec![0u64; options.psi6_bins];
    for p in &order.psi6 {
        let k = ((p.norm() * options.psi6_bins as f64) as usize).min(options.psi6_bins - 1);
        histogram[k] += 1;
    }
    let pair_correlation = pair_correlation(positions, box_size, &order.psi6, options.bin_width)?;
    Ok(Structure {
        global_psi6: order.global_psi6,
        six_fold_fraction: order.six_fold_fraction,
        mean_coordination: order.mean_coordination,
        psi6_abs_histogram: histogram,
        psi6: order.psi6,
        pair_correlation,
    })
}

/// The bond-orientational order of one configuration without its pair correlations (which cost
/// O(N²)): what the viewer shows per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationalOrder {
    /// Per-disk ψ₆.
    pub psi6: Vec<Complex<f64>>,
    /// Ψ₆ = |(1/N) Σ ψ₆(i)|.
    pub global_psi6: f64,
    /// Fraction of disks with exactly 6 Voronoi neighbours.
    pub six_fold_fraction: f64,
    /// Mean number of Voronoi neighbours.
    pub mean_coordination: f64,
}

/// Neighbours, ψ₆, Ψ₆ and the 6-fold fraction of a configuration (the part of
/// [`analyse_structure`] that is linear in N).
pub fn orientational_order(
    positions: &[[f64; 2]],
    box_size: [f64; 2],
) -> Result<OrientationalOrder, StructureError> {
    let neighbours = delaunay_neighbours(positions, box_size)?;
    let psi6 = psi6(&neighbours);
    let n = positions.len() as f64;
    let mean: Complex<f64> = psi6.iter().sum::<Complex<f64>>() / n;
    let six = neighbours.iter().filter(|b| b.len() == 6).count();
    let bonds: usize = neighbours.iter().map(Vec::len).sum();
    Ok(OrientationalOrder {
        psi6,
        global_psi6: mean.norm(),
        six_fold_fraction: six as f64 / n,
        mean_coordination: bonds as f64 / n,
    })
}

/// Configurations at increasing times from a starting snapshot and the collisions after it,
/// replayed in free flight ([`FreeFlight`]); the physics is never re-run. The collisions come
/// from any iterator of `Result<Collision, E>` (a recording's stream, an engine tape), so this
/// crate needs no recording reader.
pub struct ConfigurationReplay {
    flight: FreeFlight,
    /// The first collision read that lies after the last time asked for.
    pending: Option<Collision>,
}

impl ConfigurationReplay {
    /// Starts at the snapshot's time; the collisions after it are fed in by the caller.
    pub fn new(start: &Snapshot) -> Result<Self, StructureError> {
        let flight = FreeFlight::from_snapshot(start)
            .map_err(|e| StructureError::Configuration(e.reason))?;
        Ok(ConfigurationReplay {
            flight,
            pending: None,
        })
    }

    /// The free flight after the collisions applied so far.
    pub fn flight(&self) -> &FreeFlight {
        &self.flight
    }

    /// The state at time `t` (not before the last collision applied): applies every collision
    /// with time ≤ `t` from `collisions`, keeping the first later one for the next call.
    pub fn snapshot_at<E: From<StructureError>>(
        &mut self,
        t: f64,
        collisions: &mut impl Iterator<Item = Result<Collision, E>>,
    ) -> Result<Snapshot, E> {
        if !t.is_finite() || t < self.flight.time() {
            return Err(StructureError::Stream(format!(
                "time {t} is not finite or before the last collision applied ({})",
                self.flight.time()
            ))
            .into());
        }
        loop {
            let c = match self.pending.take() {
                Some(c) => c,
                None => match collisions.next() {
                    Some(c) => c?,
                    None => break,
                },
            };
            if c.time > t {
                self.pending = Some(c);
                break;
            }
            self.check(&c)?;
            self.flight.apply(&c);
        }
        Ok(self.flight.snapshot_at(t))
    }

    /// What `FreeFlight::apply` leaves to its caller (it panics on a bad index).
    fn check(&self, c: &Collision) -> Result<(), StructureError> {
        let n = self.flight.n() as u64;
        let (i, j) = (u64::from(c.i), u64::from(c.j));
        if i >= n || j >= n || i == j {
            return Err(StructureError::Stream(format!(
                "collision at t = {} names disks {i} and {j} of {n}",
                c.time
            )));
        }
        if c.time.is_nan() || c.time < self.flight.time() {
            return Err(StructureError::Stream(format!(
                "collision at t = {} is before the previous one ({})",
                c.time,
                self.flight.time()
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psi6_colour_shows_orientation_as_hue_and_order_as_brightness() {
        let polar = |r: f64, degrees: f64| Complex::from_polar(r, degrees.to_radians());
        // perfect order at the three primary orientations, and arg π between green and blue
        assert_eq!(psi6_colour(polar(1.0, 0.0)), [255, 0, 0]);
        assert_eq!(psi6_colour(polar(1.0, 120.0)), [0, 255, 0]);
        assert_eq!(psi6_colour(polar(1.0, -120.0)), [0, 0, 255]);
        assert_eq!(psi6_colour(polar(1.0, 180.0)), [0, 255, 255]);
        assert_eq!(psi6_colour(polar(1.0, 60.0)), [255, 255, 0]);
        // arg ψ₆ in (−π, π] maps onto hue [0°, 360°): −60° is 300° (magenta)
        let (hue, brightness) = psi6_hue_brightness(polar(1.0, -60.0));
        assert!((hue - 300.0).abs() < 1e-9 && (brightness - 1.0).abs() < 1e-12);
        assert_eq!(psi6_colour(polar(1.0, -60.0)), [255, 0, 255]);
        // a lattice rotated by 10° has arg ψ₆ = 60°: same colour as hue 60°
        let bond = Vector2::new(10f64.to_radians().cos(), 10f64.to_radians().sin());
        let rotated = psi6(&[vec![Bond {
            disk: 1,
            vector: bond,
        }]])[0];
        assert!((psi6_hue_brightness(rotated).0 - 60.0).abs() < 1e-9);
        // half the order: half the brightness, same hue; none: black
        let (hue, brightness) = psi6_hue_brightness(polar(0.5, 120.0));
        assert!((hue - 120.0).abs() < 1e-9 && (brightness - 0.5).abs() < 1e-12);
        assert_eq!(psi6_colour(Complex::new(0.5, 0.0)), [128, 0, 0]);
        assert_eq!(psi6_colour(Complex::new(0.0, 0.0)), [0, 0, 0]);
        assert_eq!(psi6_hue_brightness(Complex::new(0.0, 0.0)), (0.0, 0.0));
        // |ψ₆| ≤ 1 always; round-off above 1 is shown as 1
        assert_eq!(psi6_colour(polar(1.0 + 1e-12, 0.0)), [255, 0, 0]);
        // a tiny negative imaginary part is hue just below 360°, never 360 itself
        let (hue, _) = psi6_hue_brightness(Complex::new(1.0, -1e-300));
        assert!((0.0..360.0).contains(&hue));
    }

    #[test]
    fn voronoi_edge_rule_drops_square_diagonals() {
        // 4 × 4 square lattice of spacing 1.5 (the degenerate case of the module docs)
        let a = 1.5;
        let positions: Vec<[f64; 2]> = (0..16)
            .map(|k| [a * (k % 4) as f64 + 0.3, a * (k / 4) as f64 + 0.3])
            .collect();
        let nb = delaunay_neighbours(&positions, [4.0 * a, 4.0 * a]).unwrap();
        for bonds in &nb {
            assert_eq!(bonds.len(), 4);
            for b in bonds {
                assert!((b.vector.norm() - a).abs() < 1e-12);
            }
        }
        for p in psi6(&nb) {
            assert!(p.norm() < 1e-12);
        }
    }

    #[test]
    fn bad_configurations_are_errors() {
        assert!(delaunay_neighbours(&[[0.0, 0.0]; 2], [5.0, 5.0]).is_err());
        assert!(
            delaunay_neighbours(&[[0.0, 0.0], [1.0, 1.0], [f64::NAN, 2.0]], [5.0, 5.0]).is_err()
        );
        assert!(delaunay_neighbours(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], [0.0, 5.0]).is_err());
    }
}
