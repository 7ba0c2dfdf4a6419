//! Figures drawn from study results, each as [`Chart`](super::plots::Chart)s (data only) for
//! the one renderer.

pub mod eos;
