//! The layout of the replay's accumulators, shared by the replay (which fills them) and the report
//! (which reads them): the Helfand-moment components, the series recorded per component on a grid,
//! and the sums kept per component and lag.

use helfand_engine::moments::Component;

/// Helfand-moment components, indexed as the engine's `helfand_engine::moments::Component`
/// (their one definition; the rates and jumps live there too).
pub(crate) use helfand_engine::moments::COMPONENTS;
pub(crate) const C_SHEAR_XY: usize = Component::ShearXy.index();
pub(crate) const C_SHEAR_DIAG: usize = Component::ShearDiagonal.index();
pub(crate) const C_BULK: usize = Component::BulkTrace.index();
pub(crate) const C_HEAT_X: usize = Component::HeatX.index();
pub(crate) const C_HEAT_Y: usize = Component::HeatY.index();
/// Series per component on a grid: kinetic exact, kinetic sampled, collisional.
pub(crate) const SERIES: usize = 3;
/// Sums per component and lag: KeKe, CC, KeC, KsKs, KsC, Ke, Ks, C.
pub(crate) const SUMS: usize = 8;
pub(crate) const S_KE_KE: usize = 0;
pub(crate) const S_C_C: usize = 1;
pub(crate) const S_KE_C: usize = 2;
pub(crate) const S_KS_KS: usize = 3;
pub(crate) const S_KS_C: usize = 4;
pub(crate) const S_KE: usize = 5;
pub(crate) const S_KS: usize = 6;
pub(crate) const S_C: usize = 7;
/// Sums per lag of D's positions, over disks and time origins: Σ Δx² at `D_X`, Σ Δy² at `D_Y`.
pub(crate) const D_X: usize = 0;
pub(crate) const D_Y: usize = 1;
